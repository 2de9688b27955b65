//! The robot as an ORCA agent: each cycle, one RVO2 velocity computation for
//! the robot among the observed humans (agents at their observed velocities)
//! and the observed walls, from its preferred velocity towards the goal;
//! the result is followed with [`super::follow_velocity`].
use crate::crowd::{Agent, Crowd};
use sicnav_core::config::Robot;
use sicnav_core::nav::{Observation, PlanOutput, PlanStatus, Planner};
use sicnav_core::real::v2;
use std::time::Instant;

/// Settings of the ORCA robot.
#[derive(Clone, Debug, PartialEq)]
pub struct OrcaSettings {
    /// Robot limits (speed cap, angular-rate cap).
    pub robot: Robot,
    /// Time horizon against humans (s).
    pub time_horizon: f64,
    /// Time horizon against walls (s).
    pub time_horizon_obst: f64,
    /// Extra radius (m).
    pub radius_margin: f64,
    /// Neighbour distance (m).
    pub neighbor_dist: f64,
    /// Heading gain of the velocity follower (1/s).
    pub k_omega: f64,
    /// Time step used by ORCA's collision branch (s).
    pub time_step: f64,
}

impl Default for OrcaSettings {
    fn default() -> Self {
        OrcaSettings {
            robot: Robot::default(),
            time_horizon: 2.0,
            time_horizon_obst: 0.5,
            radius_margin: 0.05,
            neighbor_dist: 10.0,
            k_omega: 2.5,
            time_step: 0.25,
        }
    }
}

/// The `orca` method.
#[derive(Clone, Debug, Default)]
pub struct OrcaPlanner {
    /// Settings.
    pub settings: OrcaSettings,
}

impl Planner for OrcaPlanner {
    fn name(&self) -> &str {
        "orca"
    }
    fn reset(&mut self) {}
    fn plan(&mut self, obs: &Observation) -> PlanOutput {
        let t0 = Instant::now();
        let s = &self.settings;
        let p = [obs.robot.x, obs.robot.y];
        let to_goal = v2::sub(obs.goal, p);
        let dist = v2::norm_sq(to_goal).sqrt();
        let speed = s.robot.v_max.min(dist / s.time_step);
        let pref = if dist > 1e-9 {
            v2::scale(speed / dist, to_goal)
        } else {
            [0.0, 0.0]
        };
        let mk = |position, velocity, radius, max_speed| Agent {
            position,
            velocity,
            pref_velocity: [0.0, 0.0],
            radius,
            max_speed,
            time_horizon: s.time_horizon,
            time_horizon_obst: s.time_horizon_obst,
            neighbor_dist: s.neighbor_dist,
            max_neighbors: 10,
            passive: false,
        };
        let mut agents = vec![mk(
            p,
            obs.robot.velocity(),
            obs.robot_radius + s.radius_margin,
            s.robot.v_max,
        )];
        agents[0].pref_velocity = pref;
        for h in &obs.humans {
            agents.push(mk(h.position, h.velocity, h.radius, 2.0));
        }
        let mut crowd = Crowd::new(s.time_step, agents, &obs.segments);
        let v = crowd.compute_new_velocity(0);
        let mut command = super::follow_velocity(v, obs.robot.theta, s.k_omega, s.robot.omega_max);
        // The unicycle moves along its heading, not along the ORCA velocity: take
        // the largest speed along the heading (up to the follower's) that keeps
        // the wall lines, and the agent lines where possible.
        let heading = [obs.robot.theta.cos(), obs.robot.theta.sin()];
        let (lines, n_obst) = crowd.last_lines();
        let ok = |speed: f64, lines: &[sicnav_core::orca::Line<f64>]| {
            let vel = v2::scale(speed, heading);
            lines
                .iter()
                .all(|l| v2::det(l.direction, v2::sub(vel, l.point)) >= -1e-9)
        };
        let n = 20;
        let candidates: Vec<f64> = (0..=n)
            .rev()
            .map(|k| command.v * k as f64 / n as f64)
            .collect();
        command.v = candidates
            .iter()
            .copied()
            .find(|&sp| ok(sp, lines))
            .or_else(|| {
                candidates
                    .iter()
                    .copied()
                    .find(|&sp| ok(sp, &lines[..n_obst]))
            })
            .unwrap_or(0.0);
        let plan: Vec<[f64; 2]> = (0..=8)
            .map(|k| v2::add(p, v2::scale(0.25 * k as f64, v)))
            .collect();
        PlanOutput {
            command,
            status: PlanStatus::Converged,
            solve_time_s: t0.elapsed().as_secs_f64(),
            iterations: 0,
            robot_plan: plan,
            human_predictions: Vec::new(),
        }
    }
}
