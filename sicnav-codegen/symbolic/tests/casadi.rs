//! Cross-check against CasADi: the exported script rebuilds the unicycle NLP in
//! CasADi SX; CasADi's own AD evaluates objective, constraints, constraint
//! Jacobian and lower-triangular Lagrangian Hessian at 20 random points, which
//! must match the emitted Rust code (compiled into this test) to 1e-9
//! relative, with identical sparsity patterns.
//!
//! Needs `python3` with CasADi (`pip install casadi`); fails, never skips,
//! when they are missing.
mod common;

use common::*;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde_json::{json, Value};
use sicnav_symbolic::casadi_script;
use std::process::Command;

#[allow(dead_code)]
mod generated {
    include!("generated/suite.rs");
}

fn kernel(name: &str) -> generated::Kernel {
    generated::SUITE
        .iter()
        .find(|(n, _)| *n == name)
        .unwrap_or_else(|| panic!("{name} missing from the generated suite"))
        .1
}

fn require_casadi() {
    let ok = Command::new("python3")
        .args(["-c", "import casadi"])
        .output()
        .map(|o| o.status.success())
        .unwrap_or(false);
    assert!(
        ok,
        "the CasADi cross-check needs python3 with the casadi package: run `pip install casadi`"
    );
}

fn floats(v: &Value) -> Vec<f64> {
    v.as_array()
        .expect("array")
        .iter()
        .map(|x| x.as_f64().expect("number"))
        .collect()
}

fn ints(v: &Value) -> Vec<u32> {
    v.as_array()
        .expect("array")
        .iter()
        .map(|x| x.as_u64().expect("integer") as u32)
        .collect()
}

/// CasADi's pattern and values, reordered by `key` of `(row, col)`.
fn sorted(
    pattern: &Value,
    values: &[f64],
    key: fn((u32, u32)) -> (u32, u32),
) -> (Vec<(u32, u32)>, Vec<f64>) {
    let rows = ints(&pattern["rows"]);
    let cols = ints(&pattern["cols"]);
    let mut t: Vec<((u32, u32), f64)> = rows
        .into_iter()
        .zip(cols)
        .zip(values.iter().copied())
        .collect();
    t.sort_by_key(|&(rc, _)| key(rc));
    t.into_iter().unzip()
}

#[test]
fn casadi_agrees_with_the_emitted_unicycle_nlp() {
    require_casadi();
    let f = unicycle();
    let m = unicycle_m();
    let jac = f.jacobian(1..m + 1);
    let hess = f.hessian_lagrangian(Some(0), 1..m + 1);
    let dir = std::env::temp_dir().join(format!("sicnav-symbolic-casadi-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let script = dir.join("unicycle.py");
    std::fs::write(&script, casadi_script(&f, Some(0), 1..m + 1)).unwrap();

    let mut rng = ChaCha8Rng::seed_from_u64(2024);
    let mut points = Vec::new();
    for _ in 0..20 {
        let x: Vec<f64> = (0..UNI_NX).map(|_| rng.random_range(-1.5..1.5)).collect();
        let mut p: Vec<f64> = (0..8).map(|_| rng.random_range(-3.0..3.0)).collect();
        p.extend((0..2).map(|_| rng.random_range(0.5..2.0)));
        let sigma: f64 = rng.random_range(0.5..2.0);
        let lambda: Vec<f64> = (0..m).map(|_| rng.random_range(-1.0..1.0)).collect();
        points.push((x, p, sigma, lambda));
    }
    let doc: Vec<Value> = points
        .iter()
        .map(|(x, p, s, l)| json!({"x": x, "p": p, "sigma": s, "lambda": l}))
        .collect();
    let pts = dir.join("points.json");
    let out = dir.join("out.json");
    std::fs::write(&pts, serde_json::to_string(&doc).unwrap()).unwrap();
    let run = Command::new("python3")
        .arg(&script)
        .arg(&pts)
        .arg(&out)
        .output()
        .expect("run python3");
    assert!(
        run.status.success(),
        "casadi script failed: {}",
        String::from_utf8_lossy(&run.stderr)
    );
    let res: Value = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    let _ = std::fs::remove_dir_all(&dir);

    assert_eq!(res["n_x"], json!(UNI_NX));
    assert_eq!(res["n_g"], json!(m));
    let (eval_all, eval_jac, eval_hess) = (
        kernel("unicycle"),
        kernel("unicycle_jac_g"),
        kernel("unicycle_hess_l"),
    );
    for (k, ((x, p, sigma, lambda), r)) in points
        .iter()
        .zip(res["points"].as_array().unwrap())
        .enumerate()
    {
        let mut all = vec![0.0; 1 + m];
        eval_all(x, p, &mut all);
        assert_close(
            &format!("point {k}: f"),
            &all[..1],
            &[r["f"].as_f64().unwrap()],
            1e-9,
        );
        assert_close(&format!("point {k}: g"), &all[1..], &floats(&r["g"]), 1e-9);

        let (pat, vals) = sorted(&res["jac_g"], &floats(&r["jac_g"]), |rc| rc);
        assert_eq!(pat, jac.entries, "Jacobian sparsity differs from CasADi's");
        let mut ours = vec![0.0; jac.nnz()];
        eval_jac(x, p, &mut ours);
        assert_close(&format!("point {k}: jac_g"), &ours, &vals, 1e-9);

        let (pat, vals) = sorted(&res["hess_l"], &floats(&r["hess_l"]), |(r, c)| (c, r));
        assert_eq!(pat, hess.entries, "Hessian sparsity differs from CasADi's");
        let mut pe = p.clone();
        pe.push(*sigma);
        pe.extend_from_slice(lambda);
        let mut ours = vec![0.0; hess.nnz()];
        eval_hess(x, &pe, &mut ours);
        assert_close(&format!("point {k}: hess_l"), &ours, &vals, 1e-9);
    }
}

#[test]
fn ipopt_mode_solves_the_unicycle_nlp_and_satisfies_our_kkt_conditions() {
    require_casadi();
    let f = unicycle();
    let m = unicycle_m();
    let dir = std::env::temp_dir().join(format!("sicnav-symbolic-ipopt-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let script = dir.join("unicycle.py");
    std::fs::write(&script, casadi_script(&f, Some(0), 1..m + 1)).unwrap();
    // Initial state, goal, a far obstacle, weights.
    let p = vec![0.0, 0.0, 0.3, 0.5, 3.0, 1.0, 9.0, -7.0, 1.0, 0.1];
    let mut lbg = vec![Some(0.0); UNI_NS * (UNI_K + 1)];
    let mut ubg = lbg.clone();
    for _ in 0..UNI_K {
        lbg.extend([Some(-1.0), None, Some(0.0)]);
        ubg.extend([Some(1.0), Some(1.5), None]);
    }
    let problem = json!({
        "x0": vec![0.1; UNI_NX], "p": p, "lbg": lbg, "ubg": ubg,
        "options": {"ipopt.print_level": 0, "print_time": false, "ipopt.tol": 1e-10},
    });
    let pj = dir.join("problem.json");
    let out = dir.join("solution.json");
    std::fs::write(&pj, problem.to_string()).unwrap();
    let run = Command::new("python3")
        .arg(&script)
        .arg("--ipopt")
        .arg(&pj)
        .arg(&out)
        .output()
        .expect("run python3");
    assert!(
        run.status.success(),
        "casadi script failed: {}",
        String::from_utf8_lossy(&run.stderr)
    );
    let sol: Value = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    let _ = std::fs::remove_dir_all(&dir);
    assert_eq!(sol["success"], json!(true), "IPOPT: {}", sol["status"]);
    let x = floats(&sol["x"]);
    let lam_g = floats(&sol["lam_g"]);
    let lam_x = floats(&sol["lam_x"]);
    // Stationarity with our derivatives: grad f + J^T lam_g + lam_x = 0.
    let grad = f.gradient(0).eval_dense(&x, &p);
    let jac = f.jacobian(1..m + 1).eval_dense(&x, &p);
    for c in 0..UNI_NX {
        let mut r = grad[c] + lam_x[c];
        for (i, l) in lam_g.iter().enumerate() {
            r += jac[i * UNI_NX + c] * l;
        }
        assert!(r.abs() < 1e-6, "stationarity residual {r} at x[{c}]");
    }
    // Feasibility with our constraint values.
    let g = f.eval_vec(&x, &p);
    for i in 0..m {
        let v = g[1 + i];
        assert!(
            lbg[i].is_none_or(|b| v >= b - 1e-7) && ubg[i].is_none_or(|b| v <= b + 1e-7),
            "g[{i}] = {v}"
        );
    }
    assert!((g[0] - sol["f"].as_f64().unwrap()).abs() < 1e-9);
}
