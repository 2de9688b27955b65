//! Shared test fixtures: random expression trees (evaluated generically, so the
//! same tree gives a naive, unsimplified `f64` evaluation and a traced `Expr`
//! graph), a small unicycle MPC NLP, and tolerance helpers.
#![allow(dead_code)]

pub mod suite;

use proptest::prelude::*;
use sicnav_core::Real;
use sicnav_symbolic::{Expr, Function};

/// Number of `x` inputs of random trees.
pub const NX: usize = 3;
/// Number of `p` inputs of random trees.
pub const NP: usize = 2;

/// A random expression tree. Domain-restricted composites keep every value
/// finite: `SafeSqrt(a) = sqrt(a^2 + 0.25)`, `SafeDiv(a, b) = a / (b^2 + 0.5)`,
/// `SafeExp(a) = exp(sin a)`.
#[derive(Clone, Debug)]
pub enum Tree {
    X(usize),
    P(usize),
    C(f64),
    Neg(Box<Tree>),
    Abs(Box<Tree>),
    Sin(Box<Tree>),
    Cos(Box<Tree>),
    SafeSqrt(Box<Tree>),
    SafeExp(Box<Tree>),
    Powi(Box<Tree>, i32),
    Add(Box<Tree>, Box<Tree>),
    Sub(Box<Tree>, Box<Tree>),
    Mul(Box<Tree>, Box<Tree>),
    SafeDiv(Box<Tree>, Box<Tree>),
    Min(Box<Tree>, Box<Tree>),
    Max(Box<Tree>, Box<Tree>),
    Lt(Box<Tree>, Box<Tree>),
    Le(Box<Tree>, Box<Tree>),
    If(Box<Tree>, Box<Tree>, Box<Tree>),
}

/// Evaluates the tree over any `Real`, without any simplification of its own.
pub fn build<R: Real>(t: &Tree, x: &[R], p: &[R]) -> R {
    let b = |t: &Tree| build(t, x, p);
    match t {
        Tree::X(i) => x[*i],
        Tree::P(i) => p[*i],
        Tree::C(c) => R::cst(*c),
        Tree::Neg(a) => -b(a),
        Tree::Abs(a) => b(a).abs(),
        Tree::Sin(a) => b(a).sin(),
        Tree::Cos(a) => b(a).cos(),
        Tree::SafeSqrt(a) => (b(a) * b(a) + R::cst(0.25)).sqrt(),
        Tree::SafeExp(a) => b(a).sin().exp(),
        Tree::Powi(a, k) => b(a).powi(*k),
        Tree::Add(a, c) => b(a) + b(c),
        Tree::Sub(a, c) => b(a) - b(c),
        Tree::Mul(a, c) => b(a) * b(c),
        Tree::SafeDiv(a, c) => b(a) / (b(c) * b(c) + R::cst(0.5)),
        Tree::Min(a, c) => b(a).min(b(c)),
        Tree::Max(a, c) => b(a).max(b(c)),
        Tree::Lt(a, c) => b(a).lt(b(c)),
        Tree::Le(a, c) => b(a).le(b(c)),
        Tree::If(c, a, e) => R::if_else(b(c), b(a), b(e)),
    }
}

/// Smallest distance of the point to a kink of the tree (a switch of `abs`,
/// `min`, `max`, a comparison, an `if_else` condition); `+inf` if none.
pub fn kink_margin(t: &Tree, x: &[f64], p: &[f64]) -> f64 {
    let v = |t: &Tree| build::<f64>(t, x, p);
    let m = |t: &Tree| kink_margin(t, x, p);
    match t {
        Tree::X(_) | Tree::P(_) | Tree::C(_) => f64::INFINITY,
        Tree::Abs(a) => v(a).abs().min(m(a)),
        Tree::Neg(a)
        | Tree::Sin(a)
        | Tree::Cos(a)
        | Tree::SafeSqrt(a)
        | Tree::SafeExp(a)
        | Tree::Powi(a, _) => m(a),
        Tree::Add(a, c) | Tree::Sub(a, c) | Tree::Mul(a, c) | Tree::SafeDiv(a, c) => m(a).min(m(c)),
        Tree::Min(a, c) | Tree::Max(a, c) | Tree::Lt(a, c) | Tree::Le(a, c) => {
            (v(a) - v(c)).abs().min(m(a)).min(m(c))
        }
        Tree::If(c, a, e) => {
            // Conditions that are comparisons switch at their own kink (covered by m(c));
            // a general condition switches at zero.
            let own = match **c {
                Tree::Lt(..) | Tree::Le(..) => f64::INFINITY,
                _ => v(c).abs(),
            };
            own.min(m(c)).min(m(a)).min(m(e))
        }
    }
}

/// Whether `powi` with a negative exponent appears (which would need a domain guard).
fn leaf() -> impl Strategy<Value = Tree> {
    prop_oneof![
        4 => (0..NX).prop_map(Tree::X),
        2 => (0..NP).prop_map(Tree::P),
        1 => prop_oneof![Just(0.0), Just(1.0), Just(-1.0), Just(2.0), Just(0.5), -2.0..2.0f64]
            .prop_map(Tree::C),
    ]
}

/// Random trees of depth at most `depth`. Subtrees are sometimes reused on
/// both sides of a binary operation (`a - a`, `a * a`, `min(a, a)`, ...) to
/// exercise hash-consing and the identities.
pub fn tree(depth: u32) -> impl Strategy<Value = Tree> {
    leaf().prop_recursive(depth, 256, 2, |inner| {
        let bx = |t: Tree| Box::new(t);
        prop_oneof![
            inner.clone().prop_map(move |a| Tree::Neg(bx(a))),
            inner.clone().prop_map(move |a| Tree::Abs(bx(a))),
            inner.clone().prop_map(move |a| Tree::Sin(bx(a))),
            inner.clone().prop_map(move |a| Tree::Cos(bx(a))),
            inner.clone().prop_map(move |a| Tree::SafeSqrt(bx(a))),
            inner.clone().prop_map(move |a| Tree::SafeExp(bx(a))),
            (inner.clone(), 0..4i32).prop_map(move |(a, k)| Tree::Powi(bx(a), k)),
            (inner.clone(), inner.clone()).prop_map(move |(a, c)| Tree::Add(bx(a), bx(c))),
            (inner.clone(), inner.clone()).prop_map(move |(a, c)| Tree::Sub(bx(a), bx(c))),
            (inner.clone(), inner.clone()).prop_map(move |(a, c)| Tree::Mul(bx(a), bx(c))),
            (inner.clone(), inner.clone()).prop_map(move |(a, c)| Tree::SafeDiv(bx(a), bx(c))),
            (inner.clone(), inner.clone()).prop_map(move |(a, c)| Tree::Min(bx(a), bx(c))),
            (inner.clone(), inner.clone()).prop_map(move |(a, c)| Tree::Max(bx(a), bx(c))),
            (inner.clone(), inner.clone()).prop_map(move |(a, c)| Tree::Lt(bx(a), bx(c))),
            (inner.clone(), inner.clone()).prop_map(move |(a, c)| Tree::Le(bx(a), bx(c))),
            (inner.clone(), inner.clone(), inner.clone()).prop_map(move |(c, a, e)| Tree::If(
                bx(c),
                bx(a),
                bx(e)
            )),
            (0..6u8, inner.clone()).prop_map(move |(op, a)| {
                let (l, r) = (bx(a.clone()), bx(a));
                match op {
                    0 => Tree::Sub(l, r),
                    1 => Tree::Mul(l, r),
                    2 => Tree::Min(l, r),
                    3 => Tree::Lt(l, r),
                    4 => Tree::Add(l, r),
                    _ => Tree::If(l.clone(), l, r),
                }
            }),
        ]
    })
}

/// A point in `[-1.5, 1.5]^n`.
pub fn point(n: usize) -> impl Strategy<Value = Vec<f64>> {
    proptest::collection::vec(-1.5..1.5f64, n)
}

/// Traces a list of trees into one function with one output per tree.
pub fn trace_trees(name: &str, trees: &[Tree]) -> Function {
    Function::trace(name, NX, NP, |x, p| {
        trees.iter().map(|t| build::<Expr>(t, x, p)).collect()
    })
}

/// `|a - b| <= tol * max(1, |a|, |b|)`, NaN equal to NaN.
pub fn close(a: f64, b: f64, tol: f64) -> bool {
    if a.is_nan() || b.is_nan() {
        return a.is_nan() && b.is_nan();
    }
    if a == b {
        return true;
    }
    (a - b).abs() <= tol * 1f64.max(a.abs()).max(b.abs())
}

/// Panics with context unless all pairs are [`close`].
pub fn assert_close(what: &str, a: &[f64], b: &[f64], tol: f64) {
    assert_eq!(a.len(), b.len(), "{what}: lengths differ");
    for (i, (&u, &v)) in a.iter().zip(b).enumerate() {
        assert!(close(u, v, tol), "{what}[{i}]: {u} vs {v} (tol {tol})");
    }
}

/// Horizon of the unicycle test NLP.
pub const UNI_K: usize = 6;
/// State size (px, py, theta, v).
pub const UNI_NS: usize = 4;
/// Input size (accel, omega).
pub const UNI_NU: usize = 2;
/// Decision variables: states 0..=K then inputs 0..K.
pub const UNI_NX: usize = (UNI_K + 1) * UNI_NS + UNI_K * UNI_NU;
/// Parameters: initial state (4), goal (2), obstacle (2), weights (2).
pub const UNI_NP: usize = 10;

/// A small unicycle MPC NLP. Output 0 is the objective, outputs 1.. the
/// constraints: initial state (4), dynamics (4 per step), and per step
/// `v * clamp(omega, -1, 1)` (a lateral-acceleration bound), `|omega|`, and an
/// ORCA-like case split clearance from an obstacle: behind the robot (projection
/// on its heading < 0) the distance to the obstacle, otherwise the lateral
/// distance `|det(rel, heading)|`, each minus a radius.
pub fn unicycle() -> Function {
    let dt = 0.25;
    Function::trace("unicycle", UNI_NX, UNI_NP, |x, p| {
        let c = Expr::cst;
        let s = |k: usize| &x[k * UNI_NS..(k + 1) * UNI_NS];
        let u = |k: usize| {
            &x[(UNI_K + 1) * UNI_NS + k * UNI_NU..(UNI_K + 1) * UNI_NS + (k + 1) * UNI_NU]
        };
        let (goal, obs, w) = (&p[4..6], &p[6..8], &p[8..10]);
        let mut obj = c(0.0);
        for k in 0..UNI_K {
            let sk = s(k + 1);
            obj = obj + w[0] * ((sk[0] - goal[0]).sq() + (sk[1] - goal[1]).sq());
            obj = obj + w[1] * (u(k)[0].sq() + u(k)[1].sq());
        }
        let mut g = vec![obj];
        for (si, pi) in s(0).iter().zip(p) {
            g.push(*si - *pi);
        }
        for k in 0..UNI_K {
            let (sk, sn, uk) = (s(k), s(k + 1), u(k));
            let dtc = c(dt);
            g.push(sn[0] - (sk[0] + dtc * sk[3] * sk[2].cos()));
            g.push(sn[1] - (sk[1] + dtc * sk[3] * sk[2].sin()));
            g.push(sn[2] - (sk[2] + dtc * uk[1]));
            g.push(sn[3] - (sk[3] + dtc * uk[0]));
        }
        for k in 0..UNI_K {
            let (sk, uk) = (s(k + 1), u(k));
            g.push(sk[3] * uk[1].max(c(-1.0)).min(c(1.0)));
            g.push(uk[1].abs());
            let rel = [obs[0] - sk[0], obs[1] - sk[1]];
            let dir = [sk[2].cos(), sk[2].sin()];
            let proj = rel[0] * dir[0] + rel[1] * dir[1];
            let dist = (rel[0].sq() + rel[1].sq()).sqrt();
            let lateral = (rel[0] * dir[1] - rel[1] * dir[0]).abs();
            g.push(Expr::if_else(proj.lt(c(0.0)), dist, lateral) - c(0.5));
        }
        g
    })
}

/// Number of constraints of [`unicycle`].
pub fn unicycle_m() -> usize {
    UNI_NS + UNI_NS * UNI_K + 3 * UNI_K
}
