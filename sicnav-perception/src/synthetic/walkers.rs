//! Scripted, seeded ground-truth walkers.
//!
//! Each walker heads for a random waypoint inside a square area at its own
//! preferred speed (0.8-1.4 m/s), relaxes its velocity towards the preferred one
//! with time constant `tau` (0.5 s), and is pushed away from the other walkers
//! by an exponential social force `A exp((r_i + r_j - d) / B) n_ij` (A = 3 m/s^2,
//! B = 0.3 m), so bodies rarely overlap. On reaching a waypoint a walker may
//! pause for up to 2 s (probability 0.3), then picks a new waypoint. The goal-seeking
//! acceleration is clamped to 1.5 m/s^2, the total to 4 m/s^2, speeds to 1.6 m/s. The crowd is integrated at
//! 100 Hz (semi-implicit Euler) and stored, so the truth at any time is an exact
//! linear interpolation of the stored samples.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// A ground-truth human at one instant (what the simulator has).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct GroundTruthHuman {
    /// Identity (for evaluation only; never given to the tracker).
    pub id: u64,
    /// Position (m).
    pub position: [f64; 2],
    /// Velocity (m/s).
    pub velocity: [f64; 2],
    /// Body radius (m).
    pub radius: f64,
}

/// Parameters of the scripted crowd.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct WalkerConfig {
    /// Number of walkers.
    pub walkers: usize,
    /// Half side of the square area centred at the origin (m).
    pub half_extent: f64,
    /// Duration to simulate (s).
    pub duration: f64,
    /// Body radius (m).
    pub radius: f64,
}

impl Default for WalkerConfig {
    fn default() -> Self {
        Self {
            walkers: 10,
            half_extent: 6.0,
            duration: 60.0,
            radius: 0.3,
        }
    }
}

/// The stored trajectories of a scripted crowd.
#[derive(Clone, Debug)]
pub struct Crowd {
    pub(crate) dt: f64,
    pub(crate) radius: f64,
    /// `samples[k][i] = (position, velocity)` of walker `i` at `k dt`.
    pub(crate) samples: Vec<Vec<([f64; 2], [f64; 2])>>,
    /// `false`: velocities are interpolated linearly like the positions
    /// (scripted walkers, integrated finely). `true`: the velocity of
    /// sample `k` is the constant velocity over `[k dt, (k + 1) dt)` (ORCA
    /// steps: positions piecewise linear, velocities piecewise constant).
    pub(crate) velocity_hold: bool,
}

struct Walker {
    p: [f64; 2],
    v: [f64; 2],
    goal: [f64; 2],
    speed: f64,
    pause: f64,
}

impl Crowd {
    /// Simulates the crowd of `cfg` with the seed `seed`.
    pub fn scripted(cfg: &WalkerConfig, seed: u64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let dt = 0.01;
        let e = cfg.half_extent.max(1.0);
        let n = cfg.walkers;
        let mut ws: Vec<Walker> = Vec::with_capacity(n);
        let mut tries = 0;
        while ws.len() < n {
            let p = [rng.random_range(-e..e), rng.random_range(-e..e)];
            tries += 1;
            let spacing = if tries > 10_000 { 0.0 } else { 1.2 };
            if ws
                .iter()
                .all(|w| (w.p[0] - p[0]).hypot(w.p[1] - p[1]) >= spacing)
            {
                ws.push(Walker {
                    p,
                    v: [0.0, 0.0],
                    goal: [rng.random_range(-e..e), rng.random_range(-e..e)],
                    speed: rng.random_range(0.8..1.4),
                    pause: 0.0,
                });
            }
        }
        let steps = (cfg.duration.max(0.0) / dt).ceil() as usize + 1;
        let mut samples = Vec::with_capacity(steps);
        let (tau, a_rep, b_rep, a_max, a_tot, v_max) = (0.5, 3.0, 0.3, 1.5, 4.0, 1.6);
        for _ in 0..steps {
            samples.push(ws.iter().map(|w| (w.p, w.v)).collect());
            let mut acc = vec![[0.0; 2]; n];
            for i in 0..n {
                let w = &ws[i];
                let d = [w.goal[0] - w.p[0], w.goal[1] - w.p[1]];
                let dist = d[0].hypot(d[1]);
                let vp = if w.pause > 0.0 || dist < 1e-9 {
                    [0.0, 0.0]
                } else {
                    let s = w.speed * (dist / 1.0).min(1.0);
                    [s * d[0] / dist, s * d[1] / dist]
                };
                let mut a = [(vp[0] - w.v[0]) / tau, (vp[1] - w.v[1]) / tau];
                let an = a[0].hypot(a[1]);
                if an > a_max {
                    a = [a[0] * a_max / an, a[1] * a_max / an];
                }
                for (j, o) in ws.iter().enumerate() {
                    if j == i {
                        continue;
                    }
                    let r = [w.p[0] - o.p[0], w.p[1] - o.p[1]];
                    let dd = r[0].hypot(r[1]).max(1e-6);
                    if dd < 3.0 {
                        let f = a_rep * ((2.0 * cfg.radius - dd) / b_rep).exp();
                        a[0] += f * r[0] / dd;
                        a[1] += f * r[1] / dd;
                    }
                }
                let an = a[0].hypot(a[1]);
                if an > a_tot {
                    a = [a[0] * a_tot / an, a[1] * a_tot / an];
                }
                acc[i] = a;
            }
            for (w, a) in ws.iter_mut().zip(&acc) {
                w.v[0] += a[0] * dt;
                w.v[1] += a[1] * dt;
                let s = w.v[0].hypot(w.v[1]);
                if s > v_max {
                    w.v = [w.v[0] * v_max / s, w.v[1] * v_max / s];
                }
                w.p[0] += w.v[0] * dt;
                w.p[1] += w.v[1] * dt;
                if w.pause > 0.0 {
                    w.pause -= dt;
                    if w.pause <= 0.0 {
                        w.goal = [rng.random_range(-e..e), rng.random_range(-e..e)];
                    }
                } else if (w.goal[0] - w.p[0]).hypot(w.goal[1] - w.p[1]) < 0.5 {
                    if rng.random_bool(0.3) {
                        w.pause = rng.random_range(0.5..2.0);
                    } else {
                        w.goal = [rng.random_range(-e..e), rng.random_range(-e..e)];
                    }
                }
            }
        }
        Self {
            dt,
            radius: cfg.radius,
            samples,
            velocity_hold: false,
        }
    }

    /// Number of walkers.
    pub fn len(&self) -> usize {
        self.samples.first().map_or(0, |s| s.len())
    }

    /// Whether the crowd is empty.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Simulated duration (s).
    pub fn duration(&self) -> f64 {
        (self.samples.len().saturating_sub(1)) as f64 * self.dt
    }

    /// The crowd at time `t` (clamped to `[0, duration]`), linearly interpolated.
    pub fn at(&self, t: f64) -> Vec<GroundTruthHuman> {
        if self.samples.is_empty() {
            return Vec::new();
        }
        let t = if t.is_finite() {
            t.clamp(0.0, self.duration())
        } else {
            0.0
        };
        let k = ((t / self.dt).floor() as usize).min(self.samples.len() - 1);
        let k1 = (k + 1).min(self.samples.len() - 1);
        let f = (t / self.dt - k as f64).clamp(0.0, 1.0);
        let lerp = |a: [f64; 2], b: [f64; 2]| [a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1])];
        // Held velocities: the interval `(k dt, (k + 1) dt]` has the velocity of
        // sample `k`; at a step boundary (within 1e-9 of a step) it is the velocity that
        // brought the walker there (the simulator's convention: after a step,
        // an agent's velocity is the one it just moved with).
        let kv = if self.velocity_hold {
            (((t / self.dt) - 1e-9).ceil().max(1.0) as usize - 1).min(self.samples.len() - 1)
        } else {
            k
        };
        let hold = self.velocity_hold;
        self.samples[k]
            .iter()
            .zip(&self.samples[k1])
            .zip(&self.samples[kv])
            .enumerate()
            .map(|(i, ((a, b), c))| GroundTruthHuman {
                id: i as u64,
                position: lerp(a.0, b.0),
                velocity: if hold { c.1 } else { lerp(a.1, b.1) },
                radius: self.radius,
            })
            .collect()
    }

    /// The root-mean-square acceleration of the walkers over the run (m/s^2):
    /// how hard the crowd manoeuvres, which bounds how well any causal filter
    /// can estimate velocities from noisy positions. Finite differences of the
    /// stored velocities over the crowd's time step (100 Hz for the scripted
    /// walkers, the ORCA step for [`crate::synthetic::orca_walkers`]).
    pub fn rms_acceleration(&self) -> f64 {
        let mut rms = crate::stats::Rms::default();
        for w in self.samples.windows(2) {
            for (a, b) in w[0].iter().zip(&w[1]) {
                rms.push(
                    ((b.1[0] - a.1[0]) / self.dt).powi(2) + ((b.1[1] - a.1[1]) / self.dt).powi(2),
                );
            }
        }
        rms.value()
    }

    /// The closest distance between two walkers' centres over the run (m).
    pub fn min_separation(&self) -> f64 {
        let mut m = f64::INFINITY;
        for s in &self.samples {
            for i in 0..s.len() {
                for j in i + 1..s.len() {
                    m = m.min((s[i].0[0] - s[j].0[0]).hypot(s[i].0[1] - s[j].0[1]));
                }
            }
        }
        m
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crowd_is_seeded_and_physical() {
        let cfg = WalkerConfig::default();
        let a = Crowd::scripted(&cfg, 3);
        let b = Crowd::scripted(&cfg, 3);
        assert_eq!(a.at(12.34), b.at(12.34));
        assert_ne!(a.at(12.34), Crowd::scripted(&cfg, 4).at(12.34));
        assert_eq!(a.len(), 10);
        for k in 0..600 {
            for h in a.at(k as f64 * 0.1) {
                let s = h.velocity[0].hypot(h.velocity[1]);
                assert!(s <= 1.6 + 1e-9);
                assert!(h.position.iter().all(|p| p.abs() < 9.0), "{h:?}");
            }
        }
        // Bodies (radius 0.3) may touch under the soft force, but not pass through.
        assert!(a.min_separation() > 0.3, "{}", a.min_separation());
    }
}
