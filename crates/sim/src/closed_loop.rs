//! The closed-loop engine: a plant, a controller of the KCO89 structure with its model of the arm,
//! an adaptation law, a trajectory, a velocity source, sensors and actuators, run either in
//! continuous time or as a sampled-data loop.
//!
//! # Execution modes
//!
//! **Continuous** ([`Mode::Continuous`]): one flat state vector
//! `x = [q, q', x_ctrl, x_law, x_obs, m]` (`m`: the two monitor integrals) is integrated by RK4
//! (`substeps` steps per period) or DOP853; the controller's torque is a function of the state at
//! every right-hand-side evaluation. This is KCO89's continuous-time case.
//!
//! **Sampled** ([`Mode::Sampled`], period `T`): at `t_k = k T`
//!
//! ```text
//! y_k      = sensors(q(t_k))                            (noise, quantisation, delay)
//! qd_hat_k = sensors(q'(t_k)) | (y_k - y_{k-1}) / T | observer output
//! tau_k    = actuators(Phi(y_k, qd_hat_k, f1, f2) theta^_k - K_D f3)        held over [t_k, t_{k+1})
//!            (Phi = Y_d(q_d, q'_d, q''_d) instead for a desired-compensation controller)
//! z_{k+1}  = z_k + T z'(t_k)    for the controller, law and observer states z (forward Euler:
//!                                the deployable discrete-time controller)
//! plant:   H q'' + C q' + G = tau_k + d(t) - F(q')  integrated over [t_k, t_{k+1}] by RK4 with
//!          `substeps` steps (or DOP853)
//! ```
//!
//! At `t = 0` (sample 0) the controller's, law's and observer's initial states are computed from
//! the first measurement; the finite difference gives `qd_hat_0 = 0`; rate limits pass the first
//! command unchanged.
//!
//! In both modes the torque the controller computes is
//! `tau = Phi(q, qd_hat, f1, f2) theta^ - K_D f3` (KCO89 eq. 3.2), with `Phi` evaluated at
//! [`adaptarm_control::regressor_point`]: the measurement `(q, qd_hat)`, or the desired motion for a
//! controller whose [`Controller::regressor_at_reference`] is true (PT01's `Y_d`, which needs
//! no velocity at all); the adaptation law is driven by
//! `Phi` and `v`; the plant sees the applied torque plus the disturbance minus the unmodelled
//! friction, with its parameters switched at the payload time (the integrator steps exactly onto
//! it).
//!
//! # Stops
//!
//! After every control step the state is checked: a NaN or infinity stops the run with
//! [`SimError::NonFinite`], `max(|q|, |q'|) > divergence_bound` with [`SimError::Diverged`]; a
//! cancel request on the run's [`RunProgress`] (another thread's, e.g. on Ctrl-C) stops it at the
//! next control step with [`SimError::Cancelled`]. All carry the partial run with every row logged
//! so far (and its metrics and certificate).
//!
//! # Allocation
//!
//! Everything is allocated when the run starts (state, stage buffers, matrices, the log with its
//! full capacity); the steps allocate nothing.
//!
//! # References
//!
//! Kelly, Carelli & Ortega 1989, eq. 3.2 and section 4.4 (the continuous-time case); Pagilla &
//! Tomizuka 2001, section 5 (sampled at 4 ms, zero-order hold); Franklin, Powell & Workman 1998,
//! *Digital Control of Dynamic Systems*, ch. 4 (zero-order hold, forward-Euler discretisation).

use std::sync::Arc;

use adaptarm_control::{regressor_point, AdaptationInputs, AdaptationLaw, Controller, Measurement, ObserverInputs, Reference, Signals, Trajectory};
use adaptarm_dynamics::{Dynamics, DynamicsError, Workspace};
use nalgebra::DMatrix;

use crate::actuator::ActuatorChain;
use crate::disturbance::Disturbance;
use crate::dop853::{Dop853, Tolerances};
use crate::error::{SimError, StepError};
use crate::log::{Run, RunInfo, RunLog, RunStatus};
use crate::progress::RunProgress;
use crate::lyapunov::{min_eigenvalue_symmetric, quadratic_form};
use crate::metrics::{compute_metrics, MetricsOptions};
use crate::ode::OdeSystem;
use crate::passivity::{certify, MonitorConfig};
use crate::plant::{Friction, Plant};
use crate::rk4::Rk4;
use crate::sensor::SensorChain;
use crate::velocity::VelocitySource;

/// How the controller runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    /// Integrated together with the plant.
    Continuous,
    /// Executed every `period` seconds with a zero-order hold on the torque.
    Sampled,
}

/// How the state is integrated over one period.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Integrator {
    /// Classical RK4 with `substeps` equal steps per period.
    Rk4 {
        /// Steps per period (>= 1).
        substeps: usize,
    },
    /// Adaptive DOP853 stepping exactly onto each period's end.
    Dop853 {
        /// Its tolerances.
        tol: Tolerances,
    },
}

impl Integrator {
    /// `"rk4"` or `"dop853"`.
    pub fn name(&self) -> &'static str {
        match self {
            Integrator::Rk4 { .. } => "rk4",
            Integrator::Dop853 { .. } => "dop853",
        }
    }
}

/// Run settings: duration, mode, period, integrator, logging, stops, seed.
#[derive(Clone, Debug, PartialEq)]
pub struct Settings {
    /// Final time (s, > 0).
    pub duration: f64,
    /// Continuous or sampled.
    pub mode: Mode,
    /// Continuous: the period of the log grid and of the RK4 steps (`period / substeps`);
    /// sampled: the control period `T` (s, > 0). The last period is shortened to end at
    /// `duration`.
    pub period: f64,
    /// The integrator.
    pub integrator: Integrator,
    /// Log every `decimation`-th period (and the final instant); >= 1.
    pub decimation: usize,
    /// Stop when `max(|q_i|, |q'_i|)` exceeds this (> 0).
    pub divergence_bound: f64,
    /// Seed of all randomness of the run (sensor noise).
    pub seed: u64,
    /// Options of the metrics computed at the end.
    pub metrics: MetricsOptions,
}

impl Default for Settings {
    /// 2 s, continuous, 1 ms, RK4 with one step per period, every row logged, bound `1e6`,
    /// seed 0.
    fn default() -> Self {
        Settings {
            duration: 2.0,
            mode: Mode::Continuous,
            period: 1e-3,
            integrator: Integrator::Rk4 { substeps: 1 },
            decimation: 1,
            divergence_bound: 1e6,
            seed: 0,
            metrics: MetricsOptions::default(),
        }
    }
}

/// The initial state; `None` entries take their defaults.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct InitialState {
    /// `q(0)`; default `q_d(0)`.
    pub q: Option<Vec<f64>>,
    /// `q'(0)`; default `q'_d(0)`.
    pub qd: Option<Vec<f64>>,
    /// `theta^(0)`; default the controller model's parameters.
    pub theta_hat: Option<Vec<f64>>,
}

/// A closed loop ready to run: every block and setting of one simulation.
#[derive(Debug)]
pub struct ClosedLoop {
    /// A name carried into the run's info.
    pub name: String,
    /// The simulated arm and its effects.
    pub plant: Plant,
    /// The controller's model of the arm (its regressor; its parameters are the default
    /// `theta^(0)`).
    pub model: Arc<dyn Dynamics>,
    /// The controller.
    pub controller: Arc<dyn Controller>,
    /// The adaptation law (`None`: `theta^` stays at `theta^(0)`).
    pub adaptation: Option<Box<dyn AdaptationLaw>>,
    /// The desired motion.
    pub trajectory: Arc<dyn Trajectory>,
    /// Where the controller's velocity comes from.
    pub velocity: VelocitySource,
    /// Position sensor models (sampled mode).
    pub position_sensor: SensorChain,
    /// Velocity sensor models (sampled mode, measured velocity).
    pub velocity_sensor: SensorChain,
    /// Actuator models.
    pub actuator: ActuatorChain,
    /// Monitors and certificate settings.
    pub monitors: MonitorConfig,
    /// Run settings.
    pub settings: Settings,
    /// Initial state.
    pub initial: InitialState,
    /// The true parameters in the controller's parameterisation; default the plant's parameters
    /// when their count matches the model's.
    pub theta_true: Option<Vec<f64>>,
    /// Where the run reports the control steps done, for another thread to read (`None`: nowhere).
    pub progress: Option<Arc<RunProgress>>,
}

impl ClosedLoop {
    /// A loop of `plant`, the controller with its `model`, following `trajectory`, with no
    /// adaptation, measured velocity, ideal sensors and actuators and [`Settings::default`].
    pub fn new(plant: Plant, model: Arc<dyn Dynamics>, controller: Arc<dyn Controller>, trajectory: Arc<dyn Trajectory>) -> Self {
        ClosedLoop {
            name: String::new(),
            plant,
            model,
            controller,
            adaptation: None,
            trajectory,
            velocity: VelocitySource::Measured,
            position_sensor: SensorChain::none(),
            velocity_sensor: SensorChain::none(),
            actuator: ActuatorChain::none(),
            monitors: MonitorConfig::default(),
            settings: Settings::default(),
            initial: InitialState::default(),
            theta_true: None,
            progress: None,
        }
    }

    /// Sets the adaptation law.
    pub fn with_adaptation(mut self, law: Box<dyn AdaptationLaw>) -> Self {
        self.adaptation = Some(law);
        self
    }

    /// Sets the run settings.
    pub fn with_settings(mut self, settings: Settings) -> Self {
        self.settings = settings;
        self
    }

    /// Sets the initial state.
    pub fn with_initial(mut self, initial: InitialState) -> Self {
        self.initial = initial;
        self
    }

    /// Whether the run meets the assumptions of KCO89's passivity theory: no unmodelled plant
    /// effect, ideal sensors and actuators, continuous time, measured velocity.
    pub fn is_ideal(&self) -> bool {
        self.plant.friction.is_none()
            && self.plant.disturbance.is_none()
            && self.plant.payload.is_none()
            && self.actuator.stages.is_empty()
            && self.position_sensor.is_identity()
            && self.velocity_sensor.is_identity()
            && self.settings.mode == Mode::Continuous
            && matches!(self.velocity, VelocitySource::Measured)
    }

    /// Checks sizes and settings.
    ///
    /// # Errors
    ///
    /// [`SimError::Shape`] for blocks or vectors of the wrong size, [`SimError::BadOption`] for
    /// settings out of range or a combination the mode does not allow (finite differences, rate
    /// limits or sensors in continuous mode).
    pub fn validate(&self) -> Result<(), SimError> {
        let n = self.plant.dof();
        let p = self.model.num_parameters();
        let shape = |argument: &str, expected: usize, actual: usize| SimError::Shape { argument: argument.into(), expected: format!("({expected},)"), actual: format!("({actual},)") };
        let bad = |name: &str, value: String, allowed: &str| SimError::BadOption { name: name.into(), value, allowed: allowed.into() };
        self.plant.check()?;
        if self.model.dof() != n {
            return Err(shape("model joints", n, self.model.dof()));
        }
        if self.controller.dof() != n {
            return Err(shape("controller joints", n, self.controller.dof()));
        }
        if self.controller.k_d().len() != n {
            return Err(shape("controller K_D", n, self.controller.k_d().len()));
        }
        if self.trajectory.dof() != n {
            return Err(shape("trajectory joints", n, self.trajectory.dof()));
        }
        if let Some(law) = &self.adaptation {
            if law.num_parameters() != p {
                return Err(shape("adaptation law parameters", p, law.num_parameters()));
            }
        }
        if let VelocitySource::Observer(o) = &self.velocity {
            if o.dof() != n {
                return Err(shape("observer joints", n, o.dof()));
            }
        }
        for (name, v, len) in [("initial.q", &self.initial.q, n), ("initial.qd", &self.initial.qd, n), ("initial.theta_hat", &self.initial.theta_hat, p)] {
            if let Some(v) = v {
                if v.len() != len {
                    return Err(shape(name, len, v.len()));
                }
                if let Some(x) = v.iter().find(|x| !x.is_finite()) {
                    return Err(bad(name, x.to_string(), "finite numbers"));
                }
            }
        }
        if let Some(th) = &self.theta_true {
            if th.len() != p {
                return Err(shape("theta_true", p, th.len()));
            }
        }
        let s = &self.settings;
        if !(s.duration > 0.0 && s.duration.is_finite()) {
            return Err(bad("duration", s.duration.to_string(), "a finite time > 0"));
        }
        if !(s.period > 0.0 && s.period.is_finite()) {
            return Err(bad("sampling.period", s.period.to_string(), "a finite time > 0"));
        }
        if s.decimation == 0 {
            return Err(bad("output.decimation", "0".into(), "an integer >= 1"));
        }
        if s.divergence_bound.is_nan() || s.divergence_bound <= 0.0 {
            return Err(bad("divergence_bound", s.divergence_bound.to_string(), "a number > 0"));
        }
        match s.integrator {
            Integrator::Rk4 { substeps: 0 } => return Err(bad("sampling.substeps", "0".into(), "an integer >= 1")),
            Integrator::Dop853 { tol } if !(tol.rtol > 0.0 && tol.atol > 0.0) => {
                return Err(bad("sampling.rtol/atol", format!("{}/{}", tol.rtol, tol.atol), "numbers > 0"))
            }
            _ => {}
        }
        if s.mode == Mode::Continuous {
            if matches!(self.velocity, VelocitySource::FiniteDifference) {
                return Err(bad("observer.kind", "finite_difference".into(), "a sampled loop for finite differences (sampling.mode = \"sampled\")"));
            }
            if !self.actuator.is_static() {
                return Err(bad("actuator.rate_limit", "a rate limit".into(), "a sampled loop for rate limits (sampling.mode = \"sampled\")"));
            }
            if !self.position_sensor.is_identity() || !self.velocity_sensor.is_identity() {
                return Err(bad("sensor", "sensor models".into(), "a sampled loop for sensor models (sampling.mode = \"sampled\")"));
            }
        }
        Ok(())
    }

    /// Runs the loop to its final time.
    ///
    /// Returns the [`Run`] with its arrays, metrics and (when the monitors are on) certificate.
    ///
    /// # Errors
    ///
    /// Before the run: as [`ClosedLoop::validate`]. During the run: [`SimError::NonFinite`],
    /// [`SimError::Diverged`], [`SimError::DynamicsFailed`], [`SimError::StepSizeTooSmall`] or
    /// (on a cancel request through [`ClosedLoop::progress`]) [`SimError::Cancelled`], each
    /// carrying the partial run.
    pub fn run(self) -> Result<Run, SimError> {
        self.validate()?;
        Engine::new(self)?.run()
    }
}

/// Which evaluation the core performs as an [`OdeSystem`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Eval {
    /// The whole loop (continuous mode).
    Full,
    /// The plant alone with the held torque (sampled mode).
    PlantOnly,
}

/// Everything one evaluation of the loop needs, and its scratch space.
struct Core {
    n: usize,
    p: usize,
    nc: usize,
    na: usize,
    no: usize,
    monitors: bool,
    eval: Eval,
    plants: Vec<Arc<dyn Dynamics>>,
    plant_ws: Vec<Workspace>,
    segment: usize,
    theta_true: Vec<Option<Vec<f64>>>,
    friction: Option<Friction>,
    disturbance: Option<Arc<dyn Disturbance>>,
    model: Arc<dyn Dynamics>,
    model_ws: Workspace,
    controller: Arc<dyn Controller>,
    k_d: Vec<f64>,
    law: Option<Box<dyn AdaptationLaw>>,
    needs_filter: bool,
    theta0: Vec<f64>,
    trajectory: Arc<dyn Trajectory>,
    velocity: VelocitySource,
    actuator: ActuatorChain,
    position_sensor: SensorChain,
    velocity_sensor: SensorChain,
    gain_inverse: Option<Vec<f64>>,
    q_d: Vec<f64>,
    /// The time `q_d, q'_d, q''_d` were last evaluated at (NaN: never).
    reference_t: f64,
    qd_d: Vec<f64>,
    qdd_d: Vec<f64>,
    q_meas: Vec<f64>,
    qd_c: Vec<f64>,
    q_prev: Vec<f64>,
    signals: Signals,
    phi: DMatrix<f64>,
    y_p: DMatrix<f64>,
    y_g: DMatrix<f64>,
    theta_hat: Vec<f64>,
    tau_cmd: Vec<f64>,
    tau: Vec<f64>,
    tau_prev: Vec<f64>,
    /// Whether `tau_prev` is needed (laws with filter inputs, observers).
    keep_previous_torque: bool,
    tau_plant: Vec<f64>,
    side_dx: Vec<f64>,
    h_mat: DMatrix<f64>,
    evaluations: u64,
}

fn step_error(e: DynamicsError) -> StepError {
    StepError::Dynamics(e)
}

impl Core {
    /// The controller, law, observer and monitor parts of a side state `[x_ctrl, x_law, x_obs, m]`
    /// (the state after `q, q'`, or its derivative).
    fn split_side<'a>(&self, side: &'a [f64]) -> (&'a [f64], &'a [f64], &'a [f64], &'a [f64]) {
        let (xc, rest) = side.split_at(self.nc);
        let (xa, rest) = rest.split_at(self.na);
        let (xo, xm) = rest.split_at(self.no);
        (xc, xa, xo, xm)
    }

    /// As [`Core::split_side`], mutably.
    #[allow(clippy::type_complexity)]
    fn split_side_mut<'a>(&self, side: &'a mut [f64]) -> (&'a mut [f64], &'a mut [f64], &'a mut [f64], &'a mut [f64]) {
        let (xc, rest) = side.split_at_mut(self.nc);
        let (xa, rest) = rest.split_at_mut(self.na);
        let (xo, xm) = rest.split_at_mut(self.no);
        (xc, xa, xo, xm)
    }

    /// `q_d, q'_d, q''_d` at `t`.
    #[inline]
    fn reference(&mut self, t: f64) {
        // RK4's middle stages share a time, and each step starts where the last one ended: the
        // desired motion is a function of t alone, so evaluate it once per distinct time
        if t.to_bits() == self.reference_t.to_bits() {
            return;
        }
        self.trajectory.evaluate(t, &mut self.q_d, &mut self.qd_d, &mut self.qdd_d);
        self.reference_t = t;
    }

    /// Signals, `Phi`, `theta^` and `tau_cmd = Phi theta^ - K_D f3` (also copied into `tau`)
    /// from the measured `q`, the controller's velocity `qd`, the reference and the controller
    /// and law states; `Phi` is evaluated at [`regressor_point`].
    #[inline]
    fn controller_outputs(&mut self, t: f64, q: &[f64], qd: &[f64], xc: &[f64], xa: &[f64]) -> Result<(), StepError> {
        let m = Measurement { t, q, qd };
        let r = Reference { q_d: &self.q_d, qd_d: &self.qd_d, qdd_d: &self.qdd_d };
        self.controller.signals(&m, &r, xc, &mut self.signals);
        // Phi = Y(q, q', f2, f1) at the measurement, or Y_d = Y(q_d, q'_d, q'_d, q''_d) on the
        // desired motion for a desired-compensation controller (PT01)
        let (q_phi, qd_phi) = regressor_point(self.controller.as_ref(), &m, &r);
        self.model.regressor(&mut self.model_ws, q_phi, qd_phi, &self.signals.f2, &self.signals.f1, &mut self.phi).map_err(step_error)?;
        if self.needs_filter {
            self.model.momentum_regressor(&mut self.model_ws, q, qd, &mut self.y_p).map_err(step_error)?;
            self.model.gravity_coriolis_transpose_regressor(&mut self.model_ws, q, qd, &mut self.y_g).map_err(step_error)?;
        }
        match &self.law {
            Some(law) => {
                let inputs = AdaptationInputs { t, phi: &self.phi, v: &self.signals.v, y_p: &self.y_p, y_g: &self.y_g, tau: &self.tau_prev };
                law.theta_hat(xa, &inputs, &mut self.theta_hat);
            }
            None => self.theta_hat.copy_from_slice(&self.theta0),
        }
        // tau = Phi theta^ - K_D f3, row by row: each sum is kept in a register (summing into
        // `tau_cmd` column by column would chain every addition through a store and a load)
        let n = self.n;
        let phi = self.phi.as_slice();
        for i in 0..n {
            let mut sum = -self.k_d[i] * self.signals.f3[i];
            for (j, th) in self.theta_hat.iter().enumerate() {
                sum += phi[j * n + i] * th;
            }
            self.tau_cmd[i] = sum;
            self.tau[i] = sum;
        }
        Ok(())
    }

    /// `q''` of the current plant segment under `tau + d(t) - F(q')`, into `qdd`.
    #[inline]
    fn plant_acceleration(&mut self, t: f64, q: &[f64], qd: &[f64], qdd: &mut [f64]) -> Result<(), StepError> {
        let tau: &[f64] = if self.disturbance.is_none() && self.friction.is_none() {
            &self.tau
        } else {
            self.tau_plant.copy_from_slice(&self.tau);
            if let Some(d) = &self.disturbance {
                d.add_torque(t, q, qd, &mut self.tau_plant);
            }
            if let Some(f) = &self.friction {
                f.subtract_torque(qd, &mut self.tau_plant);
            }
            &self.tau_plant
        };
        let s = self.segment;
        self.plants[s].forward_dynamics(&mut self.plant_ws[s], q, qd, tau, qdd).map_err(step_error)
    }

    /// Derivatives of the controller, law and observer states and the monitor rates, into
    /// `out` (same layout as `side`), for the measured `q` and the controller's velocity `qd`.
    #[inline]
    fn side_derivatives(&mut self, t: f64, q: &[f64], qd: &[f64], side: &[f64], out: &mut [f64]) {
        let (xc, xa, xo, _) = self.split_side(side);
        let (dc, da, dobs, dm) = self.split_side_mut(out);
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
        if self.monitors {
            // supply v^T Phi theta~ = sum_j theta~_j (column j of Phi) . v, and ||v||^2, summed
            // in registers
            let theta = self.theta_true[self.segment].as_deref().unwrap_or(&self.theta0);
            let v = &self.signals.v[..self.n];
            let mut supply = 0.0;
            for ((col, th), th_true) in self.phi.as_slice().chunks_exact(v.len()).zip(&self.theta_hat).zip(theta) {
                let mut col_v = 0.0;
                for (c, vi) in col.iter().zip(v) {
                    col_v += c * vi;
                }
                supply += (th - th_true) * col_v;
            }
            dm[0] = supply;
            dm[1] = v.iter().map(|vi| vi * vi).sum();
        }
    }

    /// One sample of the sampled loop at `t` (`first`: sample 0): measurement, initial states
    /// (sample 0), torque, and the derivatives of the controller-side states into `side_dx`.
    fn sample(&mut self, t: f64, period: f64, first: bool, x: &mut [f64]) -> Result<(), StepError> {
        let n = self.n;
        self.reference(t);
        let mut qm = std::mem::take(&mut self.q_meas);
        let mut qc = std::mem::take(&mut self.qd_c);
        let mut side_dx = std::mem::take(&mut self.side_dx);
        qm.copy_from_slice(&x[..n]);
        self.position_sensor.measure(&mut qm);
        let (plant, side) = x.split_at_mut(2 * n);
        {
            let (xc, xa, xo, xm) = self.split_side_mut(side);
            let r = Reference { q_d: &self.q_d, qd_d: &self.qd_d, qdd_d: &self.qdd_d };
            match &self.velocity {
                VelocitySource::Measured => {
                    qc.copy_from_slice(&plant[n..]);
                    self.velocity_sensor.measure(&mut qc);
                }
                VelocitySource::FiniteDifference => {
                    if first {
                        self.q_prev.copy_from_slice(&qm);
                    }
                    for i in 0..n {
                        qc[i] = (qm[i] - self.q_prev[i]) / period;
                    }
                    self.q_prev.copy_from_slice(&qm);
                }
                VelocitySource::Observer(o) => {
                    if first {
                        o.initial_state(&qm, xo);
                    }
                    let inputs = ObserverInputs { t, q: &qm, tau: &self.tau_prev, reference: &r };
                    o.estimate(xo, &inputs, &mut qc);
                }
            }
            if first {
                let m = Measurement { t, q: &qm, qd: &qc };
                self.controller.initial_state(&m, &r, xc);
                if let Some(law) = &self.law {
                    law.initial_state(&self.theta0, xa);
                }
                xm.fill(0.0);
            }
        }
        let (xc, xa, _, _) = self.split_side_mut(side);
        let result = self.controller_outputs(t, &qm, &qc, xc, xa);
        if result.is_ok() {
            self.actuator.apply(if first { 0.0 } else { period }, &mut self.tau);
            if first {
                if let Some(law) = &self.law {
                    let inputs = AdaptationInputs { t, phi: &self.phi, v: &self.signals.v, y_p: &self.y_p, y_g: &self.y_g, tau: &self.tau };
                    law.initialise_filters(&inputs, xa);
                }
            }
            self.side_derivatives(t, &qm, &qc, side, &mut side_dx);
            self.tau_prev.copy_from_slice(&self.tau);
        }
        self.q_meas = qm;
        self.qd_c = qc;
        self.side_dx = side_dx;
        result
    }

    /// Initial controller-side states for continuous mode, from the true `q(0), q'(0)`.
    fn initial_continuous(&mut self, x: &mut [f64]) -> Result<(), StepError> {
        let n = self.n;
        self.reference(0.0);
        let mut qm = std::mem::take(&mut self.q_meas);
        let mut qc = std::mem::take(&mut self.qd_c);
        qm.copy_from_slice(&x[..n]);
        let (plant, side) = x.split_at_mut(2 * n);
        let (xc, xa, xo, xm) = self.split_side_mut(side);
        {
            let r = Reference { q_d: &self.q_d, qd_d: &self.qd_d, qdd_d: &self.qdd_d };
            match &self.velocity {
                VelocitySource::Observer(o) => {
                    o.initial_state(&qm, xo);
                    let inputs = ObserverInputs { t: 0.0, q: &qm, tau: &self.tau_prev, reference: &r };
                    o.estimate(xo, &inputs, &mut qc);
                }
                _ => qc.copy_from_slice(&plant[n..]),
            }
            let m = Measurement { t: 0.0, q: &qm, qd: &qc };
            self.controller.initial_state(&m, &r, xc);
        }
        if let Some(law) = &self.law {
            law.initial_state(&self.theta0, xa);
        }
        xm.fill(0.0);
        let result = self.controller_outputs(0.0, &qm, &qc, xc, xa);
        if result.is_ok() {
            self.actuator.apply(0.0, &mut self.tau);
            if let Some(law) = &self.law {
                let inputs = AdaptationInputs { t: 0.0, phi: &self.phi, v: &self.signals.v, y_p: &self.y_p, y_g: &self.y_g, tau: &self.tau };
                law.initialise_filters(&inputs, xa);
            }
            self.tau_prev.copy_from_slice(&self.tau);
        }
        self.q_meas = qm;
        self.qd_c = qc;
        result
    }
}

impl OdeSystem for Core {
    fn dim(&self) -> usize {
        match self.eval {
            Eval::Full => 2 * self.n + self.nc + self.na + self.no + if self.monitors { 2 } else { 0 },
            Eval::PlantOnly => 2 * self.n,
        }
    }

    fn derivative(&mut self, t: f64, x: &[f64], dx: &mut [f64]) -> Result<(), StepError> {
        self.evaluations += 1;
        let n = self.n;
        let (q, rest) = x.split_at(n);
        let (qd, side) = rest.split_at(n);
        let (dq, rest) = dx.split_at_mut(n);
        let (dqd, dside) = rest.split_at_mut(n);
        if self.eval == Eval::PlantOnly {
            self.plant_acceleration(t, q, qd, dqd)?;
            dq.copy_from_slice(qd);
            return Ok(());
        }
        self.reference(t);
        let (xc, xa, xo, _) = self.split_side(side);
        // the controller's velocity: the state's own, or the observer's estimate
        let observed = match &self.velocity {
            VelocitySource::Observer(o) => {
                let mut qc = std::mem::take(&mut self.qd_c);
                let r = Reference { q_d: &self.q_d, qd_d: &self.qd_d, qdd_d: &self.qdd_d };
                let inputs = ObserverInputs { t, q, tau: &self.tau_prev, reference: &r };
                o.estimate(xo, &inputs, &mut qc);
                Some(qc)
            }
            _ => None,
        };
        let qd_ctrl: &[f64] = observed.as_deref().unwrap_or(qd);
        let mut result = self.controller_outputs(t, q, qd_ctrl, xc, xa);
        if result.is_ok() {
            self.actuator.apply(0.0, &mut self.tau);
            result = self.plant_acceleration(t, q, qd, dqd);
        }
        if result.is_ok() {
            dq.copy_from_slice(qd);
            self.side_derivatives(t, q, qd_ctrl, side, dside);
            if self.keep_previous_torque {
                self.tau_prev.copy_from_slice(&self.tau);
            }
        }
        if let Some(qc) = observed {
            self.qd_c = qc;
        }
        result
    }
}

/// Indices of the logged arrays.
struct LogIndex {
    t: usize,
    q: usize,
    qd: usize,
    q_ref: usize,
    qd_ref: usize,
    qdd_ref: usize,
    q_meas: usize,
    qd_hat: usize,
    tau: usize,
    tau_cmd: usize,
    v: usize,
    theta_hat: usize,
    controller_state: usize,
    adaptation_state: usize,
    observer_state: Option<usize>,
    monitors: Option<(usize, usize, usize, usize, usize)>,
    lyapunov: Option<usize>,
}

/// A running simulation: the core, the state, the integrators, the log.
struct Engine {
    core: Core,
    x: Vec<f64>,
    rk4: Rk4,
    dop: Option<Dop853>,
    log: RunLog,
    index: LogIndex,
    settings: Settings,
    info: RunInfo,
    monitors_config: MonitorConfig,
    ideal: bool,
    switch_at: Option<f64>,
    control_steps: u64,
    scratch: Vec<f64>,
    progress: Option<Arc<RunProgress>>,
}

impl Engine {
    fn new(cl: ClosedLoop) -> Result<Self, SimError> {
        let ideal = cl.is_ideal();
        let n = cl.plant.dof();
        let p = cl.model.num_parameters();
        let nc = cl.controller.state_dim();
        let na = cl.adaptation.as_ref().map_or(0, |l| l.state_dim());
        let no = cl.velocity.state_dim();
        let theta_true = cl.theta_true.clone().or_else(|| (cl.plant.dynamics.num_parameters() == p).then(|| cl.plant.dynamics.parameters()));
        let mut plants = vec![cl.plant.dynamics.clone()];
        let mut thetas = vec![theta_true.clone()];
        let mut switch_at = None;
        if let Some(pl) = &cl.plant.payload {
            plants.push(pl.dynamics.clone());
            let after = pl.true_parameters.clone().or_else(|| (pl.dynamics.num_parameters() == p).then(|| pl.dynamics.parameters()));
            thetas.push(after);
            switch_at = Some(pl.time);
        }
        let monitors = cl.monitors.enabled && thetas.iter().all(|t| t.is_some());
        let theta0 = cl.initial.theta_hat.clone().unwrap_or_else(|| cl.model.parameters());
        let needs_filter = cl.adaptation.as_ref().is_some_and(|l| l.needs_filter_inputs());
        let plant_ws = plants.iter().map(|d| d.workspace()).collect();
        let model_ws = cl.model.workspace();
        let dim = 2 * n + nc + na + no + if monitors { 2 } else { 0 };
        let gain_inverse = cl.monitors.gain_inverse.clone().filter(|g| g.len() == p * p);
        let k_d = cl.controller.k_d().to_vec();
        let observer_velocity = matches!(cl.velocity, VelocitySource::Observer(_));
        let mut core = Core {
            n,
            p,
            nc,
            na,
            no,
            monitors,
            eval: Eval::Full,
            plants,
            plant_ws,
            segment: 0,
            theta_true: thetas,
            friction: cl.plant.friction.clone(),
            disturbance: cl.plant.disturbance.clone(),
            model: cl.model.clone(),
            model_ws,
            controller: cl.controller.clone(),
            k_d,
            law: cl.adaptation,
            needs_filter,
            theta0,
            trajectory: cl.trajectory.clone(),
            velocity: cl.velocity,
            actuator: cl.actuator,
            position_sensor: cl.position_sensor,
            velocity_sensor: cl.velocity_sensor,
            gain_inverse,
            q_d: vec![0.0; n],
            reference_t: f64::NAN,
            qd_d: vec![0.0; n],
            qdd_d: vec![0.0; n],
            q_meas: vec![0.0; n],
            qd_c: vec![0.0; n],
            q_prev: vec![0.0; n],
            signals: Signals::new(n),
            phi: DMatrix::zeros(n, p),
            y_p: if needs_filter { DMatrix::zeros(n, p) } else { DMatrix::zeros(0, 0) },
            y_g: if needs_filter { DMatrix::zeros(n, p) } else { DMatrix::zeros(0, 0) },
            theta_hat: vec![0.0; p],
            tau_cmd: vec![0.0; n],
            tau: vec![0.0; n],
            tau_prev: vec![0.0; n],
            keep_previous_torque: needs_filter || observer_velocity,
            tau_plant: vec![0.0; n],
            side_dx: vec![0.0; dim - 2 * n],
            h_mat: DMatrix::zeros(n, n),
            evaluations: 0,
        };
        if let Some(law) = &core.law {
            let inputs = AdaptationInputs { t: 0.0, phi: &core.phi, v: &core.signals.v, y_p: &core.y_p, y_g: &core.y_g, tau: &core.tau };
            law.check_inputs(&inputs)?;
        }
        core.actuator.reset();
        core.position_sensor.reset(cl.settings.seed);
        core.velocity_sensor.reset(cl.settings.seed.wrapping_add(1));

        // the initial plant state
        let mut x = vec![0.0; dim];
        core.reference(0.0);
        match &cl.initial.q {
            Some(q) => x[..n].copy_from_slice(q),
            None => x[..n].copy_from_slice(&core.q_d),
        }
        match &cl.initial.qd {
            Some(qd) => x[n..2 * n].copy_from_slice(qd),
            None => x[n..2 * n].copy_from_slice(&core.qd_d),
        }

        let s = &cl.settings;
        let steps = Self::count_periods(s);
        let rows = steps / s.decimation + 2;
        let mut layout: Vec<(&str, usize, bool)> = vec![
            ("t", 1, true),
            ("q", n, false),
            ("qd", n, false),
            ("q_ref", n, false),
            ("qd_ref", n, false),
            ("qdd_ref", n, false),
            ("q_meas", n, false),
            ("qd_hat", n, false),
            ("tau", n, false),
            ("tau_cmd", n, false),
            ("v", n, false),
            ("theta_hat", p, false),
            ("controller_state", nc, false),
            ("adaptation_state", na, false),
        ];
        let observer_state = (no > 0).then(|| {
            layout.push(("observer_state", no, false));
            layout.len() - 1
        });
        let monitor_idx = monitors.then(|| {
            let base = layout.len();
            layout.extend([("h2_supply", 1, true), ("h1_supply", 1, true), ("v_norm2", 1, true), ("storage", 1, true), ("h_min_eig", 1, true)]);
            (base, base + 1, base + 2, base + 3, base + 4)
        });
        let lyapunov = (monitors && core.gain_inverse.is_some()).then(|| {
            layout.push(("lyapunov", 1, true));
            layout.len() - 1
        });
        let log = RunLog::with_layout(&layout, rows);
        let index = LogIndex {
            t: 0,
            q: 1,
            qd: 2,
            q_ref: 3,
            qd_ref: 4,
            qdd_ref: 5,
            q_meas: 6,
            qd_hat: 7,
            tau: 8,
            tau_cmd: 9,
            v: 10,
            theta_hat: 11,
            controller_state: 12,
            adaptation_state: 13,
            observer_state,
            monitors: monitor_idx,
            lyapunov,
        };
        let integrated_dim = match s.mode {
            Mode::Continuous => dim,
            Mode::Sampled => 2 * n,
        };
        let dop = match s.integrator {
            Integrator::Dop853 { tol } => Some(Dop853::new(integrated_dim, tol)),
            Integrator::Rk4 { .. } => None,
        };
        let info = RunInfo {
            name: cl.name.clone(),
            joint_names: cl.plant.dynamics.joint_names().to_vec(),
            parameter_names: cl.model.parameter_names(),
            base_parameters: cl.model.base_parameters().map(Into::into),
            theta_true: core.theta_true[0].clone(),
            theta_true_final: core.theta_true.last().cloned().flatten(),
            mode: match s.mode {
                Mode::Continuous => "continuous".into(),
                Mode::Sampled => "sampled".into(),
            },
            period: s.period,
            substeps: match s.integrator {
                Integrator::Rk4 { substeps } => substeps,
                Integrator::Dop853 { .. } => 0,
            },
            integrator: s.integrator.name().into(),
            controller: cl.controller.name().into(),
            adaptation: core.law.as_ref().map_or("none".into(), |l| l.name().into()),
            velocity_source: core.velocity.name().into(),
            seed: s.seed,
            status: RunStatus::Completed,
            control_steps: 0,
            plant_steps: 0,
            evaluations: 0,
        };
        Ok(Engine {
            core,
            x,
            rk4: Rk4::new(integrated_dim),
            dop,
            log,
            index,
            settings: cl.settings,
            info,
            monitors_config: cl.monitors,
            ideal,
            switch_at,
            control_steps: 0,
            scratch: vec![0.0; dim],
            progress: cl.progress,
        })
    }

    /// Number of periods in the run (the last one may be shortened).
    fn count_periods(s: &Settings) -> usize {
        ((s.duration / s.period) - 1e-9).ceil().max(1.0) as usize
    }

    /// Appends the row of time `t` from the state and the core's current outputs.
    fn log_row(&mut self, t: f64) {
        let n = self.core.n;
        let c = &mut self.core;
        let ix = &self.index;
        let log = &mut self.log;
        let x = &self.x;
        log.push_value(ix.t, t);
        log.push(ix.q, &x[..n]);
        log.push(ix.qd, &x[n..2 * n]);
        log.push(ix.q_ref, &c.q_d);
        log.push(ix.qd_ref, &c.qd_d);
        log.push(ix.qdd_ref, &c.qdd_d);
        if self.settings.mode == Mode::Continuous {
            // the controller saw the state itself (and an observer's estimate, if any)
            log.push(ix.q_meas, &x[..n]);
            match c.velocity {
                VelocitySource::Observer(_) => log.push(ix.qd_hat, &c.qd_c),
                _ => log.push(ix.qd_hat, &x[n..2 * n]),
            }
        } else {
            log.push(ix.q_meas, &c.q_meas);
            log.push(ix.qd_hat, &c.qd_c);
        }
        log.push(ix.tau, &c.tau);
        log.push(ix.tau_cmd, &c.tau_cmd);
        log.push(ix.v, &c.signals.v);
        log.push(ix.theta_hat, &c.theta_hat);
        let (xc, xa, xo, m) = c.split_side(&x[2 * n..]);
        log.push(ix.controller_state, xc);
        log.push(ix.adaptation_state, xa);
        if let Some(i) = ix.observer_state {
            log.push(i, xo);
        }
        if let Some((h2, h1, vn, storage, eig)) = ix.monitors {
            log.push_value(h2, m[0]);
            log.push_value(h1, -m[0]);
            log.push_value(vn, m[1]);
            let s = c.segment;
            let ok = c.plants[s].mass_matrix(&mut c.plant_ws[s], &x[..n], &mut c.h_mat).is_ok();
            let st = if ok { 0.5 * quadratic_form(&c.h_mat, &c.signals.v) } else { f64::NAN };
            let lam = if ok { min_eigenvalue_symmetric(&mut c.h_mat) } else { f64::NAN };
            log.push_value(storage, st);
            log.push_value(eig, lam);
            if let (Some(li), Some(g)) = (ix.lyapunov, &c.gain_inverse) {
                let theta = c.theta_true[s].as_deref().unwrap_or(&c.theta0);
                let p = c.p;
                let mut w = 0.0;
                for i in 0..p {
                    let ti = c.theta_hat[i] - theta[i];
                    for j in 0..p {
                        w += ti * g[i * p + j] * (c.theta_hat[j] - theta[j]);
                    }
                }
                log.push_value(li, st + 0.5 * w);
            }
        }
    }

    /// Switches the plant to its second parameter set if the switch time is at or before `t`.
    fn maybe_switch(&mut self, t: f64, tiny: f64) -> bool {
        if let Some(ts) = self.switch_at {
            if ts <= t + tiny {
                self.core.segment = 1;
                self.switch_at = None;
                if let Some(d) = &mut self.dop {
                    d.reset_step_size();
                }
                return true;
            }
        }
        false
    }

    /// Integrates the integrated part of the state from `t0` to `t1`, stepping onto a plant
    /// switch inside the interval. `k1_ready`: RK4's first stage at `t0` is already computed.
    fn advance(&mut self, t0: f64, t1: f64, k1_ready: bool) -> Result<(), StepError> {
        let tiny = 1e-9 * self.settings.period;
        match self.settings.integrator {
            Integrator::Rk4 { substeps } => {
                let h = (t1 - t0) / substeps as f64;
                for j in 0..substeps {
                    let ta = t0 + j as f64 * h;
                    let tb = if j + 1 == substeps { t1 } else { t0 + (j + 1) as f64 * h };
                    let fresh = !(k1_ready && j == 0);
                    if j > 0 {
                        self.maybe_switch(ta, tiny);
                    }
                    match self.switch_at {
                        Some(ts) if ts > ta + tiny && ts < tb - tiny => {
                            if fresh {
                                self.rk4.step(&mut self.core, ta, ts - ta, &mut self.x)?;
                            } else {
                                self.rk4.finish_step(&mut self.core, ta, ts - ta, &mut self.x)?;
                            }
                            self.maybe_switch(ts, tiny);
                            self.rk4.step(&mut self.core, ts, tb - ts, &mut self.x)?;
                        }
                        _ => {
                            if fresh {
                                self.rk4.step(&mut self.core, ta, tb - ta, &mut self.x)?;
                            } else {
                                self.rk4.finish_step(&mut self.core, ta, tb - ta, &mut self.x)?;
                            }
                        }
                    }
                }
                Ok(())
            }
            Integrator::Dop853 { .. } => {
                let dop = self.dop.as_mut().expect("DOP853 buffers exist for the DOP853 integrator");
                match self.switch_at {
                    Some(ts) if ts > t0 + tiny && ts < t1 - tiny => {
                        dop.integrate(&mut self.core, t0, ts, &mut self.x)?;
                        self.maybe_switch(ts, tiny);
                        let dop = self.dop.as_mut().expect("DOP853 buffers exist");
                        dop.integrate(&mut self.core, ts, t1, &mut self.x)
                    }
                    _ => dop.integrate(&mut self.core, t0, t1, &mut self.x),
                }
            }
        }
    }

    /// The state check after a control step.
    fn check_state(&self) -> Result<(), (&'static str, f64)> {
        let n = self.core.n;
        if let Some(_bad) = self.x.iter().find(|v| !v.is_finite()) {
            return Err(("state", f64::NAN));
        }
        let norm = self.x[..2 * n].iter().fold(0.0f64, |m, v| m.max(v.abs()));
        if norm > self.settings.divergence_bound {
            return Err(("bound", norm));
        }
        Ok(())
    }

    fn run(mut self) -> Result<Run, SimError> {
        let s = self.settings.clone();
        let k_end = Self::count_periods(&s);
        let time = |k: usize| if k >= k_end { s.duration } else { k as f64 * s.period };
        let tiny = 1e-9 * s.period;
        let rk4_fixed = matches!(s.integrator, Integrator::Rk4 { .. });
        if s.mode == Mode::Continuous {
            self.core.eval = Eval::Full;
            if let Err(e) = self.core.initial_continuous(&mut self.x) {
                return Err(self.stop_with(0.0, e));
            }
        } else {
            self.core.eval = Eval::PlantOnly;
        }
        if let Some(p) = &self.progress {
            p.start(k_end);
        }
        for k in 0..=k_end {
            let t = time(k);
            if let Some(p) = &self.progress {
                p.set(k);
                if p.is_cancelled() {
                    let run = self.finish(RunStatus::Stopped { t, reason: "cancelled".into() });
                    return Err(SimError::Cancelled { t, run: Box::new(run) });
                }
            }
            self.maybe_switch(t, tiny);
            let logged = k % s.decimation == 0 || k == k_end;
            // outputs at (t_k, x_k)
            let outputs = match s.mode {
                Mode::Continuous => {
                    if rk4_fixed {
                        self.rk4.first_stage(&mut self.core, t, &self.x)
                    } else if logged {
                        self.core.derivative(t, &self.x, &mut self.scratch)
                    } else {
                        Ok(())
                    }
                }
                Mode::Sampled => self.core.sample(t, if k == 0 { s.period } else { t - time(k - 1) }, k == 0, &mut self.x),
            };
            if let Err(e) = outputs {
                return Err(self.stop_with(t, e));
            }
            if logged {
                self.log_row(t);
            }
            if k == k_end {
                break;
            }
            let t_next = time(k + 1);
            if s.mode == Mode::Sampled {
                // forward Euler on the controller-side states over the period
                let h = t_next - t;
                let n2 = 2 * self.core.n;
                for (xi, di) in self.x[n2..].iter_mut().zip(&self.core.side_dx) {
                    *xi += h * di;
                }
            }
            if let Err(e) = self.advance(t, t_next, rk4_fixed && s.mode == Mode::Continuous) {
                return Err(self.stop_with(t, e));
            }
            self.control_steps += 1;
            if let Err((what, norm)) = self.check_state() {
                let run = self.finish(RunStatus::Stopped { t: t_next, reason: if what == "bound" { "diverged".into() } else { "non-finite state".into() } });
                return Err(if what == "bound" {
                    SimError::Diverged { t: t_next, norm, bound: s.divergence_bound, run: Box::new(run) }
                } else {
                    SimError::NonFinite { t: t_next, what: what.into(), run: Box::new(run) }
                });
            }
        }
        Ok(self.finish(RunStatus::Completed))
    }

    /// The error for a failed step at `t`, with the partial run.
    fn stop_with(self, t: f64, e: StepError) -> SimError {
        match e {
            StepError::Dynamics(DynamicsError::NonFiniteInput { argument, .. }) => {
                let what = format!("the plant or model input '{argument}'");
                let run = self.finish(RunStatus::Stopped { t, reason: format!("non-finite {argument}") });
                SimError::NonFinite { t, what, run: Box::new(run) }
            }
            StepError::Dynamics(source) => {
                let run = self.finish(RunStatus::Stopped { t, reason: source.to_string() });
                SimError::DynamicsFailed { t, source, run: Box::new(run) }
            }
            StepError::NonFinite { what } => {
                let run = self.finish(RunStatus::Stopped { t, reason: format!("non-finite {what}") });
                SimError::NonFinite { t, what: what.into(), run: Box::new(run) }
            }
            StepError::StepSizeTooSmall { h_min } => {
                let run = self.finish(RunStatus::Stopped { t, reason: "step size too small".into() });
                SimError::StepSizeTooSmall { t, h_min, run: Box::new(run) }
            }
        }
    }

    /// The run with its info, metrics and certificate.
    fn finish(self, status: RunStatus) -> Run {
        let mut info = self.info;
        info.status = status;
        info.control_steps = self.control_steps;
        info.plant_steps = self.rk4.steps + self.dop.as_ref().map_or(0, |d| d.stats.accepted);
        info.evaluations = self.core.evaluations;
        let mut run = Run { info, log: self.log, metrics: None, certificate: None };
        run.metrics = compute_metrics(&run, self.settings.metrics).ok();
        if self.core.monitors {
            run.certificate = certify(&run, &self.monitors_config, self.ideal);
        }
        run
    }
}
