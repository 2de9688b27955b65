//! Generated solvers.
