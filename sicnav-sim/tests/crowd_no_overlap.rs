//! Property of simulated ORCA crowds without a robot, over 1,000 seeded
//! episodes (30 s each, RVO2 steps of 0.25 s) of the corridor, doorway and
//! circle-crossing generators and dense circles (RVO2's example).
//!
//! ORCA guarantees collision-free motion while every agent's linear program is
//! feasible; when it is not, RVO2's `linearProgram3` minimises the largest
//! violation and agents can touch. The test asserts the guarantee (no overlap
//! created by a feasible step, closest approach within each step, 1e-9 m) and
//! prints per family how often and how deep infeasible steps made agents
//! overlap (the table in `sicnav-sim/README.md`). Run with `--release` for speed.
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use sicnav_sim::scenario::{HumanSpec, Scenario, ScenarioKind, HUMAN_RADIUS};
use sicnav_sim::world::{run_crowd_episode, CrowdStats, WorldConfig};

/// RVO2's circle example with `n` agents, jittered, antipodal goals.
fn dense_circle(seed: u64, n: usize) -> Scenario {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let r = 3.0 + 0.15 * n as f64;
    let humans = (0..n)
        .map(|k| {
            let a = std::f64::consts::TAU * k as f64 / n as f64 + rng.random_range(-0.05..0.05);
            let start = [r * a.cos(), r * a.sin()];
            HumanSpec {
                start,
                goal: [-start[0], -start[1]],
                pref_speed: rng.random_range(0.5..1.5),
                radius: HUMAN_RADIUS,
            }
        })
        .collect();
    Scenario {
        kind: "dense_circle".into(),
        index: seed as usize,
        robot_start: [0.0, 0.0, 0.0],
        robot_goal: [0.0, 0.0],
        humans,
        walls: vec![],
    }
}

#[test]
fn thousand_robot_free_episodes() {
    let cfg = WorldConfig::default();
    let scenarios: Vec<Scenario> = (0..1000)
        .map(|i| match i % 4 {
            0 => ScenarioKind::Corridor.generate(11, i),
            1 => ScenarioKind::Doorway.generate(11, i),
            2 => ScenarioKind::Circle.generate(11, i),
            _ => dense_circle(i as u64, 6 + i % 11),
        })
        .collect();
    let stats: Vec<CrowdStats> = scenarios
        .par_iter()
        .map(|s| run_crowd_episode(s, &cfg, 30.0))
        .collect();
    assert_eq!(stats.len(), 1000);
    assert!(stats.iter().all(|s| s.steps == 120));
    let mut lines = Vec::new();
    for kind in ["corridor", "doorway", "circle", "dense_circle"] {
        let of_kind: Vec<&CrowdStats> = stats
            .iter()
            .zip(&scenarios)
            .filter(|(_, s)| s.kind == kind)
            .map(|(st, _)| st)
            .collect();
        let worst = of_kind
            .iter()
            .map(|s| s.max_overlap)
            .fold(f64::NEG_INFINITY, f64::max);
        let worst_feasible = of_kind
            .iter()
            .map(|s| s.max_overlap_feasible)
            .fold(f64::NEG_INFINITY, f64::max);
        let bad = of_kind.iter().filter(|s| s.max_overlap > 1e-3).count();
        let bad_without_lp3 = of_kind
            .iter()
            .filter(|s| s.max_overlap > 1e-3 && s.infeasible_solves == 0)
            .count();
        let lp3 = of_kind.iter().filter(|s| s.infeasible_solves > 0).count();
        lines.push(format!(
            "| {kind} | {} | {lp3} | {bad} | {worst:.4} | {worst_feasible:.1e} | {bad_without_lp3} |",
            of_kind.len()
        ));
        // ORCA's guarantee: a step in which both agents of a pair found a feasible
        // velocity never brings two separated agents into contact (closest approach
        // within the step, all 1000 episodes).
        assert!(
            worst_feasible <= 1e-9,
            "{kind}: overlap {worst_feasible} after a feasible step"
        );
        // So an episode whose solves were all feasible has no overlap at all.
        assert_eq!(bad_without_lp3, 0, "{kind}");
    }
    eprintln!(
        "| family | episodes | episodes with LP3 | overlap > 1e-3 m | worst overlap (m) | worst after feasible steps (m) | overlap > 1e-3 m without LP3 |"
    );
    eprintln!("| --- | --- | --- | --- | --- | --- | --- |");
    for l in lines {
        eprintln!("{l}");
    }
    let arrived: usize = stats.iter().map(|s| s.arrived).sum();
    let agents: usize = scenarios.iter().map(|s| s.humans.len()).sum();
    eprintln!("{arrived}/{agents} agents arrived");
    // The crowds do move: most agents reach their goals.
    assert!(arrived as f64 > 0.8 * agents as f64, "{arrived}/{agents}");
}
