//! `(sin x, cos x)` for the KCO89 lane kernel in fused multiply-adds: the reduction and the
//! kernel polynomials of [`adaptarm_dynamics::real::sin_cos`] with every product-and-sum one
//! [`Fused::fma`], the polynomials by Estrin's scheme, and the quadrant from the bits of the
//! rounded multiple of `pi/2` instead of arithmetic on it: about 67 vector operations where the
//! generic one takes 96, and a dependency chain of about 24 instead of 30, fewer of them
//! multiplications (four of these in every RK4 step of the KCO89 kernel were more than half its
//! operations before). Within 1 ulp of the libm's `sin` and
//! `cos` (the tests below, over the same arguments as the generic one's tests), and the same
//! bits for `f64` and in every lane: every operation is correctly rounded (the fused ones
//! included) or exact (the bit operations), in the same order for every width.
//!
//! # Math
//!
//! ```text
//! y = fma(x, 2/pi, 1.5 2^52),  k = y - 1.5 2^52 = round(x 2/pi),  k mod 4 = low two bits of y
//! x - k pi/2 = y0 + y1   (Cody & Waite: the four parts of pi/2, the products exact for |k| < 2^20,
//!                         the rounding errors of the two inexact subtractions kept by TwoSum)
//! z = y0^2,  sin r = y0 - ((z (y1/2 - y0 z P_s(z)) - y1) - y0 z S1)       (fdlibm's __kernel_sin)
//!            cos r = (1 - z/2) + (((1 - (1 - z/2)) - z/2) + (z^2 P_c(z) - y0 y1))  (__kernel_cos)
//! k mod 4 = 1: (sin, cos) = (cos r, -sin r),  2: (-sin r, -cos r),  3: (-cos r, sin r)
//! ```
//!
//! with `P_s(z) = S2 + S3 z + ... + S6 z^4` and `P_c(z) = C1 + C2 z + ... + C6 z^5` evaluated as
//! `(a + b z) + z^2 (c + d z) + ...` (Estrin), each pair one fused multiply-add.
//!
//! Arguments with `|x| >= SIN_COS_VECTOR_LIMIT` (and NaN, infinities) take the libm's
//! `f64::sin_cos`, lane by lane, as the generic one's.
//!
//! [`sin_cos_near`] gives the later RK4 stages' `sin`, `cos` from the step's first by the angle
//! sum (19 operations), within 2 ulps of the libm's.
//!
//! # References
//!
//! Cody & Waite 1980; fdlibm's `k_sin.c`, `k_cos.c`, `e_rem_pio2.c`; Estrin 1960 (the
//! polynomial scheme); Muller et al., *Handbook of Floating-Point Arithmetic*, 2018 (TwoSum, and
//! the rounding trick `1.5 2^52`).

use adaptarm_dynamics::real::{two_diff, C1, C2, C3, C4, C5, C6, INV_PIO2, PIO2_1, PIO2_2, PIO2_3, PIO2_3T, S1, S2, S3, S4, S5, S6, SIN_COS_VECTOR_LIMIT, TO_INT};
use adaptarm_dynamics::{LaneWidth, Lanes, Width};

use super::Fused;

/// `(sin x, cos x)`, lane by lane: see the module documentation.
#[inline(always)]
pub(super) fn sin_cos_fused<R: Fused>(x: R) -> (R, R) {
    let c = R::splat;
    // y = TO_INT + round(x 2/pi): one rounding of the exact product-and-sum
    let y = x.fma(c(INV_PIO2), c(TO_INT));
    let k = y - c(TO_INT);
    let nk = -k;
    // x - k PIO2_1 is exact (Sterbenz, the product exact), the next two parts subtracted with
    // their rounding errors kept (the products exact: 33-bit parts, |k| < 2^20)
    let t = nk.fma(c(PIO2_1), x);
    let (r1, e1) = two_diff(t, k * c(PIO2_2));
    let (r2, e2) = two_diff(r1, k * c(PIO2_3));
    let tail = nk.fma(c(PIO2_3T), e1 + e2);
    // `r2 - (0 - tail)` is `r2 + tail` but keeps `-0` for `x = -0`
    let y0 = r2 - (c(0.0) - tail);
    let y1 = tail - (y0 - r2);
    let z = y0 * y0;
    let zz = z * z;
    let v = z * y0;
    // P_s = (S2 + S3 z) + z^2 ((S4 + S5 z) + z^2 S6)
    let ps = zz.fma(zz.fma(c(S6), z.fma(c(S5), c(S4))), z.fma(c(S3), c(S2)));
    let sin_r = y0 - (v.fma(-c(S1), z.fma((-v).fma(ps, c(0.5) * y1), -y1)));
    // z P_c = z ((C1 + C2 z) + z^2 ((C3 + C4 z) + z^2 (C5 + C6 z)))
    let pc = zz.fma(zz.fma(z.fma(c(C6), c(C5)), z.fma(c(C4), c(C3))), z.fma(c(C2), c(C1)));
    let rc = z * pc;
    let hz = c(0.5) * z;
    let one_minus = c(1.0) - hz;
    let cos_r = one_minus + (((c(1.0) - one_minus) - hz) + z.fma(rc, -(y0 * y1)));
    let (mut s, mut co) = R::quadrant(y, sin_r, cos_r);
    // NaN, infinities and the far arguments: the libm, lane by lane (none in a finite run)
    let near = x.abs().lt(c(SIN_COS_VECTOR_LIMIT));
    if R::any(R::mask_not(near)) {
        for i in 0..R::LANES {
            if !R::mask_lane(near, i) {
                let (ls, lc) = f64::sin_cos(x.lane(i));
                s.set_lane(i, ls);
                co.set_lane(i, lc);
            }
        }
    }
    (s, co)
}

/// The bound on `|y - x|` below which [`sin_cos_near`] takes the angle sum: there the Taylor
/// polynomials' first omitted terms, `d^9/9!` and `d^10/10!`, are below `2^-60` of `sin d` and
/// of `1`.
pub(super) const NEAR: f64 = 1.0 / 32.0;

/// `(sin y, cos y)` from `(s, c) = (sin x, cos x)` for `y` near `x`, lane by lane: the angle sum
/// with `d = y - x` where `|d| < NEAR`, else (and for NaN) [`sin_cos_fused`] of `y`. In the
/// KCO89 kernel the later RK4 stages' angles are within a few milliradians of the step's first
/// (`h` times the joint speeds), so the three later `sin_cos` of a step cost 19 operations and a
/// chain of 9 instead of about 67 and 24. The same bits for `f64` and in every lane (the choice is per
/// lane); about 1 ulp from the libm's (the tests below).
///
/// # Math
///
/// ```text
/// sin d = d + d^3 (-1/3! + d^2 (1/5! - d^2/7!)),  cos d - 1 = d^2 (-1/2! + d^2 (1/4! + d^2 (-1/6! + d^2/8!)))
/// sin y = s + (s (cos d - 1) + c sin d),  cos y = c + (c (cos d - 1) - s sin d)
/// ```
///
/// The small corrections are added last, so the rounding of `s` and `c` dominates the error.
#[inline(always)]
pub(super) fn sin_cos_near<R: Fused>(x: R, (s, c): (R, R), y: R) -> (R, R) {
    let k = R::splat;
    let d = y - x;
    let d2 = d * d;
    let sin_d = (d * d2).fma(d2.fma(d2.fma(k(-1.0 / 5040.0), k(1.0 / 120.0)), k(-1.0 / 6.0)), d);
    let cos_d_1 = d2 * d2.fma(d2.fma(d2.fma(k(1.0 / 40320.0), k(-1.0 / 720.0)), k(1.0 / 24.0)), k(-0.5));
    let sy = s + s.fma(cos_d_1, c * sin_d);
    let cy = c + c.fma(cos_d_1, -(s * sin_d));
    let near = d.abs().lt(k(NEAR));
    if R::any(R::mask_not(near)) {
        let (fs, fc) = sin_cos_fused(y);
        return (R::select(near, sy, fs), R::select(near, cy, fc));
    }
    (sy, cy)
}

/// `(sin x, cos x)` from `(s, c) = (sin r, cos r)`, `x = k pi/2 + r`, where the low two bits of
/// `y`'s representation are `k mod 4`: `n = 1` swaps the pair and negates the cosine, bit 2 of `n`
/// negates the sine and bit 2 of `n + 1` the cosine (of the pair after the swap).
#[inline(always)]
pub(super) fn quadrant_f64(y: f64, s: f64, c: f64) -> (f64, f64) {
    let n = y.to_bits();
    let (a, b) = if n & 1 != 0 { (c, s) } else { (s, c) };
    (f64::from_bits(a.to_bits() ^ ((n & 2) << 62)), f64::from_bits(b.to_bits() ^ ((n.wrapping_add(1) & 2) << 62)))
}

/// [`quadrant_f64`] on 4 lanes in AVX2 integer operations.
///
/// # Safety
///
/// The CPU must have AVX2.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
pub(super) unsafe fn quadrant_avx2(y: Lanes<4>, s: Lanes<4>, c: Lanes<4>) -> (Lanes<4>, Lanes<4>) {
    use std::arch::x86_64::*;
    let v = |l: Lanes<4>| std::mem::transmute::<[f64; 4], __m256d>(l.0);
    let n = _mm256_castpd_si256(v(y));
    let one = _mm256_set1_epi64x(1);
    let two = _mm256_set1_epi64x(2);
    let swap = _mm256_castsi256_pd(_mm256_cmpeq_epi64(_mm256_and_si256(n, one), one));
    let (vs, vc) = (v(s), v(c));
    let a = _mm256_castpd_si256(_mm256_blendv_pd(vs, vc, swap));
    let b = _mm256_castpd_si256(_mm256_blendv_pd(vc, vs, swap));
    let sign_a = _mm256_slli_epi64::<62>(_mm256_and_si256(n, two));
    let sign_b = _mm256_slli_epi64::<62>(_mm256_and_si256(_mm256_add_epi64(n, one), two));
    let out = |x: __m256i| Lanes::new(std::mem::transmute::<__m256d, [f64; 4]>(_mm256_castsi256_pd(x)));
    (out(_mm256_xor_si256(a, sign_a)), out(_mm256_xor_si256(b, sign_b)))
}

/// [`quadrant_f64`] on 8 lanes in AVX-512F integer operations.
///
/// # Safety
///
/// The CPU must have AVX-512F.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
pub(super) unsafe fn quadrant_avx512(y: Lanes<8>, s: Lanes<8>, c: Lanes<8>) -> (Lanes<8>, Lanes<8>) {
    use std::arch::x86_64::*;
    let v = |l: Lanes<8>| std::mem::transmute::<[f64; 8], __m512d>(l.0);
    let n = _mm512_castpd_si512(v(y));
    let one = _mm512_set1_epi64(1);
    let two = _mm512_set1_epi64(2);
    // lanes with bit 0 set take the other of the pair
    let swap = _mm512_test_epi64_mask(n, one);
    let (vs, vc) = (v(s), v(c));
    let a = _mm512_castpd_si512(_mm512_mask_blend_pd(swap, vs, vc));
    let b = _mm512_castpd_si512(_mm512_mask_blend_pd(swap, vc, vs));
    let sign_a = _mm512_slli_epi64::<62>(_mm512_and_si512(n, two));
    let sign_b = _mm512_slli_epi64::<62>(_mm512_and_si512(_mm512_add_epi64(n, one), two));
    let out = |x: __m512i| Lanes::new(std::mem::transmute::<__m512d, [f64; 8]>(_mm512_castsi512_pd(x)));
    (out(_mm512_xor_si512(a, sign_a)), out(_mm512_xor_si512(b, sign_b)))
}

/// [`quadrant_f64`] lane by lane (targets without the x86 kernels).
#[allow(dead_code)]
#[inline(always)]
pub(super) fn quadrant_lanes<const N: usize>(y: Lanes<N>, s: Lanes<N>, c: Lanes<N>) -> (Lanes<N>, Lanes<N>)
where
    Width<N>: LaneWidth,
{
    let (mut a, mut b) = (s, c);
    for i in 0..N {
        (a.0[i], b.0[i]) = quadrant_f64(y.0[i], s.0[i], c.0[i]);
    }
    (a, b)
}

#[cfg(test)]
mod tests {
    use super::*;

    use adaptarm_dynamics::base_parameters::SplitMix64;
    use adaptarm_testkit::sin_cos::{assert_sin_cos_within_one_ulp, ulps};

    /// Within 1 ulp of the libm over the generic `sin_cos`'s test sets (adaptarm-testkit's
    /// check): uniform arguments over the ranges a run sees and beyond, log-uniform magnitudes
    /// from `2^-40` to the limit, the doubles nearest to multiples of `pi/4` (where the reduction
    /// cancels and the quadrant changes), and special values; at and beyond the limit the libm's
    /// own bits.
    #[test]
    fn fused_sin_cos_is_within_one_ulp_of_libm() {
        let mut rng = SplitMix64::new(0xF05E);
        assert_sin_cos_within_one_ulp(sin_cos_fused::<f64>, SIN_COS_VECTOR_LIMIT, || rng.uniform(-1.0, 1.0));
        for x in [SIN_COS_VECTOR_LIMIT, -SIN_COS_VECTOR_LIMIT] {
            assert_eq!(sin_cos_fused(x).0.to_bits(), x.sin().to_bits(), "{x:e}");
            assert_eq!(sin_cos_fused(x).1.to_bits(), x.cos().to_bits(), "{x:e}");
        }
    }

    /// The angle sum near a computed angle: within 2 ulps of the libm's `sin y`, `cos y` where
    /// they are at least 1/8 in size, and within 2^-53 absolute (what `d`'s rounding and the
    /// cancellation leave) where smaller; beyond `NEAR` (and for NaN) the full function's bits.
    #[test]
    fn sin_cos_near_is_within_two_ulps_of_libm() {
        let mut rng = SplitMix64::new(0xA9E);
        let (mut worst_ulps, mut worst_abs) = (0u64, 0.0f64);
        for i in 0..1_000_000 {
            let scale = [std::f64::consts::PI, 10.0, 1e3][i % 3];
            let x = scale * rng.uniform(-1.0, 1.0);
            // uniform offsets below NEAR, and log-uniform ones down to 2^-40
            let d = if i % 2 == 0 { NEAR * rng.uniform(-1.0, 1.0) } else { rng.uniform(-1.0, 1.0).signum() * 2f64.powf(-5.0 - 35.0 * (0.5 * rng.uniform(-1.0, 1.0) + 0.5)) };
            let y = x + d;
            let (s, c) = sin_cos_near(x, sin_cos_fused(x), y);
            let (ls, lc) = f64::sin_cos(y);
            for (got, want) in [(s, ls), (c, lc)] {
                if want.abs() >= 0.125 {
                    worst_ulps = worst_ulps.max(ulps(got, want));
                } else {
                    worst_abs = worst_abs.max((got - want).abs());
                }
            }
        }
        assert!(worst_ulps <= 2, "{worst_ulps} ulps");
        assert!(worst_abs <= f64::EPSILON / 2.0, "{worst_abs:e} absolute");
        for (x, y) in [(1.0, 1.0 + NEAR), (1.0, 1.0 - NEAR), (0.5, 2.0), (1.0, f64::INFINITY), (1.0, 1e7)] {
            let (s, c) = sin_cos_near(x, sin_cos_fused(x), y);
            let (fs, fc) = sin_cos_fused(y);
            assert!(s.to_bits() == fs.to_bits() && c.to_bits() == fc.to_bits(), "{x} -> {y}");
        }
        let (s, c) = sin_cos_near(1.0, sin_cos_fused(1.0), f64::NAN);
        assert!(s.is_nan() && c.is_nan());
    }

    /// Each quadrant maps `(sin r, cos r)` as the angle sum says, for positive and negative `k`.
    #[test]
    fn quadrant_follows_the_angle_sum() {
        for k in -9i64..=9 {
            let r = 0.3;
            let x = k as f64 * std::f64::consts::FRAC_PI_2 + r;
            let y = (k as f64) + TO_INT;
            let (s, c) = quadrant_f64(y, r.sin(), r.cos());
            assert!((s - x.sin()).abs() < 1e-14 && (c - x.cos()).abs() < 1e-14, "k = {k}: {s} {c}");
        }
    }

    /// The lane widths' kernels give every lane the scalar bits (where the CPU has the
    /// instructions), also with lanes beyond the limit and not finite.
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn lanes_give_the_scalar_bits() {
        #[target_feature(enable = "avx2,fma")]
        fn four(x: Lanes<4>) -> (Lanes<4>, Lanes<4>) {
            sin_cos_fused(x)
        }
        #[target_feature(enable = "avx512f")]
        fn eight(x: Lanes<8>) -> (Lanes<8>, Lanes<8>) {
            sin_cos_fused(x)
        }
        #[target_feature(enable = "avx2,fma")]
        fn four_near(x: Lanes<4>, y: Lanes<4>) -> (Lanes<4>, Lanes<4>) {
            sin_cos_near(x, sin_cos_fused(x), y)
        }
        #[target_feature(enable = "avx512f")]
        fn eight_near(x: Lanes<8>, y: Lanes<8>) -> (Lanes<8>, Lanes<8>) {
            sin_cos_near(x, sin_cos_fused(x), y)
        }
        let has4 = std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma");
        let has8 = std::is_x86_feature_detected!("avx512f");
        let mut rng = SplitMix64::new(11);
        let same = |a: f64, b: f64| a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan());
        for round in 0..20_000 {
            let xs: [f64; 8] = std::array::from_fn(|i| match (round + i) % 11 {
                0 => 1e7 * rng.uniform(-1.0, 1.0),
                1 if round % 5 == 0 => f64::NAN,
                2 if round % 7 == 0 => f64::INFINITY,
                3 => 1e3 * rng.uniform(-1.0, 1.0),
                _ => 4.0 * rng.uniform(-1.0, 1.0),
            });
            let want: Vec<(f64, f64)> = xs.iter().map(|&x| sin_cos_fused(x)).collect();
            // angles near each (most lanes within NEAR, some beyond) and the scalar angle sum
            let ys: [f64; 8] = std::array::from_fn(|i| xs[i] + if (round + 3 * i) % 5 == 0 { 0.1 } else { NEAR * rng.uniform(-1.0, 1.0) });
            let want_near: Vec<(f64, f64)> = (0..8).map(|i| sin_cos_near(xs[i], sin_cos_fused(xs[i]), ys[i])).collect();
            let four_of = |a: [f64; 8]| Lanes::new([a[0], a[1], a[2], a[3]]);
            // every lane of a width's (sin, cos) against the scalar results `want`
            let check = |(s, c): (&[f64], &[f64]), want: &[(f64, f64)]| {
                for (i, ((s, c), w)) in s.iter().zip(c).zip(want).enumerate() {
                    assert!(same(*s, w.0) && same(*c, w.1), "lane {i}: x = {}, y = {}", xs[i], ys[i]);
                }
            };
            if has4 {
                // SAFETY: the CPU has AVX2 and FMA (checked above)
                let (s, c) = unsafe { four(four_of(xs)) };
                check((&s.0, &c.0), &want);
                // SAFETY: as above
                let (s, c) = unsafe { four_near(four_of(xs), four_of(ys)) };
                check((&s.0, &c.0), &want_near);
            }
            if has8 {
                // SAFETY: the CPU has AVX-512F (checked above)
                let (s, c) = unsafe { eight(Lanes::new(xs)) };
                check((&s.0, &c.0), &want);
                // SAFETY: as above
                let (s, c) = unsafe { eight_near(Lanes::new(xs), Lanes::new(ys)) };
                check((&s.0, &c.0), &want_near);
            }
            let (s, c) = quadrant_lanes(Lanes::new(xs), Lanes::new(xs), Lanes::new([0.5; 8]));
            for i in 0..8 {
                let (ws, wc) = quadrant_f64(xs[i], xs[i], 0.5);
                assert!(same(s.0[i], ws) && same(c.0[i], wc));
            }
        }
    }
}
