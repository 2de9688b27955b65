//! The cheap reference planners (no solver needed) and the factory type the
//! benchmark builds methods from.
//!
//! * [`orca::OrcaPlanner`] (`orca`): the robot as an ORCA agent (RVO2
//!   semantics, the observed humans as agents, the walls as obstacles), its
//!   holonomic velocity turned into a unicycle command;
//! * [`dwa::DwaPlanner`] (`dwa`): a dynamic-window planner that samples the
//!   commands reachable within one control period and rolls them out against
//!   constant-velocity humans.
//!
//! The MPC methods (`sicnav`, `cvmm`) live in `sicnav-runtime` and are
//! registered by the command-line tool.
use sicnav_core::nav::Planner;
use std::sync::Arc;

pub mod dwa;
pub mod orca;

/// Builds a fresh planner for one episode (so episodes can run in parallel).
pub type PlannerFactory = Arc<dyn Fn() -> Result<Box<dyn Planner>, String> + Send + Sync>;

/// The planners of this crate.
pub const BUILTIN: &[&str] = &["orca", "dwa"];

/// The factory of a planner of this crate, by method name.
pub fn builtin(name: &str) -> Option<PlannerFactory> {
    match name {
        "orca" => Some(Arc::new(|| {
            Ok(Box::new(orca::OrcaPlanner::default()) as Box<dyn Planner>)
        })),
        "dwa" => Some(Arc::new(|| {
            Ok(Box::new(dwa::DwaPlanner::default()) as Box<dyn Planner>)
        })),
        _ => None,
    }
}

/// Heading-following conversion of a desired planar velocity into a
/// unicycle command: turn towards it with gain `k_omega` (capped at
/// `omega_max`), drive at its speed times `cos(heading error)` (zero when the
/// error exceeds 90 degrees).
pub fn follow_velocity(
    desired: [f64; 2],
    theta: f64,
    k_omega: f64,
    omega_max: f64,
) -> sicnav_core::nav::Command {
    let speed = (desired[0] * desired[0] + desired[1] * desired[1]).sqrt();
    if !speed.is_finite() || speed < 1e-6 {
        return sicnav_core::nav::Command { v: 0.0, omega: 0.0 };
    }
    let mut err = desired[1].atan2(desired[0]) - theta;
    err = (err + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI;
    let omega = (k_omega * err).clamp(-omega_max, omega_max);
    let v = if err.abs() < std::f64::consts::FRAC_PI_2 {
        speed * err.cos()
    } else {
        0.0
    };
    sicnav_core::nav::Command { v, omega }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn follow_velocity_turns_and_drives() {
        let c = follow_velocity([1.0, 0.0], 0.0, 2.0, 1.0);
        assert!((c.v - 1.0).abs() < 1e-12 && c.omega.abs() < 1e-12);
        let c = follow_velocity([0.0, 1.0], 0.0, 2.0, 1.0);
        assert!(c.v.abs() < 1e-9 && (c.omega - 1.0).abs() < 1e-12);
        let c = follow_velocity([-1.0, -0.01], 0.0, 2.0, 1.0);
        assert_eq!(c.v, 0.0);
        assert!(c.omega.abs() == 1.0);
        let c = follow_velocity([f64::NAN, 0.0], 0.0, 2.0, 1.0);
        assert_eq!((c.v, c.omega), (0.0, 0.0));
    }

    #[test]
    fn builtin_factories() {
        for name in BUILTIN {
            let p = builtin(name).unwrap()().unwrap();
            assert_eq!(p.name(), *name);
        }
        assert!(builtin("sicnav").is_none());
    }
}
