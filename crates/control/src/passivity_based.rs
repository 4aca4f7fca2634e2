//! The passivity-based controller with known parameters: the Slotine-Li law run with a fixed
//! `theta^` (the true parameters), `tau = Y(q, q', q'_r, q''_r) theta - K_D s`.
//!
//! # Block
//!
//! * Inputs: measurement `(t, q, q')` (PT01 eq. 29 feeds it a finite-difference velocity),
//!   reference `(q_d, q'_d, q''_d)`.
//! * Outputs: the Slotine-Li signals `f1 = q''_d - Lambda e'`, `f2 = q'_d - Lambda e`,
//!   `f3 = v = s = q' - f2`; `K_D` diagonal `> 0`.
//! * State: none.
//! * Update law: none; [`Controller::is_adaptive`] is false, so the simulator runs it with a fixed
//!   `theta`.
//! * At `t = 0`: a static function of the first sample, held over the first period in sampled use.
//!
//! # Math
//!
//! ```text
//! tau = H(q) q''_r + C(q, q') q'_r + G(q) - K_D s,   q'_r = q'_d - Lambda e,   s = q' - q'_r
//! closed loop (exact parameters): H s' + C s + K_D s = 0,  so V = s^T H s / 2 has V' = -s^T K_D s
//! ```
//!
//! # References
//!
//! Pagilla & Tomizuka 2001, eq. 29; Slotine & Li 1987; Kelly, Carelli & Ortega 1989, Remark 3.

use crate::controller::{Controller, Measurement, Reference, Signals};
use crate::error::ControlError;
use crate::slotine_li::{sliding_signals, SlotineLi};

/// The passivity-based (non-adaptive Slotine-Li) controller.
///
/// # References
///
/// Pagilla & Tomizuka 2001, eq. 29.
#[derive(Clone, Debug, PartialEq)]
pub struct PassivityBased {
    gains: SlotineLi,
}

impl PassivityBased {
    /// The controller with `Lambda = diag(lambda_)` and `K_D = diag(k_d)`.
    ///
    /// # Errors
    ///
    /// As [`SlotineLi::new`].
    pub fn new(lambda_: &[f64], k_d: &[f64]) -> Result<Self, ControlError> {
        Ok(PassivityBased { gains: SlotineLi::new(lambda_, k_d)? })
    }

    /// `Lambda` (diagonal).
    pub fn lambda(&self) -> &[f64] {
        self.gains.lambda()
    }
}

impl Controller for PassivityBased {
    fn name(&self) -> &str {
        "passivity_based"
    }

    fn dof(&self) -> usize {
        self.gains.dof()
    }

    fn state_dim(&self) -> usize {
        0
    }

    fn initial_state(&self, _m: &Measurement, _r: &Reference, _x0: &mut [f64]) {}

    fn signals(&self, m: &Measurement, r: &Reference, _x: &[f64], out: &mut Signals) {
        sliding_signals(self.gains.lambda(), m, r, out);
    }

    fn state_derivative(&self, _m: &Measurement, _r: &Reference, _x: &[f64], _dx: &mut [f64]) {}

    fn k_d(&self) -> &[f64] {
        self.gains.k_d()
    }

    fn is_adaptive(&self) -> bool {
        false
    }
}
