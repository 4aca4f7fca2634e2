//! Composite adaptation (KCO89 eq. 4.6, Slotine & Li 1987b): the tracking output `v` and the
//! prediction error of the filtered dynamics drive the estimate, with a least-squares gain `P`:
//! `theta^' = -P [Phi^T v + W^T eps]`, `P' = -P W^T W P`, `eps = W theta^ - tau_f`.
//!
//! # Block
//!
//! * Inputs: `Phi(q, q', f1, f2)` and `v` of any adaptive controller; the momentum regressor
//!   `Y_p(q, q')` (`H q' = Y_p theta`), the regressor `Y_g(q, q')` of `G - C^T q' + F` and the
//!   applied torque `tau` ([`AdaptationLaw::needs_filter_inputs`] is true).
//! * Output: `theta^` (clamped into the projection box when one is set).
//! * State (`p + p^2 + n p + n`, in this order): `theta^` (p); `P` (p x p, column-major);
//!   `Z` (n x p, column-major), the acceleration-free part of the filtered regressor; `tau_f` (n).
//! * Update law:
//!
//!   ```text
//!   W       = omega Y_p + Z                                  (filtered regressor, no acceleration)
//!   eps     = W theta^ - tau_f                               (prediction error)
//!   theta^' = -P [Phi^T v + W^T eps]                         (then the Robust modifications, gain P)
//!   P'      = lambda_f P [trace P < p_max]  -  P W^T W P [trace P > p_min]
//!   Z'      = -omega Z + omega (Y_g - omega Y_p)
//!   tau_f'  = -omega tau_f + omega tau
//!   ```
//!
//! * At `t = 0`: [`AdaptationLaw::initial_state`] gives `theta^(0) = theta0`, `P(0) = P0`,
//!   `Z = 0`, `tau_f = 0`; [`AdaptationLaw::initialise_filters`] then sets `Z(0) = -omega Y_p(0)`
//!   from the first measurement, which makes `W theta = tau_f` exact from the start. Without it
//!   the identity error is `omega Y_p(0) theta e^(-omega t)` (zero when the arm starts at rest).
//!   In sampled use the filters advance with the held inputs over each period.
//!
//! # Math
//!
//! The filtered torque `tau_f = omega/(p+omega) tau` of `tau = H q'' + C q' + G + F` needs no
//! acceleration. With `a = Y_p theta = H q'` and `b = Y_g theta = G - C^T q' + F`,
//! `H' = C + C^T` gives `tau = a' + b`. Let `u = W theta - tau_f = omega a + Z theta - tau_f`;
//! for constant `theta`
//!
//! ```text
//! u' = omega a' + Z' theta - tau_f'
//!    = omega a' - omega Z theta + omega b - omega^2 a + omega tau_f - omega (a' + b)
//!    = -omega (omega a + Z theta - tau_f) = -omega u
//! u(0) = omega Y_p(0) theta + Z(0) theta - tau_f(0) = 0   for Z(0) = -omega Y_p(0), tau_f(0) = 0
//! ```
//!
//! so `u = 0` for all `t`: `tau_f = W theta` and `eps = W theta~` (`theta~ = theta^ - theta`).
//! With `V1 = theta~^T P^-1 theta~ / 2` and `(P^-1)' = W^T W - lambda_f P^-1`,
//! `V1' = -theta~^T Phi^T v - |eps|^2 / 2 - lambda_f V1 <= -theta~^T Phi^T v` (H1 passive).
//!
//! **Bounds on `P` (choice).** Forgetting (`lambda_f > 0`) keeps the gain alive but lets `P` grow
//! without excitation; the project stops each term of the `P` update at a bound rather than
//! resetting `P` (a reset is a discrete event the continuous-time block cannot express): the
//! forgetting term is off while `trace P >= p_max`, the covariance decrease off while
//! `trace P <= p_min`, so `trace P` stays within `[p_min, p_max]` up to one integration step
//! (trace = sum of eigenvalues of the SPD `P`, cheap and a bound on the largest). The dead zone of
//! [`Robust`] freezes `P` as well as `theta^`.
//!
//! # References
//!
//! Slotine & Li 1987b, "Composite adaptive control of robot manipulators"; Kelly, Carelli &
//! Ortega 1989, eq. 4.6 and Proposition 7 (SPEC.md's reading of the illegible eq. 4.6c);
//! Slotine & Li 1991, ch. 8.8 (bounded-gain forgetting).

use nalgebra::DMatrix;

use crate::adaptation::{check_adaptation_inputs, AdaptationInputs, AdaptationLaw};
use crate::checks::{self, Sign};
use crate::error::ControlError;
use crate::gain_matrix::GainMatrix;
use crate::robust::Robust;

/// The composite law of Slotine & Li 1987b with the acceleration-free filtered regressor.
#[derive(Clone, Debug)]
pub struct Composite {
    n: usize,
    p: usize,
    omega: f64,
    p0: DMatrix<f64>,
    forgetting: f64,
    p_min: f64,
    p_max: f64,
    robust: Robust,
    w: DMatrix<f64>,
    wp: DMatrix<f64>,
    eps: Vec<f64>,
    g: Vec<f64>,
    direction: Vec<f64>,
    gained: Vec<f64>,
}

impl Composite {
    /// The law for an `n`-joint arm with initial gain `P(0) = p0` (`p x p`, SPD) and filter
    /// bandwidth `omega` (rad/s); no forgetting, no bounds on `P`.
    ///
    /// # Errors
    ///
    /// [`ControlError::BadOption`] naming `omega` unless finite and `> 0`, or `n` if zero.
    pub fn new(n: usize, p0: GainMatrix, omega: f64) -> Result<Self, ControlError> {
        if n == 0 {
            return Err(ControlError::BadOption { name: "n".into(), value: "0".into(), allowed: "at least one joint".into() });
        }
        let omega = checks::scalar("omega", omega, Sign::Positive)?;
        let p = p0.dim();
        Ok(Composite {
            n,
            p,
            omega,
            p0: p0.to_matrix(),
            forgetting: 0.0,
            p_min: 0.0,
            p_max: f64::INFINITY,
            robust: Robust::new(),
            w: DMatrix::zeros(n, p),
            wp: DMatrix::zeros(n, p),
            eps: vec![0.0; n],
            g: vec![0.0; p],
            direction: vec![0.0; p],
            gained: vec![0.0; p],
        })
    }

    /// The same law with forgetting factor `lambda_f`: `P' = lambda_f P - P W^T W P`.
    ///
    /// # Errors
    ///
    /// [`ControlError::BadOption`] naming `lambda_f` unless finite and `>= 0`.
    pub fn with_forgetting(mut self, lambda_f: f64) -> Result<Self, ControlError> {
        self.forgetting = checks::scalar("lambda_f", lambda_f, Sign::NonNegative)?;
        Ok(self)
    }

    /// The same law with the `P` update stopped at `trace P <= p_min` (no further decrease) and
    /// `trace P >= p_max` (no further forgetting); `p_max` may be infinite.
    ///
    /// # Errors
    ///
    /// [`ControlError::BadOption`] naming `p_min` unless finite and `>= 0`, or `p_max` unless
    /// `p_max > p_min` (NaN is refused).
    pub fn with_p_bounds(mut self, p_min: f64, p_max: f64) -> Result<Self, ControlError> {
        let p_min = checks::scalar("p_min", p_min, Sign::NonNegative)?;
        if p_max.is_nan() || p_max <= p_min {
            return Err(ControlError::BadOption { name: "p_max".into(), value: format!("{p_max}"), allowed: format!("p_max > p_min = {p_min}") });
        }
        self.p_min = p_min;
        self.p_max = p_max;
        Ok(self)
    }

    /// The same law with robust modifications (leakage through the current `P`).
    ///
    /// # Errors
    ///
    /// As [`Robust::check`] against `p`.
    pub fn with_robust(mut self, robust: Robust) -> Result<Self, ControlError> {
        robust.check(self.p)?;
        self.robust = robust;
        Ok(self)
    }

    /// The filter bandwidth `omega`.
    pub fn omega(&self) -> f64 {
        self.omega
    }

    fn offsets(&self) -> (usize, usize, usize) {
        let op = self.p;
        let oz = op + self.p * self.p;
        let ot = oz + self.n * self.p;
        (op, oz, ot)
    }

    /// `P` from the state `x`, into `out` (p x p).
    pub fn covariance(&self, x: &[f64], out: &mut DMatrix<f64>) {
        let (op, _, _) = self.offsets();
        out.as_mut_slice().copy_from_slice(&x[op..op + self.p * self.p]);
    }

    /// `W = omega Y_p + Z` from the state `x` and `Y_p`, into `out` (n x p).
    pub fn filtered_regressor(&self, x: &[f64], y_p: &DMatrix<f64>, out: &mut DMatrix<f64>) {
        let (_, oz, _) = self.offsets();
        for (k, o) in out.as_mut_slice().iter_mut().enumerate() {
            *o = self.omega * y_p.as_slice()[k] + x[oz + k];
        }
    }

    /// `tau_f`, the filtered torque, from the state `x`.
    pub fn filtered_torque<'a>(&self, x: &'a [f64]) -> &'a [f64] {
        let (_, _, ot) = self.offsets();
        &x[ot..ot + self.n]
    }
}

impl AdaptationLaw for Composite {
    fn name(&self) -> &str {
        "composite"
    }

    fn num_parameters(&self) -> usize {
        self.p
    }

    fn state_dim(&self) -> usize {
        self.p + self.p * self.p + self.n * self.p + self.n
    }

    fn initial_state(&self, theta0: &[f64], x0: &mut [f64]) {
        let (op, oz, _) = self.offsets();
        x0[..op].copy_from_slice(theta0);
        x0[op..oz].copy_from_slice(self.p0.as_slice());
        x0[oz..].fill(0.0);
    }

    fn initialise_filters(&self, inputs: &AdaptationInputs, x0: &mut [f64]) {
        let (_, oz, ot) = self.offsets();
        // Z(0) = -omega Y_p(0),  tau_f(0) = 0
        for (k, z) in x0[oz..ot].iter_mut().enumerate() {
            *z = -self.omega * inputs.y_p.as_slice()[k];
        }
        x0[ot..].fill(0.0);
    }

    fn needs_filter_inputs(&self) -> bool {
        true
    }

    fn check_inputs(&self, inputs: &AdaptationInputs) -> Result<(), ControlError> {
        check_adaptation_inputs(self.p, true, inputs)?;
        if inputs.phi.nrows() != self.n {
            return Err(ControlError::Shape {
                argument: "phi".into(),
                expected: format!("({}, {})", self.n, self.p),
                actual: format!("({}, {})", inputs.phi.nrows(), inputs.phi.ncols()),
            });
        }
        Ok(())
    }

    fn theta_hat(&self, x: &[f64], _inputs: &AdaptationInputs, theta_hat: &mut [f64]) {
        theta_hat.copy_from_slice(&x[..self.p]);
        self.robust.clamp(theta_hat);
    }

    fn state_derivative(&mut self, x: &[f64], inputs: &AdaptationInputs, dx: &mut [f64]) {
        let (n, p, omega) = (self.n, self.p, self.omega);
        assert!(
            inputs.phi.ncols() == p && inputs.y_p.shape() == (n, p) && inputs.y_g.shape() == (n, p) && inputs.tau.len() == n,
            "composite law (n = {n}, p = {p}) given Phi {:?}, Y_p {:?}, Y_g {:?}, tau ({},)",
            inputs.phi.shape(),
            inputs.y_p.shape(),
            inputs.y_g.shape(),
            inputs.tau.len()
        );
        let (op, oz, ot) = self.offsets();
        let theta = &x[..op];
        let pm = &x[op..oz];
        let z = &x[oz..ot];
        let tau_f = &x[ot..];
        let (yp, yg) = (inputs.y_p.as_slice(), inputs.y_g.as_slice());

        // W = omega Y_p + Z
        for (k, w) in self.w.as_mut_slice().iter_mut().enumerate() {
            *w = omega * yp[k] + z[k];
        }
        // eps = W theta^ - tau_f
        for i in 0..n {
            let mut acc = -tau_f[i];
            for j in 0..p {
                acc += self.w[(i, j)] * theta[j];
            }
            self.eps[i] = acc;
        }
        // g = Phi^T v + W^T eps
        for j in 0..p {
            self.g[j] = checks::dot(inputs.phi.column(j).as_slice(), inputs.v) + checks::dot(self.w.column(j).as_slice(), &self.eps);
        }
        // theta^' = -P g
        for a in 0..p {
            let mut acc = 0.0;
            for b in 0..p {
                acc += pm[a + b * p] * self.g[b];
            }
            dx[a] = -acc;
        }
        // Z' = -omega Z + omega (Y_g - omega Y_p),  tau_f' = -omega tau_f + omega tau
        for k in 0..n * p {
            dx[oz + k] = -omega * z[k] + omega * (yg[k] - omega * yp[k]);
        }
        for i in 0..n {
            dx[ot + i] = -omega * tau_f[i] + omega * inputs.tau[i];
        }
        // robust modifications of theta^', leakage through P
        let (dtheta, dpz) = dx.split_at_mut(op);
        let adapting = self.robust.modify(
            theta,
            inputs.v,
            |d, out| {
                for a in 0..p {
                    out[a] = (0..p).map(|b| pm[a + b * p] * d[b]).sum();
                }
            },
            &mut self.direction,
            &mut self.gained,
            dtheta,
        );
        let dp = &mut dpz[..p * p];
        if !adapting {
            dp.fill(0.0);
            return;
        }
        // P' = lambda_f P [trace P < p_max] - (W P)^T (W P) [trace P > p_min]
        let trace: f64 = (0..p).map(|a| pm[a + a * p]).sum();
        let forget = if trace < self.p_max { self.forgetting } else { 0.0 };
        let shrink = trace > self.p_min;
        if shrink {
            for i in 0..n {
                for b in 0..p {
                    let mut acc = 0.0;
                    for k in 0..p {
                        acc += self.w[(i, k)] * pm[k + b * p];
                    }
                    self.wp[(i, b)] = acc;
                }
            }
        }
        for b in 0..p {
            for a in 0..p {
                let mut d = forget * pm[a + b * p];
                if shrink {
                    d -= checks::dot(self.wp.column(a).as_slice(), self.wp.column(b).as_slice());
                }
                dp[a + b * p] = d;
            }
        }
    }
}
