//! Software torque limits between the controller's command and the torque it sends: saturation and
//! a rate limit. Part of the controller stack (a deployed controller limits its own output); in
//! continuous-time use only the memoryless saturation is allowed.
//!
//! # Block
//!
//! * Input: the command `u_k` (n) and the time since the previous command `dt_k`.
//! * Output: the limited torque `tau_k` (n).
//! * State: the previous output `tau_{k-1}` (n) and whether there was one.
//! * Update law (in this order):
//!
//! ```text
//! saturation:  tau_i = clamp(u_i, -tau_max_i, tau_max_i)
//! rate limit:  tau_i[k] = tau_i[k-1] + clamp(u_i[k] - tau_i[k-1], -r_i dt_k, r_i dt_k)
//! ```
//!
//! * At `t = 0` (the first command after a reset) the command passes the rate limit unchanged.
//!
//! # References
//!
//! SPEC.md section 5 (sampled-data realism); Astrom & Wittenmark 1997, *Computer-Controlled
//! Systems*, section 8.6 (actuator saturation and rate limits).

use crate::error::ControlError;

fn check_limits(name: &str, v: &[f64]) -> Result<(), ControlError> {
    match v.iter().position(|x| x.is_nan() || *x <= 0.0) {
        Some(i) => Err(ControlError::BadOption { name: format!("{name}[{i}]"), value: v[i].to_string(), allowed: "numbers > 0 (inf for no limit)".into() }),
        None => Ok(()),
    }
}

/// Saturation and rate limit of the torque command (either or both may be absent).
#[derive(Clone, Debug, PartialEq, Default)]
pub struct TorqueLimits {
    saturation: Option<Vec<f64>>,
    rate_limit: Option<Vec<f64>>,
    previous: Vec<f64>,
    started: bool,
}

impl TorqueLimits {
    /// No limit.
    pub fn none() -> Self {
        TorqueLimits::default()
    }

    /// Adds the saturation `|tau_i| <= limit_i`.
    ///
    /// # Errors
    ///
    /// [`ControlError::BadOption`] naming `saturation[i]` for a limit that is not > 0.
    pub fn with_saturation(mut self, limit: &[f64]) -> Result<Self, ControlError> {
        check_limits("saturation", limit)?;
        self.saturation = Some(limit.to_vec());
        self.previous = vec![0.0; limit.len()];
        Ok(self)
    }

    /// Adds the rate limit `|tau_i[k] - tau_i[k-1]| <= rate_i dt_k` (N m / s).
    ///
    /// # Errors
    ///
    /// [`ControlError::BadOption`] naming `rate_limit[i]` for a rate that is not > 0.
    pub fn with_rate_limit(mut self, rate: &[f64]) -> Result<Self, ControlError> {
        check_limits("rate_limit", rate)?;
        self.rate_limit = Some(rate.to_vec());
        self.previous = vec![0.0; rate.len()];
        Ok(self)
    }

    /// The saturation limits, if any.
    pub fn saturation(&self) -> Option<&[f64]> {
        self.saturation.as_deref()
    }

    /// The rate limits, if any.
    pub fn rate_limit(&self) -> Option<&[f64]> {
        self.rate_limit.as_deref()
    }

    /// Whether no limit is set.
    pub fn is_empty(&self) -> bool {
        self.saturation.is_none() && self.rate_limit.is_none()
    }

    /// Whether the limits are memoryless (no rate limit), so usable in continuous time.
    pub fn is_static(&self) -> bool {
        self.rate_limit.is_none()
    }

    /// The number of joints the limits are for (`None` when there is no limit).
    pub fn dof(&self) -> Option<usize> {
        self.saturation.as_ref().or(self.rate_limit.as_ref()).map(Vec::len)
    }

    /// Forgets the previous torque (the next command passes the rate limit unchanged).
    pub fn reset(&mut self) {
        self.started = false;
        self.previous.fill(0.0);
    }

    /// Replaces the command in `tau` by the limited torque; `dt` is the time since the previous
    /// command (ignored for the first command after [`TorqueLimits::reset`] and without a rate
    /// limit).
    #[inline]
    pub fn apply(&mut self, dt: f64, tau: &mut [f64]) {
        if let Some(limit) = &self.saturation {
            for (t, l) in tau.iter_mut().zip(limit) {
                *t = t.clamp(-l, *l);
            }
        }
        if let Some(rate) = &self.rate_limit {
            if self.started {
                for i in 0..tau.len() {
                    let step = rate[i] * dt;
                    tau[i] = self.previous[i] + (tau[i] - self.previous[i]).clamp(-step, step);
                }
            }
            self.previous.copy_from_slice(tau);
            self.started = true;
        }
    }

    /// The memory as `[tau_{k-1} (n), started (0 or 1)]` (empty without a rate limit).
    pub(crate) fn memory_len(&self) -> usize {
        if self.rate_limit.is_some() {
            self.previous.len() + 1
        } else {
            0
        }
    }

    pub(crate) fn save_memory(&self, out: &mut [f64]) {
        if self.rate_limit.is_some() {
            let n = self.previous.len();
            out[..n].copy_from_slice(&self.previous);
            out[n] = if self.started { 1.0 } else { 0.0 };
        }
    }

    pub(crate) fn load_memory(&mut self, from: &[f64]) {
        if self.rate_limit.is_some() {
            let n = self.previous.len();
            self.previous.copy_from_slice(&from[..n]);
            self.started = from[n] != 0.0;
        }
    }
}
