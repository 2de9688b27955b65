use sicnav_runtime::mpc::Mpc;
use sicnav_runtime::situations::{next_period, situation};
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let n: u64 = args[2].parse().unwrap();
    let mut mpc = Mpc::new(&args[1]).unwrap();
    if std::env::var_os("TRACE").is_some() {
        mpc.settings.trace = true;
        mpc.warm_settings.trace = true;
    }
    if std::env::var_os("NO_DEADLINE").is_some() {
        mpc.settings.deadline = None;
        mpc.settings.max_iter = 500;
        mpc.warm_settings.deadline = None;
        mpc.warm_settings.max_iter = 500;
    }
    if let Ok(t) = std::env::var("TOL_DUAL") {
        mpc.settings.tol_dual = t.parse().unwrap();
    }
    if let Ok(t) = std::env::var("MU_FINAL") {
        mpc.settings.mu_final = t.parse().unwrap();
        mpc.warm_settings.mu_final = t.parse().unwrap();
    }
    if let Ok(t) = std::env::var("TAU_FINAL") {
        let t: f64 = t.parse().unwrap();
        mpc.config_mut().solver.tau_final = t;
        for s in [&mut mpc.settings, &mut mpc.warm_settings] {
            if let Some((i, _)) = s.homotopy {
                s.homotopy = Some((i, t));
            }
        }
    }
    if let Ok(t) = std::env::var("WARM_FAR") {
        mpc.warm_settings.far_product = t.parse().unwrap();
    }
    if let Ok(t) = std::env::var("MU_WARM") {
        mpc.warm_settings.mu_init = t.parse().unwrap();
    }
    if let Ok(t) = std::env::var("PUSH_WARM") {
        mpc.warm_settings.bound_push = t.parse().unwrap();
    }
    if let Ok(t) = std::env::var("MU_INIT") {
        mpc.settings.mu_init = t.parse().unwrap();
    }
    if let Ok(v) = std::env::var("SLACK_L1") {
        mpc.config_mut().weights.slack_l1 = v.parse().unwrap();
    }
    if let Ok(v) = std::env::var("SLACK_L2") {
        mpc.config_mut().weights.slack_l2 = v.parse().unwrap();
    }
    if let Ok(v) = std::env::var("COLD_LIVE") {
        mpc.config_mut().solver.cold_live_iter = v.parse().unwrap();
    }
    if let Ok(v) = std::env::var("MULT_INIT") {
        mpc.config_mut().solver.cold_live_mult_init = v.parse().unwrap();
    }
    if let Ok(v) = std::env::var("EXTRA_SIDESTEP") {
        // more sidestep guesses (both sides), e.g. for the cold contact restart
        let w: f64 = v.parse().unwrap();
        let g = &mut mpc.config_mut().solver.contact_restart_guesses;
        for omega in [w, -w] {
            g.push(sicnav_core::config::Manoeuvre::Sidestep { omega, speed: 0.5 });
        }
    }
    if let Ok(v) = std::env::var("COLD_RESTART") {
        mpc.config_mut().solver.cold_contact_restart = v != "0";
    }
    if let Ok(v) = std::env::var("BARRIER_AGAIN") {
        mpc.config_mut().solver.cold_live_barrier_tol = v.parse().unwrap();
    }
    if let Ok(v) = std::env::var("AGAIN_ITER") {
        mpc.config_mut().solver.cold_live_again_iter = v.parse().unwrap();
    }
    if let Ok(v) = std::env::var("CASE_ROUNDS") {
        mpc.config_mut().solver.case_rounds = v.parse().unwrap();
    }
    if let Ok(v) = std::env::var("PIECE_ITER") {
        mpc.config_mut().solver.piece_max_iter = v.parse().unwrap();
    }
    if let Ok(v) = std::env::var("MU_CASE") {
        mpc.config_mut().solver.mu_init_case = v.parse().unwrap();
    }
    if let Ok(v) = std::env::var("CONTACT_SLACK") {
        mpc.config_mut().solver.contact_restart_slack = v.parse().unwrap();
    }
    if let Ok(v) = std::env::var("W_XI") {
        mpc.config_mut().orca.slack_weight = v.parse().unwrap();
    }
    let mut counts = std::collections::BTreeMap::new();
    let mut times = vec![];
    let mut its = vec![];
    let mut wall: Vec<f64> = vec![];
    let seed: u64 = std::env::var("SEED")
        .map(|s| s.parse().unwrap())
        .unwrap_or(1);
    for i in 0..n {
        if let Ok(o) = std::env::var("ONLY") {
            if o.parse::<u64>().unwrap() != i {
                continue;
            }
        }
        let mut obs = situation(seed, i);
        if std::env::var_os("NO_SEGS").is_some() {
            obs.segments.clear();
        }
        if let Ok(k) = std::env::var("MAX_HUMANS") {
            obs.humans.truncate(k.parse().unwrap());
        }
        mpc.reset();
        let cr_cold = mpc.contact_restarts;
        let mut r = mpc.solve(&obs, false);
        let mut cr0 = cr_cold;
        if std::env::var_os("WARM").is_some() {
            // the next control period, warm-started
            let next = next_period(&obs, r.robot_inputs[0], mpc.config().sizes.dt);
            let tw = std::time::Instant::now();
            cr0 = mpc.contact_restarts;
            r = mpc.solve(&next, true);
            wall.push(tw.elapsed().as_secs_f64() * 1e3);
        }
        if std::env::var_os("TOPY").is_some() {
            let names: Vec<String> = (0..mpc.iterate_mut().2.len())
                .map(|r| mpc.row_name(r))
                .collect();
            let y = mpc.iterate_mut().2.to_vec();
            let mut idx: Vec<usize> = (0..y.len()).collect();
            idx.sort_by(|a, b| y[*b].abs().partial_cmp(&y[*a].abs()).unwrap());
            for &r in idx.iter().take(8) {
                println!("  y[{r}] = {:.3e} {}", y[r], names[r]);
            }
        }
        if std::env::var_os("CLR_DETAIL").is_some() {
            let cfg = mpc.config().clone();
            for h in &r.humans {
                let w = sicnav_runtime::mpc::clearance_violation(
                    &r.robot_plan,
                    std::slice::from_ref(h),
                    &[],
                    obs.robot_radius,
                    &cfg,
                );
                println!("  human {} {:?}: {:.3e}", h.id, h.role, w);
            }
            for sg in &r.segments_used {
                let w = sicnav_runtime::mpc::clearance_violation(
                    &r.robot_plan,
                    &[],
                    std::slice::from_ref(sg),
                    obs.robot_radius,
                    &cfg,
                );
                println!("  segment {:?}: {:.3e}", sg, w);
            }
        }
        *counts.entry(format!("{:?}", r.status)).or_insert(0) += 1;
        times.push(r.info.time_total.as_secs_f64() * 1e3);
        its.push(r.info.iterations);
        if args.len() > 3 {
            println!(
                "{i}: {:?} it {} f {:.6e} reg {} t {:.2}ms (eval {:.2} factor {:.2}) prim {:.1e} llc {:.1e} restarts {:?} clr {:.2e} worst {}",
                r.status,
                r.info.iterations,
                r.info.objective,
                r.info.regularisations,
                r.info.time_total.as_secs_f64() * 1e3,
                r.info.time_eval.as_secs_f64() * 1e3,
                r.info.time_factor.as_secs_f64() * 1e3,
                r.info.primal,
                r.complementarity,
                (
                    mpc.contact_restarts.0 - cr0.0,
                    mpc.contact_restarts.1 - cr0.1
                ),
                r.clearance_violation,
                mpc.row_name(r.info.worst_row)
            );
        }
    }
    if !wall.is_empty() {
        let ipm: f64 = times.iter().sum();
        let all: f64 = wall.iter().sum();
        println!("whole cycles {all:.1} ms, in the IPM {ipm:.1} ms");
        println!("contact restarts (tried, kept): {:?}", mpc.contact_restarts);
    }
    times.sort_by(|a, b| a.partial_cmp(b).unwrap());
    its.sort();
    println!(
        "{:?} median {:.2} ms p90 {:.2} max {:.2}; iters median {} max {}",
        counts,
        times[times.len() / 2],
        times[times.len() * 9 / 10],
        times[times.len() - 1],
        its[its.len() / 2],
        its[its.len() - 1]
    );
}
