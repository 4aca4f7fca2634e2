//! Motion through via points at given times: piecewise quintic, continuous in position, velocity
//! and acceleration, starting and ending at rest with zero acceleration.
//!
//! # Math
//!
//! Knot velocities `v_k` and accelerations `a_k` come from the cubic spline through the points with
//! zero velocity at both ends (clamped); each segment is then the quintic Hermite polynomial
//! meeting `(q_k, v_k, a_k)` and `(q_k+1, v_k+1, a_k+1)`, with the end accelerations set to zero:
//!
//! ```text
//! v_0 = v_N = 0,  a_0 = a_N = 0,  (v_k, a_k) = (y'_k, M_k) of the clamped spline for 0 < k < N
//! ```
//!
//! so `q_d`, `q'_d`, `q''_d` are continuous everywhere, including into the holds before the first
//! and after the last time. With two points this is the rest-to-rest quintic ([`crate::Quintic`]).
//!
//! # References
//!
//! Biagiotti & Melchiorri 2008, sections 4.4 (cubic splines) and 4.5 (smoothing by quintics).

use nalgebra::DMatrix;

use crate::error::ControlError;
use crate::spline::{cubic_spline, quintic_hermite, Piecewise, SplineEnds};
use crate::table::validate_samples;
use crate::trajectory::Trajectory;

/// A piecewise quintic through `points` (one row per time, one column per joint) at `times`.
#[derive(Clone, Debug, PartialEq)]
pub struct ViaPoints {
    curve: Piecewise,
}

impl ViaPoints {
    /// The motion through row `k` of `points` at `times[k]` (`N >= 2` rows, `n >= 1` columns).
    ///
    /// # Errors
    ///
    /// [`ControlError::Shape`] naming `times` (fewer than 2) or `points` (rows differ from
    /// `times`, or no columns); [`ControlError::BadOption`] naming `times[k]` for a non-finite or
    /// not strictly increasing time, or `points[k, j]` for a non-finite entry.
    pub fn new(times: &[f64], points: &DMatrix<f64>) -> Result<Self, ControlError> {
        validate_samples("times", times, "points", points)?;
        let (big_n, n) = points.shape();
        let mut coeffs = vec![[0.0; 6]; (big_n - 1) * n];
        for j in 0..n {
            let y: Vec<f64> = points.column(j).iter().copied().collect();
            let (mut v, mut a) = cubic_spline(times, &y, SplineEnds::ClampedAtRest);
            v[0] = 0.0;
            v[big_n - 1] = 0.0;
            a[0] = 0.0;
            a[big_n - 1] = 0.0;
            for k in 0..big_n - 1 {
                let h = times[k + 1] - times[k];
                coeffs[k * n + j] = quintic_hermite(y[k], v[k], a[k], y[k + 1], v[k + 1], a[k + 1], h);
            }
        }
        Ok(ViaPoints { curve: Piecewise { t: times.to_vec(), n, coeffs } })
    }
}

impl Trajectory for ViaPoints {
    fn dof(&self) -> usize {
        self.curve.n
    }

    fn evaluate(&self, t: f64, q_d: &mut [f64], qd_d: &mut [f64], qdd_d: &mut [f64]) {
        self.curve.evaluate(t, q_d, qd_d, qdd_d);
    }
}
