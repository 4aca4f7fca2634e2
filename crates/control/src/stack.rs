//! The controller stack: one object that is the whole adaptive controller, driven the same way by
//! adaptarm's engine, by Python, by C and by a user's own loop (MuJoCo, a robot's 1 kHz callback).
//!
//! # Block
//!
//! * Owns: the controller's model of the arm and its workspace, the [`Controller`] (KCO89 eq. 3.2
//!   structure), the [`AdaptationLaw`] with its robust modifications (or none: fixed `theta^`), the
//!   [`VelocitySource`] (measured, one-step finite difference, or an [`crate::Observer`]), the
//!   [`Trajectory`] and the software [`TorqueLimits`].
//! * Inputs per step: time `t_k`, measured positions `q_k`, and the measured velocity `q'_k` when
//!   the velocity source is [`VelocitySource::Measured`] (otherwise none).
//! * Output per step: the torque `tau_k` to hold until the next step.
//! * State: `z = [x_ctrl, x_law, x_obs]` (controller filters, estimates and law filters, observer),
//!   plus the discrete memory of the sampled controller (the pending derivative, the previous
//!   position for finite differences, the previous torque, the rate limiter's memory, the last
//!   time). [`ControllerStack::state`] and [`ControllerStack::set_state`] save and restore all of
//!   it, so a controller resumes bit for bit.
//!
//! # Sampled use ([`ControllerStack::step`]): zero-order hold, forward Euler
//!
//! ```text
//! z_k       = z_{k-1} + (t_k - t_{k-1}) z'_{k-1}                    (not at the first step)
//! qd_hat_k  = q'_k | (q_k - q_{k-1}) / (t_k - t_{k-1}) | observer output at (z_k, q_k, tau_{k-1})
//! (f1, f2, f3, v)_k = controller signals at (t_k, q_k, qd_hat_k, q_d(t_k), ...)
//! theta^_k  = law output at z_k;  Phi_k = Y(q, qd_hat, f2, f1) at regressor_point
//! tau_k     = limits(Phi_k theta^_k - K_D f3_k)                    (held over [t_k, t_{k+1}))
//! z'_k      = the derivatives of the controller, law and observer states at sample k
//! ```
//!
//! This is exactly the discretisation of the engine's sampled mode. At the first step after a
//! reset (sample 0) the finite difference gives `qd_hat = 0`, the rate limit passes the command
//! unchanged, and a law that filters the motion (composite adaptation) starts its filters so that
//! its filtered identity holds from that step. A stack that was never reset resets itself at its
//! first step from that step's measurement.
//!
//! # Continuous use
//!
//! For a loop that integrates the controller together with the plant (KCO89's continuous-time
//! case), the caller owns `z`: [`ControllerStack::continuous_initial_state`] gives `z(0)`,
//! [`ControllerStack::continuous_outputs`] the torque at `(t, q, q', z)` and
//! [`ControllerStack::continuous_derivative`] `z'`. Finite differences and rate limits need the
//! sampled use.
//!
//! # Allocation and errors
//!
//! Everything is allocated by [`ControllerStack::new`]; `step`, `state_into`, `set_state` and the
//! continuous calls allocate nothing. Every public call checks lengths and finiteness and returns
//! [`ControlError`]; nothing panics.
//!
//! # References
//!
//! Kelly, Carelli & Ortega 1989, eq. 3.2 (the structure) and section 3 (laws designed apart from
//! the controller); Pagilla & Tomizuka 2001, section 5 (sampled at 4 ms, zero-order hold);
//! Franklin, Powell & Workman 1998, *Digital Control of Dynamic Systems*, ch. 4 (zero-order hold,
//! forward-Euler discretisation); Drake's `systems/primitives/zero_order_hold.h`.

use std::sync::Arc;

use adaptarm_dynamics::{Dynamics, Workspace};
use nalgebra::DMatrix;

use crate::adaptation::{AdaptationInputs, AdaptationLaw};
use crate::controller::{kco89_regressor, kco89_torque_sum, Controller, Measurement, Reference, Signals};
use crate::error::ControlError;
use crate::loop_controller::{ControllerInfo, LoopController};
use crate::observer::ObserverInputs;
use crate::torque_limits::TorqueLimits;
use crate::trajectory::Trajectory;
use crate::velocity_source::VelocitySource;

/// Where a sampled stack is in its life.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Phase {
    /// Never reset: the first step resets from its own measurement.
    Unstarted,
    /// Reset: the next step is sample 0.
    Reset,
    /// Past sample 0.
    Running,
}

impl Phase {
    fn code(self) -> f64 {
        match self {
            Phase::Unstarted => 0.0,
            Phase::Reset => 1.0,
            Phase::Running => 2.0,
        }
    }

    fn from_code(x: f64) -> Option<Self> {
        match x {
            0.0 => Some(Phase::Unstarted),
            1.0 => Some(Phase::Reset),
            2.0 => Some(Phase::Running),
            _ => None,
        }
    }
}

/// The parts of a [`ControllerStack`], checked and assembled by [`ControllerStack::new`].
#[derive(Debug)]
pub struct StackParts {
    /// The controller's model of the arm (its regressor; its parameters are the default
    /// `theta^(0)`).
    pub model: Arc<dyn Dynamics>,
    /// The controller.
    pub controller: Arc<dyn Controller>,
    /// The adaptation law (`None`: `theta^` stays at `theta^(0)`).
    pub adaptation: Option<Box<dyn AdaptationLaw>>,
    /// Where the controller's velocity comes from.
    pub velocity: VelocitySource,
    /// The desired motion.
    pub trajectory: Arc<dyn Trajectory>,
    /// Software torque limits.
    pub limits: TorqueLimits,
    /// `theta^(0)`; default the model's parameters.
    pub theta0: Option<Vec<f64>>,
}

impl StackParts {
    /// The controller with its model, following `trajectory`, with no adaptation, measured
    /// velocity and no torque limit.
    pub fn new(model: Arc<dyn Dynamics>, controller: Arc<dyn Controller>, trajectory: Arc<dyn Trajectory>) -> Self {
        StackParts { model, controller, adaptation: None, velocity: VelocitySource::Measured, trajectory, limits: TorqueLimits::none(), theta0: None }
    }

    /// Sets the adaptation law.
    pub fn with_adaptation(mut self, law: Box<dyn AdaptationLaw>) -> Self {
        self.adaptation = Some(law);
        self
    }

    /// Sets the velocity source.
    pub fn with_velocity(mut self, velocity: VelocitySource) -> Self {
        self.velocity = velocity;
        self
    }

    /// Sets the torque limits.
    pub fn with_limits(mut self, limits: TorqueLimits) -> Self {
        self.limits = limits;
        self
    }

    /// Sets `theta^(0)`.
    pub fn with_theta0(mut self, theta0: Vec<f64>) -> Self {
        self.theta0 = Some(theta0);
        self
    }
}

/// A whole adaptive controller: model, controller, law, velocity source, trajectory, torque limits
/// and their state (see the module documentation).
#[derive(Debug)]
pub struct ControllerStack {
    n: usize,
    p: usize,
    nc: usize,
    na: usize,
    no: usize,
    model: Arc<dyn Dynamics>,
    ws: Workspace,
    controller: Arc<dyn Controller>,
    k_d: Vec<f64>,
    law: Option<Box<dyn AdaptationLaw>>,
    needs_filter: bool,
    velocity: VelocitySource,
    trajectory: Arc<dyn Trajectory>,
    limits: TorqueLimits,
    theta0: Vec<f64>,
    /// Whether `tau_prev` is an input of a block (laws with filter inputs, observers).
    keep_previous_torque: bool,
    // sampled state
    z: Vec<f64>,
    dz: Vec<f64>,
    q_prev: Vec<f64>,
    tau_prev: Vec<f64>,
    t_last: f64,
    phase: Phase,
    // outputs and scratch
    reference_t: f64,
    q_d: Vec<f64>,
    qd_d: Vec<f64>,
    qdd_d: Vec<f64>,
    qd_c: Vec<f64>,
    /// The positions of the last evaluation (what the controller measured).
    q_last: Vec<f64>,
    signals: Signals,
    phi: DMatrix<f64>,
    y_p: DMatrix<f64>,
    y_g: DMatrix<f64>,
    theta_hat: Vec<f64>,
    tau_cmd: Vec<f64>,
    tau: Vec<f64>,
}

fn shape(argument: &str, expected: usize, actual: usize) -> ControlError {
    ControlError::Shape { argument: argument.into(), expected: format!("({expected},)"), actual: format!("({actual},)") }
}

fn finite(argument: &str, x: &[f64]) -> Result<(), ControlError> {
    match x.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(ControlError::NonFinite { argument: argument.into(), index, value: x[index] }),
        None => Ok(()),
    }
}

fn checked(argument: &str, x: &[f64], n: usize) -> Result<(), ControlError> {
    if x.len() != n {
        return Err(shape(argument, n, x.len()));
    }
    finite(argument, x)
}

impl ControllerStack {
    /// Checks the parts against each other and allocates everything the stack will need.
    ///
    /// # Errors
    ///
    /// [`ControlError::Shape`] for parts of different sizes (controller, trajectory, observer,
    /// limits, law against the model) or a `theta0` of the wrong length; [`ControlError::NonFinite`]
    /// for a non-finite `theta0`; the law's own shape check.
    pub fn new(parts: StackParts) -> Result<Self, ControlError> {
        let StackParts { model, controller, adaptation, velocity, trajectory, limits, theta0 } = parts;
        let n = model.dof();
        let p = model.num_parameters();
        if controller.dof() != n {
            return Err(shape("controller joints", n, controller.dof()));
        }
        if controller.k_d().len() != n {
            return Err(shape("controller K_D", n, controller.k_d().len()));
        }
        if trajectory.dof() != n {
            return Err(shape("trajectory joints", n, trajectory.dof()));
        }
        if let Some(law) = &adaptation {
            if law.num_parameters() != p {
                return Err(shape("adaptation law parameters", p, law.num_parameters()));
            }
        }
        if let VelocitySource::Observer(o) = &velocity {
            if o.dof() != n {
                return Err(shape("observer joints", n, o.dof()));
            }
        }
        if let Some(m) = limits.dof() {
            if m != n {
                return Err(shape("torque limits", n, m));
            }
        }
        let theta0 = match theta0 {
            Some(t) => {
                checked("theta0", &t, p)?;
                t
            }
            None => model.parameters(),
        };
        let nc = controller.state_dim();
        let na = adaptation.as_ref().map_or(0, |l| l.state_dim());
        let no = velocity.state_dim();
        let needs_filter = adaptation.as_ref().is_some_and(|l| l.needs_filter_inputs());
        let keep_previous_torque = needs_filter || matches!(velocity, VelocitySource::Observer(_));
        let ws = model.workspace();
        let k_d = controller.k_d().to_vec();
        let theta_hat0 = theta0.clone();
        let stack = ControllerStack {
            n,
            p,
            nc,
            na,
            no,
            ws,
            controller,
            k_d,
            law: adaptation,
            needs_filter,
            velocity,
            trajectory,
            limits,
            theta0,
            keep_previous_torque,
            z: vec![0.0; nc + na + no],
            dz: vec![0.0; nc + na + no],
            q_prev: vec![0.0; n],
            tau_prev: vec![0.0; n],
            t_last: 0.0,
            phase: Phase::Unstarted,
            reference_t: f64::NAN,
            q_d: vec![0.0; n],
            qd_d: vec![0.0; n],
            qdd_d: vec![0.0; n],
            qd_c: vec![0.0; n],
            q_last: vec![0.0; n],
            signals: Signals::new(n),
            phi: DMatrix::zeros(n, p),
            y_p: if needs_filter { DMatrix::zeros(n, p) } else { DMatrix::zeros(0, 0) },
            y_g: if needs_filter { DMatrix::zeros(n, p) } else { DMatrix::zeros(0, 0) },
            // the estimate reads theta^(0) from the start, before any reset
            theta_hat: theta_hat0,
            tau_cmd: vec![0.0; n],
            tau: vec![0.0; n],
            model,
        };
        if let Some(law) = &stack.law {
            let inputs = AdaptationInputs { t: 0.0, phi: &stack.phi, v: &stack.signals.v, y_p: &stack.y_p, y_g: &stack.y_g, tau: &stack.tau };
            law.check_inputs(&inputs)?;
        }
        let mut stack = stack;
        if let Some(law) = &stack.law {
            let (_, rest) = stack.z.split_at_mut(stack.nc);
            law.initial_state(&stack.theta0, &mut rest[..stack.na]);
        }
        Ok(stack)
    }

    // ---- what it is --------------------------------------------------------------------------

    /// Number of joints `n` (of `q`, `q'` and `tau`).
    pub fn dof(&self) -> usize {
        self.n
    }

    /// Number of estimated parameters `p` (the model's).
    pub fn num_parameters(&self) -> usize {
        self.p
    }

    /// Lengths of `[x_ctrl, x_law, x_obs]`.
    pub fn state_dims(&self) -> (usize, usize, usize) {
        (self.nc, self.na, self.no)
    }

    /// Length of `z = [x_ctrl, x_law, x_obs]`, the part a continuous-time loop integrates.
    pub fn continuous_state_dim(&self) -> usize {
        self.nc + self.na + self.no
    }

    /// The controller's model of the arm.
    pub fn model(&self) -> &Arc<dyn Dynamics> {
        &self.model
    }

    /// The controller.
    pub fn controller(&self) -> &Arc<dyn Controller> {
        &self.controller
    }

    /// The adaptation law, if any.
    pub fn adaptation(&self) -> Option<&dyn AdaptationLaw> {
        self.law.as_deref()
    }

    /// The velocity source.
    pub fn velocity_source(&self) -> &VelocitySource {
        &self.velocity
    }

    /// The desired motion.
    pub fn trajectory(&self) -> &Arc<dyn Trajectory> {
        &self.trajectory
    }

    /// The torque limits.
    pub fn limits(&self) -> &TorqueLimits {
        &self.limits
    }

    /// `theta^(0)`.
    pub fn theta0(&self) -> &[f64] {
        &self.theta0
    }

    /// Whether each step needs the measured velocity ([`VelocitySource::Measured`]).
    pub fn needs_measured_velocity(&self) -> bool {
        self.velocity.needs_measured_velocity()
    }

    // ---- outputs of the last evaluation --------------------------------------------------------

    /// `theta^` used in the last torque.
    pub fn theta_hat(&self) -> &[f64] {
        &self.theta_hat
    }

    /// The last torque sent (after the limits).
    pub fn torque(&self) -> &[f64] {
        &self.tau
    }

    /// The last torque commanded (`Phi theta^ - K_D f3`, before the limits).
    pub fn torque_command(&self) -> &[f64] {
        &self.tau_cmd
    }

    /// The last signals `f1, f2, f3, v`.
    pub fn signals(&self) -> &Signals {
        &self.signals
    }

    /// The last `Phi` (n x p).
    pub fn phi(&self) -> &DMatrix<f64> {
        &self.phi
    }

    /// `Phi theta^` of the last evaluation into `out` (n), which is `tau_cmd + K_D f3`.
    pub fn phi_theta_hat(&self, out: &mut [f64]) -> Result<(), ControlError> {
        if out.len() != self.n {
            return Err(shape("out", self.n, out.len()));
        }
        let phi = self.phi.as_slice();
        for (i, o) in out.iter_mut().enumerate() {
            let mut sum = 0.0;
            for (j, th) in self.theta_hat.iter().enumerate() {
                sum += phi[j * self.n + i] * th;
            }
            *o = sum;
        }
        Ok(())
    }

    /// The positions the controller measured in the last evaluation.
    pub fn measured_positions(&self) -> &[f64] {
        &self.q_last
    }

    /// The velocity the controller used in the last evaluation (`qd_hat`).
    pub fn velocity_estimate(&self) -> &[f64] {
        &self.qd_c
    }

    /// `q_d, q'_d, q''_d` of the last evaluation.
    pub fn reference(&self) -> (&[f64], &[f64], &[f64]) {
        (&self.q_d, &self.qd_d, &self.qdd_d)
    }

    /// The sampled state `z = [x_ctrl, x_law, x_obs]` at the last step (before its update).
    pub fn internal_state(&self) -> &[f64] {
        &self.z
    }

    /// Whether the sampled state `z` and its pending derivative are finite (a diverging law or
    /// observer makes them NaN or infinite before the torque shows it).
    pub fn is_finite(&self) -> bool {
        self.z.iter().chain(&self.dz).all(|v| v.is_finite())
    }

    /// The time of the last step (or of the reset); `None` before either.
    pub fn last_time(&self) -> Option<f64> {
        (self.phase != Phase::Unstarted).then_some(self.t_last)
    }

    // ---- sampled use -------------------------------------------------------------------------

    /// `q_d, q'_d, q''_d` at `t`, evaluated once per distinct time (a pure function of `t`).
    #[inline]
    fn evaluate_reference(&mut self, t: f64) {
        if t.to_bits() == self.reference_t.to_bits() {
            return;
        }
        self.trajectory.evaluate(t, &mut self.q_d, &mut self.qd_d, &mut self.qdd_d);
        self.reference_t = t;
    }

    /// Resets the stack to time `t0` and the arm's state `(q0, q'0)`: the controller, law and
    /// observer states start as at sample 0 (`theta^ = theta^(0)`, the observer at `q0`, the
    /// KCO89 filter as its start rule says), the memory is forgotten, and the next
    /// [`ControllerStack::step`] is sample 0 (at any time `>= t0`).
    ///
    /// `qd0` is the measured velocity; it is required when the velocity source is
    /// [`VelocitySource::Measured`] and ignored otherwise.
    ///
    /// # Errors
    ///
    /// [`ControlError::Shape`] or [`ControlError::NonFinite`] for `q0`, `qd0` or `t0`;
    /// [`ControlError::MissingVelocity`] without `qd0` when it is needed.
    pub fn reset(&mut self, t0: f64, q0: &[f64], qd0: Option<&[f64]>) -> Result<(), ControlError> {
        finite("t0", &[t0])?;
        checked("q0", q0, self.n)?;
        if let Some(qd) = qd0 {
            checked("qd0", qd, self.n)?;
        }
        if self.needs_measured_velocity() && qd0.is_none() {
            return Err(ControlError::MissingVelocity);
        }
        self.evaluate_reference(t0);
        self.tau_prev.fill(0.0);
        self.dz.fill(0.0);
        self.limits.reset();
        let (xc, rest) = self.z.split_at_mut(self.nc);
        let (xa, xo) = rest.split_at_mut(self.na);
        let r = Reference { q_d: &self.q_d, qd_d: &self.qd_d, qdd_d: &self.qdd_d };
        match &self.velocity {
            VelocitySource::Measured => {
                if let Some(v) = qd0 {
                    self.qd_c.copy_from_slice(v);
                }
            }
            VelocitySource::FiniteDifference => {
                self.q_prev.copy_from_slice(q0);
                self.qd_c.fill(0.0);
            }
            VelocitySource::Observer(o) => {
                o.initial_state(q0, xo);
                let inputs = ObserverInputs { t: t0, q: q0, tau: &self.tau_prev, reference: &r };
                o.estimate(xo, &inputs, &mut self.qd_c);
            }
        }
        let m = Measurement { t: t0, q: q0, qd: &self.qd_c };
        self.controller.initial_state(&m, &r, xc);
        if let Some(law) = &self.law {
            law.initial_state(&self.theta0, xa);
        }
        self.theta_hat.copy_from_slice(&self.theta0);
        self.t_last = t0;
        self.phase = Phase::Reset;
        Ok(())
    }

    /// One sample of the controller at `t`: advances the internal states over the time since the
    /// previous step (forward Euler), estimates the velocity, computes the torque and writes it
    /// into `tau_out` (n), to be held until the next step.
    ///
    /// `qd` is the measured velocity: required with [`VelocitySource::Measured`], ignored
    /// otherwise (pass `None`).
    ///
    /// # Errors
    ///
    /// [`ControlError::Shape`] / [`ControlError::NonFinite`] for `q`, `qd`, `t` or `tau_out`;
    /// [`ControlError::TimeNotIncreasing`] for a time not after the previous step's (or before
    /// the reset's); [`ControlError::MissingVelocity`]. These leave the stack as it was. A
    /// [`ControlError::Dynamics`] error of the model (a state the model cannot evaluate) comes
    /// after the states were advanced: call [`ControllerStack::reset`] or
    /// [`ControllerStack::set_state`] before stepping on.
    pub fn step(&mut self, t: f64, q: &[f64], qd: Option<&[f64]>, tau_out: &mut [f64]) -> Result<(), ControlError> {
        if tau_out.len() != self.n {
            return Err(shape("tau_out", self.n, tau_out.len()));
        }
        self.advance(t, q, qd)?;
        tau_out.copy_from_slice(&self.tau);
        Ok(())
    }

    /// [`ControllerStack::step`] without an output buffer: the torque is then
    /// [`ControllerStack::torque`].
    ///
    /// # Errors
    ///
    /// As [`ControllerStack::step`].
    pub fn advance(&mut self, t: f64, q: &[f64], qd: Option<&[f64]>) -> Result<(), ControlError> {
        finite("t", &[t])?;
        checked("q", q, self.n)?;
        let qd = if self.needs_measured_velocity() {
            let v = qd.ok_or(ControlError::MissingVelocity)?;
            checked("qd", v, self.n)?;
            Some(v)
        } else {
            None
        };
        match self.phase {
            Phase::Unstarted => self.reset(t, q, qd)?,
            Phase::Reset if t < self.t_last => return Err(ControlError::TimeNotIncreasing { t, previous: self.t_last }),
            Phase::Running if t <= self.t_last => return Err(ControlError::TimeNotIncreasing { t, previous: self.t_last }),
            _ => {}
        }
        let mut z = std::mem::take(&mut self.z);
        let mut dz = std::mem::take(&mut self.dz);
        let mut qc = std::mem::take(&mut self.qd_c);
        let result = self.sample(t, q, qd, &mut z, &mut dz, &mut qc);
        self.z = z;
        self.dz = dz;
        self.qd_c = qc;
        result
    }

    /// The body of a sampled step on the stack's own `z`, `z'` and velocity buffers.
    #[inline]
    fn sample(&mut self, t: f64, q: &[f64], qd: Option<&[f64]>, z: &mut [f64], dz: &mut [f64], qc: &mut [f64]) -> Result<(), ControlError> {
        let first = self.phase == Phase::Reset;
        let dt = t - self.t_last;
        if !first {
            // z_k = z_{k-1} + (t_k - t_{k-1}) z'_{k-1}
            for (zi, di) in z.iter_mut().zip(dz.iter()) {
                *zi += dt * di;
            }
        }
        self.evaluate_reference(t);
        let (nc, na) = (self.nc, self.na);
        {
            let r = Reference { q_d: &self.q_d, qd_d: &self.qd_d, qdd_d: &self.qdd_d };
            match &self.velocity {
                VelocitySource::Measured => {
                    if let Some(v) = qd {
                        qc.copy_from_slice(v);
                    }
                }
                VelocitySource::FiniteDifference => {
                    // qd_hat_0 = 0;  qd_hat_k = (y_k - y_{k-1}) / (t_k - t_{k-1})
                    if first {
                        qc.fill(0.0);
                    } else {
                        for i in 0..self.n {
                            qc[i] = (q[i] - self.q_prev[i]) / dt;
                        }
                    }
                    self.q_prev.copy_from_slice(q);
                }
                VelocitySource::Observer(o) => {
                    let inputs = ObserverInputs { t, q, tau: &self.tau_prev, reference: &r };
                    o.estimate(&z[nc + na..], &inputs, qc);
                }
            }
        }
        self.outputs(t, q, qc, &z[..nc], &z[nc..nc + na])?;
        self.limits.apply(if first { 0.0 } else { dt }, &mut self.tau);
        if first {
            if let Some(law) = &self.law {
                // filters start from the first inputs (composite: Z(0) = -omega Y_p(0))
                let inputs = AdaptationInputs { t, phi: &self.phi, v: &self.signals.v, y_p: &self.y_p, y_g: &self.y_g, tau: &self.tau };
                law.initialise_filters(&inputs, &mut z[nc..nc + na]);
            }
        }
        self.derivatives(t, q, qc, z, dz);
        self.tau_prev.copy_from_slice(&self.tau);
        self.t_last = t;
        self.phase = Phase::Running;
        Ok(())
    }

    /// Signals, `Phi`, `theta^` and `tau_cmd = Phi theta^ - K_D f3` (also copied into `tau`)
    /// from the measured `q`, the controller's velocity `qd`, the reference and the controller
    /// and law states.
    #[inline]
    fn outputs(&mut self, t: f64, q: &[f64], qd: &[f64], xc: &[f64], xa: &[f64]) -> Result<(), ControlError> {
        self.q_last.copy_from_slice(q);
        let m = Measurement { t, q, qd };
        let r = Reference { q_d: &self.q_d, qd_d: &self.qd_d, qdd_d: &self.qdd_d };
        self.controller.signals(&m, &r, xc, &mut self.signals);
        // Phi = Y(q, q', f2, f1) at the measurement, or Y_d = Y(q_d, q'_d, q'_d, q''_d) on the
        // desired motion for a desired-compensation controller (PT01)
        kco89_regressor(self.model.as_ref(), &mut self.ws, self.controller.as_ref(), &m, &r, &self.signals, &mut self.phi)?;
        if self.needs_filter {
            self.model.momentum_regressor(&mut self.ws, q, qd, &mut self.y_p)?;
            self.model.gravity_coriolis_transpose_regressor(&mut self.ws, q, qd, &mut self.y_g)?;
        }
        match &self.law {
            Some(law) => {
                let inputs = AdaptationInputs { t, phi: &self.phi, v: &self.signals.v, y_p: &self.y_p, y_g: &self.y_g, tau: &self.tau_prev };
                law.theta_hat(xa, &inputs, &mut self.theta_hat);
            }
            None => self.theta_hat.copy_from_slice(&self.theta0),
        }
        kco89_torque_sum(&self.phi, &self.theta_hat, &self.k_d, &self.signals.f3, &mut self.tau_cmd);
        self.tau.copy_from_slice(&self.tau_cmd);
        Ok(())
    }

    /// Derivatives of the controller, law and observer states into `dz`, for the measured `q`
    /// and the controller's velocity `qd`, after [`ControllerStack::outputs`].
    #[inline]
    fn derivatives(&mut self, t: f64, q: &[f64], qd: &[f64], z: &[f64], dz: &mut [f64]) {
        let (xc, rest) = z.split_at(self.nc);
        let (xa, xo) = rest.split_at(self.na);
        let (dc, rest) = dz.split_at_mut(self.nc);
        let (da, dobs) = rest.split_at_mut(self.na);
        let m = Measurement { t, q, qd };
        let r = Reference { q_d: &self.q_d, qd_d: &self.qd_d, qdd_d: &self.qdd_d };
        self.controller.state_derivative(&m, &r, xc, dc);
        if let Some(law) = &mut self.law {
            let inputs = AdaptationInputs { t, phi: &self.phi, v: &self.signals.v, y_p: &self.y_p, y_g: &self.y_g, tau: &self.tau };
            law.state_derivative(xa, &inputs, da);
        }
        if let VelocitySource::Observer(o) = &self.velocity {
            let inputs = ObserverInputs { t, q, tau: &self.tau, reference: &r };
            o.state_derivative(xo, &inputs, dobs);
        }
    }

    // ---- continuous use ----------------------------------------------------------------------

    fn check_continuous(&self) -> Result<(), ControlError> {
        if matches!(self.velocity, VelocitySource::FiniteDifference) {
            return Err(ControlError::BadOption {
                name: "velocity source".into(),
                value: "finite_difference".into(),
                allowed: "a sampled controller for finite differences (step), or \"measured\" or an observer in continuous time".into(),
            });
        }
        if !self.limits.is_static() {
            return Err(ControlError::BadOption { name: "torque limits".into(), value: "a rate limit".into(), allowed: "a sampled controller for rate limits (step), or saturation only in continuous time".into() });
        }
        Ok(())
    }

    fn check_z(&self, argument: &str, z: &[f64]) -> Result<(), ControlError> {
        let nz = self.continuous_state_dim();
        if z.len() != nz {
            return Err(shape(argument, nz, z.len()));
        }
        Ok(())
    }

    /// The initial state `z(0)` (into `z0`) of a continuous-time loop started at `t0` from the
    /// true `(q0, q'0)`, and the outputs at that instant (a composite law's filters start from
    /// them: `Z(0) = -omega Y_p(0)`).
    ///
    /// # Errors
    ///
    /// [`ControlError::BadOption`] for finite differences or a rate limit (sampled only); shape and
    /// finiteness errors of the arguments; the model's errors.
    pub fn continuous_initial_state(&mut self, t0: f64, q0: &[f64], qd0: &[f64], z0: &mut [f64]) -> Result<(), ControlError> {
        self.check_continuous()?;
        finite("t0", &[t0])?;
        checked("q0", q0, self.n)?;
        checked("qd0", qd0, self.n)?;
        self.check_z("z0", z0)?;
        self.evaluate_reference(t0);
        self.tau_prev.fill(0.0);
        let (nc, na) = (self.nc, self.na);
        let mut qc = std::mem::take(&mut self.qd_c);
        {
            let (xc, rest) = z0.split_at_mut(nc);
            let (xa, xo) = rest.split_at_mut(na);
            let r = Reference { q_d: &self.q_d, qd_d: &self.qd_d, qdd_d: &self.qdd_d };
            match &self.velocity {
                VelocitySource::Observer(o) => {
                    o.initial_state(q0, xo);
                    let inputs = ObserverInputs { t: t0, q: q0, tau: &self.tau_prev, reference: &r };
                    o.estimate(xo, &inputs, &mut qc);
                }
                _ => qc.copy_from_slice(qd0),
            }
            let m = Measurement { t: t0, q: q0, qd: &qc };
            self.controller.initial_state(&m, &r, xc);
            if let Some(law) = &self.law {
                law.initial_state(&self.theta0, xa);
            }
        }
        let result = self.outputs(t0, q0, &qc, &z0[..nc], &z0[nc..nc + na]);
        if result.is_ok() {
            self.limits.apply(0.0, &mut self.tau);
            if let Some(law) = &self.law {
                let inputs = AdaptationInputs { t: t0, phi: &self.phi, v: &self.signals.v, y_p: &self.y_p, y_g: &self.y_g, tau: &self.tau };
                law.initialise_filters(&inputs, &mut z0[nc..nc + na]);
            }
            self.tau_prev.copy_from_slice(&self.tau);
        }
        self.qd_c = qc;
        result
    }

    /// The torque at `(t, q, q', z)` in a continuous-time loop ([`ControllerStack::torque`]
    /// afterwards; the saturation applies, a rate limit cannot); the velocity the controller uses
    /// is `q'` or the observer's estimate from `z`.
    ///
    /// # Errors
    ///
    /// Shape and finiteness errors of the arguments; the model's errors.
    #[inline]
    pub fn continuous_outputs(&mut self, t: f64, q: &[f64], qd: &[f64], z: &[f64]) -> Result<(), ControlError> {
        checked("q", q, self.n)?;
        checked("qd", qd, self.n)?;
        self.check_z("z", z)?;
        self.evaluate_reference(t);
        let (nc, na) = (self.nc, self.na);
        let mut qc = std::mem::take(&mut self.qd_c);
        match &self.velocity {
            VelocitySource::Observer(o) => {
                let r = Reference { q_d: &self.q_d, qd_d: &self.qd_d, qdd_d: &self.qdd_d };
                let inputs = ObserverInputs { t, q, tau: &self.tau_prev, reference: &r };
                o.estimate(&z[nc + na..], &inputs, &mut qc);
            }
            _ => qc.copy_from_slice(qd),
        }
        let result = self.outputs(t, q, &qc, &z[..nc], &z[nc..nc + na]);
        if result.is_ok() {
            self.limits.apply(0.0, &mut self.tau);
        }
        self.qd_c = qc;
        result
    }

    /// `z'` (into `dz`) at the point of the last [`ControllerStack::continuous_outputs`] call,
    /// which must have succeeded for the same `(t, q, z)`.
    ///
    /// # Errors
    ///
    /// Shape errors of `z` and `dz`.
    #[inline]
    pub fn continuous_derivative(&mut self, t: f64, q: &[f64], z: &[f64], dz: &mut [f64]) -> Result<(), ControlError> {
        self.check_z("z", z)?;
        self.check_z("dz", dz)?;
        if q.len() != self.n {
            return Err(shape("q", self.n, q.len()));
        }
        let qc = std::mem::take(&mut self.qd_c);
        self.derivatives(t, q, &qc, z, dz);
        self.qd_c = qc;
        if self.keep_previous_torque {
            self.tau_prev.copy_from_slice(&self.tau);
        }
        Ok(())
    }

    // ---- save and restore --------------------------------------------------------------------

    /// Length of [`ControllerStack::state`].
    pub fn state_len(&self) -> usize {
        2 * self.z.len() + 2 * self.n + self.p + self.limits.memory_len() + 2
    }

    /// The names of the entries of [`ControllerStack::state`], in order (`"z[3]"`, `"dz[0]"`,
    /// `"q_prev[1]"`, `"tau_prev[0]"`, `"theta_hat[2]"`, `"rate_limit_previous[0]"`,
    /// `"rate_limit_started"`, `"t_last"`, `"phase"`).
    pub fn state_names(&self) -> Vec<String> {
        let mut names = Vec::with_capacity(self.state_len());
        let mut block = |name: &str, len: usize| names.extend((0..len).map(|i| format!("{name}[{i}]")));
        block("z", self.z.len());
        block("dz", self.z.len());
        block("q_prev", self.n);
        block("tau_prev", self.n);
        block("theta_hat", self.p);
        if self.limits.memory_len() > 0 {
            block("rate_limit_previous", self.n);
            names.push("rate_limit_started".into());
        }
        names.push("t_last".into());
        names.push("phase".into());
        names
    }

    /// The whole sampled state, to resume later with [`ControllerStack::set_state`]:
    /// `[z, z' pending, q_prev, tau_prev, theta^, rate-limit memory, t_last, phase]`
    /// (see [`ControllerStack::state_names`]).
    pub fn state(&self) -> Vec<f64> {
        let mut out = vec![0.0; self.state_len()];
        self.write_state(&mut out);
        out
    }

    /// [`ControllerStack::state`] into `out` without allocating.
    ///
    /// # Errors
    ///
    /// [`ControlError::Shape`] when `out` is not [`ControllerStack::state_len`] long.
    pub fn state_into(&self, out: &mut [f64]) -> Result<(), ControlError> {
        if out.len() != self.state_len() {
            return Err(shape("state", self.state_len(), out.len()));
        }
        self.write_state(out);
        Ok(())
    }

    fn write_state(&self, out: &mut [f64]) {
        let nz = self.z.len();
        let (n, p) = (self.n, self.p);
        let mut k = 0;
        for part in [&self.z[..], &self.dz[..], &self.q_prev[..], &self.tau_prev[..], &self.theta_hat[..]] {
            out[k..k + part.len()].copy_from_slice(part);
            k += part.len();
        }
        debug_assert_eq!(k, 2 * nz + 2 * n + p);
        let lm = self.limits.memory_len();
        self.limits.save_memory(&mut out[k..k + lm]);
        k += lm;
        out[k] = if self.phase == Phase::Unstarted { 0.0 } else { self.t_last };
        out[k + 1] = self.phase.code();
    }

    /// Restores a state saved by [`ControllerStack::state`] of a stack built the same way; the
    /// next step continues exactly where the saved one would have.
    ///
    /// # Errors
    ///
    /// [`ControlError::Shape`] for a state of the wrong length; [`ControlError::NonFinite`] for a
    /// non-finite entry; [`ControlError::BadOption`] for a phase that is not 0, 1 or 2. The stack
    /// is unchanged on an error.
    pub fn set_state(&mut self, state: &[f64]) -> Result<(), ControlError> {
        checked("state", state, self.state_len())?;
        let phase = Phase::from_code(state[state.len() - 1]).ok_or_else(|| ControlError::BadOption {
            name: "state[phase]".into(),
            value: state[state.len() - 1].to_string(),
            allowed: "0 (never reset), 1 (reset) or 2 (running)".into(),
        })?;
        let nz = self.z.len();
        let (n, p) = (self.n, self.p);
        let mut k = 0;
        for part in [&mut self.z[..], &mut self.dz[..], &mut self.q_prev[..], &mut self.tau_prev[..], &mut self.theta_hat[..]] {
            let len = part.len();
            part.copy_from_slice(&state[k..k + len]);
            k += len;
        }
        debug_assert_eq!(k, 2 * nz + 2 * n + p);
        let lm = self.limits.memory_len();
        self.limits.load_memory(&state[k..k + lm]);
        k += lm;
        self.t_last = state[k];
        self.phase = phase;
        self.tau.copy_from_slice(&self.tau_prev);
        self.tau_cmd.copy_from_slice(&self.tau_prev);
        Ok(())
    }
}

impl LoopController for ControllerStack {
    fn info(&self) -> ControllerInfo {
        ControllerInfo {
            controller: self.controller.name().to_string(),
            adaptation: self.law.as_ref().map_or("none".to_string(), |l| l.name().to_string()),
            velocity_source: self.velocity.name().to_string(),
            parameter_names: self.model.shared_parameter_names(),
        }
    }

    fn base_parameters(&self) -> Option<&adaptarm_dynamics::base_parameters::BaseParameters> {
        self.model.base_parameters()
    }

    fn dof(&self) -> usize {
        self.n
    }

    fn nu(&self) -> usize {
        self.n
    }

    fn num_parameters(&self) -> usize {
        self.p
    }

    fn needs_measured_velocity(&self) -> bool {
        ControllerStack::needs_measured_velocity(self)
    }

    fn advance(&mut self, t: f64, q: &[f64], qd: Option<&[f64]>) -> Result<(), ControlError> {
        ControllerStack::advance(self, t, q, qd)
    }

    fn torque(&self) -> &[f64] {
        &self.tau
    }

    fn desired_joint_motion(&self, t: f64, q_d: &mut [f64], qd_d: &mut [f64], qdd_d: &mut [f64]) {
        self.trajectory.evaluate(t, q_d, qd_d, qdd_d);
    }

    fn continuous_state_dim(&self) -> usize {
        ControllerStack::continuous_state_dim(self)
    }

    fn continuous_initial_state(&mut self, t0: f64, q0: &[f64], qd0: &[f64], z0: &mut [f64]) -> Result<(), ControlError> {
        ControllerStack::continuous_initial_state(self, t0, q0, qd0, z0)
    }

    fn continuous_outputs(&mut self, t: f64, q: &[f64], qd: &[f64], z: &[f64]) -> Result<(), ControlError> {
        ControllerStack::continuous_outputs(self, t, q, qd, z)
    }

    fn continuous_derivative(&mut self, t: f64, q: &[f64], z: &[f64], dz: &mut [f64]) -> Result<(), ControlError> {
        ControllerStack::continuous_derivative(self, t, q, z, dz)
    }

    fn is_finite(&self) -> bool {
        ControllerStack::is_finite(self)
    }

    /// `q_ref, qd_ref, qdd_ref` (the desired motion), `q_meas`, `qd_hat` (the velocity used),
    /// `tau`, `tau_cmd` (before the limits), `v`, `theta_hat`, `controller_state`,
    /// `adaptation_state` and, with an observer, `observer_state`.
    fn log_signals(&self) -> Vec<(String, usize)> {
        let (n, p) = (self.n, self.p);
        let mut out: Vec<(String, usize)> = [("q_ref", n), ("qd_ref", n), ("qdd_ref", n), ("q_meas", n), ("qd_hat", n), ("tau", n), ("tau_cmd", n), ("v", n), ("theta_hat", p), ("controller_state", self.nc), ("adaptation_state", self.na)]
            .iter()
            .map(|(name, w)| (name.to_string(), *w))
            .collect();
        if self.no > 0 {
            out.push(("observer_state".into(), self.no));
        }
        out
    }

    fn log(&self, z: Option<&[f64]>, out: &mut [f64]) {
        let z = z.unwrap_or(&self.z);
        let mut k = 0;
        for part in [&self.q_d[..], &self.qd_d[..], &self.qdd_d[..], &self.q_last[..], &self.qd_c[..], &self.tau[..], &self.tau_cmd[..], &self.signals.v[..], &self.theta_hat[..], z] {
            out[k..k + part.len()].copy_from_slice(part);
            k += part.len();
        }
    }

    fn theory_gaps(&self) -> Vec<String> {
        theory_gaps_of(&self.limits, &self.velocity)
    }

    fn as_stack(&self) -> Option<&ControllerStack> {
        Some(self)
    }

    fn as_stack_mut(&mut self) -> Option<&mut ControllerStack> {
        Some(self)
    }
}

/// Why a controller with these torque limits and this velocity source leaves the passivity
/// theory's assumptions (a saturation, a rate limit, an estimated velocity), in words.
pub fn theory_gaps_of(limits: &TorqueLimits, velocity: &VelocitySource) -> Vec<String> {
    let mut gaps = Vec::new();
    if let Some(l) = limits.saturation() {
        let items: Vec<String> = l.iter().map(|x| format!("{x:.3}")).collect();
        gaps.push(format!("torque saturation at [{}]", items.join(", ")));
    }
    if limits.rate_limit().is_some() {
        gaps.push("a torque rate limit".into());
    }
    if !velocity.needs_measured_velocity() {
        gaps.push(format!("the velocity from {} instead of the measured one", velocity.name()));
    }
    gaps
}
