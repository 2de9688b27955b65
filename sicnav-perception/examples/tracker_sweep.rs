//! Sweeps tracker parameters over seeded benchmark runs (tuning aid):
//! `cargo run -p sicnav-perception --release --example tracker_sweep -- [truth=orca|scripted] [seeds=A-B] [det_sigma=S] [occlusion=1] KEY=V1,V2 ...`
//! prints, for each combination of the values given (field names of
//! `TrackerConfig`; `NAME0` / `NAME1` for the elements of an array field, and
//! `imm_model0` / `imm_model1` = 0 for `ca`, 1 for `cv`), the pooled metrics of seeds `A..=B` (default the tuning
//! seeds 101-105, disjoint from the evaluation seeds 1-10) of the benchmark
//! with the given truth source (default ORCA).
use sicnav_perception::synthetic::{run_benchmark, EvalConfig, TruthSource};
use sicnav_perception::TrackerConfig;

fn main() {
    let mut combos: Vec<Vec<(String, f64)>> = vec![vec![]];
    let mut truth = TruthSource::Orca;
    let mut seeds = 101..=105u64;
    let mut det_sigma: Option<f64> = None;
    let mut occlusion = false;
    for a in std::env::args().skip(1) {
        let Some((k, vs)) = a.split_once('=') else {
            continue;
        };
        if k == "truth" {
            match TruthSource::parse(vs) {
                Some(t) => truth = t,
                None => {
                    eprintln!("truth must be orca or scripted");
                    return;
                }
            }
            continue;
        }
        if k == "occlusion" {
            occlusion = vs == "1";
            continue;
        }
        if k == "det_sigma" {
            // detector noise (m); also sets the tracker's meas_sigma unless given
            det_sigma = vs.parse().ok();
            continue;
        }
        if k == "seeds" {
            let r: Vec<u64> = vs.split('-').filter_map(|v| v.parse().ok()).collect();
            if r.len() != 2 || r[0] > r[1] {
                eprintln!("seeds=A-B");
                return;
            }
            seeds = r[0]..=r[1];
            continue;
        }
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
            if let Some(m) = k.strip_prefix("imm_model") {
                // imm_model0 / imm_model1 = 0 (ca) or 1 (cv)
                let i: usize = m.parse().unwrap_or(0).min(1);
                doc["imm_models"][i] = serde_json::json!(if *v != 0.0 { "cv" } else { "ca" });
                continue;
            }
            if let Some((name, i)) = k
                .strip_suffix(['0', '1'])
                .filter(|n| doc[*n].is_array())
                .map(|n| (n, k.ends_with('1') as usize))
            {
                // an array field: NAME0 / NAME1 set its elements
                doc[name][i] = serde_json::json!(v);
                continue;
            }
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
        for seed in seeds.clone() {
            let mut cfg = EvalConfig {
                seed,
                truth,
                tracker: tcfg,
                ..Default::default()
            };
            cfg.detector.occlusion = occlusion;
            if let Some(sd) = det_sigma {
                cfg.detector.sigma = sd;
                if !c.iter().any(|(k, _)| k == "meas_sigma") {
                    cfg.tracker.meas_sigma = sd;
                }
            }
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
