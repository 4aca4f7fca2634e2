//! Sensor models between the arm and the controller, applied once per control sample in sampled
//! mode: seeded Gaussian noise, quantisation (encoders), a delay of whole samples, and for
//! force/torque sensors (the grasp wrenches of cooperative runs) a constant bias and a first-order
//! low-pass filter.
//!
//! # Math
//!
//! ```text
//! noise:         y_i = x_i + sigma_i n_i,   n_i ~ N(0, 1) (Box-Muller on a seeded SplitMix64)
//! quantisation:  y_i = delta_i round(x_i / delta_i)        (encoder resolution delta_i)
//! delay:         y[k] = x[k - d]  (x[k - d] = x[0] for k < d)
//! bias:          y_i = x_i + b_i
//! low-pass:      y[k] = y[k-1] + (1 - exp(-omega_i dt)) (x[k] - y[k-1]),  y[0] = x[0]
//!                (y' = omega (x - y) sampled exactly for x held over each dt)
//! ```
//!
//! The same seed gives the same noise sequence, independently of threads.
//!
//! # References
//!
//! SPEC.md sections 4 and 5; Box & Muller 1958, "A note on the generation of random normal
//! deviates"; Steele, Lea & Flood 2014, "Fast splittable pseudorandom number generators"
//! (SplitMix64); Pagilla & Tomizuka 2001, section 5 (encoder quantisation `2 pi / 2^16`).

use adaptarm_dynamics::base_parameters::SplitMix64;

use crate::error::SimError;

/// A measurement model applied to a vector once per sample.
pub trait Sensor: Send + Sync + std::fmt::Debug {
    /// A short name (`"noise"`, `"quantisation"`, `"delay"`).
    fn name(&self) -> &str;

    /// Starts a run: forgets memory and reseeds randomness from `seed`.
    fn reset(&mut self, seed: u64);

    /// Replaces the true values in `values` by the measured ones.
    fn measure(&mut self, values: &mut [f64]);
}

/// Rounding to the resolution `delta_i` of an encoder.
#[derive(Clone, Debug, PartialEq)]
pub struct Quantisation {
    /// Resolutions (> 0).
    pub step: Vec<f64>,
}

impl Quantisation {
    /// Quantisation with per-joint resolution `step`.
    ///
    /// # Errors
    ///
    /// [`SimError::BadOption`] for a step that is not finite and > 0.
    pub fn new(step: Vec<f64>) -> Result<Self, SimError> {
        if let Some(x) = step.iter().find(|x| !(x.is_finite() && **x > 0.0)) {
            return Err(SimError::BadOption { name: "sensor.quantisation".into(), value: x.to_string(), allowed: "finite numbers > 0".into() });
        }
        Ok(Quantisation { step })
    }
}

impl Sensor for Quantisation {
    fn name(&self) -> &str {
        "quantisation"
    }
    fn reset(&mut self, _seed: u64) {}
    fn measure(&mut self, values: &mut [f64]) {
        for (v, d) in values.iter_mut().zip(&self.step) {
            *v = d * (*v / d).round();
        }
    }
}

/// Additive white Gaussian noise with per-joint standard deviation, seeded.
#[derive(Clone, Debug)]
pub struct GaussianNoise {
    /// Standard deviations (>= 0).
    pub std: Vec<f64>,
    /// Stream number mixed into the seed, so that two noise sensors of one run differ.
    pub stream: u64,
    rng: SplitMix64,
    spare: Option<f64>,
}

impl GaussianNoise {
    /// Noise with standard deviations `std` on stream `stream`.
    ///
    /// # Errors
    ///
    /// [`SimError::BadOption`] for a deviation that is not finite and >= 0.
    pub fn new(std: Vec<f64>, stream: u64) -> Result<Self, SimError> {
        if let Some(x) = std.iter().find(|x| !(x.is_finite() && **x >= 0.0)) {
            return Err(SimError::BadOption { name: "sensor.noise_std".into(), value: x.to_string(), allowed: "finite numbers >= 0".into() });
        }
        Ok(GaussianNoise { std, stream, rng: SplitMix64::new(stream), spare: None })
    }

    /// One standard normal deviate (Box-Muller, both values used).
    fn standard_normal(&mut self) -> f64 {
        if let Some(z) = self.spare.take() {
            return z;
        }
        let u1 = 1.0 - self.rng.uniform(0.0, 1.0);
        let u2 = self.rng.uniform(0.0, 1.0);
        let r = (-2.0 * u1.ln()).sqrt();
        let (s, c) = (std::f64::consts::TAU * u2).sin_cos();
        self.spare = Some(r * s);
        r * c
    }
}

impl Sensor for GaussianNoise {
    fn name(&self) -> &str {
        "noise"
    }
    fn reset(&mut self, seed: u64) {
        let mut mix = SplitMix64::new(seed ^ self.stream.wrapping_mul(0x9E37_79B9_7F4A_7C15));
        self.rng = SplitMix64::new(mix.next_u64());
        self.spare = None;
    }
    fn measure(&mut self, values: &mut [f64]) {
        for i in 0..values.len() {
            let s = self.std[i];
            let z = self.standard_normal();
            values[i] += s * z;
        }
    }
}

/// A delay of `samples` whole samples (a ring buffer, allocated at construction).
#[derive(Clone, Debug, PartialEq)]
pub struct Delay {
    /// Delay in samples.
    pub samples: usize,
    ring: Vec<f64>,
    dim: usize,
    head: usize,
    filled: bool,
}

impl Delay {
    /// A delay of `samples` samples for vectors of length `dim`.
    pub fn new(samples: usize, dim: usize) -> Self {
        Delay { samples, ring: vec![0.0; (samples + 1) * dim], dim, head: 0, filled: false }
    }
}

impl Sensor for Delay {
    fn name(&self) -> &str {
        "delay"
    }
    fn reset(&mut self, _seed: u64) {
        self.head = 0;
        self.filled = false;
    }
    fn measure(&mut self, values: &mut [f64]) {
        if self.samples == 0 {
            return;
        }
        let slots = self.samples + 1;
        let d = self.dim;
        if !self.filled {
            // before d samples exist, the first measurement stands for the missing ones
            for s in 0..slots {
                self.ring[s * d..(s + 1) * d].copy_from_slice(values);
            }
            self.filled = true;
        }
        self.ring[self.head * d..(self.head + 1) * d].copy_from_slice(values);
        let oldest = (self.head + 1) % slots;
        values.copy_from_slice(&self.ring[oldest * d..(oldest + 1) * d]);
        self.head = oldest;
    }
}

/// A constant offset `b_i` (a force/torque sensor's bias).
#[derive(Clone, Debug, PartialEq)]
pub struct Bias {
    /// Offsets (finite).
    pub offset: Vec<f64>,
}

impl Bias {
    /// A bias of `offset`.
    ///
    /// # Errors
    ///
    /// [`SimError::BadOption`] for an offset that is not finite.
    pub fn new(offset: Vec<f64>) -> Result<Self, SimError> {
        if let Some(x) = offset.iter().find(|x| !x.is_finite()) {
            return Err(SimError::BadOption { name: "sensor bias".into(), value: x.to_string(), allowed: "finite numbers".into() });
        }
        Ok(Bias { offset })
    }
}

impl Sensor for Bias {
    fn name(&self) -> &str {
        "bias"
    }
    fn reset(&mut self, _seed: u64) {}
    fn measure(&mut self, values: &mut [f64]) {
        for (v, b) in values.iter_mut().zip(&self.offset) {
            *v += b;
        }
    }
}

/// A first-order low-pass filter `y' = omega_i (x_i - y_i)` read every `dt` (the exact
/// discretisation for an input held over each interval); the first reading passes unfiltered.
#[derive(Clone, Debug, PartialEq)]
pub struct LowPass {
    /// Bandwidths `omega_i` (rad/s, > 0).
    pub bandwidth: Vec<f64>,
    /// `1 - exp(-omega_i dt)`.
    gain: Vec<f64>,
    state: Vec<f64>,
    started: bool,
}

impl LowPass {
    /// A filter of bandwidths `bandwidth` (rad/s) read every `dt` seconds.
    ///
    /// # Errors
    ///
    /// [`SimError::BadOption`] for a bandwidth or `dt` that is not finite and > 0.
    pub fn new(bandwidth: Vec<f64>, dt: f64) -> Result<Self, SimError> {
        if let Some(x) = bandwidth.iter().find(|x| !(x.is_finite() && **x > 0.0)) {
            return Err(SimError::BadOption { name: "sensor bandwidth".into(), value: x.to_string(), allowed: "finite numbers > 0 (rad/s)".into() });
        }
        if !(dt.is_finite() && dt > 0.0) {
            return Err(SimError::BadOption { name: "sensor reading interval".into(), value: dt.to_string(), allowed: "a finite time > 0".into() });
        }
        let gain = bandwidth.iter().map(|w| 1.0 - (-w * dt).exp()).collect();
        let n = bandwidth.len();
        Ok(LowPass { bandwidth, gain, state: vec![0.0; n], started: false })
    }
}

impl Sensor for LowPass {
    fn name(&self) -> &str {
        "low_pass"
    }
    fn reset(&mut self, _seed: u64) {
        self.state.fill(0.0);
        self.started = false;
    }
    fn measure(&mut self, values: &mut [f64]) {
        if !self.started {
            self.state.copy_from_slice(values);
            self.started = true;
            return;
        }
        for ((v, y), a) in values.iter_mut().zip(self.state.iter_mut()).zip(&self.gain) {
            *y += a * (*v - *y);
            *v = *y;
        }
    }
}

/// Sensor models applied in order (noise, then quantisation, then delay, when built from a
/// scenario).
#[derive(Debug, Default)]
pub struct SensorChain {
    /// The stages, first applied first.
    pub stages: Vec<Box<dyn Sensor>>,
}

impl SensorChain {
    /// A perfect sensor.
    pub fn none() -> Self {
        SensorChain { stages: Vec::new() }
    }

    /// Whether the chain changes nothing.
    pub fn is_identity(&self) -> bool {
        self.stages.is_empty()
    }

    /// Resets every stage with the run's seed.
    pub fn reset(&mut self, seed: u64) {
        self.stages.iter_mut().for_each(|s| s.reset(seed));
    }

    /// Applies every stage in order.
    #[inline]
    pub fn measure(&mut self, values: &mut [f64]) {
        for s in &mut self.stages {
            s.measure(values);
        }
    }
}
