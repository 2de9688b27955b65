//! A noisy, delayed, incomplete human detector, and the tracker-in-the-loop API.
//!
//! [`DetectorModel::detect`] turns the ground-truth humans at time `t` into one
//! [`DetectionFrame`] stamped `t`:
//!
//! * every human is detected with probability `1 - miss_prob`, unless
//!   *occluded* (option `occlusion`): hidden behind a nearer human whose body
//!   disc crosses the ray from the sensor to it;
//! * a detection is the true position plus `N(0, sigma^2 I)`;
//! * false positives: a Poisson number with mean `fp_rate x (number of humans)`
//!   per frame, uniform in the area `[-fp_half_extent, fp_half_extent]^2`
//!   (so `fp_rate = 0.05` means 5 % of the detections are false on average);
//! * the frame *arrives* `latency + U(-jitter, jitter)` later, and with
//!   probability `late_prob` another `U(late_extra)` later (which reorders
//!   frames).
//!
//! [`TrackedCrowd`] is what a simulator calls every control cycle: it runs the
//! detector at `rate`, holds frames until their arrival time, feeds them to a
//! [`Tracker`], and returns the tracks projected to the current time as
//! [`HumanObs`] (noisy detections in, tracks out).

use crate::messages::{Detection2D, DetectionFrame};
use crate::synthetic::walkers::GroundTruthHuman;
use crate::tracker::{ConfigError, Tracker, TrackerConfig};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal, Poisson};
use serde::{Deserialize, Serialize};
use sicnav_core::nav::HumanObs;

/// Parameters of the synthetic detector.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct DetectorConfig {
    /// Frame rate (Hz, default 10).
    pub rate: f64,
    /// Position noise standard deviation (m, default 0.05).
    pub sigma: f64,
    /// Probability of missing a visible human (default 0.10).
    pub miss_prob: f64,
    /// Mean false positives per frame per human (default 0.05).
    pub fp_rate: f64,
    /// False positives fall uniformly in `[-e, e]^2` (m, default 6).
    pub fp_half_extent: f64,
    /// Geometric occlusion by nearer humans (default off).
    pub occlusion: bool,
    /// Mean delivery latency (s, default 0.08).
    pub latency: f64,
    /// Latency jitter half-width (s, default 0.03).
    pub jitter: f64,
    /// Probability that a frame is extra late (default 0.05).
    pub late_prob: f64,
    /// Extra lateness range (s, default 0.1-0.3).
    pub late_extra: [f64; 2],
}

impl Default for DetectorConfig {
    fn default() -> Self {
        Self {
            rate: 10.0,
            sigma: 0.05,
            miss_prob: 0.10,
            fp_rate: 0.05,
            fp_half_extent: 6.0,
            occlusion: false,
            latency: 0.08,
            jitter: 0.03,
            late_prob: 0.05,
            late_extra: [0.1, 0.3],
        }
    }
}

/// One synthetic frame with its evaluation-only labels.
#[derive(Clone, Debug, PartialEq)]
pub struct SyntheticFrame {
    /// When the frame reaches the tracker (s).
    pub arrival: f64,
    /// The frame itself (stamp = measurement time).
    pub frame: DetectionFrame,
    /// For each detection, the true human id (`None`: a false positive).
    pub truth: Vec<Option<u64>>,
    /// Humans hidden by occlusion in this frame.
    pub occluded: usize,
}

/// The synthetic detector (seeded).
#[derive(Clone, Debug)]
pub struct DetectorModel {
    cfg: DetectorConfig,
    rng: ChaCha8Rng,
}

/// Whether human `j` is hidden behind a nearer human, seen from `sensor`.
fn occluded(humans: &[GroundTruthHuman], j: usize, sensor: [f64; 2]) -> bool {
    let pj = humans[j].position;
    let d = [pj[0] - sensor[0], pj[1] - sensor[1]];
    let len = d[0].hypot(d[1]);
    if len < 1e-9 {
        return false;
    }
    let u = [d[0] / len, d[1] / len];
    humans.iter().enumerate().any(|(i, h)| {
        if i == j {
            return false;
        }
        let r = [h.position[0] - sensor[0], h.position[1] - sensor[1]];
        let along = r[0] * u[0] + r[1] * u[1];
        let perp = (r[0] * u[1] - r[1] * u[0]).abs();
        along > 0.0 && along < len - h.radius && perp < h.radius
    })
}

impl DetectorModel {
    /// A detector with seed `seed`.
    pub fn new(cfg: DetectorConfig, seed: u64) -> Self {
        Self {
            cfg,
            rng: ChaCha8Rng::seed_from_u64(seed),
        }
    }

    /// The configuration.
    pub fn config(&self) -> &DetectorConfig {
        &self.cfg
    }

    /// One frame of detections of `humans` measured at `t` by a sensor at `sensor`.
    pub fn detect(
        &mut self,
        humans: &[GroundTruthHuman],
        t: f64,
        sensor: [f64; 2],
    ) -> SyntheticFrame {
        let c = self.cfg;
        let noise = Normal::new(0.0, c.sigma.max(0.0))
            .unwrap_or(Normal::new(0.0, 0.0).expect("zero sigma"));
        let mut dets: Vec<(Detection2D, Option<u64>)> = Vec::new();
        let mut n_occ = 0;
        for (j, h) in humans.iter().enumerate() {
            if c.occlusion && occluded(humans, j, sensor) {
                n_occ += 1;
                continue;
            }
            if self.rng.random::<f64>() < c.miss_prob {
                continue;
            }
            let p = [
                h.position[0] + noise.sample(&mut self.rng),
                h.position[1] + noise.sample(&mut self.rng),
            ];
            let conf = self.rng.random_range(0.5..1.0);
            dets.push((
                Detection2D {
                    position: p,
                    confidence: conf,
                    sigma: None,
                },
                Some(h.id),
            ));
        }
        let mean_fp = c.fp_rate * humans.len() as f64;
        let n_fp = if mean_fp > 0.0 {
            Poisson::new(mean_fp).map_or(0, |p| p.sample(&mut self.rng) as usize)
        } else {
            0
        };
        let e = c.fp_half_extent.abs().max(1e-3);
        for _ in 0..n_fp {
            let p = [self.rng.random_range(-e..e), self.rng.random_range(-e..e)];
            let conf = self.rng.random_range(0.3..0.9);
            dets.push((
                Detection2D {
                    position: p,
                    confidence: conf,
                    sigma: None,
                },
                None,
            ));
        }
        // Detection order carries no information.
        for i in (1..dets.len()).rev() {
            let k = self.rng.random_range(0..=i);
            dets.swap(i, k);
        }
        let mut delay = c.latency + self.rng.random_range(-1.0..1.0) * c.jitter;
        if self.rng.random::<f64>() < c.late_prob {
            let [a, b] = c.late_extra;
            delay += if b > a {
                self.rng.random_range(a..b)
            } else {
                a
            };
        }
        SyntheticFrame {
            arrival: t + delay.max(0.0),
            frame: DetectionFrame {
                stamp: t,
                detections: dets.iter().map(|d| d.0).collect(),
            },
            truth: dets.iter().map(|d| d.1).collect(),
            occluded: n_occ,
        }
    }
}

/// Statistics of a [`TrackedCrowd`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct LoopStats {
    /// Frames generated.
    pub frames: usize,
    /// Frames delivered to the tracker.
    pub delivered: usize,
    /// Frames refused by the tracker (too late).
    pub refused: usize,
    /// Frames that arrived after a newer one.
    pub out_of_order: usize,
}

/// The tracker in a simulation loop: ground truth + time in, tracks out.
#[derive(Clone, Debug)]
pub struct TrackedCrowd {
    detector: DetectorModel,
    tracker: Tracker,
    pending: Vec<SyntheticFrame>,
    next_frame: f64,
    newest_delivered: f64,
    stats: LoopStats,
}

impl TrackedCrowd {
    /// A loop with its detector (seeded) and tracker.
    pub fn new(det: DetectorConfig, trk: TrackerConfig, seed: u64) -> Result<Self, ConfigError> {
        if !(det.rate.is_finite() && det.rate > 0.0) {
            return Err(ConfigError("detector rate must be > 0"));
        }
        Ok(Self {
            detector: DetectorModel::new(det, seed),
            tracker: Tracker::new(trk)?,
            pending: Vec::new(),
            next_frame: f64::NEG_INFINITY,
            newest_delivered: f64::NEG_INFINITY,
            stats: LoopStats::default(),
        })
    }

    /// One control cycle at time `t` with the true humans at `t`, seen from
    /// `sensor` (the robot position, for occlusion): generates a frame when one
    /// is due, delivers the frames that have arrived by `t`, and returns the
    /// confirmed tracks projected to `t`.
    pub fn observe(
        &mut self,
        t: f64,
        humans: &[GroundTruthHuman],
        sensor: [f64; 2],
    ) -> Vec<HumanObs> {
        self.step(t, humans, sensor);
        self.tracker.human_obs_at(t)
    }

    /// As [`TrackedCrowd::observe`] without the projection; returns the frames
    /// delivered in this cycle (for evaluation).
    pub fn step(
        &mut self,
        t: f64,
        humans: &[GroundTruthHuman],
        sensor: [f64; 2],
    ) -> Vec<SyntheticFrame> {
        if !t.is_finite() {
            log::warn!("tracked crowd: non-finite time ignored");
            return Vec::new();
        }
        if t >= self.next_frame - 1e-9 {
            let f = self.detector.detect(humans, t, sensor);
            self.pending.push(f);
            self.stats.frames += 1;
            let period = 1.0 / self.detector.cfg.rate;
            self.next_frame = if self.next_frame.is_finite() {
                (self.next_frame + period).max(t + 0.5 * period)
            } else {
                t + period
            };
        }
        let (mut ready, rest): (Vec<_>, Vec<_>) = std::mem::take(&mut self.pending)
            .into_iter()
            .partition(|f| f.arrival <= t + 1e-12);
        self.pending = rest;
        ready.sort_by(|a, b| a.arrival.total_cmp(&b.arrival));
        for f in &ready {
            if f.frame.stamp < self.newest_delivered {
                self.stats.out_of_order += 1;
            }
            self.newest_delivered = self.newest_delivered.max(f.frame.stamp);
            match self.tracker.process(&f.frame) {
                Ok(_) => self.stats.delivered += 1,
                Err(_) => self.stats.refused += 1,
            }
        }
        ready
    }

    /// The tracker.
    pub fn tracker(&self) -> &Tracker {
        &self.tracker
    }

    /// Loop statistics.
    pub fn stats(&self) -> LoopStats {
        self.stats
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn human(id: u64, x: f64, y: f64) -> GroundTruthHuman {
        GroundTruthHuman {
            id,
            position: [x, y],
            velocity: [0.0, 0.0],
            radius: 0.3,
        }
    }

    #[test]
    fn occlusion_hides_the_farther_human() {
        let hs = [human(0, 2.0, 0.0), human(1, 4.0, 0.1), human(2, 4.0, 2.0)];
        assert!(!occluded(&hs, 0, [0.0, 0.0]));
        assert!(occluded(&hs, 1, [0.0, 0.0]));
        assert!(!occluded(&hs, 2, [0.0, 0.0]));
    }

    #[test]
    fn detector_rates_match_config() {
        let hs: Vec<_> = (0..10).map(|i| human(i, i as f64, 0.0)).collect();
        let mut d = DetectorModel::new(DetectorConfig::default(), 1);
        let (mut tp, mut fp, mut n_late) = (0usize, 0usize, 0usize);
        let n = 4000;
        for k in 0..n {
            let f = d.detect(&hs, k as f64 * 0.1, [0.0, -5.0]);
            tp += f.truth.iter().filter(|t| t.is_some()).count();
            fp += f.truth.iter().filter(|t| t.is_none()).count();
            if f.arrival - f.frame.stamp > 0.11 + 1e-9 {
                n_late += 1;
            }
        }
        let miss = 1.0 - tp as f64 / (10 * n) as f64;
        let fpr = fp as f64 / (10 * n) as f64;
        assert!((miss - 0.10).abs() < 0.01, "{miss}");
        assert!((fpr - 0.05).abs() < 0.01, "{fpr}");
        assert!((n_late as f64 / n as f64 - 0.05).abs() < 0.015);
    }

    #[test]
    fn tracked_crowd_tracks_a_walker() {
        let mut tc = TrackedCrowd::new(
            DetectorConfig {
                miss_prob: 0.0,
                fp_rate: 0.0,
                ..Default::default()
            },
            TrackerConfig::default(),
            5,
        )
        .unwrap();
        let (mut pos, mut vel) = (crate::stats::Rms::default(), crate::stats::Rms::default());
        for k in 0..100 {
            let t = k as f64 * 0.1;
            let h = GroundTruthHuman {
                id: 0,
                position: [t, 0.0],
                velocity: [1.0, 0.0],
                radius: 0.3,
            };
            let out = tc.observe(t, &[h], [0.0, -3.0]);
            if k >= 30 {
                // Projected to t: compared with the truth at t.
                assert_eq!(out.len(), 1, "{out:?}");
                pos.push_diff(out[0].position, h.position);
                vel.push_diff(out[0].velocity, h.velocity);
            }
        }
        assert!(pos.value() < 0.06, "{}", pos.value());
        assert!(vel.value() < 0.15, "{}", vel.value());
        assert!(tc.stats().out_of_order > 0 || tc.stats().frames == 100);
    }
}
