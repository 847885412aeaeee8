//! A number type for code written once and run either on one `f32` or on eight lanes at once
//! ([`F8`], loops over `[f32; 8]` that LLVM turns into 8-wide vector instructions).
//!
//! Every `F8` operation is the `f32` operation applied lane by lane (no fast-math), so a
//! formula written over [`Real`] gives bit-identical results on both types.

// Lane loops index several arrays at once, the form LLVM vectorises.
#![allow(clippy::needless_range_loop)]

use std::ops::{Add, BitAnd, Div, Mul, Neg, Sub};

/// Lanes of an [`F8`].
pub(crate) const N: usize = 8;

/// The arithmetic the projection and SH code need, on `f32` or on [`F8`].
pub(crate) trait Real:
    Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
{
    /// Per-lane boolean.
    type Mask: Copy + BitAnd<Output = Self::Mask>;
    /// `v` in every lane.
    fn splat(v: f32) -> Self;
    /// Square root.
    fn sqrt(self) -> Self;
    /// Rounding up.
    fn ceil(self) -> Self;
    /// Rounding down.
    fn floor(self) -> Self;
    /// `f32::min` (the non-NaN operand when one is NaN).
    fn min(self, o: Self) -> Self;
    /// `f32::max`.
    fn max(self, o: Self) -> Self;
    /// `self < o`.
    fn lt(self, o: Self) -> Self::Mask;
    /// `self > o`.
    fn gt(self, o: Self) -> Self::Mask;
    /// `self >= o`.
    fn ge(self, o: Self) -> Self::Mask;
    /// `self <= o`.
    fn le(self, o: Self) -> Self::Mask;
    /// `self != o`.
    fn ne(self, o: Self) -> Self::Mask;
    /// Neither infinite nor NaN.
    fn finite(self) -> Self::Mask;
    /// `a` where `m`, else `b`.
    fn select(m: Self::Mask, a: Self, b: Self) -> Self;
    /// `(self as i32) as f32` (Rust's saturating cast, NaN to 0).
    fn via_i32(self) -> Self;
}

impl Real for f32 {
    type Mask = bool;
    #[inline(always)]
    fn splat(v: f32) -> f32 {
        v
    }
    #[inline(always)]
    fn sqrt(self) -> f32 {
        f32::sqrt(self)
    }
    #[inline(always)]
    fn ceil(self) -> f32 {
        f32::ceil(self)
    }
    #[inline(always)]
    fn floor(self) -> f32 {
        f32::floor(self)
    }
    #[inline(always)]
    fn min(self, o: f32) -> f32 {
        f32::min(self, o)
    }
    #[inline(always)]
    fn max(self, o: f32) -> f32 {
        f32::max(self, o)
    }
    #[inline(always)]
    fn lt(self, o: f32) -> bool {
        self < o
    }
    #[inline(always)]
    fn gt(self, o: f32) -> bool {
        self > o
    }
    #[inline(always)]
    fn ge(self, o: f32) -> bool {
        self >= o
    }
    #[inline(always)]
    fn le(self, o: f32) -> bool {
        self <= o
    }
    #[inline(always)]
    fn ne(self, o: f32) -> bool {
        self != o
    }
    #[inline(always)]
    fn finite(self) -> bool {
        self.is_finite()
    }
    #[inline(always)]
    fn select(m: bool, a: f32, b: f32) -> f32 {
        if m {
            a
        } else {
            b
        }
    }
    #[inline(always)]
    fn via_i32(self) -> f32 {
        self as i32 as f32
    }
}

/// Eight `f32` lanes.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct F8(pub [f32; N]);

/// Eight lane flags (all bits set = true), the [`Real::Mask`] of [`F8`].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct M8(pub [u32; N]);

impl M8 {
    /// Lane `l`'s flag.
    #[inline(always)]
    pub fn get(self, l: usize) -> bool {
        self.0[l] != 0
    }
}

/// `F8` from a per-lane function of two `[f32; N]`.
macro_rules! lanewise {
    ($a:expr, $b:expr, |$x:ident, $y:ident| $e:expr) => {{
        let (a, b) = ($a, $b);
        let mut r = [0.0f32; N];
        for l in 0..N {
            let ($x, $y) = (a.0[l], b.0[l]);
            r[l] = $e;
        }
        F8(r)
    }};
}

/// `M8` from a per-lane comparison.
macro_rules! maskwise {
    ($a:expr, $b:expr, |$x:ident, $y:ident| $e:expr) => {{
        let (a, b) = ($a, $b);
        let mut r = [0u32; N];
        for l in 0..N {
            let ($x, $y) = (a.0[l], b.0[l]);
            r[l] = ($e as u32).wrapping_neg();
        }
        M8(r)
    }};
}

/// `F8` from a per-lane function of one `[f32; N]`.
macro_rules! unary {
    ($a:expr, |$x:ident| $e:expr) => {{
        let a = $a;
        let mut r = [0.0f32; N];
        for l in 0..N {
            let $x = a.0[l];
            r[l] = $e;
        }
        F8(r)
    }};
}

impl Add for F8 {
    type Output = F8;
    #[inline(always)]
    fn add(self, o: F8) -> F8 {
        lanewise!(self, o, |x, y| x + y)
    }
}

impl Sub for F8 {
    type Output = F8;
    #[inline(always)]
    fn sub(self, o: F8) -> F8 {
        lanewise!(self, o, |x, y| x - y)
    }
}

impl Mul for F8 {
    type Output = F8;
    #[inline(always)]
    fn mul(self, o: F8) -> F8 {
        lanewise!(self, o, |x, y| x * y)
    }
}

impl Div for F8 {
    type Output = F8;
    #[inline(always)]
    fn div(self, o: F8) -> F8 {
        lanewise!(self, o, |x, y| x / y)
    }
}

impl Neg for F8 {
    type Output = F8;
    #[inline(always)]
    fn neg(self) -> F8 {
        unary!(self, |x| -x)
    }
}

impl BitAnd for M8 {
    type Output = M8;
    #[inline(always)]
    fn bitand(self, o: M8) -> M8 {
        let mut r = [0u32; N];
        for l in 0..N {
            r[l] = self.0[l] & o.0[l];
        }
        M8(r)
    }
}

impl Real for F8 {
    type Mask = M8;
    #[inline(always)]
    fn splat(v: f32) -> F8 {
        F8([v; N])
    }
    #[inline(always)]
    fn sqrt(self) -> F8 {
        unary!(self, |x| x.sqrt())
    }
    #[inline(always)]
    fn ceil(self) -> F8 {
        unary!(self, |x| x.ceil())
    }
    #[inline(always)]
    fn floor(self) -> F8 {
        unary!(self, |x| x.floor())
    }
    #[inline(always)]
    fn min(self, o: F8) -> F8 {
        lanewise!(self, o, |x, y| x.min(y))
    }
    #[inline(always)]
    fn max(self, o: F8) -> F8 {
        lanewise!(self, o, |x, y| x.max(y))
    }
    #[inline(always)]
    fn lt(self, o: F8) -> M8 {
        maskwise!(self, o, |x, y| x < y)
    }
    #[inline(always)]
    fn gt(self, o: F8) -> M8 {
        maskwise!(self, o, |x, y| x > y)
    }
    #[inline(always)]
    fn ge(self, o: F8) -> M8 {
        maskwise!(self, o, |x, y| x >= y)
    }
    #[inline(always)]
    fn le(self, o: F8) -> M8 {
        maskwise!(self, o, |x, y| x <= y)
    }
    #[inline(always)]
    fn ne(self, o: F8) -> M8 {
        maskwise!(self, o, |x, y| x != y)
    }
    #[inline(always)]
    fn finite(self) -> M8 {
        maskwise!(self, self, |x, _y| x.is_finite())
    }
    #[inline(always)]
    fn select(m: M8, a: F8, b: F8) -> F8 {
        let mut r = [0.0f32; N];
        for l in 0..N {
            r[l] = if m.0[l] != 0 { a.0[l] } else { b.0[l] };
        }
        F8(r)
    }
    #[inline(always)]
    fn via_i32(self) -> F8 {
        unary!(self, |x| x as i32 as f32)
    }
}
