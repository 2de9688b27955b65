//! Timing table of the perception hot paths (median and p99 over repetitions):
//! `cargo run -p sicnav-perception --release --example bench_perception`
//!
//! * `extract/<mask>`: one range-percentile centroid on a 1024 x 128 cloud;
//! * `tracker/frame/<n>`: one detection frame of `n` humans into a warmed-up tracker;
//! * `tracker/late/<n>`: one frame 0.25 s late (rewind and replay);
//! * `ekf/pose`, `ekf/odom`: one EKF message.
use sicnav_perception::synthetic::lidar::{person_scene, SceneConfig};
use sicnav_perception::synthetic::{Crowd, DetectorConfig, DetectorModel, WalkerConfig};
use sicnav_perception::{extract_centroid, ExtractionConfig, RobotEkf, Tracker, TrackerConfig};
use std::time::Instant;

fn stats(mut v: Vec<f64>) -> (f64, f64) {
    v.sort_by(f64::total_cmp);
    (v[v.len() / 2], v[(v.len() * 99 / 100).min(v.len() - 1)])
}

fn row(name: &str, samples: Vec<f64>) {
    let (med, p99) = stats(samples);
    println!("{name:<24} {:>10.2} {:>10.2}", med * 1e6, p99 * 1e6);
}

fn main() {
    println!("{:<24} {:>10} {:>10}", "id", "median us", "p99 us");
    let scene = person_scene(&SceneConfig::default(), 3);
    let cfg = ExtractionConfig::default();
    for (name, mask) in [
        ("extract/pixels", &scene.mask),
        ("extract/polygon", &scene.box_polygon),
    ] {
        let mut t = Vec::new();
        for _ in 0..300 {
            let s = Instant::now();
            let d = extract_centroid(mask, 0.9, &scene.cloud, &cfg);
            t.push(s.elapsed().as_secs_f64());
            assert!(d.is_ok());
        }
        row(name, t);
    }
    for n in [10usize, 50, 100] {
        let crowd = Crowd::scripted(
            &WalkerConfig {
                walkers: n,
                half_extent: 6.0 * (n as f64 / 10.0).sqrt(),
                duration: 40.0,
                radius: 0.3,
            },
            1,
        );
        let mut det = DetectorModel::new(DetectorConfig::default(), 2);
        let frames: Vec<_> = (0..400)
            .map(|k| {
                det.detect(&crowd.at(k as f64 * 0.1), k as f64 * 0.1, [0.0, -7.0])
                    .frame
            })
            .collect();
        let mut tr = Tracker::new(TrackerConfig::default()).expect("valid");
        let mut t = Vec::new();
        for (k, f) in frames.iter().enumerate() {
            let s = Instant::now();
            let _ = tr.process(f);
            if k >= 50 {
                t.push(s.elapsed().as_secs_f64());
            }
        }
        row(&format!("tracker/frame/{n}"), t);
        // Late frames: re-send a frame 0.25 s old into a copy of the tracker.
        let mut t = Vec::new();
        let mut tr = Tracker::new(TrackerConfig::default()).expect("valid");
        for (k, f) in frames.iter().enumerate() {
            let _ = tr.process(f);
            if k >= 50 && k % 4 == 0 {
                let mut c = tr.clone();
                let mut late = frames[k - 2].clone();
                late.stamp += 0.05;
                let s = Instant::now();
                let _ = c.process(&late);
                t.push(s.elapsed().as_secs_f64());
            }
        }
        row(&format!("tracker/late/{n}"), t);
    }
    let mut ekf = RobotEkf::new(Default::default()).expect("valid");
    let (mut tp, mut to) = (Vec::new(), Vec::new());
    for k in 0..5000 {
        let t = k as f64 * 0.02;
        let s = Instant::now();
        let _ = ekf.push_odom(t, 1.0, 0.1);
        to.push(s.elapsed().as_secs_f64());
        if k % 5 == 0 {
            let s = Instant::now();
            let _ = ekf.push_pose(t, [t, 0.0, 0.0]);
            tp.push(s.elapsed().as_secs_f64());
        }
    }
    row("ekf/odom", to);
    row("ekf/pose", tp);
}
