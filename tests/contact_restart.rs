//! `solver.contact_restart_slack`: a converged warm-started solve whose plan
//! runs into a human also tries the guesses of
//! `solver.contact_restart_guesses` (straight ahead, a sidestep to each
//! side), and keeps one where it costs less than `solver.cold_restart_gain`
//! times the best plan so far.
//!
//! Two planners see the same corridor observations in lockstep, one with the
//! restart (the default) and one without. Until the restart first keeps a
//! cold solution the two must agree bit for bit (a restart that is tried and
//! not kept restores the warm iterate exactly); at that cycle the planner
//! without it must have planned a clearance slack above the threshold, and
//! the kept plan's objective must be below the gain times the warm one's.
use sicnav_core::config::Manoeuvre;
use sicnav_core::nav::{Observation, PlanOutput, Planner};
use sicnav_runtime::mpc::{Mpc, MpcPlanner, MpcResult};
use sicnav_runtime::situations::{next_period, situation};
use sicnav_sim::scenario::ScenarioKind;
use sicnav_sim::world::{run_episode, WorldConfig};

struct Lockstep {
    with: MpcPlanner,
    without: MpcPlanner,
    /// Cycles compared, cold pieces tried before the first kept one.
    compared: usize,
    tried_not_kept: usize,
    /// `(objective with, objective without, slack without)` at the first
    /// kept restart.
    first_kept: Option<(f64, f64, f64)>,
}

fn planner(restart: bool) -> MpcPlanner {
    let mut p = MpcPlanner::new("sicnav_h2_k8").unwrap();
    // no deadlines: both planners then take the same path whatever the
    // machine's speed
    p.set_deadline(None);
    if !restart {
        p.mpc().config_mut().solver.contact_restart_slack = 0.0;
    }
    p
}

impl Planner for Lockstep {
    fn name(&self) -> &str {
        "lockstep"
    }
    fn reset(&mut self) {
        self.with.reset();
        self.without.reset();
    }
    fn plan(&mut self, obs: &Observation) -> PlanOutput {
        let before = self.with.mpc().contact_restarts;
        let a = self.with.plan(obs);
        if self.first_kept.is_some() {
            return a;
        }
        let b = self.without.plan(obs);
        let after = self.with.mpc().contact_restarts;
        assert_eq!(self.without.mpc().contact_restarts, (0, 0), "restart off");
        if after.1 > before.1 {
            let (ra, rb) = (self.with.last.as_ref(), self.without.last.as_ref());
            let (ra, rb) = (ra.unwrap(), rb.unwrap());
            self.first_kept = Some((ra.info.objective, rb.info.objective, rb.soft_violation));
            return a;
        }
        self.tried_not_kept += after.0 - before.0;
        self.compared += 1;
        assert_eq!(
            (a.command.v.to_bits(), a.command.omega.to_bits()),
            (b.command.v.to_bits(), b.command.omega.to_bits()),
            "t {}: the planners differ before any restart was kept",
            obs.time
        );
        assert_eq!(a.robot_plan, b.robot_plan, "t {}", obs.time);
        a
    }
}

#[test]
fn a_kept_restart_is_cheaper_by_the_gain_and_a_discarded_one_changes_nothing() {
    let defaults = sicnav_core::config::SolverSettings::default();
    let (threshold, gain) = (defaults.contact_restart_slack, defaults.cold_restart_gain);
    let cfg = WorldConfig::default();
    let (mut kept, mut not_kept) = (0, 0);
    for i in 0..40 {
        let mut l = Lockstep {
            with: planner(true),
            without: planner(false),
            compared: 0,
            tried_not_kept: 0,
            first_kept: None,
        };
        let sc = ScenarioKind::Corridor.generate(0, i);
        let _ = run_episode(&sc, &mut l, &cfg, 0.0, i as u64, false);
        assert!(l.compared > 0, "scenario {i}: no cycle compared");
        not_kept += l.tried_not_kept;
        if let Some((f_with, f_without, slack)) = l.first_kept {
            kept += 1;
            assert!(
                f_with < gain * f_without,
                "scenario {i}: kept objective {f_with} vs warm {f_without} (gain {gain})"
            );
            assert!(
                slack > threshold,
                "scenario {i}: the warm plan's largest slack {slack} is below the threshold {threshold}"
            );
        }
        if kept > 0 && not_kept > 0 {
            break;
        }
    }
    assert!(kept > 0, "no restart kept in 40 corridor scenarios");
    // restarts tried and not kept happened (and left the planners equal)
    assert!(not_kept > 0, "no restart was tried and discarded");
}

/// The bench's MPC on `sicnav_h2_k8` without deadlines (the same path
/// whatever the machine's speed), its solver settings changed by `set`.
/// Its cold solves are frozen pieces alone (`cold_live_iter` 0): they set
/// up the warm solves whose restarts these tests count, and the situations
/// were chosen with those (after the whole NLP's cold solutions the warm
/// solves of the first 40 situations try 2 sidesteps and keep none, against
/// 6 and 1).
fn bench_mpc(set: impl FnOnce(&mut sicnav_core::config::SolverSettings)) -> Mpc {
    let mut mpc = Mpc::new("sicnav_h2_k8").unwrap();
    mpc.config_mut().solver.cold_live_iter = 0;
    set(&mut mpc.config_mut().solver);
    mpc.settings.deadline = None;
    mpc.warm_settings.deadline = None;
    mpc
}

/// The bench's situation `i` solved cold, then its next period warm: the
/// next period's observation and the warm result.
fn cold_then_warm(mpc: &mut Mpc, i: u64) -> (Observation, MpcResult) {
    let dt = mpc.config().sizes.dt;
    mpc.reset();
    let obs = situation(1, i);
    let r = mpc.solve(&obs, false);
    let next = next_period(&obs, r.robot_inputs[0], dt);
    let r1 = mpc.solve(&next, true);
    assert!(r1.warm, "situation {i}: the second solve is warm");
    (next, r1)
}

/// The straight guess does not run in the warm solve right after a
/// solution from the cold guess (from nearly the same state it finds nearly
/// the same solution): the bench's warm solves, each the next period after
/// a cold one, plan human slacks in about half of the situations and try
/// none; the solve after that may.
#[test]
fn no_straight_restart_right_after_a_cold_solve() {
    let mut mpc = bench_mpc(|s| s.contact_restart_guesses = vec![Manoeuvre::Straight]);
    let dt = mpc.config().sizes.dt;
    let threshold = mpc.config().solver.contact_restart_slack;
    let (mut slack_after_cold, mut tried_later) = (0, 0);
    for i in 0..40 {
        let before = mpc.contact_restarts.0;
        let (next, r1) = cold_then_warm(&mut mpc, i);
        assert_eq!(
            mpc.contact_restarts.0, before,
            "situation {i}: restart right after a cold solve"
        );
        if r1.soft_violation > threshold {
            slack_after_cold += 1;
        }
        let next2 = next_period(&next, r1.robot_inputs[0], dt);
        let _ = mpc.solve(&next2, true);
        tried_later += mpc.contact_restarts.0 - before;
    }
    assert!(
        slack_after_cold > 5,
        "only {slack_after_cold} warm plans with a slack"
    );
    assert!(tried_later > 0, "no restart in the solves after");
}

/// The sidesteps are not skipped after a cold solve (they are other ways
/// past the humans than the cold guess's): over the bench's warm solves
/// right after a cold one, the default guesses try at most the two
/// sidesteps each, and keep some.
#[test]
fn sidesteps_run_after_a_cold_solve_and_are_kept() {
    let mut mpc = bench_mpc(|_| {});
    for i in 0..40 {
        let before = mpc.contact_restarts;
        let (_, r1) = cold_then_warm(&mut mpc, i);
        let after = mpc.contact_restarts;
        // at most the two sidesteps, never the straight guess
        assert!(
            after.0 - before.0 <= 2,
            "situation {i}: {before:?} -> {after:?}"
        );
        if after.1 > before.1 {
            assert!(r1.soft_violation.is_finite());
        }
    }
    let (tried, kept) = mpc.contact_restarts;
    assert!(tried > 0, "no sidestep tried");
    assert!(kept > 0, "no sidestep kept in {tried} tries");
}

/// By default a plan that touches a human from its first step does not
/// restart; with `solver.contact_restart_touching` it does. Over the bench's
/// warm solves right after a cold one (dense situations, many plans
/// touching from the first step) the option tries more guesses.
#[test]
fn restarts_where_the_first_step_touches_only_with_the_option() {
    let tried = |touching: bool| {
        let mut mpc = bench_mpc(|s| s.contact_restart_touching = touching);
        for i in 0..20 {
            cold_then_warm(&mut mpc, i);
        }
        mpc.contact_restarts.0
    };
    let (default, touching) = (tried(false), tried(true));
    assert!(
        touching > default,
        "guesses tried: {touching} with the option, {default} without"
    );
}
