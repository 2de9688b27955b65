//! Bench command: traces a synthetic crowd-MPC NLP of the size the generator
//! produces (~600 inputs, ~400 outputs, ~30k nodes: a unicycle robot, humans
//! whose next velocity satisfies ORCA-like half-planes with an RVO2-style case
//! split, bilinear complementarity and stationarity rows), then times trace,
//! sparse Jacobian, Lagrangian Hessian, emission and formatting.
//!
//! It also times one evaluation of the emitted, compiled unicycle kernels of
//! the test suite (`tests/generated/suite.rs`, 40 variables, 46 constraints)
//! against the interpreter [`Function::eval`].
//!
//! `cargo run --release -p sicnav-symbolic --example bench [-- K H RUNS]`
use sicnav_core::real::v2;
use sicnav_core::Real;
use sicnav_symbolic::{emit_function, format_file, Expr, Function};
use std::time::Instant;

const TAU: f64 = 2.0;
const DT: f64 = 0.25;

/// RVO2-style ORCA half-plane `(point, direction)` of agent A against B.
fn orca_line<S: Real>(rel_pos: [S; 2], rel_vel: [S; 2], r: S) -> ([S; 2], [S; 2]) {
    let c = S::cst;
    let inv_tau = c(1.0 / TAU);
    let dist_sq = v2::norm_sq(rel_pos);
    let r_sq = r * r;
    let w = v2::sub(rel_vel, v2::scale(inv_tau, rel_pos));
    let w_len_sq = v2::norm_sq(w);
    let dot1 = v2::dot(w, rel_pos);
    let w_len = (w_len_sq + c(1e-9)).sqrt();
    let unit_w = v2::scale(c(1.0) / w_len, w);
    // Cut-off circle case.
    let dir_circle = [unit_w[1], -unit_w[0]];
    let u_circle = v2::scale(r * inv_tau - w_len, unit_w);
    // Leg case.
    let leg = (dist_sq - r_sq).max(c(1e-6)).sqrt();
    let left = v2::scale(
        c(1.0) / dist_sq,
        [
            rel_pos[0] * leg - rel_pos[1] * r,
            rel_pos[0] * r + rel_pos[1] * leg,
        ],
    );
    let right = v2::scale(
        -(c(1.0) / dist_sq),
        [
            rel_pos[0] * leg + rel_pos[1] * r,
            -rel_pos[0] * r + rel_pos[1] * leg,
        ],
    );
    let on_left = v2::det(rel_pos, w).gt(c(0.0));
    let dir_leg = v2::select(on_left, left, right);
    let proj = v2::dot(rel_vel, dir_leg);
    let u_leg = v2::sub(v2::scale(proj, dir_leg), rel_vel);
    let circle = dot1.lt(c(0.0)).and((dot1 * dot1).gt(r_sq * w_len_sq));
    let dir = v2::select(circle, dir_circle, dir_leg);
    let u = v2::select(circle, u_circle, u_leg);
    // Colliding case (dist < r): project on the cut-off circle of the time step.
    let colliding = dist_sq.lt(r_sq);
    let w2 = v2::sub(rel_vel, v2::scale(c(1.0 / DT), rel_pos));
    let w2_len = (v2::norm_sq(w2) + c(1e-9)).sqrt();
    let unit_w2 = v2::scale(c(1.0) / w2_len, w2);
    let dir = v2::select(colliding, [unit_w2[1], -unit_w2[0]], dir);
    let u = v2::select(colliding, v2::scale(r * c(1.0 / DT) - w2_len, unit_w2), u);
    (u, dir)
}

/// The synthetic NLP: output 0 objective, then constraints.
fn crowd_nlp(k_steps: usize, n_h: usize) -> Function {
    let nr = (k_steps + 1) * 4 + k_steps * 2;
    let nh = (k_steps + 1) * 4 + k_steps * (n_h + 1);
    let n_x = nr + n_h * nh;
    let n_p = 4 + 2 + n_h * 6;
    Function::trace("crowd", n_x, n_p, |x, p| {
        let c = Expr::cst;
        let rs = |k: usize| &x[k * 4..k * 4 + 4];
        let ru = |k: usize| &x[(k_steps + 1) * 4 + k * 2..(k_steps + 1) * 4 + k * 2 + 2];
        let hs = |h: usize, k: usize| &x[nr + h * nh + k * 4..nr + h * nh + k * 4 + 4];
        let hl = |h: usize, k: usize| {
            let o = nr + h * nh + (k_steps + 1) * 4 + k * (n_h + 1);
            &x[o..o + n_h + 1]
        };
        let goal = &p[4..6];
        let mut obj = c(0.0);
        let mut g = Vec::new();
        for (s0, p0) in rs(0).iter().zip(p) {
            g.push(*s0 - *p0);
        }
        for h in 0..n_h {
            for (h0, p0) in hs(h, 0).iter().zip(&p[6 + h * 6..]) {
                g.push(*h0 - *p0);
            }
        }
        for k in 0..k_steps {
            let (s, sn, u) = (rs(k), rs(k + 1), ru(k));
            g.push(sn[0] - (s[0] + c(DT) * s[3] * s[2].cos()));
            g.push(sn[1] - (s[1] + c(DT) * s[3] * s[2].sin()));
            g.push(sn[2] - (s[2] + c(DT) * u[1]));
            g.push(sn[3] - (s[3] + c(DT) * u[0]));
            obj = obj
                + (sn[0] - goal[0]).sq()
                + (sn[1] - goal[1]).sq()
                + c(0.1) * (u[0].sq() + u[1].sq());
            let rv = [s[3] * s[2].cos(), s[3] * s[2].sin()];
            for h in 0..n_h {
                let (hk, hn, lam) = (hs(h, k), hs(h, k + 1), hl(h, k));
                let vpref = [p[6 + h * 6 + 4], p[6 + h * 6 + 5]];
                let vnew = [hn[2], hn[3]];
                g.push(hn[0] - (hk[0] + c(DT) * hn[2]));
                g.push(hn[1] - (hk[1] + c(DT) * hn[3]));
                // Half-planes against the robot and the other humans.
                let mut stat = v2::sub(vnew, vpref);
                let mut others: Vec<([Expr; 2], [Expr; 2], Expr)> = vec![(
                    [s[0] - hk[0], s[1] - hk[1]],
                    [hk[2] - rv[0], hk[3] - rv[1]],
                    c(0.6),
                )];
                for o in 0..n_h {
                    if o != h {
                        let ok = hs(o, k);
                        others.push((
                            [ok[0] - hk[0], ok[1] - hk[1]],
                            [hk[2] - ok[2], hk[3] - ok[3]],
                            c(0.6),
                        ));
                    }
                }
                for (j, (rp, rvel, r)) in others.into_iter().enumerate() {
                    let (u, dir) = orca_line(rp, rvel, r);
                    let point = v2::add([hk[2], hk[3]], v2::scale(c(0.5), u));
                    let n = [-dir[1], dir[0]];
                    let gap = v2::dot(v2::sub(vnew, point), n);
                    g.push(lam[j] * gap);
                    stat = v2::sub(stat, v2::scale(lam[j], n));
                }
                let speed = c(1.5 * 1.5) - v2::norm_sq(vnew);
                g.push(lam[n_h] * speed);
                stat = v2::add(stat, v2::scale(c(2.0) * lam[n_h], vnew));
                g.push(stat[0]);
                g.push(stat[1]);
            }
        }
        let mut out = vec![obj];
        out.extend(g);
        out
    })
}

#[allow(dead_code)]
mod suite {
    include!("../tests/generated/suite.rs");
}

/// Median time of one call of `f`, in nanoseconds.
fn time_call(mut f: impl FnMut()) -> f64 {
    let mut samples = Vec::new();
    for _ in 0..31 {
        let t = Instant::now();
        for _ in 0..200 {
            f();
        }
        samples.push(t.elapsed().as_secs_f64() * 1e9 / 200.0);
    }
    median(samples)
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let args: Vec<usize> = std::env::args()
        .skip(1)
        .filter_map(|a| a.parse().ok())
        .collect();
    let k = args.first().copied().unwrap_or(8);
    let h = args.get(1).copied().unwrap_or(4);
    let runs = args.get(2).copied().unwrap_or(5);
    let mut t = vec![Vec::new(); 7];
    let mut last = None;
    for _ in 0..runs {
        let t0 = Instant::now();
        let f = crowd_nlp(k, h);
        let t1 = Instant::now();
        let m = f.n_out() - 1;
        let jac = f.jacobian(1..m + 1);
        let t2 = Instant::now();
        let hess = f.hessian_lagrangian(Some(0), 1..m + 1);
        let t3 = Instant::now();
        let mut items = emit_function("eval", &f);
        items.extend(emit_function("jac_g", &jac.values));
        items.extend(emit_function("hess_l", &hess.values));
        let t4 = Instant::now();
        let text = format_file("bench", items);
        let t5 = Instant::now();
        let script = sicnav_symbolic::casadi_script(&f, Some(0), 1..m + 1);
        let t6 = Instant::now();
        for (i, (a, b)) in [
            (t0, t1),
            (t1, t2),
            (t2, t3),
            (t3, t4),
            (t4, t5),
            (t5, t6),
            (t0, t6),
        ]
        .iter()
        .enumerate()
        {
            t[i].push((*b - *a).as_secs_f64());
        }
        last = Some((f, jac, hess, text, script));
    }
    let (f, jac, hess, text, script) = last.expect("at least one run");
    if let Ok(dir) = std::env::var("SICNAV_BENCH_OUT") {
        std::fs::write(format!("{dir}/bench.rs"), &text).expect("write bench.rs");
        std::fs::write(format!("{dir}/bench.py"), &script).expect("write bench.py");
    }
    println!("synthetic crowd NLP: K = {k}, humans = {h}, median of {runs} runs");
    println!("| quantity | value |\n|---|---|");
    println!(
        "| n_x / n_p / outputs | {} / {} / {} |",
        f.n_x(),
        f.n_p(),
        f.n_out()
    );
    println!(
        "| nodes: f / jac_g / hess_l | {} / {} / {} |",
        f.node_count(),
        jac.values.node_count(),
        hess.values.node_count()
    );
    println!(
        "| nnz: jac_g / hess_l (lower) | {} / {} |",
        jac.nnz(),
        hess.nnz()
    );
    println!(
        "| emitted Rust (3 fns) | {} lines, {} KiB |",
        text.lines().count(),
        text.len() / 1024
    );
    println!("| CasADi script | {} KiB |", script.len() / 1024);
    let names = [
        "trace",
        "jacobian",
        "hessian_lagrangian",
        "emit_function x3",
        "format_file",
        "casadi_script",
        "total",
    ];
    for (n, v) in names.iter().zip(t) {
        println!("| {n} | {:.3} s |", median(v));
    }
    kernels();
}

/// Emitted code vs interpreter on the unicycle kernels of the test suite.
fn kernels() {
    println!("\nunicycle kernels (tests/generated/suite.rs), one call, median");
    println!("| kernel | nodes | outputs | emitted | interpreter |\n|---|---|---|---|---|");
    let fns = unicycle_functions();
    for (name, f) in &fns {
        let kernel = suite::SUITE
            .iter()
            .find(|(n, _)| n == name)
            .expect("kernel in suite")
            .1;
        let x: Vec<f64> = (0..f.n_x()).map(|i| 0.1 + 0.01 * i as f64).collect();
        let p: Vec<f64> = (0..f.n_p()).map(|i| 0.5 - 0.02 * i as f64).collect();
        let mut out = vec![0.0; f.n_out()];
        let emitted = time_call(|| kernel(std::hint::black_box(&x), &p, &mut out));
        let interp = time_call(|| f.eval(std::hint::black_box(&x), &p, &mut out));
        println!(
            "| {name} | {} | {} | {emitted:.0} ns | {interp:.0} ns |",
            f.node_count(),
            f.n_out()
        );
    }
}

/// The unicycle test NLP of `tests/common/mod.rs` and its derivatives, as the
/// suite emitted them.
fn unicycle_functions() -> Vec<(String, Function)> {
    #[path = "../tests/common/mod.rs"]
    mod common;
    let f = common::unicycle();
    let m = common::unicycle_m();
    let jac = f.jacobian(1..m + 1);
    let hess = f.hessian_lagrangian(Some(0), 1..m + 1);
    vec![
        ("unicycle".to_string(), f),
        ("unicycle_jac_g".to_string(), jac.values),
        ("unicycle_hess_l".to_string(), hess.values),
    ]
}
