//! The classical fourth-order Runge-Kutta method with a fixed step, allocation-free per step.
//!
//! # Math
//!
//! ```text
//! k1 = f(t, x)
//! k2 = f(t + h/2, x + h/2 k1)
//! k3 = f(t + h/2, x + h/2 k2)
//! k4 = f(t + h, x + h k3)
//! x(t + h) = x + h/6 (k1 + 2 k2 + 2 k3 + k4) + O(h^5)        (global error O(h^4))
//! ```
//!
//! # References
//!
//! Kutta 1901; Hairer, Norsett & Wanner 1993, *Solving Ordinary Differential Equations I*,
//! section II.1, Table 1.2 (left).

use crate::error::StepError;
use crate::ode::OdeSystem;

/// Fixed-step RK4 with its four stage buffers, sized once for a state dimension.
#[derive(Clone, Debug)]
pub struct Rk4 {
    k1: Vec<f64>,
    k2: Vec<f64>,
    k3: Vec<f64>,
    k4: Vec<f64>,
    tmp: Vec<f64>,
    /// Number of steps taken.
    pub steps: u64,
}

impl Rk4 {
    /// Buffers for states of length `dim`.
    pub fn new(dim: usize) -> Self {
        Rk4 { k1: vec![0.0; dim], k2: vec![0.0; dim], k3: vec![0.0; dim], k4: vec![0.0; dim], tmp: vec![0.0; dim], steps: 0 }
    }

    /// The state dimension the buffers are sized for.
    pub fn dim(&self) -> usize {
        self.k1.len()
    }

    /// `k1 = f(t, x)` into the first stage buffer (the start of a step; the system's outputs at
    /// `(t, x)` may be read after it, e.g. for logging, before [`Rk4::finish_step`]).
    ///
    /// # Errors
    ///
    /// As [`OdeSystem::derivative`].
    pub fn first_stage<S: OdeSystem + ?Sized>(&mut self, sys: &mut S, t: f64, x: &[f64]) -> Result<(), StepError> {
        sys.derivative(t, &x[..self.k1.len()], &mut self.k1)
    }

    /// Completes the step from `t` to `t + h` whose `k1` was computed by [`Rk4::first_stage`];
    /// `x` (at least `dim` long; only the first `dim` entries are integrated) is overwritten.
    ///
    /// # Errors
    ///
    /// As [`OdeSystem::derivative`]; `x` is left unchanged on error.
    pub fn finish_step<S: OdeSystem + ?Sized>(&mut self, sys: &mut S, t: f64, h: f64, x: &mut [f64]) -> Result<(), StepError> {
        let d = self.k1.len();
        let x = &mut x[..d];
        let h2 = 0.5 * h;
        // k2 = f(t + h/2, x + h/2 k1)
        for i in 0..d {
            self.tmp[i] = x[i] + h2 * self.k1[i];
        }
        sys.derivative(t + h2, &self.tmp, &mut self.k2)?;
        // k3 = f(t + h/2, x + h/2 k2)
        for i in 0..d {
            self.tmp[i] = x[i] + h2 * self.k2[i];
        }
        sys.derivative(t + h2, &self.tmp, &mut self.k3)?;
        // k4 = f(t + h, x + h k3)
        for i in 0..d {
            self.tmp[i] = x[i] + h * self.k3[i];
        }
        sys.derivative(t + h, &self.tmp, &mut self.k4)?;
        // x += h/6 (k1 + 2 k2 + 2 k3 + k4)
        let h6 = h / 6.0;
        for i in 0..d {
            x[i] += h6 * (self.k1[i] + 2.0 * (self.k2[i] + self.k3[i]) + self.k4[i]);
        }
        self.steps += 1;
        Ok(())
    }

    /// One step from `t` to `t + h`.
    ///
    /// # Errors
    ///
    /// As [`OdeSystem::derivative`].
    pub fn step<S: OdeSystem + ?Sized>(&mut self, sys: &mut S, t: f64, h: f64, x: &mut [f64]) -> Result<(), StepError> {
        self.first_stage(sys, t, x)?;
        self.finish_step(sys, t, h, x)
    }

    /// `steps` equal steps from `t0` to `t1` (the sub-steps of one control period).
    ///
    /// # Errors
    ///
    /// As [`OdeSystem::derivative`].
    pub fn integrate<S: OdeSystem + ?Sized>(&mut self, sys: &mut S, t0: f64, t1: f64, steps: usize, x: &mut [f64]) -> Result<(), StepError> {
        let h = (t1 - t0) / steps as f64;
        for k in 0..steps {
            self.step(sys, t0 + k as f64 * h, h, x)?;
        }
        Ok(())
    }
}
