//! Scalar-generic numerics: the number type the hot algorithms are written over, so that one
//! implementation runs one simulation (`f64`) or several at once in SIMD lanes ([`Lanes`]).
//!
//! A batch of runs of one structure (the same blocks, different numbers) is stepped in lock-step,
//! one run per lane: every arithmetic operation acts on all lanes at once. Code written over
//! [`Real`] is the same for `f64` and for lanes, instantiated for each. Today that is the KCO89
//! loop of `adaptarm-sim`'s lane engine (the closed-form arm, the KCO89 signals and regressor, the
//! gradient law and RK4, written with the `f64` engine's operations in its order); the public
//! `f64` APIs of this crate are unchanged and not written over [`Real`].
//!
//! # Bit-identity
//!
//! Addition, subtraction, multiplication, division and square root are correctly rounded in IEEE
//! 754, lane by lane as in scalar code, so a lane computes exactly what the `f64` instance computes
//! from the same inputs, provided the operations are the same and in the same order (the generic
//! code fixes both) and none is contracted into a fused multiply-add (Rust never contracts; the
//! lane code calls no FMA). Functions the hardware does not provide correctly rounded (`sin`,
//! `cos`, `tanh`) are taken lane by lane from the scalar libm, so they too give the scalar bits.
//! Comparisons give per-lane masks and branches become per-lane selects with the semantics of the
//! scalar code (`f64::clamp`, `f64::max` with NaN, the sign with `sign(0) = 0`).
//!
//! # Vectorisation
//!
//! [`Lanes<N>`] is a plain array of `N` lanes whose operations are loops over the lanes; inlined
//! into a function compiled with `#[target_feature(enable = "avx512f")]` (or `"avx2"`), LLVM turns
//! each into one vector instruction. Run-time CPU dispatch (the caller's business, see
//! `adaptarm-sim`'s lane engine) picks the width, so a portable build uses AVX-512 where the CPU
//! has it.
//!
//! # References
//!
//! IEEE 754-2019, section 5.4 (correctly rounded arithmetic); Hairer, Norsett & Wanner 1993 on
//! running many independent integrations together; MuJoCo's `rollout` for batches of one model.

use std::fmt::Debug;
use std::ops::{Add, AddAssign, Div, DivAssign, Mul, MulAssign, Neg, Sub, SubAssign};

use nalgebra::Scalar;

/// The number type of the scalar-generic algorithms: `f64`, or [`Lanes`] of `f64` (one
/// independent computation per lane). See the module documentation for what is bit-identical.
pub trait Real:
    Scalar
    + Copy
    + Send
    + Sync
    + Default
    + num_traits::Zero
    + num_traits::One
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + AddAssign
    + SubAssign
    + MulAssign
    + DivAssign
{
    /// A per-lane truth value (`bool` for `f64`).
    type Mask: Copy + Debug + Send + Sync;

    /// Number of lanes (1 for `f64`).
    const LANES: usize;

    /// Every lane `x`.
    fn splat(x: f64) -> Self;

    /// Lane `i`.
    fn lane(self, i: usize) -> f64;

    /// Sets lane `i` to `x`.
    fn set_lane(&mut self, i: usize, x: f64);

    /// `(sin x, cos x)` lane by lane, from the scalar libm (`f64::sin`, `f64::cos`).
    fn sin_cos(self) -> (Self, Self);

    /// `tanh x` lane by lane, from the scalar libm.
    fn tanh(self) -> Self;

    /// `sqrt x` (correctly rounded).
    fn sqrt(self) -> Self;

    /// `|x|`.
    fn abs(self) -> Self;

    /// `self < o`, lane by lane (false with a NaN).
    fn lt(self, o: Self) -> Self::Mask;

    /// `self > o`, lane by lane (false with a NaN).
    fn gt(self, o: Self) -> Self::Mask;

    /// `self == o`, lane by lane.
    fn eq_mask(self, o: Self) -> Self::Mask;

    /// Whether each lane is finite.
    fn is_finite(self) -> Self::Mask;

    /// `a` where `m` holds, else `b`, lane by lane.
    fn select(m: Self::Mask, a: Self, b: Self) -> Self;

    /// Lane by lane `m & n`.
    fn mask_and(m: Self::Mask, n: Self::Mask) -> Self::Mask;

    /// Lane by lane `m | n`.
    fn mask_or(m: Self::Mask, n: Self::Mask) -> Self::Mask;

    /// Lane by lane `!m`.
    fn mask_not(m: Self::Mask) -> Self::Mask;

    /// Whether lane `i` of `m` holds.
    fn mask_lane(m: Self::Mask, i: usize) -> bool;

    /// A mask true in every lane where `f(i)` is.
    fn mask_from_fn(f: impl FnMut(usize) -> bool) -> Self::Mask;

    /// Whether any lane of `m` holds.
    #[inline(always)]
    fn any(m: Self::Mask) -> bool {
        (0..Self::LANES).any(|i| Self::mask_lane(m, i))
    }

    /// `f64::clamp(self, lo, hi)` lane by lane (`lo <= hi`; NaN stays NaN).
    #[inline(always)]
    fn clamp(self, lo: Self, hi: Self) -> Self {
        // f64::clamp: if x < min { x = min } if x > max { x = max }
        let x = Self::select(self.lt(lo), lo, self);
        Self::select(x.gt(hi), hi, x)
    }

    /// `f64::max(self, o)` lane by lane (the other operand where one is NaN).
    #[inline(always)]
    fn max(self, o: Self) -> Self {
        // std's max: NaN loses; equal values keep `self` (the sign of zeros as libm's fmax may
        // not: the lane code never takes the max of signed zeros)
        let pick_o = Self::mask_or(o.gt(self), Self::mask_not(self.eq_mask(self)));
        Self::select(pick_o, o, self)
    }

    /// The sign `1, -1` or `0` (for `0` and NaN), as friction laws use it.
    #[inline(always)]
    fn sign(self) -> Self {
        let zero = Self::zero();
        let pos = Self::select(self.gt(zero), Self::one(), zero);
        Self::select(self.lt(zero), -Self::one(), pos)
    }
}

impl Real for f64 {
    type Mask = bool;
    const LANES: usize = 1;

    #[inline(always)]
    fn splat(x: f64) -> Self {
        x
    }
    #[inline(always)]
    fn lane(self, _i: usize) -> f64 {
        self
    }
    #[inline(always)]
    fn set_lane(&mut self, _i: usize, x: f64) {
        *self = x;
    }
    #[inline(always)]
    fn sin_cos(self) -> (Self, Self) {
        f64::sin_cos(self)
    }
    #[inline(always)]
    fn tanh(self) -> Self {
        f64::tanh(self)
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        f64::sqrt(self)
    }
    #[inline(always)]
    fn abs(self) -> Self {
        f64::abs(self)
    }
    #[inline(always)]
    fn lt(self, o: Self) -> bool {
        self < o
    }
    #[inline(always)]
    fn gt(self, o: Self) -> bool {
        self > o
    }
    #[inline(always)]
    fn eq_mask(self, o: Self) -> bool {
        self == o
    }
    #[inline(always)]
    fn is_finite(self) -> bool {
        f64::is_finite(self)
    }
    #[inline(always)]
    fn select(m: bool, a: Self, b: Self) -> Self {
        if m {
            a
        } else {
            b
        }
    }
    #[inline(always)]
    fn mask_and(m: bool, n: bool) -> bool {
        m & n
    }
    #[inline(always)]
    fn mask_or(m: bool, n: bool) -> bool {
        m | n
    }
    #[inline(always)]
    fn mask_not(m: bool) -> bool {
        !m
    }
    #[inline(always)]
    fn mask_lane(m: bool, _i: usize) -> bool {
        m
    }
    #[inline(always)]
    fn mask_from_fn(mut f: impl FnMut(usize) -> bool) -> bool {
        f(0)
    }
    #[inline(always)]
    fn clamp(self, lo: Self, hi: Self) -> Self {
        f64::clamp(self, lo, hi)
    }
    #[inline(always)]
    fn max(self, o: Self) -> Self {
        f64::max(self, o)
    }
    #[inline(always)]
    fn sign(self) -> Self {
        if self > 0.0 {
            1.0
        } else if self < 0.0 {
            -1.0
        } else {
            0.0
        }
    }
}

/// `N` independent `f64` computations in lock-step, one per lane (see the module documentation).
/// Aligned to 64 bytes, so `Lanes<8>` is one AVX-512 register and `Lanes<4>` one AVX register.
#[derive(Clone, Copy, PartialEq)]
#[repr(C, align(64))]
pub struct Lanes<const N: usize>(pub [f64; N]);

/// A per-lane truth value of [`Lanes`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct LaneMask<const N: usize>(pub [bool; N]);

impl<const N: usize> Debug for Lanes<N> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_list().entries(self.0.iter()).finish()
    }
}

impl<const N: usize> Default for Lanes<N> {
    #[inline(always)]
    fn default() -> Self {
        Lanes([0.0; N])
    }
}

impl<const N: usize> Lanes<N> {
    /// Lanes from a function of the lane index.
    #[inline(always)]
    pub fn from_fn(f: impl FnMut(usize) -> f64) -> Self {
        Lanes(std::array::from_fn(f))
    }

    #[inline(always)]
    fn map(self, f: impl Fn(f64) -> f64) -> Self {
        let mut out = [0.0; N];
        for i in 0..N {
            out[i] = f(self.0[i]);
        }
        Lanes(out)
    }

    #[inline(always)]
    fn zip(self, o: Self, f: impl Fn(f64, f64) -> f64) -> Self {
        let mut out = [0.0; N];
        for i in 0..N {
            out[i] = f(self.0[i], o.0[i]);
        }
        Lanes(out)
    }

    #[inline(always)]
    fn cmp(self, o: Self, f: impl Fn(f64, f64) -> bool) -> LaneMask<N> {
        let mut out = [false; N];
        for i in 0..N {
            out[i] = f(self.0[i], o.0[i]);
        }
        LaneMask(out)
    }
}

macro_rules! lane_op {
    ($trait:ident, $method:ident, $assign_trait:ident, $assign_method:ident, $op:tt) => {
        impl<const N: usize> $trait for Lanes<N> {
            type Output = Self;
            #[inline(always)]
            fn $method(self, o: Self) -> Self {
                self.zip(o, |a, b| a $op b)
            }
        }
        impl<const N: usize> $assign_trait for Lanes<N> {
            #[inline(always)]
            fn $assign_method(&mut self, o: Self) {
                for i in 0..N {
                    self.0[i] = self.0[i] $op o.0[i];
                }
            }
        }
    };
}

lane_op!(Add, add, AddAssign, add_assign, +);
lane_op!(Sub, sub, SubAssign, sub_assign, -);
lane_op!(Mul, mul, MulAssign, mul_assign, *);
lane_op!(Div, div, DivAssign, div_assign, /);

impl<const N: usize> Neg for Lanes<N> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        self.map(|a| -a)
    }
}

impl<const N: usize> num_traits::Zero for Lanes<N> {
    #[inline(always)]
    fn zero() -> Self {
        Lanes([0.0; N])
    }
    /// Whether every lane is zero (nalgebra asks this of constant factors only).
    #[inline(always)]
    fn is_zero(&self) -> bool {
        self.0.iter().all(|x| *x == 0.0)
    }
}

impl<const N: usize> num_traits::One for Lanes<N> {
    #[inline(always)]
    fn one() -> Self {
        Lanes([1.0; N])
    }
}

impl<const N: usize> Real for Lanes<N> {
    type Mask = LaneMask<N>;
    const LANES: usize = N;

    #[inline(always)]
    fn splat(x: f64) -> Self {
        Lanes([x; N])
    }
    #[inline(always)]
    fn lane(self, i: usize) -> f64 {
        self.0[i]
    }
    #[inline(always)]
    fn set_lane(&mut self, i: usize, x: f64) {
        self.0[i] = x;
    }
    #[inline(always)]
    fn sin_cos(self) -> (Self, Self) {
        let (mut s, mut c) = ([0.0; N], [0.0; N]);
        for i in 0..N {
            (s[i], c[i]) = self.0[i].sin_cos();
        }
        (Lanes(s), Lanes(c))
    }
    #[inline(always)]
    fn tanh(self) -> Self {
        self.map(f64::tanh)
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        self.map(f64::sqrt)
    }
    #[inline(always)]
    fn abs(self) -> Self {
        self.map(f64::abs)
    }
    #[inline(always)]
    fn lt(self, o: Self) -> LaneMask<N> {
        self.cmp(o, |a, b| a < b)
    }
    #[inline(always)]
    fn gt(self, o: Self) -> LaneMask<N> {
        self.cmp(o, |a, b| a > b)
    }
    #[inline(always)]
    fn eq_mask(self, o: Self) -> LaneMask<N> {
        self.cmp(o, |a, b| a == b)
    }
    #[inline(always)]
    fn is_finite(self) -> LaneMask<N> {
        let mut out = [false; N];
        for i in 0..N {
            out[i] = self.0[i].is_finite();
        }
        LaneMask(out)
    }
    #[inline(always)]
    fn select(m: LaneMask<N>, a: Self, b: Self) -> Self {
        let mut out = [0.0; N];
        for i in 0..N {
            out[i] = if m.0[i] { a.0[i] } else { b.0[i] };
        }
        Lanes(out)
    }
    #[inline(always)]
    fn mask_and(m: LaneMask<N>, n: LaneMask<N>) -> LaneMask<N> {
        LaneMask(std::array::from_fn(|i| m.0[i] & n.0[i]))
    }
    #[inline(always)]
    fn mask_or(m: LaneMask<N>, n: LaneMask<N>) -> LaneMask<N> {
        LaneMask(std::array::from_fn(|i| m.0[i] | n.0[i]))
    }
    #[inline(always)]
    fn mask_not(m: LaneMask<N>) -> LaneMask<N> {
        LaneMask(std::array::from_fn(|i| !m.0[i]))
    }
    #[inline(always)]
    fn mask_lane(m: LaneMask<N>, i: usize) -> bool {
        m.0[i]
    }
    #[inline(always)]
    fn mask_from_fn(f: impl FnMut(usize) -> bool) -> LaneMask<N> {
        LaneMask(std::array::from_fn(f))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every operation of a lane gives the bits of the same `f64` operation, including the
    /// selects that stand for the scalar code's branches.
    #[test]
    fn lanes_compute_the_scalar_bits() {
        let xs = [0.3, -1.7, 0.0, -0.0, 1e300, f64::NAN, 7.25, -2.5];
        let ys = [2.1, 0.4, -0.0, 3.0, 1e-300, 1.0, f64::INFINITY, -2.5];
        let (a, b) = (Lanes(xs), Lanes(ys));
        let same = |l: Lanes<8>, f: &dyn Fn(f64, f64) -> f64| {
            for i in 0..8 {
                let want = f(xs[i], ys[i]);
                assert!(l.0[i].to_bits() == want.to_bits() || (l.0[i].is_nan() && want.is_nan()), "lane {i}: {} vs {want}", l.0[i]);
            }
        };
        same(a + b, &|x, y| x + y);
        same(a - b, &|x, y| x - y);
        same(a * b, &|x, y| x * y);
        same(a / b, &|x, y| x / y);
        same(-a, &|x, _| -x);
        same(Real::sqrt(a), &|x, _| x.sqrt());
        same(Real::sin_cos(a).0, &|x, _| x.sin());
        same(Real::sin_cos(a).1, &|x, _| x.cos());
        same(Real::tanh(a), &|x, _| x.tanh());
        same(Real::clamp(a, Lanes::splat(-1.0), Lanes::splat(1.0)), &|x, _| x.clamp(-1.0, 1.0));
        same(Real::max(a, b), &|x, y| x.max(y));
        same(Real::sign(a), &|x, _| <f64 as Real>::sign(x));
        same(Real::abs(a), &|x, _| x.abs());
    }
}
