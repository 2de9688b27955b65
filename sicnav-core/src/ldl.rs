//! Sparse LDL^T factorisation of a symmetric quasi-definite matrix with a
//! structure fixed in advance (the QDLDL algorithm: up-looking, guided by the
//! elimination tree).
//!
//! The symbolic part ([`etree`]) runs once, in the code generator; its results
//! (elimination tree and column counts) are constants of the generated model.
//! [`LdlNumeric::new`] derives from them, once per solver, the pattern of every
//! row of L, so [`LdlNumeric::factor`] and [`LdlNumeric::solve`] are
//! arithmetic on fixed index lists and never allocate.
//!
//! The matrix is given as its upper triangle in CSC form (`ap`, `ai`, `ax`),
//! rows sorted within each column, every diagonal entry present.

/// Marker of an elimination-tree root.
pub const NONE: u32 = u32::MAX;

/// Symbolic analysis error.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum SymbolicError {
    /// An entry below the diagonal in the upper-triangular input.
    NotUpperTriangular {
        /// Row.
        row: usize,
        /// Column.
        col: usize,
    },
    /// A column without its diagonal entry.
    MissingDiagonal(usize),
}

/// Elimination tree and column counts of L for the upper triangle `(ap, ai)`.
pub fn etree(n: usize, ap: &[u32], ai: &[u32]) -> Result<(Vec<u32>, Vec<u32>), SymbolicError> {
    let mut work = vec![NONE; n];
    let mut lnz = vec![0u32; n];
    let mut tree = vec![NONE; n];
    for j in 0..n {
        work[j] = j as u32;
        let (a, b) = (ap[j] as usize, ap[j + 1] as usize);
        if !ai[a..b].iter().any(|&i| i as usize == j) {
            return Err(SymbolicError::MissingDiagonal(j));
        }
        for &row in &ai[a..b] {
            let mut i = row as usize;
            if i > j {
                return Err(SymbolicError::NotUpperTriangular { row: i, col: j });
            }
            while work[i] != j as u32 {
                if tree[i] == NONE {
                    tree[i] = j as u32;
                }
                lnz[i] += 1;
                work[i] = j as u32;
                i = tree[i] as usize;
            }
        }
    }
    Ok((tree, lnz))
}

/// Numeric LDL^T workspace for one fixed structure. Allocated once, with the
/// pattern of every row of L (which columns, where they go), so that a
/// factorisation is arithmetic only: no elimination-tree walks or markers.
#[derive(Clone, Debug)]
pub struct LdlNumeric {
    n: usize,
    lp: Vec<usize>,
    li: Vec<u32>,
    lx: Vec<f64>,
    d: Vec<f64>,
    dinv: Vec<f64>,
    /// Row k of L: entries `row_ptr[k]..row_ptr[k+1]` of `row_col`
    /// (columns, ascending: a topological order of the elimination tree) and
    /// `row_pos` (their positions in `li`/`lx`).
    row_ptr: Vec<usize>,
    row_col: Vec<u32>,
    row_pos: Vec<u32>,
    /// Column of every entry of L, so that the forward solve is one flat
    /// loop over the entries (no short loop per column, whose varying
    /// lengths the branch predictor cannot learn).
    lcol: Vec<u32>,
    y: Vec<f64>,
}

/// A factorisation failure: a zero (or non-finite) pivot.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ZeroPivot(pub usize);

impl LdlNumeric {
    /// Sizes the workspace from the symbolic results `(etree, lnz)` of the
    /// upper triangle `(ap, ai)` and computes the row patterns of L (one
    /// elimination-tree reach per row, once).
    pub fn new(etree: &[u32], lnz: &[u32], ap: &[u32], ai: &[u32]) -> LdlNumeric {
        let n = etree.len();
        let mut lp = vec![0usize; n + 1];
        for i in 0..n {
            lp[i + 1] = lp[i] + lnz[i] as usize;
        }
        let nnz = lp[n];
        let mut li = vec![0u32; nnz];
        let mut next: Vec<usize> = lp[..n].to_vec();
        let mut mark = vec![NONE; n];
        let (mut row_ptr, mut row_col, mut row_pos) = (
            Vec::with_capacity(n + 1),
            Vec::with_capacity(nnz),
            Vec::with_capacity(nnz),
        );
        row_ptr.push(0);
        let mut cols: Vec<u32> = Vec::with_capacity(n);
        for k in 0..n {
            cols.clear();
            mark[k] = k as u32;
            for &b in &ai[ap[k] as usize..ap[k + 1] as usize] {
                // the reach of b in the elimination tree, up to k
                let mut i = b;
                while i != NONE && (i as usize) < k && mark[i as usize] != k as u32 {
                    mark[i as usize] = k as u32;
                    cols.push(i);
                    i = etree[i as usize];
                }
            }
            cols.sort_unstable();
            for &c in &cols {
                let pos = next[c as usize];
                next[c as usize] += 1;
                li[pos] = k as u32;
                row_col.push(c);
                row_pos.push(pos as u32);
            }
            row_ptr.push(row_col.len());
        }
        let mut lcol = vec![0u32; nnz];
        for c in 0..n {
            lcol[lp[c]..lp[c + 1]].fill(c as u32);
        }
        LdlNumeric {
            n,
            lp,
            li,
            lx: vec![0.0; nnz],
            d: vec![0.0; n],
            dinv: vec![0.0; n],
            row_ptr,
            row_col,
            row_pos,
            lcol,
            y: vec![0.0; n],
        }
    }

    /// Dimension.
    pub fn n(&self) -> usize {
        self.n
    }

    /// Non-zeros of L (strictly lower part).
    pub fn l_nnz(&self) -> usize {
        self.lp[self.n]
    }

    /// Factors the matrix (the structure given to [`Self::new`], values `ax`);
    /// returns the number of positive pivots of D (the inertia: positive
    /// count, the rest negative).
    pub fn factor(&mut self, ap: &[u32], ai: &[u32], ax: &[f64]) -> Result<usize, ZeroPivot> {
        self.factor_inertia(ap, ai, ax, usize::MAX)
    }

    /// [`Self::factor`] that stops once more than `max_negative` pivots are
    /// negative (the inertia is then known to be wrong); returns the positive
    /// pivots counted so far, and the factor is then unusable.
    pub fn factor_inertia(
        &mut self,
        ap: &[u32],
        ai: &[u32],
        ax: &[f64],
        max_negative: usize,
    ) -> Result<usize, ZeroPivot> {
        let n = self.n;
        debug_assert_eq!(ap.len(), n + 1);
        let mut positive = 0;
        let mut negative = 0;
        let y = &mut self.y[..n];
        for k in 0..n {
            let mut dk = 0.0;
            let (a, b) = (ap[k] as usize, ap[k + 1] as usize);
            for (&i, &v) in ai[a..b].iter().zip(&ax[a..b]) {
                let i = i as usize;
                if i == k {
                    dk = v;
                } else {
                    y[i] = v;
                }
            }
            let (r0, r1) = (self.row_ptr[k], self.row_ptr[k + 1]);
            for (&c, &pos) in self.row_col[r0..r1].iter().zip(&self.row_pos[r0..r1]) {
                let (c, pos) = (c as usize, pos as usize);
                let yc = y[c];
                y[c] = 0.0;
                let start = self.lp[c];
                // the entries of column c above row k: rows < k, all in y
                for (&i, &l) in self.li[start..pos].iter().zip(&self.lx[start..pos]) {
                    y[i as usize] -= l * yc;
                }
                let l = yc * self.dinv[c];
                self.lx[pos] = l;
                dk -= yc * l;
            }
            self.d[k] = dk;
            if dk == 0.0 || !dk.is_finite() {
                return Err(ZeroPivot(k));
            }
            if dk > 0.0 {
                positive += 1;
            } else {
                negative += 1;
                if negative > max_negative {
                    // row k's pattern in y is consumed (zeroed) by now:
                    // the workspace stays clean for the next factorisation
                    return Ok(positive);
                }
            }
            self.dinv[k] = 1.0 / dk;
        }
        Ok(positive)
    }

    /// Solves `L D L^T x = b` in place (after a successful [`Self::factor`]).
    pub fn solve(&self, x: &mut [f64]) {
        let n = self.n;
        let x = &mut x[..n];
        // L y = b, column by column: x[c] is final once the columns before
        // c are done, the same operations in the same order as a loop per
        // column
        let nnz = self.lp[n];
        for ((&r, &l), &c) in self.li[..nnz]
            .iter()
            .zip(&self.lx[..nnz])
            .zip(&self.lcol[..nnz])
        {
            x[r as usize] -= l * x[c as usize];
        }
        for (xi, di) in x.iter_mut().zip(&self.dinv) {
            *xi *= di;
        }
        for i in (0..n).rev() {
            let (a, b) = (self.lp[i], self.lp[i + 1]);
            let mut s = x[i];
            for (&r, &l) in self.li[a..b].iter().zip(&self.lx[a..b]) {
                s -= l * x[r as usize];
            }
            x[i] = s;
        }
    }
}

#[cfg(test)]
#[allow(clippy::needless_range_loop)] // dense test matrices, indexed on purpose
mod tests {
    use super::*;

    /// Tiny deterministic generator (no dependency).
    struct Lcg(u64);
    impl Lcg {
        fn next(&mut self) -> f64 {
            self.0 = self
                .0
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((self.0 >> 11) as f64) / ((1u64 << 53) as f64)
        }
    }

    fn to_upper_csc(dense: &[Vec<f64>]) -> (Vec<u32>, Vec<u32>, Vec<f64>) {
        let n = dense.len();
        let (mut ap, mut ai, mut ax) = (vec![0u32], vec![], vec![]);
        for j in 0..n {
            for (i, row) in dense.iter().enumerate().take(j + 1) {
                if row[j] != 0.0 || i == j {
                    ai.push(i as u32);
                    ax.push(row[j]);
                }
            }
            ap.push(ai.len() as u32);
        }
        (ap, ai, ax)
    }

    #[test]
    fn solves_random_quasidefinite_systems() {
        let mut r = Lcg(7);
        for trial in 0..50 {
            // up to 45 x 45, with fill and deep elimination trees
            let n1 = 3 + (trial * 7) % 37;
            let n2 = 1 + trial % 9;
            let n = n1 + n2;
            let mut a = vec![vec![0.0; n]; n];
            // [[P + I, J^T], [J, -I]] with sparse random P, J
            for i in 0..n1 {
                for j in 0..=i {
                    if r.next() < 0.3 || i == j {
                        let v = r.next() - 0.5;
                        a[i][j] += v;
                        a[j][i] += if i == j { 0.0 } else { v };
                    }
                }
                a[i][i] = a[i][i].abs() + n1 as f64;
            }
            for i in n1..n {
                a[i][i] = -1.0 - r.next();
                for j in 0..n1 {
                    if r.next() < 0.4 {
                        let v = r.next() - 0.5;
                        a[i][j] = v;
                        a[j][i] = v;
                    }
                }
            }
            let (ap, ai, ax) = to_upper_csc(&a);
            let (tree, lnz) = etree(n, &ap, &ai).unwrap();
            let mut f = LdlNumeric::new(&tree, &lnz, &ap, &ai);
            // one primal pivot made negative: inertia (n1 - 1, n2 + 1); the
            // factorisation stopped at the surplus negative pivot reports too
            // few positive pivots and leaves a clean workspace
            let mut bad = a.clone();
            bad[0][0] = -bad[0][0] - 10.0 * n as f64;
            let (bp, bi, bx) = to_upper_csc(&bad);
            assert_eq!((&bp, &bi), (&ap, &ai));
            let early = f.factor_inertia(&ap, &ai, &bx, n2).unwrap();
            assert!(early < n1, "{trial}: stopped with {early} of {n1} positive");
            let pos = f.factor(&ap, &ai, &ax).unwrap();
            assert_eq!(pos, n1, "inertia");
            let b: Vec<f64> = (0..n).map(|_| r.next()).collect();
            let mut x = b.clone();
            f.solve(&mut x);
            for i in 0..n {
                let ax_i: f64 = (0..n).map(|j| a[i][j] * x[j]).sum();
                assert!((ax_i - b[i]).abs() < 1e-10, "{trial}: row {i}");
            }
        }
    }

    #[test]
    fn reports_structure_errors_and_zero_pivots() {
        // missing diagonal in column 1
        assert_eq!(
            etree(2, &[0, 1, 2], &[0, 0]),
            Err(SymbolicError::MissingDiagonal(1))
        );
        let (ap, ai) = ([0u32, 1, 3], [0u32, 0, 1]);
        let (tree, lnz) = etree(2, &ap, &ai).unwrap();
        let mut f = LdlNumeric::new(&tree, &lnz, &ap, &ai);
        // [[1, 1], [1, 1]] is singular
        assert_eq!(f.factor(&ap, &ai, &[1.0, 1.0, 1.0]), Err(ZeroPivot(1)));
    }
}
