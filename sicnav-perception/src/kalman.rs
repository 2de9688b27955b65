//! The constant-acceleration Kalman filter of one human track.
//!
//! State `x = (p_x, p_y, v_x, v_y, a_x, a_y)` in the world frame. The motion model
//! is the continuous white-noise-jerk model: per axis `(p, v, a)` with
//! `da/dt = j(t)`, `E[j(t) j(s)] = q delta(t - s)` (`q` in m^2/s^5). Its exact
//! discretisation over `dt` is, per axis,
//!
//! ```text
//! F = [1 dt dt^2/2]      Q = q [dt^5/20  dt^4/8  dt^3/6]
//!     [0  1  dt   ]            [dt^4/8   dt^3/3  dt^2/2]
//!     [0  0   1   ]            [dt^3/6   dt^2/2  dt    ]
//! ```
//!
//! and the two axes are independent. A detection measures the position,
//! `z = H x + w`, `H = [I_2 0 0]`, `w ~ N(0, sigma^2 I_2)`. The update is the
//! Joseph form `P+ = (I - K H) P (I - K H)^T + K R K^T` (stays symmetric
//! positive semi-definite in floating point).
//!
//! The normalised innovation squared `d^2 = nu^T S^-1 nu` (`S = H P H^T + R`) is
//! chi-square with 2 degrees of freedom for a consistent filter; the tracker
//! uses it for gating.
//!
//! **Constant-velocity variant** ([`MotionModel::Cv`]): the same state vector
//! with the acceleration held at zero, `dv/dt = w(t)`, `E[w(t) w(s)] = q delta(t - s)`
//! (white acceleration, `q` in m^2/s^3), per axis on `(p, v)`
//!
//! ```text
//! F = [1 dt]      Q = q [dt^3/3  dt^2/2]
//!     [0  1]            [dt^2/2  dt    ]
//! ```
//!
//! and `a = 0` with zero variance after every prediction (so an IMM can mix
//! it with the constant-acceleration filter in one state space).

use nalgebra::{Matrix2, Matrix6, Matrix6x2, SMatrix, Vector2, Vector6};
use serde::{Deserialize, Serialize};

/// `2 x 6` measurement matrix type.
type Matrix2x6 = SMatrix<f64, 2, 6>;

/// A constant-acceleration Kalman filter in 2-D.
#[derive(Clone, Debug, PartialEq)]
pub struct CaKalman {
    /// Mean `(p_x, p_y, v_x, v_y, a_x, a_y)`.
    pub x: Vector6<f64>,
    /// Covariance.
    pub p: Matrix6<f64>,
}

/// The transition matrix `F(dt)` (state order `p_x, p_y, v_x, v_y, a_x, a_y`).
pub fn transition(dt: f64) -> Matrix6<f64> {
    let mut f = Matrix6::identity();
    for k in 0..2 {
        f[(k, 2 + k)] = dt;
        f[(k, 4 + k)] = 0.5 * dt * dt;
        f[(2 + k, 4 + k)] = dt;
    }
    f
}

/// The process covariance `Q(dt)` of the white-jerk model with density `q`.
pub fn process_noise(dt: f64, q: f64) -> Matrix6<f64> {
    let (d2, d3, d4, d5) = (dt * dt, dt.powi(3), dt.powi(4), dt.powi(5));
    let blk = [
        [d5 / 20.0, d4 / 8.0, d3 / 6.0],
        [d4 / 8.0, d3 / 3.0, d2 / 2.0],
        [d3 / 6.0, d2 / 2.0, dt],
    ];
    let mut m = Matrix6::zeros();
    for axis in 0..2 {
        for i in 0..3 {
            for j in 0..3 {
                m[(axis + 2 * i, axis + 2 * j)] = q * blk[i][j];
            }
        }
    }
    m
}

/// The motion model of one prediction.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MotionModel {
    /// Constant acceleration, white jerk of density `q` (m^2/s^5).
    #[default]
    Ca,
    /// Constant velocity, white acceleration of density `q` (m^2/s^3); the
    /// acceleration state is held at zero.
    Cv,
}

/// The transition matrix of the constant-velocity model (acceleration rows zero).
pub fn transition_cv(dt: f64) -> Matrix6<f64> {
    let mut f = Matrix6::identity();
    for k in 0..2 {
        f[(k, 2 + k)] = dt;
        f[(4 + k, 4 + k)] = 0.0;
    }
    f
}

/// The process covariance of the white-acceleration model with density `q`.
pub fn process_noise_cv(dt: f64, q: f64) -> Matrix6<f64> {
    let blk = [[dt.powi(3) / 3.0, dt * dt / 2.0], [dt * dt / 2.0, dt]];
    let mut m = Matrix6::zeros();
    for axis in 0..2 {
        for i in 0..2 {
            for j in 0..2 {
                m[(axis + 2 * i, axis + 2 * j)] = q * blk[i][j];
            }
        }
    }
    m
}

fn h() -> Matrix2x6 {
    let mut h = Matrix2x6::zeros();
    h[(0, 0)] = 1.0;
    h[(1, 1)] = 1.0;
    h
}

impl CaKalman {
    /// A filter started at a detection: position `z` with variance `sigma_p^2`,
    /// zero velocity and acceleration with variances `sigma_v^2`, `sigma_a^2`.
    pub fn new(z: [f64; 2], sigma_p: f64, sigma_v: f64, sigma_a: f64) -> Self {
        let x = Vector6::new(z[0], z[1], 0.0, 0.0, 0.0, 0.0);
        let d = [
            sigma_p * sigma_p,
            sigma_p * sigma_p,
            sigma_v * sigma_v,
            sigma_v * sigma_v,
            sigma_a * sigma_a,
            sigma_a * sigma_a,
        ];
        Self {
            x,
            p: Matrix6::from_diagonal(&Vector6::from_row_slice(&d)),
        }
    }

    /// Propagates by `dt >= 0` seconds (a negative `dt` is treated as 0).
    pub fn predict(&mut self, dt: f64, q: f64) {
        let dt = dt.max(0.0);
        if dt == 0.0 {
            return;
        }
        let f = transition(dt);
        self.x = f * self.x;
        self.p = f * self.p * f.transpose() + process_noise(dt, q);
        self.symmetrize();
    }

    /// Propagates by `dt >= 0` seconds with `model` and density `q`.
    pub fn predict_model(&mut self, dt: f64, q: f64, model: MotionModel) {
        match model {
            MotionModel::Ca => self.predict(dt, q),
            MotionModel::Cv => {
                let dt = dt.max(0.0);
                if dt == 0.0 {
                    return;
                }
                let f = transition_cv(dt);
                self.x = f * self.x;
                self.p = f * self.p * f.transpose() + process_noise_cv(dt, q);
                self.symmetrize();
            }
        }
    }

    /// The filter propagated by `dt`, leaving `self` unchanged (delay
    /// compensation: projection to the planner's time).
    pub fn predicted(&self, dt: f64, q: f64) -> Self {
        let mut c = self.clone();
        c.predict(dt, q);
        c
    }

    /// Innovation `nu = z - H x` and its covariance `S = H P H^T + sigma^2 I`.
    pub fn innovation(&self, z: [f64; 2], sigma: f64) -> (Vector2<f64>, Matrix2<f64>) {
        let nu = Vector2::new(z[0] - self.x[0], z[1] - self.x[1]);
        let s =
            self.p.fixed_view::<2, 2>(0, 0).into_owned() + Matrix2::identity() * (sigma * sigma);
        (nu, s)
    }

    /// The normalised innovation squared `nu^T S^-1 nu` (infinite if `S` is singular).
    pub fn mahalanobis2(&self, z: [f64; 2], sigma: f64) -> f64 {
        let (nu, s) = self.innovation(z, sigma);
        match s.try_inverse() {
            Some(si) => (nu.transpose() * si * nu)[0],
            None => f64::INFINITY,
        }
    }

    /// Measurement update with a position `z` of standard deviation `sigma`.
    /// Returns `false` (and leaves the filter unchanged) if `S` is singular or
    /// the result is not finite.
    pub fn update(&mut self, z: [f64; 2], sigma: f64) -> bool {
        let (nu, s) = self.innovation(z, sigma);
        let Some(si) = s.try_inverse() else {
            return false;
        };
        let h = h();
        let k: Matrix6x2<f64> = self.p * h.transpose() * si;
        let x = self.x + k * nu;
        let ikh = Matrix6::identity() - k * h;
        let r = Matrix2::identity() * (sigma * sigma);
        let p = ikh * self.p * ikh.transpose() + k * r * k.transpose();
        if !(x.iter().all(|v| v.is_finite()) && p.iter().all(|v| v.is_finite())) {
            return false;
        }
        self.x = x;
        self.p = p;
        self.symmetrize();
        true
    }

    fn symmetrize(&mut self) {
        self.p = (self.p + self.p.transpose()) * 0.5;
    }

    /// Position `[x, y]`.
    pub fn position(&self) -> [f64; 2] {
        [self.x[0], self.x[1]]
    }

    /// Velocity `[v_x, v_y]`.
    pub fn velocity(&self) -> [f64; 2] {
        [self.x[2], self.x[3]]
    }

    /// Acceleration `[a_x, a_y]`.
    pub fn acceleration(&self) -> [f64; 2] {
        [self.x[4], self.x[5]]
    }

    /// The position covariance's largest standard deviation (m), from the
    /// largest eigenvalue of the 2 x 2 block.
    pub fn position_std_max(&self) -> f64 {
        let (a, b, c) = (self.p[(0, 0)], self.p[(0, 1)], self.p[(1, 1)]);
        let tr = 0.5 * (a + c);
        let det = a * c - b * b;
        let l = tr + (tr * tr - det).max(0.0).sqrt();
        l.max(0.0).sqrt()
    }

    /// The NEES `(x - x_true)^T P^-1 (x - x_true)` against a true state.
    pub fn nees(&self, truth: &Vector6<f64>) -> f64 {
        let e = self.x - truth;
        match self.p.try_inverse() {
            Some(pi) => (e.transpose() * pi * e)[0],
            None => f64::INFINITY,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stats::chi2_quantile;
    use nalgebra::Cholesky;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;
    use rand_distr::{Distribution, StandardNormal};

    fn gauss6(rng: &mut ChaCha8Rng, cov: &Matrix6<f64>) -> Vector6<f64> {
        let l = Cholesky::new(*cov).expect("positive definite").l();
        let n = Vector6::from_fn(|_, _| StandardNormal.sample(rng));
        l * n
    }

    #[test]
    fn constant_acceleration_is_exact() {
        let mut kf = CaKalman::new([0.0, 0.0], 0.1, 1.0, 1.0);
        kf.x = Vector6::new(1.0, 2.0, 0.5, -1.0, 0.2, 0.1);
        kf.predict(2.0, 0.0);
        let p = kf.position();
        assert!((p[0] - (1.0 + 1.0 + 0.4)).abs() < 1e-12);
        assert!((p[1] - (2.0 - 2.0 + 0.2)).abs() < 1e-12);
        assert!((kf.velocity()[0] - 0.9).abs() < 1e-12);
    }

    /// NEES consistency: 1,000 seeded runs of the white-jerk motion model with
    /// position measurements at 10 Hz. The average NEES over the runs, at every
    /// one of the 50 steps, lies in the two-sided 95 % band of
    /// chi^2(6 * 1000) / 1000, and so does the mean NIS in the band of
    /// chi^2(2 * 1000) / 1000.
    #[test]
    fn nees_within_95_percent_band_over_1000_runs() {
        let (runs, steps, dt, q, sigma) = (1000usize, 50usize, 0.1, 0.5, 0.05);
        let (sp, sv, sa) = (sigma, 1.0, 0.8);
        let p0 = Matrix6::from_diagonal(&Vector6::new(
            sp * sp,
            sp * sp,
            sv * sv,
            sv * sv,
            sa * sa,
            sa * sa,
        ));
        let qd = process_noise(dt, q);
        let f = transition(dt);
        let mut nees_sum = vec![0.0; steps];
        let mut nis_sum = vec![0.0; steps];
        let mut rng = ChaCha8Rng::seed_from_u64(20240605);
        for _ in 0..runs {
            // Truth drawn from the filter's prior.
            let z0 = [0.0, 0.0];
            let mut kf = CaKalman::new(z0, sp, sv, sa);
            let mut truth = kf.x + gauss6(&mut rng, &p0);
            for k in 0..steps {
                truth = f * truth + gauss6(&mut rng, &qd);
                kf.predict(dt, q);
                let zx: f64 = StandardNormal.sample(&mut rng);
                let zy: f64 = StandardNormal.sample(&mut rng);
                let z = [truth[0] + sigma * zx, truth[1] + sigma * zy];
                nis_sum[k] += kf.mahalanobis2(z, sigma);
                assert!(kf.update(z, sigma));
                nees_sum[k] += kf.nees(&truth);
            }
        }
        let n = runs as f64;
        let (lo6, hi6) = (
            chi2_quantile(0.025, 6.0 * n) / n,
            chi2_quantile(0.975, 6.0 * n) / n,
        );
        let (lo2, hi2) = (
            chi2_quantile(0.025, 2.0 * n) / n,
            chi2_quantile(0.975, 2.0 * n) / n,
        );
        let mut outside = 0;
        for k in 0..steps {
            let a = nees_sum[k] / n;
            let b = nis_sum[k] / n;
            if !(lo6..=hi6).contains(&a) || !(lo2..=hi2).contains(&b) {
                outside += 1;
            }
        }
        let total_nees = nees_sum.iter().sum::<f64>() / (n * steps as f64);
        eprintln!(
            "NEES band [{lo6:.3}, {hi6:.3}], mean over all steps {total_nees:.3}; steps outside: {outside}/{steps}"
        );
        // Each step is a 95 % test: allow the binomial spread of 50 such tests
        // (expected 2.5 outside of 100 tests; P(>= 8 of 100) < 0.5 %).
        assert!(outside <= 8, "{outside} of {} tests outside", 2 * steps);
        let last = nees_sum[steps - 1] / n;
        assert!((lo6..=hi6).contains(&last), "final-step NEES {last}");
    }

    /// NEES consistency of the constant-velocity (white-acceleration) variant:
    /// 1,000 seeded runs of that model, 50 steps of 10 Hz; the run-averaged NEES
    /// of the `(p, v)` block (4 dof; the acceleration is held at exactly 0)
    /// and NIS (2 dof) per step against their 95 % bands.
    #[test]
    fn cv_nees_within_95_percent_band_over_1000_runs() {
        let (runs, steps, dt, q, sigma) = (1000usize, 50usize, 0.1, 0.75, 0.05);
        let (sp, sv) = (sigma, 1.0);
        let qd = process_noise_cv(dt, q);
        let q4 = qd.fixed_view::<4, 4>(0, 0).into_owned();
        let l4 = Cholesky::new(q4).expect("positive definite").l();
        let mut nees_sum = vec![0.0; steps];
        let mut nis_sum = vec![0.0; steps];
        let mut rng = ChaCha8Rng::seed_from_u64(20261213);
        for _ in 0..runs {
            let mut kf = CaKalman::new([0.0, 0.0], sp, sv, 1.0);
            // Truth from the prior (acceleration 0: the CV model's first
            // prediction zeroes the filter's acceleration and its variance).
            let g = |rng: &mut ChaCha8Rng| -> f64 { StandardNormal.sample(rng) };
            let mut truth = Vector6::new(
                sp * g(&mut rng),
                sp * g(&mut rng),
                sv * g(&mut rng),
                sv * g(&mut rng),
                0.0,
                0.0,
            );
            let f = transition_cv(dt);
            for k in 0..steps {
                let w = l4 * nalgebra::Vector4::from_fn(|_, _| g(&mut rng));
                truth = f * truth;
                for i in 0..4 {
                    truth[i] += w[i];
                }
                kf.predict_model(dt, q, MotionModel::Cv);
                assert_eq!(kf.acceleration(), [0.0, 0.0]);
                let z = [
                    truth[0] + sigma * g(&mut rng),
                    truth[1] + sigma * g(&mut rng),
                ];
                nis_sum[k] += kf.mahalanobis2(z, sigma);
                assert!(kf.update(z, sigma));
                let e = (kf.x - truth).fixed_rows::<4>(0).into_owned();
                let p4 = kf.p.fixed_view::<4, 4>(0, 0).into_owned();
                nees_sum[k] += (e.transpose() * p4.try_inverse().expect("pd") * e)[0];
            }
        }
        let n = runs as f64;
        let band = |dof: f64| {
            (
                chi2_quantile(0.025, dof * n) / n,
                chi2_quantile(0.975, dof * n) / n,
            )
        };
        let ((lo4, hi4), (lo2, hi2)) = (band(4.0), band(2.0));
        let outside = (0..steps)
            .filter(|&k| {
                !(lo4..=hi4).contains(&(nees_sum[k] / n))
                    || !(lo2..=hi2).contains(&(nis_sum[k] / n))
            })
            .count();
        let mean = nees_sum.iter().sum::<f64>() / (n * steps as f64);
        eprintln!(
            "CV NEES band [{lo4:.3}, {hi4:.3}], mean {mean:.3}; steps outside: {outside}/{steps}"
        );
        assert!(outside <= 8, "{outside} of {} tests outside", 2 * steps);
        assert!((lo4..=hi4).contains(&(nees_sum[steps - 1] / n)));
    }

    #[test]
    fn update_rejects_singular() {
        let mut kf = CaKalman::new([0.0, 0.0], 0.0, 0.0, 0.0);
        assert!(!kf.update([1.0, 1.0], 0.0));
        assert_eq!(kf.position(), [0.0, 0.0]);
    }
}
