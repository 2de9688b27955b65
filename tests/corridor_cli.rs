//! Smoke test of `sicnav corridor --quick`: it runs, writes every output, and
//! an unavailable or unknown method fails cleanly.
use std::process::Command;

fn sicnav() -> Command {
    Command::new(env!("CARGO_BIN_EXE_sicnav"))
}

/// Runs `sicnav corridor ARGS --no-progress --out OUT` and asserts it
/// succeeded (printing its stderr otherwise).
fn corridor_ok(args: &[&str], out: &std::path::Path) -> std::process::Output {
    let st = sicnav()
        .arg("corridor")
        .args(args)
        .args(["--no-progress", "--out"])
        .arg(out)
        .output()
        .unwrap();
    assert!(
        st.status.success(),
        "{}",
        String::from_utf8_lossy(&st.stderr)
    );
    st
}

/// `OUT/summary.csv` of a run: its header and rows, each split at the commas.
struct Summary {
    header: Vec<String>,
    rows: Vec<Vec<String>>,
}

impl Summary {
    fn read(out: &std::path::Path) -> Summary {
        let csv = std::fs::read_to_string(out.join("summary.csv")).unwrap();
        let mut lines = csv
            .lines()
            .map(|l| l.split(',').map(String::from).collect::<Vec<_>>());
        let header = lines.next().expect("a header line");
        Summary {
            header,
            rows: lines.collect(),
        }
    }

    /// The index of column `name` (panics naming it when it is absent).
    fn col(&self, name: &str) -> usize {
        self.header
            .iter()
            .position(|h| h == name)
            .unwrap_or_else(|| panic!("{name} not in {:?}", self.header))
    }

    /// Column `name`'s value in every row.
    fn column(&self, name: &str) -> Vec<&str> {
        let c = self.col(name);
        self.rows.iter().map(|r| r[c].as_str()).collect()
    }
}

/// Runs `sicnav corridor --quick --no-progress ARGS --out <a scratch folder>`
/// and asserts it was refused with exit code 2; returns its stderr.
fn corridor_refused(args: &[&str]) -> String {
    let st = sicnav()
        .args(["corridor", "--quick", "--no-progress"])
        .args(args)
        .arg("--out")
        .arg(std::env::temp_dir().join("sicnav_corridor_cli_bad"))
        .output()
        .unwrap();
    assert_eq!(st.status.code(), Some(2), "{args:?}");
    String::from_utf8_lossy(&st.stderr).into_owned()
}

#[test]
fn quick_run_writes_all_outputs() {
    let out = std::env::temp_dir().join(format!("sicnav_corridor_cli_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    corridor_ok(
        &["--quick", "--methods", "orca,dwa", "--scenarios", "3"],
        &out,
    );
    for f in ["summary.md", "summary.csv", "episodes.jsonl", "figure.png"] {
        let p = out.join(f);
        assert!(
            p.metadata().map(|m| m.len() > 0).unwrap_or(false),
            "{f} missing"
        );
    }
    let summary = Summary::read(&out);
    for col in [
        "method",
        "noise_std",
        "episodes",
        "success_rate",
        "nav_time_mean",
        "freezing_mean",
        "human_collisions_mean",
        "wall_collisions_mean",
    ] {
        summary.col(col);
    }
    // 2 methods x 2 noise levels (--quick), 3 scenarios each.
    assert_eq!(summary.rows.len(), 4);
    let jsonl = std::fs::read_to_string(out.join("episodes.jsonl")).unwrap();
    assert_eq!(jsonl.lines().count(), 12);
    for l in jsonl.lines() {
        let v: serde_json::Value = serde_json::from_str(l).unwrap();
        assert!(v["success"].is_boolean() && v["method"].is_string());
    }
    let pngs = std::fs::read_dir(&out)
        .unwrap()
        .filter(|e| {
            let n = e.as_ref().unwrap().file_name().into_string().unwrap();
            n.starts_with("trajectory_") && n.ends_with(".png")
        })
        .count();
    assert_eq!(pngs, 2 * 3);
    let png = std::fs::read(out.join("figure.png")).unwrap();
    assert_eq!(&png[1..4], b"PNG");
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn bad_methods_fail_with_a_message() {
    for (m, needle) in [("nosuch", "unknown method"), ("", "unknown method")] {
        assert!(corridor_refused(&["--methods", m]).contains(needle), "{m}");
    }
    corridor_refused(&["--noise", "-1"]);
}

/// `--observation tracker`: the humans reach the planner through simulated
/// detections and the tracker; the run writes the usual outputs with an
/// `observation` column and finite metrics.
#[test]
fn tracker_observation_runs_with_finite_metrics() {
    let out = std::env::temp_dir().join(format!("sicnav_corridor_trk_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    corridor_ok(
        &[
            "--quick",
            "--observation",
            "tracker,additive",
            "--methods",
            "orca,cvmm",
            "--scenarios",
            "3",
            "--noise",
            "0",
            "--traced",
            "1",
        ],
        &out,
    );
    let summary = Summary::read(&out);
    let col = |name: &str| summary.col(name);
    let rows = &summary.rows;
    // 2 methods x 2 observation modes x 1 noise level.
    assert_eq!(rows.len(), 4);
    let tracker: Vec<&Vec<String>> = rows
        .iter()
        .filter(|r| r[col("observation")] == "tracker")
        .collect();
    assert_eq!(tracker.len(), 2);
    for r in &tracker {
        assert_eq!(r[col("episodes")], "3");
        for c in [
            "success_rate",
            "freezing_mean",
            "human_collisions_mean",
            "wall_collisions_mean",
            "min_human_clearance_mean",
            "observed_humans_mean",
            "observed_ids_mean",
        ] {
            let v: f64 = r[col(c)].parse().unwrap_or(f64::NAN);
            assert!(v.is_finite() && v >= -1.0, "{c} = {}", r[col(c)]);
        }
        // Tracks, not the truth: at the first cycles there is none, so fewer
        // than the scenario's 3 humans on average.
        let seen: f64 = r[col("observed_humans_mean")].parse().unwrap();
        assert!(seen > 0.5 && seen < 3.0, "{seen}");
    }
    let additive_seen: f64 = rows
        .iter()
        .find(|r| r[col("observation")] == "additive")
        .unwrap()[col("observed_humans_mean")]
    .parse()
    .unwrap();
    assert_eq!(additive_seen, 3.0);
    let jsonl = std::fs::read_to_string(out.join("episodes.jsonl")).unwrap();
    assert_eq!(jsonl.lines().count(), 12);
    let n_tracker = jsonl
        .lines()
        .map(|l| serde_json::from_str::<serde_json::Value>(l).unwrap())
        .filter(|v| v["observation"] == "tracker")
        .inspect(|v| assert!(v["path_length"].as_f64().unwrap().is_finite()))
        .count();
    assert_eq!(n_tracker, 6);
    assert!(out.join("trajectory_orca_tracker_corridor_0.png").exists());
    assert!(out.join("trajectory_orca_corridor_0.png").exists());
    let _ = std::fs::remove_dir_all(&out);
    // An unknown mode fails cleanly.
    assert!(corridor_refused(&["--observation", "oracle"]).contains("unknown observation"));
}

/// `additive:<parts>` modes, `ekf` and `tracker+ekf` run beside the full
/// one, each its own rows, named canonically; an unknown part is refused.
#[test]
fn noise_on_some_parts_is_an_observation_mode() {
    let out = std::env::temp_dir().join(format!("sicnav_corridor_parts_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    corridor_ok(
        &[
            "--quick",
            "--observation",
            "additive,additive:walls+robot,additive:human-velocities,ekf,tracker+ekf",
            "--methods",
            "orca",
            "--scenarios",
            "2",
            "--noise",
            "0.1",
            "--traced",
            "1",
        ],
        &out,
    );
    assert_eq!(
        Summary::read(&out).column("observation"),
        [
            "additive",
            "additive:robot+walls",
            "additive:human-velocities",
            "ekf",
            "tracker+ekf"
        ]
    );
    assert!(out
        .join("trajectory_orca_additive-robot-walls_corridor_0.png")
        .exists());
    let _ = std::fs::remove_dir_all(&out);
    let err = corridor_refused(&["--observation", "additive:humans"]);
    assert!(err.contains("unknown noise target `humans`"), "{err}");
}

/// `--solid-walls` runs and reports the audit's wall columns.
#[test]
fn solid_walls_flag_runs() {
    let out = std::env::temp_dir().join(format!("sicnav_corridor_solid_{}", std::process::id()));
    corridor_ok(
        &[
            "--quick",
            "--methods",
            "dwa",
            "--scenarios",
            "2",
            "--traced",
            "0",
            "--solid-walls",
        ],
        &out,
    );
    let summary = Summary::read(&out);
    for col in [
        "wall_blocks_mean",
        "episodes_with_wall_crossing",
        "contact_events_mean",
        "contact_events_at_instants_mean",
    ] {
        summary.col(col);
    }
    assert_eq!(summary.column("episodes_with_wall_crossing")[0], "0");
    let _ = std::fs::remove_dir_all(&out);
}

/// `--deadline off` runs the MPC methods without a solver deadline (the
/// result no longer depends on the machine's speed: two runs agree in every
/// outcome column); a bad value is refused.
#[test]
fn deadline_off_runs_reproducibly_and_bad_values_are_refused() {
    let run = |tag: &str| {
        let out = std::env::temp_dir().join(format!(
            "sicnav_corridor_deadline_{tag}_{}",
            std::process::id()
        ));
        let st = corridor_ok(
            &[
                "--methods",
                "sicnav",
                "--scenarios",
                "2",
                "--noise",
                "0",
                "--traced",
                "0",
                "--deadline",
                "off",
            ],
            &out,
        );
        assert!(String::from_utf8_lossy(&st.stderr).contains("deadline off"));
        let summary = Summary::read(&out);
        // the outcome columns (not the solve times)
        [
            "success_rate",
            "nav_time_mean",
            "freezing_mean",
            "human_collisions_mean",
            "wall_collisions_mean",
        ]
        .iter()
        .map(|c| summary.rows[0][summary.col(c)].clone())
        .collect::<Vec<_>>()
    };
    assert_eq!(run("a"), run("b"));
    for bad in ["0", "-0.1", "never"] {
        let deadline = format!("--deadline={bad}");
        assert!(
            corridor_refused(&["--methods", "dwa", &deadline]).contains("--deadline"),
            "{bad}"
        );
    }
}

/// A generated model by its name is a method (`--methods sicnav_h1_k8`): it
/// runs under that name; an unknown name lists the generated models.
#[test]
fn a_generated_model_is_a_method() {
    let out =
        std::env::temp_dir().join(format!("sicnav_corridor_cli_model_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    corridor_ok(
        &[
            "--quick",
            "--methods",
            "sicnav_h1_k8",
            "--scenarios",
            "2",
            "--noise",
            "0",
            "--traced",
            "0",
            "--deadline",
            "off",
        ],
        &out,
    );
    let csv = std::fs::read_to_string(out.join("summary.csv")).unwrap();
    let rows: Vec<&str> = csv.lines().skip(1).collect();
    assert_eq!(rows.len(), 1, "{csv}");
    assert!(rows[0].starts_with("sicnav_h1_k8,0,"), "{}", rows[0]);
    let _ = std::fs::remove_dir_all(&out);
    let err = corridor_refused(&["--methods", "sicnav_h9_k8"]);
    assert!(err.contains("unknown method `sicnav_h9_k8`"), "{err}");
    assert!(
        err.contains("sicnav_h2_k8") && err.contains("cvmm_k8"),
        "{err}"
    );
}
