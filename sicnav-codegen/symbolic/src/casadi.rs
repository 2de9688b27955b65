//! CasADi export (placeholder until the exporter lands).
/// Python script rebuilding `f` in CasADi SX.
pub fn casadi_script(
    _f: &crate::Function,
    _objective: Option<usize>,
    _constraints: core::ops::Range<usize>,
) -> String {
    unimplemented!("casadi_script: not implemented yet")
}
