//! The position-only adaptive controller of Pagilla & Tomizuka 2001 (the project's
//! reconstruction, SPEC.md section 4): desired compensation with a bounded position error, driven
//! by an observer's velocity estimate.
//!
//! # Block
//!
//! * Inputs: measurement `(t, q, qd_hat)` with `qd_hat` the observer's `x2^` (never the measured
//!   velocity), reference `(q_d, q'_d, q''_d)`.
//! * Outputs: `f1 = q''_d`, `f2 = q'_d`, `Phi = Y_d = Y(q_d, q'_d, q'_d, q''_d)` (so
//!   [`Controller::regressor_at_reference`] is true), `K_D = K_v`,
//!   `f3 = e_T^ + K_v^-1 K_p e_A`, and `v = e_T^` for the adaptation law.
//! * State: none. Update law: none of its own; PT01 pairs it with `theta^' = -Gamma Y_d^T e_T^`
//!   (the gradient law driven by `v`).
//! * At `t = 0`: a static function of the first sample and the observer's initial estimate.
//!
//! # Math
//!
//! ```text
//! e = q - q_d,   e_A = Lambda(e) e,   Lambda(e) = diag(1 / (1 + |e_i|))      (|e_A,i| < 1)
//! e_T^ = (qd_hat - q'_d) + a e_A
//! tau  = Y_d theta^ - K_v e_T^ - K_p e_A
//!      = Phi theta^ - K_D f3   with  K_D = K_v,  f3 = e_T^ + K_v^-1 K_p e_A
//! ```
//!
//! `Y_d` depends only on the desired motion, so adaptation needs no measured velocity, and the
//! bounded `e_A` keeps the feedback bounded however large the position error: the cross terms of
//! PT01's Lyapunov function stay bounded and the closed loop with the observer is semi-globally
//! asymptotically stable (PT01, Theorem 1).
//!
//! # References
//!
//! Pagilla & Tomizuka 2001, sections 3-4; Sadegh & Horowitz 1990 (desired compensation);
//! Kelly, Carelli & Ortega 1989, eq. 3.2 (the structure it is written in).

use crate::checks::{self, Sign};
use crate::controller::{Controller, Measurement, Reference, Signals};
use crate::error::ControlError;

/// PT01's controller: `tau = Y_d theta^ - K_v e_T^ - K_p e_A`.
#[derive(Clone, Debug, PartialEq)]
pub struct Pt01Controller {
    k_v: Vec<f64>,
    k_p: Vec<f64>,
    a: f64,
    bounded: bool,
}

impl Pt01Controller {
    /// The controller with `K_v = diag(k_v)`, `K_p = diag(k_p)` (both > 0) and the bounded-error
    /// weight `a > 0`.
    ///
    /// # Errors
    ///
    /// [`ControlError::BadOption`] naming `k_v[i]`, `k_p[i]` or `a`; [`ControlError::Shape`] if the
    /// lengths differ.
    pub fn new(k_v: &[f64], k_p: &[f64], a: f64) -> Result<Self, ControlError> {
        let k_v = checks::vector("k_v", k_v, None, Sign::Positive)?;
        let k_p = checks::vector("k_p", k_p, Some(k_v.len()), Sign::Positive)?;
        let a = checks::scalar("a", a, Sign::Positive)?;
        Ok(Pt01Controller { k_v, k_p, a, bounded: true })
    }

    /// The project's reference gains for the PT01 arm: `K_v = diag(60, 8)`, `K_p = diag(200, 30)`,
    /// `a = 20`.
    pub fn paper() -> Self {
        Pt01Controller { k_v: vec![60.0, 8.0], k_p: vec![200.0, 30.0], a: 20.0, bounded: true }
    }

    /// The same controller with the plain error `e` in place of `e_A` (`Lambda(e) = I`):
    /// `e_T^ = (qd_hat - q'_d) + a e`, `tau = Y_d theta^ - K_v e_T^ - K_p e`. Not PT01's
    /// controller: the ablation that shows what the bound buys (its position feedback grows
    /// without bound with `e`, while PT01's stays below `K_p + a K_v` per joint).
    pub fn with_unbounded_error(mut self) -> Self {
        self.bounded = false;
        self
    }

    /// Whether the position error is bounded (`e_A`, PT01) or plain (`e`, the ablation).
    pub fn is_bounded(&self) -> bool {
        self.bounded
    }

    /// `K_v` (diagonal).
    pub fn k_v(&self) -> &[f64] {
        &self.k_v
    }

    /// `K_p` (diagonal).
    pub fn k_p(&self) -> &[f64] {
        &self.k_p
    }

    /// The bounded-error weight `a`.
    pub fn a(&self) -> f64 {
        self.a
    }

    /// `e_A,i = e_i / (1 + |e_i|)`.
    #[inline]
    pub fn bounded_error(e: f64) -> f64 {
        e / (1.0 + e.abs())
    }
}

impl Controller for Pt01Controller {
    fn name(&self) -> &str {
        "pt01"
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
            // e_A = e / (1 + |e|);  e_T^ = (qd_hat - q'_d) + a e_A
            let e = m.q[i] - r.q_d[i];
            let e_a = if self.bounded { Self::bounded_error(e) } else { e };
            let e_t = (m.qd[i] - r.qd_d[i]) + self.a * e_a;
            out.f1[i] = r.qdd_d[i];
            out.f2[i] = r.qd_d[i];
            out.f3[i] = e_t + self.k_p[i] / self.k_v[i] * e_a;
            out.v[i] = e_t;
        }
    }
    fn state_derivative(&self, _m: &Measurement, _r: &Reference, _x: &[f64], _dx: &mut [f64]) {}
    fn k_d(&self) -> &[f64] {
        &self.k_v
    }
    fn is_adaptive(&self) -> bool {
        true
    }
    fn regressor_at_reference(&self) -> bool {
        true
    }
}
