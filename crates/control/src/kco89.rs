//! The KCO89 "computed torque plus compensation" adaptive controller (eq. 4.1-4.4):
//! `tau = H^(q) (q''_d - K_v e' - K_p e) + C^(q, q') (q' - v) + G^(q)`, with
//! `(p + lambda) v = e'' + K_v e' + K_p e` realised without acceleration.
//!
//! # Block
//!
//! * Inputs: measurement `(t, q, q')`, reference `(q_d, q'_d, q''_d)`.
//! * Outputs: `f1 = q''_d - K_v e' - K_p e`, `f2 = q' - v`, `f3 = 0`, `K_D = 0`, and the passivity
//!   output `v = w + e'`.
//! * State: `w` (`n` long), `w = v - e'`.
//! * Update law: `w' = -lambda w - (lambda - K_v) e' + K_p e`.
//! * At `t = 0`: by default ([`FilterStart::ZeroOutput`]) `w(0) = -e'(0)`, so `v(0) = 0` and
//!   `beta2 = v(0)^T H v(0) / 2 = 0` in Proposition 5; with [`FilterStart::ZeroState`],
//!   `w(0) = 0` and `v(0) = e'(0)` (the filter `p/(p+lambda)` on `e'` started from rest). In sampled
//!   use `w` advances with the held error over each period.
//!
//! # Math
//!
//! KCO89 writes, with `q~ = q_d - q = -e`, `(p + lambda) v = -(q~'' + K_v q~' + K_p q~)`. Then
//!
//! ```text
//! (p + lambda) v = e'' + K_v e' + K_p e
//! w = v - e':   w' = v' - e'' = -lambda v + K_v e' + K_p e = -lambda w - (lambda - K_v) e' + K_p e
//! closed loop (4.8):  H (v' + lambda v) + C v = Phi theta~     (theta~ = theta^ - theta)
//! V = v^T H v / 2  gives  V' = -lambda v^T H v + v^T Phi theta~:  H2 is output strictly passive,
//! mu2 = lambda alpha, beta2 = v(0)^T H(q(0)) v(0) / 2                  (Proposition 5)
//! e = (p + lambda) (p^2 I + K_v p + K_p)^-1 v:  strictly proper and stable for K_v, K_p > 0 (Theorem 3)
//! ```
//!
//! `lambda` is a scalar, as in the paper: with a non-scalar `Lambda`, `v^T H Lambda v` need not be
//! positive and Proposition 5 fails.
//!
//! # References
//!
//! Kelly, Carelli & Ortega 1989, eqs. 4.1-4.4, 4.8, Remark 7, Proposition 5.

use crate::checks::{self, Sign};
use crate::controller::{Controller, Measurement, Reference, Signals};
use crate::error::ControlError;

/// How the KCO89 filter state `w` starts.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum FilterStart {
    /// `w(0) = -e'(0)`, so `v(0) = 0` (the default).
    #[default]
    ZeroOutput,
    /// `w(0) = 0`, so `v(0) = e'(0)`.
    ZeroState,
}

/// The KCO89 computed-torque-plus-compensation controller: `f1 = q''_d - K_v e' - K_p e`,
/// `f2 = q' - v`, `f3 = 0`, `K_D = 0`.
///
/// # References
///
/// Kelly, Carelli & Ortega 1989, eqs. 4.1-4.4 and Remark 7.
#[derive(Clone, Debug, PartialEq)]
pub struct Kco89Controller {
    k_v: Vec<f64>,
    k_p: Vec<f64>,
    lambda_: f64,
    start: FilterStart,
    zeros: Vec<f64>,
}

impl Kco89Controller {
    /// The controller with `K_v = diag(k_v)`, `K_p = diag(k_p)` and filter pole `lambda_`.
    ///
    /// # Errors
    ///
    /// [`ControlError::BadOption`] naming `k_v[i]`, `k_p[i]` or `lambda` for a value that is not
    /// finite and `> 0`; [`ControlError::Shape`] if `k_v` and `k_p` differ in length.
    pub fn new(k_v: &[f64], k_p: &[f64], lambda_: f64) -> Result<Self, ControlError> {
        let k_v = checks::vector("k_v", k_v, None, Sign::Positive)?;
        let k_p = checks::vector("k_p", k_p, Some(k_v.len()), Sign::Positive)?;
        let lambda_ = checks::scalar("lambda", lambda_, Sign::Positive)?;
        let zeros = vec![0.0; k_v.len()];
        Ok(Kco89Controller { k_v, k_p, lambda_, start: FilterStart::default(), zeros })
    }

    /// The paper's gains (section 4.4): `K_v = diag(2 k1, 2 k2)`, `K_p = diag(k1^2, k2^2)`,
    /// `k1 = 20`, `k2 = 30`, `lambda = 30`.
    pub fn paper() -> Self {
        let (k1, k2) = (20.0, 30.0);
        Kco89Controller::new(&[2.0 * k1, 2.0 * k2], &[k1 * k1, k2 * k2], 30.0).expect("the paper's gains are valid")
    }

    /// The same controller with the filter started as `start`.
    pub fn with_filter_start(mut self, start: FilterStart) -> Self {
        self.start = start;
        self
    }

    /// The filter pole `lambda`.
    pub fn lambda(&self) -> f64 {
        self.lambda_
    }

    /// How the filter starts.
    pub fn filter_start(&self) -> FilterStart {
        self.start
    }
}

impl Controller for Kco89Controller {
    fn name(&self) -> &str {
        "kco89"
    }

    fn dof(&self) -> usize {
        self.k_v.len()
    }

    fn state_dim(&self) -> usize {
        self.k_v.len()
    }

    fn initial_state(&self, m: &Measurement, r: &Reference, x0: &mut [f64]) {
        match self.start {
            // w(0) = -e'(0)  =>  v(0) = 0
            FilterStart::ZeroOutput => {
                for i in 0..self.k_v.len() {
                    x0[i] = -(m.qd[i] - r.qd_d[i]);
                }
            }
            FilterStart::ZeroState => x0.fill(0.0),
        }
    }

    fn signals(&self, m: &Measurement, r: &Reference, x: &[f64], out: &mut Signals) {
        for i in 0..self.k_v.len() {
            let e = m.q[i] - r.q_d[i];
            let ed = m.qd[i] - r.qd_d[i];
            // v = w + e'
            out.v[i] = x[i] + ed;
            // f1 = q''_d - K_v e' - K_p e,  f2 = q' - v,  f3 = 0
            out.f1[i] = r.qdd_d[i] - self.k_v[i] * ed - self.k_p[i] * e;
            out.f2[i] = m.qd[i] - out.v[i];
            out.f3[i] = 0.0;
        }
    }

    fn state_derivative(&self, m: &Measurement, r: &Reference, x: &[f64], dx: &mut [f64]) {
        for i in 0..self.k_v.len() {
            let e = m.q[i] - r.q_d[i];
            let ed = m.qd[i] - r.qd_d[i];
            // w' = -lambda w - (lambda - K_v) e' + K_p e
            dx[i] = -self.lambda_ * x[i] - (self.lambda_ - self.k_v[i]) * ed + self.k_p[i] * e;
        }
    }

    fn k_d(&self) -> &[f64] {
        &self.zeros
    }

    fn is_adaptive(&self) -> bool {
        true
    }
}
