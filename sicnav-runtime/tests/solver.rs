//! Solver correctness on seeded situations: convergence, residuals, and the
//! lower level: every predicted ORCA velocity is the optimum of that human's
//! ORCA QP, recomputed independently (Clarabel) from the predicted states.
use sicnav_runtime::mpc::{Mpc, MpcResult, Role};
use sicnav_runtime::situations::situation;
use sicnav_runtime::solver::Status;
use sicnav_runtime::verify::lower_level_error;

fn no_deadline(m: &mut Mpc) {
    m.settings.deadline = None;
    m.warm_settings.deadline = None;
}

#[test]
fn cvmm_converges_on_every_situation() {
    let mut mpc = Mpc::new("cvmm_k8").unwrap();
    no_deadline(&mut mpc);
    for i in 0..100 {
        let obs = situation(7, i);
        mpc.reset();
        let r = mpc.solve(&obs, false);
        assert_eq!(r.status, Status::Converged, "situation {i}");
        assert!(
            r.info.primal <= 1e-6,
            "situation {i}: primal {}",
            r.info.primal
        );
        assert!(r
            .robot_inputs
            .iter()
            .all(|u| u[0].is_finite() && u[1].is_finite()));
    }
}

#[test]
fn sicnav_solutions_satisfy_the_lower_level_exactly() {
    // (model, solver.case_rounds, solver.cold_live_iter, least converged
    // share in %): the shipped cold solve (the whole NLP first, frozen
    // pieces where it fails), frozen pieces alone, and the NLP whose cases
    // and relaxed complementarity follow the iterate alone
    for (model, rounds, live, least) in [
        ("sicnav_h1_k8", 4, 200, 95),
        ("sicnav_h2_k8", 4, 200, 95),
        ("sicnav_h1_k8", 4, 0, 85),
        ("sicnav_h2_k8", 4, 0, 85),
        ("sicnav_h2_k8", 0, 0, 50),
    ] {
        let mut mpc = Mpc::new(model).unwrap();
        no_deadline(&mut mpc);
        mpc.config_mut().solver.case_rounds = rounds;
        mpc.config_mut().solver.cold_live_iter = live;
        let n = 30;
        let mut converged = 0;
        for i in 0..n {
            let obs = situation(11, i);
            mpc.reset();
            let r = mpc.solve(&obs, false);
            if r.status != Status::Converged {
                continue;
            }
            converged += 1;
            assert!(
                r.info.primal <= 1e-6,
                "{model} ({rounds}) {i}: primal {}",
                r.info.primal
            );
            assert!(
                r.complementarity <= 1e-6,
                "{model} {i}: complementarity {}",
                r.complementarity
            );
            let check = lower_level_error(&mpc, &obs, &r);
            assert!(check.pref_velocity_error < 1e-12, "{model} {i}: {check:?}");
            assert!(check.qps > 0, "{model} {i}: no ORCA human checked");
            let e = check.velocity_error;
            assert!(
                e <= 1e-4,
                "{model} {i}: predicted velocity differs from the ORCA optimum by {e}"
            );
        }
        eprintln!(
            "{model} (case_rounds {rounds}, cold_live_iter {live}): {converged}/{n} converged"
        );
        // a regression guard on the convergence rate (measured: see README)
        assert!(
            converged * 100 >= least * n,
            "{model} (case_rounds {rounds}): only {converged}/{n} converged"
        );
    }
}

#[test]
fn warm_start_shifts_and_converges() {
    let mut mpc = Mpc::new("cvmm_k8").unwrap();
    no_deadline(&mut mpc);
    let obs = situation(3, 0);
    let r0 = mpc.solve(&obs, false);
    assert_eq!(r0.status, Status::Converged);
    let r1 = mpc.solve(&obs, true);
    assert!(r1.warm);
    assert_eq!(r1.status, Status::Converged);
    assert!(
        (r1.info.objective - r0.info.objective).abs() <= 1e-6 * (1.0 + r0.info.objective.abs())
    );
}

/// A robot that has turned away from its goal (dodging) turns back towards
/// it instead of reversing there at `v_min` (`weights.heading_recovery`); with
/// the term switched off it reverses, which is what left robots in the
/// corridor reversing to their goals until the episode timed out.
#[test]
fn a_robot_facing_away_from_its_goal_turns_back() {
    use sicnav_core::nav::{Observation, RobotState};
    // 160 degrees away, and exactly away (a saddle of 1 - cos, broken by
    // turning the reference a little)
    for (model, theta) in [
        ("sicnav_h2_k8", -1.2),
        ("cvmm_k8", -1.2),
        ("sicnav_h2_k8", -std::f64::consts::FRAC_PI_2),
    ] {
        let obs = Observation {
            robot: RobotState {
                theta,
                ..Default::default()
            },
            robot_radius: 0.25,
            goal: [0.0, 4.0],
            ..Default::default()
        };
        let mut m = Mpc::new(model).unwrap();
        no_deadline(&mut m);
        let r = m.solve(&obs, false);
        assert_eq!(r.status, Status::Converged, "{model}");
        let turn: f64 = r.robot_inputs.iter().map(|u| u[1].abs()).sum::<f64>();
        let v_end = r.robot_plan[r.robot_plan.len() - 1][3];
        assert!(
            turn > 2.0 && v_end > -0.05,
            "{model}: turn {turn}, v_end {v_end}"
        );
        m.config_mut().weights.heading_recovery = 0.0;
        m.reset();
        let r = m.solve(&obs, false);
        let v_end = r.robot_plan[r.robot_plan.len() - 1][3];
        assert!(v_end < -0.1, "{model} without the term: v_end {v_end}");
    }
}

/// After `reset`, a solve is bit for bit the solve of a fresh MPC (an
/// episode does not depend on the episodes before it).
#[test]
fn a_reset_mpc_solves_like_a_fresh_one() {
    let mut fresh = Mpc::new("sicnav_h2_k8").unwrap();
    no_deadline(&mut fresh);
    // situation 26 used to leave an inertia correction behind that changed
    // the path of situation 9 (32 vs 54 iterations)
    let a = fresh.solve(&situation(1, 9), false);
    let mut used = Mpc::new("sicnav_h2_k8").unwrap();
    no_deadline(&mut used);
    let _ = used.solve(&situation(1, 26), false);
    used.reset();
    let b = used.solve(&situation(1, 9), false);
    assert_eq!(a.info.iterations, b.info.iterations);
    assert_eq!(a.robot_inputs, b.robot_inputs);
}

/// A robot pushed into a wall (its centre across the wall's line) keeps the
/// side it came from, instead of being held on the far side by the one-sided
/// wall rows (which left robots stuck outside the corridor), also under
/// observation noise of the robot and the wall; only past the wall's ends
/// can it change sides.
#[test]
fn a_robot_pushed_into_a_wall_keeps_its_side() {
    use sicnav_core::nav::{Observation, RobotState};
    let wall = [[0.875, -6.5], [0.875, 6.5]];
    let at = |x: f64| Observation {
        robot: RobotState {
            x,
            theta: std::f64::consts::FRAC_PI_2,
            ..Default::default()
        },
        robot_radius: 0.25,
        goal: [0.0, 4.0],
        segments: vec![wall],
        ..Default::default()
    };
    let side = |m: &Mpc| m.params()[m.layout().p_seg(0) + 5];
    let mut m = Mpc::new("sicnav_h2_k8").unwrap();
    no_deadline(&mut m);
    let _ = m.solve(&at(0.5), false);
    let inside = side(&m);
    assert!(inside != 0.0);
    let _ = m.solve(&at(0.9), true);
    assert_eq!(side(&m), inside, "kept while touching");
    // observed well across the line (0.2 m noise on the robot and on the
    // wall's ends): still the side it was on, walls are not crossed
    let _ = m.solve(&at(1.3), true);
    assert_eq!(side(&m), inside, "kept across the line");
    let noisy = |x: f64, w: [[f64; 2]; 2]| Observation {
        segments: vec![w],
        ..at(x)
    };
    let _ = m.solve(&noisy(1.2, [[1.2, -6.3], [0.7, 6.8]]), true);
    assert_eq!(side(&m), inside, "the same wall through endpoint noise");
    // the same wall with its ends swapped: the side flips with the orientation
    let _ = m.solve(&noisy(1.2, [wall[1], wall[0]]), true);
    assert_eq!(side(&m), -inside, "swapped ends");
    // one cycle without the wall does not lose its side
    let _ = m.solve(&noisy(1.2, [[-5.0, -9.0], [-4.0, -9.0]]), true);
    let _ = m.solve(&at(1.2), true);
    assert_eq!(side(&m), inside, "remembered over a missed observation");
    // past the wall's end the robot can have gone around it: the side it is on
    let _ = m.solve(&at(1.3), true);
    let mut past = at(1.3);
    past.robot.y = 7.0;
    let _ = m.solve(&past, true);
    assert_eq!(side(&m), -inside, "around the end");
    // a fresh MPC that first sees the robot across the line takes that side
    let mut f = Mpc::new("sicnav_h2_k8").unwrap();
    no_deadline(&mut f);
    let _ = f.solve(&at(0.9), false);
    assert_eq!(side(&f), -inside);
}

/// A re-solve from a solution converges in fewer iterations when the solver
/// also gets that solution's bound duals (`Ipm::warm_bound_duals`, what the
/// MPC's warm start passes, shifted by a step) than from `mu / distance`.
#[test]
fn bound_duals_shorten_a_warm_re_solve() {
    use sicnav_runtime::solver::{Ipm, Settings};
    let mut mpc = Mpc::new("cvmm_k8").unwrap();
    let obs = situation(1, 3);
    mpc.prepare(&obs, false);
    let nlp = mpc.nlp();
    let set = Settings {
        deadline: None,
        ..mpc.settings.clone()
    };
    let warm = Settings {
        mu_init: mpc.warm_settings.mu_init,
        bound_push: mpc.warm_settings.bound_push,
        ..set.clone()
    };
    let (p, x, y) = mpc.iterate_mut();
    let (p, mut x, mut y) = (p.to_vec(), x.to_vec(), y.to_vec());
    let mut ipm = Ipm::new(nlp).unwrap();
    let (s0, _) = ipm.solve(&p, &mut x, &mut y, &set);
    assert_eq!(s0, Status::Converged);
    let (zl, zu) = {
        let (a, b) = ipm.bound_duals();
        (a.to_vec(), b.to_vec())
    };
    assert!(zl.iter().chain(&zu).any(|&z| z > 1e-2), "no active bound");
    let (mut x1, mut y1) = (x.clone(), y.clone());
    let (s1, i1) = ipm.solve(&p, &mut x1, &mut y1, &warm);
    let (mut x2, mut y2) = (x.clone(), y.clone());
    ipm.warm_bound_duals(&zl, &zu);
    let (s2, i2) = ipm.solve(&p, &mut x2, &mut y2, &warm);
    assert_eq!((s1, s2), (Status::Converged, Status::Converged));
    assert!(
        i2.iterations < i1.iterations,
        "with bound duals {} iterations, without {}",
        i2.iterations,
        i1.iterations
    );
    // the given duals are used once: the next solve starts from mu / d again
    let (mut x3, mut y3) = (x.clone(), y.clone());
    let (_, i3) = ipm.solve(&p, &mut x3, &mut y3, &warm);
    assert_eq!(i3.iterations, i1.iterations);
}

/// The warm-started re-solve of bench situation `i` (seed 1) one control
/// period later, without a deadline (the bench's `--warm` instances).
fn warm_resolve(i: u64, cold_restart_gain: f64) -> MpcResult {
    use sicnav_runtime::situations::next_period;
    let mut mpc = Mpc::new("sicnav_h2_k8").unwrap();
    mpc.config_mut().solver.cold_restart_gain = cold_restart_gain;
    no_deadline(&mut mpc);
    mpc.settings.max_iter = 500;
    mpc.warm_settings.max_iter = 500;
    let obs = situation(1, i);
    let r = mpc.solve(&obs, false);
    let next = next_period(&obs, r.robot_inputs[0], mpc.config().sizes.dt);
    mpc.solve(&next, true)
}

/// Bench situations 9, 16 and 87 (seed 1): the warm start's clearance
/// slacks sit at zero with bound duals at the L1 weight, pushed off their
/// bound, complementarity products of about 1 at `mu_init_warm` = 1e-3
/// (up to 2e2 on the clearance rows), and at that barrier the warm piece
/// crept in short steps to its iteration cap (92 / 138 / 101 iterations in
/// all). `solver.warm_far_product` = 10 (off by default) starts such a
/// warm solve at `solver.mu_init` (25-35 iterations).
#[test]
fn a_warm_start_far_from_the_central_path_starts_at_the_cold_barrier() {
    use sicnav_runtime::situations::next_period;
    let resolve = |i: u64, far: f64| {
        let mut mpc = Mpc::new("sicnav_h2_k8").unwrap();
        no_deadline(&mut mpc);
        // the cold solutions these warm starts were traced from (5e10fd7)
        no_mult_init(&mut mpc);
        no_cold_restart(&mut mpc);
        mpc.config_mut().solver.cold_live_again_iter = 200;
        mpc.warm_settings.far_product = far;
        let obs = situation(1, i);
        let r = mpc.solve(&obs, false);
        let next = next_period(&obs, r.robot_inputs[0], mpc.config().sizes.dt);
        mpc.solve(&next, true)
    };
    let default = Mpc::new("sicnav_h2_k8").unwrap().warm_settings.far_product;
    assert_eq!(default, 0.0, "off by default (more contacts under noise)");
    for i in [9, 16, 87] {
        let (on, off) = (resolve(i, 10.0), resolve(i, default));
        assert_eq!(on.status, Status::Converged, "situation {i}");
        assert!(
            2 * on.info.iterations < off.info.iterations,
            "situation {i}: {} iterations from the cold barrier, {} from the warm one",
            on.info.iterations,
            off.info.iterations
        );
    }
}

/// Bench situation 128: at step 0 the robot line of human 1 sits on the
/// boundary of its cut-off-circle case to rounding. Frozen, that case's
/// region row (a function of the fixed initial states alone) held every
/// piece at a primal residual of 1.3e-8 (the initial rows) until the
/// iteration cap; such a line now stays live.
#[test]
fn a_step0_case_on_its_boundary_does_not_stall_the_solve() {
    let r = warm_resolve(128, 0.5);
    assert_eq!(r.status, Status::Converged, "{:?}", r.info);
}

/// Bench situation 8: the warm-started piece fails (iteration cap); every
/// later piece used to start again from the iterate it failed at and failed
/// the same way (five identical failures). The first failure of a warm
/// solve now also runs a piece from the cold guess, which converges and is
/// kept (the continued piece fails), whatever `solver.cold_restart_gain`.
#[test]
fn a_failed_warm_piece_restarts_from_the_cold_guess() {
    for gain in [0.0, 0.5] {
        let r = warm_resolve(8, gain);
        assert_eq!(r.status, Status::Converged, "gain {gain}: {:?}", r.info);
    }
}

/// Iterative refinement takes the static regularisation out of every Newton
/// step: a full step then meets the linear rows (the initial states) to
/// rounding. Refined against the regularised matrix, a step met them only up
/// to `1e-9 dy`, and this warm solve (bench situation 186, multiplier steps
/// ~400 on the initial-state rows) sat at a primal residual of 3.5e-7 for its
/// last 160 iterations.
#[test]
fn full_steps_meet_the_linear_rows_despite_the_regularisation() {
    let w = warm_resolve(186, 0.5);
    assert!(
        w.info.primal < 5e-8,
        "primal residual {:.2e} at row {} ({:?})",
        w.info.primal,
        w.info.worst_row,
        w.status
    );
}

/// `set_cold_guess` and `evaluate_guess`: the MPC's own prediction along a
/// given robot motion. The plan follows the inputs (clipped to the limits),
/// the modelled humans are their exact lower levels along it, and nothing
/// of it leaks into the next warm solve.
#[test]
fn a_given_motion_is_predicted_without_touching_the_warm_start() {
    let obs = situation(1, 9);
    let mut m = Mpc::new("sicnav_h2_k8").unwrap();
    no_deadline(&mut m);
    let first = m.solve(&obs, false);
    let next = m.solve(&obs, true);
    // the same two solves with an evaluation in between
    let mut e = Mpc::new("sicnav_h2_k8").unwrap();
    no_deadline(&mut e);
    let _ = e.solve(&obs, false);
    let turn = vec![[0.0, 0.5]; 8];
    e.set_cold_guess(Some(turn.clone()));
    let g = e.evaluate_guess(&obs);
    e.set_cold_guess(None);
    assert_eq!(e.solve(&obs, true).robot_inputs, next.robot_inputs);
    assert_eq!(g.info.iterations, 0);
    // the inputs clipped as the rollout clips them: towards (0, 0.5) within
    // the acceleration limits from the observed speed and rate
    let (r, dt) = (&e.config().robot, e.config().sizes.dt);
    let (mut v, mut o) = (obs.robot.v, obs.robot.omega);
    for u in &g.robot_inputs {
        v = 0.0f64
            .clamp(v - r.decel_max * dt, v + r.accel_max * dt)
            .clamp(r.v_min, r.v_max);
        o = 0.5f64
            .clamp(o - r.omega_dot_max * dt, o + r.omega_dot_max * dt)
            .clamp(-r.omega_max, r.omega_max);
        assert!(
            (u[0] - v).abs() < 1e-12 && (u[1] - o).abs() < 1e-12,
            "{u:?} vs {v}, {o}"
        );
    }
    assert!((g.robot_inputs[7][1] - 0.5).abs() < 1e-12);
    // a different motion, a different prediction of the ORCA humans
    assert_ne!(g.robot_plan, first.robot_plan);
    let orca: Vec<_> = g
        .humans
        .iter()
        .filter(|h| matches!(h.role, Role::Orca(_)))
        .collect();
    assert!(!orca.is_empty());
}

/// `set_intents`: a human told to walk to a goal is predicted walking
/// there at the given speed, instead of along its observed velocity.
#[test]
fn a_known_intent_replaces_the_estimate() {
    use sicnav_core::nav::{HumanObs, Observation, RobotState};
    let obs = Observation {
        robot: RobotState::default(),
        robot_radius: 0.25,
        goal: [6.0, 0.0],
        humans: vec![HumanObs {
            id: 7,
            position: [0.0, 4.0],
            velocity: [0.5, 0.0],
            radius: 0.3,
        }],
        ..Default::default()
    };
    let mut m = Mpc::new("sicnav_h1_k8").unwrap();
    no_deadline(&mut m);
    let end = |m: &mut Mpc| {
        let g = m.evaluate_guess(&obs);
        let h = g.humans.iter().find(|h| h.id == 7).unwrap();
        assert!(matches!(h.role, Role::Orca(_)));
        *h.states.last().unwrap()
    };
    let estimated = end(&mut m);
    // along its velocity at its speed: 0.5 m/s in x
    assert!((estimated[2] - 0.5).abs() < 1e-6 && estimated[3].abs() < 1e-6);
    m.set_intents(vec![(7, [0.0, 20.0], 1.2)]);
    let told = end(&mut m);
    assert!(
        told[2].abs() < 1e-6 && (told[3] - 1.2).abs() < 1e-6,
        "{told:?}"
    );
    // another id, or a non-finite intent, leaves the estimate
    m.set_intents(vec![(8, [0.0, 20.0], 1.2), (7, [f64::NAN, 0.0], 1.0)]);
    assert_eq!(end(&mut m), estimated);
}

/// Where the whole NLP of a cold solve does not converge, the pieces from
/// its best iterate as well as from its last (`solver.live_best_primal`)
/// never end at a higher objective, and end lower in some of the
/// situations where the whole NLP stalls (seed 11: 21, 56 and 97 of
/// `sicnav_h2_k8`, where its last iterate leads to a worse solution than
/// IPOPT's).
#[test]
fn a_stalled_whole_nlp_also_starts_the_pieces_from_its_best_iterate() {
    let solve = |best: f64, i: u64| {
        let mut mpc = Mpc::new("sicnav_h2_k8").unwrap();
        no_deadline(&mut mpc);
        mpc.config_mut().solver.live_best_primal = best;
        no_cold_restart(&mut mpc);
        mpc.solve(&situation(11, i), false)
    };
    let mut lower = 0;
    for i in [21, 56, 97] {
        let (on, off) = (solve(0.1, i), solve(0.0, i));
        assert_eq!(on.status, Status::Converged, "situation {i}");
        assert!(
            on.info.iterations > off.info.iterations,
            "situation {i}: the whole NLP converged, no second chain ({} vs {} iterations)",
            on.info.iterations,
            off.info.iterations
        );
        if off.status == Status::Converged {
            assert!(
                on.info.objective <= off.info.objective * (1.0 + 1e-9),
                "situation {i}: {} with the best iterate, {} without",
                on.info.objective,
                off.info.objective
            );
            lower += (on.info.objective < off.info.objective * (1.0 - 1e-4)) as usize;
        }
    }
    assert!(lower >= 2, "lower in {lower} of 3");
}

/// Cold solves without a deadline of `sicnav verify` situations (seed 11)
/// with IPOPT's objectives: the shipped settings with `common` applied
/// (and the cold contact restart off, which runs the whole cold path
/// again from other guesses) converge to an exact bilevel solution at or
/// below IPOPT's objective (1e-4 relative), and with `without` applied too
/// stay above it by 1e-3.
fn reaches_ipopt_only_with_the_default(
    cases: &[(&str, u64, f64)],
    common: impl Fn(&mut Mpc),
    without: impl Fn(&mut Mpc),
) {
    for &(model, i, ipopt) in cases {
        let obs = situation(11, i);
        let mut mpc = Mpc::new(model).unwrap();
        no_deadline(&mut mpc);
        no_cold_restart(&mut mpc);
        common(&mut mpc);
        let on = mpc.solve(&obs, false);
        let err = lower_level_error(&mpc, &obs, &on).velocity_error;
        assert_eq!(on.status, Status::Converged, "{model} {i}");
        assert!(err <= 1e-4, "{model} {i}: lower level off by {err:.2e} m/s");
        assert!(
            on.info.objective <= ipopt * (1.0 + 1e-4),
            "{model} {i}: {} shipped, IPOPT {ipopt}",
            on.info.objective
        );
        let mut mpc = Mpc::new(model).unwrap();
        no_deadline(&mut mpc);
        no_cold_restart(&mut mpc);
        common(&mut mpc);
        without(&mut mpc);
        let off = mpc.solve(&obs, false);
        assert!(
            off.info.objective > ipopt * (1.0 + 1e-3),
            "{model} {i}: {} without the setting, already at IPOPT's {ipopt}",
            off.info.objective
        );
    }
}

/// The cold path without the whole NLP from IPOPT's initial multipliers
/// (`solver.cold_live_mult_init`) and without the one with IPOPT's barrier
/// tolerance (`solver.cold_live_barrier_tol`), which reach some of the
/// solutions the scaled one does.
fn no_mult_init(m: &mut Mpc) {
    m.config_mut().solver.cold_live_mult_init = 0.0;
    no_barrier_again(m);
}

/// The cold path without its runs from other guesses
/// (`solver.cold_contact_restart`).
fn no_cold_restart(m: &mut Mpc) {
    m.config_mut().solver.cold_contact_restart = false;
}

/// The cold path without the whole NLP with IPOPT's barrier tolerance
/// (`solver.cold_live_barrier_tol`), which reaches some of the solutions
/// the other repeats do.
fn no_barrier_again(m: &mut Mpc) {
    m.config_mut().solver.cold_live_barrier_tol = 0.0;
}

/// The shipped solver settings of the SICNav models.
fn shipped_solver() -> sicnav_core::config::SolverSettings {
    Mpc::new("sicnav_h1_k8").unwrap().config().solver.clone()
}

/// `solver.cold_live_scaled`: the whole NLP solved again with IPOPT's
/// objective scaling (the whole NLP from IPOPT's multipliers off). `sicnav verify` situations (seed 11) where IPOPT's
/// objective had been lower than ours: `h1` 60 (2534.3 against IPOPT's
/// 2483.6; the whole NLP converges), `h3` 61 (579.2 against 490.5) and `h4`
/// 91 (49.9 against 0.42; the whole NLP stalls). The scaled solve reaches
/// IPOPT's objective there, an exact bilevel solution.
#[test]
fn the_scaled_whole_nlp_reaches_ipopts_solutions() {
    assert_eq!(shipped_solver().cold_live_scaled, 100.0);
    reaches_ipopt_only_with_the_default(
        &[
            ("sicnav_h1_k8", 60, 2483.568),
            ("sicnav_h3_k8", 61, 490.4900),
            ("sicnav_h4_k8", 91, 0.4202769),
        ],
        no_mult_init,
        |m| m.config_mut().solver.cold_live_scaled = 0.0,
    );
}

/// `solver.cold_live_again_iter`: the repeats of the whole NLP have an
/// iteration cap of their own (500). In `sicnav verify` situations (seed
/// 11) the scaled one's path to a solution at or below IPOPT's takes 207,
/// 411 and 300 iterations in `h1` 40, `h2` 73 and `h3` 74 (IPOPT 143.6625,
/// 1987.758, 60.10852; the one from IPOPT's multipliers off, it reaches
/// 1117.1 in `h2` 73 too), the one from IPOPT's multipliers 439 and 221 in
/// `h2` 75 and `h4` 36 (IPOPT 260.8166, 0.8680198; the scaled one off);
/// with the whole NLP's cap of 200 they stopped short and the pieces'
/// higher solutions were kept (144.35, 2490.7, 121.88, 302.75, 1.3888).
#[test]
fn the_whole_nlps_repeats_have_an_iteration_cap_of_their_own() {
    let cfg = shipped_solver();
    assert_eq!((cfg.cold_live_again_iter, cfg.cold_live_iter), (500, 200));
    let short = |m: &mut Mpc| m.config_mut().solver.cold_live_again_iter = 200;
    reaches_ipopt_only_with_the_default(
        &[
            ("sicnav_h1_k8", 40, 143.6625),
            ("sicnav_h2_k8", 73, 1987.758),
            ("sicnav_h3_k8", 74, 60.10852),
        ],
        no_mult_init,
        short,
    );
    reaches_ipopt_only_with_the_default(
        &[
            ("sicnav_h2_k8", 75, 260.8166),
            ("sicnav_h4_k8", 36, 0.8680198),
        ],
        |m| {
            m.config_mut().solver.cold_live_scaled = 0.0;
            no_barrier_again(m);
        },
        short,
    );
}

/// `solver.cold_live_mult_init`: after the scaled one, the whole NLP from
/// the cold guess with every multiplier started at 1, as IPOPT starts them.
/// `sicnav verify` situations (seed 11) where IPOPT's objective had been
/// lower than ours: `h1` 52 (6605.1 against IPOPT's 6297.1), `h2` 99
/// (119.692 against 119.558), `h3` 59 (10.05 against 0.1143) and `h4` 58
/// (763.0 against 637.0); from IPOPT's start ours reaches 6297.1, 119.558,
/// 0.1143 and 488.8.
#[test]
fn the_whole_nlp_from_ipopts_initial_multipliers_reaches_ipopts_solutions() {
    assert_eq!(shipped_solver().cold_live_mult_init, 1.0);
    reaches_ipopt_only_with_the_default(
        &[
            ("sicnav_h1_k8", 52, 6297.103),
            ("sicnav_h2_k8", 99, 119.5580),
            ("sicnav_h3_k8", 59, 0.1142625),
            ("sicnav_h4_k8", 58, 637.0308),
        ],
        no_barrier_again,
        no_mult_init,
    );
}

/// `solver.cold_live_barrier_tol`: after the other two repeats, the whole
/// NLP from the cold guess with IPOPT's barrier tolerance factor (10: each
/// barrier problem solved to 10 `mu` before `mu` falls). `sicnav verify`
/// situation `h1` 75 (seed 11), where IPOPT's objective had been lower than
/// ours (1649.12 against 1624.868), and `h2` 60, where every other start
/// ended at the iteration cap (IPOPT at its CPU cap): with it ours reaches
/// IPOPT's objective in the one and converges in the other.
#[test]
fn the_whole_nlp_with_ipopts_barrier_tolerance_reaches_ipopts_solutions() {
    assert_eq!(shipped_solver().cold_live_barrier_tol, 10.0);
    reaches_ipopt_only_with_the_default(
        &[("sicnav_h1_k8", 75, 1624.868)],
        |_| {},
        no_barrier_again,
    );
    let obs = situation(11, 60);
    let solve = |off: bool| {
        let mut mpc = Mpc::new("sicnav_h2_k8").unwrap();
        no_deadline(&mut mpc);
        no_cold_restart(&mut mpc);
        if off {
            no_barrier_again(&mut mpc);
        }
        let r = mpc.solve(&obs, false);
        let err = lower_level_error(&mpc, &obs, &r).velocity_error;
        (r.status, err)
    };
    let (on, err) = solve(false);
    assert_eq!(on, Status::Converged, "h2 60 with it");
    assert!(err <= 1e-4, "h2 60: lower level off by {err:.2e} m/s");
    assert_ne!(
        solve(true).0,
        Status::Converged,
        "h2 60 converges without it"
    );
}

/// `Ipm::best_iterate` is the lowest-objective iterate within
/// `Settings::keep_best` of feasibility, and there is none when it is 0.
#[test]
fn the_ipm_remembers_its_best_nearly_feasible_iterate() {
    use sicnav_runtime::solver::{Ipm, Settings};
    let mut mpc = Mpc::new("sicnav_h1_k8").unwrap();
    mpc.prepare(&situation(11, 3), false);
    let nlp = mpc.nlp();
    let (p, x, y) = mpc.iterate_mut();
    let (p, x0, y0) = (p.to_vec(), x.to_vec(), y.to_vec());
    let mut ipm = Ipm::new(nlp).unwrap();
    let capped = |keep_best| Settings {
        deadline: None,
        max_iter: 12,
        keep_best,
        ..Settings::default()
    };
    let (mut x, mut y) = (x0.clone(), y0.clone());
    ipm.solve(&p, &mut x, &mut y, &capped(0.0));
    assert!(ipm.best_iterate().is_none());
    let (mut x, mut y) = (x0.clone(), y0.clone());
    let (_, info) = ipm.solve(&p, &mut x, &mut y, &capped(1e3));
    let (xb, fb) = {
        let (xb, fb) = ipm.best_iterate().expect("every iterate within 1e3");
        (xb.to_vec(), fb)
    };
    // its objective is the objective at it, and no higher than the last one's
    let mut g = vec![0.0; nlp.n_g];
    let f = ipm.evaluator().eval_fg(&xb, &p, &mut g);
    assert!((f - fb).abs() <= 1e-12 * f.abs().max(1.0), "{f} vs {fb}");
    assert!(
        fb <= info.objective,
        "{fb} above the last iterate's {}",
        info.objective
    );
}

/// `solver.cold_contact_restart`: a cold solve whose plan still runs into
/// a human solves the whole cold path again from the sidestep guesses.
/// `sicnav verify` situations `h1` 71 and 83 (seed 11): from straight
/// ahead every variant of the whole NLP ends at a touching solution above
/// IPOPT's objective (350.62 against 335.54; 2660.6 against 411.75, where
/// IPOPT's plan keeps the clearance and ours ran 0.2 m into it); from a
/// sidestep ours reaches IPOPT's solutions. A cold solve that plans clear
/// of the humans (situation 0) does not restart.
#[test]
fn a_touching_cold_solve_runs_again_from_the_sidesteps() {
    assert!(shipped_solver().cold_contact_restart);
    let solve = |i: u64, on: bool| {
        let obs = situation(11, i);
        let mut mpc = Mpc::new("sicnav_h1_k8").unwrap();
        no_deadline(&mut mpc);
        mpc.config_mut().solver.cold_contact_restart = on;
        let r = mpc.solve(&obs, false);
        let err = lower_level_error(&mpc, &obs, &r).velocity_error;
        (r, err, mpc.contact_restarts)
    };
    for (i, ipopt) in [(71, 335.5420), (83, 411.7498)] {
        let (on, err, tried) = solve(i, true);
        assert_eq!(on.status, Status::Converged, "situation {i}");
        assert!(
            err <= 1e-4,
            "situation {i}: lower level off by {err:.2e} m/s"
        );
        assert!(tried.0 >= 1 && tried.1 >= 1, "situation {i}: {tried:?}");
        assert!(
            on.info.objective <= ipopt * (1.0 + 1e-4),
            "situation {i}: {} with it, IPOPT {ipopt}",
            on.info.objective
        );
        let (off, _, _) = solve(i, false);
        assert!(
            off.info.objective > ipopt * (1.0 + 1e-3),
            "situation {i}: {} without it, already at IPOPT's {ipopt}",
            off.info.objective
        );
        if i == 83 {
            assert!(
                on.clearance_violation <= 1e-6 && off.clearance_violation > 0.1,
                "situation 83: clearance violated by {} with it, {} without",
                on.clearance_violation,
                off.clearance_violation
            );
        }
    }
    let (clear, _, tried) = solve(0, true);
    assert_eq!(clear.status, Status::Converged);
    assert_eq!(tried, (0, 0), "a clear cold plan restarted");
}
