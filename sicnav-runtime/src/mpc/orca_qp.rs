//! The ORCA lower-level problem of one human, numerically:
//! the half-planes from [`sicnav_core::orca`] (the very functions the code
//! generator differentiates) and an independent conic solver (Clarabel) for
//!
//! ```text
//!   min |v - v_pref|^2 + w_xi xi^2  s.t.  g_i = a_i . v + a_xi,i xi + c_i >= 0,
//!                                           |v| <= v_max,  xi >= 0
//! ```
//!
//! Used for cold-start initialisation (consistent velocities and multipliers)
//! and to verify that solver predictions are the ORCA optimum.
use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};
use sicnav_core::orca::{agent_line, segment_line};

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
            sc.pos,
            sc.vel,
            sc.radius,
            op,
            ov,
            or,
            sc.inv_tau,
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unconstrained_optimum_is_the_preferred_velocity() {
        let qp = OrcaQp {
            affine: vec![Affine {
                a: [0.0; 2],
                a_xi: 0.0,
                c: 1.0,
            }],
            v_pref: [0.5, -0.2],
            v_max: 1.5,
            w_xi: 1.0,
        };
        let s = solve_orca_qp(&qp).unwrap();
        assert!((s.v[0] - 0.5).abs() < 1e-7 && (s.v[1] + 0.2).abs() < 1e-7);
        assert!(s.xi.abs() < 1e-6);
    }

    #[test]
    fn active_half_plane_and_speed_limit() {
        // v_x >= 1 (with slack), preference (0, 0), w_xi = 1: v_x = 1 - xi, xi = 1/2
        let qp = OrcaQp {
            affine: vec![Affine {
                a: [1.0, 0.0],
                a_xi: 1.0,
                c: -1.0,
            }],
            v_pref: [0.0, 0.0],
            v_max: 1.5,
            w_xi: 1.0,
        };
        let s = solve_orca_qp(&qp).unwrap();
        assert!((s.v[0] - 0.5).abs() < 1e-6, "{s:?}");
        assert!((s.xi - 0.5).abs() < 1e-6);
        assert!((s.lambda[0] - 1.0).abs() < 1e-5, "{s:?}");
        // speed limit active: preference (3, 0), v_max 1.5 => v = (1.5, 0), lambda = (3-1.5)/1.5 = 1
        let qp = OrcaQp {
            affine: vec![Affine {
                a: [0.0; 2],
                a_xi: 0.0,
                c: 1.0,
            }],
            v_pref: [3.0, 0.0],
            v_max: 1.5,
            w_xi: 1.0,
        };
        let s = solve_orca_qp(&qp).unwrap();
        assert!((s.v[0] - 1.5).abs() < 1e-6);
        // stationarity 2(v - vp) + 2 lambda v = 0 => lambda = (vp - v)/v = 1
        assert!((s.lambda[1] - 1.0).abs() < 1e-4, "{s:?}");
    }
}
