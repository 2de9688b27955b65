//! A dynamic-window planner (Fox, Burgard, Thrun 1997): sample the
//! `(v, omega)` commands reachable within one control period under the
//! acceleration limits, roll each out at constant command over a short
//! horizon against humans moving at their observed (constant) velocities,
//! discard those that collide soonest, and score the rest by progress to the
//! goal, clearance and speed.
use super::super::world::unicycle;
use crate::obstacles::dist_sq_point_segment;
use sicnav_core::config::Robot;
use sicnav_core::nav::{Command, Observation, PlanOutput, PlanStatus, Planner};
use sicnav_core::real::v2;
use std::time::Instant;

/// Settings of the dynamic-window planner.
#[derive(Clone, Debug, PartialEq)]
pub struct DwaSettings {
    /// Robot limits.
    pub robot: Robot,
    /// Control period (s): the window is what the limits allow within it.
    pub dt: f64,
    /// Rollout horizon (s).
    pub horizon: f64,
    /// Rollout step (s).
    pub step: f64,
    /// Speed samples.
    pub n_v: usize,
    /// Angular-rate samples.
    pub n_omega: usize,
    /// Extra clearance kept to humans and walls (m).
    pub margin: f64,
    /// Weight of the distance to the goal at the end of the rollout.
    pub w_goal: f64,
    /// Weight of the clearance reward (capped at `clear_cap`).
    pub w_clear: f64,
    /// Clearance beyond which no more reward is given (m).
    pub clear_cap: f64,
    /// Weight of the speed reward.
    pub w_speed: f64,
}

impl Default for DwaSettings {
    fn default() -> Self {
        DwaSettings {
            robot: Robot::default(),
            dt: 0.25,
            horizon: 2.0,
            step: 0.125,
            n_v: 9,
            n_omega: 15,
            margin: 0.05,
            w_goal: 1.0,
            w_clear: 0.6,
            clear_cap: 0.5,
            w_speed: 0.3,
        }
    }
}

/// The `dwa` method.
#[derive(Clone, Debug, Default)]
pub struct DwaPlanner {
    /// Settings.
    pub settings: DwaSettings,
}

impl Planner for DwaPlanner {
    fn name(&self) -> &str {
        "dwa"
    }
    fn reset(&mut self) {}
    fn plan(&mut self, obs: &Observation) -> PlanOutput {
        let t0 = Instant::now();
        let s = &self.settings;
        let r = &s.robot;
        let (v0, w0) = (obs.robot.v, obs.robot.omega);
        let v_lo = r.v_min.max(0.0).max(v0 - r.decel_max * s.dt).min(r.v_max);
        let v_hi = r.v_max.min(v0 + r.accel_max * s.dt).max(v_lo);
        let w_lo = (-r.omega_max).max(w0 - r.omega_dot_max * s.dt);
        let w_hi = r.omega_max.min(w0 + r.omega_dot_max * s.dt).max(w_lo);
        let steps = (s.horizon / s.step).round().max(1.0) as usize;
        let start = [obs.robot.x, obs.robot.y, obs.robot.theta];
        let goal = obs.goal;
        let d0 = v2::norm_sq(v2::sub(goal, [start[0], start[1]])).sqrt();
        let lerp = |lo: f64, hi: f64, k: usize, n: usize| {
            if n <= 1 {
                lo
            } else {
                lo + (hi - lo) * k as f64 / (n - 1) as f64
            }
        };
        // (collision-free time, score, command, rollout)
        let mut best: Option<(f64, f64, Command, Vec<[f64; 2]>)> = None;
        for iv in 0..s.n_v {
            let v = lerp(v_lo, v_hi, iv, s.n_v);
            for iw in 0..s.n_omega {
                let w = lerp(w_lo, w_hi, iw, s.n_omega);
                let mut pose = start;
                let mut min_clear = f64::INFINITY;
                let mut t_free = s.horizon;
                let mut best_goal = d0;
                let mut path = vec![[start[0], start[1]]];
                for k in 1..=steps {
                    let t = k as f64 * s.step;
                    pose = unicycle(pose, v, w, s.step);
                    let p = [pose[0], pose[1]];
                    path.push(p);
                    let mut c = f64::INFINITY;
                    for h in &obs.humans {
                        let hp = v2::add(h.position, v2::scale(t, h.velocity));
                        c = c.min(
                            v2::norm_sq(v2::sub(p, hp)).sqrt()
                                - obs.robot_radius
                                - h.radius
                                - s.margin,
                        );
                    }
                    for seg in &obs.segments {
                        c = c.min(
                            dist_sq_point_segment(seg[0], seg[1], p).sqrt()
                                - obs.robot_radius
                                - s.margin,
                        );
                    }
                    min_clear = min_clear.min(c);
                    if c < 0.0 && t_free >= s.horizon {
                        t_free = t - s.step;
                    }
                    best_goal = best_goal.min(v2::norm_sq(v2::sub(goal, p)).sqrt());
                }
                let score = -s.w_goal * best_goal
                    + s.w_clear * min_clear.clamp(0.0, s.clear_cap)
                    + s.w_speed * v;
                let cand = (t_free, score, Command { v, omega: w }, path);
                let better = match &best {
                    None => true,
                    Some((bt, bs, _, _)) => {
                        // Prefer later first contact; among collision-free ones, the best score.
                        t_free > *bt + 1e-9 || ((t_free - *bt).abs() <= 1e-9 && score > *bs)
                    }
                };
                if better {
                    best = Some(cand);
                }
            }
        }
        let (t_free, _, mut command, path) = best.unwrap_or((0.0, 0.0, Command::default(), vec![]));
        let mut status = PlanStatus::Converged;
        if t_free < s.horizon {
            // Every rollout collides: brake as hard as allowed, keep the safest turn.
            command.v = v_lo;
            status = PlanStatus::Fallback;
        }
        if !command.v.is_finite() || !command.omega.is_finite() {
            command = Command::default();
            status = PlanStatus::Fallback;
        }
        PlanOutput {
            command,
            status,
            solve_time_s: t0.elapsed().as_secs_f64(),
            iterations: 0,
            robot_plan: path,
            human_predictions: obs
                .humans
                .iter()
                .map(|h| {
                    (
                        h.id,
                        (0..=steps)
                            .map(|k| v2::add(h.position, v2::scale(k as f64 * s.step, h.velocity)))
                            .collect(),
                    )
                })
                .collect(),
        }
    }
}
