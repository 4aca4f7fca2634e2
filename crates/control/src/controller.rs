//! The controller interface of the KCO89 structure, and the torque it produces.
//!
//! A controller supplies the three signals `f1, f2, f3` of KCO89 eq. 3.2 and the gain `K_D`, plus
//! the passivity output `v` that drives an adaptation law (for Slotine-Li `v = s = q' - f2`; for the
//! KCO89 law `v` is its filter output). Error convention: `e = q - q_d` throughout.
//!
//! # Math
//!
//! ```text
//! tau = Phi(q, q', f1, f2) theta^ - K_D f3,     Phi = Y(q, q', f2, f1)
//! error model (KCO89 eq. 3.11):  H (q'' - f1) + C (q' - f2) = Phi theta~ - K_D f3,  theta~ = theta^ - theta
//! ```
//!
//! # References
//!
//! Kelly, Carelli & Ortega 1989, eq. 3.2 and 3.11, Fig. 3.

use adaptarm_dynamics::{Dynamics, Workspace};
use nalgebra::DMatrix;

use crate::error::ControlError;

/// What the controller measures at time `t`: positions and the velocity it is given (measured, or
/// estimated by an observer when only positions are measured).
#[derive(Clone, Copy, Debug)]
pub struct Measurement<'a> {
    /// Time (s).
    pub t: f64,
    /// Joint positions.
    pub q: &'a [f64],
    /// Joint velocities as the controller knows them.
    pub qd: &'a [f64],
}

/// The desired motion at time `t`.
#[derive(Clone, Copy, Debug)]
pub struct Reference<'a> {
    /// `q_d`.
    pub q_d: &'a [f64],
    /// `q'_d`.
    pub qd_d: &'a [f64],
    /// `q''_d`.
    pub qdd_d: &'a [f64],
}

/// The signals a controller produces at one instant; allocated once, `n` long each.
#[derive(Clone, Debug, PartialEq)]
pub struct Signals {
    /// `f1`, the reference acceleration.
    pub f1: Vec<f64>,
    /// `f2`, the reference velocity.
    pub f2: Vec<f64>,
    /// `f3`, the signal multiplied by `-K_D`.
    pub f3: Vec<f64>,
    /// `v`, the passivity output of the error system (input of the adaptation law).
    pub v: Vec<f64>,
}

impl Signals {
    /// Zeroed signals for `n` joints.
    pub fn new(n: usize) -> Self {
        Signals { f1: vec![0.0; n], f2: vec![0.0; n], f3: vec![0.0; n], v: vec![0.0; n] }
    }
}

/// A controller of the KCO89 structure `tau = Phi(q, q', f1, f2) theta^ - K_D f3`.
///
/// Implementations document at the top: inputs, outputs, state, update law, and what happens at
/// `t = 0` in sampled use. A user supplies their own `f1, f2, f3` by implementing this trait.
/// No method may allocate.
pub trait Controller: Send + Sync + std::fmt::Debug {
    /// A short name (`"slotine_li"`, ...).
    fn name(&self) -> &str;

    /// Number of joints.
    fn dof(&self) -> usize;

    /// Length of the controller's own state (filters, integrators); 0 for a static law.
    fn state_dim(&self) -> usize;

    /// The state at `t = 0` given the first measurement and reference.
    fn initial_state(&self, m: &Measurement, r: &Reference, x0: &mut [f64]);

    /// `f1, f2, f3` and `v` at this instant, from the measurement, reference and state.
    fn signals(&self, m: &Measurement, r: &Reference, x: &[f64], out: &mut Signals);

    /// The state derivative `x'`.
    fn state_derivative(&self, m: &Measurement, r: &Reference, x: &[f64], dx: &mut [f64]);

    /// The diagonal of `K_D` (zeros where the structure has `K_D = 0`).
    fn k_d(&self) -> &[f64];

    /// Whether `v` is a passivity output an adaptation law may use (false for computed torque and
    /// PD plus gravity, whose error systems have no such output without acceleration).
    fn is_adaptive(&self) -> bool;

    /// Where `Phi` is evaluated: `false` (the KCO89 structure) at the measurement,
    /// `Phi = Y(q, q', f2, f1)`; `true` (desired compensation) on the desired motion,
    /// `Phi = Y_d = Y(q_d, q'_d, q'_d, q''_d)`, which needs no measured velocity (PT01,
    /// Sadegh & Horowitz 1990). Such a controller sets `f1 = q''_d`, `f2 = q'_d`.
    fn regressor_at_reference(&self) -> bool {
        false
    }
}

/// The point `(q, q')` at which `Phi` is evaluated for controller `c`: the measurement, or the
/// desired motion for a desired-compensation controller.
#[inline]
pub fn regressor_point<'a>(c: &dyn Controller, m: &Measurement<'a>, r: &Reference<'a>) -> (&'a [f64], &'a [f64]) {
    if c.regressor_at_reference() {
        (r.q_d, r.qd_d)
    } else {
        (m.q, m.qd)
    }
}

/// `Phi` of controller `c` into `phi` (n x p): the Slotine-Li regressor `Y(q, q', f2, f1)` at
/// [`regressor_point`] (the measurement, or the desired motion for a desired-compensation
/// controller).
///
/// # Errors
///
/// Any [`adaptarm_dynamics::DynamicsError`] of the regressor.
#[inline]
pub fn kco89_regressor(arm: &dyn Dynamics, ws: &mut Workspace, c: &dyn Controller, m: &Measurement, r: &Reference, s: &Signals, phi: &mut DMatrix<f64>) -> Result<(), ControlError> {
    let (q_phi, qd_phi) = regressor_point(c, m, r);
    arm.regressor(ws, q_phi, qd_phi, &s.f2, &s.f1, phi)?;
    Ok(())
}

/// `tau = Phi theta^ - K_D f3` from a computed `Phi` (n x p, column-major), row by row.
///
/// The lengths are the caller's to check (`theta_hat` p long, `k_d`, `f3`, `tau` n long).
#[inline]
pub fn kco89_torque_sum(phi: &DMatrix<f64>, theta_hat: &[f64], k_d: &[f64], f3: &[f64], tau: &mut [f64]) {
    // each sum is kept in a register (summing into `tau` column by column would chain every
    // addition through a store and a load)
    let n = phi.nrows();
    let phi = phi.as_slice();
    for i in 0..n {
        let mut sum = -k_d[i] * f3[i];
        for (j, th) in theta_hat.iter().enumerate() {
            sum += phi[j * n + i] * th;
        }
        tau[i] = sum;
    }
}

/// `tau = Phi(q, q', f1, f2) theta^ - K_D f3` for controller `c` with its signals `s`, with
/// `Phi` evaluated at [`regressor_point`] and written into `phi` (n x p). The controller stack
/// ([`crate::ControllerStack`]) computes its torque with the same two pieces,
/// [`kco89_regressor`] and [`kco89_torque_sum`].
///
/// # Errors
///
/// Any [`adaptarm_dynamics::DynamicsError`] of the regressor, or a shape mismatch of `theta_hat`
/// or `tau`.
#[allow(clippy::too_many_arguments)]
pub fn kco89_torque(
    arm: &dyn Dynamics,
    ws: &mut Workspace,
    c: &dyn Controller,
    m: &Measurement,
    r: &Reference,
    s: &Signals,
    theta_hat: &[f64],
    phi: &mut DMatrix<f64>,
    tau: &mut [f64],
) -> Result<(), ControlError> {
    kco89_regressor(arm, ws, c, m, r, s, phi)?;
    crate::checks::length("theta_hat", theta_hat.len(), phi.ncols())?;
    crate::checks::length("tau", tau.len(), phi.nrows())?;
    crate::checks::length("controller K_D", c.k_d().len(), phi.nrows())?;
    kco89_torque_sum(phi, theta_hat, c.k_d(), &s.f3, tau);
    Ok(())
}
