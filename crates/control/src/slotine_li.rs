//! The Slotine-Li adaptive controller: `tau = Y(q, q', q'_r, q''_r) theta^ - K_D s`,
//! `q'_r = q'_d - Lambda e`, `s = q' - q'_r`.
//!
//! # Block
//!
//! * Inputs: measurement `(t, q, q')`, reference `(q_d, q'_d, q''_d)`.
//! * Outputs: `f1 = q''_d - Lambda e'`, `f2 = q'_d - Lambda e` (`= q'_r`), `f3 = s = q' - f2`,
//!   `v = s`; `K_D` diagonal `> 0`.
//! * State: none (`state_dim() = 0`).
//! * Update law: none of its own; `theta^` comes from any [`crate::AdaptationLaw`] driven by `v = s`.
//! * At `t = 0`: the output is a static function of the first sample; in sampled use it is held
//!   over the first period like any other.
//!
//! # Math
//!
//! With `e = q - q_d` (KCO89's `q~ = q_d - q = -e`):
//!
//! ```text
//! f1 = q''_d - Lambda e',   f2 = q'_d - Lambda e,   f3 = s = e' + Lambda e,   K_D > 0
//! closed loop:  H s' + C s + K_D s = Y theta~            (theta~ = theta^ - theta)
//! e = (pI + Lambda)^-1 s,  so F(p) = -(pI + Lambda)^-1 in KCO89's sign
//! with theta^' = -Gamma Y^T s:  V = s^T H s / 2 + theta~^T Gamma^-1 theta~ / 2,  V' = -s^T K_D s
//! ```
//!
//! # References
//!
//! Slotine & Li 1987, "On the adaptive control of robot manipulators"; Kelly, Carelli & Ortega
//! 1989, Remark 3 and eq. 3.2.

use crate::checks::{self, Sign};
use crate::controller::{Controller, Measurement, Reference, Signals};
use crate::error::ControlError;

/// The Slotine-Li controller: `f1 = q''_d - Lambda e'`, `f2 = q'_d - Lambda e`, `f3 = v = s = q' - f2`.
///
/// # References
///
/// Slotine & Li 1987; Kelly, Carelli & Ortega 1989, Remark 3.
#[derive(Clone, Debug, PartialEq)]
pub struct SlotineLi {
    lambda_: Vec<f64>,
    k_d: Vec<f64>,
}

impl SlotineLi {
    /// The controller with `Lambda = diag(lambda_)` and `K_D = diag(k_d)`, one entry per joint.
    ///
    /// # Errors
    ///
    /// [`ControlError::BadOption`] naming `lambda[i]` or `k_d[i]` for an entry that is not finite
    /// and `> 0`; [`ControlError::Shape`] if the two lengths differ or are zero.
    pub fn new(lambda_: &[f64], k_d: &[f64]) -> Result<Self, ControlError> {
        let lambda_ = checks::vector("lambda", lambda_, None, Sign::Positive)?;
        let k_d = checks::vector("k_d", k_d, Some(lambda_.len()), Sign::Positive)?;
        Ok(SlotineLi { lambda_, k_d })
    }

    /// `Lambda` (diagonal).
    pub fn lambda(&self) -> &[f64] {
        &self.lambda_
    }
}

/// The Slotine-Li signals `f1 = q''_d - Lambda e'`, `f2 = q'_d - Lambda e`, `f3 = v = q' - f2`,
/// shared by [`SlotineLi`] and [`crate::PassivityBased`].
#[inline]
pub(crate) fn sliding_signals(lambda_: &[f64], m: &Measurement, r: &Reference, out: &mut Signals) {
    debug_assert_eq!(m.q.len(), lambda_.len());
    for i in 0..lambda_.len() {
        let e = m.q[i] - r.q_d[i];
        let ed = m.qd[i] - r.qd_d[i];
        // q''_r = q''_d - Lambda e',  q'_r = q'_d - Lambda e,  s = q' - q'_r
        out.f1[i] = r.qdd_d[i] - lambda_[i] * ed;
        out.f2[i] = r.qd_d[i] - lambda_[i] * e;
        out.f3[i] = m.qd[i] - out.f2[i];
        out.v[i] = out.f3[i];
    }
}

impl Controller for SlotineLi {
    fn name(&self) -> &str {
        "slotine_li"
    }

    fn dof(&self) -> usize {
        self.lambda_.len()
    }

    fn state_dim(&self) -> usize {
        0
    }

    fn initial_state(&self, _m: &Measurement, _r: &Reference, _x0: &mut [f64]) {}

    fn signals(&self, m: &Measurement, r: &Reference, _x: &[f64], out: &mut Signals) {
        sliding_signals(&self.lambda_, m, r, out);
    }

    fn state_derivative(&self, _m: &Measurement, _r: &Reference, _x: &[f64], _dx: &mut [f64]) {}

    fn k_d(&self) -> &[f64] {
        &self.k_d
    }

    fn is_adaptive(&self) -> bool {
        true
    }
}
