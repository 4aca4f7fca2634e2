//! Piecewise polynomials in time shared by the interpolating trajectories ([`crate::ViaPoints`],
//! [`crate::Table`]): cubic and quintic Hermite segments, cubic-spline knot slopes, evaluation.
//!
//! # Math
//!
//! On segment `k`, `[t_k, t_k+1]`, `h = t_k+1 - t_k`, `s = (t - t_k) / h`, joint `j` is
//! `x(s) = sum_m c_m s^m` (`m <= 5`), so `x' = sum m c_m s^(m-1) / h`, `x'' = sum m (m-1) c_m s^(m-2) / h^2`.
//!
//! ```text
//! cubic Hermite  (p0, v0, p1, v1), V = v h:
//!   c = (p0, V0, 3 dp - 2 V0 - V1, -2 dp + V0 + V1, 0, 0),  dp = p1 - p0
//! quintic Hermite (p0, v0, a0, p1, v1, a1), V = v h, A = a h^2:
//!   c3 = 10 dp - 6 V0 - 4 V1 - (3 A0 - A1) / 2
//!   c4 = -15 dp + 8 V0 + 7 V1 + (3 A0 - 2 A1) / 2
//!   c5 = 6 dp - 3 V0 - 3 V1 - (A0 - A1) / 2,   c0..c2 = (p0, V0, A0 / 2)
//! cubic spline second derivatives M_k (tridiagonal, Thomas algorithm):
//!   h_k-1 M_k-1 + 2 (h_k-1 + h_k) M_k + h_k M_k+1 = 6 (d_k - d_k-1),  d_k = (y_k+1 - y_k) / h_k
//!   natural ends: M_0 = M_N = 0;   clamped ends (slope 0): 2 h_0 M_0 + h_0 M_1 = 6 d_0, ...
//!   knot slope  y'_k = d_k - h_k (2 M_k + M_k+1) / 6  (last knot: d_N-1 + h_N-1 (M_N-1 + 2 M_N) / 6)
//! ```
//!
//! # References
//!
//! de Boor 1978, ch. IV; Biagiotti & Melchiorri 2008, "Trajectory Planning for Automatic
//! Machines and Robots", ch. 4 (splines) and 2.1.7 (quintic polynomials).

/// `c` of the cubic Hermite segment from `(p0, v0)` to `(p1, v1)` over `h`.
pub(crate) fn cubic_hermite(p0: f64, v0: f64, p1: f64, v1: f64, h: f64) -> [f64; 6] {
    let (dp, vv0, vv1) = (p1 - p0, v0 * h, v1 * h);
    [p0, vv0, 3.0 * dp - 2.0 * vv0 - vv1, -2.0 * dp + vv0 + vv1, 0.0, 0.0]
}

/// `c` of the quintic Hermite segment from `(p0, v0, a0)` to `(p1, v1, a1)` over `h`.
#[allow(clippy::too_many_arguments)]
pub(crate) fn quintic_hermite(p0: f64, v0: f64, a0: f64, p1: f64, v1: f64, a1: f64, h: f64) -> [f64; 6] {
    let (dp, vv0, vv1, aa0, aa1) = (p1 - p0, v0 * h, v1 * h, a0 * h * h, a1 * h * h);
    [
        p0,
        vv0,
        0.5 * aa0,
        10.0 * dp - 6.0 * vv0 - 4.0 * vv1 - 0.5 * (3.0 * aa0 - aa1),
        -15.0 * dp + 8.0 * vv0 + 7.0 * vv1 + 0.5 * (3.0 * aa0 - 2.0 * aa1),
        6.0 * dp - 3.0 * vv0 - 3.0 * vv1 - 0.5 * (aa0 - aa1),
    ]
}

/// `(x, x', x'')` of the polynomial `c` at normalised time `s` on a segment of length `h`.
#[inline]
pub(crate) fn evaluate(c: &[f64; 6], s: f64, h: f64) -> (f64, f64, f64) {
    let x = c[0] + s * (c[1] + s * (c[2] + s * (c[3] + s * (c[4] + s * c[5]))));
    let xd = c[1] + s * (2.0 * c[2] + s * (3.0 * c[3] + s * (4.0 * c[4] + s * 5.0 * c[5])));
    let xdd = 2.0 * c[2] + s * (6.0 * c[3] + s * (12.0 * c[4] + s * 20.0 * c[5]));
    (x, xd / h, xdd / (h * h))
}

/// How a cubic spline ends.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum SplineEnds {
    /// Zero second derivative at both ends.
    Natural,
    /// Zero first derivative at both ends.
    ClampedAtRest,
}

/// Knot slopes and second derivatives `(y'_k, M_k)` of the cubic spline through `(t_k, y_k)`.
pub(crate) fn cubic_spline(t: &[f64], y: &[f64], ends: SplineEnds) -> (Vec<f64>, Vec<f64>) {
    let n = t.len();
    let h: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
    let d: Vec<f64> = (0..n - 1).map(|k| (y[k + 1] - y[k]) / h[k]).collect();
    // tridiagonal system a_k M_k-1 + b_k M_k + c_k M_k+1 = r_k
    let (mut a, mut b, mut c, mut r) = (vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    for k in 1..n - 1 {
        a[k] = h[k - 1];
        b[k] = 2.0 * (h[k - 1] + h[k]);
        c[k] = h[k];
        r[k] = 6.0 * (d[k] - d[k - 1]);
    }
    match ends {
        SplineEnds::Natural => {
            b[0] = 1.0;
            b[n - 1] = 1.0;
        }
        SplineEnds::ClampedAtRest => {
            b[0] = 2.0 * h[0];
            c[0] = h[0];
            r[0] = 6.0 * d[0];
            a[n - 1] = h[n - 2];
            b[n - 1] = 2.0 * h[n - 2];
            r[n - 1] = -6.0 * d[n - 2];
        }
    }
    // Thomas algorithm: forward elimination, back substitution
    for k in 1..n {
        let m = a[k] / b[k - 1];
        b[k] -= m * c[k - 1];
        r[k] -= m * r[k - 1];
    }
    let mut mm = vec![0.0; n];
    mm[n - 1] = r[n - 1] / b[n - 1];
    for k in (0..n - 1).rev() {
        mm[k] = (r[k] - c[k] * mm[k + 1]) / b[k];
    }
    let mut slope: Vec<f64> = (0..n - 1).map(|k| d[k] - h[k] * (2.0 * mm[k] + mm[k + 1]) / 6.0).collect();
    slope.push(d[n - 2] + h[n - 2] * (mm[n - 2] + 2.0 * mm[n - 1]) / 6.0);
    (slope, mm)
}

/// A piecewise polynomial trajectory: knots `t` (strictly increasing), `n` joints, one
/// coefficient set per segment and joint (`coeffs[k * n + j]`); holds the end values with zero
/// derivatives outside `[t_0, t_N]`.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Piecewise {
    pub(crate) t: Vec<f64>,
    pub(crate) n: usize,
    pub(crate) coeffs: Vec<[f64; 6]>,
}

impl Piecewise {
    /// Evaluates all joints at `t`.
    pub(crate) fn evaluate(&self, t: f64, q: &mut [f64], qd: &mut [f64], qdd: &mut [f64]) {
        let last = self.t.len() - 1;
        let (k, s, held) = if t <= self.t[0] {
            (0, 0.0, true)
        } else if t >= self.t[last] {
            (last - 1, 1.0, true)
        } else {
            // the segment k with t_k <= t < t_k+1
            let k = self.t.partition_point(|&tk| tk <= t) - 1;
            (k, (t - self.t[k]) / (self.t[k + 1] - self.t[k]), false)
        };
        let h = self.t[k + 1] - self.t[k];
        for j in 0..self.n {
            let (x, xd, xdd) = evaluate(&self.coeffs[k * self.n + j], s, h);
            q[j] = x;
            if held {
                qd[j] = 0.0;
                qdd[j] = 0.0;
            } else {
                qd[j] = xd;
                qdd[j] = xdd;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quintic_hermite_meets_its_end_conditions() {
        let c = quintic_hermite(1.0, -2.0, 3.0, 0.5, 0.7, -1.1, 0.8);
        let (x0, v0, a0) = evaluate(&c, 0.0, 0.8);
        let (x1, v1, a1) = evaluate(&c, 1.0, 0.8);
        for (got, want) in [(x0, 1.0), (v0, -2.0), (a0, 3.0), (x1, 0.5), (v1, 0.7), (a1, -1.1)] {
            assert!((got - want).abs() < 1e-12, "{got} vs {want}");
        }
        let c = cubic_hermite(1.0, -2.0, 0.5, 0.7, 0.8);
        let (x0, v0, _) = evaluate(&c, 0.0, 0.8);
        let (x1, v1, _) = evaluate(&c, 1.0, 0.8);
        for (got, want) in [(x0, 1.0), (v0, -2.0), (x1, 0.5), (v1, 0.7)] {
            assert!((got - want).abs() < 1e-12, "{got} vs {want}");
        }
    }

    #[test]
    fn spline_reproduces_a_cubic_and_is_c2() {
        // a natural spline reproduces a straight line exactly
        let t = [0.0, 0.3, 1.0, 1.4, 2.0];
        let y: Vec<f64> = t.iter().map(|x| 2.0 * x - 1.0).collect();
        let (slope, m) = cubic_spline(&t, &y, SplineEnds::Natural);
        assert!(slope.iter().all(|s| (s - 2.0).abs() < 1e-12));
        assert!(m.iter().all(|m| m.abs() < 1e-12));
        // clamped: zero end slopes and continuous second derivative across knots
        let y = [0.0, 1.0, -0.5, 2.0, 1.0];
        let (slope, m) = cubic_spline(&t, &y, SplineEnds::ClampedAtRest);
        assert!(slope[0].abs() < 1e-12 && slope[4].abs() < 1e-12);
        for k in 0..4 {
            let h = t[k + 1] - t[k];
            let c = cubic_hermite(y[k], slope[k], y[k + 1], slope[k + 1], h);
            let (_, _, a0) = evaluate(&c, 0.0, h);
            let (_, _, a1) = evaluate(&c, 1.0, h);
            assert!((a0 - m[k]).abs() < 1e-9 && (a1 - m[k + 1]).abs() < 1e-9);
        }
    }
}
