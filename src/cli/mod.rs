//! One module per subcommand; each owns its arguments and its `run`.
pub mod bench_solve;
pub mod corridor;
pub mod eval_tracking;
pub mod orca_step;
pub mod plan;
pub mod plot;
pub mod reference;
pub mod solve;
