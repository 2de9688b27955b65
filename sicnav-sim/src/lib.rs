//! The sicnav crowd simulator and corridor benchmark.
//!
//! * [`crowd`]: ORCA crowds with the exact one-step semantics of RVO2 2.0,
//!   in double precision, built on the geometry of [`sicnav_core::orca`]
//!   (the same code the MPC's lower level is generated from), with
//!   [`lp`] (RVO2's linear programs) and [`obstacles`] (RVO2's obstacle
//!   graph and kd-tree, including edge splitting).
#![warn(missing_docs)]

pub mod bench;
pub mod contact;
pub mod crowd;
pub mod lp;
pub mod metrics;
pub mod obstacles;
pub mod oracle;
pub mod planners;
pub mod plot;
pub mod scenario;
pub mod step_io;
pub mod world;
