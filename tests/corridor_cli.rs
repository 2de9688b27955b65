//! Smoke test of `sicnav corridor --quick`: it runs, writes every output, and
//! an unavailable or unknown method fails cleanly.
use std::process::Command;

fn sicnav() -> Command {
    Command::new(env!("CARGO_BIN_EXE_sicnav"))
}

#[test]
fn quick_run_writes_all_outputs() {
    let out = std::env::temp_dir().join(format!("sicnav_corridor_cli_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let st = sicnav()
        .args([
            "corridor",
            "--quick",
            "--methods",
            "orca,dwa",
            "--scenarios",
            "3",
            "--no-progress",
            "--out",
        ])
        .arg(&out)
        .output()
        .unwrap();
    assert!(
        st.status.success(),
        "{}",
        String::from_utf8_lossy(&st.stderr)
    );
    for f in ["summary.md", "summary.csv", "episodes.jsonl", "figure.png"] {
        let p = out.join(f);
        assert!(
            p.metadata().map(|m| m.len() > 0).unwrap_or(false),
            "{f} missing"
        );
    }
    let csv = std::fs::read_to_string(out.join("summary.csv")).unwrap();
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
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
        assert!(header.contains(&col), "{col} not in {header:?}");
    }
    // 2 methods x 2 noise levels (--quick), 3 scenarios each.
    assert_eq!(csv.lines().count(), 1 + 4);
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
        let st = sicnav()
            .args([
                "corridor",
                "--quick",
                "--no-progress",
                "--methods",
                m,
                "--out",
            ])
            .arg(std::env::temp_dir().join("sicnav_corridor_cli_bad"))
            .output()
            .unwrap();
        assert_eq!(st.status.code(), Some(2));
        assert!(String::from_utf8_lossy(&st.stderr).contains(needle), "{m}");
    }
    let st = sicnav()
        .args([
            "corridor",
            "--quick",
            "--no-progress",
            "--noise",
            "-1",
            "--out",
        ])
        .arg(std::env::temp_dir().join("sicnav_corridor_cli_bad"))
        .output()
        .unwrap();
    assert_eq!(st.status.code(), Some(2));
}
