//! The block-structured NLP of a model: traced kernels, their sparse
//! derivatives, the block instances and their index maps.
use crate::formulation::{bounds, human_block, init_block, stage_block, Rows};
use sicnav_core::config::{Formulation, ModelConfig};
use sicnav_core::layout::Layout;
use sicnav_symbolic::{Expr, Function, SparseFunction};

/// One traced block kind with its derivatives.
pub struct Kind {
    /// Name (`init`, `stage`).
    pub name: &'static str,
    /// `[cost, g...]`.
    pub eval: Function,
    /// Cost gradient (1 x n_x local).
    pub grad: SparseFunction,
    /// Constraint Jacobian (n_g x n_x local).
    pub jac: SparseFunction,
    /// Entries `(row, col)`, `row >= col`, of the lower-triangular Hessian of
    /// `sigma cost + lambda . g`, sorted by (col, row).
    pub hess_entries: Vec<(u32, u32)>,
    /// The Jacobian values followed by the Hessian values, traced together
    /// (their common subexpressions computed once); parameters
    /// `[p, sigma, lambda]`.
    pub jac_hess: Function,
    /// Row kinds.
    pub row_kinds: Vec<u8>,
    /// Row names.
    pub row_names: Vec<String>,
}

impl Kind {
    fn new(name: &'static str, eval: Function, rows_meta: (Vec<u8>, Vec<String>)) -> Kind {
        let n_out = eval.n_out();
        let grad = eval.jacobian(0..1);
        let jac = eval.jacobian(1..n_out);
        let fused = eval.jacobian_and_hessian_lagrangian(1..n_out, Some(0), 1..n_out);
        // the fused kernel's Jacobian part has the Jacobian kernel's layout
        assert_eq!(
            fused.jac_entries, jac.entries,
            "{name}: fused Jacobian entries"
        );
        Kind {
            name,
            eval,
            grad,
            jac,
            hess_entries: fused.hess_entries,
            jac_hess: fused.values,
            row_kinds: rows_meta.0,
            row_names: rows_meta.1,
        }
    }
    /// Local constraint rows.
    pub fn n_g(&self) -> usize {
        self.eval.n_out() - 1
    }
}

/// One block instance.
pub struct Instance {
    /// Kind index.
    pub kind: usize,
    /// Name.
    pub name: String,
    /// Global variable of each local variable.
    pub var_map: Vec<usize>,
    /// Global parameter of each local parameter.
    pub par_map: Vec<usize>,
    /// First global row.
    pub row_offset: usize,
    /// First global Jacobian entry.
    pub jac_offset: usize,
    /// First global Hessian entry.
    pub hess_offset: usize,
}

/// The whole NLP of a model.
pub struct Nlp {
    /// The model.
    pub cfg: ModelConfig,
    /// Its layout.
    pub layout: Layout,
    /// Block kinds.
    pub kinds: Vec<Kind>,
    /// Block instances, in row order.
    pub instances: Vec<Instance>,
    /// Bounds `p -> [xl, xu]` (a function of parameters only).
    pub bounds: Function,
    /// Constraint rows.
    pub n_g: usize,
    /// Global Jacobian entries.
    pub jac_nnz: usize,
    /// Global Hessian entries (with duplicates).
    pub hess_nnz: usize,
}

fn meta<S: sicnav_core::Real>(r: &Rows<S>) -> (Vec<u8>, Vec<String>) {
    (r.kinds.clone(), r.names.clone())
}

impl Nlp {
    /// Traces and differentiates the model.
    pub fn build(cfg: &ModelConfig) -> Nlp {
        let l = Layout::new(cfg);
        let dt = cfg.sizes.dt;
        let sicnav = cfg.formulation == Formulation::Sicnav;
        let n_pl_stage = l.common.len + sicnav_core::layout::STAGE_PARAMS;

        // Row metadata from an f64 evaluation at zeros (independent of values).
        let init_meta = meta(&init_block(&l, &vec![0.0; l.n_init], &vec![0.0; l.n_p]));
        let stage_meta = meta(&stage_block(
            &l,
            dt,
            &vec![0.0; l.stage_local_len()],
            &vec![0.0; n_pl_stage],
        ));
        let init_f = Function::trace("init", l.n_init, l.common.len, |x, p| {
            init_block::<Expr>(&l, x, p).values
        });
        let stage_f = Function::trace("stage", l.stage_local_len(), n_pl_stage, |x, p| {
            stage_block::<Expr>(&l, dt, x, p).values
        });
        let mut kinds = vec![
            Kind::new("init", init_f, init_meta),
            Kind::new("stage", stage_f, stage_meta),
        ];
        if sicnav {
            let n_pl_human = l.common.len + l.freeze_len();
            let human_meta = meta(&human_block(
                &l,
                dt,
                &vec![0.0; l.human_local_len()],
                &vec![0.0; n_pl_human],
            ));
            let human_f = Function::trace("human", l.human_local_len(), n_pl_human, |x, p| {
                human_block::<Expr>(&l, dt, x, p).values
            });
            kinds.push(Kind::new("human", human_f, human_meta));
        }
        let mut instances = Vec::new();
        let (mut row, mut jo, mut ho) = (0, 0, 0);
        let mut push = |kind: usize, name: String, var_map: Vec<usize>, par_map: Vec<usize>| {
            let k = &kinds[kind];
            instances.push(Instance {
                kind,
                name,
                var_map,
                par_map,
                row_offset: row,
                jac_offset: jo,
                hess_offset: ho,
            });
            row += k.n_g();
            jo += k.jac.nnz();
            ho += k.hess_entries.len();
        };
        push(
            0,
            "init".into(),
            l.init_var_map(),
            (0..l.common.len).collect(),
        );
        for t in 0..l.horizon {
            push(
                1,
                format!("step {t}"),
                l.stage_var_map(t),
                l.stage_par_map(t),
            );
            if sicnav {
                for j in 0..l.n_orca {
                    push(
                        2,
                        format!("step {t} human {j}"),
                        l.human_var_map(j, t),
                        l.human_par_map(j, t),
                    );
                }
            }
        }
        let bounds_f = Function::trace("bounds", 0, l.n_p, |_, p| bounds::<Expr>(&l, p));
        Nlp {
            cfg: cfg.clone(),
            layout: l,
            kinds,
            instances,
            bounds: bounds_f,
            n_g: row,
            jac_nnz: jo,
            hess_nnz: ho,
        }
    }

    /// Decision variables.
    pub fn n_x(&self) -> usize {
        self.layout.n_x
    }

    /// Global Jacobian entries `(row, col)` in instance order.
    pub fn jac_entries(&self) -> Vec<(usize, usize)> {
        let mut v = Vec::with_capacity(self.jac_nnz);
        for inst in &self.instances {
            let k = &self.kinds[inst.kind];
            for &(r, c) in &k.jac.entries {
                v.push((inst.row_offset + r as usize, inst.var_map[c as usize]));
            }
        }
        v
    }

    /// Global Hessian entries `(row, col)` with `row >= col`, in instance order
    /// (duplicates possible).
    pub fn hess_entries(&self) -> Vec<(usize, usize)> {
        let mut v = Vec::with_capacity(self.hess_nnz);
        for inst in &self.instances {
            let k = &self.kinds[inst.kind];
            for &(r, c) in &k.hess_entries {
                let (a, b) = (inst.var_map[r as usize], inst.var_map[c as usize]);
                v.push((a.max(b), a.min(b)));
            }
        }
        v
    }

    /// Global row kinds.
    pub fn row_kinds(&self) -> Vec<u8> {
        let mut v = Vec::with_capacity(self.n_g);
        for inst in &self.instances {
            v.extend_from_slice(&self.kinds[inst.kind].row_kinds);
        }
        v
    }

    /// Evaluates `[f, g...]` at a global point with the interpreter (reference).
    pub fn eval_interpreted(&self, x: &[f64], p: &[f64]) -> Vec<f64> {
        let mut out = vec![0.0; 1 + self.n_g];
        for inst in &self.instances {
            let k = &self.kinds[inst.kind];
            let xl: Vec<f64> = inst.var_map.iter().map(|&i| x[i]).collect();
            let pl: Vec<f64> = inst.par_map.iter().map(|&i| p[i]).collect();
            let o = k.eval.eval_vec(&xl, &pl);
            out[0] += o[0];
            out[1 + inst.row_offset..1 + inst.row_offset + k.n_g()].copy_from_slice(&o[1..]);
        }
        out
    }

    /// The whole NLP as one flat traced function `(x, p) -> [f, g...]` (for
    /// the CasADi export and cross-checks).
    pub fn flat_function(&self) -> Function {
        let l = &self.layout;
        let dt = self.cfg.sizes.dt;
        Function::trace(&self.cfg.name, l.n_x, l.n_p, |x, p| {
            let mut f = Expr::constant(0.0);
            let mut g = Vec::new();
            for inst in &self.instances {
                let xl: Vec<Expr> = inst.var_map.iter().map(|&i| x[i]).collect();
                let pl: Vec<Expr> = inst.par_map.iter().map(|&i| p[i]).collect();
                let r = match inst.kind {
                    0 => init_block(l, &xl, &pl),
                    1 => stage_block(l, dt, &xl, &pl),
                    _ => human_block(l, dt, &xl, &pl),
                };
                f = f + r.values[0];
                g.extend_from_slice(&r.values[1..]);
            }
            let mut out = vec![f];
            out.extend(g);
            out
        })
    }
}
