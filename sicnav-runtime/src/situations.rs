//! Seeded random MPC situations for tests and benchmarks: a robot, 1-6
//! humans near it (some dense, some already close), 0-8 wall segments
//! (a corridor, a doorway, or scattered obstacles).
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use sicnav_core::model::robot_step;
use sicnav_core::nav::{HumanObs, Observation, RobotState, Segment};

/// The situation one control period `dt` later: the robot applied `u0`
/// (its first planned input), the humans walked on at constant velocity.
/// The warm-start benchmarks solve it after `obs`.
pub fn next_period(obs: &Observation, u0: [f64; 2], dt: f64) -> Observation {
    let mut o = obs.clone();
    let n = robot_step(&obs.robot.to_array(), &u0, dt);
    o.robot.x = n[0];
    o.robot.y = n[1];
    o.robot.theta = n[2];
    o.robot.v = n[3];
    o.robot.omega = n[4];
    o.robot.v_dot = n[5];
    o.robot.omega_dot = n[6];
    for h in &mut o.humans {
        h.position[0] += dt * h.velocity[0];
        h.position[1] += dt * h.velocity[1];
    }
    o.time += dt;
    o
}

/// The `i`-th situation of the set with seed `seed`.
pub fn situation(seed: u64, i: u64) -> Observation {
    let mut r = ChaCha8Rng::seed_from_u64(seed.wrapping_mul(1_000_003).wrapping_add(i));
    let heading: f64 = r.random_range(-3.1..3.1);
    let speed: f64 = r.random_range(0.0..0.9);
    let robot = RobotState {
        x: r.random_range(-2.0..2.0),
        y: r.random_range(-2.0..2.0),
        theta: heading,
        v: speed,
        omega: r.random_range(-0.5..0.5),
        v_dot: 0.0,
        omega_dot: 0.0,
    };
    let dir = [heading.cos(), heading.sin()];
    let goal_dist: f64 = r.random_range(3.0..10.0);
    let goal = [robot.x + goal_dist * dir[0], robot.y + goal_dist * dir[1]];
    let n_h = r.random_range(1..=6);
    let dense = r.random_bool(0.3);
    let mut humans = Vec::new();
    for k in 0..n_h {
        let near = r.random_bool(0.15);
        let (along, across) = if near {
            (r.random_range(0.55..1.0), r.random_range(-0.3..0.3))
        } else if dense {
            (r.random_range(0.8..3.0), r.random_range(-1.0..1.0))
        } else {
            (r.random_range(0.8..5.0), r.random_range(-2.5..2.5))
        };
        let pos = [
            robot.x + along * dir[0] - across * dir[1],
            robot.y + along * dir[1] + across * dir[0],
        ];
        // mostly walking against the robot, some crossing
        let ang = heading + std::f64::consts::PI + r.random_range(-1.2..1.2);
        let sp: f64 = r.random_range(0.3..1.4);
        humans.push(HumanObs {
            id: 100 + k as u64,
            position: pos,
            velocity: [sp * ang.cos(), sp * ang.sin()],
            radius: r.random_range(0.2..0.35),
        });
    }
    let mut segments: Vec<Segment> = Vec::new();
    match r.random_range(0..3) {
        0 => {
            // a corridor along the heading, width 1.75 - 3 m
            let w: f64 = r.random_range(1.75..3.0) / 2.0;
            let off: f64 = r.random_range(-0.3..0.3);
            for side in [-1.0, 1.0] {
                let o = side * w + off;
                let a = [
                    robot.x - 3.0 * dir[0] - o * dir[1],
                    robot.y - 3.0 * dir[1] + o * dir[0],
                ];
                let b = [
                    robot.x + 12.0 * dir[0] - o * dir[1],
                    robot.y + 12.0 * dir[1] + o * dir[0],
                ];
                segments.push([a, b]);
            }
        }
        1 => {
            // scattered short segments and points
            for _ in 0..r.random_range(0..=8) {
                let c = [
                    robot.x + r.random_range(-5.0..5.0),
                    robot.y + r.random_range(-5.0..5.0),
                ];
                if ((c[0] - robot.x).powi(2) + (c[1] - robot.y).powi(2)).sqrt() < 0.8 {
                    continue;
                }
                let a: f64 = r.random_range(0.0..std::f64::consts::PI);
                let l: f64 = if r.random_bool(0.2) {
                    0.0
                } else {
                    r.random_range(0.2..2.0)
                };
                segments.push([c, [c[0] + l * a.cos(), c[1] + l * a.sin()]]);
            }
        }
        _ => {}
    }
    Observation {
        time: 0.0,
        robot,
        robot_radius: 0.25,
        humans,
        segments,
        goal,
        reference_path: None,
    }
}
