//! sicnav: safe and interactive crowd navigation with a bilevel MPC whose
//! solvers are generated per model. This facade re-exports the workspace.
pub use sicnav_core as core;
pub use sicnav_mapping as mapping;
pub use sicnav_perception as perception;
pub use sicnav_runtime as runtime;
pub use sicnav_sim as sim;

/// The model generated at build time from `SICNAV_MODEL=path/to/model.toml`.
#[cfg(sicnav_custom_model)]
#[allow(
    clippy::all,
    unused_parens,
    unused_variables,
    non_snake_case,
    missing_docs
)]
pub mod custom_model {
    include!(concat!(env!("OUT_DIR"), "/custom_model.rs"));
}

/// A generated model by name: the build-time custom model (if any) first,
/// then the checked-in ones.
pub fn find_model(name: &str) -> Option<&'static sicnav_core::problem::NlpDescriptor> {
    #[cfg(sicnav_custom_model)]
    if custom_model::NLP.model == name {
        return Some(&custom_model::NLP);
    }
    sicnav_generated::find(name)
}
