//! Computed torque (non-adaptive): `tau = H^(q) (q''_d - K_v e' - K_p e) + C^(q, q') q' + G^(q)`.
//!
//! # Block
//!
//! * Inputs: measurement `(t, q, q')`, reference `(q_d, q'_d, q''_d)`.
//! * Outputs: `f1 = q''_d - K_v e' - K_p e`, `f2 = q'`, `f3 = 0`, `K_D = 0`, `v = 0`.
//! * State: none.
//! * Update law: none; [`Controller::is_adaptive`] is false (its error system
//!   `H (e'' + K_v e' + K_p e) = Phi theta~` has no passivity output without acceleration).
//! * At `t = 0`: a static function of the first sample, held over the first period in sampled use.
//!
//! # Math
//!
//! ```text
//! exact parameters:  e'' + K_v e' + K_p e = 0   (each joint a stable second-order system for K_v, K_p > 0)
//! ```
//!
//! # References
//!
//! Kelly, Carelli & Ortega 1989, section 2 (the table of SPEC.md section 2); Craig 1986.

use crate::checks::{self, Sign};
use crate::controller::{Controller, Measurement, Reference, Signals};
use crate::error::ControlError;

/// Computed torque: `f1 = q''_d - K_v e' - K_p e`, `f2 = q'`, `f3 = 0`, `K_D = 0`.
#[derive(Clone, Debug, PartialEq)]
pub struct ComputedTorque {
    k_v: Vec<f64>,
    k_p: Vec<f64>,
    zeros: Vec<f64>,
}

impl ComputedTorque {
    /// The controller with `K_v = diag(k_v)` and `K_p = diag(k_p)`.
    ///
    /// # Errors
    ///
    /// [`ControlError::BadOption`] naming `k_v[i]` or `k_p[i]` for an entry that is not finite and
    /// `> 0`; [`ControlError::Shape`] if the lengths differ.
    pub fn new(k_v: &[f64], k_p: &[f64]) -> Result<Self, ControlError> {
        let k_v = checks::vector("k_v", k_v, None, Sign::Positive)?;
        let k_p = checks::vector("k_p", k_p, Some(k_v.len()), Sign::Positive)?;
        let zeros = vec![0.0; k_v.len()];
        Ok(ComputedTorque { k_v, k_p, zeros })
    }
}

impl Controller for ComputedTorque {
    fn name(&self) -> &str {
        "computed_torque"
    }

    fn dof(&self) -> usize {
        self.k_v.len()
    }

    fn state_dim(&self) -> usize {
        0
    }

    fn initial_state(&self, _m: &Measurement, _r: &Reference, _x0: &mut [f64]) {}

    fn signals(&self, m: &Measurement, r: &Reference, _x: &[f64], out: &mut Signals) {
        for i in 0..self.k_v.len() {
            let e = m.q[i] - r.q_d[i];
            let ed = m.qd[i] - r.qd_d[i];
            // f1 = q''_d - K_v e' - K_p e,  f2 = q',  f3 = 0,  v = 0
            out.f1[i] = r.qdd_d[i] - self.k_v[i] * ed - self.k_p[i] * e;
            out.f2[i] = m.qd[i];
            out.f3[i] = 0.0;
            out.v[i] = 0.0;
        }
    }

    fn state_derivative(&self, _m: &Measurement, _r: &Reference, _x: &[f64], _dx: &mut [f64]) {}

    fn k_d(&self) -> &[f64] {
        &self.zeros
    }

    fn is_adaptive(&self) -> bool {
        false
    }
}
