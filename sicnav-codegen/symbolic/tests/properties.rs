//! Property tests: simplification preserves values; AD agrees with central
//! finite differences away from kinks.
mod common;

use common::*;
use proptest::prelude::*;
use sicnav_symbolic::Function;

/// Central finite differences of `f` at `x`, Richardson-extrapolated from steps
/// `h` and `h / 2` (error O(h^4)).
fn fd_jacobian(f: &dyn Fn(&[f64]) -> Vec<f64>, x: &[f64], h: f64) -> Vec<Vec<f64>> {
    let n_out = f(x).len();
    let central = |j: usize, h: f64| -> Vec<f64> {
        let (mut xp, mut xm) = (x.to_vec(), x.to_vec());
        xp[j] += h;
        xm[j] -= h;
        let (fp, fm) = (f(&xp), f(&xm));
        fp.iter()
            .zip(&fm)
            .map(|(a, b)| (a - b) / (2.0 * h))
            .collect()
    };
    let mut jac = vec![vec![0.0; x.len()]; n_out];
    for j in 0..x.len() {
        let (d1, d2) = (central(j, h), central(j, h / 2.0));
        for (row, (a, b)) in jac.iter_mut().zip(d1.iter().zip(&d2)) {
            row[j] = (4.0 * b - a) / 3.0;
        }
    }
    jac
}

fn margin_ok(trees: &[Tree], x: &[f64], p: &[f64], h: f64) -> bool {
    // Also stay clear of kinks at the perturbed points.
    let mut ok = trees.iter().all(|t| kink_margin(t, x, p) > 1e-3);
    for j in 0..x.len() {
        for s in [-h, h] {
            let mut xs = x.to_vec();
            xs[j] += s;
            ok &= trees.iter().all(|t| kink_margin(t, &xs, p) > 1e-3);
        }
    }
    ok
}

fn dense(f: &sicnav_symbolic::SparseFunction, x: &[f64], p: &[f64]) -> Vec<Vec<f64>> {
    let flat = f.eval_dense(x, p);
    flat.chunks(f.ncols).map(|r| r.to_vec()).collect()
}

const FD_TOL: f64 = 1e-6;
const H: f64 = 1e-5;

proptest! {
    // Seeded (reproducible in CI); about half of the random points are rejected as
    // too close to a kink, hence the generous reject budget.
    #![proptest_config(ProptestConfig {
        cases: 512,
        max_global_rejects: 1 << 20,
        rng_seed: proptest::test_runner::RngSeed::Fixed(0x51c0_a5d0),
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    #[test]
    fn simplification_preserves_values(
        trees in proptest::collection::vec(tree(6), 1..5),
        x in point(NX),
        p in point(NP),
    ) {
        let f = trace_trees("f", &trees);
        let got = f.eval_vec(&x, &p);
        let naive: Vec<f64> = trees.iter().map(|t| build::<f64>(t, &x, &p)).collect();
        // The identities are exact in IEEE arithmetic for finite values (up to the sign of zero).
        for (g, n) in got.iter().zip(&naive) {
            prop_assert!(close(*g, *n, 1e-15), "simplified {} vs naive {}", g, n);
        }
    }

    #[test]
    fn jacobian_matches_finite_differences(
        trees in proptest::collection::vec(tree(5), 1..4),
        x in point(NX),
        p in point(NP),
    ) {
        prop_assume!(margin_ok(&trees, &x, &p, H));
        let f = trace_trees("f", &trees);
        let jac = f.jacobian(0..trees.len());
        // Sorted (row, col), no duplicates.
        prop_assert!(jac.entries.windows(2).all(|w| w[0] < w[1]));
        let ad = dense(&jac, &x, &p);
        let fd = fd_jacobian(&|xx: &[f64]| f.eval_vec(xx, &p), &x, H);
        for i in 0..trees.len() {
            for j in 0..NX {
                prop_assert!(close(ad[i][j], fd[i][j], FD_TOL), "J[{}][{}]: AD {} vs FD {}", i, j, ad[i][j], fd[i][j]);
            }
        }
    }

    #[test]
    fn reverse_gradient_matches_forward_jacobian(
        trees in proptest::collection::vec(tree(5), 1..3),
        x in point(NX),
        p in point(NP),
    ) {
        let f = trace_trees("f", &trees);
        for k in 0..trees.len() {
            let g = dense(&f.gradient(k), &x, &p);
            let j = dense(&f.jacobian(k..k + 1), &x, &p);
            for c in 0..NX {
                prop_assert!(close(g[0][c], j[0][c], 1e-12), "d out{}/dx{}: {} vs {}", k, c, g[0][c], j[0][c]);
            }
        }
    }

    #[test]
    fn hessian_matches_finite_differences(
        trees in proptest::collection::vec(tree(5), 1..4),
        x in point(NX),
        p in point(NP),
        sigma in -2.0..2.0f64,
        lambda in proptest::collection::vec(-2.0..2.0f64, 3),
        with_objective in any::<bool>(),
    ) {
        prop_assume!(margin_ok(&trees, &x, &p, H));
        let f = trace_trees("f", &trees);
        let (obj, cons) = if with_objective { (Some(0), 1..trees.len()) } else { (None, 0..trees.len()) };
        let m = cons.len();
        let hess = f.hessian_lagrangian(obj, cons.clone());
        prop_assert_eq!(hess.values.n_p(), NP + 1 + m);
        // Lower triangle, sorted by (col, row).
        prop_assert!(hess.entries.iter().all(|&(r, c)| r >= c));
        prop_assert!(hess.entries.windows(2).all(|w| (w[0].1, w[0].0) < (w[1].1, w[1].0)));
        let mut pe = p.clone();
        pe.push(sigma);
        pe.extend_from_slice(&lambda[..m]);
        let ad = dense(&hess, &x, &pe);
        // Gradient of the Lagrangian from the (separately tested) AD Jacobian.
        let jac = f.jacobian(0..trees.len());
        let grad_l = |xx: &[f64]| -> Vec<f64> {
            let j = dense(&jac, xx, &p);
            (0..NX).map(|c| {
                let mut s = obj.map_or(0.0, |o| sigma * j[o][c]);
                for (i, k) in cons.clone().enumerate() {
                    s += lambda[i] * j[k][c];
                }
                s
            }).collect()
        };
        // The reverse-mode Lagrangian gradient agrees with the Jacobian combination.
        let gl = f.gradient_lagrangian(obj, cons.clone()).eval_dense(&x, &pe);
        let gj = grad_l(&x);
        for c in 0..NX {
            prop_assert!(close(gl[c], gj[c], 1e-12), "grad L[{}]: {} vs {}", c, gl[c], gj[c]);
        }
        let fd = fd_jacobian(&grad_l, &x, H);
        for r in 0..NX {
            for c in 0..=r {
                prop_assert!(close(ad[r][c], fd[r][c], FD_TOL), "H[{}][{}]: AD {} vs FD {}", r, c, ad[r][c], fd[r][c]);
            }
        }
    }

    #[test]
    fn fused_jacobian_and_hessian_equal_the_separate_ones(
        trees in proptest::collection::vec(tree(5), 2..4),
        x in point(NX),
        p in point(NP),
        sigma in -2.0..2.0f64,
        lambda in proptest::collection::vec(-2.0..2.0f64, 3),
    ) {
        let f = trace_trees("f", &trees);
        let n = trees.len();
        let (jac, hess) = (f.jacobian(1..n), f.hessian_lagrangian(Some(0), 1..n));
        let fh = f.jacobian_and_hessian_lagrangian(1..n, Some(0), 1..n);
        let (je, he, fused) = (fh.jac_entries, fh.hess_entries, fh.values);
        prop_assert_eq!(&je, &jac.entries);
        prop_assert_eq!(&he, &hess.entries);
        prop_assert_eq!(fused.n_out(), je.len() + he.len());
        prop_assert_eq!(fused.n_p(), NP + n);
        let mut pe = p.clone();
        pe.push(sigma);
        pe.extend_from_slice(&lambda[..n - 1]);
        let got = fused.eval_vec(&x, &pe);
        let want: Vec<f64> = jac.values.eval_vec(&x, &p).into_iter()
            .chain(hess.values.eval_vec(&x, &pe)).collect();
        // the same expressions: the same bits (NaN where both are NaN)
        for (k, (a, b)) in got.iter().zip(&want).enumerate() {
            prop_assert!(a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan()), "output {}: {} vs {}", k, a, b);
        }
    }
}

#[test]
fn structural_zeros_are_dropped() {
    use sicnav_core::Real;
    let f = Function::trace("f", 3, 0, |x, _| {
        let c = x[0].lt(x[1]);
        vec![
            x[0] * x[1] + x[2],
            sicnav_symbolic::Expr::if_else(c, x[2], x[2] * sicnav_symbolic::Expr::cst(2.0)),
            c,
        ]
    });
    let j = f.jacobian(0..3);
    // Row 1 depends only on x2; row 2 (a comparison) has a zero derivative.
    assert_eq!(j.entries, vec![(0, 0), (0, 1), (0, 2), (1, 2)]);
    let h = f.hessian_lagrangian(Some(0), 1..3);
    assert_eq!(h.entries, vec![(1, 0)]);
}

#[test]
fn min_max_abs_derivatives_follow_the_f64_semantics() {
    use sicnav_core::Real;
    let f = Function::trace("f", 2, 0, |x, _| {
        vec![x[0].min(x[1]), x[0].max(x[1]), x[0].abs()]
    });
    let j = f.jacobian(0..3);
    // Ties select the first argument; abs' = sign, zero at zero.
    assert_eq!(
        j.eval_dense(&[1.0, 1.0], &[]),
        vec![1.0, 0.0, 1.0, 0.0, 1.0, 0.0]
    );
    assert_eq!(
        j.eval_dense(&[2.0, 1.0], &[]),
        vec![0.0, 1.0, 1.0, 0.0, 1.0, 0.0]
    );
    assert_eq!(
        j.eval_dense(&[0.0, 1.0], &[]),
        vec![1.0, 0.0, 0.0, 1.0, 0.0, 0.0]
    );
    assert_eq!(
        j.eval_dense(&[-3.0, 1.0], &[]),
        vec![1.0, 0.0, 0.0, 1.0, -1.0, 0.0]
    );
}

#[test]
fn tracing_is_deterministic_and_nested_traces_are_isolated() {
    let a = unicycle();
    let b = Function::trace("outer", 1, 0, |x, _| {
        let inner = unicycle();
        assert_eq!(inner, a);
        vec![x[0] + x[0]]
    });
    assert_eq!(b.n_out(), 1);
    assert_eq!(b.eval_vec(&[2.0], &[]), vec![4.0]);
}

#[test]
#[should_panic(expected = "outside the trace")]
fn expr_from_another_trace_panics() {
    let mut kept = None;
    let _ = Function::trace("a", 1, 0, |x, _| {
        kept = Some(x[0]);
        vec![x[0]]
    });
    let _ = Function::trace("b", 1, 0, |x, _| vec![x[0] + kept.unwrap()]);
}
