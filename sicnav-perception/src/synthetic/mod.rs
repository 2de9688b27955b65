//! Synthetic data: ORCA and scripted ground-truth crowds, a noisy delayed detector, the tracking
//! benchmark, a lidar-scene generator for the centroid filter, and the plot.
//!
//! **API for the simulator** (tracker in the loop): build a
//! [`TrackedCrowd`] once per episode and call
//! [`TrackedCrowd::observe`]`(t, &humans, robot_position)` every control cycle
//! with the simulator's true humans ([`GroundTruthHuman`]); it returns the
//! confirmed tracks projected to `t` as `Vec<sicnav_core::nav::HumanObs>`,
//! ready for `Observation::humans`.

pub mod eval;
pub mod lidar;
pub mod orca_walkers;
pub mod plot;
pub mod sensor;
pub mod walkers;

pub use eval::{run as run_benchmark, truth_crowd, EvalConfig, EvalReport, EvalTrace, TruthSource};
pub use orca_walkers::{orca_crowd, OrcaWalkerConfig};
pub use sensor::{DetectorConfig, DetectorModel, SyntheticFrame, TrackedCrowd};
pub use walkers::{Crowd, GroundTruthHuman, WalkerConfig};
