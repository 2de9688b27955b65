//! `sicnav orca-step` through the binary: the RVO2 fixtures, and the error
//! contract (one-line stderr naming the field, exit 2, nothing on stdout).
use serde_json::Value;
use std::io::Write;
use std::process::{Command, Stdio};

fn run(input: &str) -> (Option<i32>, String, String) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_sicnav"))
        .arg("orca-step")
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn sicnav");
    child
        .stdin
        .take()
        .unwrap()
        .write_all(input.as_bytes())
        .unwrap();
    let out = child.wait_with_output().unwrap();
    (
        out.status.code(),
        String::from_utf8(out.stdout).unwrap(),
        String::from_utf8(out.stderr).unwrap(),
    )
}

#[test]
fn cli_matches_rvo2_fixtures() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/rvo2");
    let mut n = 0;
    for cat in [
        "random_crowds",
        "head_on",
        "overlapping",
        "touching_segments",
        "infeasible_lp3",
        "obstacles",
    ] {
        let doc: Value = serde_json::from_str(
            &std::fs::read_to_string(dir.join(format!("{cat}.json"))).unwrap(),
        )
        .unwrap();
        // Every fifth case through the binary (the library test checks all of them).
        for c in doc["cases"].as_array().unwrap().iter().step_by(5) {
            let (code, stdout, stderr) = run(&c["input"].to_string());
            assert_eq!(code, Some(0), "{}: {stderr}", c["name"]);
            let got: Value = serde_json::from_str(&stdout).unwrap();
            for key in ["velocities", "positions"] {
                let e = c["expected"][key].as_array().unwrap();
                let g = got[key].as_array().unwrap();
                assert_eq!(e.len(), g.len());
                for (a, b) in e.iter().zip(g) {
                    for d in 0..2 {
                        let err = (a[d].as_f64().unwrap() - b[d].as_f64().unwrap()).abs();
                        assert!(err <= 1e-4, "{} {key}: {a} vs {b}", c["name"]);
                    }
                }
            }
            n += 1;
        }
    }
    assert!(n >= 40);
}

#[test]
fn cli_error_contract() {
    let good = r#"{"time_step": 0.25, "neighbor_dist": 15.0, "max_neighbors": 10,
        "agents": [{"position": [0, 0], "velocity": [0, 0], "pref_velocity": [1, 0],
                    "radius": 0.3, "max_speed": 1.5, "time_horizon": 2.0, "time_horizon_obst": 0.5}]}"#;
    let (code, stdout, _) = run(good);
    assert_eq!(code, Some(0));
    assert!(stdout.contains("velocities"));
    let bad = [
        ("not json", "document"),
        (
            &good.replace("\"time_step\": 0.25", "\"time_step\": -1"),
            "time_step",
        ),
        (
            &good.replace("\"radius\": 0.3", "\"radius\": 0"),
            "agents[0].radius",
        ),
        (
            &good.replace("\"max_speed\": 1.5", "\"max_speed\": \"fast\""),
            "agents[0].max_speed",
        ),
        (
            &good.replace("\"time_horizon\": 2.0", "\"time_horizon\": 0"),
            "agents[0].time_horizon",
        ),
        (
            &good.replace("\"pref_velocity\": [1, 0]", "\"pref_velocity\": [1]"),
            "agents[0].pref_velocity",
        ),
        (
            &good.replace(", \"max_neighbors\": 10", ""),
            "max_neighbors",
        ),
    ];
    for (doc, field) in bad {
        let (code, stdout, stderr) = run(doc);
        assert_eq!(code, Some(2), "{doc}");
        assert!(stdout.is_empty(), "{doc}");
        assert_eq!(stderr.trim_end().lines().count(), 1, "{stderr}");
        assert!(stderr.contains(field), "{field} not in {stderr}");
    }
}

#[test]
fn cli_accepts_awkward_crowds() {
    // Overlapping agents, an agent touching a segment, a zero preferred velocity, a zero-length segment.
    let doc = r#"{"time_step": 0.25, "neighbor_dist": 15.0, "max_neighbors": 10,
        "agents": [{"position": [0, 0], "velocity": [0, 0], "pref_velocity": [0, 0],
                    "radius": 0.3, "max_speed": 1.5, "time_horizon": 2.0, "time_horizon_obst": 0.5},
                   {"position": [0.2, 0], "velocity": [0, 0], "pref_velocity": [1, 0],
                    "radius": 0.3, "max_speed": 1.5, "time_horizon": 2.0, "time_horizon_obst": 0.5}],
        "obstacles": [[[-1, 0.25], [1, 0.25]], [[0.5, -0.5], [0.5, -0.5]]]}"#;
    let (code, stdout, stderr) = run(doc);
    assert_eq!(code, Some(0), "{stderr}");
    let got: Value = serde_json::from_str(&stdout).unwrap();
    for v in got["velocities"]
        .as_array()
        .unwrap()
        .iter()
        .chain(got["positions"].as_array().unwrap())
    {
        assert!(v[0].as_f64().unwrap().is_finite() && v[1].as_f64().unwrap().is_finite());
    }
}
