//! Velocity-increment statistics of the ground-truth crowds, behind the
//! tracker's process-noise defaults (module docs of `tracker`, "Process noise"):
//! `cargo run -p sicnav-perception --release --example truth_stats [-- SEED_FROM SEED_TO]`
//! (default the tuning seeds 101-105). For each crowd and split threshold it
//! prints the white-acceleration density `q = E[dv_x^2] / T` of all 0.1 s
//! windows, of the steady and the manoeuvring windows, the manoeuvre share and
//! the mean run lengths (the IMM's sojourn times).
use sicnav_perception::synthetic::{truth_crowd, EvalConfig, TruthSource};

fn main() {
    let a: Vec<u64> = std::env::args()
        .skip(1)
        .filter_map(|s| s.parse().ok())
        .collect();
    let seeds = match a[..] {
        [x, y] if x <= y => x..=y,
        _ => 101..=105,
    };
    let t_s = 0.1;
    println!("crowd     |dv| split   q(all)   q_0(steady)  q_1(manoeuvre)  share  run steady  run manoeuvre");
    for truth in [TruthSource::Orca, TruthSource::Scripted] {
        for thr in [0.02, 0.05, 0.1] {
            let (mut s0, mut n0, mut s1, mut n1) = (0.0, 0usize, 0.0, 0usize);
            let (mut runs0, mut runs1) = (0usize, 0usize);
            for seed in seeds.clone() {
                let cfg = EvalConfig {
                    seed,
                    truth,
                    ..Default::default()
                };
                let Ok(c) = truth_crowd(&cfg) else {
                    eprintln!("invalid configuration");
                    return;
                };
                let mut state = vec![None::<bool>; c.len()];
                let steps = (c.duration() / t_s) as usize;
                for k in 0..steps {
                    // Just after the sample instants: away from ORCA step boundaries' ties.
                    let h0 = c.at(k as f64 * t_s + 1e-6);
                    let h1 = c.at((k + 1) as f64 * t_s + 1e-6);
                    for (i, (x, y)) in h0.iter().zip(&h1).enumerate() {
                        let (dx, dy) =
                            (y.velocity[0] - x.velocity[0], y.velocity[1] - x.velocity[1]);
                        let man = dx.hypot(dy) > thr;
                        if man {
                            s1 += dx * dx + dy * dy;
                            n1 += 1;
                        } else {
                            s0 += dx * dx + dy * dy;
                            n0 += 1;
                        }
                        if state[i] != Some(man) {
                            *if man { &mut runs1 } else { &mut runs0 } += 1;
                            state[i] = Some(man);
                        }
                    }
                }
            }
            let q = |s: f64, n: usize| s / n.max(1) as f64 / 2.0 / t_s;
            println!(
                "{:<9} {thr:>9.2} {:>8.4} {:>12.2e} {:>15.3} {:>6.3} {:>9.2} s {:>12.2} s",
                format!("{truth:?}"),
                q(s0 + s1, n0 + n1),
                q(s0, n0),
                q(s1, n1),
                n1 as f64 / (n0 + n1).max(1) as f64,
                n0 as f64 / runs0.max(1) as f64 * t_s,
                n1 as f64 / runs1.max(1) as f64 * t_s
            );
        }
    }
}
