//! The simulated arm: true dynamics plus the effects the controller does not model (joint
//! friction, a payload change at a given time, a bounded torque disturbance).
//!
//! # Math
//!
//! ```text
//! H_k(q) q'' + C_k(q, q') q' + G_k(q) = tau_applied + d(t, q, q') - F(q')
//! F_i(q') = Fv_i q'_i + Fc_i sgn_eps(q'_i),   sgn_eps(x) = sign(x) (eps = 0) or tanh(x / eps)
//! k = 0 for t < t_payload, k = 1 after (the second set of true parameters)
//! ```
//!
//! The friction here is added to the plant only (on top of any friction the `Dynamics` model
//! itself has), so a controller model without friction terms does not know it.
//!
//! # References
//!
//! SPEC.md sections 1 and 5; Armstrong-Helouvry, Dupont & Canudas de Wit 1994, "A survey of
//! models, analysis tools and compensation methods for the control of machines with friction"
//! (viscous plus Coulomb friction, and its smoothed sign).

use std::sync::Arc;

use adaptarm_dynamics::Dynamics;

use crate::disturbance::Disturbance;
use crate::error::SimError;

/// Unmodelled joint friction `F_i(q') = Fv_i q'_i + Fc_i sgn_eps(q'_i)`.
#[derive(Clone, Debug, PartialEq)]
pub struct Friction {
    /// Viscous coefficients `Fv_i` (N m s / rad), >= 0.
    pub viscous: Vec<f64>,
    /// Coulomb levels `Fc_i` (N m), >= 0.
    pub coulomb: Vec<f64>,
    /// Velocity scale `eps` of the smoothed sign `tanh(q'/eps)`; 0 for the exact sign (with
    /// `sign(0) = 0`).
    pub smoothing: f64,
}

impl Friction {
    /// Friction with the given per-joint coefficients and exact sign.
    ///
    /// # Errors
    ///
    /// [`SimError::Shape`] when the lengths differ, [`SimError::BadOption`] for a negative or
    /// non-finite coefficient.
    pub fn new(viscous: Vec<f64>, coulomb: Vec<f64>) -> Result<Self, SimError> {
        if viscous.len() != coulomb.len() {
            return Err(SimError::Shape { argument: "friction.coulomb".into(), expected: format!("({},)", viscous.len()), actual: format!("({},)", coulomb.len()) });
        }
        for (name, v) in [("viscous", &viscous), ("coulomb", &coulomb)] {
            if let Some(x) = v.iter().find(|x| !(x.is_finite() && **x >= 0.0)) {
                return Err(SimError::BadOption { name: format!("friction.{name}"), value: x.to_string(), allowed: "finite numbers >= 0".into() });
            }
        }
        Ok(Friction { viscous, coulomb, smoothing: 0.0 })
    }

    /// Subtracts `F(q')` from `tau`.
    #[inline]
    pub fn subtract_torque(&self, qd: &[f64], tau: &mut [f64]) {
        for i in 0..tau.len() {
            let sgn = if self.smoothing > 0.0 {
                (qd[i] / self.smoothing).tanh()
            } else if qd[i] > 0.0 {
                1.0
            } else if qd[i] < 0.0 {
                -1.0
            } else {
                0.0
            };
            tau[i] -= self.viscous[i] * qd[i] + self.coulomb[i] * sgn;
        }
    }
}

/// A change of the plant's true parameters at time `time` (a payload picked up or dropped).
#[derive(Clone, Debug)]
pub struct PayloadChange {
    /// When it happens (s, > 0).
    pub time: f64,
    /// The arm after the change (same joints).
    pub dynamics: Arc<dyn Dynamics>,
    /// The true parameters after the change in the controller's parameterisation, where known
    /// (for monitors and the parameter error).
    pub true_parameters: Option<Vec<f64>>,
}

/// The simulated arm and the effects acting on it.
#[derive(Clone, Debug)]
pub struct Plant {
    /// The true dynamics (before any payload change).
    pub dynamics: Arc<dyn Dynamics>,
    /// Unmodelled friction.
    pub friction: Option<Friction>,
    /// A change of parameters during the run.
    pub payload: Option<PayloadChange>,
    /// A torque disturbance.
    pub disturbance: Option<Arc<dyn Disturbance>>,
}

impl Plant {
    /// The arm `dynamics` with no added effect.
    pub fn new(dynamics: Arc<dyn Dynamics>) -> Self {
        Plant { dynamics, friction: None, payload: None, disturbance: None }
    }

    /// Adds unmodelled friction.
    pub fn with_friction(mut self, friction: Friction) -> Self {
        self.friction = Some(friction);
        self
    }

    /// Adds a payload change.
    pub fn with_payload(mut self, payload: PayloadChange) -> Self {
        self.payload = Some(payload);
        self
    }

    /// Adds a torque disturbance.
    pub fn with_disturbance(mut self, disturbance: Arc<dyn Disturbance>) -> Self {
        self.disturbance = Some(disturbance);
        self
    }

    /// Number of joints.
    pub fn dof(&self) -> usize {
        self.dynamics.dof()
    }

    /// Checks that every part has the arm's number of joints.
    ///
    /// # Errors
    ///
    /// [`SimError::Shape`] naming the part; [`SimError::BadOption`] for a payload time <= 0.
    pub fn check(&self) -> Result<(), SimError> {
        let n = self.dof();
        let shape = |argument: &str, len: usize| SimError::Shape { argument: argument.into(), expected: format!("({n},)"), actual: format!("({len},)") };
        if let Some(f) = &self.friction {
            if f.viscous.len() != n {
                return Err(shape("friction.viscous", f.viscous.len()));
            }
            if f.coulomb.len() != n {
                return Err(shape("friction.coulomb", f.coulomb.len()));
            }
        }
        if let Some(p) = &self.payload {
            if p.dynamics.dof() != n {
                return Err(shape("payload arm joints", p.dynamics.dof()));
            }
            if !(p.time > 0.0 && p.time.is_finite()) {
                return Err(SimError::BadOption { name: "payload.time".into(), value: p.time.to_string(), allowed: "a finite time > 0".into() });
            }
        }
        if let Some(d) = &self.disturbance {
            if d.dof() != n {
                return Err(shape("disturbance", d.dof()));
            }
        }
        Ok(())
    }
}
