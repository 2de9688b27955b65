//! Seeded scenario generators: the paper's corridor, circle crossing, and a
//! doorway bottleneck.
//!
//! A scenario is fully determined by `(kind, seed, index)`: the generator
//! draws from a ChaCha8 stream seeded with `seed` and `index`, so scenario
//! `i` is the same whatever else runs and in whatever order.
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use sicnav_core::nav::Segment;
use sicnav_core::real::v2;

/// Width of the paper's corridor (m).
pub const CORRIDOR_WIDTH: f64 = 1.75;

/// A simulated human.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct HumanSpec {
    /// Start position (m).
    pub start: [f64; 2],
    /// Goal position (m).
    pub goal: [f64; 2],
    /// Preferred speed (m/s).
    pub pref_speed: f64,
    /// Radius (m).
    pub radius: f64,
}

/// One navigation scenario.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Scenario {
    /// Generator name (`corridor`, `circle`, `doorway`).
    pub kind: String,
    /// Index within the generator's sequence.
    pub index: usize,
    /// Robot start `(x, y, heading)`.
    pub robot_start: [f64; 3],
    /// Robot goal (m).
    pub robot_goal: [f64; 2],
    /// The humans.
    pub humans: Vec<HumanSpec>,
    /// Static walls.
    pub walls: Vec<Segment>,
}

/// The scenario families.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum ScenarioKind {
    /// The paper's corridor: 1.75 m wide, 3 humans, most walking against the robot.
    Corridor,
    /// Humans on a circle crossing to the antipodes, the robot crossing too.
    Circle,
    /// A wall with a 1 m door that the robot and the humans cross in opposite directions.
    Doorway,
}

impl ScenarioKind {
    /// Parses `corridor`, `circle`, `doorway`.
    pub fn parse(s: &str) -> Option<ScenarioKind> {
        match s {
            "corridor" => Some(ScenarioKind::Corridor),
            "circle" => Some(ScenarioKind::Circle),
            "doorway" => Some(ScenarioKind::Doorway),
            _ => None,
        }
    }
    /// The name.
    pub fn name(&self) -> &'static str {
        match self {
            ScenarioKind::Corridor => "corridor",
            ScenarioKind::Circle => "circle",
            ScenarioKind::Doorway => "doorway",
        }
    }
    /// Scenario `index` of this family for `seed`.
    pub fn generate(&self, seed: u64, index: usize) -> Scenario {
        let mut rng = ChaCha8Rng::seed_from_u64(
            seed ^ (index as u64).wrapping_mul(0x9e37_79b9_7f4a_7c15) ^ (*self as u64) << 56,
        );
        match self {
            ScenarioKind::Corridor => corridor(&mut rng, index),
            ScenarioKind::Circle => circle(&mut rng, index),
            ScenarioKind::Doorway => doorway(&mut rng, index),
        }
    }
}

/// Human radius of the generated scenarios (m).
pub const HUMAN_RADIUS: f64 = 0.3;

fn pref_speed(rng: &mut ChaCha8Rng) -> f64 {
    rng.random_range(0.5..1.5)
}

/// Draws a point with `draw` until it is at least `gap` from every point in `taken`
/// (gives up after 200 tries and returns the last draw).
fn separated(
    rng: &mut ChaCha8Rng,
    taken: &[[f64; 2]],
    gap: f64,
    mut draw: impl FnMut(&mut ChaCha8Rng) -> [f64; 2],
) -> [f64; 2] {
    let mut p = draw(rng);
    for _ in 0..200 {
        if taken
            .iter()
            .all(|q| v2::norm_sq(v2::sub(p, *q)) >= gap * gap)
        {
            break;
        }
        p = draw(rng);
    }
    p
}

/// The paper's corridor along +y: walls at `x = +-0.875` for `y in [-6.5, 6.5]`,
/// robot from `(0, -4)` to `(0, 4)`, 3 humans with starts and goals on opposite
/// sides of the corridor; at least two (each with probability 3/4) walk against
/// the robot, starting in `y in [1, 5.5]` with goals in `y in [-5.5, -4.5]`; the
/// others walk with it, from `y in [-2.5, -0.5]` to `y in [4.5, 5.5]`.
pub fn corridor(rng: &mut ChaCha8Rng, index: usize) -> Scenario {
    let hw = CORRIDOR_WIDTH / 2.0;
    let xr = hw - HUMAN_RADIUS - 0.05;
    let mut humans = Vec::new();
    let mut starts: Vec<[f64; 2]> = vec![[0.0, -4.0]];
    for k in 0..3 {
        let against = k < 2 || rng.random_bool(0.75);
        let (sy, gy) = if against {
            ((1.0, 5.5), (-5.5, -4.5))
        } else {
            ((-2.5, -0.5), (4.5, 5.5))
        };
        let start = separated(rng, &starts, 2.0 * HUMAN_RADIUS + 0.1, |r| {
            [r.random_range(-xr..xr), r.random_range(sy.0..sy.1)]
        });
        starts.push(start);
        let goal = [rng.random_range(-xr..xr), rng.random_range(gy.0..gy.1)];
        humans.push(HumanSpec {
            start,
            goal,
            pref_speed: pref_speed(rng),
            radius: HUMAN_RADIUS,
        });
    }
    Scenario {
        kind: "corridor".into(),
        index,
        robot_start: [0.0, -4.0, std::f64::consts::FRAC_PI_2],
        robot_goal: [0.0, 4.0],
        humans,
        walls: vec![[[-hw, -6.5], [-hw, 6.5]], [[hw, -6.5], [hw, 6.5]]],
    }
}

/// Circle crossing: 5 humans on a circle of radius 4 m walk to (perturbed)
/// antipodes while the robot crosses from `(0, -4)` to `(0, 4)`; no walls.
pub fn circle(rng: &mut ChaCha8Rng, index: usize) -> Scenario {
    let r = 4.0;
    let mut humans = Vec::new();
    let mut starts: Vec<[f64; 2]> = vec![[0.0, -r], [0.0, r]];
    for _ in 0..5 {
        let start = separated(rng, &starts, 1.0, |g| {
            let a = g.random_range(0.0..std::f64::consts::TAU);
            [r * a.cos(), r * a.sin()]
        });
        starts.push(start);
        let goal = [
            -start[0] + rng.random_range(-0.5..0.5),
            -start[1] + rng.random_range(-0.5..0.5),
        ];
        humans.push(HumanSpec {
            start,
            goal,
            pref_speed: pref_speed(rng),
            radius: HUMAN_RADIUS,
        });
    }
    Scenario {
        kind: "circle".into(),
        index,
        robot_start: [0.0, -r, std::f64::consts::FRAC_PI_2],
        robot_goal: [0.0, r],
        humans,
        walls: vec![],
    }
}

/// Doorway bottleneck: a wall along `y = 0` with a 1 m door at `x = 0`; the
/// robot goes from `(0, -3)` to `(0, 3)`, 3 humans from `y in [1, 3.5]` to
/// `y in [-4, -3]` through the same door.
pub fn doorway(rng: &mut ChaCha8Rng, index: usize) -> Scenario {
    let mut humans = Vec::new();
    let mut starts: Vec<[f64; 2]> = vec![[0.0, -3.0]];
    for _ in 0..3 {
        let start = separated(rng, &starts, 0.8, |g| {
            [g.random_range(-2.0..2.0), g.random_range(1.0..3.5)]
        });
        starts.push(start);
        let goal = [rng.random_range(-2.0..2.0), rng.random_range(-4.0..-3.0)];
        humans.push(HumanSpec {
            start,
            goal,
            pref_speed: pref_speed(rng),
            radius: HUMAN_RADIUS,
        });
    }
    Scenario {
        kind: "doorway".into(),
        index,
        robot_start: [0.0, -3.0, std::f64::consts::FRAC_PI_2],
        robot_goal: [0.0, 3.0],
        humans,
        walls: vec![[[-5.0, 0.0], [-0.5, 0.0]], [[0.5, 0.0], [5.0, 0.0]]],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn generators_are_deterministic_and_distinct() {
        for kind in [
            ScenarioKind::Corridor,
            ScenarioKind::Circle,
            ScenarioKind::Doorway,
        ] {
            assert_eq!(kind.generate(7, 3), kind.generate(7, 3));
            assert_ne!(kind.generate(7, 3), kind.generate(7, 4));
            assert_ne!(kind.generate(7, 3), kind.generate(8, 3));
            assert_eq!(ScenarioKind::parse(kind.name()), Some(kind));
        }
    }

    #[test]
    fn corridor_matches_the_paper() {
        let mut against_total = 0;
        for i in 0..200 {
            let s = ScenarioKind::Corridor.generate(1, i);
            assert_eq!(s.humans.len(), 3);
            let w = s.walls[1][0][0] - s.walls[0][0][0];
            assert!((w - 1.75).abs() < 1e-12);
            let mut against = 0;
            for h in &s.humans {
                assert!((0.5..1.5).contains(&h.pref_speed));
                // Inside the corridor, not touching the walls.
                assert!(h.start[0].abs() + h.radius < 0.875);
                // Start and goal on opposite sides of the robot's path.
                assert!(h.start[1].signum() != h.goal[1].signum() || h.start[1] < 0.0);
                if h.goal[1] < h.start[1] {
                    against += 1;
                }
            }
            assert!(against >= 2);
            against_total += against;
            // Starts do not overlap each other or the robot.
            let mut pts: Vec<[f64; 2]> = s.humans.iter().map(|h| h.start).collect();
            pts.push([s.robot_start[0], s.robot_start[1]]);
            for a in 0..pts.len() {
                for b in a + 1..pts.len() {
                    assert!(v2::norm_sq(v2::sub(pts[a], pts[b])).sqrt() > 0.6);
                }
            }
        }
        // Most humans walk against the robot (2 + 3/4 of the third on average).
        assert!(against_total as f64 / 600.0 > 0.8);
    }
}
