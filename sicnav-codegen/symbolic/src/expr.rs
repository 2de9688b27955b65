//! [`Expr`]: a handle to a node of the thread-local graph, implementing
//! [`sicnav_core::Real`] so generic formulas can be traced.
use crate::graph::{BinOp, Graph, UnOp};
use core::ops::{Add, Div, Mul, Neg, Sub};
use sicnav_core::Real;
use std::cell::{Cell, RefCell};

thread_local! {
    static GRAPH: RefCell<(u32, Graph)> = RefCell::new((0, Graph::new()));
    static NEXT_GEN: Cell<u32> = const { Cell::new(1) };
}

/// A scalar expression: a handle to a node of the thread-local, hash-consed
/// expression graph.
///
/// `Expr`s are created while a function is traced by
/// [`Function::trace`](crate::Function::trace) (the inputs it hands to the
/// closure, and everything computed from them) and are only meaningful inside
/// that trace. Outside any trace they live in a default per-thread graph.
/// Construction applies constant folding and the simplifications listed in the
/// crate documentation; equal operations on equal operands give the same node.
///
/// # Panics
/// Combining `Expr`s of two different traces (for example one kept from an
/// earlier trace) panics: that is API misuse.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Expr {
    pub(crate) id: u32,
    pub(crate) gen: u32,
}

impl Expr {
    /// Runs `f` on the current graph, checking that all `args` belong to it.
    fn with(args: &[Expr], f: impl FnOnce(&mut Graph) -> u32) -> Expr {
        GRAPH.with(|g| {
            let mut g = g.borrow_mut();
            let gen = g.0;
            for a in args {
                assert!(
                    a.gen == gen,
                    "sicnav_symbolic: an Expr was used outside the trace that created it"
                );
            }
            let id = f(&mut g.1);
            Expr { id, gen }
        })
    }

    /// A new symbolic constant.
    pub fn constant(v: f64) -> Expr {
        Expr::with(&[], |g| g.cst(v))
    }

    /// The constant value, if this expression folded to a constant.
    pub fn as_constant(self) -> Option<f64> {
        GRAPH.with(|g| {
            let g = g.borrow();
            if g.0 != self.gen {
                return None;
            }
            g.1.const_of(self.id)
        })
    }

    fn un(self, op: UnOp) -> Expr {
        Expr::with(&[self], |g| g.un(op, self.id))
    }

    fn bin(self, op: BinOp, o: Expr) -> Expr {
        Expr::with(&[self, o], |g| g.bin(op, self.id, o.id))
    }
}

/// Installs a fresh graph for the duration of a trace and restores the previous
/// one afterwards (also when the traced closure panics).
pub(crate) struct TraceGuard {
    saved: Option<(u32, Graph)>,
}

impl TraceGuard {
    /// Starts a trace in a fresh graph.
    pub(crate) fn new() -> TraceGuard {
        let gen = NEXT_GEN.with(|n| {
            let g = n.get();
            n.set(g.wrapping_add(1).max(1));
            g
        });
        let saved = GRAPH.with(|g| std::mem::replace(&mut *g.borrow_mut(), (gen, Graph::new())));
        TraceGuard { saved: Some(saved) }
    }

    /// Creates an input node in the trace's graph.
    pub(crate) fn input(&self, f: impl FnOnce(&mut Graph) -> u32) -> Expr {
        Expr::with(&[], f)
    }

    /// Ends the trace, returning its graph and generation.
    pub(crate) fn finish(mut self) -> (u32, Graph) {
        let saved = self.saved.take().expect("trace finished twice");
        GRAPH.with(|g| std::mem::replace(&mut *g.borrow_mut(), saved))
    }
}

impl Drop for TraceGuard {
    fn drop(&mut self) {
        if let Some(saved) = self.saved.take() {
            GRAPH.with(|g| {
                if let Ok(mut g) = g.try_borrow_mut() {
                    *g = saved;
                }
            });
        }
    }
}

impl Add for Expr {
    type Output = Expr;
    fn add(self, o: Expr) -> Expr {
        self.bin(BinOp::Add, o)
    }
}
impl Sub for Expr {
    type Output = Expr;
    fn sub(self, o: Expr) -> Expr {
        self.bin(BinOp::Sub, o)
    }
}
impl Mul for Expr {
    type Output = Expr;
    fn mul(self, o: Expr) -> Expr {
        self.bin(BinOp::Mul, o)
    }
}
impl Div for Expr {
    type Output = Expr;
    fn div(self, o: Expr) -> Expr {
        self.bin(BinOp::Div, o)
    }
}
impl Neg for Expr {
    type Output = Expr;
    fn neg(self) -> Expr {
        self.un(UnOp::Neg)
    }
}

impl Real for Expr {
    fn cst(v: f64) -> Self {
        Expr::constant(v)
    }
    fn sqrt(self) -> Self {
        self.un(UnOp::Sqrt)
    }
    fn sin(self) -> Self {
        self.un(UnOp::Sin)
    }
    fn cos(self) -> Self {
        self.un(UnOp::Cos)
    }
    fn exp(self) -> Self {
        self.un(UnOp::Exp)
    }
    fn abs(self) -> Self {
        self.un(UnOp::Abs)
    }
    fn powi(self, n: i32) -> Self {
        Expr::with(&[self], |g| g.powi(self.id, n))
    }
    fn min(self, other: Self) -> Self {
        self.bin(BinOp::Min, other)
    }
    fn max(self, other: Self) -> Self {
        self.bin(BinOp::Max, other)
    }
    fn lt(self, other: Self) -> Self {
        self.bin(BinOp::Lt, other)
    }
    fn le(self, other: Self) -> Self {
        self.bin(BinOp::Le, other)
    }
    fn if_else(cond: Self, then: Self, otherwise: Self) -> Self {
        Expr::with(&[cond, then, otherwise], |g| {
            g.if_else(cond.id, then.id, otherwise.id)
        })
    }
}
