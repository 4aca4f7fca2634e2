//! The one error type of the control crate.

use thiserror::Error;

/// What can go wrong when configuring or running a controller, law, observer or trajectory.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum ControlError {
    /// A gain, bound or option outside its allowed range.
    #[error("{name} = {value}; allowed: {allowed}")]
    BadOption {
        /// The option (e.g. `"lambda"`, `"gamma[2]"`).
        name: String,
        /// What was given.
        value: String,
        /// What is allowed.
        allowed: String,
    },
    /// A vector or matrix of the wrong size.
    #[error("{argument} has shape {actual}; expected {expected}")]
    Shape {
        /// Which argument.
        argument: String,
        /// The expected shape.
        expected: String,
        /// The actual shape.
        actual: String,
    },
    /// NaN or infinity in an argument.
    #[error("{argument}[{index}] = {value}; allowed: finite numbers")]
    NonFinite {
        /// Which argument (`"q"`, `"qd"`, `"t"`, ...).
        argument: String,
        /// The first entry that is not finite.
        index: usize,
        /// Its value.
        value: f64,
    },
    /// A step at a time that is not after the previous one.
    #[error("t = {t} is not after the previous step's t = {previous}; allowed: increasing times (call reset to start again)")]
    TimeNotIncreasing {
        /// The time given.
        t: f64,
        /// The time of the previous step (or of the reset).
        previous: f64,
    },
    /// A step without a velocity where the velocity source needs the measured one.
    #[error("qd is missing: the velocity source is \"measured\", so every step needs the measured velocity; allowed: qd given, or a velocity source that estimates it (\"finite_difference\", an observer)")]
    MissingVelocity,
    /// An error of the arm's dynamics.
    #[error(transparent)]
    Dynamics(#[from] adaptarm_dynamics::DynamicsError),
}
