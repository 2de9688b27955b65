//! Interacting multiple model (IMM) estimator of two Kalman filters in the
//! state space of [`crate::kalman`]: a *steady* model (small `q_0`) and a
//! *manoeuvre* model (large `q_1`), each a constant-acceleration or a
//! constant-velocity model ([`MotionModel`]).
//!
//! One cycle (Bar-Shalom, Li & Kirubarajan, *Estimation with Applications to
//! Tracking and Navigation*, Sec. 11.6), with the mode-switching matrix
//! `Pi_ij = P(mode j at k+1 | mode i at k)` for a step `dt`,
//! `Pi_ii = exp(-dt / tau_i)` (mean sojourn `tau_i`):
//!
//! 1. mixing: `c_j = sum_i Pi_ij mu_i`, `mu_(i|j) = Pi_ij mu_i / c_j`,
//!    `x0_j = sum_i mu_(i|j) x_i`,
//!    `P0_j = sum_i mu_(i|j) (P_i + (x_i - x0_j)(x_i - x0_j)^T)`;
//! 2. each filter predicts from `(x0_j, P0_j)` with its own `q_j`;
//! 3. on a detection, each filter updates and its likelihood
//!    `L_j = N(nu_j; 0, S_j)` gives `mu_j = c_j L_j / sum_l c_l L_l`; on a miss
//!    `mu_j = c_j`;
//! 4. output: `x = sum_j mu_j x_j`, `P = sum_j mu_j (P_j + (x_j - x)(x_j - x)^T)`.
//!
//! Both models share the state `(p, v, a)`; a constant-velocity mode holds
//! `a = 0` (its mixed-in acceleration is dropped by its prediction).

use crate::kalman::{CaKalman, MotionModel};
use nalgebra::{Matrix6, Vector6};

/// Two-model IMM state.
#[derive(Clone, Debug, PartialEq)]
pub struct Imm {
    /// The filters: `[steady, manoeuvre]`.
    pub filters: [CaKalman; 2],
    /// Mode probabilities.
    pub mu: [f64; 2],
}

/// IMM parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ImmParams {
    /// Process noise densities `[q_0, q_1]` (jerk density for a
    /// constant-acceleration mode, acceleration density for a constant-velocity one).
    pub q: [f64; 2],
    /// The modes' motion models.
    pub models: [MotionModel; 2],
    /// Mean sojourn times `[tau_0, tau_1]` (s).
    pub sojourn: [f64; 2],
}

impl Imm {
    /// Both filters at the same initial estimate, mostly steady.
    pub fn new(kf: CaKalman) -> Self {
        Self {
            filters: [kf.clone(), kf],
            mu: [0.5, 0.5],
        }
    }

    fn pi(p: &ImmParams, dt: f64) -> [[f64; 2]; 2] {
        let s0 = (-dt / p.sojourn[0].max(1e-6)).exp();
        let s1 = (-dt / p.sojourn[1].max(1e-6)).exp();
        [[s0, 1.0 - s0], [1.0 - s1, s1]]
    }

    /// Mixing and prediction by `dt` (the mode probabilities become the
    /// predicted ones, `c_j`).
    pub fn predict(&mut self, dt: f64, p: &ImmParams) {
        if dt <= 0.0 {
            return;
        }
        let pi = Self::pi(p, dt);
        let c = [
            pi[0][0] * self.mu[0] + pi[1][0] * self.mu[1],
            pi[0][1] * self.mu[0] + pi[1][1] * self.mu[1],
        ];
        let mut mixed = self.filters.clone();
        for j in 0..2 {
            let w: [f64; 2] = if c[j] > 1e-300 {
                [pi[0][j] * self.mu[0] / c[j], pi[1][j] * self.mu[1] / c[j]]
            } else {
                [0.5, 0.5]
            };
            let x0: Vector6<f64> = self.filters[0].x * w[0] + self.filters[1].x * w[1];
            let mut p0 = Matrix6::zeros();
            for (f, wi) in self.filters.iter().zip(w) {
                let d = f.x - x0;
                p0 += (f.p + d * d.transpose()) * wi;
            }
            mixed[j].x = x0;
            mixed[j].p = p0;
            mixed[j].predict_model(dt, p.q[j], p.models[j]);
        }
        self.filters = mixed;
        self.mu = c;
    }

    /// Measurement update of both filters and of the mode probabilities.
    /// Returns `false` if no filter could be updated (state unchanged then).
    pub fn update(&mut self, z: [f64; 2], sigma: f64) -> bool {
        let mut lik = [0.0; 2];
        let mut next = self.filters.clone();
        let mut ok = [false; 2];
        for j in 0..2 {
            let (_, s) = self.filters[j].innovation(z, sigma);
            let det = s.determinant();
            let d2 = self.filters[j].mahalanobis2(z, sigma);
            lik[j] = if det > 0.0 && d2.is_finite() {
                (-0.5 * d2).exp() / (2.0 * std::f64::consts::PI * det.sqrt())
            } else {
                0.0
            };
            ok[j] = next[j].update(z, sigma);
        }
        if !(ok[0] && ok[1]) {
            return false;
        }
        self.filters = next;
        let w = [self.mu[0] * lik[0], self.mu[1] * lik[1]];
        let s = w[0] + w[1];
        if s > 1e-300 && s.is_finite() {
            self.mu = [w[0] / s, w[1] / s];
        }
        true
    }

    /// The combined estimate after a prediction by `dt` (delay compensation),
    /// leaving `self` unchanged.
    pub fn predicted(&self, dt: f64, p: &ImmParams) -> CaKalman {
        let mut c = self.clone();
        c.predict(dt, p);
        c.combined()
    }

    /// The combined estimate.
    pub fn combined(&self) -> CaKalman {
        let x = self.filters[0].x * self.mu[0] + self.filters[1].x * self.mu[1];
        let mut p = Matrix6::zeros();
        for j in 0..2 {
            let d = self.filters[j].x - x;
            p += (self.filters[j].p + d * d.transpose()) * self.mu[j];
        }
        CaKalman { x, p }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;
    use rand_distr::{Distribution, Normal};

    /// The default tracker's IMM (constant-velocity modes, q = 0.001 / 0.75
    /// m^2/s^3): the CV modes hold the acceleration at 0, steady walking gives
    /// a small velocity error, and a 90-degree turn within one step raises the
    /// manoeuvre mode and is followed within 1 s.
    #[test]
    fn constant_velocity_modes_follow_the_motion() {
        let p = ImmParams {
            q: [0.001, 0.75],
            models: [MotionModel::Cv; 2],
            sojourn: [3.0, 1.0],
        };
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let n = Normal::new(0.0, 0.05).unwrap();
        let mut imm = Imm::new(CaKalman::new([0.0, 0.0], 0.05, 1.0, 1.0));
        let mut v_err = crate::stats::Rms::default();
        let mut mu_turn: f64 = 0.0;
        let (mut pos, mut vel) = ([0.0, 0.0], [1.2, 0.0]);
        for k in 1..300 {
            let dt = 0.1;
            if k == 200 {
                vel = [0.0, 1.2];
            }
            pos = [pos[0] + vel[0] * dt, pos[1] + vel[1] * dt];
            imm.predict(dt, &p);
            assert_eq!(imm.combined().acceleration(), [0.0, 0.0]);
            let z = [pos[0] + n.sample(&mut rng), pos[1] + n.sample(&mut rng)];
            assert!(imm.update(z, 0.05));
            if (50..200).contains(&k) {
                v_err.push_diff(imm.combined().velocity(), vel);
            }
            if (200..206).contains(&k) {
                mu_turn = mu_turn.max(imm.mu[1]);
            }
        }
        eprintln!(
            "CV IMM steady velocity RMSE {:.4}, manoeuvre mode after the turn {mu_turn:.3}",
            v_err.value()
        );
        assert!(v_err.value() < 0.085, "{}", v_err.value());
        assert!(mu_turn > 0.9, "{mu_turn}");
        let e = imm.combined().velocity();
        assert!(e[0].abs() < 0.15 && (e[1] - 1.2).abs() < 0.15, "{e:?}");
        // Projection leaves the IMM unchanged and moves at the estimated velocity.
        let before = imm.clone();
        let ahead = imm.predicted(0.5, &p);
        assert_eq!(imm, before);
        let c = imm.combined();
        assert!((ahead.position()[1] - c.position()[1] - 0.5 * c.velocity()[1]).abs() < 1e-9);
    }

    /// Steady walking: the steady mode dominates and the velocity error is
    /// that of the low-noise filter; a sharp turn raises the manoeuvre mode.
    #[test]
    fn modes_follow_the_motion() {
        let p = ImmParams {
            q: [0.01, 3.0],
            models: [MotionModel::Ca; 2],
            sojourn: [10.0, 1.0],
        };
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let n = Normal::new(0.0, 0.05).unwrap();
        let mut imm = Imm::new(CaKalman::new([0.0, 0.0], 0.05, 1.0, 1.0));
        let mut v_err = crate::stats::Rms::default();
        let mut mu_turn: f64 = 0.0;
        let (mut pos, mut vel) = ([0.0, 0.0], [1.2, 0.0]);
        for k in 1..300 {
            let dt = 0.1;
            if k == 200 {
                vel = [0.0, 1.2]; // a 90-degree turn within one step
            }
            pos = [pos[0] + vel[0] * dt, pos[1] + vel[1] * dt];
            imm.predict(dt, &p);
            let z = [pos[0] + n.sample(&mut rng), pos[1] + n.sample(&mut rng)];
            assert!(imm.update(z, 0.05));
            if (50..200).contains(&k) {
                v_err.push_diff(imm.combined().velocity(), vel);
                assert!(imm.mu[0] > 0.3, "k {k}: {:?}", imm.mu);
            }
            if (200..206).contains(&k) {
                mu_turn = mu_turn.max(imm.mu[1]);
            }
            assert!((imm.mu[0] + imm.mu[1] - 1.0).abs() < 1e-9);
        }
        assert!(v_err.value() < 0.10, "{}", v_err.value());
        assert!(mu_turn > 0.9, "{mu_turn}");
        let e = imm.combined().velocity();
        assert!((e[0]).abs() < 0.15 && (e[1] - 1.2).abs() < 0.15, "{e:?}");
    }
}
