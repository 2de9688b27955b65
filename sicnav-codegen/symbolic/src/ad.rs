//! Sparse automatic differentiation on the DAG.
use crate::function::{Function, JacobianHessian, SparseFunction};
use crate::graph::{BinOp, Graph, Node, UnOp};
use std::rc::Rc;

#[derive(Clone, Copy)]
enum Weight {
    Scale(u32),
    /// Pass the derivative where `cond != 0` (`true`) or where `cond == 0` (`false`).
    Select(u32, bool),
}

/// The differentiable children of node `n` with their weights.
fn partials(g: &mut Graph, n: u32) -> Vec<(u32, Weight)> {
    use Weight::{Scale, Select};
    let node = g.nodes[n as usize];
    match node {
        Node::Const(_) | Node::X(_) | Node::P(_) => vec![],
        Node::Un(op, a) => {
            let w = match op {
                UnOp::Neg => g.cst(-1.0),
                UnOp::Sqrt => {
                    let h = g.cst(0.5);
                    g.bin(BinOp::Div, h, n)
                }
                UnOp::Sin => g.un(UnOp::Cos, a),
                UnOp::Cos => {
                    let s = g.un(UnOp::Sin, a);
                    g.un(UnOp::Neg, s)
                }
                UnOp::Exp => n,
                UnOp::Abs => {
                    let z = g.zero();
                    let pos = g.bin(BinOp::Lt, z, a);
                    let neg = g.bin(BinOp::Lt, a, z);
                    g.bin(BinOp::Sub, pos, neg)
                }
            };
            vec![(a, Scale(w))]
        }
        Node::Powi(a, k) => {
            let pw = g.powi(a, k - 1);
            let kc = g.cst(f64::from(k));
            vec![(a, Scale(g.mul(kc, pw)))]
        }
        Node::Bin(op, a, b) => match op {
            BinOp::Add => {
                let one = g.cst(1.0);
                vec![(a, Scale(one)), (b, Scale(one))]
            }
            BinOp::Sub => {
                let one = g.cst(1.0);
                let m1 = g.cst(-1.0);
                vec![(a, Scale(one)), (b, Scale(m1))]
            }
            BinOp::Mul => vec![(a, Scale(b)), (b, Scale(a))],
            BinOp::Div => {
                let one = g.cst(1.0);
                let inv = g.bin(BinOp::Div, one, b);
                let q = g.bin(BinOp::Div, n, b);
                let nq = g.un(UnOp::Neg, q);
                vec![(a, Scale(inv)), (b, Scale(nq))]
            }
            BinOp::Min => {
                let c = g.bin(BinOp::Lt, b, a);
                vec![(b, Select(c, true)), (a, Select(c, false))]
            }
            BinOp::Max => {
                let c = g.bin(BinOp::Lt, a, b);
                vec![(b, Select(c, true)), (a, Select(c, false))]
            }
            BinOp::Lt | BinOp::Le => vec![],
        },
        Node::IfElse(c, a, b) => vec![(a, Select(c, true)), (b, Select(c, false))],
    }
}

fn apply(g: &mut Graph, w: Weight, d: u32) -> u32 {
    match w {
        Weight::Scale(s) => g.mul(s, d),
        Weight::Select(c, true) => {
            let z = g.zero();
            g.if_else(c, d, z)
        }
        Weight::Select(c, false) => {
            let z = g.zero();
            g.if_else(c, z, d)
        }
    }
}

/// `dep[i]`: node `i` structurally depends on some `x`.
fn depends_on_x(g: &Graph) -> Vec<bool> {
    let mut dep = vec![false; g.len()];
    for i in 0..g.len() {
        dep[i] = match g.nodes[i] {
            Node::X(_) => true,
            Node::Const(_) | Node::P(_) => false,
            // Comparisons have a zero derivative; an if_else only through its branches.
            Node::Bin(BinOp::Lt | BinOp::Le, _, _) => false,
            Node::IfElse(_, a, b) => dep[a as usize] || dep[b as usize],
            n => n.children().any(|c| dep[c as usize]),
        };
    }
    dep
}

type Tangent = Rc<Vec<(u32, u32)>>;

/// Sparse forward mode: for each target node, the sorted `(x index, derivative
/// node)` list of its structurally non-zero partials.
///
/// `limits[k]` is the largest `x` index whose derivative is wanted for
/// `targets[k]`; each node only carries the entries some target below it wants
/// (`need[i]`: the largest limit over the targets `i` feeds). The Hessian uses
/// this to skip the upper triangle.
fn forward_sparse(g: &mut Graph, targets: &[u32], limits: &[u32]) -> Vec<Tangent> {
    let n0 = g.len();
    let dep = depends_on_x(g);
    // need[i] = 1 + the largest wanted column at node i (0: not needed).
    let mut need = vec![0u64; n0];
    for (&t, &lim) in targets.iter().zip(limits) {
        if dep[t as usize] {
            need[t as usize] = need[t as usize].max(u64::from(lim) + 1);
        }
    }
    for i in (0..n0).rev() {
        if need[i] > 0 {
            for c in g.nodes[i].children() {
                if dep[c as usize] {
                    need[c as usize] = need[c as usize].max(need[i]);
                }
            }
        }
    }
    let needed: Vec<bool> = need.iter().map(|&n| n > 0).collect();
    let empty: Tangent = Rc::new(Vec::new());
    let mut tan: Vec<Option<Tangent>> = vec![None; n0];
    let one = g.cst(1.0);
    for i in 0..n0 {
        if !needed[i] {
            continue;
        }
        let t = match g.nodes[i] {
            Node::X(j) if u64::from(j) < need[i] => Rc::new(vec![(j, one)]),
            Node::X(_) => empty.clone(),
            _ => {
                let parts = partials(g, i as u32);
                let lim = need[i];
                // A child's entries up to this node's limit (a prefix: entries are sorted).
                let cut = |t: &Option<Tangent>| -> Tangent {
                    match t {
                        None => empty.clone(),
                        Some(t) => {
                            let k = t.partition_point(|e| u64::from(e.0) < lim);
                            if k == t.len() {
                                t.clone()
                            } else {
                                Rc::new(t[..k].to_vec())
                            }
                        }
                    }
                };
                if let [(a, Weight::Select(c, true)), (b, Weight::Select(c2, false))] = parts[..] {
                    if c == c2 && dep[a as usize] && dep[b as usize] {
                        // Both branches vary: one `if_else(c, da, db)` per entry.
                        let (ta, tb) = (cut(&tan[a as usize]), cut(&tan[b as usize]));
                        tan[i] = Some(Rc::new(merge_select(g, c, &ta, &tb)));
                        continue;
                    }
                }
                let mut acc: Option<Tangent> = None;
                for (c, w) in parts {
                    if !dep[c as usize] {
                        continue;
                    }
                    let child = cut(&tan[c as usize]);
                    let scaled: Tangent = match w {
                        Weight::Scale(s) if s == one => child,
                        _ => Rc::new(child.iter().map(|&(j, d)| (j, apply(g, w, d))).collect()),
                    };
                    acc = Some(match acc {
                        None => scaled,
                        Some(prev) => Rc::new(merge_add(g, &prev, &scaled)),
                    });
                }
                acc.unwrap_or_else(|| empty.clone())
            }
        };
        tan[i] = Some(t);
    }
    targets
        .iter()
        .map(|&t| tan[t as usize].clone().unwrap_or_else(|| empty.clone()))
        .collect()
}

/// Entry-wise `if_else(c, a_j, b_j)` of two sorted tangents (missing entries are 0).
fn merge_select(g: &mut Graph, c: u32, a: &[(u32, u32)], b: &[(u32, u32)]) -> Vec<(u32, u32)> {
    let z = g.zero();
    let mut out = Vec::with_capacity(a.len() + b.len());
    let (mut i, mut j) = (0, 0);
    while i < a.len() || j < b.len() {
        let ca = a.get(i).map_or(u32::MAX, |e| e.0);
        let cb = b.get(j).map_or(u32::MAX, |e| e.0);
        let col = ca.min(cb);
        let da = if ca == col {
            i += 1;
            a[i - 1].1
        } else {
            z
        };
        let db = if cb == col {
            j += 1;
            b[j - 1].1
        } else {
            z
        };
        out.push((col, g.if_else(c, da, db)));
    }
    out
}

fn merge_add(g: &mut Graph, a: &[(u32, u32)], b: &[(u32, u32)]) -> Vec<(u32, u32)> {
    let mut out = Vec::with_capacity(a.len() + b.len());
    let (mut i, mut j) = (0, 0);
    while i < a.len() && j < b.len() {
        match a[i].0.cmp(&b[j].0) {
            core::cmp::Ordering::Less => {
                out.push(a[i]);
                i += 1;
            }
            core::cmp::Ordering::Greater => {
                out.push(b[j]);
                j += 1;
            }
            core::cmp::Ordering::Equal => {
                out.push((a[i].0, g.add(a[i].1, b[j].1)));
                i += 1;
                j += 1;
            }
        }
    }
    out.extend_from_slice(&a[i..]);
    out.extend_from_slice(&b[j..]);
    out
}

/// Reverse sweep: the gradient with respect to `x` (one node per `x`, possibly
/// the constant 0) of `sum_k seed_k * out_k`.
fn reverse(g: &mut Graph, n_x: usize, seeds: &[(u32, u32)]) -> Vec<u32> {
    let n0 = g.len();
    let dep = depends_on_x(g);
    let mut bar: Vec<Option<u32>> = vec![None; n0];
    for &(node, seed) in seeds {
        if dep[node as usize] {
            let s = match bar[node as usize] {
                None => seed,
                Some(prev) => g.add(prev, seed),
            };
            bar[node as usize] = Some(s);
        }
    }
    for i in (0..n0).rev() {
        let Some(b) = bar[i] else { continue };
        if matches!(g.nodes[i], Node::X(_)) {
            continue;
        }
        for (c, w) in partials(g, i as u32) {
            if !dep[c as usize] {
                continue;
            }
            let contrib = apply(g, w, b);
            let s = match bar[c as usize] {
                None => contrib,
                Some(prev) => g.add(prev, contrib),
            };
            bar[c as usize] = Some(s);
        }
    }
    (0..n_x)
        .map(|j| match g.find(Node::X(j as u32)) {
            Some(id) if (id as usize) < n0 => bar[id as usize].unwrap_or_else(|| g.zero()),
            _ => g.zero(),
        })
        .collect()
}

fn is_zero(g: &Graph, e: u32) -> bool {
    g.const_of(e) == Some(0.0)
}

/// The structurally non-zero entries `(row, col)` of Jacobian tangents, in
/// (row, col) order, with their nodes.
fn jacobian_entries(g: &Graph, tans: &[Tangent]) -> (Vec<(u32, u32)>, Vec<u32>) {
    let mut entries = Vec::new();
    let mut outs = Vec::new();
    for (r, t) in tans.iter().enumerate() {
        for &(c, e) in t.iter() {
            if !is_zero(g, e) {
                entries.push((r as u32, c));
                outs.push(e);
            }
        }
    }
    (entries, outs)
}

/// The lower-triangle (`row >= col`) structurally non-zero entries of the
/// Lagrangian gradient's tangents, sorted by (col, row), with their nodes.
fn hessian_entries(g: &Graph, tans: &[Tangent]) -> (Vec<(u32, u32)>, Vec<u32>) {
    let mut trip = Vec::new();
    for (r, t) in tans.iter().enumerate() {
        for &(c, e) in t.iter() {
            if (c as usize) <= r && !is_zero(g, e) {
                trip.push((c, r as u32, e));
            }
        }
    }
    trip.sort_unstable_by_key(|&(c, r, _)| (c, r));
    (
        trip.iter().map(|&(c, r, _)| (r, c)).collect(),
        trip.iter().map(|t| t.2).collect(),
    )
}

impl Function {
    /// Sparse Jacobian of the outputs `rows` with respect to `x`.
    ///
    /// `entries` are `(row - rows.start, col)` sorted by `(row, col)` (CSR
    /// order), only structurally non-zero entries (after simplification);
    /// `values` takes the same `x` and `p` as `self` and has one output per entry.
    ///
    /// # Panics
    /// If `rows` is out of `0..n_out`.
    pub fn jacobian(&self, rows: core::ops::Range<usize>) -> SparseFunction {
        assert!(
            rows.start <= rows.end && rows.end <= self.n_out(),
            "jacobian rows out of range"
        );
        let mut g = Graph::from_nodes(&self.nodes);
        let targets: Vec<u32> = self.outputs[rows.clone()].to_vec();
        let tans = forward_sparse(&mut g, &targets, &vec![u32::MAX; targets.len()]);
        let (entries, outs) = jacobian_entries(&g, &tans);
        SparseFunction {
            nrows: rows.len(),
            ncols: self.n_x,
            entries,
            values: Function::from_graph(
                &format!("{}_jac", self.name),
                self.n_x,
                self.n_p,
                &g,
                &outs,
            ),
        }
    }

    /// Sparse gradient (reverse mode) of output `output` with respect to `x`,
    /// as a `1 x n_x` [`SparseFunction`] with entries `(0, col)` sorted by `col`.
    ///
    /// # Panics
    /// If `output >= n_out`.
    pub fn gradient(&self, output: usize) -> SparseFunction {
        assert!(output < self.n_out(), "gradient output out of range");
        let mut g = Graph::from_nodes(&self.nodes);
        let one = g.cst(1.0);
        let grad = reverse(&mut g, self.n_x, &[(self.outputs[output], one)]);
        sparse_row(
            &format!("{}_grad", self.name),
            self.n_x,
            self.n_p,
            &g,
            &grad,
        )
    }

    /// Gradient (reverse mode) with respect to `x` of the Lagrangian
    /// `sigma * out[objective] + sum_i lambda_i * out[constraints.start + i]`,
    /// as a `1 x n_x` [`SparseFunction`] (entries `(0, col)` sorted by `col`)
    /// whose `values` take `x` and `[p..., sigma, lambda_0, ..., lambda_{m-1}]`
    /// like [`Function::hessian_lagrangian`].
    ///
    /// # Panics
    /// If `objective` or `constraints` is out of `0..n_out`.
    pub fn gradient_lagrangian(
        &self,
        objective: Option<usize>,
        constraints: core::ops::Range<usize>,
    ) -> SparseFunction {
        let (g, grad) = self.lagrangian_gradient_graph(objective, constraints.clone());
        sparse_row(
            &format!("{}_grad_l", self.name),
            self.n_x,
            self.n_p + 1 + constraints.len(),
            &g,
            &grad,
        )
    }

    /// The graph holding the gradient of the Lagrangian (one node per `x`).
    fn lagrangian_gradient_graph(
        &self,
        objective: Option<usize>,
        constraints: core::ops::Range<usize>,
    ) -> (Graph, Vec<u32>) {
        assert!(
            constraints.start <= constraints.end && constraints.end <= self.n_out(),
            "Lagrangian constraints out of range"
        );
        if let Some(o) = objective {
            assert!(o < self.n_out(), "Lagrangian objective out of range");
        }
        let mut g = Graph::from_nodes(&self.nodes);
        let sigma = g.p(self.n_p as u32);
        let mut seeds = Vec::with_capacity(constraints.len() + 1);
        if let Some(o) = objective {
            seeds.push((self.outputs[o], sigma));
        }
        for (i, k) in constraints.enumerate() {
            let lam = g.p((self.n_p + 1 + i) as u32);
            seeds.push((self.outputs[k], lam));
        }
        let grad = reverse(&mut g, self.n_x, &seeds);
        (g, grad)
    }

    /// Lower triangle (`row >= col`) of the Hessian with respect to `x` of the
    /// Lagrangian `sigma * out[objective] + sum_i lambda_i * out[constraints.start + i]`
    /// (`objective == None`: no `sigma` term).
    ///
    /// `entries` are sorted by `(col, row)` (CSC order of the lower triangle).
    /// `values` takes `x` and the extended parameter vector
    /// `[p..., sigma, lambda_0, ..., lambda_{m-1}]` (length `n_p + 1 + m`,
    /// `m = constraints.len()`; `sigma` is present even when `objective` is
    /// `None`, for a uniform signature).
    ///
    /// # Panics
    /// If `objective` or `constraints` is out of `0..n_out`.
    pub fn hessian_lagrangian(
        &self,
        objective: Option<usize>,
        constraints: core::ops::Range<usize>,
    ) -> SparseFunction {
        let m = constraints.len();
        let (mut g, grad) = self.lagrangian_gradient_graph(objective, constraints);
        // Row r of the lower triangle only needs columns 0..=r.
        let limits: Vec<u32> = (0..grad.len() as u32).collect();
        let tans = forward_sparse(&mut g, &grad, &limits);
        let (entries, outs) = hessian_entries(&g, &tans);
        SparseFunction {
            nrows: self.n_x,
            ncols: self.n_x,
            entries,
            values: Function::from_graph(
                &format!("{}_hess", self.name),
                self.n_x,
                self.n_p + 1 + m,
                &g,
                &outs,
            ),
        }
    }

    /// [`Function::jacobian`] of `rows` and [`Function::hessian_lagrangian`]
    /// of `objective`, `constraints` traced into one graph, so that their
    /// common subexpressions (the forward tangents of the primal nodes) are
    /// shared: the Jacobian's entries (as in `jacobian`), the Hessian's
    /// entries (as in `hessian_lagrangian`) and one function whose outputs
    /// are the Jacobian values followed by the Hessian values, taking `x`
    /// and the Hessian's extended parameter vector.
    ///
    /// # Panics
    /// If a range is out of `0..n_out`.
    pub fn jacobian_and_hessian_lagrangian(
        &self,
        rows: core::ops::Range<usize>,
        objective: Option<usize>,
        constraints: core::ops::Range<usize>,
    ) -> JacobianHessian {
        assert!(
            rows.start <= rows.end && rows.end <= self.n_out(),
            "jacobian rows out of range"
        );
        let m = constraints.len();
        let (mut g, grad) = self.lagrangian_gradient_graph(objective, constraints);
        let targets: Vec<u32> = self.outputs[rows].to_vec();
        let tans = forward_sparse(&mut g, &targets, &vec![u32::MAX; targets.len()]);
        let (jac_entries, mut outs) = jacobian_entries(&g, &tans);
        let limits: Vec<u32> = (0..grad.len() as u32).collect();
        let tans = forward_sparse(&mut g, &grad, &limits);
        let (hess_entries, hess_outs) = hessian_entries(&g, &tans);
        outs.extend(hess_outs);
        JacobianHessian {
            jac_entries,
            hess_entries,
            values: Function::from_graph(
                &format!("{}_jac_hess", self.name),
                self.n_x,
                self.n_p + 1 + m,
                &g,
                &outs,
            ),
        }
    }
}

/// A dense gradient (one node per input) as a `1 x n_x` [`SparseFunction`]
/// keeping only the structurally non-zero entries, in column order.
fn sparse_row(name: &str, n_x: usize, n_p: usize, g: &Graph, grad: &[u32]) -> SparseFunction {
    let mut entries = Vec::new();
    let mut outs = Vec::new();
    for (c, &e) in grad.iter().enumerate() {
        if !is_zero(g, e) {
            entries.push((0, c as u32));
            outs.push(e);
        }
    }
    SparseFunction {
        nrows: 1,
        ncols: n_x,
        entries,
        values: Function::from_graph(name, n_x, n_p, g, &outs),
    }
}
