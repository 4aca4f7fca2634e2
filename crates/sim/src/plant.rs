//! The plant interface ([`Plant`]: what the engine integrates) and its first implementation,
//! [`ArmPlant`]: one arm's true dynamics plus the effects the controller does not model (joint
//! friction, a payload change at a given time, a bounded torque disturbance).
//!
//! A plant declares its sizes (configuration `nq`, velocity `nv`, input `nu`, integrated state),
//! its state derivative for a held input, where its joint positions and velocities are in the
//! state (what sensors measure and the log's `q`, `qd`), the times at which its parameters switch,
//! the extra arrays it logs, and optionally its energy, its constraint residual and the mass
//! matrix the passivity monitors need. The engine ([`crate::ClosedLoop`]) knows nothing else of
//! it, so a cooperative plant of several arms holding one object, or an outside physics engine,
//! plugs in without touching the engine.
//!
//! # Math (the arm plant)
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

use adaptarm_dynamics::{Dynamics, Workspace};
use nalgebra::DMatrix;

use crate::disturbance::Disturbance;
use crate::error::{SimError, StepError};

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

/// What the engine integrates: a system `x' = f(t, x, u)` with joint positions and velocities in
/// its state and the torque `u` held by the controller (see the module documentation).
///
/// The per-step methods (`derivative`, `log`, `energy`, `mass_matrix`, ...) must not allocate;
/// scratch space is part of the plant, made at construction.
pub trait Plant: Send + std::fmt::Debug {
    /// A short name (`"arm"`, ...).
    fn name(&self) -> &str;

    /// Number of joint positions `nq` (what the position sensors see and the log's `q`).
    fn nq(&self) -> usize;

    /// Number of joint velocities `nv` (the log's `qd`).
    fn nv(&self) -> usize;

    /// Number of inputs `nu` (the torques the controller sends).
    fn nu(&self) -> usize;

    /// Length of the integrated state (`nq + nv` unless the plant integrates more).
    fn state_dim(&self) -> usize {
        self.nq() + self.nv()
    }

    /// The names of the joints (`nq` long).
    fn joint_names(&self) -> Vec<String>;

    /// Checks the plant's parts against each other.
    ///
    /// # Errors
    ///
    /// [`SimError::Shape`] or [`SimError::BadOption`] naming the part.
    fn check(&self) -> Result<(), SimError>;

    /// The state at the start from joint positions and velocities.
    ///
    /// # Errors
    ///
    /// [`SimError::Shape`] for wrong lengths; a plant may refuse a state it cannot start from.
    fn initial_state(&mut self, q0: &[f64], qd0: &[f64], x0: &mut [f64]) -> Result<(), SimError> {
        let (nq, nv) = (self.nq(), self.nv());
        if q0.len() != nq || qd0.len() != nv || x0.len() != self.state_dim() {
            return Err(SimError::Shape { argument: "initial state".into(), expected: format!("({nq},) and ({nv},)"), actual: format!("({},) and ({},)", q0.len(), qd0.len()) });
        }
        x0[..nq].copy_from_slice(q0);
        x0[nq..nq + nv].copy_from_slice(qd0);
        Ok(())
    }

    /// The joint positions in state `x`.
    fn positions<'a>(&self, x: &'a [f64]) -> &'a [f64] {
        &x[..self.nq()]
    }

    /// The joint velocities in state `x`.
    fn velocities<'a>(&self, x: &'a [f64]) -> &'a [f64] {
        &x[self.nq()..self.nq() + self.nv()]
    }

    /// `dx = f(t, x, u)` for the held input `u` (`nu` long).
    ///
    /// # Errors
    ///
    /// A [`StepError`] when the dynamics cannot be evaluated.
    fn derivative(&mut self, t: f64, x: &[f64], u: &[f64], dx: &mut [f64]) -> Result<(), StepError>;

    /// Whether the plant integrates itself (an outside physics engine such as MuJoCo): the engine
    /// then calls [`Plant::step`] over each control period instead of integrating
    /// [`Plant::derivative`], and only the sampled mode is allowed. `false` by default.
    fn steps_itself(&self) -> bool {
        false
    }

    /// Advances the state `x` from `t0` to `t1` under the held input `u` by the plant's own
    /// integrator (a plant that [`Plant::steps_itself`]).
    ///
    /// # Errors
    ///
    /// A [`StepError`] when the step fails; the default (a plant the engine integrates) always
    /// refuses.
    fn step(&mut self, _t0: f64, _t1: f64, _u: &[f64], _x: &mut [f64]) -> Result<(), StepError> {
        Err(StepError::NonFinite { what: "a step of a plant that does not integrate itself" })
    }

    /// The times at which the plant's parameters switch, increasing (the integrator steps onto
    /// each); empty by default.
    fn switch_times(&self) -> Vec<f64> {
        Vec::new()
    }

    /// Switches to parameter segment `segment` (1 after the first switch time, ...).
    fn set_segment(&mut self, _segment: usize) {}

    /// The effects of the plant a controller's model could not know (friction, disturbances,
    /// parameter switches), in words; empty for an ideal plant. The passivity theory promises its
    /// inequalities only for an ideal plant.
    fn unmodelled_effects(&self) -> Vec<String>;

    /// Whether [`Plant::unmodelled_effects`] is empty.
    fn is_ideal(&self) -> bool {
        self.unmodelled_effects().is_empty()
    }

    /// The true parameters of segment `segment` in a parameterisation of `p` entries, where the
    /// plant knows them (for monitors and parameter errors).
    fn true_parameters(&self, _segment: usize, _p: usize) -> Option<Vec<f64>> {
        None
    }

    /// The extra arrays the plant logs, `(name, width)`, besides `q` and `qd`.
    fn log_signals(&self) -> Vec<(String, usize)> {
        Vec::new()
    }

    /// Number of extra measured values the plant offers a controller besides `q` and `q'` (the
    /// cooperative plant's grasp wrenches, `N m`); 0 by default.
    fn extra_measurement_dim(&self) -> usize {
        0
    }

    /// The extra measurement at `(t, x)` under the input `u` held until `t` (a sensor reads the
    /// instant before the new torque), into `out`. Nothing by default.
    fn extra_measurement(&mut self, _t: f64, _x: &[f64], _u: &[f64], _out: &mut [f64]) {}

    /// The input held at the instant about to be logged, given by the engine before each
    /// [`Plant::log`] (a plant whose logged arrays depend on the input, such as contact
    /// wrenches, keeps it). Ignored by default.
    fn set_logged_input(&mut self, _u: &[f64]) {}

    /// The values of [`Plant::log_signals`] at `(t, x)`, concatenated into `out`.
    fn log(&mut self, _t: f64, _x: &[f64], _out: &mut [f64]) {}

    /// The plant's total energy at `x`, where it has one.
    fn energy(&mut self, _x: &[f64]) -> Option<f64> {
        None
    }

    /// How far `x` is from satisfying the plant's constraints (0 for an unconstrained plant).
    fn constraint_residual(&mut self, _x: &[f64]) -> Option<f64> {
        None
    }

    /// The mass matrix `H(q)` in the joint velocities (`nv x nv`) at `x`, for the passivity
    /// monitors' storage `v^T H v / 2`; `Ok(false)` when the plant has none.
    ///
    /// # Errors
    ///
    /// The dynamics' error.
    fn mass_matrix(&mut self, _x: &[f64], _h: &mut DMatrix<f64>) -> Result<bool, StepError> {
        Ok(false)
    }
}

/// One simulated arm and the effects acting on it: `H(q) q'' + C q' + G = u + d(t) - F(q')`,
/// state `x = [q, q']`.
#[derive(Debug)]
pub struct ArmPlant {
    /// The true dynamics (before any payload change).
    pub dynamics: Arc<dyn Dynamics>,
    /// Unmodelled friction.
    pub friction: Option<Friction>,
    /// A change of parameters during the run.
    pub payload: Option<PayloadChange>,
    /// A torque disturbance.
    pub disturbance: Option<Arc<dyn Disturbance>>,
    segment: usize,
    workspaces: Vec<Workspace>,
    tau_plant: Vec<f64>,
}

impl Clone for ArmPlant {
    fn clone(&self) -> Self {
        ArmPlant {
            dynamics: self.dynamics.clone(),
            friction: self.friction.clone(),
            payload: self.payload.clone(),
            disturbance: self.disturbance.clone(),
            segment: 0,
            workspaces: self.workspaces.iter().map(|_| self.dynamics.workspace()).collect(),
            tau_plant: self.tau_plant.clone(),
        }
    }
}

impl ArmPlant {
    /// The arm `dynamics` with no added effect.
    pub fn new(dynamics: Arc<dyn Dynamics>) -> Self {
        let n = dynamics.dof();
        let workspaces = vec![dynamics.workspace()];
        ArmPlant { dynamics, friction: None, payload: None, disturbance: None, segment: 0, workspaces, tau_plant: vec![0.0; n] }
    }

    /// Adds unmodelled friction.
    pub fn with_friction(mut self, friction: Friction) -> Self {
        self.friction = Some(friction);
        self
    }

    /// Adds a payload change.
    pub fn with_payload(mut self, payload: PayloadChange) -> Self {
        self.workspaces = vec![self.dynamics.workspace(), payload.dynamics.workspace()];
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

}

/// The arm of parameter segment `s`: before the payload change (0) or after it (1).
#[inline]
fn segment_arm<'a>(dynamics: &'a Arc<dyn Dynamics>, payload: &'a Option<PayloadChange>, s: usize) -> &'a dyn Dynamics {
    match (payload, s) {
        (Some(p), 1) => p.dynamics.as_ref(),
        _ => dynamics.as_ref(),
    }
}

impl Plant for ArmPlant {
    fn name(&self) -> &str {
        "arm"
    }

    fn nq(&self) -> usize {
        self.dynamics.dof()
    }

    fn nv(&self) -> usize {
        self.dynamics.dof()
    }

    fn nu(&self) -> usize {
        self.dynamics.dof()
    }

    fn joint_names(&self) -> Vec<String> {
        self.dynamics.joint_names().to_vec()
    }

    /// Checks that every part has the arm's number of joints.
    fn check(&self) -> Result<(), SimError> {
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

    /// `q'' = FD(q, q', u + d(t) - F(q'))` of the current segment.
    #[inline]
    fn derivative(&mut self, t: f64, x: &[f64], u: &[f64], dx: &mut [f64]) -> Result<(), StepError> {
        let n = self.dynamics.dof();
        let (q, qd) = x.split_at(n);
        let (dq, dqd) = dx.split_at_mut(n);
        let tau: &[f64] = if self.disturbance.is_none() && self.friction.is_none() {
            u
        } else {
            self.tau_plant.copy_from_slice(u);
            if let Some(d) = &self.disturbance {
                d.add_torque(t, q, qd, &mut self.tau_plant);
            }
            if let Some(f) = &self.friction {
                f.subtract_torque(qd, &mut self.tau_plant);
            }
            &self.tau_plant
        };
        let s = self.segment;
        let arm = segment_arm(&self.dynamics, &self.payload, s);
        arm.forward_dynamics(&mut self.workspaces[s], q, qd, tau, dqd)?;
        dq.copy_from_slice(qd);
        Ok(())
    }

    fn switch_times(&self) -> Vec<f64> {
        self.payload.as_ref().map(|p| vec![p.time]).unwrap_or_default()
    }

    fn set_segment(&mut self, segment: usize) {
        self.segment = segment.min(self.workspaces.len() - 1);
    }

    fn unmodelled_effects(&self) -> Vec<String> {
        let mut out = Vec::new();
        if self.friction.is_some() {
            out.push("unmodelled joint friction".to_string());
        }
        if self.disturbance.is_some() {
            out.push("a torque disturbance".to_string());
        }
        if let Some(p) = &self.payload {
            out.push(format!("a payload change at t = {} s", p.time));
        }
        out
    }

    fn true_parameters(&self, segment: usize, p: usize) -> Option<Vec<f64>> {
        match (segment, &self.payload) {
            (0, _) => (self.dynamics.num_parameters() == p).then(|| self.dynamics.parameters()),
            (1, Some(pl)) => pl.true_parameters.clone().or_else(|| (pl.dynamics.num_parameters() == p).then(|| pl.dynamics.parameters())),
            _ => None,
        }
    }

    fn energy(&mut self, x: &[f64]) -> Option<f64> {
        let n = self.dynamics.dof();
        let s = self.segment;
        let arm = segment_arm(&self.dynamics, &self.payload, s);
        let ws = &mut self.workspaces[s];
        let k = arm.kinetic_energy(ws, &x[..n], &x[n..2 * n]).ok()?;
        let u = arm.potential_energy(ws, &x[..n]).ok()?;
        Some(k + u)
    }

    fn mass_matrix(&mut self, x: &[f64], h: &mut DMatrix<f64>) -> Result<bool, StepError> {
        let n = self.dynamics.dof();
        let s = self.segment;
        let arm = segment_arm(&self.dynamics, &self.payload, s);
        arm.mass_matrix(&mut self.workspaces[s], &x[..n], h)?;
        Ok(true)
    }
}
