//! Independent checks of a solved MPC instance: the lower level recomputed
//! from the predicted states by a solver that shares nothing with the
//! generated NLP (Clarabel), for the tests and for `sicnav verify`.
use crate::mpc::orca_qp::{affine_constraints, solve_orca_qp, OrcaQp, OrcaScene};
use crate::mpc::{Mpc, MpcResult, Role};
use sicnav_core::model::pref_velocity;
use sicnav_core::nav::Observation;

/// How far a solution's ORCA humans are from RVO2's ORCA at their own
/// predicted states, over every ORCA-modelled human and step.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LowerLevelCheck {
    /// Largest `|v_predicted - v_orca|` per component (m/s), `v_orca` the
    /// optimum of that human's ORCA QP rebuilt from the predicted states of
    /// the robot, the other ORCA humans and the segments, solved by Clarabel;
    /// infinite where the QP has no solution or a human is missing.
    pub velocity_error: f64,
    /// Largest difference between the preferred velocity the solution
    /// reports and the one recomputed from the observed human (m/s).
    pub pref_velocity_error: f64,
    /// ORCA QPs solved (humans x steps).
    pub qps: usize,
}

/// Recomputes every ORCA-modelled human's lower level of `r`, the solution
/// of `mpc` for `obs` (see [`LowerLevelCheck`]). Every segment of the NLP
/// enters every QP (the NLP gives each human only its nearest ones, so this
/// is the stricter test).
pub fn lower_level_error(mpc: &Mpc, obs: &Observation, r: &MpcResult) -> LowerLevelCheck {
    let cfg = mpc.config();
    let dt = cfg.sizes.dt;
    let margin = cfg.orca.radius_margin;
    let orca: Vec<_> = r
        .humans
        .iter()
        .filter(|h| matches!(h.role, Role::Orca(_)))
        .collect();
    let segs: Vec<([f64; 2], [f64; 2], bool)> =
        r.segments_used.iter().map(|s| (s[0], s[1], true)).collect();
    let mut out = LowerLevelCheck::default();
    let horizon = cfg.sizes.horizon;
    for t in 0..horizon.min(r.robot_plan.len()) {
        let x = r.robot_plan[t];
        let robot = (
            [x[0], x[1]],
            [x[3] * x[2].cos(), x[3] * x[2].sin()],
            obs.robot_radius + margin,
        );
        for (j, h) in orca.iter().enumerate() {
            let (Some(s), Some(next), Some(h0)) = (
                h.states.get(t),
                h.states.get(t + 1),
                obs.humans.iter().find(|o| o.id == h.id),
            ) else {
                out.velocity_error = f64::INFINITY;
                continue;
            };
            let others: Vec<_> = orca
                .iter()
                .enumerate()
                .filter(|(k, o)| *k != j && o.states.len() > t)
                .map(|(_, o)| {
                    (
                        [o.states[t][0], o.states[t][1]],
                        [o.states[t][2], o.states[t][3]],
                        o.radius,
                        true,
                    )
                })
                .collect();
            let scene = OrcaScene {
                pos: [s[0], s[1]],
                vel: [s[2], s[3]],
                radius: h.radius,
                robot: Some(robot),
                others: &others,
                segments: &segs,
                inv_tau: 1.0 / cfg.orca.time_horizon,
                inv_tau_obst: 1.0 / cfg.orca.time_horizon_obst,
                inv_dt: 1.0 / dt,
                responsibility: cfg.orca.responsibility,
            };
            let goal = [
                h0.position[0] + cfg.orca.intent_horizon * h0.velocity[0],
                h0.position[1] + cfg.orca.intent_horizon * h0.velocity[1],
            ];
            let speed = (h0.velocity[0].powi(2) + h0.velocity[1].powi(2)).sqrt();
            let vp = pref_velocity([s[0], s[1]], goal, speed, cfg.orca.human_max_speed, dt);
            if let Some(reported) = h.pref_velocities.get(t) {
                out.pref_velocity_error = out
                    .pref_velocity_error
                    .max((vp[0] - reported[0]).abs())
                    .max((vp[1] - reported[1]).abs());
            }
            let qp = OrcaQp {
                affine: affine_constraints(&scene),
                v_pref: vp,
                v_max: cfg.orca.human_max_speed,
                w_xi: cfg.orca.slack_weight,
            };
            out.qps += 1;
            match solve_orca_qp(&qp) {
                Some(sol) => {
                    out.velocity_error = out
                        .velocity_error
                        .max((next[2] - sol.v[0]).abs())
                        .max((next[3] - sol.v[1]).abs());
                }
                None => out.velocity_error = f64::INFINITY,
            }
        }
    }
    out
}
