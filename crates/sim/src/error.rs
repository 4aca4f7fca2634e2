//! The one error type of the simulation crate.
//!
//! A run that stops early (NaN, divergence, a singular mass matrix, a step size that underflows)
//! returns an error that **keeps everything logged up to that point**: the variants
//! [`SimError::NonFinite`], [`SimError::Diverged`], [`SimError::DynamicsFailed`],
//! [`SimError::ControllerFailed`], [`SimError::StepSizeTooSmall`], [`SimError::PlantFailed`] and
//! [`SimError::Cancelled`] carry the partial [`Run`], reachable through
//! [`SimError::partial_run`] / [`SimError::into_partial_run`].

use thiserror::Error;

use crate::log::Run;

/// One mistake in a scenario: the field at fault, what was given and what is allowed.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize)]
pub struct Mistake {
    /// The dotted path of the field (`"controller.kv[1]"`, `"sampling.period"`).
    pub path: String,
    /// What the scenario gave (TOML text, or `"nothing"` for a missing field).
    pub given: String,
    /// What is allowed there.
    pub allowed: String,
}

impl std::fmt::Display for Mistake {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}: given {}; allowed: {}", self.path, self.given, self.allowed)
    }
}

/// Formats a list of mistakes one per line.
fn list(mistakes: &[Mistake]) -> String {
    mistakes.iter().map(|m| format!("  - {m}")).collect::<Vec<_>>().join("\n")
}

/// Everything that can go wrong when configuring or running a simulation.
#[derive(Debug, Error)]
pub enum SimError {
    /// A scenario with one or more mistakes; each names its field, what was given and what is
    /// allowed. All mistakes of a scenario are collected, not only the first.
    #[error("the scenario has {} mistake{}:\n{}", mistakes.len(), if mistakes.len() == 1 { "" } else { "s" }, list(mistakes))]
    Invalid {
        /// The mistakes, in the order of the file's sections.
        mistakes: Vec<Mistake>,
    },
    /// A scenario file that is not valid TOML.
    #[error("'{path}' is not valid TOML: {reason}")]
    Parse {
        /// The file (or `"<string>"`).
        path: String,
        /// The parser's message, with line and column.
        reason: String,
    },
    /// A file that cannot be read or written.
    #[error("cannot access '{path}': {reason}")]
    Io {
        /// The path.
        path: String,
        /// The OS error.
        reason: String,
    },
    /// A vector or matrix of the wrong size given to the simulator.
    #[error("{argument} has shape {actual}; expected {expected}")]
    Shape {
        /// Which argument.
        argument: String,
        /// The expected shape.
        expected: String,
        /// The actual shape.
        actual: String,
    },
    /// An option outside its allowed range given to the simulator from Rust.
    #[error("{name} = {value}; allowed: {allowed}")]
    BadOption {
        /// The option.
        name: String,
        /// What was given.
        value: String,
        /// What is allowed.
        allowed: String,
    },
    /// An error of the dynamics before the run started (loading or set-up).
    #[error(transparent)]
    Dynamics(#[from] adaptarm_dynamics::DynamicsError),
    /// An error of a controller, law or trajectory before the run started.
    #[error(transparent)]
    Control(#[from] adaptarm_control::ControlError),
    /// An allocation the run needs failed (the log of a run too long for the memory).
    #[error("cannot allocate {bytes} bytes for {what}; allowed: a log that fits in memory (a larger output.decimation, or output.stream = true)")]
    OutOfMemory {
        /// The bytes asked for.
        bytes: u64,
        /// What for.
        what: String,
    },
    /// A NaN or infinity appeared in the state or in a signal; the run stopped at `t`.
    #[error("the run produced a non-finite value in {what} at t = {t}; {} rows logged up to then", run.log.len())]
    NonFinite {
        /// Time of the last good state (s).
        t: f64,
        /// Where it appeared (`"state"`, `"torque"`, ...).
        what: String,
        /// Everything logged up to `t`.
        run: Box<Run>,
    },
    /// The plant state left the bound `|q|, |q'| <= bound`; the run stopped at `t`.
    #[error("the run diverged at t = {t}: state norm {norm:e} > bound {bound:e}; {} rows logged up to then", run.log.len())]
    Diverged {
        /// Time at which the bound was exceeded (s).
        t: f64,
        /// The infinity norm of `(q, q')` then.
        norm: f64,
        /// The bound.
        bound: f64,
        /// Everything logged up to `t`.
        run: Box<Run>,
    },
    /// The dynamics failed during the run (e.g. a mass matrix that is not positive definite).
    #[error("the dynamics failed at t = {t}: {source}; {} rows logged up to then", run.log.len())]
    DynamicsFailed {
        /// Time of the last good state (s).
        t: f64,
        /// What failed.
        source: adaptarm_dynamics::DynamicsError,
        /// Everything logged up to `t`.
        run: Box<Run>,
    },
    /// The controller stack refused a step during the run.
    #[error("the controller failed at t = {t}: {source}; {} rows logged up to then", run.log.len())]
    ControllerFailed {
        /// Time of the last good state (s).
        t: f64,
        /// What failed.
        source: adaptarm_control::ControlError,
        /// Everything logged up to `t`.
        run: Box<Run>,
    },
    /// The adaptive integrator could not meet its tolerance with a step above the minimum.
    #[error("the adaptive integrator needs a step below {h_min:e} s at t = {t} to meet its tolerance; {} rows logged up to then", run.log.len())]
    StepSizeTooSmall {
        /// Time reached (s).
        t: f64,
        /// The smallest step allowed.
        h_min: f64,
        /// Everything logged up to `t`.
        run: Box<Run>,
    },
    /// Writing a streamed log to its file failed; the run stopped at `t`.
    #[error("the streamed log could not be written at t = {t}: {reason}; {} rows kept", run.log.len())]
    StreamFailed {
        /// Time reached (s).
        t: f64,
        /// The I/O error.
        reason: String,
        /// The rows kept in memory up to `t`.
        run: Box<Run>,
    },
    /// A plant that integrates itself (an outside engine such as MuJoCo) failed a step; the run
    /// stopped at `t`.
    #[error("the plant failed at t = {t}: {message}; {} rows logged up to then", run.log.len())]
    PlantFailed {
        /// Time of the last good state (s).
        t: f64,
        /// The plant's message (for MuJoCo: the Python exception, its type and text).
        message: String,
        /// Everything logged up to `t`.
        run: Box<Run>,
    },
    /// A bug in adaptarm: the run's code panicked (in a batch, caught so that the batch's other
    /// runs keep their results). Please report it with the run's scenario.
    #[error("internal error in {what} (please report it): {message}")]
    Internal {
        /// Where (the run it happened in).
        what: String,
        /// The panic's message.
        message: String,
    },
    /// The run was asked to stop ([`crate::RunProgress::cancel`], e.g. on Ctrl-C) and stopped at `t`.
    #[error("the run was cancelled at t = {t}; {} rows logged up to then", run.log.len())]
    Cancelled {
        /// Time reached (s).
        t: f64,
        /// Everything logged up to `t`.
        run: Box<Run>,
    },
}

impl SimError {
    /// The run logged up to the stop, for the variants that stop a run early.
    pub fn partial_run(&self) -> Option<&Run> {
        match self {
            SimError::NonFinite { run, .. }
            | SimError::Diverged { run, .. }
            | SimError::DynamicsFailed { run, .. }
            | SimError::ControllerFailed { run, .. }
            | SimError::StepSizeTooSmall { run, .. }
            | SimError::StreamFailed { run, .. }
            | SimError::PlantFailed { run, .. }
            | SimError::Cancelled { run, .. } => Some(run),
            _ => None,
        }
    }

    /// As [`SimError::partial_run`], to change (a cooperative run's certificate is added after
    /// the engine's run).
    pub fn partial_run_mut(&mut self) -> Option<&mut Run> {
        match self {
            SimError::NonFinite { run, .. }
            | SimError::Diverged { run, .. }
            | SimError::DynamicsFailed { run, .. }
            | SimError::ControllerFailed { run, .. }
            | SimError::StepSizeTooSmall { run, .. }
            | SimError::StreamFailed { run, .. }
            | SimError::PlantFailed { run, .. }
            | SimError::Cancelled { run, .. } => Some(run),
            _ => None,
        }
    }

    /// As [`SimError::partial_run`], by value.
    pub fn into_partial_run(self) -> Option<Run> {
        match self {
            SimError::NonFinite { run, .. }
            | SimError::Diverged { run, .. }
            | SimError::DynamicsFailed { run, .. }
            | SimError::ControllerFailed { run, .. }
            | SimError::StepSizeTooSmall { run, .. }
            | SimError::StreamFailed { run, .. }
            | SimError::PlantFailed { run, .. }
            | SimError::Cancelled { run, .. } => Some(*run),
            _ => None,
        }
    }

    /// The mistakes of an invalid scenario (empty for other errors).
    pub fn mistakes(&self) -> &[Mistake] {
        match self {
            SimError::Invalid { mistakes } => mistakes,
            _ => &[],
        }
    }
}

/// Why an integration step could not be completed (inside the integrators; the closed loop turns
/// it into a [`SimError`] carrying the partial run).
#[derive(Clone, Debug, PartialEq, Error)]
pub enum StepError {
    /// A non-finite value appeared.
    #[error("non-finite value in {what}")]
    NonFinite {
        /// Where.
        what: &'static str,
    },
    /// The dynamics reported an error.
    #[error(transparent)]
    Dynamics(#[from] adaptarm_dynamics::DynamicsError),
    /// The controller stack refused a step.
    #[error(transparent)]
    Control(adaptarm_control::ControlError),
    /// The adaptive step size fell below its minimum.
    #[error("step size below {h_min:e}")]
    StepSizeTooSmall {
        /// The minimum step.
        h_min: f64,
    },
    /// A plant that integrates itself failed its step ([`crate::Plant::step`]).
    #[error("{message}")]
    Plant {
        /// What failed, in the plant's words.
        message: String,
    },
}

/// The message of a caught panic's payload (`panic!` with a literal or a formatted message),
/// `None` for a payload of another type. Shared by every `catch_unwind` that turns a panic into
/// an error: the batch's (`SimError::Internal`), the Python module's and the C interface's.
pub fn panic_message(payload: &(dyn std::any::Any + Send)) -> Option<String> {
    payload.downcast_ref::<&str>().map(|s| (*s).to_string()).or_else(|| payload.downcast_ref::<String>().cloned())
}
