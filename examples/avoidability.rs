//! Were the corridor's robot-human contacts avoidable at all?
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
//! past, clearance >= 0 m).
use sicnav_sim::oracle::{replay, search, SearchConfig};
use sicnav_sim::scenario::ScenarioKind;
use sicnav_sim::world::{run_episode, WorldConfig};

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
    let cfg = WorldConfig::default();
    let t0 = std::time::Instant::now();
    let workers = std::thread::available_parallelism().map_or(1, |n| n.get());
    let results: Vec<(usize, usize, Vec<Onset>)> = std::thread::scope(|s| {
        let handles: Vec<_> = (0..workers)
            .map(|w| {
                let (model, lookbacks, cfg) = (&model, &lookbacks, &cfg);
                s.spawn(move || {
                    let mut planner = sicnav_runtime::mpc::MpcPlanner::new(model).expect("model");
                    planner.set_deadline(None);
                    let mut out = vec![];
                    for i in (w..n).step_by(workers) {
                        let sc = ScenarioKind::Corridor.generate(0, i);
                        let (m, tr) = run_episode(&sc, &mut planner, cfg, 0.0, i as u64, true);
                        let tr = tr.expect("trace");
                        let rp = replay(&sc, cfg, &tr.commands);
                        let (worlds, onsets) = (&rp.worlds, &rp.onsets);
                        let mut found = vec![];
                        for &(k, h) in onsets {
                            let best = lookbacks
                                .iter()
                                .map(|&l| {
                                    let k0 = k.saturating_sub(l);
                                    let sc_cfg = SearchConfig {
                                        periods: k - k0 + after,
                                        seed: (i * 1000 + k) as u64,
                                        margin,
                                        ..SearchConfig::default()
                                    };
                                    search(&worlds[k0], cfg, &sc.walls, &sc_cfg).min_clearance
                                })
                                .collect();
                            let wk = &worlds[k];
                            let a = &wk.human_agents()[h];
                            found.push(Onset {
                                scenario: i,
                                period: k,
                                human: h,
                                robot_speed: wk.state.v,
                                human_speed: (a.velocity[0].powi(2) + a.velocity[1].powi(2)).sqrt(),
                                best,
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
        "{model}: {n} corridor scenarios, noise 0, no deadline: {counted} robot-human contacts counted, {replayed} in the replay ({:.0} s)",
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
