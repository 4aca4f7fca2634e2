//! The filtered ("dirty") derivative: `qd_hat = omega p / (p + omega) y`, per joint.
//!
//! # Block
//!
//! * Inputs: measured positions `y`. Output: `qd_hat = omega (y - z)`.
//! * State: `z` (n long). Update law: `z' = omega (y - z)`.
//! * At `t = 0`: `z = y(0)`, so `qd_hat(0) = 0`. Sampled (forward Euler over `T`):
//!   `z[k+1] = z[k] + T omega (y[k] - z[k])`, stable for `omega T < 2`.
//!
//! # Math
//!
//! ```text
//! qd_hat = omega p / (p + omega) y = y' - (p / (p + omega)) y'
//! ```
//!
//! The estimate is the true velocity through a first-order low-pass of bandwidth `omega`: the
//! error `y' - qd_hat` obeys `(p + omega) err = y''`, so it is bounded by `|y''|_max / omega` and
//! the filter is stable for any `omega > 0`. Noise of power `N` at the input appears amplified by
//! up to `omega` at the output: the bandwidth trades lag against noise.
//!
//! # References
//!
//! Kelly 1993, "A simple set-point robot controller by using only position measurements";
//! Astrom & Hagglund 1995, *PID Controllers*, section 3.3.

use crate::checks::{self, Sign};
use crate::error::ControlError;
use crate::observer::{Observer, ObserverInputs};

/// `qd_hat = omega (y - z)`, `z' = omega (y - z)`.
#[derive(Clone, Debug, PartialEq)]
pub struct DirtyDerivative {
    bandwidth: Vec<f64>,
}

impl DirtyDerivative {
    /// The filter with per-joint bandwidths `omega_i` (rad/s).
    ///
    /// # Errors
    ///
    /// [`ControlError::BadOption`] naming `bandwidth[i]` for an entry that is not finite and > 0.
    pub fn new(bandwidth: &[f64]) -> Result<Self, ControlError> {
        Ok(DirtyDerivative { bandwidth: checks::vector("bandwidth", bandwidth, None, Sign::Positive)? })
    }

    /// The bandwidths.
    pub fn bandwidth(&self) -> &[f64] {
        &self.bandwidth
    }
}

impl Observer for DirtyDerivative {
    fn name(&self) -> &str {
        "dirty_derivative"
    }
    fn dof(&self) -> usize {
        self.bandwidth.len()
    }
    fn state_dim(&self) -> usize {
        self.bandwidth.len()
    }
    fn initial_state(&self, q0: &[f64], x0: &mut [f64]) {
        x0.copy_from_slice(q0);
    }
    fn estimate(&self, x: &[f64], inputs: &ObserverInputs, qd_hat: &mut [f64]) {
        for i in 0..qd_hat.len() {
            qd_hat[i] = self.bandwidth[i] * (inputs.q[i] - x[i]);
        }
    }
    fn state_derivative(&self, x: &[f64], inputs: &ObserverInputs, dx: &mut [f64]) {
        for i in 0..dx.len() {
            // z' = omega (y - z)
            dx[i] = self.bandwidth[i] * (inputs.q[i] - x[i]);
        }
    }
}
