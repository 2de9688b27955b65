//! A primal-dual interior-point method (IPOPT's scheme, specialised) for a
//! generated NLP:
//!
//! ```text
//!   min f(x)  s.t.  g_E(x) = 0,  g_I(x) - s = 0,  s >= 0,  xl <= x <= xu
//! ```
//!
//! * barrier problem with a monotone (Fiacco-McCormick) barrier parameter,
//!   and an optional homotopy parameter `tau = max(tau_final, mu)` written
//!   into the parameter vector each iteration (the lower levels' relaxed
//!   complementarity `lambda_i g_i = tau`);
//! * Newton steps from the reduced KKT system
//!   `[[W + Sigma_x + dw I, J^T], [J, -D]]`, `D = dc` on equality rows and
//!   `1/Sigma_s + dc` on inequality rows, factored by a sparse LDL^T whose
//!   ordering, elimination tree and fill were fixed at code generation;
//! * inertia correction (`dw` raised until the factor has `n_x` positive
//!   pivots), `dc > 0` on singular Jacobians;
//! * fraction-to-the-boundary, a backtracking filter line search on
//!   (`||c||_1`, `phi_mu`) (Waechter & Biegler 2006; no restoration phase:
//!   when no trial point is acceptable, the one that reduced the
//!   infeasibility most is taken and the filter restarts), and
//!   `kappa_Sigma` safeguarding of the bound duals;
//! * warm starts of all duals: the constraint multipliers `y` are passed in,
//!   the bound duals through [`Ipm::warm_bound_duals`];
//! * iterative refinement of every linear solve against the matrix without
//!   its static regularisation.
//!
//! No allocation happens in [`Ipm::solve`].
// The numerical loops index several equally long arrays in lockstep
// (x, bounds, duals, directions); iterator chains would hide that.
#![allow(clippy::needless_range_loop)]
use super::eval::Evaluator;
use sicnav_core::ldl::LdlNumeric;
use sicnav_core::problem::{NlpDescriptor, BOUND_INF, EQ};
use std::time::{Duration, Instant};

/// Solver settings (see the model file's `[solver]` table).
#[derive(Clone, Debug, PartialEq)]
pub struct Settings {
    /// Primal infeasibility tolerance (max norm).
    pub tol_primal: f64,
    /// Scaled dual infeasibility tolerance (max norm); also the barrier complementarity tolerance.
    pub tol_dual: f64,
    /// Final barrier parameter.
    pub mu_final: f64,
    /// Initial barrier parameter.
    pub mu_init: f64,
    /// Iteration cap.
    pub max_iter: usize,
    /// Wall-clock deadline of one solve.
    pub deadline: Option<Duration>,
    /// Homotopy parameter: `(index in p, final value)`; set to `max(final, mu)`.
    pub homotopy: Option<(usize, f64)>,
    /// Relative distance by which the initial point is pushed inside its bounds.
    pub bound_push: f64,
    /// Print one line per iteration to stderr (debugging).
    pub trace: bool,
    /// The barrier parameter is lowered once the barrier problem's
    /// optimality error is at most this times `mu` (`kappa_eps`).
    pub barrier_tol_factor: f64,
    /// When positive, the solve remembers the iterate of lowest objective
    /// among those whose primal infeasibility was at most this
    /// ([`Ipm::best_iterate`]).
    pub keep_best: f64,
    /// A warm start (bound duals given, [`Ipm::warm_bound_duals`]) whose
    /// largest complementarity product (inequality slack times multiplier,
    /// bound distance times bound dual) exceeds this starts its barrier at
    /// [`Self::mu_init_far`] instead of [`Self::mu_init`] (0: never).
    pub far_product: f64,
    /// See [`Self::far_product`].
    pub mu_init_far: f64,
    /// When positive, the objective is scaled by
    /// `min(1, obj_scale_grad / max|grad f(x0)|)` (IPOPT's
    /// `nlp_scaling_max_gradient`); the reported objective is unscaled.
    pub obj_scale_grad: f64,
    /// When positive, a solve without given bound duals starts every bound
    /// dual and inequality multiplier (that the caller left at zero) at
    /// this value (IPOPT's `bound_mult_init_val`, 1, with
    /// `bound_mult_init_method` constant); else at `mu / distance`, on the
    /// central path.
    pub mult_init: f64,
}

impl Default for Settings {
    fn default() -> Self {
        Settings {
            tol_primal: 1e-8,
            tol_dual: 1e-6,
            mu_final: 1e-9,
            mu_init: 1e-1,
            max_iter: 200,
            deadline: None,
            homotopy: None,
            bound_push: 1e-2,
            trace: false,
            barrier_tol_factor: 1e4,
            keep_best: 0.0,
            far_product: 0.0,
            mu_init_far: 1e-1,
            obj_scale_grad: 0.0,
            mult_init: 0.0,
        }
    }
}

impl Settings {
    /// Checks the values.
    pub fn validate(&self) -> Result<(), String> {
        for (n, v) in [
            ("tol_primal", self.tol_primal),
            ("tol_dual", self.tol_dual),
            ("mu_final", self.mu_final),
            ("mu_init", self.mu_init),
            ("barrier_tol_factor", self.barrier_tol_factor),
            ("mu_init_far", self.mu_init_far),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!(
                    "solver setting {n} must be finite and > 0 (got {v})"
                ));
            }
        }
        for (n, v) in [
            ("obj_scale_grad", self.obj_scale_grad),
            ("far_product", self.far_product),
            ("mult_init", self.mult_init),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(format!(
                    "solver setting {n} must be finite and >= 0 (got {v})"
                ));
            }
        }
        if self.max_iter == 0 {
            return Err("solver setting max_iter must be >= 1".into());
        }
        Ok(())
    }
}

/// How a solve ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Status {
    /// Converged to the tolerances at the final barrier (and homotopy) value.
    Converged,
    /// Iteration cap reached.
    MaxIterations,
    /// Deadline reached.
    Deadline,
    /// A step could not be computed or accepted.
    NumericalFailure,
}

/// What a solve reports.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Info {
    /// Iterations.
    pub iterations: usize,
    /// Final objective.
    pub objective: f64,
    /// Max-norm primal infeasibility `max(|g_E|, max(-g_I, 0), bound violation)`.
    pub primal: f64,
    /// Scaled max-norm dual infeasibility.
    pub dual: f64,
    /// Max barrier complementarity.
    pub complementarity: f64,
    /// Final barrier parameter.
    pub mu: f64,
    /// Row with the largest primal infeasibility.
    pub worst_row: usize,
    /// Time in function evaluations.
    pub time_eval: Duration,
    /// Time in KKT assembly and factorisation.
    pub time_factor: Duration,
    /// Total time.
    pub time_total: Duration,
    /// Regularised factorisations (inertia corrections).
    pub regularisations: usize,
}

impl Info {
    /// `self` with the work of `earlier` solves (iterations, regularisations,
    /// times) added; residuals and objective stay `self`'s.
    pub fn after(&self, earlier: &Info) -> Info {
        Info {
            iterations: earlier.iterations + self.iterations,
            time_eval: earlier.time_eval + self.time_eval,
            time_factor: earlier.time_factor + self.time_factor,
            time_total: earlier.time_total + self.time_total,
            regularisations: earlier.regularisations + self.regularisations,
            ..self.clone()
        }
    }

    /// `self` with the work counters of `totals` instead of its own.
    pub fn with_work_of(self, totals: &Info) -> Info {
        Info {
            iterations: totals.iterations,
            time_eval: totals.time_eval,
            time_factor: totals.time_factor,
            time_total: totals.time_total,
            regularisations: totals.regularisations,
            ..self
        }
    }
}

/// Setup errors.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SetupError {
    /// The descriptor is inconsistent.
    #[error("inconsistent generated model `{model}`: {what}")]
    Inconsistent {
        /// Model.
        model: &'static str,
        /// What.
        what: String,
    },
}

/// The interior-point solver and its workspace.
pub struct Ipm {
    ev: Evaluator,
    nlp: &'static NlpDescriptor,
    n: usize,
    m: usize,
    kinds: Vec<u8>,
    // bounds
    xl: Vec<f64>,
    xu: Vec<f64>,
    has_l: Vec<bool>,
    has_u: Vec<bool>,
    // iterate
    s: Vec<f64>,
    zl: Vec<f64>,
    zu: Vec<f64>,
    v: Vec<f64>,
    // evaluations
    g: Vec<f64>,
    grad: Vec<f64>,
    jac: Vec<f64>,
    hess: Vec<f64>,
    // linear algebra
    ax: Vec<f64>,
    ldl: LdlNumeric,
    rhs: Vec<f64>,
    sol: Vec<f64>,
    tmp: Vec<f64>,
    res: Vec<f64>,
    diag: Vec<f64>,
    /// The static regularisation on the permuted KKT diagonal.
    reg_static: Vec<f64>,
    // directions and trial point
    dx: Vec<f64>,
    ds: Vec<f64>,
    dy: Vec<f64>,
    dzl: Vec<f64>,
    dzu: Vec<f64>,
    dv: Vec<f64>,
    xt: Vec<f64>,
    x_best: Vec<f64>,
    best_f: f64,
    st: Vec<f64>,
    gt: Vec<f64>,
    rd: Vec<f64>,
    /// `J^T y` at the iterate (the dual residual and the right-hand side).
    jty: Vec<f64>,
    /// The assembled KKT diagonal before the barrier terms and corrections
    /// (the Hessian's diagonal; zero on the dual rows), in original order.
    ax_diag0: Vec<f64>,
    p: Vec<f64>,
    dw_last: f64,
    /// The next solve starts from the bound duals in `zl`, `zu` (see
    /// [`Ipm::warm_bound_duals`]) instead of `mu / distance`.
    z_given: bool,
}

/// Static primal regularisation of the KKT matrix. Without it a variable
/// that enters the NLP only linearly (the terminal speed: one dynamics row,
/// no cost) is a zero pivot whenever the ordering eliminates it before its
/// row, and every iteration paid a failed factorisation before the inertia
/// correction (2.3 factorisations per iteration instead of 1.2).
const STATIC_DW: f64 = 1e-10;

/// Static dual regularisation of the KKT matrix: with [`STATIC_DW`] it keeps
/// the matrix quasi-definite, so any pivot order works; iterative refinement
/// takes both out of the solution.
const STATIC_DC: f64 = 1e-9;

impl Ipm {
    /// Sets up the workspace for a generated model.
    pub fn new(nlp: &'static NlpDescriptor) -> Result<Ipm, SetupError> {
        let (n, m) = (nlp.n_x, nlp.n_g);
        let bad = |what: String| SetupError::Inconsistent {
            model: nlp.model,
            what,
        };
        let k = &nlp.kkt;
        if k.n != n + m || k.ap.len() != k.n + 1 || k.diag_pos.len() != k.n {
            return Err(bad("KKT dimensions".into()));
        }
        if k.hess_pos.len() != nlp.hess_nnz || k.jac_pos.len() != nlp.jac_nnz {
            return Err(bad("KKT maps".into()));
        }
        // kkt_mul relies on each column ending with its diagonal entry
        let ends_on_diag = |c: usize| {
            let (a, b) = (k.ap[c] as usize, k.ap[c + 1] as usize);
            a < b && b <= k.ai.len() && k.ai[b - 1] as usize == c
        };
        if !(0..k.n).all(ends_on_diag) {
            return Err(bad("KKT columns must end with their diagonal entry".into()));
        }
        let ev = Evaluator::new(nlp);
        let kinds = ev.row_kinds();
        if kinds.len() != m {
            return Err(bad(format!("{} row kinds for {m} rows", kinds.len())));
        }
        let nnz = k.ai.len();
        let z = |len: usize| vec![0.0; len];
        Ok(Ipm {
            ev,
            nlp,
            n,
            m,
            kinds,
            xl: z(n),
            xu: z(n),
            has_l: vec![false; n],
            has_u: vec![false; n],
            s: z(m),
            zl: z(n),
            zu: z(n),
            v: z(m),
            g: z(m),
            grad: z(n),
            jac: z(nlp.jac_nnz),
            hess: z(nlp.hess_nnz),
            ax: z(nnz),
            ldl: LdlNumeric::new(k.etree, k.lnz, k.ap, k.ai),
            rhs: z(n + m),
            sol: z(n + m),
            tmp: z(n + m),
            res: z(n + m),
            diag: z(n + m),
            reg_static: k
                .perm
                .iter()
                .map(|&o| {
                    if (o as usize) < n {
                        STATIC_DW
                    } else {
                        -STATIC_DC
                    }
                })
                .collect(),
            dx: z(n),
            ds: z(m),
            dy: z(m),
            dzl: z(n),
            dzu: z(n),
            dv: z(m),
            xt: z(n),
            x_best: z(n),
            best_f: f64::INFINITY,
            st: z(m),
            gt: z(m),
            rd: z(n),
            jty: z(n),
            ax_diag0: z(n + m),
            p: z(nlp.n_p),
            dw_last: 0.0,
            z_given: false,
        })
    }

    /// The model.
    pub fn nlp(&self) -> &'static NlpDescriptor {
        self.nlp
    }

    /// The evaluator (for residual names and post-processing).
    pub fn evaluator(&mut self) -> &mut Evaluator {
        &mut self.ev
    }

    /// The constraint values at the last iterate.
    pub fn constraints(&self) -> &[f64] {
        &self.g
    }

    /// The largest complementarity error `|product - mu_t|` at `x` over the
    /// bounds (distance times bound dual) and the inequality rows (slack
    /// times multiplier).
    fn compl_error(&self, x: &[f64], mu_t: f64) -> f64 {
        let mut c = 0.0f64;
        for i in 0..self.n {
            if self.has_l[i] {
                c = c.max(((x[i] - self.xl[i]) * self.zl[i] - mu_t).abs());
            }
            if self.has_u[i] {
                c = c.max(((self.xu[i] - x[i]) * self.zu[i] - mu_t).abs());
            }
        }
        for r in 0..self.m {
            if self.kinds[r] != EQ {
                c = c.max((self.s[r] * self.v[r] - mu_t).abs());
            }
        }
        c
    }

    /// The last solve's iterate of lowest objective among those with primal
    /// infeasibility at most `Settings::keep_best`, and that objective
    /// (`None`: none was, or `keep_best` was 0).
    pub fn best_iterate(&self) -> Option<(&[f64], f64)> {
        self.best_f
            .is_finite()
            .then_some((&self.x_best[..], self.best_f))
    }

    /// The bound duals `(z_l, z_u)` of the last iterate (0 where a variable
    /// has no such bound).
    pub fn bound_duals(&self) -> (&[f64], &[f64]) {
        (&self.zl, &self.zu)
    }

    /// Starts the next solve from these bound duals instead of
    /// `mu / (distance to the bound)`, which for a bound active in the
    /// previous solution (an acceleration limit, a multiplier's `>= 0`) is
    /// orders of magnitude too small: the first Newton steps then drive the
    /// variable through its bound and the fraction-to-the-boundary rule cuts
    /// them short. Each value is raised to at least `mu / d` at the start;
    /// a non-finite one is replaced by it. Used by the next solve only.
    ///
    /// # Panics
    /// If a slice does not have length `n_x` (API misuse).
    pub fn warm_bound_duals(&mut self, zl: &[f64], zu: &[f64]) {
        self.zl.copy_from_slice(zl);
        self.zu.copy_from_slice(zu);
        self.z_given = true;
    }

    /// Sets the bound duals [`Self::bound_duals`] reports (an earlier
    /// iterate restored); the next solve starts from its own guess of them
    /// unless [`Self::warm_bound_duals`] is called.
    ///
    /// # Panics
    /// If a slice does not have length `n_x` (API misuse).
    pub fn set_bound_duals(&mut self, zl: &[f64], zu: &[f64]) {
        self.zl.copy_from_slice(zl);
        self.zu.copy_from_slice(zu);
    }

    /// The parameter vector of the last solve (with the final homotopy value).
    pub fn params(&self) -> &[f64] {
        &self.p
    }

    /// The barrier objective `f - mu sum log(slacks)`.
    fn barrier_obj(&self, x: &[f64], s: &[f64], f: f64, mu: f64) -> f64 {
        let mut phi = f;
        for i in 0..self.n {
            if self.has_l[i] {
                phi -= mu * (x[i] - self.xl[i]).ln();
            }
            if self.has_u[i] {
                phi -= mu * (self.xu[i] - x[i]).ln();
            }
        }
        for r in 0..self.m {
            if self.kinds[r] != EQ {
                phi -= mu * s[r].ln();
            }
        }
        phi
    }

    fn c_norm1(&self, g: &[f64], s: &[f64]) -> f64 {
        (0..self.m)
            .map(|r| {
                if self.kinds[r] == EQ {
                    g[r].abs()
                } else {
                    (g[r] - s[r]).abs()
                }
            })
            .sum()
    }

    /// Symmetric product with the assembled (permuted) KKT upper triangle.
    fn kkt_mul(&self, xin: &[f64], out: &mut [f64]) {
        let k = &self.nlp.kkt;
        out.fill(0.0);
        for c in 0..k.n {
            // rows sorted in the upper triangle: the diagonal is the last entry
            let (a0, a1) = (k.ap[c] as usize, k.ap[c + 1] as usize - 1);
            let xc = xin[c];
            let mut acc = self.ax[a1] * xc;
            for (&r, &a) in k.ai[a0..a1].iter().zip(&self.ax[a0..a1]) {
                let r = r as usize;
                out[r] += a * xc;
                acc += a * xin[r];
            }
            out[c] += acc;
        }
    }

    /// Solves the factored system for `self.rhs` (original ordering) into
    /// `self.sol`, with up to two steps of iterative refinement (none once the
    /// residual is at rounding level) against the matrix without its static
    /// regularisation ([`STATIC_DW`], [`STATIC_DC`]): unrefined, a linear
    /// equality row is only met up to `STATIC_DC dy` by a full step, which
    /// with large multiplier steps held a solve's primal residual at 3.5e-7
    /// (on the initial-state rows) for 160 iterations.
    fn kkt_solve(&mut self) {
        let k = &self.nlp.kkt;
        let nn = k.n;
        for i in 0..nn {
            self.tmp[i] = self.rhs[k.perm[i] as usize];
        }
        // tmp = permuted rhs; sol_p kept in res temporarily
        self.sol[..nn].copy_from_slice(&self.tmp[..nn]);
        self.ldl.solve(&mut self.sol[..nn]);
        let scale = 1.0 + self.tmp[..nn].iter().fold(0.0f64, |a, v| a.max(v.abs()));
        for _ in 0..2 {
            let mut r = std::mem::take(&mut self.res);
            self.kkt_mul(&self.sol, &mut r);
            let mut err: f64 = 0.0;
            for i in 0..nn {
                // the residual of the system without the static
                // regularisation, which refinement then takes out
                r[i] = self.tmp[i] - r[i] + self.reg_static[i] * self.sol[i];
                err = err.max(r[i].abs());
            }
            if err <= 1e-12 * scale {
                self.res = r;
                break;
            }
            self.ldl.solve(&mut r[..nn]);
            for i in 0..nn {
                self.sol[i] += r[i];
            }
            self.res = r;
        }
        // un-permute into rhs scratch, then copy
        for i in 0..nn {
            self.res[k.perm[i] as usize] = self.sol[i];
        }
        self.sol[..nn].copy_from_slice(&self.res[..nn]);
    }

    /// Scatters the Hessian and Jacobian values into the KKT matrix and keeps
    /// its diagonal (once per iteration; [`Self::factor`] sets the diagonal).
    fn assemble(&mut self) {
        let k = &self.nlp.kkt;
        self.ax.fill(0.0);
        for (&v, &pos) in self.hess.iter().zip(k.hess_pos) {
            self.ax[pos as usize] += v;
        }
        for (&v, &pos) in self.jac.iter().zip(k.jac_pos) {
            self.ax[pos as usize] += v;
        }
        for (d, &pos) in self.ax_diag0.iter_mut().zip(k.diag_pos) {
            *d = self.ax[pos as usize];
        }
    }

    /// Factors the assembled KKT matrix with the barrier diagonal and the
    /// corrections `dw`, `dc`; returns the number of positive pivots, or
    /// None for a zero pivot.
    fn factor(&mut self, dw: f64, dc: f64) -> Option<usize> {
        let k = &self.nlp.kkt;
        let n = self.n;
        for i in 0..n {
            self.ax[k.diag_pos[i] as usize] = self.ax_diag0[i] + (self.diag[i] + dw + STATIC_DW);
        }
        for r in n..n + self.m {
            self.ax[k.diag_pos[r] as usize] = self.ax_diag0[r] + (self.diag[r] - dc);
        }
        self.ldl.factor_inertia(k.ap, k.ai, &self.ax, self.m).ok()
    }

    /// Solves from the initial guess `x` (length `n_x`) and multipliers `y`
    /// (length `n_g`; zeros on a cold start) with parameters `p`. On return `x`
    /// and `y` hold the last iterate.
    ///
    /// # Panics
    /// If a slice has the wrong length (API misuse).
    pub fn solve(
        &mut self,
        p: &[f64],
        x: &mut [f64],
        y: &mut [f64],
        set: &Settings,
    ) -> (Status, Info) {
        assert_eq!(p.len(), self.nlp.n_p, "parameter vector length");
        assert_eq!(x.len(), self.n, "primal vector length");
        assert_eq!(y.len(), self.m, "multiplier vector length");
        let t0 = Instant::now();
        // every solve starts its inertia corrections afresh: carried over
        // from an unrelated earlier solve, the last one changed the path of
        // the next (32 vs 54 iterations in one of the bench situations)
        self.dw_last = 0.0;
        let mut info = Info::default();
        let (n, m) = (self.n, self.m);
        self.p.copy_from_slice(p);
        (self.nlp.bounds)(&self.p, &mut self.xl, &mut self.xu);
        for i in 0..n {
            self.has_l[i] = self.xl[i] > -BOUND_INF;
            self.has_u[i] = self.xu[i] < BOUND_INF;
        }
        let mut mu = set.mu_init.max(set.mu_final);
        let set_tau = |p: &mut [f64], mu: f64| {
            if let Some((i, fin)) = set.homotopy {
                p[i] = fin.max(mu);
            }
        };
        set_tau(&mut self.p, mu);
        self.ev.load_params(&self.p);

        // push x inside its bounds
        for i in 0..n {
            if !x[i].is_finite() {
                x[i] = 0.0;
            }
            let (l, u) = (self.xl[i], self.xu[i]);
            if self.has_l[i] && self.has_u[i] {
                let pl = (set.bound_push * l.abs().max(1.0)).min(0.5 * (u - l));
                x[i] = x[i].clamp(l + pl, u - pl);
            } else if self.has_l[i] {
                x[i] = x[i].max(l + set.bound_push * l.abs().max(1.0));
            } else if self.has_u[i] {
                x[i] = x[i].min(u - set.bound_push * u.abs().max(1.0));
            }
        }
        for yi in y.iter_mut() {
            if !yi.is_finite() {
                *yi = 0.0;
            }
        }
        let te = Instant::now();
        self.ev.eval_fg_loaded(x, &mut self.g);
        info.time_eval += te.elapsed();
        // IPOPT's constant initial multipliers, or `mu / distance`
        let zc = if self.z_given { 0.0 } else { set.mult_init };
        for r in 0..m {
            if self.kinds[r] != EQ {
                self.s[r] = self.g[r].max(set.bound_push * self.g[r].abs().max(1.0));
                if !self.s[r].is_finite() {
                    self.s[r] = 1.0;
                }
                // y_I must be <= 0 (y_I = -v)
                if y[r] > -1e-8 {
                    y[r] = if zc > 0.0 { -zc } else { -mu / self.s[r] };
                }
                self.v[r] = -y[r];
            } else {
                self.s[r] = 0.0;
                self.v[r] = 0.0;
            }
        }
        let z_given = std::mem::take(&mut self.z_given);
        let start = |given: f64, central: f64| {
            if z_given && given.is_finite() {
                given.max(central)
            } else if zc > 0.0 {
                zc
            } else {
                central
            }
        };
        for i in 0..n {
            self.zl[i] = if self.has_l[i] {
                start(self.zl[i], mu / (x[i] - self.xl[i]))
            } else {
                0.0
            };
            self.zu[i] = if self.has_u[i] {
                start(self.zu[i], mu / (self.xu[i] - x[i]))
            } else {
                0.0
            };
        }

        let trace = set.trace;
        // a warm start far from the central path at `mu_init`: a product
        // orders of magnitude above it (the shifted multipliers of rows and
        // bounds that the new guess no longer has active, pushed off their
        // bounds) would take one short step after another to come down
        if z_given && set.far_product > 0.0 {
            // every product is positive here: the largest one
            let far = self.compl_error(x, 0.0);
            if far > set.far_product && set.mu_init_far > mu {
                mu = set.mu_init_far;
                set_tau(&mut self.p, mu);
                self.ev.load_params(&self.p);
                if trace {
                    eprintln!("warm start: largest complementarity product {far:.3e}, mu {mu:.1e}");
                }
            }
        }
        let mut filter = [(0.0f64, 0.0f64); 64];
        let mut filter_len = 0usize;
        let mut mu_filter = f64::NAN;
        let mut theta_max = 1e4;
        let mut ls_failures = 0usize;
        let status;
        let kappa_eps = set.barrier_tol_factor;
        let mut f;
        let mut it = 0;
        // f and g at x are known after an accepted trial point (`have_fg`)
        let mut have_fg = false;
        let mut best_f = f64::INFINITY;
        // IPOPT's gradient-based objective scaling (`nlp_scaling_max_gradient`)
        let sf = if set.obj_scale_grad > 0.0 {
            self.ev.eval_grad_loaded(x, &mut self.grad);
            let gmax = self.grad.iter().fold(0.0f64, |a, v| a.max(v.abs()));
            if gmax > 0.0 && gmax.is_finite() {
                (set.obj_scale_grad / gmax).min(1.0)
            } else {
                1.0
            }
        } else {
            1.0
        };
        if trace && sf != 1.0 {
            eprintln!("objective scaled by {sf:.3e}");
        }
        self.best_f = best_f;
        f = 0.0;
        loop {
            // ---- evaluate
            let te = Instant::now();
            if !have_fg {
                f = sf * self.ev.eval_fg_loaded(x, &mut self.g);
            }
            self.ev.eval_grad_loaded(x, &mut self.grad);
            if sf != 1.0 {
                for v in self.grad.iter_mut() {
                    *v *= sf;
                }
            }
            // the Hessian with the Jacobian: one kernel per block is far
            // cheaper than both apart, though the last iteration's Hessian is
            // not used (the homotopy parameter, changed below, enters the
            // complementarity rows additively: neither depends on it)
            self.ev
                .eval_jac_hess_loaded(x, sf, y, Some(&mut self.jac), &mut self.hess);
            info.time_eval += te.elapsed();
            if !f.is_finite() || self.g.iter().any(|v| !v.is_finite()) {
                status = Status::NumericalFailure;
                break;
            }
            // ---- residuals
            self.jty.fill(0.0);
            self.ev.jac_t_mul_add(&self.jac, y, &mut self.jty);
            for i in 0..n {
                self.rd[i] = self.grad[i] + self.jty[i] + (self.zu[i] - self.zl[i]);
            }
            let (mut prim, mut worst) = (0.0f64, 0usize);
            for r in 0..m {
                let c = if self.kinds[r] == EQ {
                    self.g[r].abs()
                } else {
                    (-self.g[r]).max(0.0)
                };
                if c > prim {
                    prim = c;
                    worst = r;
                }
            }
            let mut ysum = 0.0;
            for r in 0..m {
                ysum += y[r].abs();
            }
            for i in 0..n {
                ysum += self.zl[i] + self.zu[i];
            }
            let sd = (ysum / (n + m) as f64).max(100.0) / 100.0;
            let mut dual = self.rd.iter().fold(0.0f64, |a, v| a.max(v.abs()));
            for r in 0..m {
                if self.kinds[r] != EQ {
                    dual = dual.max((-y[r] - self.v[r]).abs());
                }
            }
            dual /= sd;
            let c0 = self.compl_error(x, 0.0);
            info.primal = prim;
            info.dual = dual;
            info.complementarity = c0;
            info.worst_row = worst;
            info.objective = f / sf;
            info.mu = mu;
            if trace {
                let wd = (0..n)
                    .max_by(|&a, &b| self.rd[a].abs().total_cmp(&self.rd[b].abs()))
                    .unwrap_or(0);
                eprintln!(
                    "it {it:3} f {f:12.6e} prim {prim:8.2e} dual {dual:8.2e} compl {c0:8.2e} mu {mu:8.2e} dw {:8.2e} worst {worst} dual-worst x[{wd}] = {:.3e} (rd {:.2e})",
                    self.dw_last, x[wd], self.rd[wd]
                );
            }
            if set.keep_best > 0.0 && prim <= set.keep_best && f / sf < best_f {
                best_f = f / sf;
                self.x_best.copy_from_slice(x);
            }
            let at_final = mu <= set.mu_final * 1.000001;
            if at_final && prim <= set.tol_primal && dual <= set.tol_dual && c0 <= set.tol_dual {
                status = Status::Converged;
                break;
            }
            if it >= set.max_iter {
                status = Status::MaxIterations;
                break;
            }
            if let Some(d) = set.deadline {
                if t0.elapsed() >= d {
                    status = Status::Deadline;
                    break;
                }
            }
            // ---- barrier update (once per iteration: the homotopy parameter
            // moves the lower levels' central path with it)
            {
                let cm = self.compl_error(x, mu);
                let e_mu = prim.max(dual).max(cm);
                if mu > set.mu_final && e_mu <= kappa_eps * mu {
                    mu = set.mu_final.max((0.2 * mu).min(mu.powf(1.5)));
                    set_tau(&mut self.p, mu);
                    // the homotopy parameter changed => g changed
                    if set.homotopy.is_some() {
                        self.ev.load_params(&self.p);
                        f = sf * self.ev.eval_fg_loaded(x, &mut self.g);
                    }
                }
            }
            it += 1;

            // ---- KKT
            let tf = Instant::now();
            for i in 0..n {
                let mut d = 0.0;
                if self.has_l[i] {
                    d += self.zl[i] / (x[i] - self.xl[i]);
                }
                if self.has_u[i] {
                    d += self.zu[i] / (self.xu[i] - x[i]);
                }
                self.diag[i] = d;
            }
            for r in 0..m {
                self.diag[n + r] = if self.kinds[r] == EQ {
                    0.0
                } else {
                    -self.s[r] / self.v[r]
                };
            }
            // inertia correction
            let mut dw = 0.0;
            // tiny static regularisations (STATIC_DW on the primal diagonal,
            // dc on the dual one) keep the matrix quasi-definite, so any pivot
            // order works
            let mut dc = STATIC_DC;
            let mut ok = false;
            self.assemble();
            for attempt in 0..30 {
                match self.factor(dw, dc) {
                    Some(pos) if pos == n => {
                        ok = true;
                        break;
                    }
                    Some(_) | None => {
                        info.regularisations += 1;
                        if attempt == 0 {
                            dc = dc.max(1e-8 * mu.powf(0.25));
                        }
                        dw = if dw == 0.0 {
                            if self.dw_last == 0.0 {
                                1e-4
                            } else {
                                (self.dw_last / 3.0).max(1e-20)
                            }
                        } else if self.dw_last == 0.0 {
                            dw * 100.0
                        } else {
                            dw * 8.0
                        };
                        if dw > 1e40 {
                            break;
                        }
                    }
                }
            }
            if dw > 0.0 {
                self.dw_last = dw;
            }
            info.time_factor += tf.elapsed();
            if !ok {
                status = Status::NumericalFailure;
                break;
            }
            // ---- right-hand side
            for i in 0..n {
                let mut r = self.grad[i];
                if self.has_l[i] {
                    r -= mu / (x[i] - self.xl[i]);
                }
                if self.has_u[i] {
                    r += mu / (self.xu[i] - x[i]);
                }
                self.rhs[i] = -r;
            }
            for i in 0..n {
                self.rhs[i] -= self.jty[i];
            }
            for r in 0..m {
                if self.kinds[r] == EQ {
                    self.rhs[n + r] = -self.g[r];
                } else {
                    let sig = self.v[r] / self.s[r];
                    let phis = -y[r] - mu / self.s[r];
                    self.rhs[n + r] = -(self.g[r] - self.s[r]) - phis / sig;
                }
            }
            let tf = Instant::now();
            self.kkt_solve();
            info.time_factor += tf.elapsed();
            if self.sol.iter().any(|v| !v.is_finite()) {
                status = Status::NumericalFailure;
                break;
            }
            self.dx.copy_from_slice(&self.sol[..n]);
            self.dy.copy_from_slice(&self.sol[n..n + m]);
            for r in 0..m {
                if self.kinds[r] != EQ {
                    let sig = self.v[r] / self.s[r];
                    let phis = -y[r] - mu / self.s[r];
                    self.ds[r] = (self.dy[r] - phis) / sig;
                    self.dv[r] = mu / self.s[r] - self.v[r] - sig * self.ds[r];
                } else {
                    self.ds[r] = 0.0;
                    self.dv[r] = 0.0;
                }
            }
            for i in 0..n {
                self.dzl[i] = if self.has_l[i] {
                    let d = x[i] - self.xl[i];
                    mu / d - self.zl[i] - self.zl[i] / d * self.dx[i]
                } else {
                    0.0
                };
                self.dzu[i] = if self.has_u[i] {
                    let d = self.xu[i] - x[i];
                    mu / d - self.zu[i] + self.zu[i] / d * self.dx[i]
                } else {
                    0.0
                };
            }
            // ---- fraction to the boundary
            let tau_b = (1.0 - mu).max(0.99);
            let mut a_p: f64 = 1.0;
            let mut a_d: f64 = 1.0;
            for i in 0..n {
                if self.has_l[i] && self.dx[i] < 0.0 {
                    a_p = a_p.min(-tau_b * (x[i] - self.xl[i]) / self.dx[i]);
                }
                if self.has_u[i] && self.dx[i] > 0.0 {
                    a_p = a_p.min(tau_b * (self.xu[i] - x[i]) / self.dx[i]);
                }
                if self.has_l[i] && self.dzl[i] < 0.0 {
                    a_d = a_d.min(-tau_b * self.zl[i] / self.dzl[i]);
                }
                if self.has_u[i] && self.dzu[i] < 0.0 {
                    a_d = a_d.min(-tau_b * self.zu[i] / self.dzu[i]);
                }
            }
            for r in 0..m {
                if self.kinds[r] != EQ {
                    if self.ds[r] < 0.0 {
                        a_p = a_p.min(-tau_b * self.s[r] / self.ds[r]);
                    }
                    if self.dv[r] < 0.0 {
                        a_d = a_d.min(-tau_b * self.v[r] / self.dv[r]);
                    }
                }
            }
            if trace {
                // which variable or slack limits the primal step
                let mut lim = (1.0f64, String::new());
                for i in 0..n {
                    let a = if self.has_l[i] && self.dx[i] < 0.0 {
                        -tau_b * (x[i] - self.xl[i]) / self.dx[i]
                    } else if self.has_u[i] && self.dx[i] > 0.0 {
                        tau_b * (self.xu[i] - x[i]) / self.dx[i]
                    } else {
                        1.0
                    };
                    if a < lim.0 {
                        lim = (a, format!("x[{i}] = {:.3e}", x[i]));
                    }
                }
                for r in 0..m {
                    if self.kinds[r] != EQ && self.ds[r] < 0.0 {
                        let a = -tau_b * self.s[r] / self.ds[r];
                        if a < lim.0 {
                            lim = (a, format!("slack of {}", self.ev.row_name(r)));
                        }
                    }
                }
                eprintln!("       step limited to {:.2e} by {}", lim.0, lim.1);
            }
            // ---- filter line search (Waechter & Biegler 2006, without restoration)
            let theta = self.c_norm1(&self.g, &self.s);
            let phi = self.barrier_obj(x, &self.s, f, mu);
            let mut dphi = 0.0;
            for i in 0..n {
                let mut gi = self.grad[i];
                if self.has_l[i] {
                    gi -= mu / (x[i] - self.xl[i]);
                }
                if self.has_u[i] {
                    gi += mu / (self.xu[i] - x[i]);
                }
                dphi += gi * self.dx[i];
            }
            for r in 0..m {
                if self.kinds[r] != EQ {
                    dphi -= mu / self.s[r] * self.ds[r];
                }
            }
            if it == 1 || mu != mu_filter {
                filter_len = 0;
                mu_filter = mu;
                theta_max = 1e4 * theta.max(1.0);
            }
            let (g_th, g_ph, eta) = (1e-5, 1e-8, 1e-4);
            let mut alpha = a_p;
            let mut accepted = false;
            let mut f_type = false;
            let mut best = (f64::INFINITY, 0.0f64);
            let mut f_trial = f64::NAN;
            for _ in 0..12 {
                for i in 0..n {
                    self.xt[i] = x[i] + alpha * self.dx[i];
                }
                for r in 0..m {
                    self.st[r] = self.s[r] + alpha * self.ds[r];
                }
                let te = Instant::now();
                let ft = sf * self.ev.eval_fg_loaded(&self.xt, &mut self.gt);
                f_trial = ft;
                info.time_eval += te.elapsed();
                let th_t = self.c_norm1(&self.gt, &self.st);
                let ph_t = self.barrier_obj(&self.xt, &self.st, ft, mu);
                if ft.is_finite() && ph_t.is_finite() && th_t < best.0 {
                    best = (th_t, alpha);
                }
                if ft.is_finite() && ph_t.is_finite() && th_t <= theta_max {
                    let in_filter = filter[..filter_len]
                        .iter()
                        .any(|&(ft_, fp_)| th_t >= ft_ && ph_t >= fp_);
                    if !in_filter {
                        let switching = dphi < 0.0
                            && alpha * (-dphi).powf(2.3) > theta.powf(1.1)
                            && theta <= 1e-4 * theta_max.max(1.0);
                        if switching {
                            if ph_t <= phi + eta * alpha * dphi + 1e-14 * phi.abs() {
                                accepted = true;
                                f_type = true;
                                break;
                            }
                        } else if th_t <= (1.0 - g_th) * theta || ph_t <= phi - g_ph * theta {
                            accepted = true;
                            break;
                        }
                    }
                }
                alpha *= 0.5;
                if alpha < 1e-10 {
                    break;
                }
            }
            if accepted && !f_type && filter_len < filter.len() {
                filter[filter_len] = ((1.0 - g_th) * theta, phi - g_ph * theta);
                filter_len += 1;
            }
            if !accepted && trace {
                let mut row_worst = (0.0f64, 0usize);
                for k in 0..9 {
                    let al = 10f64.powi(-k);
                    for i in 0..n {
                        self.xt[i] = x[i] + al * self.dx[i];
                    }
                    for r in 0..m {
                        self.st[r] = self.s[r] + al * self.ds[r];
                    }
                    self.ev.eval_fg_loaded(&self.xt, &mut self.gt);
                    let th_t = self.c_norm1(&self.gt, &self.st);
                    // predicted (linear) theta change per row vs actual
                    if k == 6 {
                        self.ev.jac_mul(&self.jac, &self.dx, &mut self.res[..m]);
                        for r in 0..m {
                            let lin = if self.kinds[r] == EQ {
                                self.g[r] + al * self.res[r]
                            } else {
                                self.g[r] - self.s[r] + al * (self.res[r] - self.ds[r])
                            };
                            let act = if self.kinds[r] == EQ {
                                self.gt[r]
                            } else {
                                self.gt[r] - self.st[r]
                            };
                            let e = (lin - act).abs() / al;
                            if e > row_worst.0 {
                                row_worst = (e, r);
                            }
                        }
                    }
                    eprintln!("         alpha {al:7.1e} theta {th_t:10.4e} (theta0 {theta:10.4e})");
                }
                eprintln!(
                    "         worst nonlinearity at alpha 1e-6: {:.3e} row {} {}",
                    row_worst.0,
                    row_worst.1,
                    self.ev.row_name(row_worst.1)
                );
            }
            if !accepted {
                // No point acceptable to the filter. Restoration-lite: take
                // the trial step that reduced the infeasibility most, and
                // restart the filter from there.
                ls_failures += 1;
                alpha = if best.0 < theta {
                    best.1
                } else {
                    (a_p * 1e-2).min(1e-2)
                };
                for i in 0..n {
                    self.xt[i] = x[i] + alpha * self.dx[i];
                }
                for r in 0..m {
                    self.st[r] = self.s[r] + alpha * self.ds[r];
                }
                filter_len = 0;
                if ls_failures > 30 {
                    status = Status::NumericalFailure;
                    break;
                }
            }
            if trace {
                let (mut dxm, mut dxi) = (0.0f64, 0usize);
                for i in 0..n {
                    if self.dx[i].abs() > dxm {
                        dxm = self.dx[i].abs();
                        dxi = i;
                    }
                }
                let dym = self.dy.iter().fold(0.0f64, |a, v| a.max(v.abs()));
                let ym = y.iter().fold(0.0f64, |a, v| a.max(v.abs()));
                eprintln!(
                    "       |dx| {dxm:8.2e} at {dxi} (x {:9.3e}) |dy| {dym:8.2e} |y| {ym:8.2e}",
                    x[dxi]
                );
                eprintln!("       a_p {a_p:8.2e} alpha {alpha:8.2e} a_d {a_d:8.2e} accepted {accepted} dphi {dphi:9.2e} theta {theta:8.2e}");
            }
            // ---- update
            x.copy_from_slice(&self.xt);
            // the last trial evaluation was at xt, unless the diagnostics or
            // the restoration-lite step moved it
            have_fg = accepted && !trace;
            if have_fg {
                std::mem::swap(&mut self.g, &mut self.gt);
                f = f_trial;
            }
            for r in 0..m {
                if self.kinds[r] != EQ {
                    self.s[r] = self.st[r];
                }
                y[r] += alpha * self.dy[r];
            }
            let a_z = a_d;
            let kappa_sigma = 1e10;
            for i in 0..n {
                if self.has_l[i] {
                    let d = x[i] - self.xl[i];
                    let z = self.zl[i] + a_z * self.dzl[i];
                    self.zl[i] = z.clamp(mu / (kappa_sigma * d), kappa_sigma * mu / d);
                }
                if self.has_u[i] {
                    let d = self.xu[i] - x[i];
                    let z = self.zu[i] + a_z * self.dzu[i];
                    self.zu[i] = z.clamp(mu / (kappa_sigma * d), kappa_sigma * mu / d);
                }
            }
            for r in 0..m {
                if self.kinds[r] != EQ {
                    let vv = self.v[r] + a_z * self.dv[r];
                    self.v[r] =
                        vv.clamp(mu / (kappa_sigma * self.s[r]), kappa_sigma * mu / self.s[r]);
                }
            }
        }
        info.iterations = it;
        info.objective = f / sf;
        self.best_f = best_f;
        info.time_total = t0.elapsed();
        (status, info)
    }
}

#[cfg(test)]
mod tests {
    use super::Info;
    use std::time::Duration;

    #[test]
    fn work_counters_add_up_over_pieces_and_residuals_stay_the_last() {
        let ms = Duration::from_millis;
        let a = Info {
            iterations: 3,
            objective: 1.0,
            primal: 1e-3,
            time_eval: ms(1),
            time_factor: ms(2),
            time_total: ms(4),
            regularisations: 1,
            ..Info::default()
        };
        let b = Info {
            iterations: 5,
            objective: 2.0,
            primal: 1e-9,
            time_eval: ms(10),
            time_factor: ms(20),
            time_total: ms(40),
            regularisations: 2,
            ..Info::default()
        };
        let t = b.after(&a);
        assert_eq!((t.iterations, t.regularisations), (8, 3));
        assert_eq!(
            (t.time_eval, t.time_factor, t.time_total),
            (ms(11), ms(22), ms(44))
        );
        assert_eq!((t.objective, t.primal), (2.0, 1e-9));
        let kept = a.clone().with_work_of(&t);
        assert_eq!((kept.iterations, kept.time_total), (8, ms(44)));
        assert_eq!((kept.objective, kept.primal), (1.0, 1e-3));
    }
}
