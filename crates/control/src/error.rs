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
    /// An error of the arm's dynamics.
    #[error(transparent)]
    Dynamics(#[from] adaptarm_dynamics::DynamicsError),
}
