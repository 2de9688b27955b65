//! Scenario tests in the spirit of RVO2's examples (circle crossing, a
//! corridor), with the reference planners of this crate.
use sicnav_core::nav::Planner;
use sicnav_sim::bench::{run_bench, BenchConfig, Method};
use sicnav_sim::planners::{builtin, dwa::DwaPlanner, orca::OrcaPlanner};
use sicnav_sim::scenario::{Scenario, ScenarioKind};
use sicnav_sim::world::{run_episode, WorldConfig};

fn empty_corridor() -> Scenario {
    let mut s = ScenarioKind::Corridor.generate(0, 0);
    s.humans.clear();
    s
}

/// Shortest time under the limits of the model (`v+ = v_cmd`, steps of at
/// most 0.5 m/s^2 * 0.25 s per period, at most 0.95 m/s): success when within
/// the robot radius (0.25 m) of the goal 8 m away.
fn min_time() -> f64 {
    let (dt, dv, vmax, d) = (0.25, 0.5 * 0.25, 0.95, 8.0 - 0.25);
    let (mut t, mut x, mut v) = (0.0, 0.0, 0.0f64);
    loop {
        v = (v + dv).min(vmax);
        if x + v * dt >= d {
            return t + (d - x) / v;
        }
        x += v * dt;
        t += dt;
    }
}

#[test]
fn empty_corridor_is_driven_at_full_speed() {
    let cfg = WorldConfig::default();
    let planners: Vec<Box<dyn Planner>> = vec![
        Box::new(OrcaPlanner::default()),
        Box::new(DwaPlanner::default()),
    ];
    for mut p in planners {
        let (m, trace) = run_episode(&empty_corridor(), p.as_mut(), &cfg, 0.0, 1, true);
        assert!(m.success, "{}", p.name());
        let t = m.nav_time.unwrap();
        // The control period quantises acceleration: at most a few periods slower.
        assert!(
            t >= min_time() - 1e-9 && t < min_time() + 1.0,
            "{}: {t} vs {}",
            p.name(),
            min_time()
        );
        assert_eq!(m.human_collisions + m.wall_collisions, 0);
        assert_eq!(m.freezing_instances, 0, "{}", p.name());
        assert!((m.path_length - 7.75).abs() < 0.3, "{}", p.name());
        let tr = trace.unwrap();
        assert_eq!(tr.robot.len(), tr.humans.len());
        // The robot stays in the corridor.
        assert!(tr.robot.iter().all(|p| p[0].abs() < 0.875 - 0.25));
    }
}

#[test]
fn limits_hold_along_the_way() {
    // Speeds never exceed the model limits whatever the planner asks.
    let cfg = WorldConfig::default();
    let s = ScenarioKind::Circle.generate(3, 1);
    let mut p = OrcaPlanner::default();
    let (_, trace) = run_episode(&s, &mut p, &cfg, 0.0, 1, true);
    let tr = trace.unwrap();
    let r = &cfg.robot;
    let dt = cfg.control_dt;
    let mut prev = [0.0, 0.0];
    for c in &tr.commands {
        assert!(c[0] <= r.v_max + 1e-12 && c[0] >= r.v_min - 1e-12);
        assert!(c[1].abs() <= r.omega_max + 1e-12);
        assert!(c[0] - prev[0] <= r.accel_max * dt + 1e-12);
        assert!(prev[0] - c[0] <= r.decel_max * dt + 1e-12);
        assert!((c[1] - prev[1]).abs() <= r.omega_dot_max * dt + 1e-12);
        prev = *c;
    }
    for w in tr.robot.windows(2) {
        let d = ((w[1][0] - w[0][0]).powi(2) + (w[1][1] - w[0][1]).powi(2)).sqrt();
        assert!(d <= r.v_max * dt + 1e-9);
    }
}

fn bench(kind: ScenarioKind, n: usize) -> sicnav_sim::bench::BenchResult {
    let methods: Vec<Method> = ["orca", "dwa"]
        .iter()
        .map(|m| Method {
            name: m.to_string(),
            factory: builtin(m).unwrap(),
        })
        .collect();
    let cfg = BenchConfig {
        kind,
        scenarios: n,
        noise: vec![0.0],
        seed: 42,
        traced: 0,
        ..BenchConfig::default()
    };
    run_bench(&cfg, &methods, false).unwrap()
}

#[test]
fn circle_crossing_like_rvo2_example() {
    let res = bench(ScenarioKind::Circle, 24);
    for a in &res.aggregates {
        // Open space, 5 humans: both references get through every time and
        // (almost) never touch anyone.
        assert_eq!(a.success_rate, 1.0, "{}", a.method);
        assert!(
            a.episodes_with_human_collision <= 3,
            "{}: {}",
            a.method,
            a.episodes_with_human_collision
        );
        assert_eq!(a.wall_collisions.mean, 0.0);
        assert!(a.nav_time.mean < 14.0, "{}", a.method);
    }
}

#[test]
fn corridor_episodes_are_deterministic_and_complete() {
    let a = bench(ScenarioKind::Corridor, 6);
    let b = bench(ScenarioKind::Corridor, 6);
    assert_eq!(a.episodes.len(), 12);
    for (x, y) in a.episodes.iter().zip(&b.episodes) {
        // Same seeds, same results (solve times aside).
        assert_eq!(
            (x.success, x.nav_time, x.human_collisions, x.wall_collisions),
            (y.success, y.nav_time, y.human_collisions, y.wall_collisions)
        );
        assert_eq!(x.path_length, y.path_length);
    }
    for e in &a.episodes {
        assert!(e.cycles > 0 && e.cycles <= 120);
        assert!(e.path_length.is_finite() && e.min_human_clearance.is_finite());
        if e.success {
            assert!(e.final_goal_distance <= 0.25 + 1e-9);
        } else {
            assert_eq!(e.cycles, 120);
        }
    }
    // The ORCA robot keeps its wall lines: no wall contact at noise 0.
    let orca = a.aggregates.iter().find(|g| g.method == "orca").unwrap();
    assert_eq!(orca.wall_collisions.mean, 0.0);
}

#[test]
fn noise_changes_only_what_the_planner_sees() {
    // With noise the truth still starts identical and the run stays finite.
    let cfg = WorldConfig::default();
    let s = ScenarioKind::Doorway.generate(5, 2);
    let mut p = DwaPlanner::default();
    let (clean, _) = run_episode(&s, &mut p, &cfg, 0.0, 9, false);
    let (noisy, _) = run_episode(&s, &mut p, &cfg, 0.2, 9, false);
    let (noisy2, _) = run_episode(&s, &mut p, &cfg, 0.2, 9, false);
    assert_eq!(
        noisy.path_length, noisy2.path_length,
        "same noise seed, same episode"
    );
    assert!(clean.path_length.is_finite() && noisy.path_length.is_finite());
    assert_ne!(clean.path_length, noisy.path_length);
}

#[test]
fn an_episode_replayed_from_its_commands_meets_the_same_contacts() {
    // the world is deterministic given the applied commands: the oracle's
    // what-if searches start from replayed states
    let cfg = WorldConfig::default();
    let (mut contacts, mut episodes_with) = (0, 0);
    for i in 0..12 {
        let s = ScenarioKind::Corridor.generate(0, i);
        let mut p = DwaPlanner::default();
        let (m, trace) = run_episode(&s, &mut p, &cfg, 0.0, i as u64, true);
        let tr = trace.expect("trace");
        let rp = sicnav_sim::oracle::replay(&s, &cfg, &tr.commands);
        assert_eq!(rp.onsets.len(), m.human_collisions as usize, "scenario {i}");
        assert_eq!(rp.worlds.len(), tr.commands.len());
        if !m.success {
            let end = tr.robot.last().expect("robot");
            assert_eq!([rp.end.state.x, rp.end.state.y], [end[0], end[1]]);
        }
        contacts += m.human_collisions;
        episodes_with += usize::from(m.human_collisions > 0);
    }
    // the check is not vacuous: DWA touches humans in this corridor
    assert!(contacts > 0 && episodes_with > 0);
}
