//! The accuracy check shared by the vectorisable `sin_cos` implementations (adaptarm-dynamics'
//! real.rs, adaptarm-sim's lanes/sin_cos_fused.rs): each must be within 1 ulp of the libm's
//! `sin`/`cos` over the same argument sets, and the libm's own bits where it hands over to it.

/// The distance in units in the last place between two finite numbers (adjacent doubles are 1
/// apart, across zero too; `0` and `-0` are 0 apart).
pub fn ulps(a: f64, b: f64) -> u64 {
    let key = |x: f64| {
        let b = x.to_bits() as i64;
        if b < 0 {
            -(b & i64::MAX)
        } else {
            b
        }
    };
    key(a).abs_diff(key(b))
}

/// The largest distance of `f` from the libm over `xs`, in ulps, where, and over how many.
fn worst(f: &impl Fn(f64) -> (f64, f64), xs: impl Iterator<Item = f64>) -> (u64, f64, usize) {
    let mut w = (0, 0.0, 0);
    for x in xs {
        let (s, c) = f(x);
        let (ls, lc) = f64::sin_cos(x);
        let d = ulps(s, ls).max(ulps(c, lc));
        if d > w.0 {
            w = (d, x, w.2);
        }
        w.2 += 1;
    }
    w
}

/// Asserts that `f` is within 1 ulp of the libm's `(sin x, cos x)` for `|x| <= limit`:
/// 400,000 uniform arguments in each of several ranges up to `limit`, as many log-uniform
/// magnitudes from `2^-40`, and the doubles nearest to multiples of `pi/4` (where the reduction
/// cancels and the quadrant changes) with their neighbours; that it gives the libm's bits beyond
/// `limit`, for infinities, `0`, `-0`, subnormals and other `|x| < 2^-27`; and NaN for NaN.
/// `unit` draws the random arguments' numbers, uniform in `[-1, 1)` (for instance
/// `adaptarm_dynamics::base_parameters::SplitMix64`'s `uniform(-1.0, 1.0)`).
pub fn assert_sin_cos_within_one_ulp(f: impl Fn(f64) -> (f64, f64), limit: f64, mut unit: impl FnMut() -> f64) {
    let n = 400_000;
    for scale in [std::f64::consts::FRAC_PI_4, std::f64::consts::PI, 10.0, 1e3, 1e5, limit] {
        let (d, x, count) = worst(&f, (0..n).map(|_| scale * unit()));
        assert!(d <= 1, "|x| < {scale:e}: {d} ulps at x = {x:e} (of {count})");
    }
    let (d, x, _) = worst(&f, (0..n).map(|_| {
        let e = -40.0 + 60.5 * (0.5 * unit() + 0.5);
        unit().signum() * 2f64.powf(e)
    }));
    assert!(d <= 1, "log-uniform: {d} ulps at x = {x:e}");
    // near k pi/2 and k pi/4 for k up to the limit: the nearest doubles and their neighbours
    let near = (1..=2_000_000i64).step_by(7).chain([1, 2, 3, 4, 5, 1_018_591]).flat_map(|k| {
        let base = k as f64 * std::f64::consts::FRAC_PI_4;
        (-3i64..=3).map(move |j| f64::from_bits((base.to_bits() as i64 + j) as u64)).flat_map(|x| [x, -x])
    });
    let (d, x, count) = worst(&f, near.filter(|x| x.abs() <= limit));
    assert!(d <= 1, "near multiples of pi/4: {d} ulps at x = {x:e} (of {count})");
    // beyond the limit, and special values: the libm's bits
    let beyond = [limit + 1.0, -1.25 * limit, 1e10, 1e300, f64::MAX, f64::INFINITY, f64::NEG_INFINITY];
    for x in beyond.into_iter().chain([0.0, -0.0, 5e-324, -5e-324, 1e-300, 7.450580596923828e-9, -7.450580596923828e-9]) {
        assert_eq!(f(x).0.to_bits(), x.sin().to_bits(), "{x:e}");
        assert_eq!(f(x).1.to_bits(), x.cos().to_bits(), "{x:e}");
    }
    assert!(f(f64::NAN).0.is_nan() && f(f64::NAN).1.is_nan());
}
