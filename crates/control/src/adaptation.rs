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
}
