//! The gradient (integral) adaptation law `theta^' = -Gamma Phi^T v`.
//!
//! # Block
//!
//! * Inputs: `Phi(q, q', f1, f2)` (n x p) and the passivity output `v` of any adaptive controller.
//! * Output: `theta^` (p), the state itself (clamped into the projection box when one is set).
//! * State: `theta^` (p).
//! * Update law: `theta^' = -Gamma Phi^T v`, then the [`Robust`] modifications.
//! * At `t = 0`: `theta^(0) = theta0`. In sampled use the estimate advances with the held `Phi`,
//!   `v` over each period.
//!
//! # Math
//!
//! ```text
//! theta~ = theta^ - theta:  <-v, Phi theta~>_T = theta~(T)^T Gamma^-1 theta~(T) / 2 - theta~(0)^T Gamma^-1 theta~(0) / 2
//!                           >= -beta1,  beta1 = theta~(0)^T Gamma^-1 theta~(0) / 2     (H1 passive)
//! ```
//!
//! `Gamma` is symmetric positive definite, diagonal or full.
//!
//! # References
//!
//! Slotine & Li 1987; Sadegh & Horowitz 1987; Kelly, Carelli & Ortega 1989, section 3 and eq. 4.5
//! with `K = 0`.

use nalgebra::DMatrix;

use crate::adaptation::{AdaptationInputs, AdaptationLaw};
use crate::checks::{dot, phi_transpose_times};
use crate::error::ControlError;
use crate::gain_matrix::GainMatrix;
use crate::robust::Robust;

/// The gradient law `theta^' = -Gamma Phi^T v`.
#[derive(Clone, Debug)]
pub struct Gradient {
    gamma: GainMatrix,
    robust: Robust,
    direction: Vec<f64>,
    gained: Vec<f64>,
}

impl Gradient {
    /// The law with gain `gamma` (`p x p`, symmetric positive definite).
    pub fn new(gamma: GainMatrix) -> Self {
        let p = gamma.dim();
        Gradient { gamma, robust: Robust::new(), direction: vec![0.0; p], gained: vec![0.0; p] }
    }

    /// The law with `Gamma = diag(gamma)`.
    ///
    /// # Errors
    ///
    /// [`ControlError::BadOption`] naming `gamma[j]` for an entry that is not finite and `> 0`.
    pub fn diagonal(gamma: &[f64]) -> Result<Self, ControlError> {
        Ok(Gradient::new(GainMatrix::diagonal("gamma", gamma)?))
    }

    /// The law with a full symmetric positive definite `Gamma`.
    ///
    /// # Errors
    ///
    /// As [`GainMatrix::full`], naming `gamma`.
    pub fn matrix(gamma: DMatrix<f64>) -> Result<Self, ControlError> {
        Ok(Gradient::new(GainMatrix::full("gamma", gamma)?))
    }

    /// The same law with robust modifications.
    ///
    /// # Errors
    ///
    /// As [`Robust::check`] against `p`.
    pub fn with_robust(mut self, robust: Robust) -> Result<Self, ControlError> {
        robust.check(self.gamma.dim())?;
        self.robust = robust;
        Ok(self)
    }

    /// `Gamma`.
    pub fn gamma(&self) -> &GainMatrix {
        &self.gamma
    }

    /// The robust modifications.
    pub fn robust(&self) -> &Robust {
        &self.robust
    }
}

impl AdaptationLaw for Gradient {
    fn name(&self) -> &str {
        "gradient"
    }

    fn num_parameters(&self) -> usize {
        self.gamma.dim()
    }

    fn state_dim(&self) -> usize {
        self.gamma.dim()
    }

    fn initial_state(&self, theta0: &[f64], x0: &mut [f64]) {
        x0.copy_from_slice(theta0);
    }

    fn needs_filter_inputs(&self) -> bool {
        false
    }

    fn theta_hat(&self, x: &[f64], _inputs: &AdaptationInputs, theta_hat: &mut [f64]) {
        theta_hat.copy_from_slice(x);
        self.robust.clamp(theta_hat);
    }

    fn state_derivative(&mut self, x: &[f64], inputs: &AdaptationInputs, dx: &mut [f64]) {
        assert_eq!(inputs.phi.ncols(), self.gamma.dim(), "Phi has {} columns; the gradient law has p = {}", inputs.phi.ncols(), self.gamma.dim());
        // theta^' = -Gamma Phi^T v
        let n = inputs.v.len();
        let phi = inputs.phi.as_slice();
        match &self.gamma {
            GainMatrix::Diagonal(d) => {
                for (j, (o, g)) in dx.iter_mut().zip(d).enumerate() {
                    *o = -g * dot(&phi[j * n..(j + 1) * n], inputs.v);
                }
            }
            GainMatrix::Full { .. } => {
                phi_transpose_times(inputs.phi, inputs.v, dx);
                self.gamma.apply_in_place(dx);
                dx.iter_mut().for_each(|d| *d = -*d);
            }
        }
        if self.robust.is_none() {
            return;
        }
        // robust modifications, leakage through the same Gamma
        let gamma = &self.gamma;
        self.robust.modify(
            x,
            inputs.v,
            |d, out| {
                out.copy_from_slice(d);
                gamma.apply_in_place(out);
            },
            &mut self.direction,
            &mut self.gained,
            dx,
        );
    }
}
