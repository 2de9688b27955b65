//! The MPC as a [`Planner`], with the fallback ladder of problem.md step 5:
//! use the solution when it converged (or stopped early at a point that is
//! feasible and keeps the clearances); otherwise retry once from a cold
//! start; otherwise (when a backup model is set, [`MpcPlanner::with_backup`])
//! use the non-interactive MPC's solution; otherwise run the previous plan
//! shifted by one step if it is still collision-free; otherwise brake at the
//! deceleration limit. The command is always finite.
//!
//! The solver deadline (`solver.deadline_s`) is the budget of the whole
//! cycle: the retry and the backup get only what is left of it, and are
//! skipped with less than [`MIN_STEP`] left.
use super::{clearance_violation, Mpc, MpcError, MpcResult, Role};
use crate::solver::Status;
use sicnav_core::nav::{Command, Observation, PlanOutput, PlanStatus, Planner};
use std::time::{Duration, Instant};

/// A solving step of the ladder (cold retry, backup MPC) is not started with
/// less than this left of the cycle's budget.
pub const MIN_STEP: Duration = Duration::from_millis(5);

/// Counters of the fallback ladder.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct LadderStats {
    /// Cycles.
    pub cycles: usize,
    /// Converged solves used.
    pub converged: usize,
    /// Early-stopped but acceptable solves used.
    pub accepted_unconverged: usize,
    /// Cold retries.
    pub retries: usize,
    /// Solving steps (retry, backup) skipped for lack of time.
    pub skipped: usize,
    /// Commands from the non-interactive MPC (when the bilevel solve failed).
    pub backup: usize,
    /// Shifted previous plans used.
    pub shifted: usize,
    /// Braking commands.
    pub braked: usize,
}

/// The inputs and states of the last accepted plan.
type LastPlan = (Vec<[f64; 2]>, Vec<[f64; 7]>);

/// The MPC planner (`sicnav` or `cvmm`, by model).
pub struct MpcPlanner {
    mpc: Mpc,
    backup: Option<Mpc>,
    name: String,
    last_inputs: Option<LastPlan>,
    shift: usize,
    /// Ladder statistics.
    pub stats: LadderStats,
    /// The last solver result.
    pub last: Option<MpcResult>,
}

impl MpcPlanner {
    /// Sets the solver deadline of the whole control cycle (`None`: no
    /// deadline, the iteration caps alone) of this planner and its backup.
    pub fn set_deadline(&mut self, deadline: Option<std::time::Duration>) {
        for m in std::iter::once(&mut self.mpc).chain(self.backup.as_mut()) {
            m.settings.deadline = deadline;
            m.warm_settings.deadline = deadline;
        }
    }

    /// A planner on the generated model `model` (`sicnav_h2_k8`, `cvmm_k8`, ...).
    pub fn new(model: &str) -> Result<MpcPlanner, MpcError> {
        let mpc = Mpc::new(model)?;
        let name = match mpc.config().formulation {
            sicnav_core::config::Formulation::Sicnav => "sicnav",
            sicnav_core::config::Formulation::Cvmm => "cvmm",
        }
        .to_string();
        Ok(MpcPlanner {
            mpc,
            backup: None,
            name,
            last_inputs: None,
            shift: 0,
            stats: LadderStats::default(),
            last: None,
        })
    }

    /// The same planner with a second, non-interactive MPC (`cvmm_k8`, say)
    /// on the ladder: when the bilevel solve fails even from a cold start,
    /// its solution is used before the shifted plan and braking.
    pub fn with_backup(mut self, model: &str) -> Result<MpcPlanner, MpcError> {
        self.backup = Some(Mpc::new(model)?);
        Ok(self)
    }

    /// The MPC.
    pub fn mpc(&mut self) -> &mut Mpc {
        &mut self.mpc
    }

    /// What is left of the cycle's budget (`None`: no deadline), or `Err`
    /// with less than [`MIN_STEP`] left.
    fn time_left(budget: Option<Duration>, t0: Instant) -> Result<Option<Duration>, ()> {
        match budget {
            None => Ok(None),
            Some(d) => {
                let rest = d.saturating_sub(t0.elapsed());
                if rest >= MIN_STEP {
                    Ok(Some(rest))
                } else {
                    Err(())
                }
            }
        }
    }

    /// A ladder step's solve: within what is left of the cycle's `budget`
    /// (from `t0`), or with the MPC's own settings when there is none.
    fn solve_step(
        mpc: &mut Mpc,
        obs: &Observation,
        warm: bool,
        t0: Instant,
        budget: Option<Duration>,
    ) -> MpcResult {
        match budget {
            Some(b) => mpc.solve_in_cycle(obs, warm, t0, b),
            None => mpc.solve(obs, warm),
        }
    }

    fn acceptable(r: &MpcResult) -> bool {
        match r.status {
            Status::Converged => true,
            Status::MaxIterations | Status::Deadline => {
                r.info.primal <= 1e-4 && r.clearance_violation <= 0.01
            }
            Status::NumericalFailure => false,
        }
    }

    fn brake(obs: &Observation, decel: f64, dt: f64) -> Command {
        let v = if obs.robot.v.is_finite() {
            obs.robot.v
        } else {
            0.0
        };
        let dv = decel * dt;
        let v = if v > 0.0 {
            (v - dv).max(0.0)
        } else {
            (v + dv).min(0.0)
        };
        Command { v, omega: 0.0 }
    }
}

fn output(cmd: Command, status: PlanStatus, t0: Instant, r: Option<&MpcResult>) -> PlanOutput {
    let cmd = Command {
        v: if cmd.v.is_finite() { cmd.v } else { 0.0 },
        omega: if cmd.omega.is_finite() {
            cmd.omega
        } else {
            0.0
        },
    };
    PlanOutput {
        command: cmd,
        status,
        solve_time_s: t0.elapsed().as_secs_f64(),
        iterations: r.map(|r| r.info.iterations).unwrap_or(0),
        robot_plan: r
            .map(|r| r.robot_plan.iter().map(|s| [s[0], s[1]]).collect())
            .unwrap_or_default(),
        human_predictions: r
            .map(|r| {
                r.humans
                    .iter()
                    .filter(|h| h.role != Role::Ignored)
                    .map(|h| (h.id, h.states.iter().map(|s| [s[0], s[1]]).collect()))
                    .collect()
            })
            .unwrap_or_default(),
    }
}

impl Planner for MpcPlanner {
    fn name(&self) -> &str {
        &self.name
    }

    fn reset(&mut self) {
        self.mpc.reset();
        if let Some(b) = self.backup.as_mut() {
            b.reset();
        }
        self.last_inputs = None;
        self.shift = 0;
        self.last = None;
    }

    fn plan(&mut self, obs: &Observation) -> PlanOutput {
        let t0 = Instant::now();
        let budget = self.mpc.settings.deadline;
        self.stats.cycles += 1;
        let mut r = self.mpc.solve(obs, true);
        if !Self::acceptable(&r) && r.warm {
            // the next cycle starts cold either way
            self.mpc.reset();
            match Self::time_left(budget, t0) {
                Ok(_) => {
                    self.stats.retries += 1;
                    r = Self::solve_step(&mut self.mpc, obs, false, t0, budget);
                }
                Err(()) => self.stats.skipped += 1,
            }
        }
        let cfg = self.mpc.config().clone();
        if Self::acceptable(&r) {
            if r.status == Status::Converged {
                self.stats.converged += 1;
            } else {
                self.stats.accepted_unconverged += 1;
            }
            let u = r.robot_inputs[0];
            self.last_inputs = Some((r.robot_inputs.clone(), r.robot_plan.clone()));
            self.shift = 0;
            let status = match r.status {
                Status::Converged => PlanStatus::Converged,
                Status::MaxIterations => PlanStatus::MaxIterations,
                _ => PlanStatus::Deadline,
            };
            let out = output(
                Command {
                    v: u[0],
                    omega: u[1],
                },
                status,
                t0,
                Some(&r),
            );
            self.last = Some(r);
            return out;
        }
        // the non-interactive MPC, if there is one
        let backup = match (self.backup.as_mut(), Self::time_left(budget, t0)) {
            (Some(b), Ok(_)) => Some(b),
            (Some(_), Err(())) => {
                self.stats.skipped += 1;
                None
            }
            (None, _) => None,
        };
        if let Some(b) = backup {
            let rb = Self::solve_step(b, obs, true, t0, budget);
            if Self::acceptable(&rb) {
                self.stats.backup += 1;
                let u = rb.robot_inputs[0];
                self.last_inputs = Some((rb.robot_inputs.clone(), rb.robot_plan.clone()));
                self.shift = 0;
                let out = output(
                    Command {
                        v: u[0],
                        omega: u[1],
                    },
                    PlanStatus::Fallback,
                    t0,
                    Some(&rb),
                );
                self.last = Some(r);
                return out;
            }
        }
        // the previous plan, shifted, if still collision-free against what we see now
        if let Some((inputs, plan)) = &self.last_inputs {
            let k = self.shift + 1;
            if k < inputs.len() {
                let shifted: Vec<[f64; 7]> = plan[k..].to_vec();
                let viol = clearance_violation(
                    &shifted,
                    &r.humans,
                    &r.segments_used,
                    obs.robot_radius,
                    &cfg,
                );
                if viol <= 0.0 {
                    self.shift = k;
                    self.stats.shifted += 1;
                    let u = inputs[k];
                    let out = output(
                        Command {
                            v: u[0],
                            omega: u[1],
                        },
                        PlanStatus::Fallback,
                        t0,
                        Some(&r),
                    );
                    self.last = Some(r);
                    return out;
                }
            }
        }
        self.stats.braked += 1;
        self.last_inputs = None;
        let cmd = Self::brake(obs, cfg.robot.decel_max, cfg.sizes.dt);
        let out = output(cmd, PlanStatus::Fallback, t0, Some(&r));
        self.last = Some(r);
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn set_deadline_reaches_the_planner_and_its_backup() {
        let mut p = MpcPlanner::new("sicnav_h2_k8")
            .unwrap()
            .with_backup("cvmm_k8")
            .unwrap();
        p.set_deadline(None);
        for m in [&p.mpc, p.backup.as_ref().unwrap()] {
            assert_eq!(
                (m.settings.deadline, m.warm_settings.deadline),
                (None, None)
            );
        }
        let d = Some(Duration::from_millis(50));
        p.set_deadline(d);
        for m in [&p.mpc, p.backup.as_ref().unwrap()] {
            assert_eq!((m.settings.deadline, m.warm_settings.deadline), (d, d));
        }
    }

    #[test]
    fn ladder_steps_get_what_is_left_of_the_cycle_budget() {
        let now = Instant::now();
        let budget = Some(Duration::from_millis(100));
        // just started: (almost) the whole budget
        let rest = MpcPlanner::time_left(budget, now).unwrap().unwrap();
        assert!(rest <= Duration::from_millis(100) && rest > Duration::from_millis(50));
        // 97 ms in: less than MIN_STEP left, the step is skipped
        if let Some(t0) = now.checked_sub(Duration::from_millis(97)) {
            assert!(MpcPlanner::time_left(budget, t0).is_err());
        }
        // no deadline: no limit
        assert_eq!(MpcPlanner::time_left(None, now), Ok(None));
    }

    #[test]
    fn a_zero_budget_skips_the_retry_and_still_commands() {
        let mut p = MpcPlanner::new("sicnav_h2_k8").expect("model");
        p.mpc().settings.deadline = Some(Duration::ZERO);
        p.mpc().warm_settings.deadline = Some(Duration::ZERO);
        let obs = crate::situations::situation(1, 3);
        for _ in 0..3 {
            let out = p.plan(&obs);
            assert!(out.command.v.is_finite() && out.command.omega.is_finite());
        }
        assert_eq!(p.stats.retries, 0, "{:?}", p.stats);
        assert!(
            p.stats.skipped >= 1,
            "the warm cycles failed and skipped their retry: {:?}",
            p.stats
        );
    }
}
