//! Sweeps tracker parameters over seeded benchmark runs (tuning aid):
//! `cargo run -p sicnav-perception --release --example tracker_sweep -- KEY=V1,V2 ...`
//! prints, for each combination of the values given (field names of
//! `TrackerConfig`), the pooled metrics of seeds 1..=5 of the default benchmark.
use sicnav_perception::synthetic::{run_benchmark, EvalConfig};
use sicnav_perception::TrackerConfig;

fn main() {
    let mut combos: Vec<Vec<(String, f64)>> = vec![vec![]];
    for a in std::env::args().skip(1) {
        let Some((k, vs)) = a.split_once('=') else {
            continue;
        };
        let vals: Vec<f64> = vs.split(',').filter_map(|v| v.parse().ok()).collect();
        combos = combos
            .into_iter()
            .flat_map(|c| {
                vals.iter()
                    .map(move |v| {
                        let mut c = c.clone();
                        c.push((k.to_string(), *v));
                        c
                    })
                    .collect::<Vec<_>>()
            })
            .collect();
    }
    println!(
        "{:>7} {:>5} {:>7} {:>8} {:>8} {:>8} {:>8}  params",
        "MOTA", "IDSW", "frames", "pos", "vel", "comp", "uncomp"
    );
    for c in combos {
        let mut doc = serde_json::to_value(TrackerConfig::default()).expect("serialisable");
        for (k, v) in &c {
            doc[k] = if doc[k].is_boolean() {
                serde_json::json!(*v != 0.0)
            } else {
                serde_json::json!(v)
            };
        }
        let tcfg: TrackerConfig = match serde_json::from_value(doc) {
            Ok(t) => t,
            Err(e) => {
                eprintln!("bad parameter: {e}");
                return;
            }
        };
        let (mut idsw, mut tf, mut gt, mut err) = (0, 0, 0, 0);
        let (mut p2, mut v2, mut c2, mut u2) = (0.0, 0.0, 0.0, 0.0);
        for seed in 1..=5 {
            let cfg = EvalConfig {
                seed,
                tracker: tcfg,
                ..Default::default()
            };
            let (r, _) = run_benchmark(&cfg).expect("valid config");
            idsw += r.id_switches;
            tf += r.track_frames;
            gt += r.ground_truth;
            err += r.misses + r.false_positives + r.id_switches;
            let w = r.track_frames as f64;
            p2 += r.position_rmse.powi(2) * w;
            v2 += r.velocity_rmse.powi(2) * w;
            c2 += r.latency_compensated_error.powi(2) * w;
            u2 += r.uncompensated_error.powi(2) * w;
        }
        let n = tf as f64;
        println!(
            "{:>7.4} {idsw:>5} {tf:>7} {:>8.4} {:>8.4} {:>8.4} {:>8.4}  {c:?}",
            1.0 - err as f64 / gt as f64,
            (p2 / n).sqrt(),
            (v2 / n).sqrt(),
            (c2 / n).sqrt(),
            (u2 / n).sqrt()
        );
    }
}
