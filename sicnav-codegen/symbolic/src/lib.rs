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
//! | [`Function::gradient_lagrangian`]`(obj, cons)` | `1 x n_x` | `(0, col)` by `col` | `x`, `[p..., sigma, lambda_0.., lambda_{m-1}]` |
//! | [`Function::hessian_lagrangian`]`(obj, cons)` | `n_x x n_x`, lower triangle `row >= col` | by `(col, row)` (CSC) | `x`, `[p..., sigma, lambda_0.., lambda_{m-1}]` |
//!
//! with `values` output `k` the value of `entries[k]`. Only structurally
//! non-zero entries (after simplification) are listed.
//!
//! # Emitted code
//!
//! Each DAG node used more than once (or used by a selection: `if_else`,
//! `min`, `max`, a comparison) becomes a `let tK = ...;` temporary; a node
//! used once by arithmetic is written inline into its user as long as the
//! inline expression stays small (at most [`INLINE_SIZE`] operations), so the
//! code reads like the formula without deep nesting. Parentheses are emitted
//! only where Rust precedence needs them, never re-associating anything, so
//! the evaluation order (and every rounding) is the interpreter's.
//!
//! | node | emitted |
//! |---|---|
//! | constant | shortest round-trip literal (`{:?}`), `f64::NAN`, `f64::INFINITY` |
//! | `x[i]`, `p[i]` | `x[i]`, `p[i]` |
//! | `a + b`, `a - b`, `a * b`, `a / b`, `-a` | the operator |
//! | `sqrt`, `sin`, `cos`, `exp`, `abs`, `powi` | the `f64` method |
//! | `min(a, b)` | `if b < a { b } else { a }` |
//! | `max(a, b)` | `if b > a { b } else { a }` |
//! | `a < b`, `a <= b` | `if a < b { 1.0 } else { 0.0 }` |
//! | `if_else(c, a, b)` | `if c != 0.0 { a } else { b }` (`if a < b { .. }` when `c` is a comparison used only there) |
//!
//! Bodies longer than [`CHUNK_STATEMENTS`] statements are split into private
//! `#[inline(never)]` functions `<name>_part_0, <name>_part_1, ..` (emitted right after
//! it) called in order, sharing
//! the temporaries they pass on through a thread-local array `w` (see
//! [`emit_function`]); this keeps rustc/LLVM time linear in the code size.
//!
//! With [`EmitOptions::lazy_branches`] (off by default), nodes used only
//! inside one branch of an `if_else` are computed inside that branch:
//! `let t = if c { let u = ..; a } else { b };`.
//!
//! # Simplification
//!
//! The graph is an arena of nodes in creation order. Every node only
//! refers to nodes created before it, so index order is a topological order.
//! Constructors look a node up before inserting it (hash-consing: the same
//! operation on the same children is the same node, which is what makes common
//! subexpressions shared) and apply constant folding and a few cheap algebraic
//! identities first.
//!
//! Simplification rules (all exact in IEEE arithmetic for finite operands; the
//! ones marked `*` assume finite operands, as the generated code does):
//!
//! | rule | |
//! |---|---|
//! | `op(c1, c2, ..)` with constant operands | folded with the `f64` semantics of `sicnav_core::Real` |
//! | `x + 0`, `0 + x`, `x - 0`, `x * 1`, `1 * x`, `x / 1` | `x` |
//! | `x * 0`, `0 * x`, `0 / x` `*` | `0` |
//! | `x - x` `*` | `0` |
//! | `0 - x`, `x * -1`, `-1 * x`, `x / -1` | `-x` |
//! | `--x` | `x` |
//! | `x + -y` / `-x + y` / `x - -y` | `x - y` / `y - x` / `x + y` |
//! | `-x * -y`, `-x / -y` | `x * y`, `x / y` |
//! | `x + c` with a constant `c < 0` | `x - (-c)` |
//! | `-(a - b)` | `b - a` (up to the sign of a zero) |
//! | `a + b`, `a * b` | operands ordered by node index (IEEE `+` and `*` commute exactly) |
//! | `powi(x, 0)`, `powi(x, 1)` | `1`, `x` |
//! | `abs(-x)`, `abs(abs(x))` | `abs(x)` |
//! | `min(x, x)`, `max(x, x)` | `x` |
//! | `x < x`, `x <= x` `*` | `0`, `1` |
//! | `if_else(c, a, b)` with constant `c` | `a` if `c != 0`, else `b` |
//! | `if_else(c, a, a)` | `a` |
//! | `if_else(cmp, 1, 0)` where `cmp` is a comparison | `cmp` |
//!
//! # Differentiation
//!
//! **Local partials.** Every node `n = op(a, b, ..)` has, per differentiable
//! child, a weight `w` with `dn = sum w * dchild`:
//!
//! | node | weights |
//! |---|---|
//! | `a + b`, `a - b` | `1`, `±1` |
//! | `a * b` | `b`, `a` |
//! | `a / b` | `1 / b`, `-n / b` |
//! | `-a`, `sqrt a`, `sin a`, `cos a`, `exp a` | `-1`, `0.5 / n`, `cos a`, `-sin a`, `n` |
//! | `abs a` | `sign a = (0 < a) - (a < 0)` (zero at zero) |
//! | `powi(a, k)` | `k * powi(a, k - 1)` |
//! | `min(a, b)` (`= b` if `b < a` else `a`) | selects: `b` where `b < a`, else `a` (the first on ties) |
//! | `max(a, b)` (`= b` if `b > a` else `a`) | selects: `b` where `a < b`, else `a` (the first on ties) |
//! | `if_else(c, a, b)` | selects: `a` where `c != 0`, else `b`; none for `c` |
//! | `a < b`, `a <= b` | none (zero derivative) |
//!
//! A *select* weight applied to a derivative `d` gives `if_else(c, d, 0)` (or
//! `if_else(c, 0, d)`): the derivative follows the active branch.
//!
//! **Jacobians** use sparse forward ("vertex") mode: every node carries the
//! sorted list of its non-zero partial derivatives with respect to the inputs
//! it structurally depends on, `dn = sum_children w * dchild`, merged entry by
//! entry (an `if_else` whose two branches both vary gets one
//! `if_else(c, da_j, db_j)` per entry). This is one sweep with all seeds at
//! once; it never computes a structurally zero entry and costs no more nodes
//! than colored forward mode.
//!
//! **Gradients** use reverse mode: adjoints `bar[child] += w * bar[n]` in
//! reverse topological order, seeded at the outputs.
//!
//! **Hessians of the Lagrangian** are forward-over-reverse: the reverse sweep
//! builds the gradient of `L = sigma * f + sum_i lambda_i g_i` as expressions
//! (with `sigma`, `lambda` extra parameters), then the sparse forward sweep
//! differentiates those gradient expressions once more. Only the lower triangle
//! is kept, and each node only carries the derivative columns some lower-triangle
//! entry below it needs. Entries whose expression simplified to the constant `0` are dropped.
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
pub use function::{Function, JacobianHessian, SparseFunction};
