//! The scalar trait shared by numeric and symbolic code.
//!
//! Formulas (ORCA lines, dynamics, costs, constraints) are written once as
//! generic functions over [`Real`]. With `f64` they compute numbers; with the
//! code generator's symbolic `Expr` they build an expression graph that is
//! differentiated and emitted as Rust.
//!
//! Booleans are scalars, CasADi style: comparisons return `1.0` (true) or
//! `0.0` (false), and [`Real::if_else`] selects on a condition `!= 0`. The
//! derivative of a comparison is zero and the derivative of `if_else` follows
//! the branch that is active at the evaluation point (piecewise smooth).
use core::ops::{Add, Div, Mul, Neg, Sub};

/// A real scalar: `f64`, or a symbolic expression.
pub trait Real:
    Copy
    + core::fmt::Debug
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
{
    /// A constant.
    fn cst(v: f64) -> Self;
    /// Square root.
    fn sqrt(self) -> Self;
    /// Sine.
    fn sin(self) -> Self;
    /// Cosine.
    fn cos(self) -> Self;
    /// Exponential.
    fn exp(self) -> Self;
    /// Absolute value (derivative `sign(x)`, zero at zero).
    fn abs(self) -> Self;
    /// Integer power.
    fn powi(self, n: i32) -> Self;
    /// Minimum (derivative follows the smaller argument, the first on ties).
    fn min(self, other: Self) -> Self;
    /// Maximum (derivative follows the larger argument, the first on ties).
    fn max(self, other: Self) -> Self;
    /// `self < other` as 1.0 / 0.0.
    fn lt(self, other: Self) -> Self;
    /// `self <= other` as 1.0 / 0.0.
    fn le(self, other: Self) -> Self;
    /// `self > other` as 1.0 / 0.0.
    fn gt(self, other: Self) -> Self {
        other.lt(self)
    }
    /// `self >= other` as 1.0 / 0.0.
    fn ge(self, other: Self) -> Self {
        other.le(self)
    }
    /// `then` where `cond != 0`, else `otherwise`.
    fn if_else(cond: Self, then: Self, otherwise: Self) -> Self;

    /// Logical and of two conditions (1.0 / 0.0).
    fn and(self, other: Self) -> Self {
        Self::if_else(self, other, Self::cst(0.0))
    }
    /// Logical or of two conditions (1.0 / 0.0).
    fn or(self, other: Self) -> Self {
        Self::if_else(self, Self::cst(1.0), other)
    }
    /// Logical not of a condition (1.0 / 0.0).
    fn not(self) -> Self {
        Self::if_else(self, Self::cst(0.0), Self::cst(1.0))
    }
    /// `self * self`.
    fn sq(self) -> Self {
        self * self
    }
}

impl Real for f64 {
    #[inline]
    fn cst(v: f64) -> Self {
        v
    }
    #[inline]
    fn sqrt(self) -> Self {
        f64::sqrt(self)
    }
    #[inline]
    fn sin(self) -> Self {
        f64::sin(self)
    }
    #[inline]
    fn cos(self) -> Self {
        f64::cos(self)
    }
    #[inline]
    fn exp(self) -> Self {
        f64::exp(self)
    }
    #[inline]
    fn abs(self) -> Self {
        f64::abs(self)
    }
    #[inline]
    fn powi(self, n: i32) -> Self {
        f64::powi(self, n)
    }
    #[inline]
    fn min(self, other: Self) -> Self {
        if other < self {
            other
        } else {
            self
        }
    }
    #[inline]
    fn max(self, other: Self) -> Self {
        if other > self {
            other
        } else {
            self
        }
    }
    #[inline]
    fn lt(self, other: Self) -> Self {
        if self < other {
            1.0
        } else {
            0.0
        }
    }
    #[inline]
    fn le(self, other: Self) -> Self {
        if self <= other {
            1.0
        } else {
            0.0
        }
    }
    #[inline]
    fn if_else(cond: Self, then: Self, otherwise: Self) -> Self {
        if cond != 0.0 {
            then
        } else {
            otherwise
        }
    }
}

/// 2-D vector helpers over [`Real`].
pub mod v2 {
    use super::Real;
    /// Dot product.
    pub fn dot<S: Real>(a: [S; 2], b: [S; 2]) -> S {
        a[0] * b[0] + a[1] * b[1]
    }
    /// 2-D cross product `a.x b.y - a.y b.x` (RVO2's `det`).
    pub fn det<S: Real>(a: [S; 2], b: [S; 2]) -> S {
        a[0] * b[1] - a[1] * b[0]
    }
    /// `a + b`.
    pub fn add<S: Real>(a: [S; 2], b: [S; 2]) -> [S; 2] {
        [a[0] + b[0], a[1] + b[1]]
    }
    /// `a - b`.
    pub fn sub<S: Real>(a: [S; 2], b: [S; 2]) -> [S; 2] {
        [a[0] - b[0], a[1] - b[1]]
    }
    /// `s * a`.
    pub fn scale<S: Real>(s: S, a: [S; 2]) -> [S; 2] {
        [s * a[0], s * a[1]]
    }
    /// Squared norm.
    pub fn norm_sq<S: Real>(a: [S; 2]) -> S {
        dot(a, a)
    }
    /// Component-wise selection.
    pub fn select<S: Real>(c: S, a: [S; 2], b: [S; 2]) -> [S; 2] {
        [S::if_else(c, a[0], b[0]), S::if_else(c, a[1], b[1])]
    }
}
