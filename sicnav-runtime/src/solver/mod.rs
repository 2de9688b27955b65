//! The solver runtime: evaluation of generated NLPs and the interior-point method.
pub mod eval;
pub mod ipm;

pub use ipm::{Info, Ipm, Settings, SetupError, Status};
