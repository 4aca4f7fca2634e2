//! The Sadegh-Horowitz adaptive controller (KCO89 eq. 3.6): a Slotine-Li structure whose reference
//! velocity carries an integral action, `f2 = int f1`.
//!
//! # Block
//!
//! * Inputs: measurement `(t, q, q')`, reference `(q_d, q'_d, q''_d)`.
//! * Outputs: `f1 = q''_d - K_v e' - K_p e - K_i z1`, `f2 = q'_d - K_v e - K_p z1 - K_i z2`,
//!   `f3 = v = q' - f2`; `K_D` diagonal `> 0`.
//! * State: `x = (z1, z2)`, `2n` long, `z1 = int_0^t e`, `z2 = int_0^t z1`.
//! * Update law: `z1' = e`, `z2' = z1`.
//! * At `t = 0`: `z1 = z2 = 0`, so `f2(0) = q'_d(0) - K_v e(0)`; in sampled use the integrators
//!   advance with the held error over each period.
//!
//! # Math
//!
//! KCO89 writes `f1 = q''_d + K_d q~' + K_p q~ + K_i int q~`, `f2 = int f1`, with `q~ = q_d - q`.
//! With `e = q - q_d` and the paper's `K_d` renamed `K_v` here (so that it is not confused with
//! the feedback gain `K_D`):
//!
//! ```text
//! f1 = q''_d - K_v e' - K_p e - K_i int e
//! f2 = q'_d - K_v e - K_p int e - K_i int int e          (f2' = f1)
//! f3 = v = q' - f2 = e' + K_v e + K_p int e + K_i int int e,   K_D > 0
//! e = (pI + K_v + K_p/p + K_i/p^2)^-1 v,  F(p) = -(pI + K_v + K_p/p + K_i/p^2)^-1 in KCO89's sign
//! ```
//!
//! `F` is stable when each `p^3 + K_v p^2 + K_p p + K_i` is Hurwitz: `K_v > 0`, `K_p >= 0`,
//! `K_i >= 0`, and `K_v K_p > K_i` when `K_i > 0` (Routh); `K_i = K_p = 0` is Slotine-Li.
//!
//! # References
//!
//! Sadegh & Horowitz 1987; Kelly, Carelli & Ortega 1989, eq. 3.6 and section 3.

use crate::checks::{self, Sign};
use crate::controller::{Controller, Measurement, Reference, Signals};
use crate::error::ControlError;

/// The Sadegh-Horowitz controller, `f2 = int f1`, realised with two integrators of the error.
///
/// # References
///
/// Kelly, Carelli & Ortega 1989, eq. 3.6.
#[derive(Clone, Debug, PartialEq)]
pub struct SadeghHorowitz {
    k_v: Vec<f64>,
    k_p: Vec<f64>,
    k_i: Vec<f64>,
    k_d: Vec<f64>,
}

impl SadeghHorowitz {
    /// The controller with error gains `K_v = diag(k_v)` (the paper's `K_d`), `K_p = diag(k_p)`,
    /// `K_i = diag(k_i)` and feedback gain `K_D = diag(k_d)`, one entry per joint.
    ///
    /// # Errors
    ///
    /// [`ControlError::BadOption`] naming the entry: `k_v[i]` and `k_d[i]` must be finite and
    /// `> 0`, `k_p[i]` and `k_i[i]` finite and `>= 0`, and `k_i[i] < k_v[i] k_p[i]` when
    /// `k_i[i] > 0` (so that `F(p)` is stable); [`ControlError::Shape`] if the lengths differ.
    pub fn new(k_v: &[f64], k_p: &[f64], k_i: &[f64], k_d: &[f64]) -> Result<Self, ControlError> {
        let k_v = checks::vector("k_v", k_v, None, Sign::Positive)?;
        let n = Some(k_v.len());
        let k_p = checks::vector("k_p", k_p, n, Sign::NonNegative)?;
        let k_i = checks::vector("k_i", k_i, n, Sign::NonNegative)?;
        let k_d = checks::vector("k_d", k_d, n, Sign::Positive)?;
        for i in 0..k_v.len() {
            let limit = k_v[i] * k_p[i];
            if k_i[i] > 0.0 && k_i[i] >= limit {
                return Err(ControlError::BadOption {
                    name: format!("k_i[{i}]"),
                    value: format!("{}", k_i[i]),
                    allowed: format!(
                        "0, or 0 < k_i[{i}] < k_v[{i}] k_p[{i}] = {limit} (p^3 + k_v p^2 + k_p p + k_i Hurwitz)"
                    ),
                });
            }
        }
        Ok(SadeghHorowitz { k_v, k_p, k_i, k_d })
    }
}

impl Controller for SadeghHorowitz {
    fn name(&self) -> &str {
        "sadegh_horowitz"
    }

    fn dof(&self) -> usize {
        self.k_v.len()
    }

    fn state_dim(&self) -> usize {
        2 * self.k_v.len()
    }

    fn initial_state(&self, _m: &Measurement, _r: &Reference, x0: &mut [f64]) {
        x0.fill(0.0);
    }

    fn signals(&self, m: &Measurement, r: &Reference, x: &[f64], out: &mut Signals) {
        let n = self.k_v.len();
        let (z1, z2) = x.split_at(n);
        for i in 0..n {
            let e = m.q[i] - r.q_d[i];
            let ed = m.qd[i] - r.qd_d[i];
            // f1 = q''_d - K_v e' - K_p e - K_i z1
            out.f1[i] = r.qdd_d[i] - self.k_v[i] * ed - self.k_p[i] * e - self.k_i[i] * z1[i];
            // f2 = q'_d - K_v e - K_p z1 - K_i z2
            out.f2[i] = r.qd_d[i] - self.k_v[i] * e - self.k_p[i] * z1[i] - self.k_i[i] * z2[i];
            // f3 = v = q' - f2
            out.f3[i] = m.qd[i] - out.f2[i];
            out.v[i] = out.f3[i];
        }
    }

    fn state_derivative(&self, m: &Measurement, r: &Reference, x: &[f64], dx: &mut [f64]) {
        let n = self.k_v.len();
        // z1' = e,  z2' = z1
        for i in 0..n {
            dx[i] = m.q[i] - r.q_d[i];
            dx[n + i] = x[i];
        }
    }

    fn k_d(&self) -> &[f64] {
        &self.k_d
    }

    fn is_adaptive(&self) -> bool {
        true
    }
}
