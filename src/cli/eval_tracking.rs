//! `sicnav eval-tracking`: the synthetic benchmark of the human tracker.
//!
//! Ground truth from the simulator's ORCA humans (`--truth orca`, default) or
//! scripted walkers (`--truth scripted`), seeded; a detector with Gaussian
//! noise, misses, false positives, latency and reordering (optionally
//! occlusion), the aUToTrack-style tracker, and CLEAR-MOT metrics; see
//! `sicnav_perception::synthetic::eval`.
use sicnav_perception::synthetic::{plot::plot_tracks, run_benchmark, EvalConfig, TruthSource};
use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Seed of the crowd and the detector.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Ground truth: `orca` (the simulator's RVO2 humans walking between
    /// random goals) or `scripted` (social-force walkers with pauses).
    #[arg(long, default_value = "orca")]
    truth: String,
    /// RVO2 time step of the ORCA humans (s; the simulator's control period).
    #[arg(long, default_value_t = 0.25)]
    orca_dt: f64,
    /// Number of walkers.
    #[arg(long, default_value_t = 10)]
    walkers: usize,
    /// Duration (s).
    #[arg(long, default_value_t = 60.0)]
    duration: f64,
    /// Detection position noise sigma (m).
    #[arg(long, default_value_t = 0.05)]
    sigma: f64,
    /// Miss probability per visible human and frame.
    #[arg(long, default_value_t = 0.10)]
    miss: f64,
    /// Mean false positives per frame per human.
    #[arg(long, default_value_t = 0.05)]
    fp: f64,
    /// Detection rate (Hz).
    #[arg(long, default_value_t = 10.0)]
    rate: f64,
    /// Mean detection latency (s).
    #[arg(long, default_value_t = 0.08)]
    latency: f64,
    /// Hide humans behind nearer humans, seen from a sensor at (0, -7).
    #[arg(long)]
    occlusion: bool,
    /// Run seeds `seed .. seed + runs` and report the aggregate.
    #[arg(long, default_value_t = 1)]
    runs: u64,
    /// Print one JSON document instead of the table.
    #[arg(long)]
    json: bool,
    /// Write a PNG of tracks vs. truth (first run).
    #[arg(long)]
    plot: Option<PathBuf>,
}

fn check(args: &Args) -> Result<(), String> {
    let finite_pos = |v: f64| v.is_finite() && v > 0.0;
    if !finite_pos(args.duration) {
        return Err("--duration must be > 0".into());
    }
    if !finite_pos(args.sigma) || !finite_pos(args.rate) {
        return Err("--sigma and --rate must be > 0".into());
    }
    if !((0.0..=1.0).contains(&args.miss) && args.fp.is_finite() && args.fp >= 0.0) {
        return Err("--miss must be in [0, 1] and --fp >= 0".into());
    }
    if !(args.latency.is_finite() && args.latency >= 0.0) {
        return Err("--latency must be >= 0".into());
    }
    if args.walkers == 0 || args.walkers > 500 || args.runs == 0 {
        return Err("--walkers must be in 1..=500 and --runs >= 1".into());
    }
    if TruthSource::parse(&args.truth).is_none() {
        return Err(format!(
            "--truth must be orca or scripted, not {:?}",
            args.truth
        ));
    }
    if !finite_pos(args.orca_dt) || args.orca_dt > 1.0 {
        return Err("--orca-dt must be in (0, 1] s".into());
    }
    Ok(())
}

/// Runs the command.
pub fn run(args: Args) -> ExitCode {
    if let Err(e) = check(&args) {
        eprintln!("sicnav eval-tracking: {e}");
        return ExitCode::from(2);
    }
    let mut reports = Vec::new();
    for k in 0..args.runs {
        let mut cfg = EvalConfig {
            seed: args.seed.wrapping_add(k),
            truth: TruthSource::parse(&args.truth).unwrap_or_default(),
            ..Default::default()
        };
        cfg.orca.time_step = args.orca_dt;
        cfg.walkers.walkers = args.walkers;
        cfg.walkers.duration = args.duration;
        cfg.detector.sigma = args.sigma;
        cfg.detector.miss_prob = args.miss;
        cfg.detector.fp_rate = args.fp;
        cfg.detector.rate = args.rate;
        cfg.detector.latency = args.latency;
        cfg.detector.occlusion = args.occlusion;
        cfg.tracker.meas_sigma = args.sigma;
        let (rep, trace) = match run_benchmark(&cfg) {
            Ok(x) => x,
            Err(e) => {
                eprintln!("sicnav eval-tracking: {e}");
                return ExitCode::from(2);
            }
        };
        if k == 0 {
            if let Some(p) = &args.plot {
                let title = format!("seed {}, {} {} walkers", cfg.seed, args.walkers, args.truth);
                if let Err(e) = plot_tracks(p, &trace, &rep, &title) {
                    eprintln!("sicnav eval-tracking: {e}");
                    return ExitCode::from(1);
                }
            }
        }
        reports.push(rep);
    }
    // Aggregate: counts summed, RMSEs pooled by their sample counts (track-frames).
    let n = reports.len() as f64;
    let sum = |f: &dyn Fn(&sicnav_perception::synthetic::EvalReport) -> f64| -> f64 {
        reports.iter().map(f).sum::<f64>()
    };
    let gt = sum(&|r| r.ground_truth as f64).max(1.0);
    let errs = sum(&|r| (r.misses + r.false_positives + r.id_switches) as f64);
    let id_switches = sum(&|r| r.id_switches as f64) as usize;
    let track_frames = sum(&|r| r.track_frames as f64) as usize;
    let pool = |f: &dyn Fn(&sicnav_perception::synthetic::EvalReport) -> f64| -> f64 {
        (reports
            .iter()
            .map(|r| f(r).powi(2) * r.track_frames as f64)
            .sum::<f64>()
            / track_frames.max(1) as f64)
            .sqrt()
    };
    let doc = serde_json::json!({
        "mota": 1.0 - errs / gt,
        "id_switches": id_switches,
        "track_frames": track_frames,
        "position_rmse": pool(&|r| r.position_rmse),
        "velocity_rmse": pool(&|r| r.velocity_rmse),
        "latency_compensated_error": pool(&|r| r.latency_compensated_error),
        "uncompensated_error": pool(&|r| r.uncompensated_error),
        "id_switches_per_1000": 1000.0 * id_switches as f64 / track_frames.max(1) as f64,
        "misses": sum(&|r| r.misses as f64) as usize,
        "false_positives": sum(&|r| r.false_positives as f64) as usize,
        "ground_truth": gt as usize,
        "mean_delay": sum(&|r| r.mean_delay) / n,
        "frames": sum(&|r| r.frames as f64) as usize,
        "out_of_order": sum(&|r| r.out_of_order as f64) as usize,
        "refused": sum(&|r| r.refused as f64) as usize,
        "occluded": sum(&|r| r.occluded as f64) as usize,
        "truth_rms_acceleration": sum(&|r| r.truth_rms_acceleration) / n,
        "runs": reports.len(),
        "seed": args.seed,
        "walkers": args.walkers,
        "truth": args.truth,
    });
    // A closed pipe (`| head`) ends the output quietly instead of panicking.
    let mut out = std::io::stdout().lock();
    if args.json {
        let _ = writeln!(out, "{doc}");
    } else {
        let _ = writeln!(
            out,
            "eval-tracking: {} {} walkers, {} run(s) from seed {}, {:.0} s, {} Hz, sigma {} m, miss {}, fp {}{}",
            args.walkers,
            args.truth,
            args.runs,
            args.seed,
            args.duration,
            args.rate,
            args.sigma,
            args.miss,
            args.fp,
            if args.occlusion { ", occlusion" } else { "" }
        );
        let keys = [
            ("MOTA", "mota", ""),
            ("id switches", "id_switches", ""),
            ("track-frames", "track_frames", ""),
            (
                "id switches / 1000 track-frames",
                "id_switches_per_1000",
                "",
            ),
            ("position RMSE", "position_rmse", "m"),
            ("velocity RMSE", "velocity_rmse", "m/s"),
            (
                "latency-compensated error",
                "latency_compensated_error",
                "m",
            ),
            ("uncompensated error", "uncompensated_error", "m"),
            ("mean delay", "mean_delay", "s"),
            ("truth RMS acceleration", "truth_rms_acceleration", "m/s^2"),
            ("misses (FN)", "misses", ""),
            ("false-positive tracks", "false_positives", ""),
            ("frames / out of order / refused", "frames", ""),
        ];
        for (label, key, unit) in keys {
            let v = &doc[key];
            let s = if key == "frames" {
                format!("{} / {} / {}", v, doc["out_of_order"], doc["refused"])
            } else if let Some(f) = v
                .as_f64()
                .filter(|_| !v.is_u64() || key.contains("per_1000"))
            {
                format!("{f:.4}")
            } else {
                v.to_string()
            };
            let _ = writeln!(out, "  {label:<34} {s} {unit}");
        }
    }
    ExitCode::SUCCESS
}
