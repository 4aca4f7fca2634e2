//! A symmetric positive definite adaptation gain (`Gamma`, `K_I`, `K`, `P(0)`): diagonal or full.
//!
//! # Math
//!
//! A full gain is stored with its Cholesky factor `Gamma = L L^T`, so that `Gamma x` can be formed
//! in place without a scratch vector: `u = L^T x` row by row from the top (entry `j` needs `x_k`,
//! `k >= j`), then `L u` from the bottom (entry `j` needs `u_k`, `k <= j`).

use nalgebra::DMatrix;

use crate::checks::{self, Sign};
use crate::error::ControlError;

/// A symmetric positive definite `p x p` gain.
#[derive(Clone, Debug, PartialEq)]
pub enum GainMatrix {
    /// `diag(d)`, every `d_j > 0`.
    Diagonal(Vec<f64>),
    /// A full symmetric positive definite matrix and its lower Cholesky factor.
    Full {
        /// The matrix.
        matrix: DMatrix<f64>,
        /// `L` with `matrix = L L^T`.
        factor: DMatrix<f64>,
    },
}

impl GainMatrix {
    /// `diag(d)`.
    ///
    /// # Errors
    ///
    /// [`ControlError::BadOption`] naming `name[j]` for an entry that is not finite and `> 0`;
    /// [`ControlError::Shape`] for an empty vector.
    pub fn diagonal(name: &str, d: &[f64]) -> Result<Self, ControlError> {
        Ok(GainMatrix::Diagonal(checks::vector(name, d, None, Sign::Positive)?))
    }

    /// `g I` of size `p`.
    ///
    /// # Errors
    ///
    /// As [`GainMatrix::diagonal`].
    pub fn scalar(name: &str, g: f64, p: usize) -> Result<Self, ControlError> {
        checks::scalar(name, g, Sign::Positive)?;
        GainMatrix::diagonal(name, &vec![g; p])
    }

    /// A full matrix, which must be square, finite, symmetric (to `1e-12` relative) and positive
    /// definite.
    ///
    /// # Errors
    ///
    /// [`ControlError::Shape`] if not square or empty; [`ControlError::BadOption`] naming `name` if
    /// not finite, not symmetric or not positive definite.
    pub fn full(name: &str, m: DMatrix<f64>) -> Result<Self, ControlError> {
        let p = m.nrows();
        if p == 0 || m.ncols() != p {
            return Err(ControlError::Shape {
                argument: name.to_string(),
                expected: "(p, p) with p >= 1".into(),
                actual: format!("({}, {})", m.nrows(), m.ncols()),
            });
        }
        if let Some(x) = m.iter().find(|x| !x.is_finite()) {
            return Err(ControlError::BadOption { name: name.to_string(), value: format!("an entry {x}"), allowed: "finite entries".into() });
        }
        let scale = m.iter().fold(0.0f64, |a, x| a.max(x.abs()));
        for i in 0..p {
            for j in 0..i {
                if (m[(i, j)] - m[(j, i)]).abs() > 1e-12 * scale {
                    return Err(ControlError::BadOption {
                        name: format!("{name}[{i}, {j}]"),
                        value: format!("{} (while {name}[{j}, {i}] = {})", m[(i, j)], m[(j, i)]),
                        allowed: "a symmetric matrix".into(),
                    });
                }
            }
        }
        let sym = (&m + m.transpose()) * 0.5;
        match sym.clone().cholesky() {
            Some(ch) => Ok(GainMatrix::Full { matrix: sym, factor: ch.l() }),
            None => Err(ControlError::BadOption {
                name: name.to_string(),
                value: "a matrix with a non-positive eigenvalue".into(),
                allowed: "a positive definite matrix".into(),
            }),
        }
    }

    /// Size `p`.
    pub fn dim(&self) -> usize {
        match self {
            GainMatrix::Diagonal(d) => d.len(),
            GainMatrix::Full { matrix, .. } => matrix.nrows(),
        }
    }

    /// The dense matrix.
    pub fn to_matrix(&self) -> DMatrix<f64> {
        match self {
            GainMatrix::Diagonal(d) => DMatrix::from_diagonal(&nalgebra::DVector::from_column_slice(d)),
            GainMatrix::Full { matrix, .. } => matrix.clone(),
        }
    }

    /// `x <- Gamma x`, in place, allocation-free.
    #[inline]
    pub fn apply_in_place(&self, x: &mut [f64]) {
        match self {
            GainMatrix::Diagonal(d) => {
                for (xi, di) in x.iter_mut().zip(d) {
                    *xi *= di;
                }
            }
            GainMatrix::Full { factor: l, .. } => {
                let p = x.len();
                // u = L^T x, from the top: u_j = sum_{k >= j} L_kj x_k
                for j in 0..p {
                    let mut acc = 0.0;
                    for k in j..p {
                        acc += l[(k, j)] * x[k];
                    }
                    x[j] = acc;
                }
                // Gamma x = L u, from the bottom: (L u)_j = sum_{k <= j} L_jk u_k
                for j in (0..p).rev() {
                    let mut acc = 0.0;
                    for k in 0..=j {
                        acc += l[(j, k)] * x[k];
                    }
                    x[j] = acc;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn full_gain_applies_like_the_matrix() {
        let m = DMatrix::from_row_slice(3, 3, &[4.0, 1.0, 0.5, 1.0, 3.0, -0.2, 0.5, -0.2, 2.0]);
        let g = GainMatrix::full("gamma", m.clone()).unwrap();
        let mut x = [0.3, -1.2, 2.0];
        let expected = &m * nalgebra::DVector::from_column_slice(&x);
        g.apply_in_place(&mut x);
        for j in 0..3 {
            assert!((x[j] - expected[j]).abs() < 1e-14);
        }
    }

    #[test]
    fn bad_gains_are_named() {
        let e = GainMatrix::diagonal("gamma", &[1.0, -2.0]).unwrap_err();
        assert_eq!(e, ControlError::BadOption { name: "gamma[1]".into(), value: "-2".into(), allowed: "a finite value > 0".into() });
        let e = GainMatrix::full("gamma", DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 2.0, 1.0])).unwrap_err();
        assert!(matches!(e, ControlError::BadOption { ref allowed, .. } if allowed == "a positive definite matrix"));
        let e = GainMatrix::full("gamma", DMatrix::from_row_slice(2, 2, &[1.0, 0.1, 0.0, 1.0])).unwrap_err();
        assert!(matches!(e, ControlError::BadOption { ref allowed, .. } if allowed == "a symmetric matrix"));
        let e = GainMatrix::full("gamma", DMatrix::zeros(2, 3)).unwrap_err();
        assert!(matches!(e, ControlError::Shape { .. }));
        let e = GainMatrix::full("gamma", DMatrix::from_row_slice(1, 1, &[f64::NAN])).unwrap_err();
        assert!(matches!(e, ControlError::BadOption { ref allowed, .. } if allowed == "finite entries"));
        let e = GainMatrix::diagonal("gamma", &[]).unwrap_err();
        assert!(matches!(e, ControlError::Shape { .. }));
        let e = GainMatrix::scalar("gamma", 0.0, 3).unwrap_err();
        assert!(matches!(e, ControlError::BadOption { .. }));
    }
}
