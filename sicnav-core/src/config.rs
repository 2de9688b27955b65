//! Model configs (`models/*.toml`): one file per generated solver variant.
//!
//! Sizes (`[sizes]`) are fixed at code-generation time; everything else is a
//! default for a runtime parameter that the MPC loop packs every cycle.
//! Unknown keys are rejected and every value is validated before anything is
//! generated; errors name the file and the field.
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Which NLP a model describes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Formulation {
    /// The bilevel SICNav MPC: `n_orca` humans predicted by ORCA (KKT lower level).
    Sicnav,
    /// The non-interactive baseline: every human at constant velocity.
    Cvmm,
}

/// A whole model file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelConfig {
    /// Model name (must equal the file stem; a Rust identifier).
    pub name: String,
    /// Formulation.
    pub formulation: Formulation,
    /// One-line description.
    #[serde(default)]
    pub description: String,
    /// Sizes fixed at code generation.
    pub sizes: Sizes,
    /// Robot model and limits.
    #[serde(default)]
    pub robot: Robot,
    /// ORCA lower level.
    #[serde(default)]
    pub orca: Orca,
    /// Clearance constraints.
    #[serde(default)]
    pub clearance: Clearance,
    /// Cost weights and soft-constraint penalties.
    #[serde(default)]
    pub weights: Weights,
    /// Solver settings.
    #[serde(default)]
    pub solver: SolverSettings,
}

/// Sizes fixed at code-generation time.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Sizes {
    /// Number of MPC steps `K`.
    pub horizon: usize,
    /// Step length (s).
    pub dt: f64,
    /// Humans predicted with ORCA (bilevel).
    pub n_orca: usize,
    /// Humans predicted at constant velocity.
    pub n_cv: usize,
    /// Static line-segment slots.
    pub n_seg: usize,
    /// Segments in each ORCA human's lower level: the nearest to that human,
    /// chosen when the parameters are packed (capped at `n_seg`). Segment
    /// half-planes are the bulk of a lower level (8 of them cost half of an
    /// interior-point iteration of `sicnav_h2_k8`), while RVO2 itself only
    /// considers obstacles within `tau_obst * v_max + r` (about 1 m).
    #[serde(default = "default_n_seg_orca")]
    pub n_seg_orca: usize,
}

fn default_n_seg_orca() -> usize {
    3
}

/// Robot model and limits.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Robot {
    /// Disc radius (m).
    pub radius: f64,
    /// Maximum forward speed (m/s).
    pub v_max: f64,
    /// Minimum speed (m/s, <= 0; reverse limit).
    pub v_min: f64,
    /// Maximum angular rate (rad/s).
    pub omega_max: f64,
    /// Maximum acceleration (m/s^2).
    pub accel_max: f64,
    /// Maximum deceleration (m/s^2, positive).
    pub decel_max: f64,
    /// Maximum angular acceleration (rad/s^2).
    pub omega_dot_max: f64,
    /// Preferred speed along the reference path (m/s).
    pub pref_speed: f64,
}

impl Default for Robot {
    fn default() -> Self {
        Robot {
            radius: 0.25,
            v_max: 0.95,
            v_min: -0.2,
            omega_max: 1.047,
            accel_max: 0.5,
            decel_max: 1.5,
            omega_dot_max: 4.0,
            pref_speed: 0.9,
        }
    }
}

/// ORCA lower level (and intent estimation).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Orca {
    /// Agent time horizon `tau` (s).
    pub time_horizon: f64,
    /// Obstacle time horizon (s).
    pub time_horizon_obst: f64,
    /// Share of the avoidance each human assumes it takes (RVO2: 0.5).
    pub responsibility: f64,
    /// Weight `w_xi` of the squared slack `xi` relaxing the agent half-planes.
    /// Heavy, so that `xi` only keeps the lower level feasible where RVO2
    /// would fall back to its `linearProgram3`: where `v_pref` violates a
    /// half-plane by `d`, the predicted human moves `w d / (1 + w)` of it
    /// (RVO2's: all of it). At 1 it avoided half as much, and along motions
    /// around the corridor's contacts the predictions were off by 0.115 m
    /// at the median and 1.29 m at the 90th percentile over 2 s (all three
    /// humans modelled, true intents); at 10 / 100: 0.045 / 0.009 m and
    /// 0.73 / 0.19 m (models/README.md, "Heavy ORCA slack").
    pub slack_weight: f64,
    /// Margin added to every radius in the half-planes (m).
    pub radius_margin: f64,
    /// Maximum human speed `v_max_h` (m/s).
    pub human_max_speed: f64,
    /// Intent horizon: goal `g = p + T_intent v` (s).
    pub intent_horizon: f64,
    /// Default human radius when a track has none (m).
    pub human_radius: f64,
}

impl Default for Orca {
    fn default() -> Self {
        Orca {
            time_horizon: 2.0,
            time_horizon_obst: 0.5,
            responsibility: 0.5,
            slack_weight: 30.0,
            radius_margin: 0.01,
            human_max_speed: 1.5,
            intent_horizon: 2.0,
            human_radius: 0.3,
        }
    }
}

/// Clearance constraints of the upper level.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Clearance {
    /// Extra distance kept to humans beyond the radii (m). problem.md has
    /// 0.02; 0.05 with the heavy `orca.slack_weight`: once the predicted
    /// humans avoid as RVO2's do, the plans pass them closely and 0.02 m
    /// left no room for the prediction's errors (models/README.md).
    pub human_margin: f64,
    /// Extra distance kept to segments beyond the robot radius (m).
    pub segment_margin: f64,
    /// Humans farther than this from the robot are ignored (m).
    pub human_range: f64,
    /// Keep the robot on its current side of each segment where it projects
    /// inside the segment (a wall cannot be crossed between two steps); off:
    /// the plain distance, symmetric about the segment.
    pub one_sided_segments: bool,
    /// Also keep the robot-human clearance at the middle of every step (robot
    /// on its chord, humans at their step velocity), with the same slack as
    /// the row at the step's end: two sampled instants 0.25 s apart miss
    /// contacts of a relative motion that passes between them.
    pub midpoint: bool,
}

impl Default for Clearance {
    fn default() -> Self {
        Clearance {
            human_margin: 0.05,
            segment_margin: 0.05,
            one_sided_segments: true,
            midpoint: true,
            human_range: 8.0,
        }
    }
}

/// Cost weights.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Weights {
    /// Reference position tracking.
    pub position: f64,
    /// Multiplier of the position weight at the last step.
    pub terminal_factor: f64,
    /// Longitudinal acceleration.
    pub v_dot: f64,
    /// Angular rate.
    pub omega: f64,
    /// Angular acceleration.
    pub omega_dot: f64,
    /// Linear (exact, L1) penalty on clearance slacks.
    pub slack_l1: f64,
    /// Quadratic penalty on clearance slacks.
    pub slack_l2: f64,
    /// Terminal heading alignment `w (1 - cos(theta_K - theta_ref))`, towards
    /// the direction from the robot to its terminal reference, applied only
    /// while the robot faces away from it (more than 90 degrees) and is more
    /// than 1 m from the goal. A 2 s horizon cannot see the payoff of a
    /// 3 s turn on the spot, so without it a robot that has turned away
    /// (dodging) reverses to its goal at `v_min` for the rest of the episode;
    /// 0 switches it off.
    pub heading_recovery: f64,
}

impl Default for Weights {
    fn default() -> Self {
        Weights {
            position: 1.0,
            terminal_factor: 100.0,
            v_dot: 0.1,
            omega: 0.1,
            omega_dot: 0.01,
            slack_l1: 1.0e3,
            slack_l2: 1.0e4,
            heading_recovery: 300.0,
        }
    }
}

/// Interior-point solver settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SolverSettings {
    /// Tolerance on primal infeasibility (max norm).
    pub tol_primal: f64,
    /// Tolerance on scaled dual infeasibility (max norm).
    pub tol_dual: f64,
    /// Final complementarity relaxation `tau` of the lower levels (`lambda_i g_i = tau`).
    pub tau_final: f64,
    /// Final barrier parameter.
    pub mu_final: f64,
    /// Initial barrier parameter on a cold start.
    pub mu_init: f64,
    /// Initial barrier parameter on a warm start.
    pub mu_init_warm: f64,
    /// A warm start whose largest complementarity product (inequality
    /// slack times multiplier, bound distance times bound dual) exceeds
    /// this starts its barrier at [`Self::mu_init`] instead of
    /// [`Self::mu_init_warm`] (0: never). The shifted multipliers of rows
    /// and bounds that the new guess no longer has active (a clearance
    /// slack at zero with its bound dual at the L1 weight, pushed off its
    /// bound) sit orders of magnitude off the central path at
    /// `mu_init_warm`, and came down one short step after another. At 10:
    /// 12-18 % fewer warm iterations in the bench, 5-15 % fewer cycle
    /// iterations in the corridor, but more human contacts there at
    /// observation noise 0.05-0.2 (models/README.md), so off by default.
    pub warm_far_product: f64,
    /// Iteration cap.
    pub max_iter: usize,
    /// Wall-clock deadline per solve (s).
    pub deadline_s: f64,
    /// Solves on frozen pieces (SICNav models): the case of every agent
    /// half-plane (collision, cut-off circle, left or right leg) and the
    /// active set of every lower level are fixed from the initial guess and
    /// kept by constraints, so the NLP is smooth and free of complementarity
    /// and its solutions are exact bilevel solutions. After a failed piece
    /// (or a case tie at the solution) another piece is tried, rolled out
    /// from the last iterate, at most this many times. 0: one NLP whose cases
    /// and relaxed complementarity follow the iterate.
    pub case_rounds: usize,
    /// Initial barrier parameter of a re-solve after the ORCA cases changed.
    pub mu_init_case: f64,
    /// Iteration cap of one piece (with `case_rounds > 0`): a piece not
    /// solved within it is left for the next one, rolled out from its last
    /// iterate.
    pub piece_max_iter: usize,
    /// After the first failed piece of a warm-started solve, a piece from
    /// the cold guess (straight ahead) runs beside the one continued from
    /// the failed iterate; its solution is kept when the continued one did
    /// not converge, or when its objective is below this fraction of the
    /// continued one's (in [0, 1]; 0: only when the continued one failed).
    /// The same fraction decides between the warm and the cold solution of
    /// [`Self::contact_restart_slack`].
    pub cold_restart_gain: f64,
    /// The barrier parameter is lowered once the optimality error of the
    /// barrier problem is at most this factor times `mu` (IPOPT's
    /// `barrier_tol_factor`, 10 there). Larger: fewer iterations spent
    /// centring at each `mu`.
    pub barrier_tol_factor: f64,
    /// A converged warm-started solve whose plan still uses a robot-human
    /// clearance slack above this value (m^2, squared-distance rows) also
    /// tries other initial guesses, one kept where it converges with an
    /// objective below [`Self::cold_restart_gain`] times the best so far's:
    /// the warm iterate carries the last plan's local solution, from which a
    /// contact can be the cheapest way on while another solution avoids it.
    /// The guesses are [`Self::contact_restart_guesses`] (straight ahead
    /// not right after a solution from the cold guess, a cold start or a
    /// kept cold piece, which would find nearly the same one). 0: off.
    /// Only where the plan's first step is clear (its slack at most this
    /// value), unless [`Self::contact_restart_touching`]: a plan already
    /// touching there cannot be steered out of it within the step, and a
    /// restart costs iterations.
    pub contact_restart_slack: f64,
    /// Also restart where the plan's first step already touches (default
    /// false). Fewer contacts in the corridor and the doorway (models/README,
    /// "The sidestep guesses"), at a cost in iterations, most of it in dense
    /// scenes where every plan touches from the first step.
    pub contact_restart_touching: bool,
    /// The guesses of [`Self::contact_restart_slack`], tried in this order,
    /// each kept where it converges to an exact bilevel solution with an
    /// objective below [`Self::cold_restart_gain`] times the best so far;
    /// the first kept one with a plan clear of the humans ends the search.
    /// [`Manoeuvre::Straight`] is skipped right after a solution from the
    /// cold guess (which is straight ahead); the others are not. Empty: off.
    pub contact_restart_guesses: Vec<Manoeuvre>,
    /// A converged piece whose solution is held at the boundary of its
    /// piece, by an ORCA line's cut-off-circle case region (the line would
    /// change to a leg, or the other way, to lower the objective) or by a
    /// biactive lower-level constraint's active set (`g_i = 0 = lambda_i`,
    /// the objective lower on the other side): stationary for its piece
    /// but not for the bilevel problem. It continues in the neighbouring
    /// piece from that solution, kept where it converges to a lower
    /// objective; at most this many times per solve. 0 (the default):
    /// off, a piece's solution is final. On, with pieces alone
    /// ([`Self::cold_live_iter`] 0), the solver reached IPOPT's objective
    /// far more often, at a cost in iterations, and the corridor robot had
    /// no fewer contacts (README, "Checked against IPOPT").
    pub neighbour_pieces: usize,
    /// Cold starts (no previous solution to warm-start from) of SICNav
    /// models first solve the whole NLP, with the ORCA cases following the
    /// iterate and the complementarity relaxed to `lambda_i g_i = tau`,
    /// `tau` driven to [`Self::tau_final`] with the barrier (the NLP the
    /// IPOPT reference solves), for at most this many iterations and half
    /// of the deadline; where that converges its solution is the answer
    /// (complementarity at `tau_final`), else the solve goes on with
    /// frozen pieces from its last robot iterate, with their own
    /// [`Self::max_iter`]. The relaxed path crosses the pieces'
    /// boundaries, where a piece's solution can be held, so it reaches
    /// IPOPT's local solutions (README, "Checked against IPOPT"). 0: pieces
    /// only.
    pub cold_live_iter: usize,
    /// Where the whole NLP of [`Self::cold_live_iter`] does not converge,
    /// the pieces start from its last robot iterate and, as a second chain,
    /// from its iterate of lowest objective among those with primal
    /// infeasibility at most this (when that is another one); the chain
    /// kept is the converged one of lower objective. The whole NLP often
    /// passes near a better solution than where it stalls (the batch
    /// example on `sicnav verify`'s situations: lower objectives in 2-7 of
    /// 100 per model, none higher; README, "Checked against IPOPT"). 0:
    /// off, the last iterate only.
    pub live_best_primal: f64,
    /// Where the whole NLP of a cold solve converges, it is solved again
    /// from the cold guess with IPOPT's gradient-based objective scaling
    /// (the objective times `min(1, this / max|grad f(x0)|)`), and the
    /// converged solution of lower objective is kept (the first unless the
    /// second is lower by more than 1e-6 relative). The scaled path often
    /// ends at another local solution, nearer IPOPT's (README, "Checked
    /// against IPOPT"). 0: off.
    pub cold_live_scaled: f64,
    /// The iteration cap of each repeat of the whole NLP, the scaled one
    /// of [`Self::cold_live_scaled`] and the one of
    /// [`Self::cold_live_mult_init`] (each within half of the time left).
    /// Their paths are longer than the first one's: with the cap of
    /// [`Self::cold_live_iter`] (200) they stopped short of solutions at or
    /// below IPOPT's in `sicnav verify`'s situations `h1` 40, `h2` 73, 75,
    /// `h3` 74 and `h4` 36, which they reach in 207, 411, 439, 300 and
    /// 221 iterations (README, "Checked against IPOPT").
    pub cold_live_again_iter: usize,
    /// After the scaled whole NLP of [`Self::cold_live_scaled`], the whole
    /// NLP once more from the cold guess (unscaled, at most
    /// [`Self::cold_live_again_iter`] iterations, within half of the time left)
    /// with every bound dual and inequality multiplier started at this
    /// value, as IPOPT starts them (`bound_mult_init_val` 1), instead of
    /// `mu / distance`; the converged solution of lowest objective is kept,
    /// as for the scaled one. Another start, another local solution
    /// (README, "Checked against IPOPT"). 0: off.
    pub cold_live_mult_init: f64,
    /// After the repeats of [`Self::cold_live_scaled`] and
    /// [`Self::cold_live_mult_init`], the whole NLP once more from the cold
    /// guess (unscaled, the multipliers on the central path, at most
    /// [`Self::cold_live_again_iter`] iterations, within half of the time
    /// left) with this barrier tolerance factor, IPOPT's
    /// `barrier_tol_factor` 10, in place of [`Self::barrier_tol_factor`]:
    /// each barrier problem is then solved to 10 `mu` before `mu` falls,
    /// a slower path that ends at other local solutions; the converged
    /// solution of lowest objective is kept. 0: off.
    pub cold_live_barrier_tol: f64,
    /// A cold solve of a SICNav model (the whole NLP and its repeats)
    /// whose converged plan still uses a robot-human clearance slack above
    /// [`Self::contact_restart_slack`] solves the whole cold path again from
    /// each of [`Self::contact_restart_guesses`] other than straight ahead
    /// (the cold guess itself) as its cold guess, keeping the converged
    /// solution of lowest objective, until a kept one plans clear of the
    /// humans: the straight guess runs into the human, and all of the
    /// whole NLP's variants from it can end at the same touching solution
    /// while one from a sidestep passes the human (README, "Checked against
    /// IPOPT"). Within the time left. False: off.
    pub cold_contact_restart: bool,
}

/// A robot motion from the initial state, the initial guess of a piece:
/// each leads the solver to a different local solution of the nonconvex
/// clearance constraints (passing a human on one side or the other).
/// Written `{ kind = "straight" }`, `{ kind = "brake" }` or
/// `{ kind = "sidestep", omega = 0.6, speed = 0.5 }` in a model file.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Manoeuvre {
    /// Straight ahead at the current speed (the cold start's guess).
    Straight,
    /// Braking to a stop at the largest deceleration, heading kept.
    Brake,
    /// A sidestep: turning at `omega` (rad/s, positive to the left) for the
    /// first third of the horizon and back for the second, straight for
    /// the last, at `speed` times the current speed; the rollout clips
    /// both to the robot's bounds.
    Sidestep {
        /// Turn rate (rad/s), positive to the left.
        omega: f64,
        /// Speed as a fraction of the current speed, in [0, 1].
        speed: f64,
    },
}

impl Default for SolverSettings {
    fn default() -> Self {
        SolverSettings {
            tol_primal: 1e-8,
            tol_dual: 1e-6,
            tau_final: 1e-8,
            mu_final: 1e-8,
            mu_init: 1e-1,
            mu_init_warm: 1e-3,
            warm_far_product: 0.0,
            max_iter: 200,
            deadline_s: 0.1,
            case_rounds: 4,
            mu_init_case: 1e-2,
            piece_max_iter: 40,
            cold_restart_gain: 0.5,
            barrier_tol_factor: 1e4,
            contact_restart_slack: 1e-3,
            contact_restart_touching: false,
            contact_restart_guesses: vec![
                Manoeuvre::Straight,
                Manoeuvre::Sidestep {
                    omega: 0.6,
                    speed: 0.5,
                },
                Manoeuvre::Sidestep {
                    omega: -0.6,
                    speed: 0.5,
                },
            ],
            neighbour_pieces: 0,
            cold_live_iter: 200,
            live_best_primal: 0.1,
            cold_live_scaled: 100.0,
            cold_live_again_iter: 500,
            cold_live_mult_init: 1.0,
            cold_live_barrier_tol: 10.0,
            cold_contact_restart: true,
        }
    }
}

impl SolverSettings {
    /// Whether any repeat of the whole NLP of a cold solve is on
    /// ([`Self::cold_live_scaled`], [`Self::cold_live_mult_init`],
    /// [`Self::cold_live_barrier_tol`]).
    pub fn any_live_repeat(&self) -> bool {
        self.cold_live_scaled > 0.0
            || self.cold_live_mult_init > 0.0
            || self.cold_live_barrier_tol > 0.0
    }
}

/// A config error: file, field, what is wrong. Displays as one line.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{file}: {field}: {message}")]
pub struct ConfigError {
    /// The file (or `<string>`).
    pub file: String,
    /// The dotted field name (or `document` for syntax errors).
    pub field: String,
    /// What is wrong.
    pub message: String,
}

impl ModelConfig {
    /// Parses and validates a model file.
    pub fn from_file(path: &Path) -> Result<ModelConfig, ConfigError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| ConfigError {
            file: file.clone(),
            field: "document".into(),
            message: format!("cannot read: {e}"),
        })?;
        let cfg = Self::from_str_named(&text, &file)?;
        let stem = path.file_stem().and_then(|s| s.to_str()).unwrap_or("");
        if cfg.name != stem {
            return Err(ConfigError {
                file,
                field: "name".into(),
                message: format!("must equal the file name `{stem}` (got `{}`)", cfg.name),
            });
        }
        Ok(cfg)
    }

    /// Parses and validates a model document; `file` names it in errors.
    pub fn from_str_named(text: &str, file: &str) -> Result<ModelConfig, ConfigError> {
        let cfg: ModelConfig = toml::from_str(text).map_err(|e| {
            // toml's message is multi-line (with a snippet); keep one line.
            let msg = e.message().replace('\n', " ");
            let field = match e.span() {
                Some(span) => {
                    let line = text[..span.start.min(text.len())].matches('\n').count() + 1;
                    format!("line {line}")
                }
                None => "document".into(),
            };
            ConfigError {
                file: file.to_string(),
                field,
                message: msg,
            }
        })?;
        cfg.validate().map_err(|(field, message)| ConfigError {
            file: file.to_string(),
            field,
            message,
        })?;
        Ok(cfg)
    }

    /// Checks every value; returns `(field, message)` of the first problem.
    pub fn validate(&self) -> Result<(), (String, String)> {
        fn pos(field: &str, v: f64) -> Result<(), (String, String)> {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err((
                    field.into(),
                    format!("must be a finite number > 0 (got {v})"),
                ))
            }
        }
        fn nonneg(field: &str, v: f64) -> Result<(), (String, String)> {
            if v.is_finite() && v >= 0.0 {
                Ok(())
            } else {
                Err((
                    field.into(),
                    format!("must be a finite number >= 0 (got {v})"),
                ))
            }
        }
        let ident_ok = !self.name.is_empty()
            && self
                .name
                .chars()
                .all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '_')
            && !self.name.starts_with(|c: char| c.is_ascii_digit());
        if !ident_ok {
            return Err((
                "name".into(),
                format!("must be a lower-case identifier (got `{}`)", self.name),
            ));
        }
        let s = &self.sizes;
        if s.horizon == 0 || s.horizon > 64 {
            return Err((
                "sizes.horizon".into(),
                format!("must be in 1..=64 (got {})", s.horizon),
            ));
        }
        pos("sizes.dt", s.dt)?;
        match self.formulation {
            Formulation::Sicnav => {
                if s.n_orca == 0 {
                    return Err((
                        "sizes.n_orca".into(),
                        "must be >= 1 for the sicnav formulation (got 0)".into(),
                    ));
                }
            }
            Formulation::Cvmm => {
                if s.n_orca != 0 {
                    return Err((
                        "sizes.n_orca".into(),
                        format!("must be 0 for the cvmm formulation (got {})", s.n_orca),
                    ));
                }
            }
        }
        if s.n_orca > 12 || s.n_cv > 32 || s.n_seg > 32 {
            return Err((
                "sizes".into(),
                format!(
                    "too large: n_orca <= 12, n_cv <= 32, n_seg <= 32 (got {}, {}, {})",
                    s.n_orca, s.n_cv, s.n_seg
                ),
            ));
        }
        let r = &self.robot;
        pos("robot.radius", r.radius)?;
        pos("robot.v_max", r.v_max)?;
        if !(r.v_min.is_finite() && r.v_min <= 0.0) {
            return Err((
                "robot.v_min".into(),
                format!("must be a finite number <= 0 (got {})", r.v_min),
            ));
        }
        pos("robot.omega_max", r.omega_max)?;
        pos("robot.accel_max", r.accel_max)?;
        pos("robot.decel_max", r.decel_max)?;
        pos("robot.omega_dot_max", r.omega_dot_max)?;
        pos("robot.pref_speed", r.pref_speed)?;
        if r.pref_speed > r.v_max {
            return Err((
                "robot.pref_speed".into(),
                format!(
                    "must be <= robot.v_max = {} (got {})",
                    r.v_max, r.pref_speed
                ),
            ));
        }
        let o = &self.orca;
        pos("orca.time_horizon", o.time_horizon)?;
        pos("orca.time_horizon_obst", o.time_horizon_obst)?;
        if !(o.responsibility > 0.0 && o.responsibility <= 1.0) {
            return Err((
                "orca.responsibility".into(),
                format!("must be in (0, 1] (got {})", o.responsibility),
            ));
        }
        pos("orca.slack_weight", o.slack_weight)?;
        nonneg("orca.radius_margin", o.radius_margin)?;
        pos("orca.human_max_speed", o.human_max_speed)?;
        pos("orca.intent_horizon", o.intent_horizon)?;
        pos("orca.human_radius", o.human_radius)?;
        let c = &self.clearance;
        nonneg("clearance.human_margin", c.human_margin)?;
        nonneg("clearance.segment_margin", c.segment_margin)?;
        pos("clearance.human_range", c.human_range)?;
        let w = &self.weights;
        pos("weights.position", w.position)?;
        pos("weights.terminal_factor", w.terminal_factor)?;
        nonneg("weights.v_dot", w.v_dot)?;
        nonneg("weights.omega", w.omega)?;
        nonneg("weights.omega_dot", w.omega_dot)?;
        nonneg("weights.heading_recovery", w.heading_recovery)?;
        pos("weights.slack_l1", w.slack_l1)?;
        pos("weights.slack_l2", w.slack_l2)?;
        let v = &self.solver;
        pos("solver.tol_primal", v.tol_primal)?;
        pos("solver.tol_dual", v.tol_dual)?;
        pos("solver.tau_final", v.tau_final)?;
        pos("solver.mu_final", v.mu_final)?;
        pos("solver.mu_init", v.mu_init)?;
        pos("solver.mu_init_warm", v.mu_init_warm)?;
        nonneg("solver.warm_far_product", v.warm_far_product)?;
        if v.piece_max_iter == 0 {
            return Err((
                "solver.piece_max_iter".into(),
                "must be >= 1 (got 0)".into(),
            ));
        }
        if v.max_iter == 0 {
            return Err(("solver.max_iter".into(), "must be >= 1 (got 0)".into()));
        }
        pos("solver.deadline_s", v.deadline_s)?;
        pos("solver.mu_init_case", v.mu_init_case)?;
        pos("solver.barrier_tol_factor", v.barrier_tol_factor)?;
        nonneg("solver.contact_restart_slack", v.contact_restart_slack)?;
        nonneg("solver.live_best_primal", v.live_best_primal)?;
        nonneg("solver.cold_live_scaled", v.cold_live_scaled)?;
        nonneg("solver.cold_live_mult_init", v.cold_live_mult_init)?;
        nonneg("solver.cold_live_barrier_tol", v.cold_live_barrier_tol)?;
        if v.any_live_repeat() && v.cold_live_again_iter == 0 {
            return Err((
                "solver.cold_live_again_iter".into(),
                "must be >= 1 while solver.cold_live_scaled, solver.cold_live_mult_init or \
                 solver.cold_live_barrier_tol is on (got 0)"
                    .into(),
            ));
        }
        for (i, g) in v.contact_restart_guesses.iter().enumerate() {
            if let Manoeuvre::Sidestep { omega, speed } = *g {
                let field = format!("solver.contact_restart_guesses[{i}]");
                if !(omega.is_finite() && omega != 0.0) {
                    return Err((
                        field,
                        format!("sidestep omega must be finite and not 0 (got {omega})"),
                    ));
                }
                if !(0.0..=1.0).contains(&speed) {
                    return Err((
                        field,
                        format!("sidestep speed must be in [0, 1] (got {speed})"),
                    ));
                }
            }
        }
        if !(0.0..=1.0).contains(&v.cold_restart_gain) {
            return Err((
                "solver.cold_restart_gain".into(),
                format!("must be in [0, 1] (got {})", v.cold_restart_gain),
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const OK: &str = r#"
name = "m"
formulation = "sicnav"
[sizes]
horizon = 8
dt = 0.25
n_orca = 2
n_cv = 2
n_seg = 4
"#;

    /// `OK` with one `[solver]` line added.
    fn with_solver(line: &str) -> Result<ModelConfig, ConfigError> {
        ModelConfig::from_str_named(&format!("{OK}\n[solver]\n{line}\n"), "m.toml")
    }

    #[test]
    fn contact_restart_guesses_parse_and_are_checked() {
        let c = with_solver(
            r#"contact_restart_guesses = [{ kind = "brake" }, { kind = "sidestep", omega = -0.5, speed = 1.0 }]"#,
        )
        .unwrap();
        assert_eq!(
            c.solver.contact_restart_guesses,
            vec![
                Manoeuvre::Brake,
                Manoeuvre::Sidestep {
                    omega: -0.5,
                    speed: 1.0
                }
            ]
        );
        let c = with_solver("contact_restart_guesses = []").unwrap();
        assert!(c.solver.contact_restart_guesses.is_empty());
        // the defaults: straight, then a sidestep to each side
        let d = SolverSettings::default().contact_restart_guesses;
        assert_eq!(d[0], Manoeuvre::Straight);
        assert!(matches!(
            (d[1], d[2]),
            (Manoeuvre::Sidestep { omega: a, .. }, Manoeuvre::Sidestep { omega: b, .. }) if a > 0.0 && b == -a
        ));
        for (bad, what) in [
            (
                r#"{ kind = "sidestep", omega = 0.0, speed = 0.5 }"#,
                "omega",
            ),
            (
                r#"{ kind = "sidestep", omega = nan, speed = 0.5 }"#,
                "omega",
            ),
            (
                r#"{ kind = "sidestep", omega = 0.6, speed = 1.5 }"#,
                "speed",
            ),
        ] {
            let e = with_solver(&format!(
                "contact_restart_guesses = [{{ kind = \"straight\" }}, {bad}]"
            ))
            .unwrap_err();
            assert_eq!(e.field, "solver.contact_restart_guesses[1]", "{bad}");
            assert!(e.message.contains(what), "{bad}: {}", e.message);
        }
        // unknown kinds and fields are parse errors
        assert!(with_solver(r#"contact_restart_guesses = [{ kind = "jump" }]"#).is_err());
        assert!(with_solver(
            r#"contact_restart_guesses = [{ kind = "sidestep", omega = 1, speed = 1, x = 2 }]"#
        )
        .is_err());
    }

    #[test]
    fn cold_restart_gain_is_a_fraction() {
        for bad in ["-0.1", "1.5", "nan"] {
            let e = with_solver(&format!("cold_restart_gain = {bad}")).unwrap_err();
            assert_eq!(e.field, "solver.cold_restart_gain", "{bad}");
        }
        let c = with_solver("cold_restart_gain = 0").unwrap();
        assert_eq!(c.solver.cold_restart_gain, 0.0);
    }

    #[test]
    fn contact_restart_slack_is_finite_and_not_negative() {
        for bad in ["-1e-3", "nan", "inf"] {
            let e = with_solver(&format!("contact_restart_slack = {bad}")).unwrap_err();
            assert_eq!(e.field, "solver.contact_restart_slack", "{bad}");
        }
        let c = with_solver("contact_restart_slack = 0").unwrap();
        assert_eq!(c.solver.contact_restart_slack, 0.0);
        assert_eq!(
            ModelConfig::from_str_named(OK, "m.toml")
                .unwrap()
                .solver
                .contact_restart_slack,
            1e-3
        );
    }

    #[test]
    fn the_whole_nlps_repeats_need_iterations_while_one_is_on() {
        // any one of the three repeats on needs the cap
        let repeats = [
            "cold_live_scaled",
            "cold_live_mult_init",
            "cold_live_barrier_tol",
        ];
        for on in repeats {
            let others: Vec<String> = repeats
                .iter()
                .filter(|r| **r != on)
                .map(|r| format!("{r} = 0"))
                .collect();
            let e = with_solver(&format!("cold_live_again_iter = 0\n{}", others.join("\n")))
                .unwrap_err();
            assert_eq!(e.field, "solver.cold_live_again_iter", "{on}");
        }
        let off = "cold_live_again_iter = 0\ncold_live_scaled = 0\ncold_live_mult_init = 0\n\
                   cold_live_barrier_tol = 0";
        let c = with_solver(off).unwrap();
        assert_eq!(c.solver.cold_live_again_iter, 0);
        let c = ModelConfig::from_str_named(OK, "m.toml").unwrap();
        assert_eq!(c.solver.cold_live_again_iter, 500);
    }

    #[test]
    fn barrier_tol_factor_is_positive() {
        for bad in ["0", "-1", "nan"] {
            let e = with_solver(&format!("barrier_tol_factor = {bad}")).unwrap_err();
            assert_eq!(e.field, "solver.barrier_tol_factor", "{bad}");
        }
        let c = ModelConfig::from_str_named(OK, "m.toml").unwrap();
        assert_eq!(c.solver.barrier_tol_factor, 1e4);
    }

    #[test]
    fn parses_with_defaults() {
        let c = ModelConfig::from_str_named(OK, "m.toml").unwrap();
        assert_eq!(c.sizes.n_orca, 2);
        assert_eq!(c.robot, Robot::default());
    }

    #[test]
    fn unknown_key_is_rejected_with_line() {
        let bad = OK.replace("n_seg = 4", "n_seg = 4\nn_sgment = 3");
        let e = ModelConfig::from_str_named(&bad, "m.toml").unwrap_err();
        assert_eq!(e.field, "line 10");
        assert!(e.message.contains("n_sgment"), "{e}");
        assert!(!e.to_string().contains('\n'));
    }

    #[test]
    fn bad_values_name_the_field() {
        let cases = [
            ("horizon = 8", "horizon = 0", "sizes.horizon"),
            ("n_orca = 2", "n_orca = 0", "sizes.n_orca"),
            ("dt = 0.25", "dt = -0.25", "sizes.dt"),
        ];
        for (from, to, field) in cases {
            let e = ModelConfig::from_str_named(&OK.replace(from, to), "m.toml").unwrap_err();
            assert_eq!(e.field, field, "{e}");
            assert!(e.to_string().starts_with("m.toml: "));
        }
        let e = ModelConfig::from_str_named(&format!("{OK}\n[robot]\nradius = -1.0\n"), "m.toml")
            .unwrap_err();
        assert_eq!(e.field, "robot.radius");
    }

    #[test]
    fn cvmm_needs_no_orca_humans() {
        let c = OK.replace("\"sicnav\"", "\"cvmm\"");
        let e = ModelConfig::from_str_named(&c, "m.toml").unwrap_err();
        assert_eq!(e.field, "sizes.n_orca");
    }
}
