//! Evaluation of a generated, block-structured NLP: gathers each block
//! instance's local variables and parameters, runs its kernel, and scatters
//! the results into the global vectors (no allocation).
//!
//! The instances' local parameters are gathered once per parameter vector
//! ([`Evaluator::load_params`]); the solver evaluates many points with the
//! same parameters, so the `_loaded` evaluations gather only `x`.
use sicnav_core::problem::NlpDescriptor;

/// Scratch space sized for the largest block kind.
#[derive(Clone, Debug)]
pub struct Evaluator {
    nlp: &'static NlpDescriptor,
    xl: Vec<f64>,
    out: Vec<f64>,
    /// Local parameters of every instance, `[p_local (n_p), sigma,
    /// lambda (n_g)]` from `poff[i]` (the Hessian's extra inputs written in
    /// place).
    pcache: Vec<f64>,
    poff: Vec<usize>,
}

impl Evaluator {
    /// Sizes the scratch space for `nlp`.
    pub fn new(nlp: &'static NlpDescriptor) -> Evaluator {
        let nx = nlp.kinds.iter().map(|k| k.n_x).max().unwrap_or(0);
        let mut poff = Vec::with_capacity(nlp.instances.len() + 1);
        poff.push(0);
        for inst in nlp.instances {
            let k = &nlp.kinds[inst.kind];
            poff.push(poff.last().copied().unwrap_or(0) + k.n_p + 1 + k.n_g);
        }
        let no = nlp
            .kinds
            .iter()
            .map(|k| {
                (1 + k.n_g)
                    .max(k.jac_rows.len() + k.hess_rows.len())
                    .max(k.grad_cols.len())
            })
            .max()
            .unwrap_or(0);
        Evaluator {
            nlp,
            xl: vec![0.0; nx],
            out: vec![0.0; no],
            pcache: vec![0.0; poff.last().copied().unwrap_or(0)],
            poff,
        }
    }

    /// The NLP.
    pub fn nlp(&self) -> &'static NlpDescriptor {
        self.nlp
    }

    /// Gathers every instance's local parameters from the global `p`; the
    /// `_loaded` evaluations use them until the next call.
    pub fn load_params(&mut self, p: &[f64]) {
        for (ii, inst) in self.nlp.instances.iter().enumerate() {
            let dst = &mut self.pcache[self.poff[ii]..];
            for (d, &s) in dst.iter_mut().zip(inst.par_map) {
                *d = p[s as usize];
            }
        }
    }

    fn gather(&mut self, inst: usize, x: &[f64]) {
        let i = &self.nlp.instances[inst];
        for (d, &s) in self.xl.iter_mut().zip(i.var_map) {
            *d = x[s as usize];
        }
    }

    /// Objective and constraints: returns `f`, writes `g` (length `n_g`).
    pub fn eval_fg(&mut self, x: &[f64], p: &[f64], g: &mut [f64]) -> f64 {
        self.load_params(p);
        self.eval_fg_loaded(x, g)
    }

    /// [`Self::eval_fg`] with the parameters of the last [`Self::load_params`].
    pub fn eval_fg_loaded(&mut self, x: &[f64], g: &mut [f64]) -> f64 {
        let mut f = 0.0;
        for ii in 0..self.nlp.instances.len() {
            self.gather(ii, x);
            let inst = &self.nlp.instances[ii];
            let k = &self.nlp.kinds[inst.kind];
            let po = self.poff[ii];
            (k.eval)(
                &self.xl[..k.n_x],
                &self.pcache[po..po + k.n_p],
                &mut self.out[..1 + k.n_g],
            );
            f += self.out[0];
            g[inst.row_offset..inst.row_offset + k.n_g].copy_from_slice(&self.out[1..1 + k.n_g]);
        }
        f
    }

    /// Objective gradient (length `n_x`).
    pub fn eval_grad(&mut self, x: &[f64], p: &[f64], grad: &mut [f64]) {
        self.load_params(p);
        self.eval_grad_loaded(x, grad);
    }

    /// [`Self::eval_grad`] with the parameters of the last [`Self::load_params`].
    pub fn eval_grad_loaded(&mut self, x: &[f64], grad: &mut [f64]) {
        grad.fill(0.0);
        for ii in 0..self.nlp.instances.len() {
            self.gather(ii, x);
            let inst = &self.nlp.instances[ii];
            let k = &self.nlp.kinds[inst.kind];
            let n = k.grad_cols.len();
            let po = self.poff[ii];
            (k.grad)(
                &self.xl[..k.n_x],
                &self.pcache[po..po + k.n_p],
                &mut self.out[..n],
            );
            for (v, &c) in self.out[..n].iter().zip(k.grad_cols) {
                grad[inst.var_map[c as usize] as usize] += v;
            }
        }
    }

    /// Constraint Jacobian values in global entry order (length `jac_nnz`).
    pub fn eval_jac(&mut self, x: &[f64], p: &[f64], jac: &mut [f64]) {
        self.load_params(p);
        self.eval_jac_loaded(x, jac);
    }

    /// [`Self::eval_jac`] with the parameters of the last [`Self::load_params`].
    pub fn eval_jac_loaded(&mut self, x: &[f64], jac: &mut [f64]) {
        for ii in 0..self.nlp.instances.len() {
            self.gather(ii, x);
            let inst = &self.nlp.instances[ii];
            let k = &self.nlp.kinds[inst.kind];
            let n = k.jac_rows.len();
            let po = self.poff[ii];
            (k.jac)(
                &self.xl[..k.n_x],
                &self.pcache[po..po + k.n_p],
                &mut jac[inst.jac_offset..inst.jac_offset + n],
            );
        }
    }

    /// Hessian of `sigma f + y . g` in global entry order (length `hess_nnz`).
    pub fn eval_hess(&mut self, x: &[f64], p: &[f64], sigma: f64, y: &[f64], hess: &mut [f64]) {
        self.load_params(p);
        self.eval_hess_loaded(x, sigma, y, hess);
    }

    /// [`Self::eval_hess`] with the parameters of the last [`Self::load_params`].
    pub fn eval_hess_loaded(&mut self, x: &[f64], sigma: f64, y: &[f64], hess: &mut [f64]) {
        self.eval_jac_hess_loaded(x, sigma, y, None, hess);
    }

    /// The constraint Jacobian (as [`Self::eval_jac_loaded`]) and the
    /// Hessian (as [`Self::eval_hess_loaded`]) at the same point, from one
    /// kernel per instance (cheaper than both apart).
    pub fn eval_jac_hess_loaded(
        &mut self,
        x: &[f64],
        sigma: f64,
        y: &[f64],
        mut jac: Option<&mut [f64]>,
        hess: &mut [f64],
    ) {
        for ii in 0..self.nlp.instances.len() {
            self.gather(ii, x);
            let inst = &self.nlp.instances[ii];
            let k = &self.nlp.kinds[inst.kind];
            let po = self.poff[ii];
            let pl = &mut self.pcache[po..po + k.n_p + 1 + k.n_g];
            pl[k.n_p] = sigma;
            pl[k.n_p + 1..].copy_from_slice(&y[inst.row_offset..inst.row_offset + k.n_g]);
            let (nj, nh) = (k.jac_rows.len(), k.hess_rows.len());
            let out = &mut self.out[..nj + nh];
            (k.jac_hess)(&self.xl[..k.n_x], pl, out);
            if let Some(jac) = jac.as_deref_mut() {
                jac[inst.jac_offset..inst.jac_offset + nj].copy_from_slice(&out[..nj]);
            }
            hess[inst.hess_offset..inst.hess_offset + nh].copy_from_slice(&out[nj..]);
        }
    }

    /// `out += J^T y` (length `n_x`) from Jacobian values `jac`.
    pub fn jac_t_mul_add(&self, jac: &[f64], y: &[f64], out: &mut [f64]) {
        for inst in self.nlp.instances {
            let k = &self.nlp.kinds[inst.kind];
            let vals = &jac[inst.jac_offset..inst.jac_offset + k.jac_rows.len()];
            for ((v, &r), &c) in vals.iter().zip(k.jac_rows).zip(k.jac_cols) {
                out[inst.var_map[c as usize] as usize] += v * y[inst.row_offset + r as usize];
            }
        }
    }

    /// `out = J d` (length `n_g`).
    pub fn jac_mul(&self, jac: &[f64], d: &[f64], out: &mut [f64]) {
        out.fill(0.0);
        for inst in self.nlp.instances {
            let k = &self.nlp.kinds[inst.kind];
            let vals = &jac[inst.jac_offset..inst.jac_offset + k.jac_rows.len()];
            for ((v, &r), &c) in vals.iter().zip(k.jac_rows).zip(k.jac_cols) {
                out[inst.row_offset + r as usize] += v * d[inst.var_map[c as usize] as usize];
            }
        }
    }

    /// The global row kinds, concatenated (allocates; for setup).
    pub fn row_kinds(&self) -> Vec<u8> {
        let mut v = Vec::with_capacity(self.nlp.n_g);
        for inst in self.nlp.instances {
            v.extend_from_slice(self.nlp.kinds[inst.kind].row_kinds);
        }
        v
    }

    /// The name of global row `r` (`"step 3 human 1: ORCA vs robot complementarity"`).
    pub fn row_name(&self, r: usize) -> String {
        for inst in self.nlp.instances {
            let k = &self.nlp.kinds[inst.kind];
            if r >= inst.row_offset && r < inst.row_offset + k.n_g {
                return format!("{}: {}", inst.name, k.row_names[r - inst.row_offset]);
            }
        }
        format!("row {r}")
    }
}

#[cfg(test)]
mod tests {
    use super::Evaluator;

    /// Seeded values in [-1, 1) (no dependency).
    fn values(n: usize, seed: u64) -> Vec<f64> {
        let mut s = seed;
        (0..n)
            .map(|_| {
                s = s
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                ((s >> 11) as f64) / ((1u64 << 52) as f64) - 1.0
            })
            .collect()
    }

    #[test]
    fn loaded_parameters_follow_every_load_and_survive_hessians() {
        let nlp = sicnav_generated::find("sicnav_h2_k8").expect("model");
        let mut ev = Evaluator::new(nlp);
        let x = values(nlp.n_x, 1);
        let y = values(nlp.n_g, 2);
        let (p1, p2) = (values(nlp.n_p, 3), values(nlp.n_p, 4));
        let mut g_ref = vec![0.0; nlp.n_g];
        let f_ref = ev.eval_fg(&x, &p2, &mut g_ref);
        // load p1, then p2; a Hessian in between writes its extra inputs
        // (sigma, multipliers) into the cache, which must not leak
        ev.load_params(&p1);
        let mut h = vec![0.0; nlp.hess_nnz];
        ev.eval_hess_loaded(&x, 0.7, &y, &mut h);
        ev.load_params(&p2);
        ev.eval_hess_loaded(&x, 0.7, &y, &mut h);
        let mut g = vec![0.0; nlp.n_g];
        let f = ev.eval_fg_loaded(&x, &mut g);
        assert_eq!(f.to_bits(), f_ref.to_bits());
        assert!(g
            .iter()
            .zip(&g_ref)
            .all(|(a, b)| a.to_bits() == b.to_bits()));
        let mut h_ref = vec![0.0; nlp.hess_nnz];
        ev.eval_hess(&x, &p2, 0.7, &y, &mut h_ref);
        assert!(h
            .iter()
            .zip(&h_ref)
            .all(|(a, b)| a.to_bits() == b.to_bits()));
        let mut g1 = vec![0.0; nlp.n_g];
        ev.load_params(&p1);
        ev.eval_fg_loaded(&x, &mut g1);
        assert_ne!(g1, g, "the parameters must matter");
    }

    #[test]
    fn the_fused_kernels_jacobian_equals_the_jacobian_kernels() {
        // (the Hessian part is checked against CasADi in tests/casadi_models.rs)
        for model in ["cvmm_k8", "sicnav_h2_k8"] {
            let nlp = sicnav_generated::find(model).expect("model");
            let mut ev = Evaluator::new(nlp);
            let x = values(nlp.n_x, 5);
            let y = values(nlp.n_g, 6);
            ev.load_params(&values(nlp.n_p, 7));
            let mut jac = vec![0.0; nlp.jac_nnz];
            ev.eval_jac_loaded(&x, &mut jac);
            let (mut jf, mut hf) = (vec![f64::NAN; nlp.jac_nnz], vec![f64::NAN; nlp.hess_nnz]);
            ev.eval_jac_hess_loaded(&x, 0.3, &y, Some(&mut jf), &mut hf);
            let bits = |v: &[f64]| v.iter().map(|a| a.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&jf), bits(&jac), "{model}: Jacobian");
            assert!(jac.iter().any(|&j| j != 0.0) && hf.iter().all(|h| h.is_finite()));
        }
    }
}
