//! Actuator models between the controller's command and the torque the arm receives: torque
//! saturation and a rate limit. Applied once per control sample in sampled mode; in continuous
//! mode only memoryless ([`Actuator::is_static`]) models are allowed.
//!
//! # Math
//!
//! ```text
//! saturation:  tau_i = clamp(u_i, -tau_max_i, tau_max_i)
//! rate limit:  tau_i[k] = tau_i[k-1] + clamp(u_i[k] - tau_i[k-1], -r_i T, r_i T)
//!              (at k = 0 the command passes unchanged)
//! ```
//!
//! # References
//!
//! SPEC.md section 5 (sampled-data realism); Astrom & Wittenmark 1997, *Computer-Controlled
//! Systems*, section 8.6 (actuator saturation and rate limits).

use crate::error::SimError;

/// A map from commanded to applied torque, possibly with memory.
pub trait Actuator: Send + Sync + std::fmt::Debug {
    /// A short name (`"saturation"`, `"rate_limit"`).
    fn name(&self) -> &str;

    /// Whether the map is memoryless (usable inside a continuous-time right-hand side).
    fn is_static(&self) -> bool;

    /// Forgets any memory (start of a run).
    fn reset(&mut self);

    /// Replaces the command in `tau` by the applied torque; `dt` is the time since the previous
    /// call (0 at the first call of a run and in continuous mode).
    fn apply(&mut self, dt: f64, tau: &mut [f64]);
}

fn check_limits(name: &str, v: &[f64]) -> Result<(), SimError> {
    match v.iter().find(|x| x.is_nan() || **x <= 0.0) {
        Some(x) => Err(SimError::BadOption { name: name.into(), value: x.to_string(), allowed: "numbers > 0 (inf for no limit)".into() }),
        None => Ok(()),
    }
}

/// Torque saturation `tau_i = clamp(u_i, -limit_i, limit_i)`.
#[derive(Clone, Debug, PartialEq)]
pub struct Saturation {
    /// Per-joint limits (> 0; `inf` for none).
    pub limit: Vec<f64>,
}

impl Saturation {
    /// Saturation at `limit`.
    ///
    /// # Errors
    ///
    /// [`SimError::BadOption`] for a limit that is not > 0.
    pub fn new(limit: Vec<f64>) -> Result<Self, SimError> {
        check_limits("actuator.saturation", &limit)?;
        Ok(Saturation { limit })
    }
}

impl Actuator for Saturation {
    fn name(&self) -> &str {
        "saturation"
    }
    fn is_static(&self) -> bool {
        true
    }
    fn reset(&mut self) {}
    fn apply(&mut self, _dt: f64, tau: &mut [f64]) {
        for (t, l) in tau.iter_mut().zip(&self.limit) {
            *t = t.clamp(-l, *l);
        }
    }
}

/// Rate limit `|tau_i[k] - tau_i[k-1]| <= rate_i dt`.
#[derive(Clone, Debug, PartialEq)]
pub struct RateLimit {
    /// Per-joint rates (N m / s, > 0).
    pub rate: Vec<f64>,
    previous: Vec<f64>,
    started: bool,
}

impl RateLimit {
    /// Rate limit at `rate`.
    ///
    /// # Errors
    ///
    /// [`SimError::BadOption`] for a rate that is not > 0.
    pub fn new(rate: Vec<f64>) -> Result<Self, SimError> {
        check_limits("actuator.rate_limit", &rate)?;
        let n = rate.len();
        Ok(RateLimit { rate, previous: vec![0.0; n], started: false })
    }
}

impl Actuator for RateLimit {
    fn name(&self) -> &str {
        "rate_limit"
    }
    fn is_static(&self) -> bool {
        false
    }
    fn reset(&mut self) {
        self.started = false;
        self.previous.fill(0.0);
    }
    fn apply(&mut self, dt: f64, tau: &mut [f64]) {
        if self.started {
            for i in 0..tau.len() {
                let step = self.rate[i] * dt;
                tau[i] = self.previous[i] + (tau[i] - self.previous[i]).clamp(-step, step);
            }
        }
        self.previous.copy_from_slice(tau);
        self.started = true;
    }
}

/// Actuator models applied in order.
#[derive(Debug, Default)]
pub struct ActuatorChain {
    /// The stages, first applied first.
    pub stages: Vec<Box<dyn Actuator>>,
}

impl ActuatorChain {
    /// No actuator effect.
    pub fn none() -> Self {
        ActuatorChain { stages: Vec::new() }
    }

    /// Whether every stage is memoryless.
    pub fn is_static(&self) -> bool {
        self.stages.iter().all(|s| s.is_static())
    }

    /// Resets every stage.
    pub fn reset(&mut self) {
        self.stages.iter_mut().for_each(|s| s.reset());
    }

    /// Applies every stage in order.
    #[inline]
    pub fn apply(&mut self, dt: f64, tau: &mut [f64]) {
        for s in &mut self.stages {
            s.apply(dt, tau);
        }
    }
}
