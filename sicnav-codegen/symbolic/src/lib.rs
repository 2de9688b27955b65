//! Symbolic engine of the sicnav code generator.
//!
//! Formulas written once over [`sicnav_core::Real`] are traced with [`Expr`]
//! into a [`Function`] (a hash-consed, topologically ordered scalar DAG),
//! differentiated into sparse Jacobians, gradients and Lagrangian Hessians
//! ([`SparseFunction`]), emitted as plain Rust ([`emit_function`]) and exported
//! to CasADi ([`casadi_script`]) for independent cross-checks.
//!
//! # Contract of an emitted function
//!
//! `emit_function(name, f)` emits
//! `pub fn name(x: &[f64], p: &[f64], out: &mut [f64])` with
//!
//! * `x.len() == f.n_x()`: the decision variables, in the order of the `x`
//!   slice handed to the traced closure;
//! * `p.len() == f.n_p()`: the parameters, in the order of the `p` slice;
//! * `out.len() == f.n_out()`: every `out[k]` is written, `out[k]` being the
//!   `k`-th expression returned by the closure.
//!
//! The lengths are checked by a `debug_assert!`. The body is straight-line
//! code with no allocation and no dependency beyond `f64` methods; its values
//! are those of [`Function::eval`] (the `f64` semantics of `Real`: `min`/`max`
//! return the first argument on ties, comparisons give `1.0`/`0.0`,
//! `if_else(c, a, b)` is `a` where `c != 0.0`).
//!
//! Derivative functions keep the same convention:
//!
//! | producer | rows x cols | `entries` order | `values` inputs |
//! |---|---|---|---|
//! | [`Function::jacobian`]`(rows)` | `rows.len() x n_x` | `(row - rows.start, col)` by `(row, col)` (CSR) | `x`, `p` |
//! | [`Function::gradient`]`(k)` | `1 x n_x` | `(0, col)` by `col` | `x`, `p` |
//! | [`Function::hessian_lagrangian`]`(obj, cons)` | `n_x x n_x`, lower triangle `row >= col` | by `(col, row)` (CSC) | `x`, `[p..., sigma, lambda_0.., lambda_{m-1}]` |
//!
//! with `values` output `k` the value of `entries[k]`. Only structurally
//! non-zero entries (after simplification) are listed.
//!
//! # Determinism
//! Nodes are kept in creation order and every map used for output is ordered by
//! index, so the same tracing gives byte-identical emitted text.
#![warn(missing_docs)]

mod ad;
mod casadi;
mod emit;
mod expr;
mod function;
mod graph;

pub use casadi::casadi_script;
pub use emit::{
    emit_const_f64, emit_const_u32, emit_const_usize, emit_function, emit_function_with,
    f64_literal, format_file, EmitOptions, CHUNK_STATEMENTS, INLINE_SIZE,
};
pub use expr::Expr;
pub use function::{Function, SparseFunction};
