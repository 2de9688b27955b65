//! The SICNav bilevel MPC and the CVMM baseline as block kernels, written once
//! over [`Real`] (evaluated in `f64` by tests, traced to [`sicnav_symbolic::Expr`]
//! by the generator).
//!
//! # Upper level (step `t = 0..K-1`, the stage kernel)
//! Cost: `w_pos,t |p_{t+1} - r_{t+1}|^2 + w_vdot v_dot_{t+1}^2 + w_omega omega_{t+1}^2
//! + w_omegadot omegadot_{t+1}^2 + sum_c (rho_1 sigma_c + rho_2 sigma_c^2)`.
//!
//! Robot (kinematic unicycle, problem.md): `theta+ = theta + dt w`,
//! `x+ = x + dt v cos(theta+)`, `y+ = y + dt v sin(theta+)`, `v+ = v_cmd`,
//! `omega+ = w_cmd`, `v_dot+ = (v_cmd - v)/dt`, `omegadot+ = (w_cmd - omega)/dt`.
//!
//! Clearance (`>= 0`, softened by `sigma >= 0`): `|p_r - p_h|^2 - (r_r + r_h + m_h)^2`
//! for ORCA and constant-velocity humans, `dist^2(p_r, segment) - (r_r + m_s)^2`
//! kept on the robot's side of the segment where it projects inside it
//! ([`sicnav_core::model::sided_dist_sq_point_segment`]; the side is a
//! parameter: 0 for the plain distance).
//!
//! # Lower level (each ORCA human `j`, each step), replaced by its KKT conditions
//! `v* = argmin |v - v_pref|^2 + w_xi xi^2` s.t. `g_i(v, xi) >= 0` with
//! `g = n.v - b + xi` (robot, other ORCA humans), `g = n.v - b` (segments),
//! `g = v_max^2 - |v|^2`, `g = xi`. The velocity variable is the human's next
//! state velocity `v_{t+1}`; `p_{t+1} = p_t + dt v_{t+1}`. KKT rows:
//! stationarity `2(v - v_pref) - sum lambda_i a_i + 2 lambda_speed v = 0`,
//! `2 w_xi xi - sum_{agents} lambda_i - lambda_xi = 0`, relaxed
//! complementarity `lambda_i g_i - tau = 0` (the solver drives `tau` to its
//! final value), `g_i >= 0`, and `lambda_i >= 0` (a bound). Disabled slots
//! (inactive human or segment, or RVO2 adding no line) become `g_i = 1`.
//!
//! Frozen pieces (parameters, used where `freeze_cases = 1`): the ORCA case of
//! each agent line, and the active set of each lower level, where the
//! complementarity row becomes `g_i = 0` (active) or `lambda_i = 0`
//! (inactive), the other sign condition staying a constraint. A piece is a
//! smooth NLP without complementarity; the runtime chooses the pieces.
use sicnav_core::layout::{Layout, CASE_FLAGS, NH, NU, NX_ROBOT, STAGE_PARAMS};
use sicnav_core::model::{pref_velocity, robot_step, sided_dist_sq_point_segment, step_midpoints};
use sicnav_core::orca::{
    agent_case, agent_case_margins, agent_line_in_case, case_region_rows, segment_line, AgentCase,
    AgentPair,
};
use sicnav_core::problem::{EQ, INEQ};
use sicnav_core::real::v2;
use sicnav_core::Real;

/// The rows of one block: values, kinds and names.
pub struct Rows<S> {
    /// `[cost, g_0, g_1, ...]`.
    pub values: Vec<S>,
    /// Kinds of `g` ([`EQ`], [`INEQ`]).
    pub kinds: Vec<u8>,
    /// Names of `g`.
    pub names: Vec<String>,
}

impl<S: Real> Rows<S> {
    fn new(cost: S) -> Self {
        Rows {
            values: vec![cost],
            kinds: vec![],
            names: vec![],
        }
    }
    fn eq(&mut self, v: S, name: impl Into<String>) {
        self.values.push(v);
        self.kinds.push(EQ);
        self.names.push(name.into());
    }
    fn ineq(&mut self, v: S, name: impl Into<String>) {
        self.values.push(v);
        self.kinds.push(INEQ);
        self.names.push(name.into());
    }
}

/// The initial block: `x_0 = x0`, `h_0^j = h0^j` (cost 0).
pub fn init_block<S: Real>(l: &Layout, x: &[S], p: &[S]) -> Rows<S> {
    let mut r = Rows::new(S::cst(0.0));
    const NAMES: [&str; 7] = ["x", "y", "theta", "v", "omega", "v_dot", "omega_dot"];
    for (i, name) in NAMES.iter().enumerate() {
        r.eq(x[i] - p[l.common.x0 + i], format!("initial robot {name}"));
    }
    for j in 0..l.n_orca {
        for i in 0..NH {
            r.eq(
                x[NX_ROBOT + NH * j + i] - p[l.p_orca(j) + i],
                format!("initial human {j} state {i}"),
            );
        }
    }
    r
}

/// Offsets in the robot stage kernel's local variable vector (see
/// [`Layout::stage_var_map`]).
pub struct StageLocal {
    /// `x_t`.
    pub x: usize,
    /// `u_t`.
    pub u: usize,
    /// `x_{t+1}`.
    pub xn: usize,
    /// `h_{t+1}^j = (p, v)` of ORCA human j.
    pub human: Vec<usize>,
    /// First clearance slack.
    pub sigma: usize,
}

impl StageLocal {
    /// Offsets for a layout.
    pub fn new(l: &Layout) -> StageLocal {
        let u = NX_ROBOT;
        let xn = u + NU;
        let base = xn + NX_ROBOT;
        StageLocal {
            x: 0,
            u,
            xn,
            human: (0..l.n_orca).map(|j| base + NH * j).collect(),
            sigma: base + NH * l.n_orca,
        }
    }
}

/// An affine lower-level constraint `g = a . v + a_xi xi + c` (or the speed
/// constraint, which is handled apart).
struct Affine<S> {
    a: [S; 2],
    a_xi: S,
    c: S,
    name: String,
}

/// The stage kernel of step t (the same code for every t; `t` enters through
/// the step parameters).
pub fn stage_block<S: Real>(l: &Layout, dt: f64, x: &[S], p: &[S]) -> Rows<S> {
    let c = &l.common;
    let o = StageLocal::new(l);
    let one = S::cst(1.0);
    let xt = &x[o.x..o.x + NX_ROBOT];
    let u = &x[o.u..o.u + NU];
    let xn = &x[o.xn..o.xn + NX_ROBOT];
    let ps = c.len;
    debug_assert_eq!(p.len(), c.len + STAGE_PARAMS);
    let r_ref = [p[ps], p[ps + 1]];
    let w_pos = p[ps + 2];
    let t_next = p[ps + 3];
    let sig = &x[o.sigma..o.sigma + l.n_coll];

    // ---- cost
    // heading alignment (set on the last step while the robot faces away)
    let heading = p[ps + 4] * (one - (xn[2].cos() * p[ps + 5] + xn[2].sin() * p[ps + 6]));
    let mut cost = w_pos * (v2::norm_sq(v2::sub([xn[0], xn[1]], r_ref)))
        + heading
        + p[c.w_v_dot] * xn[5].sq()
        + p[c.w_omega] * xn[4].sq()
        + p[c.w_omega_dot] * xn[6].sq();
    for &s in sig {
        cost = cost + p[c.slack_l1] * s + p[c.slack_l2] * s.sq();
    }
    let mut rows = Rows::new(cost);

    // ---- robot dynamics
    let next = robot_step(xt, u, dt);
    for (i, v) in next.into_iter().enumerate() {
        rows.eq(xn[i] - v, format!("robot dynamics {i}"));
    }

    // ---- clearance at t+1, and at the step's midpoint (same slack)
    let pr = [xn[0], xn[1]];
    let pr_prev = [xt[0], xt[1]];
    let rr = p[c.robot_radius];
    let mut ci = 0;
    // robot-human clearance: (position, velocity, radius, active flag, name)
    let humans = (0..l.n_orca)
        .map(|j| {
            let (b, q) = (o.human[j], l.p_orca(j));
            (
                [x[b], x[b + 1]],
                [x[b + 2], x[b + 3]],
                p[q + 4],
                p[q + 8],
                format!("clearance robot-human {j} (orca)"),
            )
        })
        .chain((0..l.n_cv).map(|k| {
            let q = l.p_cv(k);
            let ph = [p[q] + t_next * p[q + 2], p[q + 1] + t_next * p[q + 3]];
            (
                ph,
                [p[q + 2], p[q + 3]],
                p[q + 4],
                p[q + 5],
                format!("clearance robot-human {k} (cv)"),
            )
        }));
    for (ph, vh, rh, on, name) in humans {
        let rsum = rr + rh + p[c.human_margin];
        let d = v2::norm_sq(v2::sub(pr, ph)) - rsum.sq();
        rows.ineq(S::if_else(on, d, one) + sig[ci], name.clone());
        let (mr, mh) = step_midpoints(pr_prev, pr, ph, vh, dt);
        let dm = v2::norm_sq(v2::sub(mr, mh)) - rsum.sq();
        rows.ineq(
            S::if_else(on, S::if_else(p[c.midpoint_clearance], dm, one), one) + sig[ci],
            format!("{name} midpoint"),
        );
        ci += 1;
    }
    for s in 0..l.n_seg {
        let q = l.p_seg(s);
        let d = sided_dist_sq_point_segment(pr, [p[q], p[q + 1]], [p[q + 2], p[q + 3]], p[q + 5])
            - (rr + p[c.segment_margin]).sq();
        rows.ineq(
            S::if_else(p[q + 4], d, one) + sig[ci],
            format!("clearance robot-segment {s}"),
        );
        ci += 1;
    }
    rows
}

/// Offsets in the human kernel's local variable vector (see
/// [`Layout::human_var_map`]): `x_t (7), h_t (4), h_{t+1} (4), xi, lambda (n_ll),
/// h_t^k (4) of each other ORCA human`.
pub struct HumanLocal {
    /// `h_t` of this human.
    pub h: usize,
    /// `h_{t+1}`.
    pub hn: usize,
    /// `xi`.
    pub xi: usize,
    /// First multiplier.
    pub lam: usize,
    /// `h_t^k` of the other humans, in slot order.
    pub others: Vec<usize>,
}

impl HumanLocal {
    /// Offsets for a layout.
    pub fn new(l: &Layout) -> HumanLocal {
        let h = NX_ROBOT;
        let lam = h + 2 * NH + 1;
        let o0 = lam + l.n_ll;
        HumanLocal {
            h,
            hn: h + NH,
            xi: h + 2 * NH,
            lam,
            others: (0..l.n_orca.saturating_sub(1))
                .map(|k| o0 + NH * k)
                .collect(),
        }
    }
}

/// The human kernel: ORCA human in local slot 0 (the parameters are reordered
/// by [`Layout::human_par_map`]) at one step: its dynamics and the KKT
/// conditions of its lower level. Cost 0.
pub fn human_block<S: Real>(l: &Layout, dt: f64, x: &[S], p: &[S]) -> Rows<S> {
    let c = &l.common;
    let o = HumanLocal::new(l);
    let zero = S::cst(0.0);
    let one = S::cst(1.0);
    let two = S::cst(2.0);
    let inv_dt = S::cst(1.0 / dt);
    let dts = S::cst(dt);
    let mut rows = Rows::new(zero);
    let xt = &x[0..NX_ROBOT];
    let robot_pos = [xt[0], xt[1]];
    let robot_vel = [xt[3] * xt[2].cos(), xt[3] * xt[2].sin()];
    let margin = p[c.radius_margin];
    let robot_r_orca = p[c.robot_radius] + margin;
    let h = [x[o.h], x[o.h + 1], x[o.h + 2], x[o.h + 3]];
    let hn = [x[o.hn], x[o.hn + 1], x[o.hn + 2], x[o.hn + 3]];
    let xi = x[o.xi];
    let lam = &x[o.lam..o.lam + l.n_ll];
    let pj = l.p_orca(0);
    let active_j = p[pj + 8];
    let rj = p[pj + 4] + margin;
    let pos = [h[0], h[1]];
    let vel = [h[2], h[3]];
    let v = [hn[2], hn[3]];
    rows.eq(hn[0] - (h[0] + dts * hn[2]), "human dynamics x");
    rows.eq(hn[1] - (h[1] + dts * hn[3]), "human dynamics y");

    let mut aff: Vec<Affine<S>> = Vec::with_capacity(l.n_ll);
    let agent = |line: sicnav_core::orca::Line<S>, on: S, name: String| {
        let (n, b) = line.halfplane();
        Affine {
            a: [S::if_else(on, n[0], zero), S::if_else(on, n[1], zero)],
            a_xi: S::if_else(on, one, zero),
            c: S::if_else(on, -b, one),
            name,
        }
    };
    // The agent line against (position, velocity, radius) in its case: the
    // frozen flags of the parameters where `freeze_cases` is 1, else the case
    // of the current variables.
    let freeze = p[c.freeze_cases];
    // Each frozen case is kept by constraints on the margins of its tests
    // (`region`), so a solution of the piece is in the piece; the tests with
    // a jump of the half-plane (collision, leg side) keep `REGION_EPS` off
    // their boundary.
    let mut region: Vec<(S, String)> = Vec::new();
    let mut line_k = |k: usize, op: [S; 2], ov: [S; 2], orad: S, on: S, name: &str| {
        let pair = AgentPair::new(pos, vel, rj, op, ov, orad, p[c.inv_tau]);
        let live = agent_case(&pair);
        let f = c.len + CASE_FLAGS * k;
        let frozen = freeze * p[f];
        let case = AgentCase {
            no_collision: S::if_else(frozen, p[f + 1], live.no_collision),
            on_circle: S::if_else(frozen, p[f + 2], live.on_circle),
            is_left: S::if_else(frozen, p[f + 3], live.is_left),
        };
        let m = agent_case_margins(&pair);
        let rows = case_region_rows(on * frozen, [p[f + 1], p[f + 2], p[f + 3]], m);
        for (r, test) in rows
            .into_iter()
            .zip(["collision", "cut-off circle", "leg side"])
        {
            region.push((r, format!("{name} case region ({test})")));
        }
        let line = agent_line_in_case(&pair, inv_dt, p[c.responsibility], &case);
        agent(line, on, name.to_string())
    };
    aff.push(line_k(
        0,
        robot_pos,
        robot_vel,
        robot_r_orca,
        active_j,
        "ORCA vs robot",
    ));
    for (m, &b) in o.others.iter().enumerate() {
        let pk = l.p_orca(m + 1);
        aff.push(line_k(
            m + 1,
            [x[b], x[b + 1]],
            [x[b + 2], x[b + 3]],
            p[pk + 4] + margin,
            active_j * p[pk + 8],
            &format!("ORCA vs other human {m}"),
        ));
    }
    // this human's own lower-level segments (its nearest, packed per human)
    for s in 0..l.n_seg_orca {
        let q = l.p_orca_seg(0, s);
        let (line, rvo_on) = segment_line(
            pos,
            vel,
            rj,
            p[c.inv_tau_obst],
            [p[q], p[q + 1]],
            [p[q + 2], p[q + 3]],
        );
        let on = active_j * p[q + 4] * rvo_on;
        let (n, b) = line.halfplane();
        aff.push(Affine {
            a: [S::if_else(on, n[0], zero), S::if_else(on, n[1], zero)],
            a_xi: zero,
            c: S::if_else(on, -b, one),
            name: format!("ORCA vs segment {s}"),
        });
    }
    let vmax = p[c.human_max_speed];
    let goal = [p[pj + 5], p[pj + 6]];
    let vpref = pref_velocity(pos, goal, p[pj + 7], vmax, dt);

    // stationarity
    let n_aff = aff.len();
    let lam_speed = lam[n_aff];
    let lam_xi = lam[n_aff + 1];
    let mut st = [
        two * (v[0] - vpref[0]) + two * lam_speed * v[0],
        two * (v[1] - vpref[1]) + two * lam_speed * v[1],
    ];
    let mut st_xi = two * p[c.slack_weight] * xi - lam_xi;
    for (i, g) in aff.iter().enumerate() {
        st[0] = st[0] - lam[i] * g.a[0];
        st[1] = st[1] - lam[i] * g.a[1];
        st_xi = st_xi - lam[i] * g.a_xi;
    }
    rows.eq(st[0], "ORCA stationarity vx");
    rows.eq(st[1], "ORCA stationarity vy");
    rows.eq(st_xi, "ORCA stationarity xi");

    // constraint values, complementarity, feasibility
    let mut gs: Vec<(S, String)> = aff
        .into_iter()
        .map(|g| (v2::dot(g.a, v) + g.a_xi * xi + g.c, g.name))
        .collect();
    gs.push((vmax.sq() - v2::norm_sq(v), "ORCA speed".to_string()));
    gs.push((xi, "ORCA slack".to_string()));
    // Complementarity: relaxed `lambda_i g_i = tau` where the active set is
    // live; in a frozen active set `g_i = 0` (active; `lambda_i >= 0` stays a
    // bound) or `lambda_i = 0` (inactive; `g_i >= 0` stays a constraint), so
    // the pieces' boundaries are constraints and every solution of a piece is
    // an exact lower-level solution.
    let tau = p[c.tau_relax];
    let fa = c.len + l.n_orca * CASE_FLAGS;
    for (i, (g, name)) in gs.iter().enumerate() {
        let frozen = freeze * p[fa + 2 * i];
        let active = p[fa + 2 * i + 1];
        rows.eq(
            S::if_else(frozen, S::if_else(active, *g, lam[i]), lam[i] * *g - tau),
            format!("{name} complementarity"),
        );
    }
    for (i, (g, name)) in gs.into_iter().enumerate() {
        let frozen_active = freeze * p[fa + 2 * i] * p[fa + 2 * i + 1];
        rows.ineq(
            S::if_else(frozen_active, one, g),
            format!("{name} feasibility"),
        );
    }
    for (r, name) in region {
        rows.ineq(r, name);
    }
    rows
}

/// Variable bounds `[xl (n_x), xu (n_x)]` as functions of the parameters.
pub fn bounds<S: Real>(l: &Layout, p: &[S]) -> Vec<S> {
    use sicnav_core::problem::BOUND_INF;
    let c = &l.common;
    let inf = S::cst(2.0 * BOUND_INF);
    let mut lo = vec![-inf; l.n_x];
    let mut hi = vec![inf; l.n_x];
    for t in 0..l.horizon {
        let u = l.u(t);
        lo[u] = p[c.v_min];
        hi[u] = p[c.v_max];
        lo[u + 1] = -p[c.omega_max];
        hi[u + 1] = p[c.omega_max];
        let xn = l.x(t + 1);
        lo[xn + 5] = -p[c.decel_max];
        hi[xn + 5] = p[c.accel_max];
        lo[xn + 6] = -p[c.omega_dot_max];
        hi[xn + 6] = p[c.omega_dot_max];
        for j in 0..l.n_orca {
            let fa = l.p_active(j, t);
            for i in 0..l.n_ll {
                // no bound where the multiplier is fixed to 0 (frozen inactive)
                let fixed = p[c.freeze_cases] * p[fa + 2 * i] * (S::cst(1.0) - p[fa + 2 * i + 1]);
                lo[l.lam(j, t) + i] = S::if_else(fixed, -inf, S::cst(0.0));
            }
        }
        for i in 0..l.n_coll {
            lo[l.sigma(t) + i] = S::cst(0.0);
        }
    }
    lo.extend(hi);
    lo
}
