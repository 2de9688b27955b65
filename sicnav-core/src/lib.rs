//! Shared, dependency-light core of sicnav.
//!
//! * [`real::Real`]: the scalar trait every formula of the project is written
//!   against, so that one piece of code is evaluated in `f64` (simulation,
//!   checks) and traced symbolically (code generation).
//! * [`orca`]: the ORCA half-plane geometry of RVO2 2.0, generic over
//!   [`real::Real`].
#![warn(missing_docs)]

pub mod config;
pub mod layout;
pub mod ldl;
pub mod model;
pub mod nav;
pub mod orca;
pub mod problem;
pub mod real;

pub use real::Real;
