//! Small dense linear algebra on caller-owned row-major slices, without allocation: what the
//! cooperative controller and plant solve at every step (Cholesky factorisations of the
//! `m x m` and `n x n` symmetric positive definite matrices they meet: `J J^T + lambda^2 I`,
//! `G W^-1 G^T`, an arm's `H`, the object's `M_o`, the Delassus matrix of the grasps).
//!
//! # Math
//!
//! ```text
//! A = L L^T      (Cholesky-Banachiewicz, row by row; L stored in the lower triangle of A)
//! A x = b:       L y = b (forward), L^T x = y (backward)
//! ```
//!
//! # References
//!
//! Golub & Van Loan 2013, *Matrix Computations*, 4th ed., section 4.2.

/// Factorises the symmetric positive definite `n x n` matrix `a` (row-major; only its lower
/// triangle is read) in place into `L` with `A = L L^T`, `L` in the lower triangle (the strict
/// upper triangle is left as it was). Returns the row of the first pivot that is not positive
/// (the matrix is not positive definite to working precision), or `None` on success.
pub fn cholesky_in_place(a: &mut [f64], n: usize) -> Option<usize> {
    debug_assert!(a.len() >= n * n);
    for i in 0..n {
        for j in 0..=i {
            let mut sum = a[i * n + j];
            for k in 0..j {
                sum -= a[i * n + k] * a[j * n + k];
            }
            if i == j {
                if !(sum > 0.0) || !sum.is_finite() {
                    return Some(i);
                }
                a[i * n + i] = sum.sqrt();
            } else {
                a[i * n + j] = sum / a[j * n + j];
            }
        }
    }
    None
}

/// Solves `L L^T x = b` in place (`b` becomes `x`) with the factor of [`cholesky_in_place`].
pub fn cholesky_solve(l: &[f64], n: usize, b: &mut [f64]) {
    debug_assert!(b.len() >= n);
    // L y = b
    for i in 0..n {
        let mut sum = b[i];
        for k in 0..i {
            sum -= l[i * n + k] * b[k];
        }
        b[i] = sum / l[i * n + i];
    }
    // L^T x = y
    for i in (0..n).rev() {
        let mut sum = b[i];
        for k in i + 1..n {
            sum -= l[k * n + i] * b[k];
        }
        b[i] = sum / l[i * n + i];
    }
}

/// Solves `L L^T X = B` in place for `cols` right-hand sides (`b` holds them one after the
/// other, column `c` at `b[c n..(c + 1) n]`; each becomes its `x`) with the factor of
/// [`cholesky_in_place`]. Each column gets exactly [`cholesky_solve`]'s operations in its order
/// (so the same bits); the columns are interleaved row by row, so that one column's division
/// overlaps the next one's dot product instead of every row waiting on the last (a single
/// triangular solve is bound by that chain of latencies).
pub fn cholesky_solve_columns(l: &[f64], n: usize, b: &mut [f64], cols: usize) {
    debug_assert!(b.len() >= n * cols);
    // L Y = B
    for i in 0..n {
        let row = &l[i * n..i * n + i];
        let pivot = l[i * n + i];
        for bc in b[..n * cols].chunks_exact_mut(n) {
            let mut sum = bc[i];
            for k in 0..i {
                sum -= row[k] * bc[k];
            }
            bc[i] = sum / pivot;
        }
    }
    // L^T X = Y
    for i in (0..n).rev() {
        let pivot = l[i * n + i];
        for bc in b[..n * cols].chunks_exact_mut(n) {
            let mut sum = bc[i];
            for k in i + 1..n {
                sum -= l[k * n + i] * bc[k];
            }
            bc[i] = sum / pivot;
        }
    }
}

/// `out = A x` for the row-major `rows x cols` matrix `a`.
#[inline]
pub fn mat_vec(a: &[f64], rows: usize, cols: usize, x: &[f64], out: &mut [f64]) {
    for i in 0..rows {
        let row = &a[i * cols..(i + 1) * cols];
        out[i] = row.iter().zip(x).map(|(p, q)| p * q).sum();
    }
}

/// `out = A^T x` for the row-major `rows x cols` matrix `a`.
#[inline]
pub fn mat_t_vec(a: &[f64], rows: usize, cols: usize, x: &[f64], out: &mut [f64]) {
    out[..cols].fill(0.0);
    for i in 0..rows {
        let xi = x[i];
        if xi != 0.0 {
            for (o, aij) in out[..cols].iter_mut().zip(&a[i * cols..(i + 1) * cols]) {
                *o += aij * xi;
            }
        }
    }
}

/// `x^T y`.
#[inline]
pub fn dot(x: &[f64], y: &[f64]) -> f64 {
    x.iter().zip(y).map(|(a, b)| a * b).sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cholesky_solves_and_refuses_an_indefinite_matrix() {
        // A = B B^T + I for a fixed B
        let b = [1.0, 2.0, 0.5, -1.0, 0.3, 0.7, 0.2, -0.4, 1.5];
        let mut a = [0.0; 9];
        for i in 0..3 {
            for j in 0..3 {
                a[i * 3 + j] = (0..3).map(|k| b[i * 3 + k] * b[j * 3 + k]).sum::<f64>() + if i == j { 1.0 } else { 0.0 };
            }
        }
        let x = [0.3, -1.2, 2.0];
        let mut rhs = [0.0; 3];
        mat_vec(&a, 3, 3, &x, &mut rhs);
        let mut l = a;
        assert_eq!(cholesky_in_place(&mut l, 3), None);
        cholesky_solve(&l, 3, &mut rhs);
        for i in 0..3 {
            assert!((rhs[i] - x[i]).abs() < 1e-13, "{rhs:?}");
        }
        // several right-hand sides at once: the bits of one solve per column
        let mut many = [0.3, -1.2, 2.0, 1.0, 0.5, -0.25, 1e-3, 7.0, -3.5];
        let mut one = many;
        cholesky_solve_columns(&l, 3, &mut many, 3);
        for c in one.chunks_exact_mut(3) {
            cholesky_solve(&l, 3, c);
        }
        assert_eq!(many.map(f64::to_bits), one.map(f64::to_bits));
        let mut bad = [1.0, 2.0, 2.0, 1.0];
        assert_eq!(cholesky_in_place(&mut bad, 2), Some(1));
        let mut t = [0.0; 3];
        mat_t_vec(&b, 3, 3, &x, &mut t);
        assert!((t[0] - (1.0 * 0.3 - 1.0 * -1.2 + 0.2 * 2.0)).abs() < 1e-15);
    }
}
