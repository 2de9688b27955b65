//! The multi-human tracker (the aUToTrack scheme of Sec. II-B).
//!
//! One [`CaKalman`] per track (constant acceleration in 2-D). For each detection
//! frame, stamped with its measurement time `t`:
//!
//! 1. every track is predicted to `t`;
//! 2. **greedy association**: all pairs (track, detection) with Euclidean
//!    distance `||H x_pred - z|| < gate_distance` and normalised innovation
//!    (optionally) `d^2 < gate_chi2` are sorted by distance (ties by track id, then detection
//!    index, so the result is deterministic) and taken in that order when
//!    neither the track nor the detection is taken yet. Confirmed tracks are
//!    served before tentative ones. A track therefore gets at most one detection
//!    per frame and a detection feeds at most one track;
//! 3. matched tracks are updated, unmatched ones count a miss;
//! 4. **death**: a confirmed track dies after `max_misses` consecutive misses or
//!    when its largest position standard deviation exceeds `max_position_std`; a
//!    tentative one after `tentative_max_misses` misses; any track faster than
//!    `max_speed` is deleted;
//! 5. **birth**: an unmatched detection (with confidence `>= min_confidence`, and
//!    not within `birth_exclusion_radius` of an existing track) starts a
//!    *tentative* track, which is *confirmed* after `confirm_hits` hits. Ids are
//!    assigned once, increasing, and never reused.
//!
//! **Manoeuvres.** By default each track runs an IMM ([`crate::imm`]) of two
//! filters, a steady one (`jerk_density`) and a manoeuvring one
//! (`maneuver_jerk_density`), both constant-velocity models by default
//! (`imm_models`; constant-acceleration modes are available); association,
//! gating and output use the IMM's combined estimate. With `imm = false` a
//! single constant-acceleration filter switches its noise level instead
//! (adjustable process noise, Bar-Shalom et al., *Estimation
//! with Applications to Tracking and Navigation*, Sec. 11.2). A walking person
//! mostly keeps a steady velocity, which a small jerk density `q` estimates
//! with little noise, and sometimes turns, stops or dodges, which a small `q`
//! follows with lag. Each track keeps the fading-memory NIS
//! `eps_k = lambda eps_(k-1) + d_k^2` of its updates; its normalised level
//! `(1 - lambda) eps / 2` is about 1 for a consistent filter. While it exceeds
//! `maneuver_nis_threshold`, the track is predicted with
//! `maneuver_jerk_density` instead of `jerk_density`; at the frame where the
//! level first crosses the threshold, the prediction of that frame is redone
//! with the manoeuvre noise before the update (`P += Q(dt, q_m - q)`, since `Q`
//! is linear in `q`). The model stays the constant-acceleration one; only its
//! noise level changes.
//!
//! **Process noise** (derivation of the defaults). For the white-acceleration
//! model the velocity increment over `T` has the per-axis variance `q T`, so
//! `q = E[dv_x^2] / T` is read off the ground-truth velocity increments over
//! the detector period `T = 0.1 s`. Both synthetic crowds (seeds 101-105,
//! 60 s, 10 walkers) are bimodal: most increments are small and a few are
//! large. Splitting the windows at `|dv| = 0.05 m/s`:
//!
//! | crowd | all windows `q` | steady `q_0` | manoeuvre `q_1` | manoeuvre share | mean run steady / manoeuvre |
//! | --- | --- | --- | --- | --- | --- |
//! | ORCA (0.25 s RVO2 steps) | 0.134 | 1.2e-4 | 1.63 | 8 % | 1.1 s / 0.1 s |
//! | scripted (social force) | 0.025 | 2.6e-3 | 0.066 | 36 % | 2.0 s / 1.1 s |
//!
//! (thresholds 0.02 / 0.1 m/s give `q_0` in 1e-5..8e-3 and `q_1` in
//! 0.04..2.0). The defaults take `q_0 = 1e-3 m^2/s^3` (between the two
//! crowds' steady levels) and `q_1 = 0.75 m^2/s^3`, sojourns `[3, 1] s`: a
//! sweep of the tracking benchmark on the same tuning seeds over
//! `q_1 in {0.5, 0.75, 1}`, `tau in {3, 10} x {0.3, 1}` found the velocity
//! RMSE flat within 0.006 m/s around these values for both crowds, and the
//! manoeuvre mode needs more noise than the scripted crowd's `q_1` because it
//! has to catch up with the lag accumulated before it is switched in
//! (`sicnav-perception/README.md` has the sweep).
//!
//! **Timestamps.** Frames are processed in stamp order through a [`Rewind`]
//! buffer: a frame that arrives late but within `reorder_window` seconds of the
//! newest stamp is inserted and the later frames replayed; an older one is
//! refused with a logged reason. (After a replay, a tentative track may be
//! confirmed a frame earlier or later than reported before; confirmed ids do
//! not change unless the late frame changes an association.)
//!
//! **Delay compensation.** [`Tracker::tracks_at`] projects every confirmed track
//! from the newest frame's stamp to the planner's time with the motion model
//! (mean `F(dt) x`, covariance `F P F^T + Q`), without changing the filter.

use crate::imm::{Imm, ImmParams};
use crate::kalman::{process_noise, CaKalman, MotionModel};
use crate::messages::{parse_detection_frame, DetectionFrame, MessageError};
use crate::rewind::{Applied, Rewind, RewindError};
use serde::{Deserialize, Serialize};
use sicnav_core::nav::HumanObs;

/// Tracker parameters (all times in s, distances in m).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct TrackerConfig {
    /// Detection position standard deviation when a detection does not carry
    /// its own (default 0.05 m).
    pub meas_sigma: f64,
    /// Process-noise density `q_0` of the steady mode (default 0.001): an
    /// acceleration density (m^2/s^3) when that mode is constant-velocity
    /// (`imm_models[0] = cv`, the default), a jerk density (m^2/s^5) when it
    /// is constant-acceleration and for the single filter (`imm = false`).
    /// See "Process noise" in the module docs for the derivation.
    pub jerk_density: f64,
    /// Density `q_1` of the manoeuvre mode (default 0.75, same units rule);
    /// see "Manoeuvres" in the module docs.
    pub maneuver_jerk_density: f64,
    /// Fading factor `lambda` of the averaged NIS (default 0.6).
    pub nis_fading: f64,
    /// A track manoeuvres while its normalised averaged NIS exceeds this
    /// (default 2.0; 1 is the consistent-filter mean).
    pub maneuver_nis_threshold: f64,
    /// Initial velocity standard deviation of a new track (default 1.0 m/s).
    pub init_sigma_v: f64,
    /// Initial acceleration standard deviation of a new track (default 1.0 m/s^2).
    pub init_sigma_a: f64,
    /// Association gate on the Euclidean distance (default 0.5 m: below the
    /// 0.6 m closest distance of two 0.3 m bodies, so a track whose own
    /// detection is missed does not take a neighbour's; walking at 1.5 m/s
    /// moves 0.15 m per 10 Hz frame, which leaves 0.35 m for prediction errors).
    pub gate_distance: f64,
    /// Optional association gate on the normalised innovation squared `d^2`
    /// (default none: the Euclidean gate of aUToTrack only; a chi-square gate
    /// refuses the detections of a track that starts to turn while its
    /// covariance is small, which loses the track).
    pub gate_chi2: Option<f64>,
    /// Use the two-model IMM ([`crate::imm`]) with `jerk_density` and
    /// `maneuver_jerk_density` (default true); `false` selects the NIS-switched
    /// noise level instead (see "Manoeuvres" in the module docs).
    pub imm: bool,
    /// Mean sojourn times of the IMM's steady and manoeuvre modes (default [3, 1] s).
    pub imm_sojourn: [f64; 2],
    /// Motion models of the IMM's steady and manoeuvre modes (default
    /// `[cv, cv]`); with `cv`, that mode's density is an acceleration density
    /// (m^2/s^3), with `ca` a jerk density (m^2/s^5).
    pub imm_models: [MotionModel; 2],
    /// Hits needed to confirm a tentative track (default 3).
    pub confirm_hits: u32,
    /// Consecutive misses that delete a tentative track (default 2).
    pub tentative_max_misses: u32,
    /// Consecutive misses that delete a confirmed track (default 10, 1 s at 10 Hz).
    pub max_misses: u32,
    /// Largest position standard deviation before a track is deleted (default 1.0 m).
    pub max_position_std: f64,
    /// Tracks faster than this are deleted: no person walks or runs at it, and a
    /// coasting constant-acceleration track built from false positives can
    /// (default 3.0 m/s).
    pub max_speed: f64,
    /// Detections below this confidence update tracks but start none (default 0.3).
    pub min_confidence: f64,
    /// No birth within this distance of an existing track (default 0.35 m).
    pub birth_exclusion_radius: f64,
    /// Late frames are re-ordered within this window (default 0.5 s).
    pub reorder_window: f64,
    /// Delay compensation is clamped to this horizon (default 1.0 s).
    pub max_projection: f64,
    /// Body radius reported in [`HumanObs`] (default 0.3 m).
    pub human_radius: f64,
}

impl Default for TrackerConfig {
    fn default() -> Self {
        Self {
            meas_sigma: 0.05,
            jerk_density: 0.001,
            maneuver_jerk_density: 0.75,
            nis_fading: 0.6,
            maneuver_nis_threshold: 2.0,
            init_sigma_v: 1.0,
            init_sigma_a: 1.0,
            gate_distance: 0.5,
            gate_chi2: None,
            imm: true,
            imm_sojourn: [3.0, 1.0],
            imm_models: [MotionModel::Cv; 2],
            confirm_hits: 3,
            tentative_max_misses: 2,
            max_misses: 10,
            max_position_std: 1.0,
            max_speed: 3.0,
            min_confidence: 0.3,
            birth_exclusion_radius: 0.35,
            reorder_window: 0.5,
            max_projection: 1.0,
            human_radius: 0.3,
        }
    }
}

/// A configuration value out of range.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("invalid tracker config: {0}")]
pub struct ConfigError(pub &'static str);

impl TrackerConfig {
    /// The IMM parameters of this configuration.
    pub fn imm_params(&self) -> ImmParams {
        ImmParams {
            q: [self.jerk_density, self.maneuver_jerk_density],
            models: self.imm_models,
            sojourn: self.imm_sojourn,
        }
    }

    /// Checks every parameter (finite, positive where it must be).
    pub fn validate(&self) -> Result<(), ConfigError> {
        let pos = |v: f64| v.is_finite() && v > 0.0;
        if !pos(self.meas_sigma) {
            return Err(ConfigError("meas_sigma must be > 0"));
        }
        if !(self.jerk_density.is_finite()
            && self.jerk_density >= 0.0
            && self.maneuver_jerk_density.is_finite()
            && self.maneuver_jerk_density >= 0.0
            && (self.imm_models[0] != self.imm_models[1]
                || self.maneuver_jerk_density >= self.jerk_density))
        {
            return Err(ConfigError(
                "need finite 0 <= jerk_density <= maneuver_jerk_density (same models)",
            ));
        }
        if !(self.nis_fading.is_finite() && (0.0..1.0).contains(&self.nis_fading)) {
            return Err(ConfigError("nis_fading must be in [0, 1)"));
        }
        if !pos(self.maneuver_nis_threshold) {
            return Err(ConfigError("maneuver_nis_threshold must be > 0"));
        }
        if !pos(self.init_sigma_v) || !pos(self.init_sigma_a) {
            return Err(ConfigError("init_sigma_v and init_sigma_a must be > 0"));
        }
        if !pos(self.gate_distance) || !self.gate_chi2.is_none_or(pos) {
            return Err(ConfigError("gates must be > 0"));
        }
        if self.confirm_hits == 0 || self.max_misses == 0 || self.tentative_max_misses == 0 {
            return Err(ConfigError("hit and miss counts must be >= 1"));
        }
        if !(pos(self.imm_sojourn[0]) && pos(self.imm_sojourn[1])) {
            return Err(ConfigError("imm_sojourn must be > 0"));
        }
        if !pos(self.max_position_std) || !pos(self.max_speed) {
            return Err(ConfigError("max_position_std and max_speed must be > 0"));
        }
        if !(self.min_confidence.is_finite() && (0.0..=1.0).contains(&self.min_confidence)) {
            return Err(ConfigError("min_confidence must be in [0, 1]"));
        }
        if !(self.birth_exclusion_radius.is_finite() && self.birth_exclusion_radius >= 0.0) {
            return Err(ConfigError("birth_exclusion_radius must be >= 0"));
        }
        if !(self.reorder_window.is_finite() && self.reorder_window >= 0.0) {
            return Err(ConfigError("reorder_window must be >= 0"));
        }
        if !(self.max_projection.is_finite() && self.max_projection >= 0.0) {
            return Err(ConfigError("max_projection must be >= 0"));
        }
        if !pos(self.human_radius) {
            return Err(ConfigError("human_radius must be > 0"));
        }
        Ok(())
    }
}

/// Track life-cycle stage.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TrackStatus {
    /// Not yet confirmed (not reported to the planner).
    Tentative,
    /// Confirmed by enough hits.
    Confirmed,
}

/// One track inside the tracker.
#[derive(Clone, Debug, PartialEq)]
struct Track {
    id: u64,
    kf: CaKalman,
    hits: u32,
    misses: u32,
    status: TrackStatus,
    last_update: f64,
    /// Fading-memory sum of the NIS of the updates.
    nis_sum: f64,
    /// The IMM, when configured (`kf` then holds its combined estimate).
    imm: Option<Imm>,
}

impl Track {
    /// The normalised averaged NIS `(1 - lambda) eps / 2` (1 for a consistent filter).
    fn nis_level(&self, cfg: &TrackerConfig) -> f64 {
        self.nis_sum * (1.0 - cfg.nis_fading) / 2.0
    }

    /// The jerk density of the next prediction.
    fn q(&self, cfg: &TrackerConfig) -> f64 {
        if let Some(imm) = &self.imm {
            return imm.mu[0] * cfg.jerk_density + imm.mu[1] * cfg.maneuver_jerk_density;
        }
        if self.nis_level(cfg) > cfg.maneuver_nis_threshold {
            cfg.maneuver_jerk_density
        } else {
            cfg.jerk_density
        }
    }
}

/// The tracker's state at one stamp (what the rewind buffer snapshots).
#[derive(Clone, Debug, PartialEq)]
struct TrackerState {
    time: Option<f64>,
    tracks: Vec<Track>,
    next_id: u64,
}

/// A track as reported to users.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrackEstimate {
    /// Stable id.
    pub id: u64,
    /// Time of this estimate (s).
    pub stamp: f64,
    /// Position (m).
    pub position: [f64; 2],
    /// Velocity (m/s).
    pub velocity: [f64; 2],
    /// Acceleration (m/s^2).
    pub acceleration: [f64; 2],
    /// Position covariance (m^2).
    pub position_cov: [[f64; 2]; 2],
    /// Stamp of the last detection that updated the track (s).
    pub last_update: f64,
    /// Hits so far.
    pub hits: u32,
    /// Life-cycle stage.
    pub status: TrackStatus,
    /// Body radius (m), from the config.
    pub radius: f64,
}

impl From<&TrackEstimate> for HumanObs {
    fn from(t: &TrackEstimate) -> Self {
        HumanObs {
            id: t.id,
            position: t.position,
            velocity: t.velocity,
            radius: t.radius,
        }
    }
}

impl From<TrackEstimate> for HumanObs {
    fn from(t: TrackEstimate) -> Self {
        HumanObs::from(&t)
    }
}

/// Why a frame was refused (the tracker state is unchanged).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum TrackerError {
    /// The message is malformed or has invalid values.
    #[error(transparent)]
    Message(#[from] MessageError),
    /// The frame is older than the re-ordering window.
    #[error("stale frame: {0}")]
    Stale(#[from] RewindError),
}

/// What happened to one accepted frame.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FrameReport {
    /// `(track id, detection index)` of every association of this frame, in
    /// association order.
    pub assignments: Vec<(u64, usize)>,
    /// Ids of tracks born from this frame.
    pub born: Vec<u64>,
    /// Ids of tracks deleted at this frame.
    pub died: Vec<u64>,
    /// Number of later frames replayed because this one arrived late.
    pub replayed: usize,
}

/// The tracker (see the module docs).
#[derive(Clone, Debug)]
pub struct Tracker {
    cfg: TrackerConfig,
    buf: Rewind<TrackerState, DetectionFrame>,
    rejected: usize,
}

impl Tracker {
    /// A tracker with a validated configuration.
    pub fn new(cfg: TrackerConfig) -> Result<Self, ConfigError> {
        cfg.validate()?;
        let s = TrackerState {
            time: None,
            tracks: Vec::new(),
            next_id: 1,
        };
        Ok(Self {
            cfg,
            buf: Rewind::new(s, cfg.reorder_window),
            rejected: 0,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &TrackerConfig {
        &self.cfg
    }

    /// Frames refused so far.
    pub fn rejected_frames(&self) -> usize {
        self.rejected
    }

    /// Stamp of the newest processed frame.
    pub fn time(&self) -> Option<f64> {
        self.buf.state().time
    }

    /// Parses a JSON [`DetectionFrame`] and processes it.
    pub fn process_json(&mut self, bytes: &[u8]) -> Result<FrameReport, TrackerError> {
        match parse_detection_frame(bytes) {
            Ok(f) => self.process(&f),
            Err(e) => {
                self.rejected += 1;
                log::warn!("tracker: frame refused: {e}");
                Err(e.into())
            }
        }
    }

    /// Processes one detection frame (validated first; refused frames are
    /// logged with their reason and leave the state unchanged). An empty frame
    /// is valid: every track counts a miss.
    pub fn process(&mut self, frame: &DetectionFrame) -> Result<FrameReport, TrackerError> {
        if let Err(e) = frame.validate() {
            self.rejected += 1;
            log::warn!("tracker: frame refused: {e}");
            return Err(e.into());
        }
        let cfg = self.cfg;
        let mut report: Option<FrameReport> = None;
        let res = self.buf.insert(frame.stamp, frame.clone(), |s, t, f| {
            let r = step(&cfg, s, t, f);
            if report.is_none() {
                report = Some(r);
            }
        });
        match res {
            Ok(applied) => {
                let mut r = report.unwrap_or_default();
                if let Applied::Replayed(n) = applied {
                    r.replayed = n;
                    log::debug!("tracker: late frame at {:.3} s, replayed {n}", frame.stamp);
                }
                Ok(r)
            }
            Err(e) => {
                self.rejected += 1;
                log::warn!("tracker: frame refused: {e}");
                Err(e.into())
            }
        }
    }

    /// Every track (tentative too) at the newest frame's stamp.
    pub fn all_tracks(&self) -> Vec<TrackEstimate> {
        let s = self.buf.state();
        let t = s.time.unwrap_or(0.0);
        s.tracks
            .iter()
            .map(|tr| estimate(tr, &tr.kf, t, self.cfg.human_radius))
            .collect()
    }

    /// Confirmed tracks at the newest frame's stamp (no projection).
    pub fn tracks(&self) -> Vec<TrackEstimate> {
        self.all_tracks()
            .into_iter()
            .filter(|t| t.status == TrackStatus::Confirmed)
            .collect()
    }

    /// Confirmed tracks projected to time `t` (delay compensation). The
    /// projection `t - stamp` is clamped to `[0, max_projection]`.
    pub fn tracks_at(&self, t: f64) -> Vec<TrackEstimate> {
        let s = self.buf.state();
        let Some(now) = s.time else {
            return Vec::new();
        };
        let t = if t.is_finite() { t } else { now };
        let dt = (t - now).clamp(0.0, self.cfg.max_projection);
        s.tracks
            .iter()
            .filter(|tr| tr.status == TrackStatus::Confirmed)
            .map(|tr| {
                let kf = match &tr.imm {
                    Some(imm) => imm.predicted(dt, &self.cfg.imm_params()),
                    None => tr.kf.predicted(dt, tr.q(&self.cfg)),
                };
                estimate(tr, &kf, now + dt, self.cfg.human_radius)
            })
            .collect()
    }

    /// The planner's view at time `t`: [`Tracker::tracks_at`] as [`HumanObs`].
    pub fn human_obs_at(&self, t: f64) -> Vec<HumanObs> {
        self.tracks_at(t).iter().map(HumanObs::from).collect()
    }
}

fn estimate(tr: &Track, kf: &CaKalman, stamp: f64, radius: f64) -> TrackEstimate {
    TrackEstimate {
        id: tr.id,
        stamp,
        position: kf.position(),
        velocity: kf.velocity(),
        acceleration: kf.acceleration(),
        position_cov: [[kf.p[(0, 0)], kf.p[(0, 1)]], [kf.p[(1, 0)], kf.p[(1, 1)]]],
        last_update: tr.last_update,
        hits: tr.hits,
        status: tr.status,
        radius,
    }
}

/// Greedy assignment: candidate pairs `(distance, track id, track index,
/// detection index)` taken in sorted order. Pure and deterministic.
pub fn greedy_assign(
    mut pairs: Vec<(f64, u64, usize, usize)>,
    track_taken: &mut [bool],
    det_taken: &mut [bool],
) -> Vec<(usize, usize)> {
    pairs.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)).then(a.3.cmp(&b.3)));
    let mut out = Vec::new();
    for (_, _, ti, di) in pairs {
        if !track_taken[ti] && !det_taken[di] {
            track_taken[ti] = true;
            det_taken[di] = true;
            out.push((ti, di));
        }
    }
    out
}

/// One tracker step at stamp `t` (the rewind buffer's `apply`).
fn step(cfg: &TrackerConfig, s: &mut TrackerState, t: f64, f: &DetectionFrame) -> FrameReport {
    let dt = s.time.map_or(0.0, |t0| (t - t0).max(0.0));
    s.time = Some(s.time.map_or(t, |t0| t0.max(t)));
    let imm_params = cfg.imm_params();
    for tr in &mut s.tracks {
        if let Some(imm) = &mut tr.imm {
            imm.predict(dt, &imm_params);
            tr.kf = imm.combined();
        } else {
            let q = tr.q(cfg);
            tr.kf.predict(dt, q);
        }
    }
    let sigma_of = |i: usize| f.detections[i].sigma.unwrap_or(cfg.meas_sigma);
    let mut track_taken = vec![false; s.tracks.len()];
    let mut det_taken = vec![false; f.detections.len()];
    let mut assignments = Vec::new();
    for stage in [TrackStatus::Confirmed, TrackStatus::Tentative] {
        let mut pairs = Vec::new();
        for (ti, tr) in s.tracks.iter().enumerate() {
            if tr.status != stage {
                continue;
            }
            let p = tr.kf.position();
            for (di, d) in f.detections.iter().enumerate() {
                let dist = ((p[0] - d.position[0]).powi(2) + (p[1] - d.position[1]).powi(2)).sqrt();
                if dist < cfg.gate_distance
                    && cfg
                        .gate_chi2
                        .is_none_or(|g| tr.kf.mahalanobis2(d.position, sigma_of(di)) < g)
                {
                    pairs.push((dist, tr.id, ti, di));
                }
            }
        }
        assignments.extend(greedy_assign(pairs, &mut track_taken, &mut det_taken));
    }
    let mut report = FrameReport::default();
    for &(ti, di) in &assignments {
        let tr = &mut s.tracks[ti];
        let nis = tr.kf.mahalanobis2(f.detections[di].position, sigma_of(di));
        let was_quiet = tr.imm.is_none() && tr.q(cfg) < cfg.maneuver_jerk_density;
        tr.nis_sum = cfg.nis_fading * tr.nis_sum + nis.min(1e6);
        if was_quiet && dt > 0.0 && tr.q(cfg) >= cfg.maneuver_jerk_density && tr.imm.is_none() {
            // Manoeuvre onset: redo this prediction with the manoeuvre noise
            // (Q is linear in q, so that adds Q(dt, q_m - q)).
            tr.kf.p += process_noise(dt, cfg.maneuver_jerk_density - cfg.jerk_density);
        }
        let updated = match &mut tr.imm {
            Some(imm) => {
                let ok = imm.update(f.detections[di].position, sigma_of(di));
                if ok {
                    tr.kf = imm.combined();
                }
                ok
            }
            None => tr.kf.update(f.detections[di].position, sigma_of(di)),
        };
        if updated {
            tr.hits += 1;
            tr.misses = 0;
            tr.last_update = t;
            if tr.status == TrackStatus::Tentative && tr.hits >= cfg.confirm_hits {
                tr.status = TrackStatus::Confirmed;
            }
            report.assignments.push((tr.id, di));
        } else {
            track_taken[ti] = false;
        }
    }
    for (ti, tr) in s.tracks.iter_mut().enumerate() {
        if !track_taken[ti] {
            tr.misses += 1;
        }
    }
    s.tracks.retain(|tr| {
        let limit = match tr.status {
            TrackStatus::Tentative => cfg.tentative_max_misses,
            TrackStatus::Confirmed => cfg.max_misses,
        };
        let std = tr.kf.position_std_max();
        let v = tr.kf.velocity();
        let speed = v[0].hypot(v[1]);
        let dead = tr.misses >= limit
            || std.is_nan()
            || std > cfg.max_position_std
            || speed.is_nan()
            || speed > cfg.max_speed;
        if dead {
            report.died.push(tr.id);
        }
        !dead
    });
    for (di, d) in f.detections.iter().enumerate() {
        if det_taken[di] || d.confidence < cfg.min_confidence {
            continue;
        }
        let near = s.tracks.iter().any(|tr| {
            let p = tr.kf.position();
            (p[0] - d.position[0]).hypot(p[1] - d.position[1]) < cfg.birth_exclusion_radius
        });
        if near {
            continue;
        }
        let id = s.next_id;
        s.next_id += 1;
        let kf = CaKalman::new(d.position, sigma_of(di), cfg.init_sigma_v, cfg.init_sigma_a);
        let imm = cfg.imm.then(|| Imm::new(kf.clone()));
        let status = if cfg.confirm_hits <= 1 {
            TrackStatus::Confirmed
        } else {
            TrackStatus::Tentative
        };
        s.tracks.push(Track {
            id,
            kf,
            hits: 1,
            misses: 0,
            status,
            last_update: t,
            nis_sum: 0.0,
            imm,
        });
        report.born.push(id);
    }
    report
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::messages::Detection2D;
    use proptest::prelude::*;

    fn frame(t: f64, pts: &[[f64; 2]]) -> DetectionFrame {
        DetectionFrame {
            stamp: t,
            detections: pts
                .iter()
                .map(|&p| Detection2D {
                    position: p,
                    confidence: 0.9,
                    sigma: None,
                })
                .collect(),
        }
    }

    #[test]
    fn confirms_after_n_hits_and_dies_after_m_misses() {
        let cfg = TrackerConfig::default();
        let mut tr = Tracker::new(cfg).unwrap();
        for k in 0..3 {
            let t = k as f64 * 0.1;
            tr.process(&frame(t, &[[1.0 + 0.1 * t, 0.0]])).unwrap();
            assert_eq!(tr.tracks().len(), usize::from(k == 2), "frame {k}");
        }
        let id = tr.tracks()[0].id;
        for k in 3..12 {
            tr.process(&frame(k as f64 * 0.1, &[])).unwrap();
            assert_eq!(tr.tracks().len(), 1);
        }
        let r = tr.process(&frame(1.2, &[])).unwrap();
        assert_eq!(r.died, vec![id]);
        assert!(tr.tracks().is_empty());
    }

    #[test]
    fn bad_frames_are_refused_and_state_kept() {
        let mut tr = Tracker::new(TrackerConfig::default()).unwrap();
        tr.process(&frame(1.0, &[[0.0, 0.0]])).unwrap();
        let before = tr.all_tracks();
        assert!(tr.process(&frame(f64::NAN, &[])).is_err());
        assert!(tr.process(&frame(-1.0, &[])).is_err());
        assert!(tr.process(&frame(2.0, &[[f64::INFINITY, 0.0]])).is_err());
        assert!(matches!(
            tr.process(&frame(0.1, &[])),
            Err(TrackerError::Stale(_))
        ));
        assert!(tr.process_json(b"{not json").is_err());
        assert_eq!(tr.rejected_frames(), 5);
        assert_eq!(tr.all_tracks(), before);
        assert_eq!(tr.time(), Some(1.0));
    }

    #[test]
    fn out_of_order_frames_equal_in_order() {
        let frames: Vec<DetectionFrame> = (0..10)
            .map(|k| {
                let t = k as f64 * 0.1;
                frame(t, &[[t, 0.0], [0.0, 2.0 - 0.5 * t]])
            })
            .collect();
        let mut a = Tracker::new(TrackerConfig::default()).unwrap();
        for f in &frames {
            a.process(f).unwrap();
        }
        let mut b = Tracker::new(TrackerConfig::default()).unwrap();
        for i in [0, 2, 1, 3, 5, 4, 6, 9, 7, 8] {
            b.process(&frames[i]).unwrap();
        }
        assert_eq!(a.all_tracks(), b.all_tracks());
    }

    #[test]
    fn delay_compensation_extrapolates() {
        let mut tr = Tracker::new(TrackerConfig::default()).unwrap();
        for k in 0..30 {
            let t = k as f64 * 0.1;
            tr.process(&frame(t, &[[1.2 * t, 0.0]])).unwrap();
        }
        let now = tr.tracks()[0];
        let ahead = tr.tracks_at(2.9 + 0.3)[0];
        assert!((now.velocity[0] - 1.2).abs() < 0.05, "{now:?}");
        assert!((ahead.position[0] - 1.2 * 3.2).abs() < 0.03, "{ahead:?}");
        assert!((ahead.stamp - 3.2).abs() < 1e-12);
        let h: Vec<HumanObs> = tr.human_obs_at(3.2);
        assert_eq!(h[0].id, now.id);
        assert_eq!(h[0].radius, 0.3);
    }

    #[test]
    fn invalid_config_is_refused() {
        let c = TrackerConfig {
            meas_sigma: -1.0,
            ..Default::default()
        };
        assert!(Tracker::new(c).is_err());
        let c = TrackerConfig {
            gate_distance: f64::NAN,
            ..Default::default()
        };
        assert!(Tracker::new(c).is_err());
    }

    fn arb_frames() -> impl Strategy<Value = Vec<Vec<(f64, f64)>>> {
        proptest::collection::vec(
            proptest::collection::vec((-3.0f64..3.0, -3.0f64..3.0), 0..8),
            1..25,
        )
    }

    fn run(frames: &[Vec<(f64, f64)>]) -> (Vec<FrameReport>, Vec<TrackEstimate>) {
        let mut tr = Tracker::new(TrackerConfig {
            gate_distance: 2.0,
            ..Default::default()
        })
        .unwrap();
        let mut reps = Vec::new();
        for (k, f) in frames.iter().enumerate() {
            let pts: Vec<[f64; 2]> = f.iter().map(|&(x, y)| [x, y]).collect();
            reps.push(tr.process(&frame(k as f64 * 0.1, &pts)).unwrap());
        }
        (reps, tr.all_tracks())
    }

    proptest! {
        /// A track never gets two detections in one frame, a detection never
        /// feeds two tracks, and ids are never reused.
        #[test]
        fn at_most_one_detection_per_track_per_frame(frames in arb_frames()) {
            let (reps, _) = run(&frames);
            let mut seen_born = std::collections::BTreeSet::new();
            for r in &reps {
                let mut ids: Vec<u64> = r.assignments.iter().map(|a| a.0).collect();
                let mut dets: Vec<usize> = r.assignments.iter().map(|a| a.1).collect();
                let (n1, n2) = (ids.len(), dets.len());
                ids.sort_unstable(); ids.dedup();
                dets.sort_unstable(); dets.dedup();
                prop_assert_eq!(ids.len(), n1);
                prop_assert_eq!(dets.len(), n2);
                for b in &r.born { prop_assert!(seen_born.insert(*b)); }
            }
        }

        /// Association is deterministic: the same input gives the same output.
        #[test]
        fn association_is_deterministic(frames in arb_frames()) {
            prop_assert_eq!(run(&frames), run(&frames));
        }

        /// Arbitrary values (NaN, inf, negative stamps) never panic the tracker.
        #[test]
        fn arbitrary_values_never_panic(vals in proptest::collection::vec((any::<f64>(), any::<f64>(), any::<f64>(), any::<f64>()), 0..40)) {
            let mut tr = Tracker::new(TrackerConfig::default()).unwrap();
            for (t, x, y, c) in vals {
                let f = DetectionFrame { stamp: t, detections: vec![Detection2D { position: [x, y], confidence: c, sigma: None }] };
                let _ = tr.process(&f);
                for e in tr.tracks_at(t) {
                    prop_assert!(e.position.iter().all(|v| v.is_finite()));
                }
            }
        }
    }
}
