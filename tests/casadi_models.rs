//! CasADi cross-check of the real models: the generator exports each NLP as a
//! CasADi SX script; CasADi's own AD evaluates objective, constraints,
//! constraint Jacobian and Lagrangian Hessian at 20 points near real MPC
//! iterates, which must match the generated Rust kernels to 1e-9 relative,
//! sparsity patterns included. Needs `pip install casadi`; fails, never skips.
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde_json::{json, Value};
use sicnav_codegen::nlp::Nlp;
use sicnav_core::config::ModelConfig;
use sicnav_runtime::mpc::Mpc;
use sicnav_runtime::situations::situation;
use sicnav_runtime::solver::eval::Evaluator;
use std::collections::BTreeMap;
use std::path::Path;
use std::process::Command;

fn floats(v: &Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}
fn ints(v: &Value) -> Vec<usize> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_u64().unwrap() as usize)
        .collect()
}
fn close(what: &str, a: f64, b: f64) {
    let tol = 1e-9 * (1.0 + a.abs().max(b.abs()));
    assert!((a - b).abs() <= tol, "{what}: ours {a} vs casadi {b}");
}

fn cross_check(model: &str) {
    let ok = Command::new("python3")
        .args(["-c", "import casadi"])
        .output()
        .map(|o| o.status.success())
        .unwrap_or(false);
    assert!(
        ok,
        "the CasADi cross-check needs python3 with casadi: run `pip install casadi`"
    );
    let cfg = ModelConfig::from_file(Path::new(&format!("models/{model}.toml"))).unwrap();
    let nlp = Nlp::build(&cfg);
    let flat = nlp.flat_function();
    let n_g = nlp.n_g;
    let dir = std::env::temp_dir().join(format!("sicnav-casadi-{model}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let script = dir.join("nlp.py");
    std::fs::write(
        &script,
        sicnav_symbolic::casadi_script(&flat, Some(0), 1..1 + n_g),
    )
    .unwrap();

    // points: real packed parameters and initial guesses, perturbed
    let mut mpc = Mpc::new(model).unwrap();
    let desc = mpc.nlp();
    let mut rng = ChaCha8Rng::seed_from_u64(42);
    let mut pts = Vec::new();
    for i in 0..20 {
        let obs = situation(5, i);
        mpc.reset();
        let _ = mpc.prepare(&obs, false);
        let freeze = mpc.layout().common.freeze_cases;
        let (p, x, _) = mpc.iterate_mut();
        // even points: the frozen pieces (ORCA cases and active sets) the
        // MPC solves; odd points: cases and complementarity following x
        if i % 2 == 1 {
            p[freeze] = 0.0;
        }
        let x: Vec<f64> = x
            .iter()
            .map(|v| v + rng.random_range(-0.05..0.05))
            .collect();
        let sigma: f64 = rng.random_range(0.5..2.0);
        let lambda: Vec<f64> = (0..n_g).map(|_| rng.random_range(-1.0..1.0)).collect();
        pts.push((x, p.to_vec(), sigma, lambda));
    }
    let doc: Vec<Value> = pts
        .iter()
        .map(|(x, p, s, l)| json!({"x": x, "p": p, "sigma": s, "lambda": l}))
        .collect();
    let (pj, oj) = (dir.join("points.json"), dir.join("out.json"));
    std::fs::write(&pj, serde_json::to_string(&doc).unwrap()).unwrap();
    let run = Command::new("python3")
        .arg(&script)
        .arg(&pj)
        .arg(&oj)
        .output()
        .unwrap();
    assert!(
        run.status.success(),
        "casadi: {}",
        String::from_utf8_lossy(&run.stderr)
    );
    let res: Value = serde_json::from_str(&std::fs::read_to_string(&oj).unwrap()).unwrap();
    let _ = std::fs::remove_dir_all(&dir);

    // our global patterns
    let mut ev = Evaluator::new(desc);
    let jac_rc = nlp.jac_entries();
    let hess_rc = nlp.hess_entries();
    let mut hess_keys: Vec<(usize, usize)> = hess_rc.clone();
    hess_keys.sort_unstable();
    hess_keys.dedup();
    let cj = (ints(&res["jac_g"]["rows"]), ints(&res["jac_g"]["cols"]));
    let ch = (ints(&res["hess_l"]["rows"]), ints(&res["hess_l"]["cols"]));
    let mut cj_keys: Vec<(usize, usize)> = cj.0.iter().copied().zip(cj.1.iter().copied()).collect();
    cj_keys.sort_unstable();
    let mut ours_j = jac_rc.clone();
    ours_j.sort_unstable();
    assert_eq!(
        ours_j, cj_keys,
        "{model}: Jacobian sparsity differs from CasADi's"
    );
    let mut ch_keys: Vec<(usize, usize)> = ch.0.iter().copied().zip(ch.1.iter().copied()).collect();
    ch_keys.sort_unstable();
    assert_eq!(
        hess_keys, ch_keys,
        "{model}: Hessian sparsity differs from CasADi's"
    );

    for (k, ((x, p, sigma, lambda), r)) in pts
        .iter()
        .zip(res["points"].as_array().unwrap())
        .enumerate()
    {
        let mut g = vec![0.0; n_g];
        let f = ev.eval_fg(x, p, &mut g);
        close(&format!("{model} point {k} f"), f, r["f"].as_f64().unwrap());
        for (i, (a, b)) in g.iter().zip(floats(&r["g"])).enumerate() {
            close(&format!("{model} point {k} g[{i}]"), *a, b);
        }
        let mut jv = vec![0.0; desc.jac_nnz];
        ev.eval_jac(x, p, &mut jv);
        let ours: BTreeMap<(usize, usize), f64> = jac_rc.iter().copied().zip(jv).collect();
        for ((rr, cc), v) in cj.0.iter().zip(&cj.1).zip(floats(&r["jac_g"])) {
            close(
                &format!("{model} point {k} jac[{rr},{cc}]"),
                ours[&(*rr, *cc)],
                v,
            );
        }
        let mut hv = vec![0.0; desc.hess_nnz];
        ev.eval_hess(x, p, *sigma, lambda, &mut hv);
        let mut hsum: BTreeMap<(usize, usize), f64> = BTreeMap::new();
        for (rc, v) in hess_rc.iter().zip(hv) {
            *hsum.entry(*rc).or_insert(0.0) += v;
        }
        for ((rr, cc), v) in ch.0.iter().zip(&ch.1).zip(floats(&r["hess_l"])) {
            close(
                &format!("{model} point {k} hess[{rr},{cc}]"),
                hsum[&(*rr, *cc)],
                v,
            );
        }
    }
}

#[test]
fn casadi_agrees_with_generated_cvmm_k8() {
    cross_check("cvmm_k8");
}

#[test]
fn casadi_agrees_with_generated_sicnav_h2_k8() {
    cross_check("sicnav_h2_k8");
}
