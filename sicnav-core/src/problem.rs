//! The contract between generated solvers and the runtime.
//!
//! A generated model is an [`NlpDescriptor`]: a block-structured NLP
//!
//! ```text
//!   min  f(x; p) = sum_b cost_b(x_b; p_b)
//!   s.t. g_i(x; p) = 0      (rows with kind EQ)
//!        g_i(x; p) >= 0     (rows with kind INEQ)
//!        xl(p) <= x <= xu(p)   (|bound| >= BOUND_INF means none)
//! ```
//!
//! where every block instance `b` gathers its local variables
//! `x_b[i] = x[var_map[i]]` and parameters `p_b[i] = p[par_map[i]]` and
//! evaluates one kernel of its [`BlockKind`]. The kernels are emitted,
//! straight-line Rust; the tables are constants. See `GENERATED.md` at the
//! repository root for the full contract of each function.

/// Bounds at or beyond this magnitude are infinite.
pub const BOUND_INF: f64 = 1e19;
/// Row kind: equality `g = 0`.
pub const EQ: u8 = 0;
/// Row kind: inequality `g >= 0`.
pub const INEQ: u8 = 1;

/// A kernel signature: `(x_local, p_local, out)`.
pub type Kernel = fn(&[f64], &[f64], &mut [f64]);

/// One kind of block (a traced function and its derivatives).
#[derive(Debug)]
pub struct BlockKind {
    /// Name (`init`, `stage`).
    pub name: &'static str,
    /// Local variables.
    pub n_x: usize,
    /// Local parameters.
    pub n_p: usize,
    /// Local constraint rows.
    pub n_g: usize,
    /// `out[0] = cost, out[1 + i] = g_i` (length `1 + n_g`).
    pub eval: Kernel,
    /// Cost gradient values at `grad_cols`.
    pub grad: Kernel,
    /// Local columns of the cost gradient entries.
    pub grad_cols: &'static [u32],
    /// Constraint Jacobian values at `(jac_rows, jac_cols)`, sorted by (row, col).
    pub jac: Kernel,
    /// Local rows of the Jacobian entries.
    pub jac_rows: &'static [u32],
    /// Local columns of the Jacobian entries.
    pub jac_cols: &'static [u32],
    /// The Jacobian values (as [`Self::jac`]) followed by the lower triangle
    /// of the Hessian of `sigma cost + lambda . g` (at `(hess_rows,
    /// hess_cols)`), computed together: the Hessian's forward sweep yields
    /// the Jacobian almost for free. Its parameter vector is `[p_local,
    /// sigma, lambda (n_g)]`; `jac_rows.len() + hess_rows.len()` outputs.
    pub jac_hess: Kernel,
    /// Local rows of the Hessian entries (row >= col).
    pub hess_rows: &'static [u32],
    /// Local columns of the Hessian entries.
    pub hess_cols: &'static [u32],
    /// Row kinds ([`EQ`] / [`INEQ`]), length `n_g`.
    pub row_kinds: &'static [u8],
    /// Row names (for residual reports), length `n_g`.
    pub row_names: &'static [&'static str],
}

/// One instance of a block kind in the NLP.
#[derive(Debug)]
pub struct BlockInstance {
    /// Index into [`NlpDescriptor::kinds`].
    pub kind: usize,
    /// Instance name (`init`, `step 3`).
    pub name: &'static str,
    /// Global variable index of each local variable.
    pub var_map: &'static [u32],
    /// Global parameter index of each local parameter.
    pub par_map: &'static [u32],
    /// First global constraint row of this instance.
    pub row_offset: usize,
    /// First global Jacobian entry of this instance (entries are concatenated).
    pub jac_offset: usize,
    /// First global Hessian entry of this instance (entries are concatenated,
    /// duplicates summed in the KKT matrix).
    pub hess_offset: usize,
}

/// The KKT matrix structure, fixed at code generation.
///
/// `K = [[H + D_x, J^T], [J, -D_c]]` of size `n_x + n_g`, permuted by `perm`
/// (`Kp[i, j] = K[perm[i], perm[j]]`), stored as the upper triangle in CSC
/// (`ap`, `ai`). `etree` and `lnz` are the elimination tree and column counts
/// of its LDL^T factor.
#[derive(Debug)]
pub struct KktPattern {
    /// Dimension `n_x + n_g`.
    pub n: usize,
    /// Fill-reducing permutation (AMD), `perm[new] = old`.
    pub perm: &'static [u32],
    /// CSC column pointers of the permuted upper triangle (length n + 1).
    pub ap: &'static [u32],
    /// CSC row indices (sorted within each column).
    pub ai: &'static [u32],
    /// Elimination tree (`u32::MAX` for roots).
    pub etree: &'static [u32],
    /// Non-zeros per column of L.
    pub lnz: &'static [u32],
    /// Position in `ax` of each global Hessian entry.
    pub hess_pos: &'static [u32],
    /// Position in `ax` of each global Jacobian entry.
    pub jac_pos: &'static [u32],
    /// Position in `ax` of each diagonal element `K[i, i]` (original index i).
    pub diag_pos: &'static [u32],
}

/// A generated model.
#[derive(Debug)]
pub struct NlpDescriptor {
    /// Model name.
    pub model: &'static str,
    /// The model file's text (its defaults are the runtime's defaults).
    pub model_toml: &'static str,
    /// FNV-1a hash of the model file.
    pub model_hash: u64,
    /// Decision variables.
    pub n_x: usize,
    /// Parameters.
    pub n_p: usize,
    /// Constraint rows.
    pub n_g: usize,
    /// Global Jacobian entries.
    pub jac_nnz: usize,
    /// Global Hessian entries (with duplicates).
    pub hess_nnz: usize,
    /// Block kinds.
    pub kinds: &'static [BlockKind],
    /// Block instances, in row order.
    pub instances: &'static [BlockInstance],
    /// Variable bounds `(p, xl, xu)`.
    pub bounds: fn(&[f64], &mut [f64], &mut [f64]),
    /// KKT structure.
    pub kkt: KktPattern,
}

/// FNV-1a 64-bit hash (stable across platforms; used for model file hashes).
pub fn fnv1a(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf29ce484222325;
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x100000001b3);
    }
    h
}
