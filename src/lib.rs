//! sicnav: safe and interactive crowd navigation with a bilevel MPC whose
//! solvers are generated per model. This facade re-exports the workspace.
pub use sicnav_core as core;
pub use sicnav_mapping as mapping;
pub use sicnav_perception as perception;
pub use sicnav_runtime as runtime;
pub use sicnav_sim as sim;
