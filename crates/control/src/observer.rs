//! The velocity-observer interface: position-only feedback reconstructs `q'` from measured `q`.
//!
//! An observer is a continuous-time system like every other block: state, state derivative and
//! output (the estimate `qd_hat` handed to the controller as its velocity). The simulator integrates
//! it with the plant (continuous mode) or advances it by forward Euler once per sample (sampled
//! mode, the deployable discrete-time observer). One-step finite differences are not a continuous
//! system; the sampled loop provides them itself.

use crate::controller::Reference;

/// What an observer sees at one instant.
#[derive(Clone, Copy, Debug)]
pub struct ObserverInputs<'a> {
    /// Time (s).
    pub t: f64,
    /// Measured joint positions.
    pub q: &'a [f64],
    /// The torque applied at the previous evaluation (zero at `t = 0`).
    pub tau: &'a [f64],
    /// The desired motion.
    pub reference: &'a Reference<'a>,
}

/// A velocity observer with its own state: output `qd_hat`, state derivative, initial state.
///
/// Implementations document at the top: inputs, outputs, state, update law, the argument for
/// stability, and what happens at `t = 0`. No method may allocate.
pub trait Observer: Send + Sync + std::fmt::Debug {
    /// A short name (`"dirty_derivative"`, `"pt01"`).
    fn name(&self) -> &str;

    /// Number of joints.
    fn dof(&self) -> usize;

    /// Length of the observer's state.
    fn state_dim(&self) -> usize;

    /// The state at `t = 0` from the first measured position.
    fn initial_state(&self, q0: &[f64], x0: &mut [f64]);

    /// The velocity estimate `qd_hat` given to the controller.
    fn estimate(&self, x: &[f64], inputs: &ObserverInputs, qd_hat: &mut [f64]);

    /// The state derivative `x'`.
    fn state_derivative(&self, x: &[f64], inputs: &ObserverInputs, dx: &mut [f64]);
}
