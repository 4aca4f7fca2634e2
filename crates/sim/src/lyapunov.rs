//! The Lyapunov function of the adaptive closed loop along a run, and the smallest eigenvalue of
//! the mass matrix (the `alpha` of KCO89 Property 4) that its bounds need.
//!
//! # Math
//!
//! With `v` the passivity output (`v = s = q' - q'_r` for Slotine-Li-type controllers, the filter
//! output of KCO89 eq. 4.2 for the KCO89 law), `theta~ = theta^ - theta`, gradient law
//! `theta^' = -Gamma Phi^T v`:
//!
//! ```text
//! S(t) = v^T H(q) v / 2                          ("storage", logged as `storage`)
//! V(t) = S(t) + theta~^T Gamma^-1 theta~ / 2      (logged as `lyapunov`)
//! Slotine-Li:  H s' + C s + K_D s = Phi theta~      =>  V' = -s^T K_D s <= 0
//! KCO89:       H (v' + lambda v) + C v = Phi theta~ =>  V' = -lambda v^T H v <= 0
//! ```
//!
//! (both use `x^T (H' - 2C) x = 0`). `V` must not increase along a run, up to integration error.
//!
//! # References
//!
//! Slotine & Li 1987, "On the adaptive control of robot manipulators", IJRR 6(3), eq. 13;
//! Kelly, Carelli & Ortega 1989, eq. 4.8 and Proposition 5; Golub & Van Loan 2013, *Matrix
//! Computations*, section 8.5 (the cyclic Jacobi method).

use nalgebra::DMatrix;

/// `x^T M x`.
#[inline]
pub fn quadratic_form(m: &DMatrix<f64>, x: &[f64]) -> f64 {
    let n = x.len();
    let mut acc = 0.0;
    for j in 0..n {
        let mut col = 0.0;
        for i in 0..n {
            col += m[(i, j)] * x[i];
        }
        acc += col * x[j];
    }
    acc
}

/// `x^T M x` of the `n x n` matrix `m` stored column-major in a slice (`n = x.len()`), with the
/// operations of [`quadratic_form`] (so the same bits).
#[inline]
pub fn quadratic_form_col_major(m: &[f64], x: &[f64]) -> f64 {
    let n = x.len();
    let mut acc = 0.0;
    for (j, col_j) in m.chunks_exact(n).take(n).enumerate() {
        let mut col = 0.0;
        for (mij, xi) in col_j.iter().zip(x) {
            col += mij * xi;
        }
        acc += col * x[j];
    }
    acc
}

/// The smallest eigenvalue of the symmetric 2 x 2 matrix `[[p, q], [q, r]]` in closed form
/// (what [`min_eigenvalue_symmetric`] gives for n = 2).
#[inline]
fn min_eigenvalue_2x2(p: f64, q: f64, r: f64) -> f64 {
    let mean = 0.5 * (p + r);
    let half = 0.5 * (p - r);
    mean - (half * half + q * q).sqrt()
}

/// [`min_eigenvalue_symmetric`] of the symmetric matrix `h` stored column-major in a slice, the
/// size of `scratch`: the closed forms for n <= 2 read `h` itself, a larger one is copied into
/// `scratch` (overwritten) first. The same bits.
#[inline]
pub fn min_eigenvalue_symmetric_col_major(h: &[f64], scratch: &mut DMatrix<f64>) -> f64 {
    match scratch.nrows() {
        1 => h[0],
        2 => min_eigenvalue_2x2(h[0], h[2], h[3]),
        _ => {
            scratch.as_mut_slice().copy_from_slice(h);
            min_eigenvalue_symmetric(scratch)
        }
    }
}

/// The smallest eigenvalue of the symmetric matrix `a`, which is overwritten (cyclic Jacobi
/// rotations until the off-diagonal part is below `1e-15` of the norm; closed form for n <= 2).
/// Allocation-free.
///
/// # Math
///
/// ```text
/// n = 2:  lambda_min = (a + d)/2 - sqrt(((a - d)/2)^2 + b^2)
/// n > 2:  A <- J^T A J with J the rotation that zeroes a_pq, for all p < q, repeated;
///         lambda_min = min_i a_ii at convergence
/// ```
pub fn min_eigenvalue_symmetric(a: &mut DMatrix<f64>) -> f64 {
    let n = a.nrows();
    match n {
        0 => return f64::NAN,
        1 => return a[(0, 0)],
        2 => return min_eigenvalue_2x2(a[(0, 0)], a[(0, 1)], a[(1, 1)]),
        _ => {}
    }
    let norm2: f64 = a.iter().map(|x| x * x).sum();
    for _sweep in 0..60 {
        let mut off = 0.0;
        for p in 0..n {
            for q in p + 1..n {
                off += a[(p, q)] * a[(p, q)];
            }
        }
        if off <= 1e-30 * norm2 {
            break;
        }
        for p in 0..n {
            for q in p + 1..n {
                let apq = a[(p, q)];
                if apq == 0.0 {
                    continue;
                }
                // rotation angle: cot(2 phi) = (a_qq - a_pp) / (2 a_pq)
                let theta = (a[(q, q)] - a[(p, p)]) / (2.0 * apq);
                let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
                let t = if theta == 0.0 { 1.0 } else { t };
                let c = 1.0 / (t * t + 1.0).sqrt();
                let s = t * c;
                for k in 0..n {
                    let akp = a[(k, p)];
                    let akq = a[(k, q)];
                    a[(k, p)] = c * akp - s * akq;
                    a[(k, q)] = s * akp + c * akq;
                }
                for k in 0..n {
                    let apk = a[(p, k)];
                    let aqk = a[(q, k)];
                    a[(p, k)] = c * apk - s * aqk;
                    a[(q, k)] = s * apk + c * aqk;
                }
            }
        }
    }
    (0..n).map(|i| a[(i, i)]).fold(f64::INFINITY, f64::min)
}

/// The largest increase of `V` between consecutive logged rows, `max_k (V[k+1] - V[k])` (0 or
/// negative when `V` never increases), and the time where it happens.
pub fn largest_increase(t: &[f64], v: &[f64]) -> (f64, f64) {
    let mut worst = f64::NEG_INFINITY;
    let mut at = t.first().copied().unwrap_or(0.0);
    for k in 0..v.len().saturating_sub(1) {
        let d = v[k + 1] - v[k];
        if d > worst {
            worst = d;
            at = t[k + 1];
        }
    }
    (if worst.is_finite() { worst } else { 0.0 }, at)
}
