//! [`Function`]: a traced `out = f(x, p)` as a compact, topologically ordered DAG.
use crate::expr::{Expr, TraceGuard};
use crate::graph::{eval_bin, eval_un, Graph, Node};

/// A traced function `out = f(x, p)`: a deterministic, topologically ordered
/// DAG snapshot holding only the nodes the outputs need.
///
/// Node order is creation order during the trace (and, for derivative
/// functions, the order the differentiation created them), so tracing the
/// same code twice gives the same `Function`, node for node.
#[derive(Clone, Debug, PartialEq)]
pub struct Function {
    pub(crate) name: String,
    pub(crate) n_x: usize,
    pub(crate) n_p: usize,
    pub(crate) nodes: Vec<Node>,
    pub(crate) outputs: Vec<u32>,
}

impl Function {
    /// Traces `f` on `n_x` input symbols `x` and `n_p` parameter symbols `p`
    /// in a fresh graph. The outputs are the returned expressions, in order.
    ///
    /// # Panics
    /// If `f` returns an `Expr` of another trace.
    pub fn trace(
        name: &str,
        n_x: usize,
        n_p: usize,
        f: impl FnOnce(&[Expr], &[Expr]) -> Vec<Expr>,
    ) -> Function {
        let guard = TraceGuard::new();
        let xs: Vec<Expr> = (0..n_x).map(|i| guard.input(|g| g.x(i as u32))).collect();
        let ps: Vec<Expr> = (0..n_p).map(|i| guard.input(|g| g.p(i as u32))).collect();
        let outs = f(&xs, &ps);
        let (gen, graph) = guard.finish();
        let ids: Vec<u32> = outs
            .iter()
            .map(|e| {
                assert!(
                    e.gen == gen,
                    "sicnav_symbolic: trace `{name}` returned an Expr of another trace"
                );
                e.id
            })
            .collect();
        Function::from_graph(name, n_x, n_p, &graph, &ids)
    }

    /// Extracts the cone of `outputs` from `graph`, in depth-first post-order
    /// from the outputs (children in operand order): every node comes right
    /// before its first use, which keeps live ranges (and emitted code) local.
    pub(crate) fn from_graph(
        name: &str,
        n_x: usize,
        n_p: usize,
        graph: &Graph,
        outputs: &[u32],
    ) -> Function {
        let n = graph.len();
        let mut remap = vec![u32::MAX; n];
        let mut nodes = Vec::new();
        let mut stack: Vec<(u32, u8)> = Vec::new();
        for &o in outputs {
            if remap[o as usize] != u32::MAX {
                continue;
            }
            stack.push((o, 0));
            while let Some(top) = stack.last_mut() {
                let (v, k) = *top;
                let node = graph.nodes[v as usize];
                if let Some(c) = node.children().nth(k as usize) {
                    top.1 += 1;
                    // `u32::MAX - 1` marks a node on the stack (the DAG has no cycles).
                    if remap[c as usize] == u32::MAX {
                        remap[c as usize] = u32::MAX - 1;
                        stack.push((c, 0));
                    }
                } else {
                    stack.pop();
                    remap[v as usize] = nodes.len() as u32;
                    nodes.push(node.map(|c| remap[c as usize]));
                }
            }
        }
        Function {
            name: name.to_string(),
            n_x,
            n_p,
            nodes,
            outputs: outputs.iter().map(|&o| remap[o as usize]).collect(),
        }
    }

    /// The function's name.
    pub fn name(&self) -> &str {
        &self.name
    }
    /// Number of decision-variable inputs `x`.
    pub fn n_x(&self) -> usize {
        self.n_x
    }
    /// Number of parameter inputs `p`.
    pub fn n_p(&self) -> usize {
        self.n_p
    }
    /// Number of outputs.
    pub fn n_out(&self) -> usize {
        self.outputs.len()
    }
    /// Number of DAG nodes (inputs and constants included).
    pub fn node_count(&self) -> usize {
        self.nodes.len()
    }

    /// The same function under another name.
    pub fn renamed(mut self, name: &str) -> Function {
        self.name = name.to_string();
        self
    }

    /// Interpreter: evaluates all outputs into `out`. This is the reference
    /// semantics of the emitted code (the `f64` impl of `sicnav_core::Real`).
    ///
    /// # Panics
    /// If `x.len() != n_x`, `p.len() != n_p` or `out.len() != n_out`.
    pub fn eval(&self, x: &[f64], p: &[f64], out: &mut [f64]) {
        assert_eq!(x.len(), self.n_x, "{}: x has the wrong length", self.name);
        assert_eq!(p.len(), self.n_p, "{}: p has the wrong length", self.name);
        assert_eq!(
            out.len(),
            self.outputs.len(),
            "{}: out has the wrong length",
            self.name
        );
        let mut v = vec![0.0f64; self.nodes.len()];
        for (i, n) in self.nodes.iter().enumerate() {
            v[i] = match *n {
                Node::Const(b) => f64::from_bits(b),
                Node::X(j) => x[j as usize],
                Node::P(j) => p[j as usize],
                Node::Un(op, a) => eval_un(op, v[a as usize]),
                Node::Bin(op, a, b) => eval_bin(op, v[a as usize], v[b as usize]),
                Node::Powi(a, k) => v[a as usize].powi(k),
                Node::IfElse(c, a, b) => {
                    if v[c as usize] != 0.0 {
                        v[a as usize]
                    } else {
                        v[b as usize]
                    }
                }
            };
        }
        for (o, &i) in out.iter_mut().zip(&self.outputs) {
            *o = v[i as usize];
        }
    }

    /// Convenience: [`Function::eval`] into a new vector.
    pub fn eval_vec(&self, x: &[f64], p: &[f64]) -> Vec<f64> {
        let mut out = vec![0.0; self.outputs.len()];
        self.eval(x, p, &mut out);
        out
    }

    /// Per-node use counts (children references plus output references).
    pub(crate) fn use_counts(&self) -> Vec<u32> {
        let mut uses = vec![0u32; self.nodes.len()];
        for n in &self.nodes {
            for c in n.children() {
                uses[c as usize] += 1;
            }
        }
        for &o in &self.outputs {
            uses[o as usize] += 1;
        }
        uses
    }
}

/// A sparse matrix-valued function: the structural non-zeros `entries`
/// `(row, col)` of an `nrows x ncols` matrix, and `values`, a [`Function`] with
/// one output per entry, in the order of `entries`.
#[derive(Clone, Debug, PartialEq)]
pub struct SparseFunction {
    /// Number of rows.
    pub nrows: usize,
    /// Number of columns.
    pub ncols: usize,
    /// Structural non-zeros `(row, col)`; see the producing method for the order.
    pub entries: Vec<(u32, u32)>,
    /// The entry values, `values.n_out() == entries.len()`.
    pub values: Function,
}

/// A Jacobian and a Lagrangian Hessian traced as one function (see
/// [`Function::jacobian_and_hessian_lagrangian`]).
#[derive(Clone, Debug)]
pub struct JacobianHessian {
    /// The Jacobian's entries `(row, col)`, as in [`Function::jacobian`].
    pub jac_entries: Vec<(u32, u32)>,
    /// The Hessian's entries `(row, col)`, `row >= col`, as in
    /// [`Function::hessian_lagrangian`].
    pub hess_entries: Vec<(u32, u32)>,
    /// The Jacobian values followed by the Hessian values.
    pub values: Function,
}

impl SparseFunction {
    /// Row indices of the entries.
    pub fn rows(&self) -> Vec<u32> {
        self.entries.iter().map(|e| e.0).collect()
    }
    /// Column indices of the entries.
    pub fn cols(&self) -> Vec<u32> {
        self.entries.iter().map(|e| e.1).collect()
    }
    /// Number of structural non-zeros.
    pub fn nnz(&self) -> usize {
        self.entries.len()
    }
    /// Evaluates the values and scatters them into a dense row-major matrix.
    pub fn eval_dense(&self, x: &[f64], p: &[f64]) -> Vec<f64> {
        let vals = self.values.eval_vec(x, p);
        let mut m = vec![0.0; self.nrows * self.ncols];
        for (&(r, c), v) in self.entries.iter().zip(vals) {
            m[r as usize * self.ncols + c as usize] = v;
        }
        m
    }
}
