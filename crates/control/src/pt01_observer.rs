//! The velocity observer of Pagilla & Tomizuka 2001, generalised to `n` joints: a second-order
//! observer driven by the desired acceleration instead of the (unknown) dynamics.
//!
//! # Block
//!
//! * Inputs: measured positions `x1 = q`, desired acceleration `x_d''`.
//! * Output: `qd_hat = x2^`.
//! * State: `(x1^, x2^)` (2n long).
//! * Update law, with `z = x1 - x1^`:
//!   `x1^' = x2^ + L1 z`,   `x2^' = x_d'' + L2 z`.
//! * At `t = 0`: `x1^ = x1(0)`, `x2^ = 0` by default (the arm at rest), or `x2^ = x2_0` given.
//!   Sampled (PT01's 4 ms case): advanced once per sample by forward Euler over `T`,
//!   stable while the eigenvalues of `1 + T [[-L1, 1], [-L2, 0]]` lie inside the unit circle
//!   (for `L1 = 150`, `L2 = 5625`: double pole at `1 - 75 T`, so `T < 2/75 s`).
//!
//! # Math
//!
//! Observer errors `e~1 = x1^ - x1`, `e~2 = x2^ - x2`:
//!
//! ```text
//! [e~1; e~2]' = [[-L1, 1], [-L2, 0]] [e~1; e~2] + [0; x_d'' - q'']
//! ```
//!
//! one stable linear system per joint (the `n` joints do not couple in the observer: the gains are
//! diagonal and the only coupling is through the input), with characteristic polynomial
//! `s^2 + L1 s + L2`, Hurwitz for `L1, L2 > 0` (`L2 = L1^2 / 4` places a double pole at `-L1/2`),
//! driven by the acceleration tracking error `u = x_d'' - q''`. Along the closed loop of
//! [`crate::Pt01Controller`] that input is bounded by the bounded position error `e_A` and the
//! estimation and parameter errors, and PT01's Lyapunov function (tracking, observer and parameter
//! errors together; PT01 write it for an `n`-joint arm, with scalar bounds on `H`, `C` and the
//! regressor) gives semi-global asymptotic stability: for any ball of initial errors, large
//! enough `L1, L2` and gains make the origin attract it.
//!
//! # Transient bound
//!
//! With real observer poles (`L1^2 >= 4 L2`) and `x1^(0) = x1(0)`, the velocity-estimation
//! error of each joint is the input and the initial error through one kernel
//! `h(t)` (the impulse response of `E~2(s) / U(s) = (s + L1) / (s^2 + L1 s + L2)`):
//!
//! ```text
//! e~2(t) = h(t) e~2(0) + int_0^t h(t - s) u(s) ds,       u = x_d'' - q''
//! h(t) = (p2 e^{-p1 t} - p1 e^{-p2 t}) / (p2 - p1)        (p1, p2 the observer poles; (1 + L1 t/2) e^{-L1 t/2}
//!                                                          for L2 = L1^2/4), 1 = h(0) >= h(t) > 0
//! |e~2(t)| <= h(t) |e~2(0)| + (L1 / L2) sup_[0,t] |q'' - x_d''|           (int_0^inf h = L1 / L2)
//! ```
//!
//! so a wrong initial estimate is forgotten with the kernel `h` (for PT01's `L1 = 150`,
//! `L2 = 5625`: below 1 % of `e~2(0)` after 0.1 s) and what remains is `L1 / L2 = 1/37.5 s` times
//! the acceleration error. The bounded error is what keeps that acceleration error bounded a
//! priori: the position-error part of PT01's torque, `(K_p + a K_v) e_A`, stays below
//! `K_p + a K_v` per joint however large `e` is, where the plain error `e` would feed
//! `(K_p + a K_v) |e|` into the acceleration and through it into the observer. Sampled by forward
//! Euler (`M = I + T [[-L1, 1], [-L2, 0]]`), the same holds with the kernel `h_k = [M^k]_22`, whose
//! sum `T sum_k h_k` is again `L1 / L2`, plus the encoder error through
//! `T (L1 [M^k]_21 + L2 [M^k]_22)` and the plant's motion within a sample
//! (`crates/sim/tests/pt01.rs` checks this bound sample by sample).
//!
//! # References
//!
//! Pagilla & Tomizuka 2001, section 3 (observer), Theorem 1; SPEC.md section 4 (the project's
//! reconstruction).

use crate::checks::{self, Sign};
use crate::error::ControlError;
use crate::observer::{Observer, ObserverInputs};

/// The PT01 observer `x1^' = x2^ + L1 z`, `x2^' = x_d'' + L2 z`, `z = x1 - x1^`.
#[derive(Clone, Debug, PartialEq)]
pub struct Pt01Observer {
    l1: Vec<f64>,
    l2: Vec<f64>,
    x2_0: Vec<f64>,
}

impl Pt01Observer {
    /// The observer with per-joint gains `L1`, `L2` (both > 0); `x2^(0) = 0`.
    ///
    /// # Errors
    ///
    /// [`ControlError::BadOption`] naming `l1[i]` or `l2[i]`; [`ControlError::Shape`] if the lengths
    /// differ.
    pub fn new(l1: &[f64], l2: &[f64]) -> Result<Self, ControlError> {
        let l1 = checks::vector("l1", l1, None, Sign::Positive)?;
        let l2 = checks::vector("l2", l2, Some(l1.len()), Sign::Positive)?;
        let n = l1.len();
        Ok(Pt01Observer { l1, l2, x2_0: vec![0.0; n] })
    }

    /// The same observer started from `x2^(0) = x2_0` (e.g. a deliberately wrong initial
    /// velocity estimate, to show the transient).
    ///
    /// # Errors
    ///
    /// [`ControlError::Shape`] or [`ControlError::BadOption`] naming `x2_0`.
    pub fn with_initial_velocity(mut self, x2_0: &[f64]) -> Result<Self, ControlError> {
        self.x2_0 = checks::vector("x2_0", x2_0, Some(self.l1.len()), Sign::Finite)?;
        Ok(self)
    }
}

impl Observer for Pt01Observer {
    fn name(&self) -> &str {
        "pt01"
    }
    fn dof(&self) -> usize {
        self.l1.len()
    }
    fn state_dim(&self) -> usize {
        2 * self.l1.len()
    }
    fn initial_state(&self, q0: &[f64], x0: &mut [f64]) {
        let n = self.l1.len();
        x0[..n].copy_from_slice(q0);
        x0[n..].copy_from_slice(&self.x2_0);
    }
    fn estimate(&self, x: &[f64], _inputs: &ObserverInputs, qd_hat: &mut [f64]) {
        let n = self.l1.len();
        qd_hat.copy_from_slice(&x[n..2 * n]);
    }
    fn state_derivative(&self, x: &[f64], inputs: &ObserverInputs, dx: &mut [f64]) {
        let n = self.l1.len();
        for i in 0..n {
            // z = x1 - x1^;  x1^' = x2^ + L1 z;  x2^' = x_d'' + L2 z
            let z = inputs.q[i] - x[i];
            dx[i] = x[n + i] + self.l1[i] * z;
            dx[n + i] = inputs.reference.qdd_d[i] + self.l2[i] * z;
        }
    }
}
