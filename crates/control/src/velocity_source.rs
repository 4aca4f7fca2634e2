//! Where the controller's velocity comes from: measured, a one-step finite difference of the
//! measured positions, or an observer (a continuous-time system integrated with the plant in
//! continuous mode and advanced by forward Euler once per sample in sampled mode).
//!
//! The [`crate::ControllerStack`] owns the source and its state; it hands the controller the
//! estimate `qd_hat` (which the simulator logs beside the true `qd`).
//!
//! # Math
//!
//! ```text
//! measured:           qd_hat = q'                     (as measured, through the caller's sensors)
//! finite difference:  qd_hat[k] = (y[k] - y[k-1]) / (t_k - t_{k-1}),   y[-1] = y[0], so qd_hat[0] = 0   (sampled only)
//! dirty derivative:   z' = omega (y - z),  qd_hat = omega (y - z) = (omega p / (p + omega)) y,   z(0) = y(0)
//! PT01 observer:      x1^' = x2^ + L1 (y - x1^),  x2^' = q''_d + L2 (y - x1^),  qd_hat = x2^,
//!                     x1^(0) = y(0), x2^(0) = 0 or given
//! ```
//!
//! The finite difference is a static map of the last two samples, with nothing of its own to
//! destabilise: its error is the lag `T/2 q''` plus `sqrt(2) sigma / T` of white encoder noise of
//! deviation `sigma` (and up to `delta / T` of quantisation `delta`), so in the loop it acts as half
//! a sample of delay plus noise that grows as `T` shrinks. The observers document their own
//! stability arguments ([`crate::DirtyDerivative`], [`crate::Pt01Observer`]).
//!
//! In sampled use the observer's estimate at `t_k` is its output for the state `x_k` and the
//! measurement `y_k`; then `x_{k+1} = x_k + (t_{k+1} - t_k) x'(t_k)`. So the PT01 estimate
//! `qd_hat_k = x2^_k` depends on the measurements up to `y_{k-1}` (a state, predicted one step
//! ahead); the dirty derivative's `omega (y_k - z_k)` sees `y_k` itself.
//!
//! # References
//!
//! Pagilla & Tomizuka 2001, eq. 29 (finite differences) and section 3 (observer); Kelly 1993,
//! "A simple set-point robot controller by using only position measurements" (filtered
//! derivative); Astrom & Hagglund 1995, *PID Controllers*, section 3.3 (derivative filtering).

use crate::observer::Observer;

/// The source of the velocity the controller uses.
#[derive(Debug, Default)]
pub enum VelocitySource {
    /// The measured velocity, given to every step.
    #[default]
    Measured,
    /// `(y[k] - y[k-1]) / (t_k - t_{k-1})` from the measured positions; sampled use only.
    FiniteDifference,
    /// An observer's estimate.
    Observer(Box<dyn Observer>),
}

impl VelocitySource {
    /// Length of the state the stack keeps for it.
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

    /// Whether each step needs the measured velocity.
    pub fn needs_measured_velocity(&self) -> bool {
        matches!(self, VelocitySource::Measured)
    }
}
