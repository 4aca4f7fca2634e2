//! Scalar-generic numerics: the number type the hot algorithms are written over, so that one
//! implementation runs one simulation (`f64`) or several at once in SIMD lanes ([`Lanes`]).
//!
//! A batch of runs of one structure (the same blocks, different numbers) is stepped in lock-step,
//! one run per lane: every arithmetic operation acts on all lanes at once. Code written over
//! [`Real`] is the same for `f64` and for lanes, instantiated for each. Today that is the KCO89
//! loop of `adaptarm-sim`'s lane engine (the closed-form arm, the KCO89 signals and regressor, the
//! gradient law and RK4, in its own fused arithmetic) and the ABA and Slotine-Li regressor of
//! the Panda lanes (aba_real.rs, regressor_real.rs); the public `f64` APIs of this crate are
//! unchanged and not written over [`Real`].
//!
//! # Bit-identity
//!
//! Addition, subtraction, multiplication, division and square root are correctly rounded in IEEE
//! 754, lane by lane as in scalar code, so a lane computes exactly what the `f64` instance computes
//! from the same inputs, provided the operations are the same and in the same order (the generic
//! code fixes both) and none is contracted into a fused multiply-add (Rust never contracts). A
//! fused multiply-add written as one (the KCO89 lane kernel's, `adaptarm-sim`'s lanes.rs) is
//! correctly rounded too, so it also gives the same bits for `f64` and in lanes. The exception is
//! [`Real::mul_add`]: on `f64` it rounds the product and then the sum (the bits of this crate's
//! `f64` algorithms), in [`Lanes`] it is fused (one rounding), so code that uses it (the spatial
//! algebra of spatial_real.rs, hence the ABA and the regressor over [`Real`]) gives in a lane
//! what the `f64` instance gives to within a rounding per multiply-add, not its bits.
//! Functions the hardware does not provide correctly rounded are either
//! taken lane by lane from the scalar libm (`tanh`), so they give the libm's bits, or computed by
//! this module in the basic operations above with the same code for `f64` and for lanes
//! (`sin_cos`), so that a lane gives the bits of the `f64` instance.
//! Comparisons give per-lane masks and branches become per-lane selects with the semantics of the
//! scalar code (`f64::clamp`, `f64::max` with NaN, the sign with `sign(0) = 0`).
//!
//! # `sin` and `cos` are not the libm's
//!
//! [`Real::sin_cos`] (for `f64` and for [`Lanes`]) is [`sin_cos`]: a Cody-Waite reduction by a
//! four-part `pi/2` carried as a double-double and fdlibm's kernel polynomials, in additions,
//! subtractions and multiplications only (no branch, select or integer operation), so that
//! LLVM emits it as vector instructions inside the `#[target_feature]` lane kernels (the libm's
//! `sincos` is a call per lane, a third of a lane batch's time before). It is within **1 ulp of
//! glibc's `sin`/`cos`** for `|x| <= SIN_COS_VECTOR_LIMIT` (`1.6e6`; tested over 2.8 million
//! random arguments, uniform over several ranges and log-uniform from `2^-40`, and the doubles
//! nearest to multiples of `pi/4` up to the limit, where the reduction cancels and the quadrant
//! changes), the libm's own bits beyond it and for non-finite arguments (those lanes take the
//! scalar libm after the vector path), and the libm's bits for `0`, `-0`, subnormals and other
//! `|x| < 2^-27`. So a code written over [`Real`] without `mul_add` gives the same bits on `f64`
//! and in lanes, and
//! differs from the same code with the libm's `sin`/`cos` by what one ulp of an angle's sine
//! grows to (the KCO89 loop: below 1e-12 relative in every logged array, see `adaptarm-sim`'s
//! lane tests). `tanh` is still the libm's, lane by lane.
//!
//! # Vectorisation
//!
//! [`Lanes<N>`] is a plain array of `N` lanes whose operations are loops over the lanes; inlined
//! into a function compiled with `#[target_feature(enable = "avx512f")]` (or `"avx2,fma"`), LLVM
//! turns each into one vector instruction (`mul_add` into one FMA; compiled without FMA it is a
//! call of the software `fma` per lane, correct and slow, so the code that uses it in lanes must
//! not sit in a closure LLVM may leave out of line, outside the kernel's features). Run-time CPU dispatch (the caller's business, see
//! `adaptarm-sim`'s lane engine) picks the width, so a portable build uses AVX-512 where the CPU
//! has it.
//!
//! # References
//!
//! IEEE 754-2019, section 5.4 (correctly rounded arithmetic); Cody & Waite 1980, *Software
//! Manual for the Elementary Functions* (the reduction); Sun's fdlibm `k_sin.c`, `k_cos.c` and
//! `e_rem_pio2.c` (the polynomials and the parts of `pi/2`); Knuth, TAOCP vol. 2, 4.2.2 (TwoSum);
//! Hairer, Norsett & Wanner 1993 on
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

    /// `(sin x, cos x)` lane by lane by [`sin_cos`] (within 1 ulp of the libm's; the same bits
    /// for `f64` and in every lane: see the module documentation).
    fn sin_cos(self) -> (Self, Self);

    /// `tanh x` lane by lane, from the scalar libm.
    fn tanh(self) -> Self;

    /// `sqrt x` (correctly rounded).
    fn sqrt(self) -> Self;

    /// `|x|`.
    fn abs(self) -> Self;

    /// `self * a + b`: for `f64` the product rounded, then the sum (the bits of the algorithms
    /// on `f64`: aba.rs, regressor.rs; unlike the inherent `f64::mul_add`, which is fused); in
    /// [`Lanes`] fused, rounded once (one instruction inside a kernel compiled with FMA, a
    /// software `fma` per lane outside one), so a lane is within a rounding of the `f64` instance
    /// per operation, not its bits.
    fn mul_add(self, a: Self, b: Self) -> Self;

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

/// Largest `|x|` the vector path of [`sin_cos`] reduces itself (below `2^20 pi/2`, so the
/// multiple `k` of `pi/2` has at most 20 bits and every `k * PIO2_i` is exact); larger and
/// non-finite arguments take the scalar libm.
pub const SIN_COS_VECTOR_LIMIT: f64 = 1.6e6;

// pi/2 = PIO2_1 + PIO2_2 + PIO2_3 + PIO2_3T to about 150 bits: the first three have 33 significant
// bits each (so k * PIO2_i is exact for |k| < 2^20). The values of fdlibm's `__ieee754_rem_pio2`.
// Public for the fused-multiply-add variant of the lane kernels (`adaptarm-sim`'s
// lanes/sin_cos_fused.rs), which reduces with the same parts and evaluates the same polynomials.
/// `2/pi`.
pub const INV_PIO2: f64 = std::f64::consts::FRAC_2_PI;
/// The first 33 bits of `pi/2`.
pub const PIO2_1: f64 = 1.57079632673412561417e+00;
/// The next 33 bits of `pi/2`.
pub const PIO2_2: f64 = 6.07710050630396597660e-11;
/// The next 33 bits of `pi/2`.
pub const PIO2_3: f64 = 2.02226624871116645580e-21;
/// `pi/2 - PIO2_1 - PIO2_2 - PIO2_3`, rounded.
pub const PIO2_3T: f64 = 8.47842766036889956997e-32;
/// `1.5 * 2^52`: `(y + TO_INT) - TO_INT` rounds `y` to the nearest integer (ties to even) for
/// `|y| < 2^51`, and the low bits of `y + TO_INT` are that integer in two's complement.
pub const TO_INT: f64 = 6755399441055744.0;
// fdlibm's minimax polynomials of `__kernel_sin` and `__kernel_cos` on [-pi/4, pi/4]
/// fdlibm's `__kernel_sin` coefficient `S1`.
pub const S1: f64 = -1.66666666666666324348e-01;
/// fdlibm's `__kernel_sin` coefficient `S2`.
pub const S2: f64 = 8.33333333332248946124e-03;
/// fdlibm's `__kernel_sin` coefficient `S3`.
pub const S3: f64 = -1.98412698298579493134e-04;
/// fdlibm's `__kernel_sin` coefficient `S4`.
pub const S4: f64 = 2.75573137070700676789e-06;
/// fdlibm's `__kernel_sin` coefficient `S5`.
pub const S5: f64 = -2.50507602534068634195e-08;
/// fdlibm's `__kernel_sin` coefficient `S6`.
pub const S6: f64 = 1.58969099521155010221e-10;
/// fdlibm's `__kernel_cos` coefficient `C1`.
pub const C1: f64 = 4.16666666666666019037e-02;
/// fdlibm's `__kernel_cos` coefficient `C2`.
pub const C2: f64 = -1.38888888888741095749e-03;
/// fdlibm's `__kernel_cos` coefficient `C3`.
pub const C3: f64 = 2.48015872894767294178e-05;
/// fdlibm's `__kernel_cos` coefficient `C4`.
pub const C4: f64 = -2.75573143513906633035e-07;
/// fdlibm's `__kernel_cos` coefficient `C5`.
pub const C5: f64 = 2.08757232129817482790e-09;
/// fdlibm's `__kernel_cos` coefficient `C6`.
pub const C6: f64 = -1.13596475577881948265e-11;

/// `a - b = s + e` exactly, `s` the rounded difference (Knuth's TwoSum, no branch).
#[inline(always)]
pub fn two_diff<R: Real>(a: R, b: R) -> (R, R) {
    let s = a - b;
    let bv = s - a;
    (s, (a - (s - bv)) - (b + bv))
}

/// `(sin x, cos x)` for `|x| <= SIN_COS_VECTOR_LIMIT` in additions, subtractions and
/// multiplications only (no branch, select, bit or integer operation, which keep LLVM from
/// vectorising a function over lanes), so that each operation is one vector instruction in the
/// lane kernels; other `x` give garbage or NaN (the caller takes libm for them).
///
/// # Math
///
/// `x = k pi/2 + r`, `k = round(x 2/pi)` (by adding and subtracting `1.5 * 2^52`), `r` as a
/// double-double `y0 + y1` from the four-part `pi/2` (Cody & Waite; exact products, the rounding
/// error of each subtraction carried by TwoSum), `sin` and `cos` of `r in [-pi/4, pi/4]` by
/// fdlibm's kernels with the tail `y1`, and the quadrant `k = 2h + p (mod 4)` (`p, h in {0, 1}`
/// from exact floors of `k/2`, `k/4`): with `a = (1 - p)(1 - 2h)`, `b = p (2h - 1)`,
/// `sin x = a sin r - b cos r`, `cos x = a cos r + b sin r`, the term with a zero factor an
/// exact zero (so the other term's bits come through, `sin(-0) = -0` too). The same operations
/// in the same order for `f64` and for [`Lanes`], none a fused multiply-add, so every lane
/// gives the bits of the scalar call.
#[inline(always)]
fn sin_cos_reduced<R: Real>(x: R) -> (R, R) {
    let c = R::splat;
    let round = |y: R| (y + c(TO_INT)) - c(TO_INT);
    let k = round(x * c(INV_PIO2));
    // r = x - k pi/2 as y0 + y1: x - k PIO2_1 is exact (Sterbenz), the next two parts are
    // subtracted with their rounding errors kept, the last part joins the tail; `r2 - (0 - tail)`
    // is `r2 + tail` but keeps `-0` for `x = -0`
    let t = x - k * c(PIO2_1);
    let (r1, e1) = two_diff(t, k * c(PIO2_2));
    let (r2, e2) = two_diff(r1, k * c(PIO2_3));
    let tail = (e1 + e2) - k * c(PIO2_3T);
    let y0 = r2 - (c(0.0) - tail);
    let y1 = tail - (y0 - r2);
    // the kernels (fdlibm's __kernel_sin with the tail, __kernel_cos); for |x| < 2^-27 they
    // round to x and 1
    let z = y0 * y0;
    let v = z * y0;
    let rs = c(S2) + z * (c(S3) + z * (c(S4) + z * (c(S5) + z * c(S6))));
    let sin_r = y0 - ((z * (c(0.5) * y1 - v * rs) - y1) - v * c(S1));
    let zz = z * z;
    let rc = z * (c(C1) + z * (c(C2) + z * c(C3))) + zz * zz * (c(C4) + z * (c(C5) + z * c(C6)));
    let hz = c(0.5) * z;
    let one_minus = c(1.0) - hz;
    let cos_r = one_minus + (((c(1.0) - one_minus) - hz) + (z * rc - y0 * y1));
    // the quadrant: k mod 4 = 2h + p, from floor(k/2) = round(k/2 - 1/4) and
    // floor(k/4) = round(k/4 - 3/8) (exact for these integers)
    let half = round(k * c(0.5) - c(0.25));
    let quarter = round(k * c(0.25) - c(0.375));
    let p = k - c(2.0) * half;
    let h = half - c(2.0) * quarter;
    let a = (c(1.0) - p) * (c(1.0) - c(2.0) * h);
    // p (2h - 1) as 2hp - p: +0, not -0, for p = h = 0 (so sin(-0) = -0 - 0 = -0)
    let b = (c(2.0) * h) * p - p;
    (a * sin_r - b * cos_r, a * cos_r + b * sin_r)
}

/// `(sin x, cos x)` as [`Real::sin_cos`] computes it for `f64` and in every lane of [`Lanes`]:
/// the branch-free reduction and polynomials for `|x| <= SIN_COS_VECTOR_LIMIT`, the scalar
/// libm (`f64::sin_cos`) beyond it and for non-finite `x`. Within 1 ulp of the libm (measured
/// by the tests over 2.8 million random arguments of several ranges and 4 million doubles
/// nearest to multiples of `pi/4`; see the module documentation).
///
/// # Math
///
/// `x = k pi/2 + r`, `|r| <= pi/4`; `sin x`, `cos x` from `sin r`, `cos r` by the quadrant
/// `k mod 4`.
///
/// # References
///
/// Cody & Waite 1980; fdlibm's `k_sin.c`, `k_cos.c`, `e_rem_pio2.c`.
#[inline(always)]
pub fn sin_cos(x: f64) -> (f64, f64) {
    if x.abs() <= SIN_COS_VECTOR_LIMIT {
        sin_cos_reduced(x)
    } else {
        f64::sin_cos(x)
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
        sin_cos(self)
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
    fn mul_add(self, a: Self, b: Self) -> Self {
        self * a + b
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
/// Aligned to its own size ([`LaneWidth`]), so `Lanes<8>` is one AVX-512 register and `Lanes<4>`
/// one AVX register, and an array of `Lanes<4>` has no padding between its elements (it had,
/// when every width was aligned to 64 bytes: half of each cache line of a `Lanes<4>` array was
/// padding, and the Panda batch ran 10-15 % slower for it).
#[derive(Clone, Copy, PartialEq)]
#[repr(C)]
pub struct Lanes<const N: usize>(pub [f64; N], [<Width<N> as LaneWidth>::Align; 0])
where
    Width<N>: LaneWidth;

/// The lane count `N` as a type, for [`LaneWidth`].
pub struct Width<const N: usize>;

/// The lane counts [`Lanes`] comes in (1, 2, 4 and 8), each with the alignment of its size.
pub trait LaneWidth {
    /// A zero-sized field's type whose alignment is `8 N` bytes.
    type Align: Copy + PartialEq + Send + Sync + 'static;
}

macro_rules! lane_width {
    ($($n:literal => $name:ident, $align:literal;)*) => {
        $(
            #[doc = concat!("Alignment ", stringify!($align), " bytes (", stringify!($n), " lanes).")]
            #[derive(Clone, Copy, PartialEq)]
            #[repr(align($align))]
            pub struct $name;
            impl LaneWidth for Width<$n> {
                type Align = $name;
            }
        )*
    };
}

lane_width! {
    1 => Align8, 8;
    2 => Align16, 16;
    4 => Align32, 32;
    8 => Align64, 64;
}

/// A per-lane truth value of [`Lanes`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct LaneMask<const N: usize>(pub [bool; N]);

impl<const N: usize> Debug for Lanes<N>
where
    Width<N>: LaneWidth,
{
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_list().entries(self.0.iter()).finish()
    }
}

impl<const N: usize> Default for Lanes<N>
where
    Width<N>: LaneWidth,
{
    #[inline(always)]
    fn default() -> Self {
        Lanes::new([0.0; N])
    }
}

impl<const N: usize> Lanes<N>
where
    Width<N>: LaneWidth,
{
    /// Lanes from their values.
    #[inline(always)]
    pub const fn new(values: [f64; N]) -> Self {
        Lanes(values, [])
    }

    /// Lanes from a function of the lane index.
    #[inline(always)]
    pub fn from_fn(f: impl FnMut(usize) -> f64) -> Self {
        Lanes::new(std::array::from_fn(f))
    }

    #[inline(always)]
    fn map(self, f: impl Fn(f64) -> f64) -> Self {
        let mut out = [0.0; N];
        for i in 0..N {
            out[i] = f(self.0[i]);
        }
        Lanes::new(out)
    }

    #[inline(always)]
    fn zip(self, o: Self, f: impl Fn(f64, f64) -> f64) -> Self {
        let mut out = [0.0; N];
        for i in 0..N {
            out[i] = f(self.0[i], o.0[i]);
        }
        Lanes::new(out)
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
        impl<const N: usize> $trait for Lanes<N>
        where
            Width<N>: LaneWidth,
        {
            type Output = Self;
            #[inline(always)]
            fn $method(self, o: Self) -> Self {
                self.zip(o, |a, b| a $op b)
            }
        }
        impl<const N: usize> $assign_trait for Lanes<N>
        where
            Width<N>: LaneWidth,
        {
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

impl<const N: usize> Neg for Lanes<N>
where
    Width<N>: LaneWidth,
{
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        self.map(|a| -a)
    }
}

impl<const N: usize> num_traits::Zero for Lanes<N>
where
    Width<N>: LaneWidth,
{
    #[inline(always)]
    fn zero() -> Self {
        Lanes::new([0.0; N])
    }
    /// Whether every lane is zero (nalgebra asks this of constant factors only).
    #[inline(always)]
    fn is_zero(&self) -> bool {
        self.0.iter().all(|x| *x == 0.0)
    }
}

impl<const N: usize> num_traits::One for Lanes<N>
where
    Width<N>: LaneWidth,
{
    #[inline(always)]
    fn one() -> Self {
        Lanes::new([1.0; N])
    }
}

impl<const N: usize> Real for Lanes<N>
where
    Width<N>: LaneWidth,
{
    type Mask = LaneMask<N>;
    const LANES: usize = N;

    #[inline(always)]
    fn splat(x: f64) -> Self {
        Lanes::new([x; N])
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
        // every lane through the branch-free reduction and kernels (one vector loop), then the
        // libm for the lanes outside its range (none in a run that stays finite)
        let (s, c) = sin_cos_reduced(self);
        let (mut s, mut c) = (s.0, c.0);
        let mut far = false;
        for i in 0..N {
            far |= !(self.0[i].abs() <= SIN_COS_VECTOR_LIMIT);
        }
        if far {
            for i in 0..N {
                if !(self.0[i].abs() <= SIN_COS_VECTOR_LIMIT) {
                    (s[i], c[i]) = f64::sin_cos(self.0[i]);
                }
            }
        }
        (Lanes::new(s), Lanes::new(c))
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
    fn mul_add(self, a: Self, b: Self) -> Self {
        let mut out = [0.0; N];
        for i in 0..N {
            out[i] = self.0[i].mul_add(a.0[i], b.0[i]);
        }
        Lanes::new(out)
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
        Lanes::new(out)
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
    use crate::base_parameters::SplitMix64;

    /// Each width is aligned to its own size and padded to nothing, so an array of `Lanes<4>` is
    /// a packed array of AVX registers and one of `Lanes<8>` of AVX-512 registers.
    #[test]
    fn lanes_are_aligned_to_their_size() {
        use std::mem::{align_of, size_of};
        assert_eq!((size_of::<Lanes<1>>(), align_of::<Lanes<1>>()), (8, 8));
        assert_eq!((size_of::<Lanes<2>>(), align_of::<Lanes<2>>()), (16, 16));
        assert_eq!((size_of::<Lanes<4>>(), align_of::<Lanes<4>>()), (32, 32));
        assert_eq!((size_of::<Lanes<8>>(), align_of::<Lanes<8>>()), (64, 64));
        assert_eq!(size_of::<[Lanes<4>; 3]>(), 96);
        let v = vec![Lanes::<8>::splat(1.0); 5];
        assert!(v.iter().all(|x| (x as *const Lanes<8>) as usize % 64 == 0));
        assert_eq!(Lanes::new([1.0, 2.0, 3.0, 4.0]).0, [1.0, 2.0, 3.0, 4.0]);
    }

    /// Every operation of a lane gives the bits of the same `f64` operation, including the
    /// selects that stand for the scalar code's branches.
    #[test]
    fn lanes_compute_the_scalar_bits() {
        let xs = [0.3, -1.7, 0.0, -0.0, 1e300, f64::NAN, 7.25, -2.5];
        let ys = [2.1, 0.4, -0.0, 3.0, 1e-300, 1.0, f64::INFINITY, -2.5];
        let (a, b) = (Lanes::new(xs), Lanes::new(ys));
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
        same(Real::sin_cos(a).0, &|x, _| sin_cos(x).0);
        same(Real::sin_cos(a).1, &|x, _| sin_cos(x).1);
        same(Real::tanh(a), &|x, _| x.tanh());
        same(Real::clamp(a, Lanes::splat(-1.0), Lanes::splat(1.0)), &|x, _| x.clamp(-1.0, 1.0));
        same(Real::max(a, b), &|x, y| x.max(y));
        same(Real::sign(a), &|x, _| <f64 as Real>::sign(x));
        same(Real::abs(a), &|x, _| x.abs());
    }

    /// The vectorisable `sin_cos` is within 1 ulp of the libm's: uniform arguments over the
    /// ranges a run sees and beyond, log-uniform magnitudes from `2^-40` to the vector path's
    /// limit, the doubles nearest to multiples of `pi/2` and `pi/4` (where the reduction cancels
    /// and the quadrant changes), and special values; beyond the limit it is the libm's (the
    /// check is adaptarm-testkit's, shared with the KCO89 kernel's fused variant).
    #[test]
    fn sin_cos_is_within_one_ulp_of_libm() {
        let mut rng = SplitMix64::new(0x5EED);
        adaptarm_testkit::sin_cos::assert_sin_cos_within_one_ulp(sin_cos, SIN_COS_VECTOR_LIMIT, || rng.uniform(-1.0, 1.0));
    }

    /// Every lane of `Lanes::sin_cos` is the scalar [`sin_cos`]'s bits, also when some lanes are
    /// beyond the vector path's limit or not finite.
    #[test]
    fn lane_sin_cos_is_the_scalar_bits() {
        let mut rng = SplitMix64::new(7);
        for round in 0..2000 {
            let xs: [f64; 8] = std::array::from_fn(|i| match (round + i) % 11 {
                0 => 1e7 * rng.uniform(-1.0, 1.0),
                1 if round % 5 == 0 => f64::NAN,
                2 if round % 7 == 0 => f64::INFINITY,
                _ => 4.0 * rng.uniform(-1.0, 1.0),
            });
            let (s, c) = Real::sin_cos(Lanes::new(xs));
            let (s4, c4) = Real::sin_cos(Lanes::new([xs[0], xs[1], xs[2], xs[3]]));
            for i in 0..8 {
                let (ws, wc) = sin_cos(xs[i]);
                assert!(s.0[i].to_bits() == ws.to_bits() || (ws.is_nan() && s.0[i].is_nan()), "{}", xs[i]);
                assert!(c.0[i].to_bits() == wc.to_bits() || (wc.is_nan() && c.0[i].is_nan()), "{}", xs[i]);
                if i < 4 {
                    assert!(s4.0[i].to_bits() == ws.to_bits() || ws.is_nan());
                    assert!(c4.0[i].to_bits() == wc.to_bits() || wc.is_nan());
                }
            }
        }
    }
}
