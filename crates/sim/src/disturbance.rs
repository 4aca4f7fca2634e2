//! Bounded torque disturbances added to the plant's input (not seen by the controller).
//!
//! # Math
//!
//! ```text
//! tau_plant = tau_applied + d(t) - F(q'),     |d_i(t)| <= bound_i for all t
//! ```
//!
//! # References
//!
//! Zribi & Ahmad 1991, Theorem 2 (bounded input disturbances and sigma-modification);
//! Ioannou & Sun 1996, *Robust Adaptive Control*, section 8.4 (bounded disturbances).

use crate::error::SimError;

/// A torque disturbance `d(t, q, q')` with a known bound per joint.
///
/// `torque` is called at every right-hand-side evaluation: it must be a deterministic function
/// of its arguments (random disturbances draw their randomness at construction from a seed) and
/// must not allocate.
pub trait Disturbance: Send + Sync + std::fmt::Debug {
    /// Number of joints.
    fn dof(&self) -> usize;

    /// Adds `d(t, q, q')` to `tau`.
    fn add_torque(&self, t: f64, q: &[f64], qd: &[f64], tau: &mut [f64]);

    /// A bound `|d_i| <= bound_i` valid for all arguments.
    fn bound(&self) -> Vec<f64>;
}

/// Per-joint constant plus sinusoid: `d_i(t) = c_i + a_i sin(2 pi f_i t + phi_i)`, bounded by
/// `|c_i| + |a_i|`, switched on over `[start, end)`.
#[derive(Clone, Debug, PartialEq)]
pub struct SinusoidDisturbance {
    /// Constants `c_i` (N m or N).
    pub constant: Vec<f64>,
    /// Amplitudes `a_i`.
    pub amplitude: Vec<f64>,
    /// Frequencies `f_i` (Hz).
    pub frequency: Vec<f64>,
    /// Phases `phi_i` (rad).
    pub phase: Vec<f64>,
    /// Time it starts (s).
    pub start: f64,
    /// Time it stops (s; `inf` for never).
    pub end: f64,
}

impl SinusoidDisturbance {
    /// The disturbance with the given per-joint arrays, on for all `t >= 0`.
    ///
    /// # Errors
    ///
    /// [`SimError::Shape`] when the arrays differ in length; [`SimError::BadOption`] for a
    /// non-finite entry.
    pub fn new(constant: Vec<f64>, amplitude: Vec<f64>, frequency: Vec<f64>, phase: Vec<f64>) -> Result<Self, SimError> {
        let n = constant.len();
        for (name, v) in [("amplitude", &amplitude), ("frequency", &frequency), ("phase", &phase)] {
            if v.len() != n {
                return Err(SimError::Shape { argument: format!("disturbance.{name}"), expected: format!("({n},)"), actual: format!("({},)", v.len()) });
            }
        }
        for (name, v) in [("constant", &constant), ("amplitude", &amplitude), ("frequency", &frequency), ("phase", &phase)] {
            if let Some(x) = v.iter().find(|x| !x.is_finite()) {
                return Err(SimError::BadOption { name: format!("disturbance.{name}"), value: x.to_string(), allowed: "finite numbers".into() });
            }
        }
        Ok(SinusoidDisturbance { constant, amplitude, frequency, phase, start: 0.0, end: f64::INFINITY })
    }
}

impl Disturbance for SinusoidDisturbance {
    fn dof(&self) -> usize {
        self.constant.len()
    }

    fn add_torque(&self, t: f64, _q: &[f64], _qd: &[f64], tau: &mut [f64]) {
        if t < self.start || t >= self.end {
            return;
        }
        for (i, tau_i) in tau.iter_mut().enumerate() {
            let a = self.amplitude[i];
            let s = if a != 0.0 { a * (std::f64::consts::TAU * self.frequency[i] * t + self.phase[i]).sin() } else { 0.0 };
            *tau_i += self.constant[i] + s;
        }
    }

    fn bound(&self) -> Vec<f64> {
        self.constant.iter().zip(&self.amplitude).map(|(c, a)| c.abs() + a.abs()).collect()
    }
}
