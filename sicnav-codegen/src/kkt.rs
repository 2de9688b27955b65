//! KKT structure, decided at code generation: the pattern of
//! `K = [[H + D_x, J^T], [J, -D_c]]`, an AMD fill-reducing permutation, the
//! permuted upper triangle in CSC, the elimination tree and column counts of
//! its LDL^T factor, and where every Hessian, Jacobian and diagonal value of
//! the NLP lands in the matrix.
use crate::nlp::Nlp;
use std::collections::BTreeMap;

/// The KKT structure of one model (see [`sicnav_core::problem::KktPattern`]).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Kkt {
    /// Dimension.
    pub n: usize,
    /// `perm[new] = old`.
    pub perm: Vec<u32>,
    /// CSC column pointers (upper triangle, permuted).
    pub ap: Vec<u32>,
    /// CSC row indices.
    pub ai: Vec<u32>,
    /// Elimination tree.
    pub etree: Vec<u32>,
    /// Column counts of L.
    pub lnz: Vec<u32>,
    /// Position of each global Hessian entry.
    pub hess_pos: Vec<u32>,
    /// Position of each global Jacobian entry.
    pub jac_pos: Vec<u32>,
    /// Position of each diagonal entry (original index).
    pub diag_pos: Vec<u32>,
}

impl Kkt {
    /// Analyses the KKT matrix of `nlp`.
    pub fn analyse(nlp: &Nlp) -> Kkt {
        let n_x = nlp.n_x();
        let n = n_x + nlp.n_g;
        let hess = nlp.hess_entries();
        let jac: Vec<(usize, usize)> = nlp
            .jac_entries()
            .into_iter()
            .map(|(r, c)| (n_x + r, c))
            .collect();
        // symmetric pattern without the diagonal, for AMD
        let mut cols: Vec<Vec<usize>> = vec![Vec::new(); n];
        for &(r, c) in hess.iter().chain(jac.iter()) {
            if r != c {
                cols[c].push(r);
                cols[r].push(c);
            }
        }
        let mut ap = vec![0usize];
        let mut ai = Vec::new();
        for col in cols.iter_mut() {
            col.sort_unstable();
            col.dedup();
            ai.extend_from_slice(col);
            ap.push(ai.len());
        }
        let perm: Vec<usize> = match amd::order(n, &ap, &ai, &amd::Control::default()) {
            Ok((p, _, _)) => p,
            // AMD only fails on invalid input; the natural order is still correct.
            Err(_) => (0..n).collect(),
        };
        let mut pinv = vec![0usize; n];
        for (new, &old) in perm.iter().enumerate() {
            pinv[old] = new;
        }
        // permuted upper triangle: key (col, row) with row <= col
        let key = |r: usize, c: usize| {
            let (a, b) = (pinv[r], pinv[c]);
            (a.max(b), a.min(b))
        };
        let mut slots: BTreeMap<(usize, usize), u32> = BTreeMap::new();
        for &(r, c) in hess.iter().chain(jac.iter()) {
            slots.insert(key(r, c), 0);
        }
        for i in 0..n {
            slots.insert(key(i, i), 0);
        }
        let mut kap = vec![0u32; n + 1];
        let mut kai = Vec::with_capacity(slots.len());
        for (pos, (&(c, r), v)) in slots.iter_mut().enumerate() {
            *v = pos as u32;
            kai.push(r as u32);
            kap[c + 1] += 1;
        }
        for c in 0..n {
            kap[c + 1] += kap[c];
        }
        let hess_pos = hess.iter().map(|&(r, c)| slots[&key(r, c)]).collect();
        let jac_pos = jac.iter().map(|&(r, c)| slots[&key(r, c)]).collect();
        let diag_pos = (0..n).map(|i| slots[&key(i, i)]).collect();
        let (etree, lnz) = sicnav_core::ldl::etree(n, &kap, &kai)
            .expect("the KKT pattern is upper triangular with a full diagonal by construction");
        Kkt {
            n,
            perm: perm.iter().map(|&p| p as u32).collect(),
            ap: kap,
            ai: kai,
            etree,
            lnz,
            hess_pos,
            jac_pos,
            diag_pos,
        }
    }

    /// Non-zeros of the KKT upper triangle.
    pub fn nnz(&self) -> usize {
        self.ai.len()
    }

    /// Non-zeros of the factor L.
    pub fn l_nnz(&self) -> usize {
        self.lnz.iter().map(|&c| c as usize).sum()
    }
}
