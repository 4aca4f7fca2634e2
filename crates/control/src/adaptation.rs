//! The adaptation-law interface: the operator `H1: -v -> Phi theta~` of KCO89's feedback loop.
//!
//! A law sees only `Phi` and `v` (and, for composite adaptation, the acceleration-free pieces of
//! the filtered regressor and the applied torque), never the controller, so every law works with
//! every adaptive controller. Robust modifications (sigma, switching sigma, e-modification,
//! projection, dead zone) act on any law's update.
//!
//! # References
//!
//! Kelly, Carelli & Ortega 1989, section 3 (Theorem 3) and eqs. 4.5-4.6.

use nalgebra::DMatrix;

use crate::error::ControlError;

/// What a law is driven by at one instant.
#[derive(Clone, Copy, Debug)]
pub struct AdaptationInputs<'a> {
    /// Time (s).
    pub t: f64,
    /// `Phi(q, q', f1, f2)` (n x p).
    pub phi: &'a DMatrix<f64>,
    /// The passivity output `v` (n).
    pub v: &'a [f64],
    /// The momentum regressor `Y_p(q, q')` (n x p); filled only when
    /// [`AdaptationLaw::needs_filter_inputs`] is true.
    pub y_p: &'a DMatrix<f64>,
    /// The regressor of `G - C^T q' + F` (n x p); as `y_p`.
    pub y_g: &'a DMatrix<f64>,
    /// The torque applied to the arm (n); as `y_p`.
    pub tau: &'a [f64],
}

/// A parameter update law with its own state (estimates, and whatever else it integrates).
///
/// No method may allocate; scratch space is part of the law, made at construction.
pub trait AdaptationLaw: Send + Sync + std::fmt::Debug {
    /// A short name (`"gradient"`, ...).
    fn name(&self) -> &str;

    /// Number of parameters `p` it estimates.
    fn num_parameters(&self) -> usize;

    /// Length of its state.
    fn state_dim(&self) -> usize;

    /// The state at `t = 0` from the initial estimate `theta0`.
    fn initial_state(&self, theta0: &[f64], x0: &mut [f64]);

    /// Whether the law needs `y_p`, `y_g` and `tau` (composite adaptation).
    fn needs_filter_inputs(&self) -> bool;

    /// The estimate `theta^` used in the torque at this instant (for proportional + integral laws it
    /// depends on the current `Phi^T v`, not only on the state).
    fn theta_hat(&self, x: &[f64], inputs: &AdaptationInputs, theta_hat: &mut [f64]);

    /// The state derivative `x'`.
    fn state_derivative(&mut self, x: &[f64], inputs: &AdaptationInputs, dx: &mut [f64]);

    /// Completes the state at `t = 0` from the first inputs; call it once, after
    /// [`AdaptationLaw::initial_state`], with `y_p`, `y_g` and `tau` filled when
    /// [`AdaptationLaw::needs_filter_inputs`] is true. A law that filters the motion (composite
    /// adaptation) starts its filters here so that the filtered identity holds from `t = 0`
    /// (`Z(0) = -omega Y_p(0)`); the default does nothing.
    fn initialise_filters(&self, _inputs: &AdaptationInputs, _x0: &mut [f64]) {}

    /// Checks once, before a run, that `inputs` fits the law: `phi` has `p = num_parameters()`
    /// columns, `v` one entry per row of `phi`, and, when [`AdaptationLaw::needs_filter_inputs`]
    /// is true, `y_p` and `y_g` the shape of `phi` and `tau` one entry per row. The per-call
    /// methods only assert this.
    ///
    /// # Errors
    ///
    /// [`ControlError::Shape`] naming the first argument that does not fit.
    fn check_inputs(&self, inputs: &AdaptationInputs) -> Result<(), ControlError> {
        check_adaptation_inputs(self.num_parameters(), self.needs_filter_inputs(), inputs)
    }
}

/// The shape checks of [`AdaptationLaw::check_inputs`] for a law with `p` parameters.
///
/// # Errors
///
/// [`ControlError::Shape`] naming `phi`, `v`, `y_p`, `y_g` or `tau`.
pub fn check_adaptation_inputs(p: usize, filters: bool, inputs: &AdaptationInputs) -> Result<(), ControlError> {
    let n = inputs.phi.nrows();
    let shape = |argument: &str, m: &DMatrix<f64>, rows: usize| -> Result<(), ControlError> {
        if m.nrows() != rows || m.ncols() != p {
            return Err(ControlError::Shape {
                argument: argument.to_string(),
                expected: format!("({rows}, {p})"),
                actual: format!("({}, {})", m.nrows(), m.ncols()),
            });
        }
        Ok(())
    };
    shape("phi", inputs.phi, n)?;
    crate::checks::length("v", inputs.v.len(), n)?;
    if filters {
        shape("y_p", inputs.y_p, n)?;
        shape("y_g", inputs.y_g, n)?;
        crate::checks::length("tau", inputs.tau.len(), n)?;
    }
    Ok(())
}
