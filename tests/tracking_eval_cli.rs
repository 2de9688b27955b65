//! `sicnav eval-tracking`: the JSON contract, argument errors and the plot.
use std::process::Command;

fn sicnav() -> Command {
    Command::new(env!("CARGO_BIN_EXE_sicnav"))
}

#[test]
fn json_has_the_documented_fields() {
    let out = sicnav()
        .args(["eval-tracking", "--seed", "3", "--duration", "20", "--json"])
        .output()
        .expect("runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("one JSON document");
    for k in [
        "mota",
        "id_switches",
        "track_frames",
        "position_rmse",
        "velocity_rmse",
    ] {
        assert!(v.get(k).is_some(), "missing {k}: {v}");
    }
    assert!(v["mota"].as_f64().unwrap() > 0.8, "{v}");
    assert!(v["track_frames"].as_u64().unwrap() > 1000, "{v}");
    assert!(v["id_switches"].is_u64());
    // Deterministic for a seed.
    let again = sicnav()
        .args(["eval-tracking", "--seed", "3", "--duration", "20", "--json"])
        .output()
        .unwrap();
    assert_eq!(out.stdout, again.stdout);
}

#[test]
fn truth_sources_differ_and_report_themselves() {
    let run = |truth: &str| -> serde_json::Value {
        let out = sicnav()
            .args([
                "eval-tracking",
                "--duration",
                "15",
                "--json",
                "--truth",
                truth,
            ])
            .output()
            .expect("runs");
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        serde_json::from_slice(&out.stdout).expect("one JSON document")
    };
    let (orca, scripted) = (run("orca"), run("scripted"));
    assert_eq!(orca["truth"], "orca");
    assert_eq!(scripted["truth"], "scripted");
    assert_ne!(orca["velocity_rmse"], scripted["velocity_rmse"]);
    // ORCA is the default.
    let out = sicnav()
        .args(["eval-tracking", "--duration", "15", "--json"])
        .output()
        .unwrap();
    let default: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(default, orca);
}

#[test]
fn bad_arguments_exit_2() {
    for args in [
        &["--walkers", "0"][..],
        &["--sigma", "-1"],
        &["--miss", "2"],
        &["--truth", "rvo"],
        &["--orca-dt", "0"],
    ] {
        let out = sicnav().arg("eval-tracking").args(args).output().unwrap();
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        assert!(out.stdout.is_empty());
    }
}

#[test]
fn plot_is_a_png() {
    let dir = std::env::temp_dir().join(format!("sicnav-tracking-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let png = dir.join("tracks.png");
    let out = sicnav()
        .args([
            "eval-tracking",
            "--duration",
            "10",
            "--walkers",
            "4",
            "--plot",
        ])
        .arg(&png)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let bytes = std::fs::read(&png).unwrap();
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
    assert!(bytes.len() > 10_000);
    let _ = std::fs::remove_dir_all(&dir);
}
