//! `sicnav solve`: the interfaces.md contract.
use serde_json::Value;
use std::io::Write;
use std::process::{Command, Stdio};

const SCENARIO: &str = r#"{"robot": {"position": [0, 0], "heading": 1.57, "speed": 0.5, "angular_rate": 0.0,
           "accel": 0.0, "angular_accel": 0.0, "radius": 0.25},
 "goal": [0, 6],
 "reference_path": [[0, 0], [0, 6]],
 "humans": [{"id": 7, "position": [0.2, 3], "velocity": [0, -1], "radius": 0.3},
            {"id": 9, "position": [40, 3], "velocity": [0, -1], "radius": 0.3}],
 "segments": [[[-0.875, -5], [-0.875, 5]], [[0.875, -5], [0.875, 5]]]}"#;

fn solve(model: &str, input: &str) -> (i32, String, String) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_sicnav"))
        .args(["solve", "--model", model, "--scenario", "-"])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    child
        .stdin
        .take()
        .unwrap()
        .write_all(input.as_bytes())
        .unwrap();
    let out = child.wait_with_output().unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into(),
        String::from_utf8_lossy(&out.stderr).into(),
    )
}

#[test]
fn solution_document_has_the_contracted_shape() {
    for model in ["cvmm_k8", "sicnav_h2_k8"] {
        let (code, out, err) = solve(model, SCENARIO);
        assert_eq!(code, 0, "{err}");
        let d: Value = serde_json::from_str(&out).unwrap();
        let k = 8;
        assert_eq!(d["model"], model);
        assert_eq!(d["solver"], "sicnav");
        assert!([
            "converged",
            "max_iterations",
            "deadline",
            "numerical_failure",
            "fallback"
        ]
        .contains(&d["status"].as_str().unwrap()));
        for f in [
            "iterations",
            "solve_time_s",
            "objective",
            "soft_violation",
            "dt",
        ] {
            assert!(d[f].is_number(), "{f}");
        }
        for f in ["primal", "dual", "complementarity"] {
            assert!(d["residuals"][f].is_number(), "residuals.{f}");
        }
        assert_eq!(d["command"].as_array().unwrap().len(), 2);
        assert_eq!(d["robot_plan"].as_array().unwrap().len(), k + 1);
        assert_eq!(d["robot_plan"][0].as_array().unwrap().len(), 7);
        assert_eq!(d["robot_inputs"].as_array().unwrap().len(), k);
        for f in [
            "time_horizon",
            "time_horizon_obst",
            "responsibility",
            "slack_weight",
            "robot_radius",
        ] {
            assert!(d["orca"][f].is_number(), "orca.{f}");
        }
        assert_eq!(d["segments_used"].as_array().unwrap().len(), 2);
        let hs = d["humans"].as_array().unwrap();
        assert_eq!(hs.len(), 2, "every input human appears once");
        assert_eq!(hs[0]["id"], 7);
        assert_eq!(hs[1]["id"], 9);
        assert_eq!(hs[1]["role"], "ignored", "40 m away is out of range");
        assert!(hs[1]["states"].as_array().unwrap().is_empty());
        let role = hs[0]["role"].as_str().unwrap();
        assert_eq!(role, if model == "cvmm_k8" { "cv" } else { "orca" });
        let st = hs[0]["states"].as_array().unwrap();
        assert_eq!(st.len(), k + 1);
        assert_eq!(
            st[0][0].as_f64().unwrap(),
            0.2,
            "states[0] is the observation"
        );
        if role == "orca" {
            assert_eq!(hs[0]["pref_velocities"].as_array().unwrap().len(), k);
            let m = hs[0]["multipliers"].as_array().unwrap();
            assert_eq!(m.len(), k);
            // robot, the other orca slot (unused), each of the 2 segments
            // used, speed, xi
            assert_eq!(m[0].as_array().unwrap().len(), 2 + 2 + 2);
        }
    }
}

#[test]
fn malformed_scenarios_are_one_line_errors_with_exit_2() {
    let cases = [
        ("{not json", "document"),
        (
            &SCENARIO.replace("\"radius\": 0.25", "\"radius\": -0.25") as &str,
            "robot.radius",
        ),
        (&SCENARIO.replace("\"goal\": [0, 6],", ""), "goal"),
        // a number out of f64 range: serde_json reports the line and column
        (
            &SCENARIO.replace(
                "\"id\": 7, \"position\": [0.2, 3]",
                "\"id\": 7, \"position\": [0.2, 1e999]",
            ),
            "line 5",
        ),
    ];
    for (input, field) in cases {
        let (code, out, err) = solve("sicnav_h2_k8", input);
        assert_eq!(code, 2, "{field}: {err}");
        assert!(out.is_empty());
        assert_eq!(err.trim_end().lines().count(), 1, "{err}");
        assert!(err.contains(field) || field == "document", "{field}: {err}");
    }
    let (code, _, err) = solve("no_such_model", SCENARIO);
    assert_eq!(code, 2);
    assert!(err.contains("unknown model"));
}

#[test]
fn awkward_but_valid_input_gets_an_answer() {
    // a human overlapping the robot, a point obstacle, a robot past its goal
    let s = SCENARIO
        .replace("[0.2, 3]", "[0.1, 0.1]")
        .replace("[[-0.875, -5], [-0.875, 5]]", "[[0.5, 0.5], [0.5, 0.5]]")
        .replace("\"goal\": [0, 6]", "\"goal\": [0, -1]");
    let (code, out, err) = solve("sicnav_h2_k8", &s);
    assert_eq!(code, 0, "{err}");
    let d: Value = serde_json::from_str(&out).unwrap();
    let c = d["command"].as_array().unwrap();
    assert!(c.iter().all(|v| v.as_f64().unwrap().is_finite()));
}
