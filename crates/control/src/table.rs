//! A desired motion given as samples: times `t_k` with positions `q_d(t_k)` and optionally
//! velocities and accelerations, evaluated by interpolation.
//!
//! # Math
//!
//! Which interpolant is used depends on what is given (on `[t_k, t_k+1]`):
//!
//! ```text
//! q only:          natural cubic spline (q''_d(t_0) = q''_d(t_N) = 0); q'_d, q''_d its derivatives,
//!                  q''_d continuous and piecewise linear
//! q and q':        cubic Hermite through (q_k, q'_k); q''_d its derivative (may jump at samples)
//! q, q' and q'':   quintic Hermite through (q_k, q'_k, q''_k); all three continuous
//! ```
//!
//! Outside `[t_0, t_N]` the end sample is held with zero velocity and acceleration (a jump if the
//! samples do not end at rest).
//!
//! # References
//!
//! de Boor 1978, ch. IV; Biagiotti & Melchiorri 2008, ch. 4.

use nalgebra::DMatrix;

use crate::error::ControlError;
use crate::spline::{cubic_hermite, cubic_spline, quintic_hermite, Piecewise, SplineEnds};
use crate::trajectory::Trajectory;

/// Samples `(t_k, q_k[, q'_k[, q''_k]])` of a desired motion, interpolated.
#[derive(Clone, Debug, PartialEq)]
pub struct Table {
    curve: Piecewise,
}

/// Checks sample times (`N >= 2`, finite, strictly increasing) and an `N x n` sample matrix
/// (`n >= 1`, finite).
pub(crate) fn validate_samples(t_name: &str, t: &[f64], m_name: &str, m: &DMatrix<f64>) -> Result<(), ControlError> {
    if t.len() < 2 {
        return Err(ControlError::Shape { argument: t_name.into(), expected: "(N,) with N >= 2".into(), actual: format!("({},)", t.len()) });
    }
    for (k, &tk) in t.iter().enumerate() {
        if !tk.is_finite() {
            return Err(ControlError::BadOption { name: format!("{t_name}[{k}]"), value: format!("{tk}"), allowed: "a finite time".into() });
        }
        if k > 0 && tk <= t[k - 1] {
            return Err(ControlError::BadOption {
                name: format!("{t_name}[{k}]"),
                value: format!("{tk}"),
                allowed: format!("strictly increasing times: > {t_name}[{}] = {}", k - 1, t[k - 1]),
            });
        }
    }
    if m.nrows() != t.len() || m.ncols() == 0 {
        return Err(ControlError::Shape {
            argument: m_name.into(),
            expected: format!("({}, n) with n >= 1 (one row per time)", t.len()),
            actual: format!("({}, {})", m.nrows(), m.ncols()),
        });
    }
    for k in 0..m.nrows() {
        for j in 0..m.ncols() {
            if !m[(k, j)].is_finite() {
                return Err(ControlError::BadOption { name: format!("{m_name}[{k}, {j}]"), value: format!("{}", m[(k, j)]), allowed: "a finite value".into() });
            }
        }
    }
    Ok(())
}

impl Table {
    /// The motion through `q` (`N x n`, one row per time) at times `t` (`N >= 2`), with optional
    /// velocities `qd` and accelerations `qdd` of the same shape.
    ///
    /// # Errors
    ///
    /// [`ControlError::Shape`] naming `t` (fewer than 2 samples), `q` (rows differ from `t`, or
    /// no columns), `qd` or `qdd` (shape differs from `q`); [`ControlError::BadOption`] naming
    /// `t[k]` for a non-finite or not strictly increasing time, `q[k, j]` (or `qd`, `qdd`) for a
    /// non-finite entry, or `qdd` when given without `qd`.
    pub fn new(t: &[f64], q: &DMatrix<f64>, qd: Option<&DMatrix<f64>>, qdd: Option<&DMatrix<f64>>) -> Result<Self, ControlError> {
        validate_samples("t", t, "q", q)?;
        for (name, m) in [("qd", qd), ("qdd", qdd)] {
            if let Some(m) = m {
                if m.shape() != q.shape() {
                    return Err(ControlError::Shape {
                        argument: name.into(),
                        expected: format!("({}, {}) like q", q.nrows(), q.ncols()),
                        actual: format!("({}, {})", m.nrows(), m.ncols()),
                    });
                }
                validate_samples("t", t, name, m)?;
            }
        }
        if qdd.is_some() && qd.is_none() {
            return Err(ControlError::BadOption { name: "qdd".into(), value: "given without qd".into(), allowed: "qdd only together with qd".into() });
        }
        let (big_n, n) = q.shape();
        let mut coeffs = vec![[0.0; 6]; (big_n - 1) * n];
        for j in 0..n {
            let y: Vec<f64> = q.column(j).iter().copied().collect();
            for k in 0..big_n - 1 {
                let h = t[k + 1] - t[k];
                coeffs[k * n + j] = match (qd, qdd) {
                    (Some(v), Some(a)) => quintic_hermite(y[k], v[(k, j)], a[(k, j)], y[k + 1], v[(k + 1, j)], a[(k + 1, j)], h),
                    (Some(v), None) => cubic_hermite(y[k], v[(k, j)], y[k + 1], v[(k + 1, j)], h),
                    _ => [0.0; 6],
                };
            }
            if qd.is_none() {
                let (slope, _) = cubic_spline(t, &y, SplineEnds::Natural);
                for k in 0..big_n - 1 {
                    coeffs[k * n + j] = cubic_hermite(y[k], slope[k], y[k + 1], slope[k + 1], t[k + 1] - t[k]);
                }
            }
        }
        Ok(Table { curve: Piecewise { t: t.to_vec(), n, coeffs } })
    }

    /// The sample times.
    pub fn times(&self) -> &[f64] {
        &self.curve.t
    }
}

impl Trajectory for Table {
    fn dof(&self) -> usize {
        self.curve.n
    }

    fn evaluate(&self, t: f64, q_d: &mut [f64], qd_d: &mut [f64], qdd_d: &mut [f64]) {
        self.curve.evaluate(t, q_d, qd_d, qdd_d);
    }
}
