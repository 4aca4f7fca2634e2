//! Sinusoidal motion per joint: `q_d,i(t) = o_i + A_i sin(2 pi f_i t + phi_i)`.
//!
//! # Math
//!
//! ```text
//! q'_d,i  = A_i w_i cos(w_i t + phi_i),    q''_d,i = -A_i w_i^2 sin(w_i t + phi_i),    w_i = 2 pi f_i
//! ```
//!
//! The motion does not start at rest unless the phases make it so (`phi_i = +-pi/2`).

use std::f64::consts::TAU;

use crate::checks::{self, Sign};
use crate::error::ControlError;
use crate::trajectory::Trajectory;

/// Per-joint sinusoids with offset, amplitude, frequency (Hz) and phase (rad).
#[derive(Clone, Debug, PartialEq)]
pub struct Sinusoid {
    offset: Vec<f64>,
    amplitude: Vec<f64>,
    /// Angular frequency `2 pi f` (rad/s).
    omega: Vec<f64>,
    phase: Vec<f64>,
}

impl Sinusoid {
    /// The motion `offset + amplitude sin(2 pi frequency t + phase)`, one entry per joint.
    ///
    /// # Errors
    ///
    /// [`ControlError::Shape`] if the four lengths differ or are zero; [`ControlError::BadOption`]
    /// naming the entry for a non-finite value or a negative `frequency[i]`.
    pub fn new(offset: &[f64], amplitude: &[f64], frequency: &[f64], phase: &[f64]) -> Result<Self, ControlError> {
        let offset = checks::vector("offset", offset, None, Sign::Finite)?;
        let n = Some(offset.len());
        let amplitude = checks::vector("amplitude", amplitude, n, Sign::Finite)?;
        let frequency = checks::vector("frequency", frequency, n, Sign::NonNegative)?;
        let phase = checks::vector("phase", phase, n, Sign::Finite)?;
        let omega = frequency.iter().map(|f| TAU * f).collect();
        Ok(Sinusoid { offset, amplitude, omega, phase })
    }
}

impl Trajectory for Sinusoid {
    fn dof(&self) -> usize {
        self.offset.len()
    }

    fn evaluate(&self, t: f64, q_d: &mut [f64], qd_d: &mut [f64], qdd_d: &mut [f64]) {
        for i in 0..self.offset.len() {
            let w = self.omega[i];
            let (s, c) = (w * t + self.phase[i]).sin_cos();
            q_d[i] = self.offset[i] + self.amplitude[i] * s;
            qd_d[i] = self.amplitude[i] * w * c;
            qdd_d[i] = -self.amplitude[i] * w * w * s;
        }
    }
}
