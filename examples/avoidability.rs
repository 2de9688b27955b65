//! Were the corridor's (or another scenario family's) robot-human contacts
//! avoidable at all?
//!
//! Runs the corridor scenarios (seed 0, noise 0, no solver deadline) with an
//! MPC model, replays each episode's applied commands in the simulator
//! (checking that the replay meets the same contacts), and for every contact
//! onset searches, from the world state `L` control periods before the period
//! the contact begins in, for robot commands that keep the robot clear of
//! every human and wall until `after` periods past the onset, with perfect
//! foresight of the simulated crowd (`sicnav_sim::oracle`). Prints, for each
//! look-back, how many contacts such a motion exists for, and lists the
//! contacts none was found for at the longest look-back.
//!
//! `cargo run --release --example avoidability -- [model] [scenarios] [look-backs] [after] [margin]`
//! (defaults `sicnav_h2_k8 200 0,2,4,8 16 0`: 0, 0.5, 1 and 2 s before, 4 s
//! past, clearance >= 0 m). `SCENARIO=circle|doorway` runs that scenario
//! family instead of the corridor.
use sicnav_core::nav::Planner;
use sicnav_core::real::v2;
use sicnav_sim::oracle::{replay, search, SearchConfig};
use sicnav_sim::scenario::ScenarioKind;
use sicnav_sim::world::{human_clearance, run_episode, WorldConfig};

/// One contact onset and what the searches found.
struct Onset {
    scenario: usize,
    /// The period the contact begins in.
    period: usize,
    human: usize,
    /// Robot speed at the period's start (m/s).
    robot_speed: f64,
    /// Human speed at the period's start (m/s).
    human_speed: f64,
    /// Best smallest clearance per look-back (m).
    best: Vec<f64>,
    /// What the MPC makes of the motion found from the diagnosis look-back.
    diag: Option<Diag>,
}

/// The MPC's view, at the diagnosis look-back, of a contact-free motion the
/// search found there: its prediction along that motion's first `K` steps,
/// and its solutions from that motion and from straight ahead (cold).
struct Diag {
    /// Smallest predicted robot-human clearance along the motion (m; radii
    /// only, without the MPC's margin).
    predicted: f64,
    /// The solve from the motion: converged, clearance slack used (m^2), objective.
    from_motion: (bool, f64, f64),
    /// The solve from straight ahead.
    from_straight: (bool, f64, f64),
    /// The role of the human closest in the prediction.
    closest_role: &'static str,
    /// Per modelled human: role, largest distance (m) between its predicted
    /// and its true positions along the motion, steps `1..=K`.
    errors: Vec<(&'static str, f64)>,
}

/// Smallest robot-human clearance (m, radii only) of a result's plan
/// against its own predicted humans, steps `1..=K`, and that human's role.
fn predicted_clearance(
    r: &sicnav_runtime::mpc::MpcResult,
    robot_radius: f64,
    cfg: &sicnav_core::config::ModelConfig,
) -> (f64, &'static str) {
    let mut c = (f64::INFINITY, "-");
    for (t, s) in r.robot_plan.iter().enumerate().skip(1) {
        for h in &r.humans {
            if let Some(hs) = h.states.get(t) {
                let d = human_clearance(
                    [s[0], s[1]],
                    robot_radius,
                    [hs[0], hs[1]],
                    h.body_radius(cfg),
                );
                if d < c.0 {
                    c = (d, h.role.as_str());
                }
            }
        }
    }
    c
}

/// An MPC of `model` without a deadline, told `intents`.
fn fresh_mpc(model: &str, intents: &[(u64, [f64; 2], f64)]) -> sicnav_runtime::mpc::Mpc {
    let mut m = sicnav_runtime::mpc::Mpc::new(model).expect("model");
    m.settings.deadline = None;
    m.warm_settings.deadline = None;
    m.set_intents(intents.to_vec());
    m
}

/// The MPC planner told the true intents of the scenario's humans
/// (`TRUE_INTENT=1`): their goals and preferred speeds.
struct Told {
    inner: sicnav_runtime::mpc::MpcPlanner,
    intents: Vec<(u64, [f64; 2], f64)>,
}

impl Planner for Told {
    fn name(&self) -> &str {
        self.inner.name()
    }
    fn reset(&mut self) {
        self.inner.reset();
    }
    fn plan(&mut self, obs: &sicnav_core::nav::Observation) -> sicnav_core::nav::PlanOutput {
        self.inner.mpc().set_intents(self.intents.clone());
        self.inner.plan(obs)
    }
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let model = args
        .get(1)
        .map_or("sicnav_h2_k8", String::as_str)
        .to_string();
    let n: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(200);
    let lookbacks: Vec<usize> = args
        .get(3)
        .map_or("0,2,4,8", String::as_str)
        .split(',')
        .filter_map(|s| s.parse().ok())
        .collect();
    let after: usize = args.get(4).and_then(|s| s.parse().ok()).unwrap_or(16);
    let margin: f64 = args.get(5).and_then(|s| s.parse().ok()).unwrap_or(0.0);
    // the look-back whose motions the MPC is asked about
    let diag_at: usize = std::env::var("DIAG")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(4);
    let kind = match std::env::var("SCENARIO") {
        Ok(name) => ScenarioKind::parse(&name).unwrap_or_else(|| {
            eprintln!("SCENARIO: unknown scenario family `{name}` (corridor, circle, doorway)");
            std::process::exit(2)
        }),
        Err(_) => ScenarioKind::Corridor,
    };
    let cfg = WorldConfig::default();
    let t0 = std::time::Instant::now();
    let workers = std::thread::available_parallelism().map_or(1, |n| n.get());
    let results: Vec<(usize, usize, Vec<Onset>)> = std::thread::scope(|s| {
        let handles: Vec<_> = (0..workers)
            .map(|w| {
                let (model, lookbacks, cfg) = (&model, &lookbacks, &cfg);
                s.spawn(move || {
                    let mut planner = Told {
                        inner: sicnav_runtime::mpc::MpcPlanner::new(model).expect("model"),
                        intents: vec![],
                    };
                    planner.inner.set_deadline(None);
                    let told = std::env::var("TRUE_INTENT").is_ok_and(|v| v == "1");
                    let mut out = vec![];
                    for i in (w..n).step_by(workers) {
                        let sc = kind.generate(0, i);
                        if told {
                            planner.intents = sc
                                .humans
                                .iter()
                                .enumerate()
                                .map(|(j, h)| (j as u64, h.goal, h.pref_speed))
                                .collect();
                        }
                        let (m, tr) = run_episode(&sc, &mut planner, cfg, 0.0, i as u64, true);
                        let tr = tr.expect("trace");
                        let rp = replay(&sc, cfg, &tr.commands);
                        let (worlds, onsets) = (&rp.worlds, &rp.onsets);
                        let mut found = vec![];
                        for &(k, h) in onsets {
                            let search_from = |l: usize| {
                                let k0 = k.saturating_sub(l);
                                let sc_cfg = SearchConfig {
                                    periods: k - k0 + after,
                                    seed: (i * 1000 + k) as u64,
                                    margin,
                                    ..SearchConfig::default()
                                };
                                search(&worlds[k0], cfg, &sc.walls, &sc_cfg)
                            };
                            let founds: Vec<_> = lookbacks.iter().map(|&l| search_from(l)).collect();
                            let best = founds.iter().map(|f| f.min_clearance).collect();
                            let diag = (k >= diag_at).then(|| {
                                let k0 = k - diag_at;
                                // the same search as the look-back's, where there is one
                                let f = match lookbacks.iter().position(|&l| l == diag_at) {
                                    Some(j) => founds[j].clone(),
                                    None => search_from(diag_at),
                                };
                                (f.min_clearance >= margin).then(|| {
                                    let obs = worlds[k0].observe(k0 as f64 * cfg.control_dt, sc.robot_goal);
                                    let inputs: Vec<[f64; 2]> = f.commands.iter().map(|c| [c.v, c.omega]).collect();
                                    let mut m = fresh_mpc(model, &planner.intents);
                                    m.set_cold_guess(Some(inputs));
                                    let guess = m.evaluate_guess(&obs);
                                    let (predicted, closest_role) = predicted_clearance(&guess, obs.robot_radius, m.config());
                                    // the truth along the motion, period ends 1..=K
                                    let mut w = worlds[k0].clone();
                                    let truth: Vec<Vec<[f64; 2]>> = f
                                        .commands
                                        .iter()
                                        .take(guess.robot_inputs.len())
                                        .map(|c| {
                                            w.step(*c);
                                            w.human_agents().iter().map(|a| a.position).collect()
                                        })
                                        .collect();
                                    let errors = guess
                                        .humans
                                        .iter()
                                        .filter(|h| !h.states.is_empty())
                                        .map(|h| {
                                            let e = truth
                                                .iter()
                                                .enumerate()
                                                .map(|(t, hs)| {
                                                    let p = h.states[t + 1];
                                                    v2::norm_sq(v2::sub([p[0], p[1]], hs[h.id as usize])).sqrt()
                                                })
                                                .fold(0.0f64, f64::max);
                                            (h.role.as_str(), e)
                                        })
                                        .collect();
                                    let summary = |r: &sicnav_runtime::mpc::MpcResult| {
                                        (r.status == sicnav_runtime::solver::ipm::Status::Converged, r.soft_violation, r.info.objective)
                                    };
                                    let from_motion = summary(&m.solve(&obs, false));
                                    let from_straight = summary(&fresh_mpc(model, &planner.intents).solve(&obs, false));
                                    Diag { predicted, from_motion, from_straight, closest_role, errors }
                                })
                            }).flatten();
                            let wk = &worlds[k];
                            let a = &wk.human_agents()[h];
                            found.push(Onset {
                                scenario: i,
                                period: k,
                                human: h,
                                robot_speed: wk.state.v,
                                human_speed: v2::norm_sq(a.velocity).sqrt(),
                                best,
                                diag,
                            });
                        }
                        out.push((m.human_collisions as usize, onsets.len(), found));
                    }
                    out
                })
            })
            .collect();
        handles
            .into_iter()
            .flat_map(|h| h.join().expect("worker"))
            .collect()
    });
    let counted: usize = results.iter().map(|r| r.0).sum();
    let replayed: usize = results.iter().map(|r| r.1).sum();
    let mut onsets: Vec<Onset> = results.into_iter().flat_map(|r| r.2).collect();
    onsets.sort_by_key(|o| (o.scenario, o.period, o.human));
    println!(
        "{model}: {n} {} scenarios, noise 0, no deadline: {counted} robot-human contacts counted, {replayed} in the replay ({:.0} s)",
        kind.name(),
        t0.elapsed().as_secs_f64()
    );
    for (j, l) in lookbacks.iter().enumerate() {
        let ok = onsets.iter().filter(|o| o.best[j] >= margin).count();
        println!(
            "searched from {l} periods ({:.2} s) before the onset's period to {after} after: a motion keeping {margin} m found for {ok} of {} contacts",
            *l as f64 * cfg.control_dt,
            onsets.len()
        );
    }
    let diags: Vec<(&Onset, &Diag)> = onsets
        .iter()
        .filter_map(|o| o.diag.as_ref().map(|d| (o, d)))
        .collect();
    println!(
        "the MPC at {diag_at} periods before the onset, for the {} contacts with a motion found there:",
        diags.len()
    );
    let slack = 1e-3;
    let predicted_touch = diags.iter().filter(|(_, d)| d.predicted < 0.0).count();
    let predicted_margin = diags
        .iter()
        .filter(|(_, d)| d.predicted >= 0.0 && d.predicted < 0.02)
        .count();
    println!("  its prediction along the motion touches a human: {predicted_touch}; within the 0.02 m margin: {predicted_margin}");
    let mut by_role: std::collections::BTreeMap<&str, usize> = Default::default();
    for (_, d) in diags.iter().filter(|(_, d)| d.predicted < 0.0) {
        *by_role.entry(d.closest_role).or_default() += 1;
    }
    println!("  the human touched in the prediction, by role: {by_role:?}");
    for role in ["orca", "cv"] {
        let mut e: Vec<f64> = diags
            .iter()
            .flat_map(|(_, d)| d.errors.iter().filter(|x| x.0 == role).map(|x| x.1))
            .collect();
        e.sort_by(f64::total_cmp);
        if !e.is_empty() {
            println!(
                "  largest prediction error along the motion, {role} humans: median {:.3} m, p90 {:.3} m, max {:.3} m ({} humans)",
                e[e.len() / 2],
                e[(e.len() - 1) * 9 / 10],
                e[e.len() - 1],
                e.len()
            );
        }
    }
    let clear = |x: &(bool, f64, f64)| x.0 && x.1 <= slack;
    let motion_clear = diags.iter().filter(|(_, d)| clear(&d.from_motion)).count();
    let straight_clear = diags
        .iter()
        .filter(|(_, d)| clear(&d.from_straight))
        .count();
    // clear from the motion but not from straight ahead, both converged
    let only_motion: Vec<&Diag> = diags
        .iter()
        .map(|(_, d)| *d)
        .filter(|d| clear(&d.from_motion) && !clear(&d.from_straight) && d.from_straight.0)
        .collect();
    let motion_better = only_motion
        .iter()
        .filter(|d| d.from_motion.2 < d.from_straight.2)
        .count();
    let motion_worse = only_motion.len() - motion_better;
    println!(
        "  solved from the motion: converged without a clearance slack above {slack} m^2 in {motion_clear}; from straight ahead in {straight_clear}"
    );
    println!(
        "  of those clear from the motion but not from straight ahead (converged): objective lower from the motion in {motion_better}, higher in {motion_worse}"
    );
    for (o, d) in &diags {
        println!(
            "  scenario {} period {} human {}: predicted clearance {:.3} m ({}); errors {:?}; from the motion {:?}; from straight {:?}",
            o.scenario, o.period, o.human, d.predicted, d.closest_role, d.errors, d.from_motion, d.from_straight
        );
    }
    if let Some(last) = lookbacks.len().checked_sub(1) {
        println!("not found from {} periods before:", lookbacks[last]);
        for o in onsets.iter().filter(|o| o.best[last] < margin) {
            println!(
                "  scenario {} period {} human {}: robot {:.2} m/s, human {:.2} m/s, best clearance per look-back {:?}",
                o.scenario,
                o.period,
                o.human,
                o.robot_speed,
                o.human_speed,
                o.best.iter().map(|b| (b * 1000.0).round() / 1000.0).collect::<Vec<_>>()
            );
        }
    }
}
