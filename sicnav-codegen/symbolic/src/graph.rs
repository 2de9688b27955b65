//! The hash-consed expression graph and its simplifying constructors.
use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hasher};

/// Unary operations.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub(crate) enum UnOp {
    Neg,
    Sqrt,
    Sin,
    Cos,
    Exp,
    Abs,
}

/// Binary operations. `Lt`/`Le` give `1.0`/`0.0`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub(crate) enum BinOp {
    Add,
    Sub,
    Mul,
    Div,
    Min,
    Max,
    Lt,
    Le,
}

/// One node of the graph. Children are indices of earlier nodes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub(crate) enum Node {
    /// A constant, stored as its bit pattern (so `-0.0` and `0.0` differ).
    Const(u64),
    /// Decision variable `x[i]`.
    X(u32),
    /// Parameter `p[i]`.
    P(u32),
    Un(UnOp, u32),
    Bin(BinOp, u32, u32),
    Powi(u32, i32),
    /// `if_else(cond, then, otherwise)`.
    IfElse(u32, u32, u32),
}

impl Node {
    /// The children of the node, in operand order.
    pub(crate) fn children(&self) -> impl Iterator<Item = u32> {
        let (a, b, c) = match *self {
            Node::Const(_) | Node::X(_) | Node::P(_) => (None, None, None),
            Node::Un(_, a) | Node::Powi(a, _) => (Some(a), None, None),
            Node::Bin(_, a, b) => (Some(a), Some(b), None),
            Node::IfElse(c, a, b) => (Some(c), Some(a), Some(b)),
        };
        a.into_iter().chain(b).chain(c)
    }

    /// The same node with children renamed through `f`.
    pub(crate) fn map(&self, mut f: impl FnMut(u32) -> u32) -> Node {
        match *self {
            Node::Const(_) | Node::X(_) | Node::P(_) => *self,
            Node::Un(op, a) => Node::Un(op, f(a)),
            Node::Powi(a, n) => Node::Powi(f(a), n),
            Node::Bin(op, a, b) => Node::Bin(op, f(a), f(b)),
            Node::IfElse(c, a, b) => Node::IfElse(f(c), f(a), f(b)),
        }
    }
}

/// Reference semantics of a unary operation (the `f64` impl of `Real`).
pub(crate) fn eval_un(op: UnOp, a: f64) -> f64 {
    match op {
        UnOp::Neg => -a,
        UnOp::Sqrt => a.sqrt(),
        UnOp::Sin => a.sin(),
        UnOp::Cos => a.cos(),
        UnOp::Exp => a.exp(),
        UnOp::Abs => a.abs(),
    }
}

/// Reference semantics of a binary operation (the `f64` impl of `Real`).
pub(crate) fn eval_bin(op: BinOp, a: f64, b: f64) -> f64 {
    match op {
        BinOp::Add => a + b,
        BinOp::Sub => a - b,
        BinOp::Mul => a * b,
        BinOp::Div => a / b,
        BinOp::Min => {
            if b < a {
                b
            } else {
                a
            }
        }
        BinOp::Max => {
            if b > a {
                b
            } else {
                a
            }
        }
        BinOp::Lt => {
            if a < b {
                1.0
            } else {
                0.0
            }
        }
        BinOp::Le => {
            if a <= b {
                1.0
            } else {
                0.0
            }
        }
    }
}

/// FxHash-style hasher: fast, deterministic (only used for lookups; no
/// iteration order ever leaks into the output).
#[derive(Default, Clone, Copy)]
pub(crate) struct FxHasher(u64);

impl Hasher for FxHasher {
    fn finish(&self) -> u64 {
        self.0
    }
    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.write_u64(u64::from(b));
        }
    }
    fn write_u8(&mut self, i: u8) {
        self.write_u64(u64::from(i));
    }
    fn write_u32(&mut self, i: u32) {
        self.write_u64(u64::from(i));
    }
    fn write_i32(&mut self, i: i32) {
        self.write_u64(i as u32 as u64);
    }
    fn write_isize(&mut self, i: isize) {
        self.write_u64(i as u64);
    }
    fn write_usize(&mut self, i: usize) {
        self.write_u64(i as u64);
    }
    fn write_u64(&mut self, i: u64) {
        self.0 = (self.0.rotate_left(5) ^ i).wrapping_mul(0x51_7c_c1_b7_27_22_0a_95);
    }
}

pub(crate) type FxMap<K, V> = HashMap<K, V, BuildHasherDefault<FxHasher>>;

/// An arena of hash-consed nodes in topological (creation) order.
#[derive(Clone, Default)]
pub(crate) struct Graph {
    pub(crate) nodes: Vec<Node>,
    map: FxMap<Node, u32>,
}

const ZERO: u64 = 0; // bits of +0.0

impl Graph {
    /// An empty graph.
    pub(crate) fn new() -> Graph {
        Graph::default()
    }

    /// A graph holding exactly `nodes` (already simplified and unique, children
    /// before parents), with the same indices.
    pub(crate) fn from_nodes(nodes: &[Node]) -> Graph {
        let mut g = Graph {
            nodes: Vec::with_capacity(nodes.len() * 4),
            map: FxMap::default(),
        };
        g.map.reserve(nodes.len() * 4);
        for &n in nodes {
            g.raw(n);
        }
        g
    }

    /// Number of nodes.
    pub(crate) fn len(&self) -> usize {
        self.nodes.len()
    }

    /// Inserts `n` without simplification (or finds it).
    fn raw(&mut self, n: Node) -> u32 {
        if let Some(&i) = self.map.get(&n) {
            return i;
        }
        let i = u32::try_from(self.nodes.len()).expect("expression graph exceeds u32::MAX nodes");
        self.nodes.push(n);
        self.map.insert(n, i);
        i
    }

    /// The value of node `i` if it is a constant.
    pub(crate) fn const_of(&self, i: u32) -> Option<f64> {
        match self.nodes[i as usize] {
            Node::Const(b) => Some(f64::from_bits(b)),
            _ => None,
        }
    }

    fn is_const(&self, i: u32, v: f64) -> bool {
        self.const_of(i) == Some(v)
    }

    fn neg_of(&self, i: u32) -> Option<u32> {
        match self.nodes[i as usize] {
            Node::Un(UnOp::Neg, a) => Some(a),
            _ => None,
        }
    }

    /// A constant node.
    pub(crate) fn cst(&mut self, v: f64) -> u32 {
        self.raw(Node::Const(v.to_bits()))
    }

    /// The constant `0.0`.
    pub(crate) fn zero(&mut self) -> u32 {
        self.raw(Node::Const(ZERO))
    }

    /// Input `x[i]`.
    pub(crate) fn x(&mut self, i: u32) -> u32 {
        self.raw(Node::X(i))
    }

    /// Parameter `p[i]`.
    pub(crate) fn p(&mut self, i: u32) -> u32 {
        self.raw(Node::P(i))
    }

    /// Node index of `x[i]` if present.
    pub(crate) fn find(&self, n: Node) -> Option<u32> {
        self.map.get(&n).copied()
    }

    /// Simplifying unary constructor.
    pub(crate) fn un(&mut self, op: UnOp, a: u32) -> u32 {
        if let Some(c) = self.const_of(a) {
            return self.cst(eval_un(op, c));
        }
        match op {
            UnOp::Neg => {
                if let Some(inner) = self.neg_of(a) {
                    return inner;
                }
                if let Node::Bin(BinOp::Sub, l, r) = self.nodes[a as usize] {
                    // -(l - r) = r - l exactly (IEEE subtraction is antisymmetric).
                    return self.bin(BinOp::Sub, r, l);
                }
            }
            UnOp::Abs => {
                if let Some(inner) = self.neg_of(a) {
                    return self.un(UnOp::Abs, inner);
                }
                if let Node::Un(UnOp::Abs, _) = self.nodes[a as usize] {
                    return a;
                }
            }
            _ => {}
        }
        self.raw(Node::Un(op, a))
    }

    /// Simplifying binary constructor.
    pub(crate) fn bin(&mut self, op: BinOp, a: u32, b: u32) -> u32 {
        if let (Some(x), Some(y)) = (self.const_of(a), self.const_of(b)) {
            return self.cst(eval_bin(op, x, y));
        }
        match op {
            BinOp::Add => {
                if self.is_const(a, 0.0) || self.is_const(a, -0.0) {
                    return b;
                }
                if self.is_const(b, 0.0) || self.is_const(b, -0.0) {
                    return a;
                }
                if let Some(nb) = self.neg_of(b) {
                    return self.bin(BinOp::Sub, a, nb);
                }
                if let Some(na) = self.neg_of(a) {
                    return self.bin(BinOp::Sub, b, na);
                }
                // x + (-c) = x - c exactly.
                for (u, v) in [(a, b), (b, a)] {
                    if let Some(c) = self.const_of(v) {
                        if c < 0.0 {
                            let m = self.cst(-c);
                            return self.bin(BinOp::Sub, u, m);
                        }
                    }
                }
                let (a, b) = if a <= b { (a, b) } else { (b, a) };
                self.raw(Node::Bin(op, a, b))
            }
            BinOp::Sub => {
                if self.is_const(b, 0.0) || self.is_const(b, -0.0) {
                    return a;
                }
                if self.is_const(a, 0.0) || self.is_const(a, -0.0) {
                    return self.un(UnOp::Neg, b);
                }
                if a == b {
                    return self.zero();
                }
                if let Some(nb) = self.neg_of(b) {
                    return self.bin(BinOp::Add, a, nb);
                }
                self.raw(Node::Bin(op, a, b))
            }
            BinOp::Mul => {
                for (u, v) in [(a, b), (b, a)] {
                    if let Some(c) = self.const_of(u) {
                        if c == 0.0 {
                            return self.zero();
                        }
                        if c == 1.0 {
                            return v;
                        }
                        if c == -1.0 {
                            return self.un(UnOp::Neg, v);
                        }
                    }
                }
                if let (Some(na), Some(nb)) = (self.neg_of(a), self.neg_of(b)) {
                    return self.bin(BinOp::Mul, na, nb);
                }
                let (a, b) = if a <= b { (a, b) } else { (b, a) };
                self.raw(Node::Bin(op, a, b))
            }
            BinOp::Div => {
                if self.is_const(a, 0.0) || self.is_const(a, -0.0) {
                    return self.zero();
                }
                if self.is_const(b, 1.0) {
                    return a;
                }
                if self.is_const(b, -1.0) {
                    return self.un(UnOp::Neg, a);
                }
                if let (Some(na), Some(nb)) = (self.neg_of(a), self.neg_of(b)) {
                    return self.bin(BinOp::Div, na, nb);
                }
                self.raw(Node::Bin(op, a, b))
            }
            BinOp::Min | BinOp::Max => {
                if a == b {
                    return a;
                }
                self.raw(Node::Bin(op, a, b))
            }
            BinOp::Lt => {
                if a == b {
                    return self.zero();
                }
                self.raw(Node::Bin(op, a, b))
            }
            BinOp::Le => {
                if a == b {
                    return self.cst(1.0);
                }
                self.raw(Node::Bin(op, a, b))
            }
        }
    }

    /// Simplifying `powi`.
    pub(crate) fn powi(&mut self, a: u32, n: i32) -> u32 {
        if let Some(c) = self.const_of(a) {
            return self.cst(c.powi(n));
        }
        match n {
            0 => self.cst(1.0),
            1 => a,
            _ => self.raw(Node::Powi(a, n)),
        }
    }

    /// Simplifying `if_else`.
    pub(crate) fn if_else(&mut self, c: u32, a: u32, b: u32) -> u32 {
        if let Some(v) = self.const_of(c) {
            return if v != 0.0 { a } else { b };
        }
        if a == b {
            return a;
        }
        if self.is_const(a, 1.0)
            && self.is_const(b, 0.0)
            && matches!(
                self.nodes[c as usize],
                Node::Bin(BinOp::Lt | BinOp::Le, _, _)
            )
        {
            return c;
        }
        self.raw(Node::IfElse(c, a, b))
    }

    /// `a + b`.
    pub(crate) fn add(&mut self, a: u32, b: u32) -> u32 {
        self.bin(BinOp::Add, a, b)
    }
    /// `a * b`.
    pub(crate) fn mul(&mut self, a: u32, b: u32) -> u32 {
        self.bin(BinOp::Mul, a, b)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hash_consing_shares_nodes() {
        let mut g = Graph::new();
        let x = g.x(0);
        let y = g.x(1);
        let a = g.add(x, y);
        let b = g.add(y, x);
        assert_eq!(a, b);
        let s1 = g.un(UnOp::Sin, a);
        let s2 = g.un(UnOp::Sin, b);
        assert_eq!(s1, s2);
        assert_eq!(g.len(), 4);
    }

    #[test]
    fn identities() {
        let mut g = Graph::new();
        let x = g.x(0);
        let zero = g.cst(0.0);
        let one = g.cst(1.0);
        assert_eq!(g.add(x, zero), x);
        assert_eq!(g.mul(one, x), x);
        assert_eq!(g.mul(x, zero), zero);
        let n = g.un(UnOp::Neg, x);
        assert_eq!(g.un(UnOp::Neg, n), x);
        assert_eq!(g.bin(BinOp::Sub, x, x), zero);
        let two = g.cst(2.0);
        let three = g.cst(3.0);
        let six = g.mul(two, three);
        assert_eq!(g.const_of(six), Some(6.0));
        let c = g.bin(BinOp::Lt, x, two);
        assert_eq!(g.if_else(c, one, zero), c);
        assert_eq!(g.if_else(one, x, two), x);
        assert_eq!(g.if_else(c, x, x), x);
    }
}
