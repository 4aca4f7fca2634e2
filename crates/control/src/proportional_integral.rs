//! The proportional plus integral adaptation law (KCO89 eq. 4.5):
//! `theta^(t) = -K_I int_0^t Phi^T v - K Phi^T v + theta^(0)`.
//!
//! # Block
//!
//! * Inputs: `Phi(q, q', f1, f2)` (n x p) and the passivity output `v` of any adaptive controller.
//! * Output: `theta^ = theta_i - K Phi^T v` (p): it depends on the current `Phi^T v`, not only on
//!   the state.
//! * State: the integral part `theta_i = theta^(0) - K_I int_0^t Phi^T v` (p).
//! * Update law: `theta_i' = -K_I Phi^T v`, then the [`Robust`] modifications (leakage through
//!   `K_I`; projection on `theta_i`, and the output's `theta_i` clamped into the box, so that the
//!   proportional term may still take `theta^` outside it).
//! * At `t = 0`: `theta_i(0) = theta^(0)`, so `theta^(0+) = theta^(0) - K Phi^T v(0)`. In sampled
//!   use the proportional term uses the sample's `Phi`, `v`.
//!
//! # Math
//!
//! ```text
//! <-v, Phi theta~>_T = [ (theta_i - theta)^T K_I^-1 (theta_i - theta) / 2 ]_0^T + int_0^T (Phi^T v)^T K (Phi^T v)
//!                    >= -beta1                                                     (Proposition 6)
//! ```
//!
//! `K_I` and `K` are symmetric positive definite (diagonal or full); `K = 0` is the
//! [`crate::Gradient`] law.
//!
//! # References
//!
//! Kelly, Carelli & Ortega 1989, eq. 4.5 and Proposition 6; Landau 1979.

use crate::adaptation::{AdaptationInputs, AdaptationLaw};
use crate::checks::phi_transpose_times;
use crate::error::ControlError;
use crate::gain_matrix::GainMatrix;
use crate::robust::Robust;

/// The proportional + integral law `theta^ = -K_I int Phi^T v - K Phi^T v + theta^(0)`.
#[derive(Clone, Debug)]
pub struct ProportionalIntegral {
    k_i: GainMatrix,
    k: GainMatrix,
    robust: Robust,
    direction: Vec<f64>,
    gained: Vec<f64>,
}

impl ProportionalIntegral {
    /// The law with integral gain `k_i` and proportional gain `k` (both `p x p`).
    ///
    /// # Errors
    ///
    /// [`ControlError::Shape`] naming `k` if its size differs from `k_i`'s.
    pub fn new(k_i: GainMatrix, k: GainMatrix) -> Result<Self, ControlError> {
        let p = k_i.dim();
        if k.dim() != p {
            return Err(ControlError::Shape { argument: "k".into(), expected: format!("({p}, {p})"), actual: format!("({0}, {0})", k.dim()) });
        }
        Ok(ProportionalIntegral { k_i, k, robust: Robust::new(), direction: vec![0.0; p], gained: vec![0.0; p] })
    }

    /// The law with `K_I = diag(k_i)`, `K = diag(k)`.
    ///
    /// # Errors
    ///
    /// [`ControlError::BadOption`] naming `k_i[j]` or `k[j]` for an entry that is not finite and
    /// `> 0`; [`ControlError::Shape`] if the lengths differ.
    pub fn diagonal(k_i: &[f64], k: &[f64]) -> Result<Self, ControlError> {
        ProportionalIntegral::new(GainMatrix::diagonal("k_i", k_i)?, GainMatrix::diagonal("k", k)?)
    }

    /// The same law with robust modifications.
    ///
    /// # Errors
    ///
    /// As [`Robust::check`] against `p`.
    pub fn with_robust(mut self, robust: Robust) -> Result<Self, ControlError> {
        robust.check(self.k_i.dim())?;
        self.robust = robust;
        Ok(self)
    }

    /// `K_I`.
    pub fn k_i(&self) -> &GainMatrix {
        &self.k_i
    }

    /// `K`.
    pub fn k(&self) -> &GainMatrix {
        &self.k
    }
}

impl AdaptationLaw for ProportionalIntegral {
    fn name(&self) -> &str {
        "proportional_integral"
    }

    fn num_parameters(&self) -> usize {
        self.k_i.dim()
    }

    fn state_dim(&self) -> usize {
        self.k_i.dim()
    }

    fn initial_state(&self, theta0: &[f64], x0: &mut [f64]) {
        x0.copy_from_slice(theta0);
    }

    fn needs_filter_inputs(&self) -> bool {
        false
    }

    fn theta_hat(&self, x: &[f64], inputs: &AdaptationInputs, theta_hat: &mut [f64]) {
        assert_eq!(inputs.phi.ncols(), self.k_i.dim(), "Phi has {} columns; the PI law has p = {}", inputs.phi.ncols(), self.k_i.dim());
        // theta^ = theta_i - K Phi^T v
        phi_transpose_times(inputs.phi, inputs.v, theta_hat);
        self.k.apply_in_place(theta_hat);
        for (j, th) in theta_hat.iter_mut().enumerate() {
            *th = self.robust.clamp_component(j, x[j]) - *th;
        }
    }

    fn state_derivative(&mut self, x: &[f64], inputs: &AdaptationInputs, dx: &mut [f64]) {
        assert_eq!(inputs.phi.ncols(), self.k_i.dim(), "Phi has {} columns; the PI law has p = {}", inputs.phi.ncols(), self.k_i.dim());
        // theta_i' = -K_I Phi^T v
        phi_transpose_times(inputs.phi, inputs.v, dx);
        self.k_i.apply_in_place(dx);
        dx.iter_mut().for_each(|d| *d = -*d);
        let k_i = &self.k_i;
        self.robust.modify(
            x,
            inputs.v,
            |d, out| {
                out.copy_from_slice(d);
                k_i.apply_in_place(out);
            },
            &mut self.direction,
            &mut self.gained,
            dx,
        );
    }
}
