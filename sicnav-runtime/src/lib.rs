//! sicnav runtime: the interior-point solver over generated problems and the
//! MPC loop around it.
#![warn(missing_docs)]

pub mod mpc;
#[cfg(feature = "ipopt")]
pub mod reference;
pub mod scenario;
pub mod situations;
pub mod solver;
pub mod verify;
