//! The control loop never panics and never commands a NaN, whatever it is fed.
use proptest::prelude::*;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use sicnav_core::nav::{HumanObs, Observation, PlanStatus, Planner};
use sicnav_runtime::mpc::MpcPlanner;
use sicnav_runtime::scenario::parse_scenario;
use sicnav_runtime::situations::situation;
use std::time::Duration;

fn weird(r: &mut ChaCha8Rng) -> f64 {
    match r.random_range(0..12) {
        0 => f64::NAN,
        1 => f64::INFINITY,
        2 => f64::NEG_INFINITY,
        3 => 1e12,
        4 => 0.0,
        _ => r.random_range(-5.0..5.0),
    }
}

fn garbage(r: &mut ChaCha8Rng, i: u64) -> Observation {
    let mut o = situation(99, i);
    match r.random_range(0..6) {
        0 => o.robot.x = weird(r),
        1 => o.robot.v = weird(r),
        2 => {
            // a human on top of the robot, and a duplicate of it
            let h = HumanObs {
                id: 1,
                position: [o.robot.x, o.robot.y],
                velocity: [0.0, 0.0],
                radius: 0.3,
            };
            o.humans.push(h);
            o.humans.push(h);
        }
        3 => {
            if let Some(h) = o.humans.first_mut() {
                h.position[0] = weird(r);
                h.velocity[1] = weird(r);
                h.radius = weird(r);
            }
        }
        4 => o
            .segments
            .push([[o.robot.x + 0.3, o.robot.y], [o.robot.x + 0.3, o.robot.y]]),
        _ => o.goal = [weird(r), weird(r)],
    }
    o
}

fn run(model: &str, cycles: u64, deadline_ms: u64) {
    let mut p = MpcPlanner::new(model).unwrap();
    p.mpc().settings.deadline = Some(Duration::from_millis(deadline_ms));
    p.mpc().warm_settings.deadline = Some(Duration::from_millis(deadline_ms));
    let mut r = ChaCha8Rng::seed_from_u64(5);
    let mut fallbacks = 0;
    for i in 0..cycles {
        let o = garbage(&mut r, i % 50);
        let out = p.plan(&o);
        assert!(
            out.command.v.is_finite() && out.command.omega.is_finite(),
            "cycle {i}"
        );
        if out.status == PlanStatus::Fallback {
            fallbacks += 1;
        }
    }
    eprintln!(
        "{model}: {cycles} cycles, {fallbacks} fallbacks, {:?}",
        p.stats
    );
}

#[test]
fn cvmm_survives_garbage() {
    run("cvmm_k8", 10_000, 20);
}

#[test]
fn sicnav_survives_garbage() {
    run("sicnav_h2_k8", 10_000, 5);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]
    #[test]
    fn scenario_parser_never_panics(s in ".{0,400}") {
        let _ = parse_scenario(&s);
    }

    #[test]
    fn scenario_parser_handles_arbitrary_numbers(x in proptest::num::f64::ANY, r in proptest::num::f64::ANY) {
        let doc = format!(r#"{{"robot": {{"position": [{x}, 0], "heading": 0, "speed": 0, "radius": {r}}}, "goal": [1, 1]}}"#);
        if let Ok(o) = parse_scenario(&doc) {
            prop_assert!(o.robot.x.is_finite() && o.robot_radius > 0.0);
        }
    }
}
