//! Ground-truth crowds from the simulator's ORCA humans (`sicnav-sim`).
//!
//! `walkers` humans start at seeded positions in the square
//! `[-e, e]^2` (at least 1.2 m apart) and walk to seeded goals in the same
//! square, each at its own preferred speed drawn from `U(pref_speed)` (the
//! paper's `U(0.5, 1.5)` m/s). Every step of `time_step` seconds:
//!
//! 1. a human within `goal_tolerance` of its goal draws a new goal (uniform in
//!    the square);
//! 2. its preferred velocity is the simulator's
//!    [`sicnav_sim::world::human_pref`]: towards the goal at the preferred
//!    speed, slowed to arrive within one step;
//! 3. one RVO2 `doStep` of [`sicnav_sim::crowd::Crowd`] (exact RVO2 2.0
//!    semantics: kd-tree neighbours, ORCA half-planes, `linearProgram2/3`),
//!    with the simulator's human parameters (time horizon 2 s, maximum speed
//!    1.5 m/s, neighbour distance 10 m, 10 neighbours, radius 0.3 m).
//!
//! ORCA humans have no inertia: the velocity is constant over each step and
//! changes at the step boundaries (at a new goal the heading turns within
//! one step). The stored [`Crowd`] therefore holds the velocity over each step
//! and interpolates the positions linearly, which is exactly the simulated
//! motion.

use crate::synthetic::walkers::{Crowd, WalkerConfig};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use sicnav_sim::crowd::{Agent, Crowd as OrcaCrowd};
use sicnav_sim::world::{human_pref, WorldConfig};

/// Parameters of the ORCA crowd (the area, count, duration and radius come
/// from [`WalkerConfig`]).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct OrcaWalkerConfig {
    /// RVO2 time step (s, default 0.25: the simulator's control period).
    pub time_step: f64,
    /// Preferred speed range (m/s, default `[0.5, 1.5]`, the paper's).
    pub pref_speed: [f64; 2],
    /// ORCA time horizon against other humans (s, default 2.0).
    pub time_horizon: f64,
    /// Maximum speed (m/s, default 1.5).
    pub max_speed: f64,
    /// Neighbour search distance (m, default 10).
    pub neighbor_dist: f64,
    /// Maximum number of neighbours (default 10).
    pub max_neighbors: usize,
    /// A human this close to its goal draws a new one (m, default 0.05).
    pub goal_tolerance: f64,
}

impl Default for OrcaWalkerConfig {
    fn default() -> Self {
        let w = WorldConfig::default();
        Self {
            time_step: w.control_dt,
            pref_speed: [0.5, 1.5],
            time_horizon: w.human_time_horizon,
            max_speed: w.human_max_speed,
            neighbor_dist: w.human_neighbor_dist,
            max_neighbors: w.human_max_neighbors,
            goal_tolerance: 0.05,
        }
    }
}

impl OrcaWalkerConfig {
    /// Checks the parameters.
    pub fn validate(&self) -> Result<(), &'static str> {
        let pos = |v: f64| v.is_finite() && v > 0.0;
        if !pos(self.time_step) {
            return Err("orca time_step must be > 0");
        }
        let [a, b] = self.pref_speed;
        if !(a.is_finite() && b.is_finite() && 0.0 <= a && a <= b && b > 0.0) {
            return Err("orca pref_speed must be 0 <= lo <= hi, hi > 0");
        }
        if !(pos(self.time_horizon) && pos(self.max_speed) && pos(self.neighbor_dist)) {
            return Err("orca time_horizon, max_speed and neighbor_dist must be > 0");
        }
        if !pos(self.goal_tolerance) {
            return Err("orca goal_tolerance must be > 0");
        }
        Ok(())
    }
}

/// Simulates the ORCA crowd (seeded) and stores it as a [`Crowd`].
/// Invalid parameters are replaced by the defaults (with a logged warning).
pub fn orca_crowd(walkers: &WalkerConfig, orca: &OrcaWalkerConfig, seed: u64) -> Crowd {
    let orca = match orca.validate() {
        Ok(()) => *orca,
        Err(e) => {
            log::warn!("orca crowd: {e}; using the defaults");
            OrcaWalkerConfig::default()
        }
    };
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x0_5ca1_ab1e);
    let e = walkers.half_extent.max(1.0);
    let n = walkers.walkers;
    let radius = if walkers.radius.is_finite() && walkers.radius > 0.0 {
        walkers.radius
    } else {
        0.3
    };
    let mut starts: Vec<[f64; 2]> = Vec::with_capacity(n);
    let mut tries = 0;
    while starts.len() < n {
        let p = [rng.random_range(-e..e), rng.random_range(-e..e)];
        tries += 1;
        let spacing = if tries > 10_000 { 0.0 } else { 1.2 };
        if starts
            .iter()
            .all(|q| (q[0] - p[0]).hypot(q[1] - p[1]) >= spacing)
        {
            starts.push(p);
        }
    }
    let [lo, hi] = orca.pref_speed;
    let mut goals = Vec::with_capacity(n);
    let mut speeds = Vec::with_capacity(n);
    for _ in 0..n {
        goals.push([rng.random_range(-e..e), rng.random_range(-e..e)]);
        speeds.push(if hi > lo {
            rng.random_range(lo..hi)
        } else {
            lo
        });
    }
    let agents = starts
        .iter()
        .map(|&p| Agent {
            position: p,
            velocity: [0.0, 0.0],
            pref_velocity: [0.0, 0.0],
            radius,
            max_speed: orca.max_speed,
            time_horizon: orca.time_horizon,
            time_horizon_obst: WorldConfig::default().human_time_horizon_obst,
            neighbor_dist: orca.neighbor_dist,
            max_neighbors: orca.max_neighbors,
            passive: false,
        })
        .collect();
    let dt = orca.time_step;
    let mut sim = OrcaCrowd::new(dt, agents, &[]);
    let steps = (walkers.duration.max(0.0) / dt).ceil() as usize;
    let mut samples: Vec<Vec<([f64; 2], [f64; 2])>> = Vec::with_capacity(steps + 1);
    for _ in 0..steps {
        for ((a, g), &s) in sim.agents.iter_mut().zip(goals.iter_mut()).zip(&speeds) {
            if (g[0] - a.position[0]).hypot(g[1] - a.position[1]) < orca.goal_tolerance {
                *g = [rng.random_range(-e..e), rng.random_range(-e..e)];
            }
            a.pref_velocity = human_pref(a.position, *g, s, dt);
        }
        let before: Vec<[f64; 2]> = sim.agents.iter().map(|a| a.position).collect();
        sim.step();
        samples.push(
            before
                .into_iter()
                .zip(&sim.agents)
                .map(|(p, a)| (p, a.velocity))
                .collect(),
        );
    }
    let last = sim
        .agents
        .iter()
        .map(|a| (a.position, a.velocity))
        .collect();
    samples.push(last);
    Crowd {
        dt,
        radius,
        samples,
        velocity_hold: true,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn orca_crowd_is_seeded_and_consistent() {
        let w = WalkerConfig::default();
        let o = OrcaWalkerConfig::default();
        let a = orca_crowd(&w, &o, 3);
        let b = orca_crowd(&w, &o, 3);
        assert_eq!(a.at(12.34), b.at(12.34));
        assert_ne!(a.at(12.34), orca_crowd(&w, &o, 4).at(12.34));
        assert_eq!(a.len(), 10);
        assert!((a.duration() - 60.0).abs() < 1e-9);
        // Positions are the integral of the held velocities, speeds bounded,
        // everybody moves most of the time, bodies do not pass through.
        let mut moving = 0;
        for k in 0..2399 {
            let t = k as f64 * 0.025;
            let (h0, h1) = (a.at(t), a.at(t + 0.01));
            for (x, y) in h0.iter().zip(&h1) {
                let s = x.velocity[0].hypot(x.velocity[1]);
                assert!(s <= 1.5 + 1e-9, "{x:?}");
                moving += (s > 0.3) as usize;
                let frac = t / 0.25 - (t / 0.25).floor();
                if frac > 1e-6 && frac < 0.96 - 1e-6 {
                    for ax in 0..2 {
                        let v = (y.position[ax] - x.position[ax]) / 0.01;
                        assert!((v - x.velocity[ax]).abs() < 1e-6, "{v} vs {x:?}");
                    }
                }
            }
        }
        assert!(moving > 2399 * 10 * 8 / 10, "{moving}");
        assert!(a.min_separation() > 0.45, "{}", a.min_separation());
    }

    #[test]
    fn bad_parameters_fall_back_to_defaults() {
        let w = WalkerConfig {
            duration: 5.0,
            ..Default::default()
        };
        let bad = OrcaWalkerConfig {
            time_step: f64::NAN,
            ..Default::default()
        };
        assert!(bad.validate().is_err());
        let c = orca_crowd(&w, &bad, 1);
        assert_eq!(
            c.at(2.0),
            orca_crowd(&w, &OrcaWalkerConfig::default(), 1).at(2.0)
        );
    }
}
