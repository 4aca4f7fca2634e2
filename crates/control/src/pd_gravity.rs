//! PD plus gravity compensation (non-adaptive): `tau = G^(q) - K_p e - K_d e'`.
//!
//! # Block
//!
//! * Inputs: measurement `(t, q, q')`, reference `(q_d, q'_d, q''_d)` (only `q_d`, `q'_d` used).
//! * Outputs: `f1 = 0`, `f2 = 0`, `f3 = e' + K_d^-1 K_p e`, `K_D = K_d`, `v = 0`; then
//!   `Phi(q, q', 0, 0) theta^ = G^(q)` and `tau = G^ - K_d e' - K_p e`.
//! * State: none.
//! * Update law: none; [`Controller::is_adaptive`] is false.
//! * At `t = 0`: a static function of the first sample, held over the first period in sampled use.
//!
//! # Math
//!
//! ```text
//! tau = Phi(q, q', 0, 0) theta^ - K_d (e' + K_d^-1 K_p e) = G^(q) - K_d e' - K_p e
//! regulation with exact G:  V = q'^T H q' / 2 + e^T K_p e / 2,  V' = -q'^T K_d q' (constant q_d)
//! ```
//!
//! Joint friction in the model enters `Phi(q, q', 0, 0) theta^` as `F^(0)` (zero for viscous and
//! Coulomb friction with `sign(0) = 0`).
//!
//! # References
//!
//! Takegaki & Arimoto 1981; Kelly, Carelli & Ortega 1989, eq. 3.2.

use crate::checks::{self, Sign};
use crate::controller::{Controller, Measurement, Reference, Signals};
use crate::error::ControlError;

/// PD plus gravity: `f1 = f2 = 0`, `f3 = e' + K_d^-1 K_p e`, `K_D = K_d`.
#[derive(Clone, Debug, PartialEq)]
pub struct PdGravity {
    k_p: Vec<f64>,
    k_d: Vec<f64>,
    /// `K_d^-1 K_p`.
    ratio: Vec<f64>,
}

impl PdGravity {
    /// The controller with `K_p = diag(k_p)` and `K_d = diag(k_d)`.
    ///
    /// # Errors
    ///
    /// [`ControlError::BadOption`] naming `k_p[i]` or `k_d[i]` for an entry that is not finite
    /// and `> 0`; [`ControlError::Shape`] if the lengths differ.
    pub fn new(k_p: &[f64], k_d: &[f64]) -> Result<Self, ControlError> {
        let k_p = checks::vector("k_p", k_p, None, Sign::Positive)?;
        let k_d = checks::vector("k_d", k_d, Some(k_p.len()), Sign::Positive)?;
        let ratio = k_p.iter().zip(&k_d).map(|(p, d)| p / d).collect();
        Ok(PdGravity { k_p, k_d, ratio })
    }

    /// `K_p` (diagonal).
    pub fn k_p(&self) -> &[f64] {
        &self.k_p
    }
}

impl Controller for PdGravity {
    fn name(&self) -> &str {
        "pd_gravity"
    }

    fn dof(&self) -> usize {
        self.k_p.len()
    }

    fn state_dim(&self) -> usize {
        0
    }

    fn initial_state(&self, _m: &Measurement, _r: &Reference, _x0: &mut [f64]) {}

    fn signals(&self, m: &Measurement, r: &Reference, _x: &[f64], out: &mut Signals) {
        for i in 0..self.k_p.len() {
            let e = m.q[i] - r.q_d[i];
            let ed = m.qd[i] - r.qd_d[i];
            // f1 = f2 = 0,  f3 = e' + K_d^-1 K_p e,  v = 0
            out.f1[i] = 0.0;
            out.f2[i] = 0.0;
            out.f3[i] = ed + self.ratio[i] * e;
            out.v[i] = 0.0;
        }
    }

    fn state_derivative(&self, _m: &Measurement, _r: &Reference, _x: &[f64], _dx: &mut [f64]) {}

    fn k_d(&self) -> &[f64] {
        &self.k_d
    }

    fn is_adaptive(&self) -> bool {
        false
    }
}
