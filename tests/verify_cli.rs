//! `sicnav verify`: the table, the exit codes, the refusals.
use std::process::Command;

fn verify(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_sicnav"))
        .arg("verify")
        .args(args)
        .output()
        .unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into(),
        String::from_utf8_lossy(&out.stderr).into(),
    )
}

#[test]
fn bad_arguments_are_refused() {
    let (code, _, err) = verify(&["--models", "no_such_model", "--situations", "1"]);
    assert_eq!(code, 2, "{err}");
    let (code, _, err) = verify(&["--situations", "0"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("situations") || err.contains("IPOPT"), "{err}");
}

#[test]
fn prints_one_row_per_model_and_a_line_per_failure() {
    let dir = std::env::temp_dir().join(format!("sicnav_verify_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let json = dir.join("cases.jsonl");
    let (code, out, err) = verify(&[
        "--models",
        "cvmm_k8",
        "--situations",
        "3",
        "--json",
        json.to_str().unwrap(),
    ]);
    if !cfg!(feature = "ipopt") {
        assert_eq!(code, 2);
        assert!(err.contains("no IPOPT"), "{err}");
        return;
    }
    assert!(code == 0 || code == 1, "{err}");
    let rows: Vec<&str> = out
        .lines()
        .filter(|l| l.starts_with("| cvmm_k8 |"))
        .collect();
    assert_eq!(rows.len(), 1, "{out}");
    assert!(rows[0].starts_with("| cvmm_k8 | 3 |"), "{out}");
    let failures = out.lines().filter(|l| l.starts_with("- cvmm_k8")).count();
    assert_eq!(code == 1, failures > 0, "{out}");
    let text = std::fs::read_to_string(&json).unwrap();
    let cases: Vec<serde_json::Value> = text
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(cases.len(), 3);
    for c in &cases {
        assert!(c["ipopt_objective"].as_f64().unwrap().is_finite());
        assert_eq!(c["failures"].as_array().unwrap().is_empty(), {
            let i = c["situation"].as_u64().unwrap();
            !out.contains(&format!("- cvmm_k8 situation {i}:"))
        });
    }
    std::fs::remove_dir_all(&dir).ok();
}
