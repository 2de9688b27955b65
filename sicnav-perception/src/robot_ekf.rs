//! The robot state EKF: SLAM poses + wheel odometry -> the MPC's 7-state.
//!
//! State `s = (x, y, theta, v, omega, v_dot, omega_dot)` (the
//! [`sicnav_core::nav::RobotState`] order). Motion model over a step `dt`
//! (sub-stepped to at most `max_substep`):
//!
//! ```text
//! d      = v dt + v_dot dt^2 / 2
//! x'     = x + d cos(theta + omega dt / 2)
//! y'     = y + d sin(theta + omega dt / 2)
//! theta' = theta + omega dt + omega_dot dt^2 / 2
//! v'     = v + v_dot dt,      omega' = omega + omega_dot dt
//! v_dot', omega_dot' = v_dot, omega_dot   (driven by white jerk)
//! ```
//!
//! Process noise: white jerk of densities `q_v_jerk` on `(v, v_dot)` and
//! `q_omega_jerk` on `(omega, omega_dot)` (the integrated-white-noise block
//! `q [dt^3/3 dt^2/2; dt^2/2 dt]`), plus small random walks `q_pos`, `q_theta`
//! on the pose for model error (slip). The covariance is propagated with the
//! Jacobian of the model.
//!
//! Measurements:
//! * SLAM pose `z = (x, y, theta)`, `R = diag(s_xy^2, s_xy^2, s_th^2)`, with the
//!   heading innovation wrapped to `(-pi, pi]`;
//! * wheel odometry `z = (v, omega)`, `R = diag(s_v^2, s_w^2)`.
//!
//! **Pose gating.** A pose whose normalised innovation
//! `d^2 = nu^T S^-1 nu` exceeds `pose_gate_chi2` (default 16.27 =
//! chi2(3 dof, 0.999)) is not fused. **Persistent jumps** (a loop closure moves
//! the map frame): gated poses whose innovations agree with one another (within
//! `jump_consistency_xy` m and `jump_consistency_theta` rad of the previous gated
//! innovation) are counted; after `reanchor_after` consistent gated poses the
//! filter *re-anchors*: the pose is reset to the newest measured pose with
//! covariance `R`, the velocities and accelerations (and their covariance) are
//! kept, so the speed estimate does not jump. After `max_gated_in_row` gated
//! poses in a row of any kind, the filter re-anchors as well (it may be the
//! filter that is wrong). A single outlier or a short burst is therefore
//! rejected, a lasting map correction is absorbed after a few poses.
//!
//! **Timestamps.** Messages go through a [`Rewind`] buffer: late messages
//! (SLAM poses typically are older than the newest odometry) are applied in
//! stamp order within `reorder_window`; older ones, non-finite values and
//! negative stamps are refused with a logged reason.

use crate::rewind::{Rewind, RewindError};
use nalgebra::{SMatrix, SVector};
use serde::{Deserialize, Serialize};
use sicnav_core::nav::RobotState;
use std::f64::consts::PI;

type M7 = SMatrix<f64, 7, 7>;
type V7 = SVector<f64, 7>;

/// EKF parameters (SI units).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct EkfConfig {
    /// SLAM position standard deviation (default 0.03 m).
    pub pose_sigma_xy: f64,
    /// SLAM heading standard deviation (default 0.02 rad).
    pub pose_sigma_theta: f64,
    /// Odometry speed standard deviation (default 0.03 m/s).
    pub odom_sigma_v: f64,
    /// Odometry angular-rate standard deviation (default 0.03 rad/s).
    pub odom_sigma_omega: f64,
    /// Jerk density on the speed (default 1.0 m^2/s^5).
    pub q_v_jerk: f64,
    /// Jerk density on the angular rate (default 1.0 rad^2/s^5).
    pub q_omega_jerk: f64,
    /// Position random walk (default 1e-3 m^2/s).
    pub q_pos: f64,
    /// Heading random walk (default 1e-4 rad^2/s).
    pub q_theta: f64,
    /// Pose gate on `d^2` (default 16.27 = chi2(3, 0.999)).
    pub pose_gate_chi2: f64,
    /// Consistent gated poses that trigger a re-anchor (default 3).
    pub reanchor_after: u32,
    /// Translation agreement of consecutive gated innovations (default 0.15 m).
    pub jump_consistency_xy: f64,
    /// Heading agreement of consecutive gated innovations (default 0.1 rad).
    pub jump_consistency_theta: f64,
    /// Gated poses in a row after which the filter re-anchors anyway (default 10).
    pub max_gated_in_row: u32,
    /// Late messages are re-ordered within this window (default 0.5 s).
    pub reorder_window: f64,
    /// Largest integration sub-step (default 0.02 s).
    pub max_substep: f64,
    /// Projection to the planner's time is clamped to this (default 0.5 s).
    pub max_projection: f64,
}

impl Default for EkfConfig {
    fn default() -> Self {
        Self {
            pose_sigma_xy: 0.03,
            pose_sigma_theta: 0.02,
            odom_sigma_v: 0.03,
            odom_sigma_omega: 0.03,
            q_v_jerk: 1.0,
            q_omega_jerk: 1.0,
            q_pos: 1e-3,
            q_theta: 1e-4,
            pose_gate_chi2: 16.27,
            reanchor_after: 3,
            jump_consistency_xy: 0.15,
            jump_consistency_theta: 0.1,
            max_gated_in_row: 10,
            reorder_window: 0.5,
            max_substep: 0.02,
            max_projection: 0.5,
        }
    }
}

impl EkfConfig {
    /// Checks that every parameter is finite and positive (counts >= 1).
    pub fn validate(&self) -> Result<(), EkfError> {
        let vals = [
            self.pose_sigma_xy,
            self.pose_sigma_theta,
            self.odom_sigma_v,
            self.odom_sigma_omega,
            self.q_v_jerk,
            self.q_omega_jerk,
            self.q_pos,
            self.q_theta,
            self.pose_gate_chi2,
            self.jump_consistency_xy,
            self.jump_consistency_theta,
            self.max_substep,
        ];
        if vals.iter().any(|v| !(v.is_finite() && *v > 0.0)) {
            return Err(EkfError::Config(
                "noise, gate and step parameters must be > 0",
            ));
        }
        if self.reanchor_after == 0 || self.max_gated_in_row == 0 {
            return Err(EkfError::Config("re-anchor counts must be >= 1"));
        }
        let nonneg = |v: f64| v.is_finite() && v >= 0.0;
        if !(nonneg(self.reorder_window) && nonneg(self.max_projection)) {
            return Err(EkfError::Config("windows must be >= 0"));
        }
        Ok(())
    }
}

/// Why a message was refused.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum EkfError {
    /// A value is not finite.
    #[error("non-finite value in `{0}`")]
    NonFinite(&'static str),
    /// A negative stamp.
    #[error("negative stamp {0}")]
    NegativeStamp(f64),
    /// Older than the re-ordering window.
    #[error("stale message: {0}")]
    Stale(#[from] RewindError),
    /// Invalid configuration.
    #[error("invalid EKF config: {0}")]
    Config(&'static str),
}

/// A message to the EKF.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EkfMsg {
    /// SLAM pose `[x, y, theta]`.
    Pose([f64; 3]),
    /// Wheel odometry `[v, omega]`.
    Odom([f64; 2]),
}

/// What the filter did with a pose.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PoseOutcome {
    /// Fused.
    Fused,
    /// Refused by the gate (value: `d^2`).
    Gated(f64),
    /// The pose reset the filter's pose (first pose, or a persistent jump).
    Reanchored,
}

/// Counters of the filter's decisions.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct EkfStats {
    /// Poses fused.
    pub fused: usize,
    /// Poses gated.
    pub gated: usize,
    /// Re-anchors (the first pose included).
    pub reanchors: usize,
    /// Odometry messages fused.
    pub odom: usize,
}

#[derive(Clone, Debug, PartialEq)]
struct EkfState {
    time: Option<f64>,
    x: V7,
    p: M7,
    initialized: bool,
    gated_row: u32,
    consistent: u32,
    last_gated_nu: Option<[f64; 3]>,
    stats: EkfStats,
    last_outcome: Option<PoseOutcome>,
}

/// The robot state EKF (see the module docs).
#[derive(Clone, Debug)]
pub struct RobotEkf {
    cfg: EkfConfig,
    buf: Rewind<EkfState, EkfMsg>,
    refused: usize,
}

/// Wraps an angle to `(-pi, pi]`.
pub fn wrap_angle(a: f64) -> f64 {
    let w = (a + PI).rem_euclid(2.0 * PI) - PI;
    if w <= -PI {
        w + 2.0 * PI
    } else {
        w
    }
}

impl RobotEkf {
    /// A filter with a validated configuration; the pose is unknown until the
    /// first SLAM pose.
    pub fn new(cfg: EkfConfig) -> Result<Self, EkfError> {
        cfg.validate()?;
        let p = M7::from_diagonal(&V7::from_row_slice(&[
            1e4,
            1e4,
            PI * PI,
            1.0,
            1.0,
            1.0,
            1.0,
        ]));
        let s = EkfState {
            time: None,
            x: V7::zeros(),
            p,
            initialized: false,
            gated_row: 0,
            consistent: 0,
            last_gated_nu: None,
            stats: EkfStats::default(),
            last_outcome: None,
        };
        Ok(Self {
            cfg,
            buf: Rewind::new(s, cfg.reorder_window),
            refused: 0,
        })
    }

    /// Whether a pose has been received.
    pub fn is_initialized(&self) -> bool {
        self.buf.state().initialized
    }

    /// Counters of fused, gated and re-anchored poses.
    pub fn stats(&self) -> EkfStats {
        self.buf.state().stats
    }

    /// Messages refused so far.
    pub fn refused(&self) -> usize {
        self.refused
    }

    /// Stamp of the newest applied message.
    pub fn time(&self) -> Option<f64> {
        self.buf.state().time
    }

    /// Feeds a SLAM pose measured at `stamp`. Returns what was done with it
    /// (for a late pose: its outcome when it was inserted).
    pub fn push_pose(&mut self, stamp: f64, pose: [f64; 3]) -> Result<PoseOutcome, EkfError> {
        if !pose.iter().all(|v| v.is_finite()) {
            return self.refuse(EkfError::NonFinite("pose"));
        }
        self.push(stamp, EkfMsg::Pose(pose))
            .map(|o| o.unwrap_or(PoseOutcome::Fused))
    }

    /// Feeds wheel odometry `(v, omega)` measured at `stamp`.
    pub fn push_odom(&mut self, stamp: f64, v: f64, omega: f64) -> Result<(), EkfError> {
        if !(v.is_finite() && omega.is_finite()) {
            return self.refuse(EkfError::NonFinite("odometry"));
        }
        self.push(stamp, EkfMsg::Odom([v, omega])).map(|_| ())
    }

    fn refuse<T>(&mut self, e: EkfError) -> Result<T, EkfError> {
        self.refused += 1;
        log::warn!("robot EKF: message refused: {e}");
        Err(e)
    }

    fn push(&mut self, stamp: f64, msg: EkfMsg) -> Result<Option<PoseOutcome>, EkfError> {
        if !stamp.is_finite() {
            return self.refuse(EkfError::NonFinite("stamp"));
        }
        if stamp < 0.0 {
            return self.refuse(EkfError::NegativeStamp(stamp));
        }
        let cfg = self.cfg;
        let mut first: Option<Option<PoseOutcome>> = None;
        let r = self.buf.insert(stamp, msg, |s, t, m| {
            apply(&cfg, s, t, m);
            if first.is_none() {
                first = Some(s.last_outcome);
            }
        });
        match r {
            Ok(_) => {
                let o = first.flatten();
                if let Some(PoseOutcome::Gated(d2)) = o {
                    log::info!("robot EKF: pose at {stamp:.3} s gated (d^2 = {d2:.1})");
                }
                Ok(o)
            }
            Err(e) => self.refuse(e.into()),
        }
    }

    /// The estimate at the newest stamp.
    pub fn state(&self) -> RobotState {
        to_state(&self.buf.state().x)
    }

    /// The covariance at the newest stamp (row-major 7 x 7).
    pub fn covariance(&self) -> [[f64; 7]; 7] {
        let p = &self.buf.state().p;
        std::array::from_fn(|i| std::array::from_fn(|j| p[(i, j)]))
    }

    /// The estimate projected to time `t` with the motion model (delay
    /// compensation), the projection clamped to `[0, max_projection]`. Before
    /// the first SLAM pose ([`RobotEkf::is_initialized`] false) the pose part
    /// is meaningless (zero with a huge covariance); only `v`, `omega` from
    /// odometry are informative then.
    pub fn state_at(&self, t: f64) -> RobotState {
        let s = self.buf.state();
        let Some(now) = s.time else {
            return to_state(&s.x);
        };
        let dt = if t.is_finite() {
            (t - now).clamp(0.0, self.cfg.max_projection)
        } else {
            0.0
        };
        let mut c = s.clone();
        predict(&self.cfg, &mut c, dt);
        to_state(&c.x)
    }
}

fn to_state(x: &V7) -> RobotState {
    RobotState {
        x: x[0],
        y: x[1],
        theta: wrap_angle(x[2]),
        v: x[3],
        omega: x[4],
        v_dot: x[5],
        omega_dot: x[6],
    }
}

/// One sub-step of the motion model and its Jacobian.
fn model(x: &V7, dt: f64) -> (V7, M7) {
    let (th, v, w, a, al) = (x[2], x[3], x[4], x[5], x[6]);
    let d = v * dt + 0.5 * a * dt * dt;
    let thm = th + 0.5 * w * dt;
    let (s, c) = thm.sin_cos();
    let mut n = *x;
    n[0] += d * c;
    n[1] += d * s;
    n[2] += w * dt + 0.5 * al * dt * dt;
    n[3] += a * dt;
    n[4] += al * dt;
    let mut f = M7::identity();
    f[(0, 2)] = -d * s;
    f[(0, 3)] = dt * c;
    f[(0, 4)] = -d * s * 0.5 * dt;
    f[(0, 5)] = 0.5 * dt * dt * c;
    f[(1, 2)] = d * c;
    f[(1, 3)] = dt * s;
    f[(1, 4)] = d * c * 0.5 * dt;
    f[(1, 5)] = 0.5 * dt * dt * s;
    f[(2, 4)] = dt;
    f[(2, 6)] = 0.5 * dt * dt;
    f[(3, 5)] = dt;
    f[(4, 6)] = dt;
    (n, f)
}

fn process_noise(cfg: &EkfConfig, dt: f64) -> M7 {
    let mut q = M7::zeros();
    q[(0, 0)] = cfg.q_pos * dt;
    q[(1, 1)] = cfg.q_pos * dt;
    q[(2, 2)] = cfg.q_theta * dt;
    for (i, j, qq) in [(3usize, 5usize, cfg.q_v_jerk), (4, 6, cfg.q_omega_jerk)] {
        q[(i, i)] = qq * dt.powi(3) / 3.0;
        q[(i, j)] = qq * dt * dt / 2.0;
        q[(j, i)] = qq * dt * dt / 2.0;
        q[(j, j)] = qq * dt;
    }
    q
}

fn predict(cfg: &EkfConfig, s: &mut EkfState, dt: f64) {
    if dt <= 0.0 {
        return;
    }
    let n = (dt / cfg.max_substep).ceil().clamp(1.0, 10_000.0) as usize;
    let h = dt / n as f64;
    for _ in 0..n {
        let (x, f) = model(&s.x, h);
        s.x = x;
        s.p = f * s.p * f.transpose() + process_noise(cfg, h);
    }
    s.p = (s.p + s.p.transpose()) * 0.5;
}

/// Generic EKF update of a linear measurement of rows `idx` of the state.
/// Returns `false` and leaves the state if `S` is singular or the result is not finite.
fn update<const N: usize>(
    s: &mut EkfState,
    idx: [usize; N],
    nu: SVector<f64, N>,
    r: [f64; N],
) -> bool {
    let mut h = SMatrix::<f64, N, 7>::zeros();
    for (row, &i) in idx.iter().enumerate() {
        h[(row, i)] = 1.0;
    }
    let rm = SMatrix::<f64, N, N>::from_diagonal(&SVector::<f64, N>::from_row_slice(&r));
    let sm = h * s.p * h.transpose() + rm;
    let Some(si) = sm.try_inverse() else {
        return false;
    };
    let k = s.p * h.transpose() * si;
    let x = s.x + k * nu;
    let ikh = M7::identity() - k * h;
    let p = ikh * s.p * ikh.transpose() + k * rm * k.transpose();
    if !(x.iter().all(|v| v.is_finite()) && p.iter().all(|v| v.is_finite())) {
        return false;
    }
    s.x = x;
    s.p = (p + p.transpose()) * 0.5;
    true
}

fn reanchor(cfg: &EkfConfig, s: &mut EkfState, z: [f64; 3]) {
    s.x[0] = z[0];
    s.x[1] = z[1];
    s.x[2] = z[2];
    for i in 0..3 {
        for j in 0..7 {
            s.p[(i, j)] = 0.0;
            s.p[(j, i)] = 0.0;
        }
    }
    s.p[(0, 0)] = cfg.pose_sigma_xy.powi(2);
    s.p[(1, 1)] = cfg.pose_sigma_xy.powi(2);
    s.p[(2, 2)] = cfg.pose_sigma_theta.powi(2);
    s.initialized = true;
    s.gated_row = 0;
    s.consistent = 0;
    s.last_gated_nu = None;
    s.stats.reanchors += 1;
    s.last_outcome = Some(PoseOutcome::Reanchored);
}

fn apply(cfg: &EkfConfig, s: &mut EkfState, t: f64, m: &EkfMsg) {
    let dt = s.time.map_or(0.0, |t0| (t - t0).max(0.0));
    s.time = Some(s.time.map_or(t, |t0| t0.max(t)));
    predict(cfg, s, dt);
    s.x[2] = wrap_angle(s.x[2]);
    s.last_outcome = None;
    match *m {
        EkfMsg::Odom([v, w]) => {
            let nu = SVector::<f64, 2>::new(v - s.x[3], w - s.x[4]);
            if update(
                s,
                [3, 4],
                nu,
                [cfg.odom_sigma_v.powi(2), cfg.odom_sigma_omega.powi(2)],
            ) {
                s.stats.odom += 1;
            }
        }
        EkfMsg::Pose(z) => {
            if !s.initialized {
                reanchor(cfg, s, z);
                return;
            }
            let nu =
                SVector::<f64, 3>::new(z[0] - s.x[0], z[1] - s.x[1], wrap_angle(z[2] - s.x[2]));
            let r = [
                cfg.pose_sigma_xy.powi(2),
                cfg.pose_sigma_xy.powi(2),
                cfg.pose_sigma_theta.powi(2),
            ];
            let sm = s.p.fixed_view::<3, 3>(0, 0).into_owned()
                + SMatrix::<f64, 3, 3>::from_diagonal(&SVector::<f64, 3>::from_row_slice(&r));
            let d2 = sm
                .try_inverse()
                .map_or(f64::INFINITY, |si| (nu.transpose() * si * nu)[0]);
            if d2 <= cfg.pose_gate_chi2 {
                if update(s, [0, 1, 2], nu, r) {
                    s.stats.fused += 1;
                    s.gated_row = 0;
                    s.consistent = 0;
                    s.last_gated_nu = None;
                    s.last_outcome = Some(PoseOutcome::Fused);
                }
                return;
            }
            s.stats.gated += 1;
            s.gated_row += 1;
            let nuv = [nu[0], nu[1], nu[2]];
            let agrees = s.last_gated_nu.is_some_and(|p| {
                (p[0] - nuv[0]).hypot(p[1] - nuv[1]) <= cfg.jump_consistency_xy
                    && wrap_angle(p[2] - nuv[2]).abs() <= cfg.jump_consistency_theta
            });
            s.consistent = if agrees { s.consistent + 1 } else { 1 };
            s.last_gated_nu = Some(nuv);
            s.last_outcome = Some(PoseOutcome::Gated(d2));
            if s.consistent >= cfg.reanchor_after || s.gated_row >= cfg.max_gated_in_row {
                log::warn!(
                    "robot EKF: persistent pose jump ({:.2} m, {:.2} rad) at {t:.3} s: re-anchoring",
                    nuv[0].hypot(nuv[1]),
                    nuv[2]
                );
                reanchor(cfg, s, z);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;
    use rand_distr::{Distribution, Normal};

    /// The truth: a smooth unicycle trajectory sampled at 1 kHz.
    struct Truth {
        dt: f64,
        states: Vec<[f64; 5]>, // x, y, theta, v, omega
    }

    impl Truth {
        fn new(duration: f64) -> Self {
            let dt = 1e-3;
            let n = (duration / dt) as usize + 1;
            let (mut x, mut y, mut th) = (0.0, 0.0, 0.3);
            let mut states = Vec::with_capacity(n);
            for k in 0..n {
                let t = k as f64 * dt;
                let v = 0.8 + 0.4 * (0.35 * t).sin() + 0.1 * (1.3 * t).sin();
                let w = 0.5 * (0.21 * t).sin() + 0.2 * (0.9 * t).cos();
                states.push([x, y, th, v, w]);
                x += v * th.cos() * dt;
                y += v * th.sin() * dt;
                th += w * dt;
            }
            Self { dt, states }
        }
        fn at(&self, t: f64) -> [f64; 5] {
            let i = ((t / self.dt).round() as usize).min(self.states.len() - 1);
            self.states[i]
        }
    }

    struct Run {
        v_rmse: f64,
        pos_err_max_after: f64,
        stats: EkfStats,
    }

    /// Feeds 60 s of irregular SLAM poses (10-20 Hz, 0-60 ms late, with noise)
    /// and 50 Hz odometry; from `jump_at` on, every SLAM pose is offset by
    /// `jump` (a loop-closure correction of the map frame); `burst` poses in
    /// `[burst_at, burst_at + 0.3)` are outliers 0.5 m off, alternately to +x
    /// and -x (a burst of inconsistent outliers).
    fn simulate(seed: u64, jump_at: f64, jump: [f64; 2], burst_at: f64, with_odom: bool) -> Run {
        let truth = Truth::new(62.0);
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let n_xy = Normal::new(0.0, 0.02).unwrap();
        let n_th = Normal::new(0.0, 0.01).unwrap();
        let n_od = Normal::new(0.0, 0.02).unwrap();
        // Messages (arrival time, stamp, msg).
        let mut msgs: Vec<(f64, f64, EkfMsg)> = Vec::new();
        let mut t = 0.0;
        let mut burst_sign = true;
        while t < 60.0 {
            let s = truth.at(t);
            let mut z = [
                s[0] + n_xy.sample(&mut rng),
                s[1] + n_xy.sample(&mut rng),
                wrap_angle(s[2] + n_th.sample(&mut rng)),
            ];
            if t >= jump_at {
                z[0] += jump[0];
                z[1] += jump[1];
            }
            if t >= burst_at && t < burst_at + 0.3 {
                z[0] += if burst_sign { 0.5 } else { -0.5 };
                burst_sign = !burst_sign;
            }
            let lat = rng.random_range(0.0..0.06);
            msgs.push((t + lat, t, EkfMsg::Pose(z)));
            t += rng.random_range(0.05..0.1);
        }
        if with_odom {
            for k in 0..3000 {
                let t = k as f64 * 0.02;
                let s = truth.at(t);
                let z = [
                    1.02 * s[3] + n_od.sample(&mut rng),
                    s[4] + n_od.sample(&mut rng),
                ];
                msgs.push((t + 0.002, t, EkfMsg::Odom(z)));
            }
        }
        msgs.sort_by(|a, b| a.0.total_cmp(&b.0));
        let mut ekf = RobotEkf::new(EkfConfig::default()).unwrap();
        let mut rms = crate::stats::Rms::default();
        let mut pos_err_max_after: f64 = 0.0;
        let mut next_eval = 1.0;
        for (arr, stamp, m) in msgs {
            while arr > next_eval && next_eval < 60.0 {
                // The planner queries at its own 10 Hz clock.
                let e = ekf.state_at(next_eval);
                let s = truth.at(next_eval);
                rms.push((e.v - s[3]).powi(2));
                let off = if next_eval >= jump_at {
                    jump
                } else {
                    [0.0, 0.0]
                };
                if next_eval > jump_at + 1.5 || next_eval < jump_at {
                    let err = (e.x - s[0] - off[0]).hypot(e.y - s[1] - off[1]);
                    if next_eval > 2.0 {
                        pos_err_max_after = pos_err_max_after.max(err);
                    }
                }
                next_eval += 0.1;
            }
            match m {
                EkfMsg::Pose(z) => {
                    let _ = ekf.push_pose(stamp, z);
                }
                EkfMsg::Odom([v, w]) => ekf.push_odom(stamp, v, w).unwrap(),
            }
        }
        Run {
            v_rmse: rms.value(),
            pos_err_max_after,
            stats: ekf.stats(),
        }
    }

    #[test]
    fn persistent_half_metre_jump_is_absorbed_velocity_rmse_below_5cm_s() {
        let mut worst: f64 = 0.0;
        for seed in 0..5 {
            let r = simulate(seed, 30.0, [0.5, 0.0], f64::INFINITY, true);
            eprintln!(
                "seed {seed}: v RMSE {:.4} m/s, max pos err {:.3} m, {:?}",
                r.v_rmse, r.pos_err_max_after, r.stats
            );
            assert!(r.v_rmse <= 0.05, "seed {seed}: {}", r.v_rmse);
            assert!(
                r.pos_err_max_after < 0.15,
                "seed {seed}: {}",
                r.pos_err_max_after
            );
            assert_eq!(r.stats.reanchors, 2, "initial + one jump: {:?}", r.stats);
            worst = worst.max(r.v_rmse);
        }
        eprintln!("worst velocity RMSE over 5 seeds: {worst:.4} m/s");
    }

    #[test]
    fn outlier_burst_is_gated_without_reanchor() {
        let r = simulate(7, f64::INFINITY, [0.0, 0.0], 20.0, true);
        eprintln!("burst: {:?}, v RMSE {:.4}", r.stats, r.v_rmse);
        assert!(r.stats.gated >= 2 && r.stats.gated <= 8, "{:?}", r.stats);
        assert_eq!(r.stats.reanchors, 1);
        assert!(r.pos_err_max_after < 0.15 && r.v_rmse <= 0.05);
    }

    #[test]
    fn pose_only_still_estimates_velocity() {
        let r = simulate(3, 30.0, [0.5, 0.0], f64::INFINITY, false);
        eprintln!("pose only: v RMSE {:.4}, {:?}", r.v_rmse, r.stats);
        assert!(r.v_rmse <= 0.15, "{}", r.v_rmse);
        assert!(r.pos_err_max_after < 0.2);
    }

    #[test]
    fn bad_input_is_refused() {
        let mut e = RobotEkf::new(EkfConfig::default()).unwrap();
        assert!(e.push_pose(f64::NAN, [0.0; 3]).is_err());
        assert!(e.push_pose(-1.0, [0.0; 3]).is_err());
        assert!(e.push_pose(1.0, [f64::NAN, 0.0, 0.0]).is_err());
        assert!(e.push_odom(1.0, f64::INFINITY, 0.0).is_err());
        assert_eq!(
            e.push_pose(1.0, [1.0, 2.0, 0.5]),
            Ok(PoseOutcome::Reanchored)
        );
        assert!(matches!(
            e.push_odom(0.1, 0.0, 0.0),
            Err(EkfError::Stale(_))
        ));
        assert_eq!(e.refused(), 5);
        let s = e.state_at(f64::NAN);
        assert_eq!((s.x, s.y), (1.0, 2.0));
        assert!(RobotEkf::new(EkfConfig {
            pose_sigma_xy: 0.0,
            ..Default::default()
        })
        .is_err());
    }

    #[test]
    fn wrap_angle_range() {
        for a in [-10.0, -PI, 0.0, PI, 3.5, 100.0] {
            let w = wrap_angle(a);
            assert!(w > -PI && w <= PI, "{a} -> {w}");
            assert!(
                ((a - w) / (2.0 * PI)).fract().abs() < 1e-9
                    || ((a - w) / (2.0 * PI)).fract().abs() > 1.0 - 1e-9
            );
        }
    }
}
