//! Evaluation of a generated, block-structured NLP: gathers each block
//! instance's local variables and parameters, runs its kernel, and scatters
//! the results into the global vectors (no allocation).
use sicnav_core::problem::NlpDescriptor;

/// Scratch space sized for the largest block kind.
#[derive(Clone, Debug)]
pub struct Evaluator {
    nlp: &'static NlpDescriptor,
    xl: Vec<f64>,
    pl: Vec<f64>,
    out: Vec<f64>,
}

impl Evaluator {
    /// Sizes the scratch space for `nlp`.
    pub fn new(nlp: &'static NlpDescriptor) -> Evaluator {
        let nx = nlp.kinds.iter().map(|k| k.n_x).max().unwrap_or(0);
        let np = nlp
            .kinds
            .iter()
            .map(|k| k.n_p + 1 + k.n_g)
            .max()
            .unwrap_or(0);
        let no = nlp
            .kinds
            .iter()
            .map(|k| {
                (1 + k.n_g)
                    .max(k.jac_rows.len())
                    .max(k.hess_rows.len())
                    .max(k.grad_cols.len())
            })
            .max()
            .unwrap_or(0);
        Evaluator {
            nlp,
            xl: vec![0.0; nx],
            pl: vec![0.0; np],
            out: vec![0.0; no],
        }
    }

    /// The NLP.
    pub fn nlp(&self) -> &'static NlpDescriptor {
        self.nlp
    }

    fn gather(&mut self, inst: usize, x: &[f64], p: &[f64]) {
        let i = &self.nlp.instances[inst];
        for (d, &s) in self.xl.iter_mut().zip(i.var_map) {
            *d = x[s as usize];
        }
        for (d, &s) in self.pl.iter_mut().zip(i.par_map) {
            *d = p[s as usize];
        }
    }

    /// Objective and constraints: returns `f`, writes `g` (length `n_g`).
    pub fn eval_fg(&mut self, x: &[f64], p: &[f64], g: &mut [f64]) -> f64 {
        let mut f = 0.0;
        for ii in 0..self.nlp.instances.len() {
            self.gather(ii, x, p);
            let inst = &self.nlp.instances[ii];
            let k = &self.nlp.kinds[inst.kind];
            (k.eval)(
                &self.xl[..k.n_x],
                &self.pl[..k.n_p],
                &mut self.out[..1 + k.n_g],
            );
            f += self.out[0];
            g[inst.row_offset..inst.row_offset + k.n_g].copy_from_slice(&self.out[1..1 + k.n_g]);
        }
        f
    }

    /// Objective gradient (length `n_x`).
    pub fn eval_grad(&mut self, x: &[f64], p: &[f64], grad: &mut [f64]) {
        grad.fill(0.0);
        for ii in 0..self.nlp.instances.len() {
            self.gather(ii, x, p);
            let inst = &self.nlp.instances[ii];
            let k = &self.nlp.kinds[inst.kind];
            let n = k.grad_cols.len();
            (k.grad)(&self.xl[..k.n_x], &self.pl[..k.n_p], &mut self.out[..n]);
            for (v, &c) in self.out[..n].iter().zip(k.grad_cols) {
                grad[inst.var_map[c as usize] as usize] += v;
            }
        }
    }

    /// Constraint Jacobian values in global entry order (length `jac_nnz`).
    pub fn eval_jac(&mut self, x: &[f64], p: &[f64], jac: &mut [f64]) {
        for ii in 0..self.nlp.instances.len() {
            self.gather(ii, x, p);
            let inst = &self.nlp.instances[ii];
            let k = &self.nlp.kinds[inst.kind];
            let n = k.jac_rows.len();
            (k.jac)(
                &self.xl[..k.n_x],
                &self.pl[..k.n_p],
                &mut jac[inst.jac_offset..inst.jac_offset + n],
            );
        }
    }

    /// Hessian of `sigma f + y . g` in global entry order (length `hess_nnz`).
    pub fn eval_hess(&mut self, x: &[f64], p: &[f64], sigma: f64, y: &[f64], hess: &mut [f64]) {
        for ii in 0..self.nlp.instances.len() {
            self.gather(ii, x, p);
            let inst = &self.nlp.instances[ii];
            let k = &self.nlp.kinds[inst.kind];
            self.pl[k.n_p] = sigma;
            self.pl[k.n_p + 1..k.n_p + 1 + k.n_g]
                .copy_from_slice(&y[inst.row_offset..inst.row_offset + k.n_g]);
            let n = k.hess_rows.len();
            (k.hess)(
                &self.xl[..k.n_x],
                &self.pl[..k.n_p + 1 + k.n_g],
                &mut hess[inst.hess_offset..inst.hess_offset + n],
            );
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
