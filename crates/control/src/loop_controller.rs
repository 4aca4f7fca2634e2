//! The interface of whatever a closed loop drives on the controller side: one arm's
//! [`ControllerStack`], several arms' cooperative controller, a user's own. The simulator's engine
//! runs any `LoopController` against any plant; a user's loop calls the same methods.
//!
//! # Block
//!
//! * Inputs per step: time, the measured joint positions (`dof` long) and, when
//!   [`LoopController::needs_measured_velocity`], the measured joint velocities.
//! * Output per step: the torque (`nu` long), held until the next step.
//! * State: the controller's own; sampled use keeps it inside, continuous use hands the part to
//!   integrate (`z`, [`LoopController::continuous_state_dim`] long) to the caller.
//! * Logging: the controller declares the arrays it logs ([`LoopController::log_signals`]) and
//!   writes their values at each logged instant ([`LoopController::log`]).

use crate::error::ControlError;
use crate::stack::ControllerStack;

/// Names a loop's run carries about its controller.
#[derive(Clone, Debug, PartialEq)]
pub struct ControllerInfo {
    /// The controller's kind (`"slotine_li"`, `"cooperative"`, ...).
    pub controller: String,
    /// The adaptation law's (`"none"` without one).
    pub adaptation: String,
    /// Where the velocity comes from (`"measured"`, ...).
    pub velocity_source: String,
    /// The estimated parameters' names (shared with the controller's model where it keeps them
    /// behind an `Arc`, see [`adaptarm_dynamics::Dynamics::shared_parameter_names`]).
    pub parameter_names: std::sync::Arc<Vec<String>>,
}

/// A controller a closed loop can drive (see the module documentation). No per-step method may
/// allocate or panic.
pub trait LoopController: Send + std::fmt::Debug {
    /// Names for the run's record.
    fn info(&self) -> ControllerInfo;

    /// The base-parameter set its model is parameterised by (`None` for standard parameters or
    /// a controller without one model of one arm).
    fn base_parameters(&self) -> Option<&adaptarm_dynamics::base_parameters::BaseParameters> {
        None
    }

    /// Number of measured joint positions (and velocities).
    fn dof(&self) -> usize;

    /// Number of torques it sends.
    fn nu(&self) -> usize;

    /// Number of estimated parameters.
    fn num_parameters(&self) -> usize;

    /// Whether each step needs the measured velocity.
    fn needs_measured_velocity(&self) -> bool;

    /// One sample at `t` (see [`ControllerStack::advance`]); the torque is then
    /// [`LoopController::torque`].
    ///
    /// # Errors
    ///
    /// The controller's refusal of its input or a failure of its model.
    fn advance(&mut self, t: f64, q: &[f64], qd: Option<&[f64]>) -> Result<(), ControlError>;

    /// The last torque sent.
    fn torque(&self) -> &[f64];

    /// The desired joint motion at time `t` (for the initial state of a run that starts on it).
    fn desired_joint_motion(&self, t: f64, q_d: &mut [f64], qd_d: &mut [f64], qdd_d: &mut [f64]);

    /// Length of the state a continuous-time loop integrates.
    fn continuous_state_dim(&self) -> usize;

    /// `z(0)` and the outputs at `t0` of a continuous-time loop started at `(q0, q'0)`.
    ///
    /// # Errors
    ///
    /// As [`ControllerStack::continuous_initial_state`].
    fn continuous_initial_state(&mut self, t0: f64, q0: &[f64], qd0: &[f64], z0: &mut [f64]) -> Result<(), ControlError>;

    /// The torque at `(t, q, q', z)` in continuous time.
    ///
    /// # Errors
    ///
    /// As [`ControllerStack::continuous_outputs`].
    fn continuous_outputs(&mut self, t: f64, q: &[f64], qd: &[f64], z: &[f64]) -> Result<(), ControlError>;

    /// `z'` at the point of the last [`LoopController::continuous_outputs`].
    ///
    /// # Errors
    ///
    /// As [`ControllerStack::continuous_derivative`].
    fn continuous_derivative(&mut self, t: f64, q: &[f64], z: &[f64], dz: &mut [f64]) -> Result<(), ControlError>;

    /// Whether the sampled state is finite.
    fn is_finite(&self) -> bool;

    /// The arrays it logs, `(name, width)`.
    fn log_signals(&self) -> Vec<(String, usize)>;

    /// The values of [`LoopController::log_signals`] at the last evaluation, concatenated into
    /// `out`; `z` is the continuous state in continuous use, `None` in sampled use (the
    /// controller's own state).
    fn log(&self, z: Option<&[f64]>, out: &mut [f64]);

    /// Why the controller leaves a passivity theory's assumptions (torque limits, an estimated
    /// velocity), in words.
    fn theory_gaps(&self) -> Vec<String>;

    /// Number of extra measured values it takes before each sampled step (besides `q` and `q'`):
    /// the grasp wrenches of the cooperative controller's internal-force loop. 0 by default.
    fn extra_measurement_dim(&self) -> usize {
        0
    }

    /// The extra measurement of [`LoopController::extra_measurement_dim`] values, given before
    /// the [`LoopController::advance`] of the same sample (the plant's
    /// `measure`). Ignored by default.
    fn set_extra_measurement(&mut self, _y: &[f64]) {}

    /// The controller as one arm's stack, where it is one (the KCO89 monitors need its `Phi`,
    /// `theta^` and `v`).
    fn as_stack(&self) -> Option<&ControllerStack> {
        None
    }

    /// [`LoopController::as_stack`], mutable (to restore a saved state with
    /// [`ControllerStack::set_state`], e.g. a run handed back by `adaptarm-sim`'s lanes).
    fn as_stack_mut(&mut self) -> Option<&mut ControllerStack> {
        None
    }
}
