//! Where the controller's velocity comes from: measured, a one-step finite difference of the
//! measured positions, or an observer (a continuous-time system integrated with the plant in
//! continuous mode and advanced by forward Euler once per sample in sampled mode).
//!
//! The hook for position-only feedback (issue 4): an observer implements [`VelocityObserver`];
//! the simulator owns its state, logs it (`observer_state`) and logs the velocity the controller
//! used (`qd_hat`) beside the true `qd`.
//!
//! # Math
//!
//! ```text
//! measured:           qd_hat = q'                     (through the velocity sensor chain in sampled mode)
//! finite difference:  qd_hat[k] = (y[k] - y[k-1]) / T,   y[-1] = y[0], so qd_hat[0] = 0   (sampled only)
//! dirty derivative:   z' = omega (y - z),  qd_hat = omega (y - z) = (omega p / (p + omega)) y,   z(0) = y(0)
//! ```
//!
//! # References
//!
//! Pagilla & Tomizuka 2001, eq. 29 (finite differences) and section 3 (observer); Kelly 1993,
//! "A simple set-point robot controller by using only position measurements" (filtered
//! derivative); Astrom & Hagglund 1995, *PID Controllers*, section 3.3 (derivative filtering).

use adaptarm_control::Reference;

use crate::error::SimError;

/// What an observer sees at one instant.
#[derive(Clone, Copy, Debug)]
pub struct ObserverInputs<'a> {
    /// Time (s).
    pub t: f64,
    /// Measured joint positions.
    pub q: &'a [f64],
    /// The torque applied at the previous evaluation (previous sample in sampled mode; zero at
    /// `t = 0`).
    pub tau: &'a [f64],
    /// The desired motion.
    pub reference: &'a Reference<'a>,
}

/// A velocity observer with its own state: output `qd_hat`, state derivative, initial state.
///
/// Implementations document at the top: inputs, outputs, state, update law, and what happens at
/// `t = 0` in sampled use. No method may allocate.
pub trait VelocityObserver: Send + Sync + std::fmt::Debug {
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

/// The source of the velocity the controller uses.
#[derive(Debug, Default)]
pub enum VelocitySource {
    /// The measured velocity (the true `q'`, through the velocity sensor chain in sampled mode).
    #[default]
    Measured,
    /// `(y[k] - y[k-1]) / T` from the measured positions; sampled mode only.
    FiniteDifference,
    /// An observer's estimate.
    Observer(Box<dyn VelocityObserver>),
}

impl VelocitySource {
    /// Length of the state the simulator keeps for it.
    pub fn state_dim(&self) -> usize {
        match self {
            VelocitySource::Observer(o) => o.state_dim(),
            _ => 0,
        }
    }

    /// A short name (`"measured"`, `"finite_difference"`, or the observer's).
    pub fn name(&self) -> &str {
        match self {
            VelocitySource::Measured => "measured",
            VelocitySource::FiniteDifference => "finite_difference",
            VelocitySource::Observer(o) => o.name(),
        }
    }
}

/// The filtered ("dirty") derivative `qd_hat = omega p / (p + omega) y`, per joint.
///
/// * Inputs: measured positions `y`. Output: `qd_hat = omega (y - z)`.
/// * State: `z` (n), `z' = omega (y - z)`.
/// * At `t = 0`: `z = y(0)`, so `qd_hat(0) = 0`. Sampled: `z[k+1] = z[k] + T omega (y[k] - z[k])`,
///   stable for `omega T < 2`.
#[derive(Clone, Debug, PartialEq)]
pub struct DirtyDerivative {
    /// Filter bandwidths `omega_i` (rad/s, > 0).
    pub bandwidth: Vec<f64>,
}

impl DirtyDerivative {
    /// The filter with per-joint bandwidths.
    ///
    /// # Errors
    ///
    /// [`SimError::BadOption`] for a bandwidth that is not finite and > 0.
    pub fn new(bandwidth: Vec<f64>) -> Result<Self, SimError> {
        if let Some(x) = bandwidth.iter().find(|x| !(x.is_finite() && **x > 0.0)) {
            return Err(SimError::BadOption { name: "observer.bandwidth".into(), value: x.to_string(), allowed: "finite numbers > 0".into() });
        }
        Ok(DirtyDerivative { bandwidth })
    }
}

impl VelocityObserver for DirtyDerivative {
    fn name(&self) -> &str {
        "dirty_derivative"
    }
    fn dof(&self) -> usize {
        self.bandwidth.len()
    }
    fn state_dim(&self) -> usize {
        self.bandwidth.len()
    }
    fn initial_state(&self, q0: &[f64], x0: &mut [f64]) {
        x0.copy_from_slice(q0);
    }
    fn estimate(&self, x: &[f64], inputs: &ObserverInputs, qd_hat: &mut [f64]) {
        for i in 0..qd_hat.len() {
            qd_hat[i] = self.bandwidth[i] * (inputs.q[i] - x[i]);
        }
    }
    fn state_derivative(&self, x: &[f64], inputs: &ObserverInputs, dx: &mut [f64]) {
        for i in 0..dx.len() {
            dx[i] = self.bandwidth[i] * (inputs.q[i] - x[i]);
        }
    }
}
