//! The ORCA lower-level problem of one human, numerically:
//! the half-planes from [`sicnav_core::orca`] (the very functions the code
//! generator differentiates), and the problem of one human at one step:
//!
//! ```text
//!   min |v - v_pref|^2 + w_xi xi^2  s.t.  g_i = a_i . v + a_xi,i xi + c_i >= 0,
//!                                           |v| <= v_max,  xi >= 0
//! ```
//!
//! Two solvers of it: [`solve_orca_qp_exact`], an active-set enumeration
//! specialised to its three variables, gives the initial guesses of every
//! piece (consistent velocities and multipliers; Clarabel where it finds
//! nothing), and [`solve_orca_qp`] (Clarabel, independent of everything in
//! the generated NLP) verifies that solver predictions are the ORCA optimum.
use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};
use sicnav_core::orca::{agent_line, segment_line, AgentPair};

/// One affine lower-level constraint `a . v + a_xi xi + c >= 0`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Affine {
    /// Velocity coefficients.
    pub a: [f64; 2],
    /// Slack coefficient (1 for agent half-planes, 0 for segments).
    pub a_xi: f64,
    /// Constant.
    pub c: f64,
}

/// The ORCA problem of one human at one step.
#[derive(Clone, Debug, PartialEq)]
pub struct OrcaQp {
    /// Affine constraints (robot, other humans, segments).
    pub affine: Vec<Affine>,
    /// Preferred velocity.
    pub v_pref: [f64; 2],
    /// Speed limit.
    pub v_max: f64,
    /// Slack weight.
    pub w_xi: f64,
}

/// Its solution with multipliers in the model's order
/// (affine..., speed `v_max^2 - |v|^2`, `xi`).
#[derive(Clone, Debug, PartialEq)]
pub struct OrcaSolution {
    /// Velocity.
    pub v: [f64; 2],
    /// Slack.
    pub xi: f64,
    /// Multipliers.
    pub lambda: Vec<f64>,
}

/// Everything needed to build the half-planes of one human (all radii already
/// include the ORCA margin).
#[derive(Clone, Debug)]
pub struct OrcaScene<'a> {
    /// The human's position and velocity.
    pub pos: [f64; 2],
    /// Velocity.
    pub vel: [f64; 2],
    /// Radius.
    pub radius: f64,
    /// Robot position, velocity, radius; `None` when the slot is inactive.
    pub robot: Option<([f64; 2], [f64; 2], f64)>,
    /// Other ORCA humans `(pos, vel, radius, active)`.
    pub others: &'a [([f64; 2], [f64; 2], f64, bool)],
    /// Segments `(a, b, active)`.
    pub segments: &'a [([f64; 2], [f64; 2], bool)],
    /// `1/tau`.
    pub inv_tau: f64,
    /// `1/tau_obst`.
    pub inv_tau_obst: f64,
    /// `1/dt`.
    pub inv_dt: f64,
    /// Responsibility share.
    pub responsibility: f64,
}

/// The affine constraints of a scene, in the model's order, with disabled
/// slots as `g = 1` (exactly as the generated kernels build them).
pub fn affine_constraints(sc: &OrcaScene) -> Vec<Affine> {
    let mut out = Vec::new();
    let off = Affine {
        a: [0.0; 2],
        a_xi: 0.0,
        c: 1.0,
    };
    let active = sc.robot.is_some();
    // the half-plane against another agent, relaxed by xi
    let agent = |op: [f64; 2], ov: [f64; 2], or: f64| {
        let l = agent_line(
            &AgentPair::new(sc.pos, sc.vel, sc.radius, op, ov, or, sc.inv_tau),
            sc.inv_dt,
            sc.responsibility,
        );
        let (n, b) = l.halfplane();
        Affine {
            a: n,
            a_xi: 1.0,
            c: -b,
        }
    };
    out.push(match sc.robot {
        Some((rp, rv, rr)) => agent(rp, rv, rr),
        None => off,
    });
    for &(op, ov, or, on) in sc.others {
        out.push(if active && on { agent(op, ov, or) } else { off });
    }
    for &(a, b, on) in sc.segments {
        let (l, rvo) = segment_line(sc.pos, sc.vel, sc.radius, sc.inv_tau_obst, a, b);
        if active && on && rvo != 0.0 {
            let (n, bb) = l.halfplane();
            out.push(Affine {
                a: n,
                a_xi: 0.0,
                c: -bb,
            });
        } else {
            out.push(off);
        }
    }
    out
}

/// Solves an ORCA QP with Clarabel. `None` if Clarabel fails (it should
/// not: the problem is always feasible thanks to `xi`, unless a segment
/// half-plane excludes the whole speed disc).
pub fn solve_orca_qp(qp: &OrcaQp) -> Option<OrcaSolution> {
    let na = qp.affine.len();
    // variables z = (vx, vy, xi); clarabel minimises 1/2 z'Pz + q'z
    let p = CscMatrix::new(
        3,
        3,
        vec![0, 1, 2, 3],
        vec![0, 1, 2],
        vec![2.0, 2.0, 2.0 * qp.w_xi],
    );
    let q = vec![-2.0 * qp.v_pref[0], -2.0 * qp.v_pref[1], 0.0];
    // rows: affine (na) [-a, -a_xi] s <= c ; xi >= 0 ; SOC (v_max, v)
    let m = na + 1 + 3;
    let mut cols: [Vec<(usize, f64)>; 3] = [vec![], vec![], vec![]];
    for (r, g) in qp.affine.iter().enumerate() {
        if g.a[0] != 0.0 {
            cols[0].push((r, -g.a[0]));
        }
        if g.a[1] != 0.0 {
            cols[1].push((r, -g.a[1]));
        }
        if g.a_xi != 0.0 {
            cols[2].push((r, -g.a_xi));
        }
    }
    cols[2].push((na, -1.0));
    cols[0].push((na + 2, -1.0));
    cols[1].push((na + 3, -1.0));
    let mut colptr = vec![0usize];
    let (mut rowval, mut nzval) = (vec![], vec![]);
    for c in &cols {
        for &(r, v) in c {
            rowval.push(r);
            nzval.push(v);
        }
        colptr.push(rowval.len());
    }
    let a = CscMatrix::new(m, 3, colptr, rowval, nzval);
    let mut b: Vec<f64> = qp.affine.iter().map(|g| g.c).collect();
    b.push(0.0);
    b.extend([qp.v_max, 0.0, 0.0]);
    let cones = [
        SupportedConeT::NonnegativeConeT(na + 1),
        SupportedConeT::SecondOrderConeT(3),
    ];
    let settings = DefaultSettings {
        verbose: false,
        tol_gap_abs: 1e-12,
        tol_gap_rel: 1e-12,
        tol_feas: 1e-12,
        ..DefaultSettings::default()
    };
    let mut solver = DefaultSolver::new(&p, &q, &a, &b, &cones, settings).ok()?;
    solver.solve();
    match solver.solution.status {
        SolverStatus::Solved | SolverStatus::AlmostSolved => {}
        _ => return None,
    }
    let z = &solver.solution.z;
    let x = &solver.solution.x;
    let mut lambda: Vec<f64> = z[..na].to_vec();
    // SOC dual z0 relates to the quadratic form's multiplier by lambda = z0 / (2 v_max)
    lambda.push(z[na + 1] / (2.0 * qp.v_max));
    lambda.push(z[na]);
    Some(OrcaSolution {
        v: [x[0], x[1]],
        xi: x[2],
        lambda,
    })
}

/// A linear constraint `a . (v, xi) + c >= 0` of the active-set search.
#[derive(Clone, Copy)]
struct Lin {
    a: [f64; 3],
    c: f64,
}

/// The minimiser of `(1 + mu) |v|^2 - 2 v_pref . v + w_xi xi^2` on the
/// affine set where every row of `act` holds with equality, and the rows'
/// multipliers (`None` when the rows are dependent).
fn equality_qp(qp: &OrcaQp, mu: f64, rows: &[Lin], act: &[usize]) -> Option<([f64; 3], [f64; 3])> {
    // H = diag(h), q = (-2 v_pref, 0): z = H^-1 (A^T lambda - q) with
    // (A H^-1 A^T) lambda = A H^-1 q - c
    let h = [2.0 * (1.0 + mu), 2.0 * (1.0 + mu), 2.0 * qp.w_xi];
    let q = [-2.0 * qp.v_pref[0], -2.0 * qp.v_pref[1], 0.0];
    let k = act.len();
    let mut m = [[0.0f64; 3]; 3];
    let mut r = [0.0f64; 3];
    for (i, &ri) in act.iter().enumerate() {
        let a = rows[ri].a;
        for (j, &rj) in act.iter().enumerate() {
            let b = rows[rj].a;
            m[i][j] = (0..3).map(|d| a[d] * b[d] / h[d]).sum();
        }
        r[i] = (0..3).map(|d| a[d] * q[d] / h[d]).sum::<f64>() - rows[ri].c;
    }
    let lam = solve_small(&m, &r, k)?;
    let mut z = [0.0; 3];
    for d in 0..3 {
        let mut at = 0.0;
        for (i, &ri) in act.iter().enumerate() {
            at += rows[ri].a[d] * lam[i];
        }
        z[d] = (at - q[d]) / h[d];
    }
    Some((z, lam))
}

/// Solves the `k x k` (k <= 3) symmetric positive semi-definite system by
/// Gaussian elimination with partial pivoting; `None` when (nearly) singular.
fn solve_small(m: &[[f64; 3]; 3], r: &[f64; 3], k: usize) -> Option<[f64; 3]> {
    let mut a = *m;
    let mut b = *r;
    let scale = (0..k).map(|i| a[i][i].abs()).fold(0.0f64, f64::max);
    for col in 0..k {
        let piv = (col..k).max_by(|&i, &j| a[i][col].abs().total_cmp(&a[j][col].abs()))?;
        if a[piv][col].abs() <= 1e-12 * scale.max(1e-300) {
            return None;
        }
        a.swap(col, piv);
        b.swap(col, piv);
        let (top, rest) = a.split_at_mut(col + 1);
        let pivot = top[col];
        for (i, row) in rest.iter_mut().enumerate().take(k - col - 1) {
            let f = row[col] / pivot[col];
            for (x, p) in row[col..k].iter_mut().zip(&pivot[col..k]) {
                *x -= f * p;
            }
            b[col + 1 + i] -= f * b[col];
        }
    }
    let mut x = [0.0; 3];
    for i in (0..k).rev() {
        let s: f64 = (i + 1..k).map(|j| a[i][j] * x[j]).sum();
        x[i] = (b[i] - s) / a[i][i];
    }
    Some(x)
}

/// Solves an ORCA QP exactly, by enumerating the active sets of at most
/// three of its linear constraints (agent and segment half-planes, `xi >= 0`),
/// with and without the speed limit: the objective is strictly convex, so the
/// first set whose equality-constrained minimiser is feasible with
/// non-negative multipliers is the optimum. With the speed limit active its
/// multiplier `mu` is the root of `|v(mu)|^2 = v_max^2`, non-increasing in
/// `mu` (the derivative of a concave dual function), found by bisection.
/// About a microsecond where Clarabel takes tens; the same contract as
/// [`solve_orca_qp`] (`None` when nothing passes, which Clarabel then tries).
pub fn solve_orca_qp_exact(qp: &OrcaQp) -> Option<OrcaSolution> {
    let na = qp.affine.len();
    if !(qp.v_max > 0.0 && qp.w_xi > 0.0) {
        return None;
    }
    // the non-trivial linear rows (index into the model's order); a row
    // without variables is a constant: satisfied, or the QP is infeasible
    let mut rows = [Lin {
        a: [0.0; 3],
        c: 0.0,
    }; 16];
    let mut index = [0usize; 16];
    let mut n = 0;
    for (i, g) in qp.affine.iter().enumerate() {
        if g.a == [0.0, 0.0] && g.a_xi == 0.0 {
            if g.c < 0.0 {
                return None;
            }
            continue;
        }
        if n == rows.len() - 1 {
            return None;
        }
        rows[n] = Lin {
            a: [g.a[0], g.a[1], g.a_xi],
            c: g.c,
        };
        index[n] = i;
        n += 1;
    }
    // xi >= 0
    rows[n] = Lin {
        a: [0.0, 0.0, 1.0],
        c: 0.0,
    };
    index[n] = na + 1;
    n += 1;
    let rows = &rows[..n];
    let r2 = qp.v_max * qp.v_max;
    let tol = 1e-12 * (1.0 + qp.v_pref[0].abs() + qp.v_pref[1].abs() + qp.v_max);
    let check = |z: &[f64; 3], lam: &[f64; 3], act: &[usize], mu: f64| {
        let feasible = rows.iter().enumerate().all(|(i, r)| {
            act.contains(&i) || r.a[0] * z[0] + r.a[1] * z[1] + r.a[2] * z[2] + r.c >= -tol
        });
        feasible
            && lam[..act.len()].iter().all(|&l| l >= -tol)
            && mu >= 0.0
            && z[0] * z[0] + z[1] * z[1] <= r2 * (1.0 + 1e-12) + tol
    };
    let mut act = [0usize; 3];
    for k in 0..=3.min(n) {
        // every k-subset of the rows, in lexicographic order
        for (i, a) in act.iter_mut().enumerate().take(k) {
            *a = i;
        }
        loop {
            let set = &act[..k];
            for speed in [false, true] {
                let found = if speed {
                    speed_active(qp, rows, set, r2)
                } else {
                    equality_qp(qp, 0.0, rows, set).map(|(z, l)| (z, l, 0.0))
                };
                if let Some((z, lam, mu)) = found {
                    if check(&z, &lam, set, mu) && (speed || z[0] * z[0] + z[1] * z[1] <= r2) {
                        let mut lambda = vec![0.0; na + 2];
                        for (i, &ri) in set.iter().enumerate() {
                            lambda[index[ri]] = lam[i].max(0.0);
                        }
                        lambda[na] = mu;
                        return Some(OrcaSolution {
                            v: [z[0], z[1]],
                            xi: z[2].max(0.0),
                            lambda,
                        });
                    }
                }
            }
            // next subset
            let mut i = k;
            loop {
                if i == 0 {
                    break;
                }
                i -= 1;
                if act[i] < n - k + i {
                    act[i] += 1;
                    for j in i + 1..k {
                        act[j] = act[j - 1] + 1;
                    }
                    i = usize::MAX;
                    break;
                }
            }
            if i != usize::MAX {
                break;
            }
        }
    }
    None
}

/// The minimiser on the set's affine subspace with `|v| = v_max`, and its
/// multipliers and `mu`, or `None` when the speed limit is not active there.
fn speed_active(
    qp: &OrcaQp,
    rows: &[Lin],
    set: &[usize],
    r2: f64,
) -> Option<([f64; 3], [f64; 3], f64)> {
    let phi = |mu: f64| {
        equality_qp(qp, mu, rows, set).map(|(z, l)| (z[0] * z[0] + z[1] * z[1] - r2, z, l))
    };
    let (f0, _, _) = phi(0.0)?;
    if f0 <= 0.0 {
        return None;
    }
    let mut hi = 1.0;
    loop {
        let (f, z, l) = phi(hi)?;
        if f <= 0.0 {
            if f == 0.0 {
                return Some((z, l, hi));
            }
            break;
        }
        hi *= 4.0;
        if hi > 1e12 {
            return None;
        }
    }
    let mut lo = 0.0;
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            break;
        }
        let (f, _, _) = phi(mid)?;
        if f > 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let (_, z, l) = phi(hi)?;
    Some((z, l, hi))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn one_row(a: [f64; 2], a_xi: f64, c: f64, v_pref: [f64; 2]) -> OrcaQp {
        OrcaQp {
            affine: vec![Affine { a, a_xi, c }],
            v_pref,
            v_max: 1.5,
            w_xi: 1.0,
        }
    }

    type Solver = fn(&OrcaQp) -> Option<OrcaSolution>;

    /// Both solvers, with the tolerance each is held to.
    fn solvers() -> [(Solver, f64); 2] {
        [(solve_orca_qp, 1e-5), (solve_orca_qp_exact, 1e-10)]
    }

    #[test]
    fn unconstrained_optimum_is_the_preferred_velocity() {
        for (solve, tol) in solvers() {
            let s = solve(&one_row([0.0; 2], 0.0, 1.0, [0.5, -0.2])).unwrap();
            assert!((s.v[0] - 0.5).abs() < tol && (s.v[1] + 0.2).abs() < tol);
            assert!(s.xi.abs() < tol);
        }
    }

    #[test]
    fn active_half_plane_and_speed_limit() {
        for (solve, tol) in solvers() {
            // v_x >= 1 (with slack), preference (0, 0), w_xi = 1: v_x = 1 - xi, xi = 1/2
            let s = solve(&one_row([1.0, 0.0], 1.0, -1.0, [0.0, 0.0])).unwrap();
            assert!((s.v[0] - 0.5).abs() < tol, "{s:?}");
            assert!((s.xi - 0.5).abs() < tol);
            assert!((s.lambda[0] - 1.0).abs() < 10.0 * tol, "{s:?}");
            // speed limit active: preference (3, 0), v_max 1.5 => v = (1.5, 0);
            // stationarity 2(v - vp) + 2 lambda v = 0 => lambda = (vp - v)/v = 1
            let s = solve(&one_row([0.0; 2], 0.0, 1.0, [3.0, 0.0])).unwrap();
            assert!((s.v[0] - 1.5).abs() < tol);
            assert!((s.lambda[1] - 1.0).abs() < 10.0 * tol, "{s:?}");
        }
    }

    #[test]
    fn a_segment_excluding_the_speed_disc_is_infeasible() {
        assert!(solve_orca_qp_exact(&one_row([1.0, 0.0], 0.0, -2.0, [0.0, 0.0])).is_none());
    }
}

#[cfg(test)]
mod exact_tests {
    use super::*;
    use proptest::prelude::*;

    fn objective(qp: &OrcaQp, s: &OrcaSolution) -> f64 {
        (s.v[0] - qp.v_pref[0]).powi(2) + (s.v[1] - qp.v_pref[1]).powi(2) + qp.w_xi * s.xi * s.xi
    }

    /// The largest constraint violation of `s` (affine rows, speed, `xi >= 0`).
    fn violation(qp: &OrcaQp, s: &OrcaSolution) -> f64 {
        let speed = qp.v_max.powi(2) - s.v[0].powi(2) - s.v[1].powi(2);
        qp.affine
            .iter()
            .map(|g| g.a[0] * s.v[0] + g.a[1] * s.v[1] + g.a_xi * s.xi + g.c)
            .chain([speed, s.xi])
            .fold(0.0f64, |m, g| m.max(-g))
    }

    /// The KKT conditions of `s` (model order of the multipliers): max residual.
    fn kkt_residual(qp: &OrcaQp, s: &OrcaSolution) -> f64 {
        let na = qp.affine.len();
        let mut e = 0.0f64;
        // stationarity in v and xi
        let mut gv = [2.0 * (s.v[0] - qp.v_pref[0]), 2.0 * (s.v[1] - qp.v_pref[1])];
        let mut gx = 2.0 * qp.w_xi * s.xi - s.lambda[na + 1];
        for (g, &l) in qp.affine.iter().zip(&s.lambda) {
            gv[0] -= l * g.a[0];
            gv[1] -= l * g.a[1];
            gx -= l * g.a_xi;
            let val = g.a[0] * s.v[0] + g.a[1] * s.v[1] + g.a_xi * s.xi + g.c;
            e = e
                .max((-val).max(0.0))
                .max((l * val).abs())
                .max((-l).max(0.0));
        }
        let mu = s.lambda[na];
        gv[0] += 2.0 * mu * s.v[0];
        gv[1] += 2.0 * mu * s.v[1];
        let sp = qp.v_max.powi(2) - s.v[0].powi(2) - s.v[1].powi(2);
        e = e
            .max((-sp).max(0.0))
            .max((mu * sp).abs())
            .max((-mu).max(0.0));
        e = e.max((s.lambda[na + 1] * s.xi).abs()).max((-s.xi).max(0.0));
        e.max(gv[0].abs()).max(gv[1].abs()).max(gx.abs())
    }

    fn arb_qp() -> impl Strategy<Value = OrcaQp> {
        let line = (
            -std::f64::consts::PI..std::f64::consts::PI,
            -2.0..1.0f64,
            prop::bool::ANY,
            0..5u8,
        )
            .prop_map(|(ang, off, agent, kind)| {
                if kind == 0 {
                    // a disabled slot
                    Affine {
                        a: [0.0; 2],
                        a_xi: 0.0,
                        c: 1.0,
                    }
                } else {
                    Affine {
                        a: [ang.cos(), ang.sin()],
                        a_xi: if agent { 1.0 } else { 0.0 },
                        c: off,
                    }
                }
            });
        (
            prop::collection::vec(line, 1..9),
            -2.5..2.5f64,
            -2.5..2.5f64,
            0.5..2.0f64,
            0.1..10.0f64,
        )
            .prop_map(|(affine, px, py, v_max, w_xi)| OrcaQp {
                affine,
                v_pref: [px, py],
                v_max,
                w_xi,
            })
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(2000))]
        /// Where Clarabel solves the QP, the exact solver finds an optimum at
        /// least as good, with multipliers that satisfy the KKT conditions
        /// (sufficient here: the QP is convex).
        #[test]
        fn exact_agrees_with_clarabel(qp in arb_qp()) {
            let reference = solve_orca_qp(&qp);
            let exact = solve_orca_qp_exact(&qp);
            if let Some(r) = &reference {
                let e = exact.as_ref().expect("the exact solver finds what Clarabel finds");
                // Clarabel stops early where xi is weakly weighted (xi = 9e-4
                // at w_xi = 0.1 instead of 0): compare the objectives, and
                // the velocities loosely; the exact KKT residual is the proof
                // Clarabel's point may also violate a constraint a little
                // (the speed limit by 1.1e-6 in one case), which can buy it a
                // lower objective: by at most the multipliers times the
                // violation, to first order
                let (fe, fr) = (objective(&qp, e), objective(&qp, r));
                let bought = e.lambda.iter().sum::<f64>() * violation(&qp, r);
                prop_assert!(fe <= fr + 1e-7 * (1.0 + fr) + 2.0 * bought,
                    "{fe} vs {fr}: {e:?} vs {r:?}");
                prop_assert!((e.v[0] - r.v[0]).abs() < 1e-3 && (e.v[1] - r.v[1]).abs() < 1e-3,
                    "{e:?} vs {r:?}");
                prop_assert!(kkt_residual(&qp, e) < 1e-8, "kkt {} {e:?}", kkt_residual(&qp, e));
            }
            if let Some(e) = &exact {
                prop_assert!(kkt_residual(&qp, e) < 1e-8, "kkt {} {e:?}", kkt_residual(&qp, e));
            }
        }
    }
}
