//! One-step ORCA against fixtures produced by the reference library RVO2 2.0
//! itself (see `tests/fixtures/rvo2/README.md` for their provenance).
use serde_json::Value;
use sicnav_sim::step_io::{parse_step_input, run_step};
use std::path::PathBuf;

const TOL: f64 = 1e-4;

fn fixture_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../tests/fixtures/rvo2")
}

/// Runs every case of one fixture file; returns (cases, largest error).
fn check(category: &str) -> (usize, f64) {
    let path = fixture_dir().join(format!("{category}.json"));
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path:?}: {e}"));
    let doc: Value = serde_json::from_str(&text).unwrap();
    let cases = doc["cases"].as_array().unwrap();
    assert!(!cases.is_empty());
    let mut worst = 0.0f64;
    let mut failures = Vec::new();
    for c in cases {
        let name = c["name"].as_str().unwrap();
        let input = parse_step_input(&c["input"].to_string()).unwrap();
        let out = run_step(&input);
        for (key, got) in [
            ("velocities", &out.velocities),
            ("positions", &out.positions),
        ] {
            let exp = c["expected"][key].as_array().unwrap();
            assert_eq!(exp.len(), got.len(), "{name}");
            for (i, (e, g)) in exp.iter().zip(got.iter()).enumerate() {
                for d in 0..2 {
                    let err = (e[d].as_f64().unwrap() - g[d]).abs();
                    worst = worst.max(err);
                    if err.is_nan() || err > TOL {
                        failures.push(format!(
                            "{name} {key}[{i}][{d}]: rvo2 {} ours {}",
                            e[d], g[d]
                        ));
                    }
                }
            }
        }
    }
    assert!(
        failures.is_empty(),
        "{category}: {} mismatches:\n{}",
        failures.len(),
        failures.join("\n")
    );
    (cases.len(), worst)
}

/// Each category must exercise the RVO2 branches it is named after.
fn branch_total(category: &str, branch: &str) -> u64 {
    let path = fixture_dir().join(format!("{category}.json"));
    let doc: Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    doc["branch_totals"][branch].as_u64().unwrap_or(0)
}

#[test]
fn random_crowds_match_rvo2() {
    let (n, worst) = check("random_crowds");
    assert!(n >= 40);
    assert!(branch_total("random_crowds", "agent_left_leg") > 0);
    eprintln!("random_crowds: {n} cases, max error {worst:e}");
}

#[test]
fn head_on_pairs_match_rvo2() {
    let (n, worst) = check("head_on");
    eprintln!("head_on: {n} cases, max error {worst:e}");
}

#[test]
fn overlapping_agents_match_rvo2() {
    let (n, worst) = check("overlapping");
    assert!(branch_total("overlapping", "agent_collision") > 0);
    eprintln!("overlapping: {n} cases, max error {worst:e}");
}

#[test]
fn agents_touching_segments_match_rvo2() {
    let (n, worst) = check("touching_segments");
    for b in [
        "obst_collide_segment",
        "obst_collide_left_vertex",
        "obst_collide_right_vertex",
    ] {
        assert!(branch_total("touching_segments", b) > 0, "{b}");
    }
    eprintln!("touching_segments: {n} cases, max error {worst:e}");
}

#[test]
fn dense_infeasible_crowds_match_rvo2() {
    let (n, worst) = check("infeasible_lp3");
    assert!(branch_total("infeasible_lp3", "linear_program3") > 0);
    eprintln!("infeasible_lp3: {n} cases, max error {worst:e}");
}

#[test]
fn obstacles_match_rvo2() {
    let (n, worst) = check("obstacles");
    for b in [
        "obst_oblique_left",
        "obst_oblique_right",
        "obst_left_cutoff_circle",
        "obst_right_cutoff_circle",
        "obst_cutoff_line",
        "obst_left_leg",
        "obst_right_leg",
        "obst_left_leg_foreign",
        "obst_right_leg_foreign",
        "obst_already_covered",
    ] {
        let total = branch_total("obstacles", b) + branch_total("touching_segments", b);
        assert!(total > 0, "{b}");
    }
    eprintln!("obstacles: {n} cases, max error {worst:e}");
}

/// Multi-step trajectories: after the first step (given preferred velocities),
/// each agent's preferred velocity points at its goal at its preferred speed
/// (slowed to arrive within a step), as `world::human_pref` does; RVO2's agent
/// kd-tree keeps its order across steps (crowds of 12-40 agents use inner nodes).
#[test]
fn multi_step_trajectories_match_rvo2() {
    use sicnav_sim::crowd::Crowd;
    use sicnav_sim::world::human_pref;
    let path = fixture_dir().join("multi_step.json");
    let doc: Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    let mut worst = 0.0f64;
    let cases = doc["cases"].as_array().unwrap();
    for c in cases {
        let name = c["name"].as_str().unwrap();
        let input = parse_step_input(&c["input"].to_string()).unwrap();
        let steps = c["input"]["steps"].as_u64().unwrap() as usize;
        let goals: Vec<[f64; 2]> = serde_json::from_value(c["input"]["goals"].clone()).unwrap();
        let speeds: Vec<f64> = serde_json::from_value(c["input"]["pref_speeds"].clone()).unwrap();
        let mut crowd = Crowd::new(input.time_step, input.agents.clone(), &input.obstacles);
        for s in 0..steps {
            if s > 0 {
                for (k, a) in crowd.agents.iter_mut().enumerate() {
                    a.pref_velocity = human_pref(a.position, goals[k], speeds[k], input.time_step);
                }
            }
            crowd.step();
        }
        let exp = c["expected"]["positions"].as_array().unwrap();
        for (e, a) in exp.iter().zip(&crowd.agents) {
            for d in 0..2 {
                let err = (e[d].as_f64().unwrap() - a.position[d]).abs();
                worst = worst.max(err);
                assert!(err <= TOL, "{name}: rvo2 {e} ours {:?}", a.position);
            }
        }
    }
    assert!(branch_total("multi_step", "linear_program3") > 0);
    eprintln!("multi_step: {} cases, max error {worst:e}", cases.len());
}
