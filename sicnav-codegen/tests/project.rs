//! The generate/check workflow on the real tree and on scratch copies.
use sicnav_codegen::project::{generate_all, stale_files};
use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("sicnav-codegen-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(d.join("models")).unwrap();
    d
}

#[test]
fn generation_is_deterministic_and_the_checked_in_tree_is_current() {
    let a = generate_all(&root()).unwrap();
    let b = generate_all(&root()).unwrap();
    assert_eq!(a.len(), b.len());
    for (x, y) in a.iter().zip(&b) {
        assert_eq!(x.path, y.path);
        assert!(
            x.text == y.text,
            "{} differs between two runs",
            x.path.display()
        );
        assert!(
            x.text.contains("Do not edit"),
            "{} has no header",
            x.path.display()
        );
    }
    let stale = stale_files(&root(), &a);
    assert!(
        stale.is_empty(),
        "generated/ is stale: {stale:?}; run `cargo run -p sicnav-codegen -- generate`"
    );
}

#[test]
fn check_fails_after_a_hand_edit() {
    let d = scratch("edit");
    std::fs::copy(
        root().join("models/cvmm_k8.toml"),
        d.join("models/cvmm_k8.toml"),
    )
    .unwrap();
    let out = generate_all(&d).unwrap();
    std::fs::create_dir_all(d.join("generated/src")).unwrap();
    for o in &out {
        std::fs::write(d.join(&o.path), &o.text).unwrap();
    }
    assert!(stale_files(&d, &out).is_empty());
    let f = d.join("generated/src/cvmm_k8.rs");
    let text = std::fs::read_to_string(&f)
        .unwrap()
        .replacen("0.25", "0.3", 1);
    std::fs::write(&f, text).unwrap();
    let stale = stale_files(&d, &out);
    assert_eq!(stale, vec!["generated/src/cvmm_k8.rs differs".to_string()]);
    // the binary says so and exits non-zero
    let run = Command::new(env!("CARGO_BIN_EXE_sicnav-codegen"))
        .args(["check", "--root"])
        .arg(&d)
        .output()
        .unwrap();
    assert!(!run.status.success());
    let err = String::from_utf8_lossy(&run.stderr);
    assert!(
        err.contains("run `cargo run -p sicnav-codegen -- generate` and commit"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_bad_model_is_a_one_line_error_and_nothing_is_written() {
    let cases = [
        ("horizon = 8", "horizon = 0", "sizes.horizon"),
        ("n_seg = 8", "n_seg = 8\nn_sgment = 1", "n_sgment"),
        ("n_orca = 0", "n_orca = -1", "line"),
    ];
    for (from, to, needle) in cases {
        let d = scratch("bad");
        let good = std::fs::read_to_string(root().join("models/cvmm_k8.toml")).unwrap();
        assert!(good.contains(from));
        std::fs::write(d.join("models/cvmm_k8.toml"), good.replace(from, to)).unwrap();
        let run = Command::new(env!("CARGO_BIN_EXE_sicnav-codegen"))
            .args(["generate", "--root"])
            .arg(&d)
            .output()
            .unwrap();
        assert!(!run.status.success(), "{to}: accepted");
        let err = String::from_utf8_lossy(&run.stderr);
        assert_eq!(err.trim_end().lines().count(), 1, "{err}");
        assert!(
            err.contains("models/cvmm_k8.toml") && err.contains(needle),
            "{to}: {err}"
        );
        assert!(!d.join("generated").exists(), "{to}: something was written");
        let _ = std::fs::remove_dir_all(&d);
    }
}

#[test]
fn kernel_jacobians_agree_with_finite_differences() {
    use sicnav_codegen::nlp::Nlp;
    use sicnav_core::config::ModelConfig;
    let cfg = ModelConfig::from_file(&root().join("models/sicnav_h2_k8.toml")).unwrap();
    let nlp = Nlp::build(&cfg);
    let mut s: u64 = 17;
    let mut rnd = move || {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((s >> 11) as f64) / ((1u64 << 53) as f64)
    };
    for k in &nlp.kinds {
        let (nx, np) = (k.eval.n_x(), k.eval.n_p());
        let mut checked = 0;
        for _ in 0..5 {
            let x: Vec<f64> = (0..nx).map(|_| 2.0 * rnd() - 1.0).collect();
            let mut p: Vec<f64> = (0..np).map(|_| 0.2 + rnd()).collect();
            // flags and horizons: keep the slot flags exactly 1
            for v in p.iter_mut() {
                if *v > 1.15 {
                    *v = 1.0;
                }
            }
            let jac = k.jac.values.eval_vec(&x, &p);
            for (q, &(r, c)) in k.jac.entries.iter().enumerate() {
                let fd = |h: f64| {
                    let (mut a, mut b) = (x.clone(), x.clone());
                    a[c as usize] += h;
                    b[c as usize] -= h;
                    (k.eval.eval_vec(&a, &p)[1 + r as usize]
                        - k.eval.eval_vec(&b, &p)[1 + r as usize])
                        / (2.0 * h)
                };
                let (d1, d2) = (fd(1e-5), fd(1e-6));
                // skip kinks (branch switch inside the stencil)
                if (d1 - d2).abs() > 1e-5 * (1.0 + d1.abs()) {
                    continue;
                }
                checked += 1;
                assert!(
                    (jac[q] - d2).abs() <= 1e-5 * (1.0 + d2.abs()),
                    "{}: d g{r} / d x{c}: AD {} vs FD {d2}",
                    k.name,
                    jac[q]
                );
            }
        }
        assert!(checked > 0, "{}: nothing checked", k.name);
    }
}
