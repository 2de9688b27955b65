//! The MPC loop around a generated solver: human selection, parameter
//! packing, initial guesses (cold: ORCA rolled forward along a straight robot
//! plan; warm: the previous plan shifted by one step), the solve, and the
//! extraction of the plan, the predictions and the residuals.
//!
//! [`MpcPlanner`] adds the fallback ladder and implements
//! [`sicnav_core::nav::Planner`].
pub mod orca_qp;
mod planner;

pub use planner::MpcPlanner;

use crate::solver::{Info, Ipm, Settings, SetupError, Status};
use orca_qp::{
    affine_constraints, solve_orca_qp, solve_orca_qp_exact, OrcaQp, OrcaScene, OrcaSolution,
};
use sicnav_core::config::{ConfigError, Formulation, Manoeuvre, ModelConfig};
use sicnav_core::layout::{Layout, CASE_FLAGS, HSEG_PARAMS, NH, NU, NX_ROBOT, STAGE_PARAMS};
use sicnav_core::model::{
    dist_sq_point_segment, pref_velocity, robot_step, segment_side, sided_dist_sq_point_segment,
    step_midpoints,
};
use sicnav_core::nav::{HumanObs, Observation, Segment};
use sicnav_core::orca::{agent_case, agent_case_margins, case_region_slack, AgentPair};
use sicnav_core::problem::NlpDescriptor;
use sicnav_core::real::v2;
use std::time::Duration;

/// Largest difference (m/s) between a predicted human velocity and the exact
/// ORCA optimum at its predicted state for which a solution whose ORCA cases
/// changed is still accepted (the cut-off circle and the legs meet smoothly).
pub const LOWER_LEVEL_TOL: f64 = 1e-4;

/// An agent line whose case changed this many times at the solutions of one
/// solve is no longer frozen (its case follows the iterate): it sits where
/// ORCA's half-plane jumps.
pub const CASE_CHANGES_TO_UNFREEZE: u8 = 2;

/// A lower-level constraint is frozen active when its exact multiplier
/// exceeds both this and its value.
pub const ACTIVE_EPS: f64 = 1e-9;
/// A step-0 ORCA line whose case-region rows are below this at the data
/// (on a case boundary to rounding) is left live rather than frozen.
const REGION_TIE: f64 = 1e-6;
/// A case-region row at most this far from its boundary at a solution ...
const BINDING_REGION: f64 = 1e-6;
/// ... with a multiplier of at least this binds the solution to its piece.
const BINDING_MULTIPLIER: f64 = 1e-3;

/// A frozen agent line held at the boundary of its case (see
/// `Mpc::binding_circle_lines`): its case flags `p[q..]`, its first region
/// row, human `j`, step `t`, line `k` (0 the robot, then the other humans).
#[derive(Clone, Copy, Debug)]
struct BindingLine {
    q: usize,
    row: usize,
    j: usize,
    t: usize,
    k: usize,
}

/// Where the robot inputs of a rollout come from.
#[derive(Clone, Copy, Debug, PartialEq)]
enum InputSource {
    /// The previous solution shifted by one step.
    Shifted,
    /// The current iterate.
    Current,
    /// A fixed manoeuvre from the initial state ([`Manoeuvre::Straight`]:
    /// the cold guess, with [`Mpc::set_cold_guess`]'s inputs where given).
    Manoeuvre(Manoeuvre),
}

/// Time left of a cycle that started at `t_start` with the deadline
/// `budget` (`Duration::MAX` without one); `None` once it has passed.
fn time_left(t_start: std::time::Instant, budget: Option<Duration>) -> Option<Duration> {
    match budget {
        Some(d) => d.checked_sub(t_start.elapsed()).filter(|r| !r.is_zero()),
        None => Some(Duration::MAX),
    }
}

/// Whether a second solution replaces a first one: it converged, and the
/// first did not or it is lower by more than rounding (two solves that end
/// at the same solution, up to the lower level's tolerance, keep the first).
fn second_is_better(first: (Status, &Info), second: (Status, &Info)) -> bool {
    let margin = 1e-6 * first.1.objective.abs().max(1.0);
    second.0 == Status::Converged
        && (first.0 != Status::Converged || second.1.objective < first.1.objective - margin)
}

/// The limits of one cycle's solve: its start and budget (`None`: no
/// deadline), the iterations of all its pieces together, of each piece.
#[derive(Clone, Copy)]
struct Limits {
    t_start: std::time::Instant,
    budget: Option<Duration>,
    total_iter: usize,
    piece_iter: usize,
}

/// The outcome of a chain of pieces ([`Mpc::rounds`]).
struct Chain {
    status: Status,
    info: Info,
    /// The warm iterate's failure also tried the cold guess.
    restarted_cold: bool,
    /// The solution kept comes from the cold guess.
    from_cold_guess: bool,
}

/// An iterate kept while another piece runs (buffers allocated once, with
/// the MPC).
struct Saved {
    x: Vec<f64>,
    y: Vec<f64>,
    p: Vec<f64>,
    z: (Vec<f64>, Vec<f64>),
    case_changes: Vec<u8>,
    status: Status,
    info: Info,
}

/// How [`Mpc::freeze_cases`] updates the case flags.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CaseUpdate {
    /// Start of a solve: every line frozen in its case at `x`.
    Start,
    /// At a solution: lines not in their frozen case take the case at `x`,
    /// or are unfrozen after [`CASE_CHANGES_TO_UNFREEZE`] changes.
    Solution,
    /// After the humans were rolled out again: frozen lines take the case
    /// at `x` (not counted as changes).
    Rolled,
}

/// Errors creating an MPC.
#[derive(Debug, thiserror::Error)]
pub enum MpcError {
    /// No generated model of that name.
    #[error("unknown model `{0}` (known: {1})")]
    UnknownModel(String, String),
    /// The embedded model file does not parse (a generator bug).
    #[error("embedded model file: {0}")]
    Config(#[from] ConfigError),
    /// Solver setup failed.
    #[error(transparent)]
    Setup(#[from] SetupError),
}

/// How a human of the input is modelled.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Role {
    /// ORCA-predicted, in this slot.
    Orca(usize),
    /// Constant velocity, in this slot.
    Cv(usize),
    /// Not modelled (out of range, over capacity, or invalid).
    Ignored,
}

impl Role {
    /// The role name of the `sicnav solve` document.
    pub fn as_str(&self) -> &'static str {
        match self {
            Role::Orca(_) => "orca",
            Role::Cv(_) => "cv",
            Role::Ignored => "ignored",
        }
    }
}

/// One human's part of a solution.
#[derive(Clone, Debug, PartialEq)]
pub struct HumanResult {
    /// Track id.
    pub id: u64,
    /// Role.
    pub role: Role,
    /// Radius used in the half-planes (with margin; raw for cv/ignored).
    pub radius: f64,
    /// Predicted states `[x, y, vx, vy]`, K+1 (empty for ignored humans).
    pub states: Vec<[f64; 4]>,
    /// `v_pref` at each step (orca humans).
    pub pref_velocities: Vec<[f64; 2]>,
    /// Lower-level multipliers at each step (orca humans).
    pub multipliers: Vec<Vec<f64>>,
}

impl HumanResult {
    /// The human's own radius: [`Self::radius`] without the half-planes'
    /// `orca.radius_margin` for ORCA humans.
    pub fn body_radius(&self, cfg: &ModelConfig) -> f64 {
        match self.role {
            Role::Orca(_) => self.radius - cfg.orca.radius_margin,
            _ => self.radius,
        }
    }
}

/// A solved MPC instance.
#[derive(Clone, Debug, PartialEq)]
pub struct MpcResult {
    /// Solver status.
    pub status: Status,
    /// Solver info.
    pub info: Info,
    /// Whether the solve was warm-started.
    pub warm: bool,
    /// Robot states, K+1 (index 0 = the, possibly clamped, input state).
    pub robot_plan: Vec<[f64; 7]>,
    /// Inputs, K.
    pub robot_inputs: Vec<[f64; 2]>,
    /// Every input human, in input order.
    pub humans: Vec<HumanResult>,
    /// The segments in the NLP, in slot order.
    pub segments_used: Vec<Segment>,
    /// Largest clearance slack (m^2 of the squared-distance constraints).
    pub soft_violation: f64,
    /// Largest lower-level complementarity `|lambda_i g_i|`.
    pub complementarity: f64,
    /// Largest clearance violation (m) of the plan against the predictions.
    pub clearance_violation: f64,
}

/// The MPC of one generated model.
pub struct Mpc {
    nlp: &'static NlpDescriptor,
    cfg: ModelConfig,
    lay: Layout,
    ipm: Ipm,
    /// Solver settings (from the model file; may be changed).
    pub settings: Settings,
    /// Settings used on a warm start.
    pub warm_settings: Settings,
    p: Vec<f64>,
    x: Vec<f64>,
    y: Vec<f64>,
    /// Shifted bound duals of a warm start (workspace).
    zl_warm: Vec<f64>,
    zu_warm: Vec<f64>,
    prev: Option<Prev>,
    case_changes: Vec<u8>,
    /// The warm iterate while a piece from the cold guess runs.
    saved: Saved,
    /// The whole NLP's best iterate ([`Ipm::best_iterate`]), the second
    /// start of the pieces after it fails.
    live_best: Vec<f64>,
    /// The cold guess `(x, y, p)` of the whole NLP, for its variants
    /// ([`Self::live_again`]).
    cold_copy: (Vec<f64>, Vec<f64>, Vec<f64>),
    /// Per ORCA slot: the indices (into the segments used) of its
    /// lower-level segments, in its slot order.
    human_segs: Vec<Vec<usize>>,
    /// The side of the robot kept for each segment in the last cycle.
    last_sides: Vec<(Segment, f64, u8)>,
    /// Pieces from the guesses of `solver.contact_restart_slack` run since
    /// this MPC was made: `(tried, kept)`.
    pub contact_restarts: (usize, usize),
    /// The last solution came from the cold guess (a cold start, or a
    /// piece from it kept in a warm solve).
    last_from_cold_guess: bool,
    /// The robot inputs of the cold guess ([`Mpc::set_cold_guess`]).
    cold_inputs: Option<Vec<[f64; 2]>>,
    /// The manoeuvre that replaces the cold guess while the cold path runs
    /// again from it (`solver.cold_contact_restart`).
    cold_manoeuvre: Option<Manoeuvre>,
    /// Known intents by human id ([`Mpc::set_intents`]).
    intents: Vec<(u64, [f64; 2], f64)>,
    /// The next [`Self::prepare`] packs the whole NLP, not a piece
    /// (`solver.cold_live_iter`; set and cleared around it by the solve).
    live: bool,
}

/// What [`Mpc::prepare`] decided, for [`Mpc::finish`].
#[derive(Clone, Debug)]
pub struct Prepared {
    /// Roles of the input humans.
    pub roles: Vec<Role>,
    /// Segments used.
    pub segs: Vec<Segment>,
    ids: Vec<Option<u64>>,
    /// Whether the guess is a warm start.
    pub warm: bool,
}

#[derive(Clone)]
struct Prev {
    x: Vec<f64>,
    y: Vec<f64>,
    /// Bound duals `(z_l, z_u)`.
    z: (Vec<f64>, Vec<f64>),
    ids: Vec<Option<u64>>,
    /// From the whole NLP (`solver.cold_live_iter`): its lower levels'
    /// multipliers belong to the relaxed rows, not to a piece's.
    live: bool,
}

/// Finds a generated model by name.
pub fn find_model(name: &str) -> Result<&'static NlpDescriptor, MpcError> {
    sicnav_generated::find(name).ok_or_else(|| {
        let known: Vec<&str> = sicnav_generated::MODELS.iter().map(|m| m.model).collect();
        MpcError::UnknownModel(name.to_string(), known.join(", "))
    })
}

/// Whether `b` is another observation of the wall `a`: nearly parallel
/// (within [`WALL_MATCH_ANGLE`]), both ends within [`WALL_MATCH_OFFSET`] of
/// `a`'s line, and overlapping along it. `Some(1.0)` with the same
/// orientation, `Some(-1.0)` with the ends swapped (the side flips with
/// it), with the larger distance of `b`'s ends from `a`'s line; `None`
/// otherwise. Endpoint noise moves the ends along and across the wall; the
/// line stays.
fn same_wall(a: &Segment, b: &Segment) -> Option<(f64, f64)> {
    let da = v2::sub(a[1], a[0]);
    let db = v2::sub(b[1], b[0]);
    let (la, lb) = (v2::norm_sq(da).sqrt(), v2::norm_sq(db).sqrt());
    if la.is_nan() || lb.is_nan() || la <= 1e-6 || lb <= 1e-6 {
        return None;
    }
    let cos = v2::dot(da, db) / (la * lb);
    if cos.abs() < WALL_MATCH_ANGLE.cos() {
        return None;
    }
    let off = |q: [f64; 2]| v2::det(da, v2::sub(q, a[0])).abs() / la;
    let worst = off(b[0]).max(off(b[1]));
    if worst > WALL_MATCH_OFFSET {
        return None;
    }
    let along = |q: [f64; 2]| v2::dot(da, v2::sub(q, a[0])) / la;
    let (t0, t1) = (along(b[0]), along(b[1]));
    if t0.max(t1) < 0.0 || t0.min(t1) > la {
        return None;
    }
    Some((cos.signum(), worst))
}

/// Largest angle (rad) between two observations of one wall.
const WALL_MATCH_ANGLE: f64 = 0.2;
/// Largest distance (m) of an observed wall end from the wall's line.
const WALL_MATCH_OFFSET: f64 = 0.75;
/// Cycles a wall's side is remembered while no observation matches it.
const WALL_MEMORY: u8 = 8;

/// Whether `point` projects onto the segment `s` (within `margin` of its
/// ends along it): a robot there cannot have passed around the wall.
fn projects_onto(point: [f64; 2], s: &Segment, margin: f64) -> bool {
    let d = v2::sub(s[1], s[0]);
    let len = v2::norm_sq(d).sqrt();
    if len.is_nan() || len <= 1e-6 {
        return false;
    }
    let t = v2::dot(d, v2::sub(point, s[0])) / len;
    t > -margin && t < len + margin
}

/// The indices of the finite segments of `segments`, nearest to `point`
/// first, at most `n`.
fn nearest_indices(segments: &[Segment], point: [f64; 2], n: usize) -> Vec<usize> {
    let mut v: Vec<(f64, usize)> = segments
        .iter()
        .enumerate()
        .filter(|(_, s)| finite2(s[0]) && finite2(s[1]))
        .map(|(i, s)| (dist_sq_point_segment(point, s[0], s[1]), i))
        .collect();
    v.sort_by(|a, b| a.0.total_cmp(&b.0));
    v.into_iter().take(n).map(|e| e.1).collect()
}

/// The finite segments of `segments`, nearest to `point` first, at most `n`.
fn nearest_segments(segments: &[Segment], point: [f64; 2], n: usize) -> Vec<Segment> {
    nearest_indices(segments, point, n)
        .into_iter()
        .map(|i| segments[i])
        .collect()
}

fn finite2(v: [f64; 2]) -> bool {
    v[0].is_finite() && v[1].is_finite()
}

impl Mpc {
    /// The MPC of the generated model `name` with the defaults of its file.
    pub fn new(name: &str) -> Result<Mpc, MpcError> {
        Self::from_descriptor(find_model(name)?)
    }

    /// The MPC of a generated model.
    pub fn from_descriptor(nlp: &'static NlpDescriptor) -> Result<Mpc, MpcError> {
        let cfg = ModelConfig::from_str_named(nlp.model_toml, nlp.model)?;
        let lay = Layout::new(&cfg);
        let ipm = Ipm::new(nlp)?;
        let s = &cfg.solver;
        let settings = Settings {
            tol_primal: s.tol_primal,
            tol_dual: s.tol_dual,
            mu_final: s.mu_final,
            mu_init: s.mu_init,
            max_iter: s.max_iter,
            deadline: Some(Duration::from_secs_f64(s.deadline_s)),
            homotopy: Some((lay.common.tau_relax, s.tau_final)),
            bound_push: 1e-2,
            trace: std::env::var_os("SICNAV_IPM_TRACE").is_some(),
            barrier_tol_factor: s.barrier_tol_factor,
            keep_best: 0.0,
            far_product: 0.0,
            mu_init_far: s.mu_init,
            obj_scale_grad: 0.0,
            mult_init: 0.0,
        };
        let warm_settings = Settings {
            mu_init: s.mu_init_warm,
            far_product: s.warm_far_product,
            bound_push: 1e-4,
            ..settings.clone()
        };
        Ok(Mpc {
            nlp,
            p: vec![0.0; lay.n_p],
            x: vec![0.0; lay.n_x],
            y: vec![0.0; nlp.n_g],
            zl_warm: vec![0.0; lay.n_x],
            live_best: vec![0.0; lay.n_x],
            cold_copy: (vec![0.0; lay.n_x], vec![0.0; nlp.n_g], vec![0.0; lay.n_p]),
            zu_warm: vec![0.0; lay.n_x],
            cfg,
            lay,
            ipm,
            settings,
            warm_settings,
            prev: None,
            case_changes: Vec::new(),
            saved: Saved {
                x: vec![0.0; nlp.n_x],
                y: vec![0.0; nlp.n_g],
                p: vec![0.0; nlp.n_p],
                z: (vec![0.0; nlp.n_x], vec![0.0; nlp.n_x]),
                case_changes: Vec::new(),
                status: Status::MaxIterations,
                info: Info::default(),
            },
            human_segs: Vec::new(),
            last_sides: Vec::new(),
            contact_restarts: (0, 0),
            last_from_cold_guess: false,
            cold_manoeuvre: None,
            cold_inputs: None,
            intents: Vec::new(),
            live: false,
        })
    }

    /// The model config.
    pub fn config(&self) -> &ModelConfig {
        &self.cfg
    }

    /// The model config, to change runtime parameters (weights, bounds,
    /// radii, ORCA settings; not `[sizes]`, which are fixed by the generated
    /// code and ignored here). Takes effect at the next solve.
    pub fn config_mut(&mut self) -> &mut ModelConfig {
        &mut self.cfg
    }

    /// The layout.
    pub fn layout(&self) -> &Layout {
        &self.lay
    }

    /// The generated model.
    pub fn nlp(&self) -> &'static NlpDescriptor {
        self.nlp
    }

    /// The name of a constraint row (for residual reports).
    pub fn row_name(&mut self, row: usize) -> String {
        self.ipm.evaluator().row_name(row)
    }

    /// Forgets the warm start and everything earlier solves leave behind, so
    /// a solve after a reset is the solve of a fresh MPC.
    pub fn reset(&mut self) {
        self.prev = None;
        self.last_from_cold_guess = false;
        self.case_changes.clear();
        self.last_sides.clear();
    }

    /// The last primal solution.
    pub fn primal(&self) -> &[f64] {
        &self.x
    }

    /// The last parameter vector.
    pub fn params(&self) -> &[f64] {
        &self.p
    }

    /// Selects the modelled humans: the `n_orca` with the lowest
    /// time-to-collision become ORCA humans, the next `n_cv` constant-velocity
    /// ones; humans with non-finite data or beyond range are ignored.
    pub fn assign(&self, obs: &Observation) -> Vec<Role> {
        let r = &obs.robot;
        let rp = [r.x, r.y];
        let rv = r.velocity();
        let mut keyed: Vec<(f64, f64, usize)> = Vec::new();
        for (i, h) in obs.humans.iter().enumerate() {
            if !(finite2(h.position)
                && finite2(h.velocity)
                && h.radius.is_finite()
                && h.radius > 0.0)
            {
                continue;
            }
            let d = [h.position[0] - rp[0], h.position[1] - rp[1]];
            let dist = (d[0] * d[0] + d[1] * d[1]).sqrt();
            if dist > self.cfg.clearance.human_range {
                continue;
            }
            let ttc = time_to_collision(
                d,
                [h.velocity[0] - rv[0], h.velocity[1] - rv[1]],
                obs.robot_radius + h.radius,
            );
            keyed.push((ttc, dist, i));
        }
        keyed.sort_by(|a, b| {
            a.0.total_cmp(&b.0)
                .then(a.1.total_cmp(&b.1))
                .then(a.2.cmp(&b.2))
        });
        let mut roles = vec![Role::Ignored; obs.humans.len()];
        let (no, nc) = (self.lay.n_orca, self.lay.n_cv);
        for (rank, &(_, _, i)) in keyed.iter().enumerate() {
            roles[i] = if rank < no {
                Role::Orca(rank)
            } else if rank < no + nc {
                Role::Cv(rank - no)
            } else {
                Role::Ignored
            };
        }
        roles
    }

    /// The segments used, nearest first, at most `n_seg` (non-finite ones dropped).
    pub fn select_segments(&self, obs: &Observation) -> Vec<Segment> {
        nearest_segments(&obs.segments, [obs.robot.x, obs.robot.y], self.lay.n_seg)
    }

    /// The robot state as used (clamped so that the first input is feasible).
    fn clamped_state(&self, obs: &Observation) -> [f64; 7] {
        let rb = &self.cfg.robot;
        let dt = self.cfg.sizes.dt;
        let mut s = obs.robot.to_array();
        for v in s.iter_mut() {
            if !v.is_finite() {
                *v = 0.0;
            }
        }
        s[3] = s[3].clamp(rb.v_min - rb.accel_max * dt, rb.v_max + rb.decel_max * dt);
        s[4] = s[4].clamp(
            -rb.omega_max - rb.omega_dot_max * dt,
            rb.omega_max + rb.omega_dot_max * dt,
        );
        s
    }

    /// Packs the parameter vector; returns the roles and the segments used.
    fn pack(&mut self, obs: &Observation) -> (Vec<Role>, Vec<Segment>) {
        let l = &self.lay;
        let c = l.common;
        let cfg = &self.cfg;
        let dt = cfg.sizes.dt;
        let x0 = self.clamped_state(obs);
        let roles = self.assign(obs);
        let freezing = self.case_rounds() > 0 && !self.live;
        let rr0 = obs.robot_radius.max(1e-3);
        let p = &mut self.p;
        p.fill(0.0);
        p[c.x0..c.x0 + NX_ROBOT].copy_from_slice(&x0);
        let far = [x0[0] + 100.0, x0[1] + 100.0];
        for j in 0..l.n_orca {
            let q = l.p_orca(j);
            let fp = [far[0] + 10.0 * j as f64, far[1]];
            p[q..q + 9].copy_from_slice(&[
                fp[0],
                fp[1],
                0.0,
                0.0,
                cfg.orca.human_radius,
                fp[0],
                fp[1],
                0.0,
                0.0,
            ]);
        }
        for k in 0..l.n_cv {
            let q = l.p_cv(k);
            let fp = [far[0] - 10.0 * (k + 1) as f64, far[1] - 30.0];
            p[q..q + 6].copy_from_slice(&[fp[0], fp[1], 0.0, 0.0, cfg.orca.human_radius, 0.0]);
        }
        for (h, role) in obs.humans.iter().zip(&roles) {
            match *role {
                Role::Orca(j) => {
                    let q = l.p_orca(j);
                    let t = cfg.orca.intent_horizon;
                    let (goal, speed) = match self.intents.iter().find(|i| i.0 == h.id) {
                        Some(&(_, g, s)) => (g, s),
                        None => (
                            [
                                h.position[0] + t * h.velocity[0],
                                h.position[1] + t * h.velocity[1],
                            ],
                            (h.velocity[0].powi(2) + h.velocity[1].powi(2)).sqrt(),
                        ),
                    };
                    p[q..q + 9].copy_from_slice(&[
                        h.position[0],
                        h.position[1],
                        h.velocity[0],
                        h.velocity[1],
                        h.radius,
                        goal[0],
                        goal[1],
                        speed,
                        1.0,
                    ]);
                }
                Role::Cv(k) => {
                    let q = l.p_cv(k);
                    p[q..q + 6].copy_from_slice(&[
                        h.position[0],
                        h.position[1],
                        h.velocity[0],
                        h.velocity[1],
                        h.radius,
                        1.0,
                    ]);
                }
                Role::Ignored => {}
            }
        }
        let segs = nearest_segments(&obs.segments, [x0[0], x0[1]], l.n_seg);
        // each ORCA human's lower level sees its own nearest segments of those
        // (the others are beyond its reach in all but crowded maps: a segment
        // farther than r + tau_obst v_max from a human cannot bind)
        self.human_segs.clear();
        for j in 0..l.n_orca {
            let q = l.p_orca(j);
            let near = if p[q + 8] != 0.0 {
                nearest_indices(&segs, [p[q], p[q + 1]], l.n_seg_orca)
            } else {
                Vec::new()
            };
            for s in 0..l.n_seg_orca {
                let r = l.p_orca_seg(j, s);
                let v = match near.get(s) {
                    Some(&i) => {
                        let g = segs[i];
                        [g[0][0], g[0][1], g[1][0], g[1][1], 1.0]
                    }
                    None => {
                        // a unit segment far away (finite geometry when unused)
                        let fp = [
                            far[0] + 50.0 + 3.0 * s as f64,
                            far[1] + 60.0 + 3.0 * j as f64,
                        ];
                        [fp[0], fp[1], fp[0] + 1.0, fp[1], 0.0]
                    }
                };
                p[r..r + HSEG_PARAMS].copy_from_slice(&v);
            }
            self.human_segs.push(near);
        }
        let mut sides = Vec::with_capacity(segs.len());
        for s in 0..l.n_seg {
            let q = l.p_seg(s);
            match segs.get(s) {
                Some(seg) => {
                    let side = if cfg.clearance.one_sided_segments {
                        let here = segment_side([x0[0], x0[1]], seg[0], seg[1]);
                        // A robot keeps the side of a wall it was on in the
                        // last cycle while it projects onto the wall: walls
                        // are not crossed, only passed around their ends. An
                        // observed centre on the other side is noise or a
                        // push across, and the wall's row brings it back (at
                        // 0.2 m observation noise, taking the observed side
                        // had robots leave the corridor for good).
                        let prev = self
                            .last_sides
                            .iter()
                            .filter_map(|(g, side, _)| {
                                same_wall(g, seg).map(|(o, e)| (o * side, e))
                            })
                            .min_by(|a, b| a.1.total_cmp(&b.1))
                            .map(|m| m.0);
                        match prev {
                            Some(prev)
                                if prev != 0.0 && projects_onto([x0[0], x0[1]], seg, rr0) =>
                            {
                                prev
                            }
                            _ => here,
                        }
                    } else {
                        0.0
                    };
                    sides.push((*seg, side));
                    p[q..q + 6]
                        .copy_from_slice(&[seg[0][0], seg[0][1], seg[1][0], seg[1][1], 1.0, side])
                }
                None => {
                    let fp = [far[0] + 50.0 + 3.0 * s as f64, far[1] + 50.0];
                    p[q..q + 6].copy_from_slice(&[fp[0], fp[1], fp[0] + 1.0, fp[1], 0.0, 0.0]);
                }
            }
        }
        // walls seen this cycle, and for a few cycles those no observation
        // matched (one noisy observation does not lose a wall's side)
        let kept: Vec<(Segment, f64, u8)> = self
            .last_sides
            .iter()
            .filter(|(g, _, age)| {
                *age < WALL_MEMORY && !sides.iter().any(|(s, _)| same_wall(g, s).is_some())
            })
            .map(|&(g, side, age)| (g, side, age + 1))
            .collect();
        self.last_sides = sides.into_iter().map(|(g, side)| (g, side, 0)).collect();
        self.last_sides.extend(kept);
        let rb = &cfg.robot;
        let o = &cfg.orca;
        let w = &cfg.weights;
        let set = |p: &mut [f64], i: usize, v: f64| p[i] = v;
        set(p, c.robot_radius, obs.robot_radius.max(1e-3));
        set(p, c.v_min, rb.v_min);
        set(p, c.v_max, rb.v_max);
        set(p, c.omega_max, rb.omega_max);
        set(p, c.accel_max, rb.accel_max);
        set(p, c.decel_max, rb.decel_max);
        set(p, c.omega_dot_max, rb.omega_dot_max);
        set(p, c.inv_tau, 1.0 / o.time_horizon);
        set(p, c.inv_tau_obst, 1.0 / o.time_horizon_obst);
        set(p, c.responsibility, o.responsibility);
        set(p, c.slack_weight, o.slack_weight);
        set(p, c.radius_margin, o.radius_margin);
        set(p, c.human_max_speed, o.human_max_speed);
        set(p, c.tau_relax, cfg.solver.tau_final);
        set(p, c.human_margin, cfg.clearance.human_margin);
        set(p, c.segment_margin, cfg.clearance.segment_margin);
        let mid = if cfg.clearance.midpoint { 1.0 } else { 0.0 };
        set(p, c.midpoint_clearance, mid);
        set(p, c.w_v_dot, w.v_dot);
        set(p, c.w_omega, w.omega);
        set(p, c.w_omega_dot, w.omega_dot);
        set(p, c.slack_l1, w.slack_l1);
        set(p, c.slack_l2, w.slack_l2);
        set(p, c.freeze_cases, if freezing { 1.0 } else { 0.0 });
        // reference: the path (or the straight line to the goal) from the
        // robot's projection on it, at the preferred speed
        let path: Vec<[f64; 2]> = match &obs.reference_path {
            Some(pth) if pth.len() >= 2 && pth.iter().all(|q| finite2(*q)) => pth.clone(),
            _ => vec![[x0[0], x0[1]], obs.goal],
        };
        let goal_ok = finite2(obs.goal);
        let path = if goal_ok {
            path
        } else {
            vec![[x0[0], x0[1]], [x0[0], x0[1]]]
        };
        let s0 = project_on_path(&path, [x0[0], x0[1]]);
        let reference = |t: usize| point_at(&path, s0 + (t + 1) as f64 * dt * rb.pref_speed);
        // heading recovery on the last step: towards the terminal reference,
        // only while the robot faces away from it, far from the goal
        let (wh, hc, hs) = {
            let r = reference(l.horizon - 1);
            let d = [r[0] - x0[0], r[1] - x0[1]];
            let len = d[0].hypot(d[1]);
            let (hc, hs) = if len > 1e-6 {
                (d[0] / len, d[1] / len)
            } else {
                (x0[2].cos(), x0[2].sin())
            };
            let away = hc * x0[2].cos() + hs * x0[2].sin() < 0.0;
            // facing (nearly) exactly away is a saddle of 1 - cos: turn the
            // reference 0.2 rad towards the side the robot already leans to
            let lean = x0[2].sin() * hc - x0[2].cos() * hs;
            let (hc, hs) = if away && lean.abs() < 0.1 {
                let a: f64 = if lean >= 0.0 { 0.2 } else { -0.2 };
                (hc * a.cos() - hs * a.sin(), hc * a.sin() + hs * a.cos())
            } else {
                (hc, hs)
            };
            let far = !goal_ok || (obs.goal[0] - x0[0]).hypot(obs.goal[1] - x0[1]) > 1.0;
            let wh = if away && far { w.heading_recovery } else { 0.0 };
            (wh, hc, hs)
        };
        for t in 0..l.horizon {
            let q = l.p_stage(t);
            let r = reference(t);
            let last = t + 1 == l.horizon;
            let (wp, wh) = if last {
                (w.position * w.terminal_factor, wh)
            } else {
                (w.position, 0.0)
            };
            p[q..q + STAGE_PARAMS].copy_from_slice(&[
                r[0],
                r[1],
                wp,
                (t + 1) as f64 * dt,
                wh,
                hc,
                hs,
            ]);
        }
        (roles, segs)
    }

    /// Robot inputs of the initial guess (shifted previous or straight ahead),
    /// clipped to the bounds, rolled out from `x0` into `self.x`.
    fn robot_guess(&mut self, x0: &[f64; 7], warm: bool) {
        let src = if warm && self.prev.is_some() {
            InputSource::Shifted
        } else {
            InputSource::Manoeuvre(Manoeuvre::Straight)
        };
        self.robot_rollout(x0, src);
    }

    /// Rolls the robot out from `x0` with inputs from `src`, clipped to the
    /// bounds, into `self.x`.
    fn robot_rollout(&mut self, x0: &[f64; 7], src: InputSource) {
        let src = match (src, self.cold_manoeuvre) {
            (InputSource::Manoeuvre(Manoeuvre::Straight), Some(g)) => InputSource::Manoeuvre(g),
            (src, _) => src,
        };
        let l = &self.lay;
        let rb = &self.cfg.robot;
        let dt = self.cfg.sizes.dt;
        let mut st = *x0;
        self.x[0..NX_ROBOT].copy_from_slice(x0);
        for t in 0..l.horizon {
            let mut u = match (&self.prev, src) {
                (Some(prev), InputSource::Shifted) => {
                    let tt = (t + 1).min(l.horizon - 1);
                    [prev.x[l.u(tt)], prev.x[l.u(tt) + 1]]
                }
                (_, InputSource::Current) => [self.x[l.u(t)], self.x[l.u(t) + 1]],
                (_, InputSource::Manoeuvre(Manoeuvre::Brake)) => [0.0, 0.0],
                (_, InputSource::Manoeuvre(Manoeuvre::Sidestep { omega, speed })) => {
                    let third = l.horizon.div_ceil(3);
                    let w = if t < third {
                        omega
                    } else if t < 2 * third {
                        -omega
                    } else {
                        0.0
                    };
                    [speed * x0[3], w]
                }
                _ => self
                    .cold_inputs
                    .as_ref()
                    .and_then(|u| u.get(t).copied())
                    .unwrap_or([x0[3], 0.0]),
            };
            if !(u[0].is_finite() && u[1].is_finite()) {
                u = [st[3], 0.0];
            }
            u[0] = u[0]
                .clamp(st[3] - rb.decel_max * dt, st[3] + rb.accel_max * dt)
                .clamp(rb.v_min, rb.v_max);
            u[1] = u[1]
                .clamp(st[4] - rb.omega_dot_max * dt, st[4] + rb.omega_dot_max * dt)
                .clamp(-rb.omega_max, rb.omega_max);
            let next = robot_step(&st, &u, dt);
            self.x[l.u(t)..l.u(t) + NU].copy_from_slice(&u);
            self.x[l.x(t + 1)..l.x(t + 1) + NX_ROBOT].copy_from_slice(&next);
            st = next;
        }
    }

    /// The ORCA lower level of human j at step t at the states of `x`,
    /// solved exactly (with the cases of those states): the problem, the
    /// values of its constraints at the optimum, and the optimum.
    fn lower_level_at(&self, x: &[f64], t: usize, j: usize) -> (OrcaQp, Vec<f64>, OrcaSolution) {
        let l = &self.lay;
        let c = l.common;
        let dt = self.cfg.sizes.dt;
        let p = &self.p;
        let robot = self.robot_agent(x, t);
        let segs: Vec<([f64; 2], [f64; 2], bool)> = (0..l.n_seg_orca)
            .map(|s| {
                let q = l.p_orca_seg(j, s);
                ([p[q], p[q + 1]], [p[q + 2], p[q + 3]], p[q + 4] != 0.0)
            })
            .collect();
        let q = l.p_orca(j);
        let active = p[q + 8] != 0.0;
        let others: Vec<([f64; 2], [f64; 2], f64, bool)> = l
            .others(j)
            .map(|k| {
                let (op, ov, orad) = self.human_agent(x, t, k);
                (op, ov, orad, p[l.p_orca(k) + 8] != 0.0)
            })
            .collect();
        let (hp, hv, radius) = self.human_agent(x, t, j);
        let h = [hp[0], hp[1], hv[0], hv[1]];
        let scene = OrcaScene {
            pos: hp,
            vel: hv,
            radius,
            robot: active.then_some(robot),
            others: &others,
            segments: &segs,
            inv_tau: p[c.inv_tau],
            inv_tau_obst: p[c.inv_tau_obst],
            inv_dt: 1.0 / dt,
            responsibility: p[c.responsibility],
        };
        let affine = affine_constraints(&scene);
        let vpref = pref_velocity(
            [h[0], h[1]],
            [p[q + 5], p[q + 6]],
            p[q + 7],
            p[c.human_max_speed],
            dt,
        );
        let qp = OrcaQp {
            affine,
            v_pref: vpref,
            v_max: p[c.human_max_speed],
            w_xi: p[c.slack_weight],
        };
        let sol = solve_orca_qp_exact(&qp)
            .or_else(|| solve_orca_qp(&qp))
            .unwrap_or(OrcaSolution {
                v: [0.0, 0.0],
                xi: 0.0,
                lambda: vec![0.0; l.n_ll],
            });
        let mut gs: Vec<f64> = qp
            .affine
            .iter()
            .map(|g| g.a[0] * sol.v[0] + g.a[1] * sol.v[1] + g.a_xi * sol.xi + g.c)
            .collect();
        gs.push(qp.v_max.powi(2) - sol.v[0].powi(2) - sol.v[1].powi(2));
        gs.push(sol.xi);
        (qp, gs, sol)
    }

    /// The largest difference (m/s) between a predicted human velocity of
    /// the current iterate and the exact ORCA optimum at the predicted states
    /// it follows from (the lower levels' optimality, checked independently
    /// of the NLP).
    pub fn lower_level_error(&self) -> f64 {
        let l = &self.lay;
        let mut e = 0.0f64;
        for t in 0..l.horizon {
            for j in 0..l.n_orca {
                if self.p[l.p_orca(j) + 8] == 0.0 {
                    continue;
                }
                let (_, _, sol) = self.lower_level_at(&self.x, t, j);
                let hn = l.h(j, t + 1);
                e = e
                    .max((self.x[hn + 2] - sol.v[0]).abs())
                    .max((self.x[hn + 3] - sol.v[1]).abs());
            }
        }
        e
    }

    /// Human states, slacks and multipliers of the initial guess: each ORCA
    /// human's lower level solved exactly along the robot plan in `x`, with
    /// multipliers on the relaxed central path of `tau0`.
    ///
    /// With frozen pieces (`freeze_cases = 1`) it also freezes each lower
    /// level's active set at that exact solution.
    fn human_guess(&mut self, tau0: f64) {
        let l = self.lay.clone();
        let dt = self.cfg.sizes.dt;
        let freezing = self.p[l.common.freeze_cases] != 0.0;
        for j in 0..l.n_orca {
            let q = l.p_orca(j);
            let h0 = l.h(j, 0);
            let src: [f64; 4] = [self.p[q], self.p[q + 1], self.p[q + 2], self.p[q + 3]];
            self.x[h0..h0 + NH].copy_from_slice(&src);
        }
        for t in 0..l.horizon {
            let sols: Vec<_> = (0..l.n_orca)
                .map(|j| self.lower_level_at(&self.x, t, j))
                .collect();
            for (j, (_, gs, sol)) in sols.into_iter().enumerate() {
                let h = l.h(j, t);
                let h = [self.x[h], self.x[h + 1]];
                self.x[l.xi(j, t)] = sol.xi.max(0.0);
                let fa = l.p_active(j, t);
                let floor = tau0.sqrt();
                for (i, g) in gs.iter().enumerate() {
                    let lam_qp = sol.lambda.get(i).copied().unwrap_or(0.0).max(0.0);
                    let lam = if freezing {
                        // the active set of the exact solution; weakly active
                        // constraints (lambda = g = 0) count as inactive
                        let active = lam_qp > (*g).max(ACTIVE_EPS);
                        self.p[fa + 2 * i] = 1.0;
                        self.p[fa + 2 * i + 1] = if active { 1.0 } else { 0.0 };
                        if active {
                            lam_qp
                        } else {
                            0.0
                        }
                    } else if *g > floor {
                        // on the relaxed central path lambda_i g_i = tau0:
                        // inactive constraints get tau0 / g, active ones keep
                        // their QP multiplier
                        tau0 / g
                    } else {
                        lam_qp.max(floor)
                    };
                    self.x[l.lam(j, t) + i] = lam.min(1e6);
                }
                let hn = l.h(j, t + 1);
                self.x[hn..hn + NH].copy_from_slice(&[
                    h[0] + dt * sol.v[0],
                    h[1] + dt * sol.v[1],
                    sol.v[0],
                    sol.v[1],
                ]);
            }
        }
    }

    /// Clearance slacks of the initial guess.
    fn sigma_guess(&mut self) {
        let l = self.lay.clone();
        let c = l.common;
        let p = &self.p;
        let dt = self.cfg.sizes.dt;
        let mid = p[c.midpoint_clearance] != 0.0;
        for t in 0..l.horizon {
            let (xp, xn) = (l.x(t), l.x(t + 1));
            let pr = [self.x[xn], self.x[xn + 1]];
            let pr_prev = [self.x[xp], self.x[xp + 1]];
            let rr = p[c.robot_radius];
            let mut ci = 0;
            let mut put = |x: &mut Vec<f64>, d: f64| {
                x[l.sigma(t) + ci] = (-d).max(0.0) + 1e-3;
                ci += 1;
            };
            // The smaller of the step-end and midpoint clearance rows.
            let human_row = |ph: [f64; 2], vh: [f64; 2], rsum: f64| {
                let end = v2::norm_sq(v2::sub(pr, ph)) - rsum * rsum;
                if !mid {
                    return end;
                }
                let (mr, mh) = step_midpoints(pr_prev, pr, ph, vh, dt);
                end.min(v2::norm_sq(v2::sub(mr, mh)) - rsum * rsum)
            };
            for j in 0..l.n_orca {
                let q = l.p_orca(j);
                let h = l.h(j, t + 1);
                let x = &self.x;
                let rsum = rr + p[q + 4] + p[c.human_margin];
                let d = human_row([x[h], x[h + 1]], [x[h + 2], x[h + 3]], rsum);
                put(&mut self.x, if p[q + 8] != 0.0 { d } else { 1.0 });
            }
            let tn = (t + 1) as f64 * dt;
            for k in 0..l.n_cv {
                let q = l.p_cv(k);
                let ph = [p[q] + tn * p[q + 2], p[q + 1] + tn * p[q + 3]];
                let rsum = rr + p[q + 4] + p[c.human_margin];
                let d = human_row(ph, [p[q + 2], p[q + 3]], rsum);
                put(&mut self.x, if p[q + 5] != 0.0 { d } else { 1.0 });
            }
            for s in 0..l.n_seg {
                let q = l.p_seg(s);
                let d = sided_dist_sq_point_segment(
                    pr,
                    [p[q], p[q + 1]],
                    [p[q + 2], p[q + 3]],
                    p[q + 5],
                ) - (rr + p[c.segment_margin]).powi(2);
                put(&mut self.x, if p[q + 4] != 0.0 { d } else { 1.0 });
            }
        }
    }

    /// The robot inputs `(v, omega)` per step of the cold guess, wherever
    /// the straight guess would be used (a cold start, the piece from the
    /// cold guess after a failed warm piece, the contact restart); clipped
    /// to the limits as they are applied, steps past its end straight ahead
    /// at the current speed. `None` (the default): straight ahead. For
    /// callers with a better first guess than straight ahead (a global plan,
    /// or a what-if study of a given robot motion). Kept until set again,
    /// also across [`Self::reset`].
    pub fn set_cold_guess(&mut self, inputs: Option<Vec<[f64; 2]>>) {
        self.cold_inputs = inputs;
    }

    /// Known intents `(id, goal, preferred speed)` of humans by track id,
    /// used for the ORCA-modelled humans with those ids instead of the
    /// estimate `g = p + T_intent v` at the observed speed (problem.md,
    /// step 3). For callers with a better estimate (a map of destinations,
    /// a learned predictor) and for what-if studies with the true intents
    /// of simulated humans. Empty (the default): the estimate for everyone.
    /// Non-finite entries are ignored. Kept until set again, also across
    /// [`Self::reset`].
    pub fn set_intents(&mut self, intents: Vec<(u64, [f64; 2], f64)>) {
        self.intents = intents
            .into_iter()
            .filter(|(_, g, s)| g[0].is_finite() && g[1].is_finite() && s.is_finite() && *s >= 0.0)
            .collect();
    }

    /// The cold guess of `obs` as a result, without solving: the robot
    /// rolled out along the cold guess's inputs ([`Self::set_cold_guess`])
    /// and every modelled human along it by its exact lower level, the MPC's
    /// own prediction of what that motion does (status `MaxIterations`, no
    /// iterations). What the next solve starts from (the warm start, the
    /// sides kept of the walls) is left as it was.
    pub fn evaluate_guess(&mut self, obs: &Observation) -> MpcResult {
        let sides = self.last_sides.clone();
        let prep = self.prepare(obs, false);
        self.last_sides = sides;
        let mut g = vec![0.0; self.nlp.n_g];
        self.ipm.evaluator().eval_fg(&self.x, &self.p, &mut g);
        self.extract(
            obs,
            &prep.roles,
            prep.segs,
            &g,
            Status::MaxIterations,
            Info::default(),
            false,
        )
    }

    /// Packs the parameters and builds the initial guess (`x`, `y`) for one
    /// situation; returns what [`Self::finish`] needs.
    pub fn prepare(&mut self, obs: &Observation, warm: bool) -> Prepared {
        let (roles, segs) = self.pack(obs);
        let x0 = self.clamped_state(obs);
        let ids: Vec<Option<u64>> = {
            let mut v = vec![None; self.lay.n_orca];
            for (h, r) in obs.humans.iter().zip(&roles) {
                if let Role::Orca(j) = r {
                    v[*j] = Some(h.id);
                }
            }
            v
        };
        let warm = warm && self.prev.is_some();
        self.robot_guess(&x0, warm);
        self.human_guess(self.settings.mu_init);
        self.sigma_guess();
        self.y.fill(0.0);
        if warm {
            // shift the multipliers of every block instance by one step
            if let Some(prev) = &self.prev {
                let per_step = 1 + if self.cfg.formulation == Formulation::Sicnav {
                    self.lay.n_orca
                } else {
                    0
                };
                let inst = self.nlp.instances;
                let same_humans = prev.ids == ids && !prev.live;
                for (ii, dst) in inst.iter().enumerate().skip(1) {
                    let (t, r) = ((ii - 1) / per_step, (ii - 1) % per_step);
                    let src = &inst[1 + (t + 1).min(self.lay.horizon - 1) * per_step + r];
                    let n = self.nlp.kinds[dst.kind].n_g;
                    if r > 0 && !same_humans {
                        continue;
                    }
                    self.y[dst.row_offset..dst.row_offset + n]
                        .copy_from_slice(&prev.y[src.row_offset..src.row_offset + n]);
                }
                // the bound duals of each step's variables (inputs,
                // accelerations, multipliers, clearance slacks) from the
                // next step of the previous solution; the step blocks cover
                // everything after the initial block, which has no bounds
                let l = &self.lay;
                let (zl, zu) = (&mut self.zl_warm, &mut self.zu_warm);
                zl[..l.n_init].copy_from_slice(&prev.z.0[..l.n_init]);
                zu[..l.n_init].copy_from_slice(&prev.z.1[..l.n_init]);
                for t in 0..l.horizon {
                    let (dst, src) = (l.u(t), l.u((t + 1).min(l.horizon - 1)));
                    zl[dst..dst + l.n_step].copy_from_slice(&prev.z.0[src..src + l.n_step]);
                    zu[dst..dst + l.n_step].copy_from_slice(&prev.z.1[src..src + l.n_step]);
                    if !same_humans {
                        // another human in a slot: its lower level's
                        // multipliers start from the central path
                        for j in 0..l.n_orca {
                            let r = l.xi(j, t)..l.lam(j, t) + l.n_ll;
                            zl[r.clone()].fill(0.0);
                            zu[r].fill(0.0);
                        }
                    }
                }
                self.ipm.warm_bound_duals(zl, zu);
            }
        }
        Prepared {
            roles,
            segs,
            ids,
            warm,
        }
    }

    /// Writes the ORCA agent cases at the current iterate `x` into the case
    /// flags of the parameters (see [`CaseUpdate`]); returns how many frozen
    /// agent lines are not in their frozen case at `x` (before the update).
    pub fn freeze_cases(&mut self, how: CaseUpdate) -> usize {
        let l = self.lay.clone();
        let mut changed = 0;
        if how == CaseUpdate::Start {
            self.case_changes.clear();
            self.case_changes.resize(l.horizon * l.n_orca * l.n_orca, 0);
        }
        let inv_tau = self.p[l.common.inv_tau];
        let mut line = 0;
        for t in 0..l.horizon {
            for j in 0..l.n_orca {
                let (hp, hv, rj) = self.human_agent(&self.x, t, j);
                let cases: Vec<_> = self
                    .line_agents(&self.x, t, j)
                    .map(|(op, ov, orad)| {
                        let pair = AgentPair::new(hp, hv, rj, op, ov, orad, inv_tau);
                        let case = agent_case(&pair);
                        // only step 0's lines are checked (below)
                        let region = if t == 0 {
                            case_region_slack(&case, agent_case_margins(&pair))
                        } else {
                            f64::INFINITY
                        };
                        (case, region)
                    })
                    .collect();
                let p = &mut self.p;
                for (k, (case, region)) in cases.into_iter().enumerate() {
                    let q = l.p_case(j, t) + CASE_FLAGS * k;
                    // Step 0's lines depend on the data alone, so their case
                    // is known. One within rounding of a region boundary
                    // stays live: frozen, its region rows (functions of the
                    // fixed initial states alone) could only be met, or
                    // relieved of their multipliers, by moving the initial
                    // state, which the initial rows fix (a stall at a primal
                    // residual ~1e-8 until the iteration cap).
                    let freeze = if region < REGION_TIE { 0.0 } else { 1.0 };
                    let new = [freeze, case.no_collision, case.on_circle, case.is_left];
                    let frozen = p[q] != 0.0;
                    let differs = p[q + 1..q + CASE_FLAGS] != new[1..];
                    match how {
                        CaseUpdate::Start => p[q..q + CASE_FLAGS].copy_from_slice(&new),
                        CaseUpdate::Rolled => {
                            if frozen {
                                p[q..q + CASE_FLAGS].copy_from_slice(&new);
                            }
                        }
                        CaseUpdate::Solution => {
                            if frozen && differs {
                                changed += 1;
                                self.case_changes[line] += 1;
                                if self.case_changes[line] >= CASE_CHANGES_TO_UNFREEZE {
                                    p[q] = 0.0;
                                } else {
                                    p[q..q + CASE_FLAGS].copy_from_slice(&new);
                                }
                            }
                        }
                    }
                    line += 1;
                }
            }
        }
        changed
    }

    /// The robot at step t of `x` as an ORCA agent: position, velocity of
    /// the plan, radius with the ORCA margin.
    fn robot_agent(&self, x: &[f64], t: usize) -> ([f64; 2], [f64; 2], f64) {
        let l = &self.lay;
        let c = l.common;
        let xt = &x[l.x(t)..l.x(t) + NX_ROBOT];
        (
            [xt[0], xt[1]],
            [xt[3] * xt[2].cos(), xt[3] * xt[2].sin()],
            self.p[c.robot_radius] + self.p[c.radius_margin],
        )
    }

    /// The other agents of ORCA human j's agent lines at step t of `x`, in
    /// slot order (the robot, then the other ORCA humans), as
    /// [`Self::robot_agent`] and [`Self::human_agent`] give them.
    fn line_agents<'a>(
        &'a self,
        x: &'a [f64],
        t: usize,
        j: usize,
    ) -> impl Iterator<Item = ([f64; 2], [f64; 2], f64)> + 'a {
        std::iter::once(self.robot_agent(x, t))
            .chain(self.lay.others(j).map(move |k| self.human_agent(x, t, k)))
    }

    /// The first complementarity row of instance "step t, ORCA human j";
    /// its rows: dynamics 2, stationarity 3, complementarity `n_ll`,
    /// feasibility `n_ll`, then 3 case-region rows per agent line.
    fn human_compl_rows(&self, t: usize, j: usize) -> usize {
        self.nlp.instances[1 + t * (1 + self.lay.n_orca) + 1 + j].row_offset + 5
    }

    /// ORCA human k at step t of `x`: position, velocity, radius with the
    /// ORCA margin.
    fn human_agent(&self, x: &[f64], t: usize, k: usize) -> ([f64; 2], [f64; 2], f64) {
        let l = &self.lay;
        let i = l.h(k, t);
        (
            [x[i], x[i + 1]],
            [x[i + 2], x[i + 3]],
            self.p[l.p_orca(k) + 4] + self.p[l.common.radius_margin],
        )
    }

    /// How many further pieces a solve may try (`solver.case_rounds` for
    /// SICNav models with ORCA humans; 0: the live NLP, no frozen pieces).
    fn case_rounds(&self) -> usize {
        if self.lay.n_orca > 0 && self.cfg.formulation == Formulation::Sicnav {
            self.cfg.solver.case_rounds
        } else {
            0
        }
    }

    /// Solves one situation. Warm-starts from the previous solution when
    /// there is one and `warm` is true.
    ///
    /// With `solver.case_rounds > 0` (SICNav models) the NLP is solved on a
    /// frozen piece: the ORCA agent cases and the lower levels' active sets
    /// of the initial guess (each kept by constraints, so a solution of the
    /// piece is an exact bilevel solution). Where a case still differs at the
    /// solution (a tie, or an unfrozen line) and the lower levels are off by
    /// more than [`LOWER_LEVEL_TOL`], or the solve failed, another piece is
    /// tried from the robot plan found (humans rolled out again along it),
    /// at most `case_rounds` times within the deadline. A solution whose
    /// cases still differ is reported as [`Status::MaxIterations`].
    pub fn solve(&mut self, obs: &Observation, warm: bool) -> MpcResult {
        self.solve_from(obs, warm, std::time::Instant::now(), None)
    }

    /// [`Self::solve`] as one step of a caller's control cycle that started
    /// at `t_start` and has `budget` in all (instead of the settings'
    /// deadlines, counted from now): for callers with fallbacks of their own
    /// within the same cycle (the planner's ladder).
    pub fn solve_in_cycle(
        &mut self,
        obs: &Observation,
        warm: bool,
        t_start: std::time::Instant,
        budget: Duration,
    ) -> MpcResult {
        self.solve_from(obs, warm, t_start, Some(budget))
    }

    /// The solve; `budget` of the cycle started at `t_start`, or (`None`)
    /// the settings' deadlines.
    fn solve_from(
        &mut self,
        obs: &Observation,
        warm: bool,
        t_start: std::time::Instant,
        budget: Option<Duration>,
    ) -> MpcResult {
        // the walls' sides the cold path starts from, for its runs from
        // other guesses (a cold start reads no previous solution)
        let before = (self.whole_nlp_first(warm)
            && self.cfg.solver.cold_contact_restart
            && self.cfg.solver.contact_restart_slack > 0.0)
            .then(|| self.last_sides.clone());
        let first = self.solve_chain(obs, warm, t_start, budget);
        match before {
            Some(before) => self.cold_contact_restart(obs, t_start, budget, first, before),
            None => first,
        }
    }

    /// Whether a solve (`warm` asked for) is a cold one of a SICNav model
    /// that starts with the whole NLP (`solver.cold_live_iter`).
    fn whole_nlp_first(&self, warm: bool) -> bool {
        self.case_rounds() > 0
            && self.cfg.solver.cold_live_iter > 0
            && !(warm && self.prev.is_some())
    }

    /// `solver.cold_contact_restart`: the cold solve `first` plans a
    /// contact; runs the whole cold path again from each of
    /// `solver.contact_restart_guesses` but straight ahead as its cold
    /// guess, from the walls' sides the first run started from (`before`),
    /// and keeps the converged
    /// solution of lowest objective ([`second_is_better`]) with the state
    /// it left, until a kept one plans clear of the humans. The result
    /// kept, with the work of all.
    fn cold_contact_restart(
        &mut self,
        obs: &Observation,
        t_start: std::time::Instant,
        budget: Option<Duration>,
        first: MpcResult,
        before: Vec<(Segment, f64, u8)>,
    ) -> MpcResult {
        let slack = self.cfg.solver.contact_restart_slack;
        if first.status != Status::Converged || self.human_slack() <= slack {
            return first;
        }
        let snapshot = |m: &Mpc| {
            (
                m.prev.clone(),
                m.last_sides.clone(),
                m.x.clone(),
                m.y.clone(),
                m.p.clone(),
                m.last_from_cold_guess,
            )
        };
        let mut kept = snapshot(self);
        let mut total = first.info.clone();
        let mut best = first;
        for i in 0..self.cfg.solver.contact_restart_guesses.len() {
            let g = self.cfg.solver.contact_restart_guesses[i];
            if g == Manoeuvre::Straight {
                continue;
            }
            if time_left(t_start, budget.or(self.settings.deadline)).is_none() {
                break;
            }
            self.last_sides.clone_from(&before);
            self.cold_manoeuvre = Some(g);
            let r = self.solve_chain(obs, false, t_start, budget);
            self.cold_manoeuvre = None;
            total = r.info.after(&total);
            let keep = second_is_better((best.status, &best.info), (r.status, &r.info));
            self.contact_restarts.0 += 1;
            self.contact_restarts.1 += usize::from(keep);
            if self.settings.trace {
                eprintln!(
                    "cold contact restart {g:?}: best f {:.6e}, {:?} f {:.6e}: keep {keep}",
                    best.info.objective, r.status, r.info.objective
                );
            }
            if keep {
                best = r;
                kept = snapshot(self);
                if self.human_slack() <= slack {
                    break;
                }
            }
        }
        (
            self.prev,
            self.last_sides,
            self.x,
            self.y,
            self.p,
            self.last_from_cold_guess,
        ) = kept;
        best.info = best.info.with_work_of(&total);
        best
    }

    /// One run of the solve: the whole NLP and its repeats on a cold start
    /// of a SICNav model, pieces and their rounds, the contact restart of
    /// a warm one.
    fn solve_chain(
        &mut self,
        obs: &Observation,
        warm: bool,
        t_start: std::time::Instant,
        budget: Option<Duration>,
    ) -> MpcResult {
        let rounds = self.case_rounds();
        self.live = self.whole_nlp_first(warm);
        let prep = self.prepare(obs, warm);
        let mut live_work = None;
        if std::mem::take(&mut self.live) {
            match self.solve_live(obs, &prep, t_start, budget) {
                Ok(r) => return r,
                Err(work) => live_work = Some(work),
            }
        }
        let mut set = if prep.warm {
            self.warm_settings.clone()
        } else {
            self.settings.clone()
        };
        // the first piece's deadline, then the whole cycle's for the others
        set.deadline = budget
            .or(set.deadline)
            .map(|d| d.saturating_sub(t_start.elapsed()));
        let budget = budget.or(self.settings.deadline);
        let total_iter = set.max_iter;
        let piece_iter = self.cfg.solver.piece_max_iter;
        if rounds > 0 {
            set.max_iter = total_iter.min(piece_iter);
        }
        let lim = Limits {
            t_start,
            budget,
            total_iter,
            piece_iter,
        };
        let chain = if live_work.is_some() {
            self.after_live(&set, &lim)
        } else {
            if rounds > 0 {
                self.freeze_cases(CaseUpdate::Start);
            }
            let (status, info) = self.solve_piece(&set);
            self.rounds(status, info, prep.warm, &lim)
        };
        let Chain {
            mut status,
            mut info,
            restarted_cold,
            mut from_cold_guess,
        } = chain;
        if live_work.is_some() {
            // the whole NLP stalled: its variants against the pieces'
            (status, info) = self.live_again(status, info, t_start, budget);
        }
        // (on frozen pieces only: a kept repeat of the whole NLP is live)
        if rounds > 0
            && status == Status::Converged
            && self.cfg.solver.neighbour_pieces > 0
            && self.p[self.lay.common.freeze_cases] != 0.0
        {
            info = self.neighbour_pieces(info, t_start, budget, total_iter, piece_iter);
        }
        let contact_slack = self.cfg.solver.contact_restart_slack;
        if prep.warm
            && !restarted_cold
            && status == Status::Converged
            && contact_slack > 0.0
            && self.human_slack() > contact_slack
            && (self.cfg.solver.contact_restart_touching
                || self.human_slack_steps(0..1) <= contact_slack)
        {
            // each guess a piece's iterations, also without case rounds
            // (CVMM): a guess that does not converge within them is dropped
            let cap = total_iter.min(piece_iter);
            let kept;
            (info, kept) = self.contact_restart(status, info, t_start, budget, cap);
            from_cold_guess |= kept;
        }
        self.last_from_cold_guess = from_cold_guess;
        if let Some(work) = live_work {
            info = info.after(&work);
        }
        self.finish(obs, prep, status, info)
    }

    /// The case rounds after a first piece (`status`, `info`): while the
    /// humans' cases or active sets at a converged piece differ from the
    /// frozen ones (and the lower level is off by more than
    /// [`LOWER_LEVEL_TOL`]), another piece frozen at that solution; after a
    /// failed piece, one continued from its last robot iterate (a warm
    /// start's first failure also tries the cold guess).
    fn rounds(&mut self, mut status: Status, mut info: Info, warm: bool, lim: &Limits) -> Chain {
        let mut round = 0;
        let rounds = self.case_rounds();
        let Limits {
            t_start,
            budget,
            total_iter,
            piece_iter,
        } = *lim;
        let mut restarted_cold = false;
        let mut from_cold_guess = !warm;
        let trace = self.settings.trace;
        while rounds > 0 && round <= rounds {
            let converged = status == Status::Converged;
            if converged {
                let ch = self.freeze_cases(CaseUpdate::Solution);
                let err = if ch > 0 {
                    self.lower_level_error()
                } else {
                    0.0
                };
                if trace {
                    eprintln!(
                        "round {round}: converged it {} changed {ch} ll_err {err:.2e}",
                        info.iterations
                    );
                }
                if ch == 0 || err <= LOWER_LEVEL_TOL {
                    break;
                }
            } else if trace {
                eprintln!("round {round}: {status:?} it {}", info.iterations);
            }
            if round == rounds || status == Status::Deadline {
                if converged {
                    status = Status::MaxIterations;
                }
                break;
            }
            round += 1;
            // Another piece: the robot plan found (or the last iterate), the
            // humans rolled out exactly along it, cases and active sets frozen
            // there. After a failure, from a cold start.
            let mut again = if converged {
                let mut w = self.warm_settings.clone();
                w.mu_init = self.cfg.solver.mu_init_case;
                w
            } else {
                self.y.fill(0.0);
                self.settings.clone()
            };
            // the whole cycle counts: guesses and checks between pieces too
            match time_left(t_start, budget) {
                Some(rest) => again.deadline = budget.map(|_| rest),
                None => {
                    if converged {
                        status = Status::Deadline;
                    }
                    break;
                }
            }
            let left = total_iter.saturating_sub(info.iterations);
            if left == 0 {
                break;
            }
            again.max_iter = left.min(piece_iter);
            let set = again;
            let (sa, ia) = self.piece(InputSource::Current, CaseUpdate::Rolled, &set);
            let mut total = ia.after(&info);
            let f_warm = ia.objective;
            (status, info) = (sa, ia);
            if !converged && warm && !restarted_cold {
                // The first failure of a warm-started solve also tries the
                // cold guess (straight ahead), kept where the continued piece
                // failed or the cold one costs less than
                // `solver.cold_restart_gain` times as much: the warm iterate
                // carries the last plan's local solution, which can be a
                // robot waiting for a human to pass where going ahead is far
                // cheaper (and reachable from the cold guess); a margin,
                // because under observation noise switching between near-
                // equal solutions makes the robot erratic.
                restarted_cold = true;
                let left = total_iter.saturating_sub(total.iterations);
                if let (true, Some(rest)) = (left > 0, time_left(t_start, budget)) {
                    let mut cold = set.clone();
                    cold.max_iter = left.min(piece_iter);
                    cold.deadline = budget.map(|_| rest);
                    let (sb, ib) = self.guess_piece(status, &info, &cold, Manoeuvre::Straight);
                    total = ib.after(&total);
                    let keep_cold = sb == Status::Converged
                        && (sa != Status::Converged
                            || ib.objective < self.cfg.solver.cold_restart_gain * f_warm);
                    if trace {
                        eprintln!(
                            "round {round}: warm iterate {sa:?} f {:.4e}, cold guess {sb:?} f {:.4e}: keep {}",
                            f_warm,
                            ib.objective,
                            if keep_cold { "cold" } else { "warm" }
                        );
                    }
                    if keep_cold {
                        from_cold_guess = true;
                        (status, info) = (sb, ib);
                    } else {
                        self.restore();
                        (status, info) = (self.saved.status, self.saved.info.clone());
                    }
                }
            }
            info = info.with_work_of(&total);
        }
        Chain {
            status,
            info,
            restarted_cold,
            from_cold_guess,
        }
    }

    /// After a failed whole NLP ([`Self::solve_live`]): the pieces and
    /// their case rounds from its last robot iterate and, when it differs,
    /// from its best ([`Ipm::best_iterate`]: lowest objective among the
    /// iterates within `solver.live_best_primal` of feasibility); the chain
    /// kept is the converged one of lower objective (the first unless the
    /// second is lower by more than 1e-6 relative).
    fn after_live(&mut self, set: &Settings, lim: &Limits) -> Chain {
        let best = match self.ipm.best_iterate() {
            Some((xb, _)) if xb != &self.x[..] => {
                self.live_best.copy_from_slice(xb);
                true
            }
            _ => false,
        };
        let (sa, ia) = self.piece(InputSource::Current, CaseUpdate::Start, set);
        let a = self.rounds(sa, ia, false, lim);
        let left = lim.total_iter.saturating_sub(a.info.iterations);
        let rest = time_left(lim.t_start, lim.budget);
        let (true, true, Some(rest)) = (best, left > 0, rest) else {
            return a;
        };
        self.save(a.status, &a.info);
        let mut second = set.clone();
        second.deadline = lim.budget.map(|_| rest);
        second.max_iter = second.max_iter.min(left);
        self.x.copy_from_slice(&self.live_best);
        self.y.fill(0.0);
        let (sb, ib) = self.piece(InputSource::Current, CaseUpdate::Start, &second);
        // the second chain's iteration cap counts the first one's work
        let b = self.rounds(sb, ib.after(&a.info), false, lim);
        let keep_b = second_is_better((a.status, &a.info), (b.status, &b.info));
        if self.settings.trace {
            eprintln!(
                "whole NLP failed: pieces from its last iterate {:?} f {:.6e}, from its best {:?} f {:.6e}",
                a.status, a.info.objective, b.status, b.info.objective
            );
        }
        if keep_b {
            b
        } else {
            self.restore();
            Chain {
                info: a.info.with_work_of(&b.info),
                ..a
            }
        }
    }

    /// The whole NLP again from the cold guess kept by [`Self::solve_live`],
    /// in each of the variants that are on: `solver.cold_live_scaled` (the
    /// objective scaled as IPOPT scales it), then `solver.cold_live_mult_init`
    /// (every multiplier started at that value, as IPOPT starts them), then
    /// `solver.cold_live_barrier_tol` (IPOPT's barrier tolerance factor),
    /// each within half of the time left and `solver.cold_live_again_iter`
    /// iterations. One is kept where it converges to a
    /// lower objective than the solution so far (`status`, `info`) by more
    /// than 1e-6 relative, or where that one did not converge. Returns the
    /// status and info of the solution kept, with the work of all.
    fn live_again(
        &mut self,
        mut status: Status,
        mut info: Info,
        t_start: std::time::Instant,
        budget: Option<Duration>,
    ) -> (Status, Info) {
        let v = &self.cfg.solver;
        let max_iter = v.cold_live_again_iter;
        // (objective scaling, initial multipliers, barrier tolerance factor)
        let variants = [
            (v.cold_live_scaled, 0.0, 0.0, "scaled"),
            (
                0.0,
                v.cold_live_mult_init,
                0.0,
                "multipliers at IPOPT's start",
            ),
            (
                0.0,
                0.0,
                v.cold_live_barrier_tol,
                "IPOPT's barrier tolerance",
            ),
        ];
        for (scale, mult_init, barrier_tol, what) in variants {
            if scale <= 0.0 && mult_init <= 0.0 && barrier_tol <= 0.0 {
                continue;
            }
            let Some(rest) = time_left(t_start, budget.or(self.settings.deadline)) else {
                break;
            };
            self.save(status, &info);
            self.x.copy_from_slice(&self.cold_copy.0);
            self.y.copy_from_slice(&self.cold_copy.1);
            self.p.copy_from_slice(&self.cold_copy.2);
            let mut again = self.settings.clone();
            again.max_iter = max_iter;
            again.obj_scale_grad = scale;
            again.mult_init = mult_init;
            if barrier_tol > 0.0 {
                again.barrier_tol_factor = barrier_tol;
            }
            again.deadline = budget.or(self.settings.deadline).map(|_| rest / 2);
            let (s2, i2) = self.solve_piece(&again);
            let keep = second_is_better((status, &info), (s2, &i2));
            if self.settings.trace {
                eprintln!(
                    "whole NLP again ({what}): {s2:?} it {} f {:.6e} (before: {status:?} f {:.6e}): keep {keep}",
                    i2.iterations, i2.objective, info.objective
                );
            }
            let total = i2.after(&info);
            if keep {
                (status, info) = (s2, total);
            } else {
                self.restore();
                info = info.with_work_of(&total);
            }
        }
        (status, info)
    }

    /// `solver.cold_live_iter`: the whole NLP from the cold guess that
    /// [`Self::prepare`] built (`self.live`: cases live, complementarity
    /// relaxed), within half of the time left. Its result where it
    /// converges; else its work, with the parameters set for frozen pieces
    /// and the multipliers zero: the caller goes on with a piece from its
    /// last robot iterate (nearer a good solution than the cold guess in
    /// the traced cases, also where the pieces after it need more case
    /// rounds).
    fn solve_live(
        &mut self,
        obs: &Observation,
        prep: &Prepared,
        t_start: std::time::Instant,
        budget: Option<Duration>,
    ) -> Result<MpcResult, Info> {
        let mut set = self.settings.clone();
        set.max_iter = self.cfg.solver.cold_live_iter;
        set.keep_best = self.cfg.solver.live_best_primal;
        // half of what is left: the pieces after it need time too
        set.deadline = budget
            .or(set.deadline)
            .map(|d| d.saturating_sub(t_start.elapsed()) / 2);
        // the cold guess, for the repeats of `live_again` (none when both are off)
        if self.cfg.solver.any_live_repeat() {
            self.cold_copy.0.copy_from_slice(&self.x);
            self.cold_copy.1.copy_from_slice(&self.y);
            self.cold_copy.2.copy_from_slice(&self.p);
        }
        let (status, mut info) = self.solve_piece(&set);
        if self.settings.trace {
            eprintln!("whole NLP: {status:?} it {}", info.iterations);
        }
        if status == Status::Converged {
            (_, info) = self.live_again(status, info, t_start, budget);
            self.last_from_cold_guess = true;
            return Ok(self.finish(obs, prep.clone(), status, info));
        }
        self.p[self.lay.common.freeze_cases] = 1.0;
        self.y.fill(0.0);
        Err(info)
    }

    /// The frozen agent lines of the current iterate that sit on the
    /// boundary between the cut-off circle and a leg, held there by their
    /// cut-off-circle case-region row (value below `BINDING_REGION`,
    /// multiplier at least `BINDING_MULTIPLIER`). The half-plane is
    /// continuous across that boundary (the legs are tangent to the circle),
    /// so the piece on the other side continues the same solution. `g`:
    /// the constraint values at the iterate.
    fn binding_circle_lines(&self, g: &[f64]) -> Vec<BindingLine> {
        let l = &self.lay;
        let mut out = Vec::new();
        for t in 0..l.horizon {
            for j in 0..l.n_orca {
                // 3 region rows per agent line (collision, cut-off circle,
                // leg side) after the feasibility rows
                let region = self.human_compl_rows(t, j) + 2 * l.n_ll;
                for k in 0..l.n_orca {
                    let q = l.p_case(j, t) + CASE_FLAGS * k;
                    // frozen, and not in the collision case
                    if self.p[q] == 0.0 || self.p[q + 1] == 0.0 {
                        continue;
                    }
                    let row = region + 3 * k;
                    if g[row + 1] < BINDING_REGION && self.y[row + 1].abs() >= BINDING_MULTIPLIER {
                        out.push(BindingLine { q, row, j, t, k });
                    }
                }
            }
        }
        out
    }

    /// The frozen lower-level constraints of the current iterate that are
    /// biactive (`g_i = 0` and `lambda_i = 0`) and held in their active set
    /// by its boundary: a frozen-active one whose `lambda_i >= 0` bound binds
    /// (bound dual at least `BINDING_MULTIPLIER`), a frozen-inactive one whose
    /// `g_i >= 0` row binds. `(active flag index, complementarity row,
    /// feasibility row)` each; the slack `xi` is left out (its `xi >= 0`
    /// is implied by the stationarity and always biactive where no agent
    /// line binds). `g`: the constraint values at the iterate.
    fn binding_active_sets(&self, g: &[f64]) -> Vec<(usize, usize, usize)> {
        let l = &self.lay;
        let (zl, _) = self.ipm.bound_duals();
        let mut out = Vec::new();
        if self.p[l.common.freeze_cases] == 0.0 {
            return out;
        }
        for t in 0..l.horizon {
            for j in 0..l.n_orca {
                let cr = self.human_compl_rows(t, j);
                let feas = cr + l.n_ll;
                let fa = l.p_active(j, t);
                let lam = l.lam(j, t);
                for i in 0..l.n_ll - 1 {
                    if self.p[fa + 2 * i] == 0.0 {
                        continue;
                    }
                    let binds = if self.p[fa + 2 * i + 1] != 0.0 {
                        self.x[lam + i] < BINDING_REGION && zl[lam + i] >= BINDING_MULTIPLIER
                    } else {
                        g[feas + i] < BINDING_REGION && self.y[feas + i].abs() >= BINDING_MULTIPLIER
                    };
                    if binds {
                        out.push((fa + 2 * i + 1, cr + i, feas + i));
                    }
                }
            }
        }
        out
    }

    /// `solver.neighbour_pieces`: a converged piece held at the boundary of
    /// its frozen cases ([`Self::binding_circle_lines`]: those lines' circle
    /// and leg cases swapped, the leg on the side the state is on) or of its
    /// frozen active sets ([`Self::binding_active_sets`]: those constraints'
    /// active and inactive swapped) continues in that neighbouring piece,
    /// warm-started from the solution, which lies in both: every move is
    /// continuous. The neighbour is kept where it converges to an exact
    /// bilevel solution with a lower objective, else the solution is
    /// restored. At most that many times.
    fn neighbour_pieces(
        &mut self,
        info: Info,
        t_start: std::time::Instant,
        budget: Option<Duration>,
        total_iter: usize,
        piece_iter: usize,
    ) -> Info {
        let mut best = info.clone();
        let mut total = info;
        let mut g = vec![0.0; self.nlp.n_g];
        for _ in 0..self.cfg.solver.neighbour_pieces {
            self.ipm.evaluator().eval_fg(&self.x, &self.p, &mut g);
            let lines = self.binding_circle_lines(&g);
            let sets = self.binding_active_sets(&g);
            if lines.is_empty() && sets.is_empty() {
                break;
            }
            let left = total_iter.saturating_sub(total.iterations).min(piece_iter);
            let (true, Some(rest)) = (left > 0, time_left(t_start, budget)) else {
                break;
            };
            self.save(Status::Converged, &best);
            let inv_tau = self.p[self.lay.common.inv_tau];
            for b in &lines {
                let q = b.q;
                let (hp, hv, rj) = self.human_agent(&self.x, b.t, b.j);
                let (op, ov, orad) = self.line_agents(&self.x, b.t, b.j).nth(b.k).unwrap();
                let m = agent_case_margins(&AgentPair::new(hp, hv, rj, op, ov, orad, inv_tau));
                // across the cut-off circle's test; to a leg, the one on
                // the state's side of the leg-side test
                let to_leg = self.p[q + 2] != 0.0;
                self.p[q + 2] = if to_leg { 0.0 } else { 1.0 };
                if to_leg {
                    self.p[q + 3] = if m[2] > 0.0 { 1.0 } else { 0.0 };
                }
                self.y[b.row..b.row + 3].fill(0.0);
            }
            for &(f, cr, feas) in &sets {
                self.p[f] = if self.p[f] != 0.0 { 0.0 } else { 1.0 };
                self.y[cr] = 0.0;
                self.y[feas] = 0.0;
            }
            let mut set = self.warm_settings.clone();
            set.mu_init = self.cfg.solver.mu_init_case;
            set.max_iter = left;
            set.deadline = budget.map(|_| rest);
            let (sn, inf) = self.solve_piece(&set);
            total = inf.after(&total);
            let exact = sn == Status::Converged && {
                let ch = self.freeze_cases(CaseUpdate::Solution);
                ch == 0 || self.lower_level_error() <= LOWER_LEVEL_TOL
            };
            let keep = exact && inf.objective < best.objective;
            if self.settings.trace {
                eprintln!(
                    "neighbour piece ({} lines, {} active sets): best f {:.6e}, {sn:?} f {:.6e}: keep {keep}",
                    lines.len(),
                    sets.len(),
                    best.objective,
                    inf.objective
                );
            }
            if keep {
                best = inf;
            } else {
                self.restore();
                break;
            }
        }
        best.with_work_of(&total)
    }

    /// The largest robot-human clearance slack of the current iterate (m^2).
    fn human_slack(&self) -> f64 {
        self.human_slack_steps(0..self.lay.horizon)
    }

    /// The largest robot-human clearance slack of the current iterate at
    /// the steps `steps` (0: the state after the first input).
    fn human_slack_steps(&self, steps: std::ops::Range<usize>) -> f64 {
        let l = &self.lay;
        steps
            .flat_map(|t| {
                self.x[l.sigma(t)..l.sigma(t) + l.n_orca + l.n_cv]
                    .iter()
                    .copied()
            })
            .fold(0.0f64, f64::max)
    }

    /// `solver.contact_restart_slack`: the converged warm solution in the
    /// iterate plans a contact; solves a piece from each of
    /// `solver.contact_restart_guesses` in turn and keeps one where it
    /// converges to an exact bilevel solution (its ORCA cases confirmed)
    /// whose objective is below `solver.cold_restart_gain` times the best
    /// so far's, until one kept is clear of the humans. Returns the info of
    /// the solution kept, with the work of all, and whether it is not the
    /// warm one.
    fn contact_restart(
        &mut self,
        status: Status,
        info: Info,
        t_start: std::time::Instant,
        budget: Option<Duration>,
        max_iter: usize,
    ) -> (Info, bool) {
        let contact_slack = self.cfg.solver.contact_restart_slack;
        let mut best = info.clone();
        let mut total = info;
        let mut kept_any = false;
        for i in 0..self.cfg.solver.contact_restart_guesses.len() {
            let g = self.cfg.solver.contact_restart_guesses[i];
            // straight ahead right after a solution from it finds nearly
            // the same one again
            if g == Manoeuvre::Straight && self.last_from_cold_guess {
                continue;
            }
            let Some(rest) = time_left(t_start, budget) else {
                break;
            };
            let mut cold = self.settings.clone();
            cold.max_iter = max_iter;
            cold.deadline = budget.map(|_| rest);
            let (sc, ic) = self.guess_piece(status, &best, &cold, g);
            total = ic.after(&total);
            let exact = sc == Status::Converged
                && (self.case_rounds() == 0 || {
                    let ch = self.freeze_cases(CaseUpdate::Solution);
                    ch == 0 || self.lower_level_error() <= LOWER_LEVEL_TOL
                });
            // a margin, as for a failed warm piece: under observation noise
            // switching between near-equal solutions makes the robot erratic
            let keep = exact && ic.objective < self.cfg.solver.cold_restart_gain * best.objective;
            self.contact_restarts.0 += 1;
            self.contact_restarts.1 += usize::from(keep);
            if self.settings.trace {
                eprintln!(
                    "contact restart {g:?}: best f {:.4e}, {sc:?} exact {exact} f {:.4e}: keep {keep}",
                    best.objective, ic.objective,
                );
            }
            if keep {
                best = ic;
                kept_any = true;
                if self.human_slack() <= contact_slack {
                    break;
                }
            } else {
                self.restore();
            }
        }
        (best.with_work_of(&total), kept_any)
    }

    /// Keeps the current iterate (see [`Self::restore`]) and solves a piece
    /// from the guess `g` (the robot's motion from the initial state; the
    /// cold guess: [`Manoeuvre::Straight`]), multipliers zero, cases frozen
    /// afresh.
    fn guess_piece(
        &mut self,
        status: Status,
        info: &Info,
        set: &Settings,
        g: Manoeuvre,
    ) -> (Status, Info) {
        self.save(status, info);
        self.y.fill(0.0);
        self.piece(InputSource::Manoeuvre(g), CaseUpdate::Start, set)
    }

    /// One more piece from `src` (the robot plan rolled out from the
    /// packed initial state, the humans' lower levels solved exactly along
    /// it, cases frozen by `how`).
    fn piece(&mut self, src: InputSource, how: CaseUpdate, set: &Settings) -> (Status, Info) {
        let x0: [f64; 7] = std::array::from_fn(|i| self.p[self.lay.common.x0 + i]);
        self.robot_rollout(&x0, src);
        self.human_guess(set.mu_init);
        self.sigma_guess();
        self.freeze_cases(how);
        self.solve_piece(set)
    }

    /// Solves the NLP from the current guess; `p` then holds the solve's
    /// parameters (with the final homotopy value).
    fn solve_piece(&mut self, set: &Settings) -> (Status, Info) {
        let r = self.ipm.solve(&self.p, &mut self.x, &mut self.y, set);
        self.p.copy_from_slice(self.ipm.params());
        r
    }

    /// The current iterate, to come back to.
    fn save(&mut self, status: Status, info: &Info) {
        let (zl, zu) = self.ipm.bound_duals();
        let s = &mut self.saved;
        s.x.copy_from_slice(&self.x);
        s.y.copy_from_slice(&self.y);
        s.p.copy_from_slice(&self.p);
        s.z.0.copy_from_slice(zl);
        s.z.1.copy_from_slice(zu);
        s.case_changes.clone_from(&self.case_changes);
        s.status = status;
        s.info.clone_from(info);
    }

    /// Comes back to the iterate of the last [`Self::save`].
    fn restore(&mut self) {
        let s = &self.saved;
        self.x.copy_from_slice(&s.x);
        self.y.copy_from_slice(&s.y);
        self.p.copy_from_slice(&s.p);
        self.ipm.set_bound_duals(&s.z.0, &s.z.1);
        self.case_changes.clone_from(&s.case_changes);
    }

    /// The current iterate `(p, x, y)`, for an external solver.
    pub fn iterate_mut(&mut self) -> (&mut [f64], &mut [f64], &mut [f64]) {
        (&mut self.p, &mut self.x, &mut self.y)
    }

    /// Builds the result from the current iterate and remembers it for the
    /// next warm start.
    pub fn finish(
        &mut self,
        obs: &Observation,
        prep: Prepared,
        status: Status,
        info: Info,
    ) -> MpcResult {
        let mut g = vec![0.0; self.nlp.n_g];
        self.ipm.evaluator().eval_fg(&self.x, &self.p, &mut g);
        let result = self.extract(obs, &prep.roles, prep.segs, &g, status, info, prep.warm);
        if matches!(
            status,
            Status::Converged | Status::MaxIterations | Status::Deadline
        ) {
            let (zl, zu) = self.ipm.bound_duals();
            // a solution of the whole NLP where pieces are the rule
            let live = self.case_rounds() > 0 && self.p[self.lay.common.freeze_cases] == 0.0;
            match &mut self.prev {
                // the buffers of the last one, reused
                Some(prev) => {
                    prev.x.copy_from_slice(&self.x);
                    prev.y.copy_from_slice(&self.y);
                    prev.z.0.copy_from_slice(zl);
                    prev.z.1.copy_from_slice(zu);
                    prev.ids = prep.ids;
                    prev.live = live;
                }
                None => {
                    self.prev = Some(Prev {
                        x: self.x.clone(),
                        y: self.y.clone(),
                        z: (zl.to_vec(), zu.to_vec()),
                        ids: prep.ids,
                        live,
                    })
                }
            }
        } else {
            self.prev = None;
        }
        result
    }

    #[allow(clippy::too_many_arguments)]
    fn extract(
        &self,
        obs: &Observation,
        roles: &[Role],
        segs: Vec<Segment>,
        g: &[f64],
        status: Status,
        info: Info,
        warm: bool,
    ) -> MpcResult {
        let l = &self.lay;
        let c = l.common;
        let p = &self.p;
        let x = &self.x;
        let dt = self.cfg.sizes.dt;
        let k = l.horizon;
        let mut robot_plan: Vec<[f64; 7]> = (0..=k)
            .map(|t| {
                let mut s = [0.0; 7];
                s.copy_from_slice(&x[l.x(t)..l.x(t) + 7]);
                s
            })
            .collect();
        robot_plan[0].copy_from_slice(&p[c.x0..c.x0 + 7]);
        let robot_inputs: Vec<[f64; 2]> = (0..k).map(|t| [x[l.u(t)], x[l.u(t) + 1]]).collect();
        let mut compl = 0.0f64;
        let mut humans = Vec::with_capacity(obs.humans.len());
        for (h, role) in obs.humans.iter().zip(roles) {
            let hr = match *role {
                Role::Orca(j) => {
                    let q = l.p_orca(j);
                    let mut states: Vec<[f64; 4]> = (0..=k)
                        .map(|t| {
                            let i = l.h(j, t);
                            [x[i], x[i + 1], x[i + 2], x[i + 3]]
                        })
                        .collect();
                    // index 0 is the observation itself (the solver holds it to tolerance)
                    states[0] = [p[q], p[q + 1], p[q + 2], p[q + 3]];
                    let prefs = (0..k)
                        .map(|t| {
                            let s = states[t];
                            pref_velocity(
                                [s[0], s[1]],
                                [p[q + 5], p[q + 6]],
                                p[q + 7],
                                p[c.human_max_speed],
                                dt,
                            )
                        })
                        .collect();
                    let mut mults = Vec::with_capacity(k);
                    let n_agents = l.n_orca;
                    for t in 0..k {
                        let lam = &x[l.lam(j, t)..l.lam(j, t) + l.n_ll];
                        // reported in the interface order: agents, every
                        // segment used (0 where not in this lower level),
                        // speed, xi
                        let mut full = vec![0.0; n_agents + segs.len() + 2];
                        full[..n_agents].copy_from_slice(&lam[..n_agents]);
                        if let Some(own) = self.human_segs.get(j) {
                            for (s, &i) in own.iter().enumerate() {
                                full[n_agents + i] = lam[n_agents + s];
                            }
                        }
                        let tail = full.len() - 2;
                        full[tail..].copy_from_slice(&lam[l.n_ll - 2..]);
                        mults.push(full);
                        let cr = self.human_compl_rows(t, j);
                        let feas = cr + l.n_ll;
                        let fa = l.p_active(j, t);
                        for (i, lv) in lam.iter().enumerate() {
                            // a frozen active constraint's value is in its
                            // complementarity row (its feasibility row is 1)
                            let frozen_active =
                                p[c.freeze_cases] * p[fa + 2 * i] * p[fa + 2 * i + 1];
                            let gi = if frozen_active != 0.0 {
                                g[cr + i]
                            } else {
                                g[feas + i]
                            };
                            compl = compl.max((lv * gi).abs());
                        }
                    }
                    HumanResult {
                        id: h.id,
                        role: *role,
                        radius: h.radius + p[c.radius_margin],
                        states,
                        pref_velocities: prefs,
                        multipliers: mults,
                    }
                }
                Role::Cv(_) => HumanResult {
                    id: h.id,
                    role: *role,
                    radius: h.radius,
                    states: (0..=k)
                        .map(|t| {
                            let tt = t as f64 * dt;
                            [
                                h.position[0] + tt * h.velocity[0],
                                h.position[1] + tt * h.velocity[1],
                                h.velocity[0],
                                h.velocity[1],
                            ]
                        })
                        .collect(),
                    pref_velocities: vec![],
                    multipliers: vec![],
                },
                Role::Ignored => HumanResult {
                    id: h.id,
                    role: *role,
                    radius: h.radius,
                    states: vec![],
                    pref_velocities: vec![],
                    multipliers: vec![],
                },
            };
            humans.push(hr);
        }
        let soft = (0..k)
            .flat_map(|t| x[l.sigma(t)..l.sigma(t) + l.n_coll].iter().copied())
            .fold(0.0f64, f64::max);
        let clearance_violation =
            clearance_violation(&robot_plan, &humans, &segs, obs.robot_radius, &self.cfg);
        MpcResult {
            status,
            info,
            warm,
            robot_plan,
            robot_inputs,
            humans,
            segments_used: segs,
            soft_violation: soft,
            complementarity: compl,
            clearance_violation,
        }
    }
}

/// Largest violation (m) of the required clearances by a robot plan against
/// human predictions and segments (steps 1..=K).
pub fn clearance_violation(
    plan: &[[f64; 7]],
    humans: &[HumanResult],
    segs: &[Segment],
    robot_radius: f64,
    cfg: &ModelConfig,
) -> f64 {
    let mut worst = 0.0f64;
    for (t, s) in plan.iter().enumerate().skip(1) {
        for h in humans {
            if let Some(hs) = h.states.get(t) {
                let need = robot_radius + h.body_radius(cfg) + cfg.clearance.human_margin;
                let d = ((s[0] - hs[0]).powi(2) + (s[1] - hs[1]).powi(2)).sqrt();
                worst = worst.max(need - d);
            }
        }
        for seg in segs {
            let d = dist_sq_point_segment([s[0], s[1]], seg[0], seg[1]).sqrt();
            worst = worst.max(robot_radius + cfg.clearance.segment_margin - d);
        }
    }
    worst
}

/// Time until two discs (relative position `d`, relative velocity `w`,
/// radii sum `r`) touch; 0 when they overlap, infinity when they never do.
pub fn time_to_collision(d: [f64; 2], w: [f64; 2], r: f64) -> f64 {
    let c = d[0] * d[0] + d[1] * d[1] - r * r;
    if c <= 0.0 {
        return 0.0;
    }
    let a = w[0] * w[0] + w[1] * w[1];
    let b = d[0] * w[0] + d[1] * w[1];
    if a <= 1e-12 || b >= 0.0 {
        return f64::INFINITY;
    }
    let disc = b * b - a * c;
    if disc < 0.0 {
        return f64::INFINITY;
    }
    (-b - disc.sqrt()) / a
}

/// Arc length of the projection of `q` on the polyline.
fn project_on_path(path: &[[f64; 2]], q: [f64; 2]) -> f64 {
    let (mut best, mut best_s, mut acc) = (f64::INFINITY, 0.0, 0.0);
    for w in path.windows(2) {
        let (a, b) = (w[0], w[1]);
        let ab = [b[0] - a[0], b[1] - a[1]];
        let len2 = ab[0] * ab[0] + ab[1] * ab[1];
        let len = len2.sqrt();
        let s = if len2 > 1e-12 {
            (((q[0] - a[0]) * ab[0] + (q[1] - a[1]) * ab[1]) / len2).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let c = [a[0] + s * ab[0], a[1] + s * ab[1]];
        let d = (q[0] - c[0]).powi(2) + (q[1] - c[1]).powi(2);
        if d < best {
            best = d;
            best_s = acc + s * len;
        }
        acc += len;
    }
    best_s
}

/// The point at arc length `s` of the polyline (clamped to its ends).
fn point_at(path: &[[f64; 2]], s: f64) -> [f64; 2] {
    let mut acc = 0.0;
    for w in path.windows(2) {
        let (a, b) = (w[0], w[1]);
        let len = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
        if acc + len >= s && len > 1e-12 {
            let f = ((s - acc) / len).clamp(0.0, 1.0);
            return [a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1])];
        }
        acc += len;
    }
    *path.last().unwrap_or(&[0.0, 0.0])
}

/// A convenience constructor of an observed human.
pub fn human(id: u64, position: [f64; 2], velocity: [f64; 2], radius: f64) -> HumanObs {
    HumanObs {
        id,
        position,
        velocity,
        radius,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A sidestep turns one way for the first third of the horizon and back
    /// for the second, within the robot's bounds: the robot ends beside its
    /// straight path on the turn's side, heading nearly as it started; the
    /// mirrored sidestep mirrors it, and braking slows down at the largest
    /// deceleration.
    #[test]
    fn manoeuvre_rollouts() {
        let mut mpc = Mpc::new("sicnav_h2_k8").unwrap();
        let (l, rb, dt) = (mpc.lay.clone(), mpc.cfg.robot.clone(), mpc.cfg.sizes.dt);
        let x0 = [0.0, 0.0, 0.0, 0.8, 0.0, 0.0, 0.0];
        let end = |mpc: &Mpc| {
            let e = l.x(l.horizon);
            [mpc.x[e], mpc.x[e + 1], mpc.x[e + 2]]
        };
        let side = |omega: f64| Manoeuvre::Sidestep { omega, speed: 0.5 };
        mpc.robot_rollout(&x0, InputSource::Manoeuvre(side(0.6)));
        let left = end(&mpc);
        let third = l.horizon.div_ceil(3);
        for t in 0..l.horizon {
            let (v, w) = (mpc.x[l.u(t)], mpc.x[l.u(t) + 1]);
            assert!((0.4 - 1e-12..=0.8).contains(&v), "t {t}: v {v}");
            assert!(w.abs() <= rb.omega_max);
            if t < third {
                assert!(w > 0.0, "t {t}: omega {w}");
            } else if t < 2 * third {
                assert!(w < 0.0, "t {t}: omega {w}");
            }
        }
        // the first input: the speed halved, as far as the deceleration allows
        assert!((mpc.x[l.u(0)] - (0.8 - rb.decel_max * dt).max(0.4)).abs() < 1e-12);
        assert!(left[1] > 0.1, "beside the path: {left:?}");
        assert!(left[2].abs() < 0.3, "heading back: {left:?}");
        mpc.robot_rollout(&x0, InputSource::Manoeuvre(side(-0.6)));
        let right = end(&mpc);
        for k in 0..3 {
            let mirrored = if k == 0 { left[k] } else { -left[k] };
            assert!((right[k] - mirrored).abs() < 1e-9, "{right:?} vs {left:?}");
        }
        mpc.robot_rollout(&x0, InputSource::Manoeuvre(Manoeuvre::Brake));
        assert!((mpc.x[l.u(0)] - (0.8 - rb.decel_max * dt)).abs() < 1e-12);
        assert_eq!(mpc.x[l.u(l.horizon - 1)], 0.0);
        assert_eq!(end(&mpc)[1], 0.0);
    }
}
