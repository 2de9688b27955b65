//! The IPOPT reference solver (feature `ipopt`).
use sicnav_core::nav::Observation;
use sicnav_runtime::mpc::{Mpc, MpcResult};

/// Solves the same NLP with IPOPT.
#[cfg(feature = "ipopt")]
pub fn solve_ipopt(mpc: &mut Mpc, obs: &Observation) -> Result<MpcResult, String> {
    Ok(sicnav_runtime::reference::solve_with_ipopt(mpc, obs))
}

/// Solves the same NLP with IPOPT (not built in).
#[cfg(not(feature = "ipopt"))]
pub fn solve_ipopt(_mpc: &mut Mpc, _obs: &Observation) -> Result<MpcResult, String> {
    Err(
        "this build has no IPOPT: install coinor-libipopt-dev and build with `--features ipopt`"
            .into(),
    )
}
