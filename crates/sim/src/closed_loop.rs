//! The closed-loop engine: a [`Plant`] and a [`ControllerStack`] (the controller of the KCO89
//! structure with its model of the arm, adaptation law, velocity source, trajectory and torque
//! limits), with sensors between them and passivity monitors beside them, run either in
//! continuous time or as a sampled-data loop.
//!
//! The engine owns only what is outside the controller: the plant and its integration, the
//! sensors, the log and the monitors. The torque always comes from the stack: in sampled mode
//! from [`ControllerStack::step`], the very call a user's own loop makes; in continuous mode from
//! its continuous-time outputs and derivative.
//!
//! # Execution modes
//!
//! **Continuous** ([`Mode::Continuous`]): one flat state vector
//! `x = [x_plant, x_ctrl, x_law, x_obs, m]` (`x_plant = [q, q']` for one arm; `m`: the two
//! monitor integrals) is integrated by RK4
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
//!                                the deployable discrete-time controller, inside the stack) and
//!                                the monitor integrals m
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

use adaptarm_control::{AdaptationLaw, ControlError, Controller, ControllerStack, LoopController, StackParts, TorqueLimits, Trajectory, VelocitySource};
use adaptarm_dynamics::{Dynamics, DynamicsError};
use nalgebra::DMatrix;

use crate::dop853::{Dop853, Tolerances};
use crate::error::{SimError, StepError};
use crate::log::{Channel, LogLayout, Run, RunBaseParameters, RunInfo, RunLog, RunStatus};
use crate::progress::RunProgress;
use crate::lyapunov::{min_eigenvalue_symmetric, min_eigenvalue_symmetric_col_major, quadratic_form, quadratic_form_col_major};
use crate::metrics::{compute_metrics, MetricsOptions};
use crate::ode::OdeSystem;
use crate::passivity::{certify, MonitorConfig};
use crate::plant::Plant;
use crate::rk4::Rk4;
use crate::sensor::SensorChain;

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
    /// Stream the log to this `.npz` while the run goes (bounded memory); the returned run keeps
    /// at most `keep_rows` rows of it.
    pub stream: Option<std::path::PathBuf>,
    /// With `stream`: the most rows the returned run keeps (every k-th, k as small as that allows).
    pub keep_rows: usize,
    /// For a controller in standard parameters of a URDF arm: the arm's base-parameter set, so
    /// that the metrics report the parameter error in the identifiable directions too
    /// (`RunInfo::identifiable`).
    pub identifiable: Option<RunBaseParameters>,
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
            stream: None,
            keep_rows: 100_000,
            identifiable: None,
        }
    }
}

/// Rows of a streamed log kept in memory between writes to its file.
const STREAM_CHUNK_ROWS: usize = 4096;

/// Logs smaller than this (bytes) are not checked against the available memory.
const SMALL_LOG_BYTES: u64 = 4 << 20;

/// The memory the process may still take (bytes): `MemAvailable` of `/proc/meminfo`, and the
/// room left under a cgroup v2 memory limit; `None` where neither can be read.
pub fn available_memory() -> Option<u64> {
    let meminfo = std::fs::read_to_string("/proc/meminfo").ok().and_then(|t| {
        t.lines().find(|l| l.starts_with("MemAvailable:")).and_then(|l| l.split_whitespace().nth(1)).and_then(|kb| kb.parse::<u64>().ok()).map(|kb| kb * 1024)
    });
    let read = |p: &str| std::fs::read_to_string(p).ok().and_then(|t| t.trim().parse::<u64>().ok());
    let cgroup = match (read("/sys/fs/cgroup/memory.max"), read("/sys/fs/cgroup/memory.current")) {
        (Some(max), Some(cur)) => Some(max.saturating_sub(cur)),
        _ => None,
    };
    match (meminfo, cgroup) {
        (Some(a), Some(b)) => Some(a.min(b)),
        (a, b) => a.or(b),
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
    /// What is simulated (an [`crate::ArmPlant`], or any [`Plant`]).
    pub plant: Box<dyn Plant>,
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
    /// The controller's software torque limits (saturation, rate limit).
    pub limits: TorqueLimits,
    /// Position sensor models (sampled mode).
    pub position_sensor: SensorChain,
    /// Velocity sensor models (sampled mode, measured velocity).
    pub velocity_sensor: SensorChain,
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
    /// adaptation, measured velocity, ideal sensors, no torque limit and [`Settings::default`].
    pub fn new(plant: impl Plant + 'static, model: Arc<dyn Dynamics>, controller: Arc<dyn Controller>, trajectory: Arc<dyn Trajectory>) -> Self {
        Self::new_boxed(Box::new(plant), model, controller, trajectory)
    }

    /// [`ClosedLoop::new`] with the plant already boxed.
    fn new_boxed(plant: Box<dyn Plant>, model: Arc<dyn Dynamics>, controller: Arc<dyn Controller>, trajectory: Arc<dyn Trajectory>) -> Self {
        ClosedLoop {
            name: String::new(),
            plant,
            model,
            controller,
            adaptation: None,
            trajectory,
            velocity: VelocitySource::Measured,
            limits: TorqueLimits::none(),
            position_sensor: SensorChain::none(),
            velocity_sensor: SensorChain::none(),
            monitors: MonitorConfig::default(),
            settings: Settings::default(),
            initial: InitialState::default(),
            theta_true: None,
            progress: None,
        }
    }

    /// A loop of `plant` and the controller stack made of `parts` (its `theta0` becomes
    /// `initial.theta_hat`).
    pub fn from_parts(plant: impl Plant + 'static, parts: StackParts) -> Self {
        Self::from_boxed_parts(Box::new(plant), parts)
    }

    /// [`ClosedLoop::from_parts`] with the plant already boxed (an outside engine's plant, or
    /// one chosen at run time).
    pub fn from_boxed_parts(plant: Box<dyn Plant>, parts: StackParts) -> Self {
        let StackParts { model, controller, adaptation, velocity, trajectory, limits, theta0 } = parts;
        let mut cl = ClosedLoop::new_boxed(plant, model, controller, trajectory);
        cl.adaptation = adaptation;
        cl.velocity = velocity;
        cl.limits = limits;
        cl.initial.theta_hat = theta0;
        cl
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

    /// Why the run does not meet the assumptions of KCO89's passivity theory (no unmodelled plant
    /// effect, ideal sensors, no torque limit, continuous time, measured velocity), in words; empty
    /// when it meets them all.
    pub fn theory_gaps(&self) -> Vec<String> {
        let mut gaps = self.plant.unmodelled_effects();
        gaps.extend(adaptarm_control::stack::theory_gaps_of(&self.limits, &self.velocity));
        gaps.extend(loop_gaps(&self.position_sensor, &self.velocity_sensor, &self.settings));
        gaps
    }

    /// Whether [`ClosedLoop::theory_gaps`] is empty.
    pub fn is_ideal(&self) -> bool {
        self.theory_gaps().is_empty()
    }

    /// Checks sizes and settings.
    ///
    /// # Errors
    ///
    /// [`SimError::Shape`] for blocks or vectors of the wrong size, [`SimError::BadOption`] for
    /// settings out of range or a combination the mode does not allow (finite differences, rate
    /// limits or sensors in continuous mode).
    pub fn validate(&self) -> Result<(), SimError> {
        let n = self.model.dof();
        let p = self.model.num_parameters();
        let shape = |argument: &str, expected: usize, actual: usize| SimError::Shape { argument: argument.into(), expected: format!("({expected},)"), actual: format!("({actual},)") };
        let bad = |name: &str, value: String, allowed: &str| SimError::BadOption { name: name.into(), value, allowed: allowed.into() };
        self.plant.check()?;
        for (what, size) in [("plant joint positions", self.plant.nq()), ("plant joint velocities", self.plant.nv()), ("plant inputs", self.plant.nu())] {
            if size != n {
                return Err(shape(&format!("{what} (against the model's joints)"), n, size));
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
        check_settings(&self.settings, self.plant.as_ref(), &self.position_sensor, &self.velocity_sensor)?;
        let s = &self.settings;
        if s.mode == Mode::Continuous {
            if matches!(self.velocity, VelocitySource::FiniteDifference) {
                return Err(bad("observer.kind", "finite_difference".into(), "a sampled loop for finite differences (sampling.mode = \"sampled\")"));
            }
            if !self.limits.is_static() {
                return Err(bad("actuator.rate_limit", "a rate limit".into(), "a sampled loop for rate limits (sampling.mode = \"sampled\")"));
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
    /// Before the run: as [`ClosedLoop::validate`], and [`SimError::Control`] for stack parts that
    /// do not fit together. During the run: [`SimError::NonFinite`], [`SimError::Diverged`],
    /// [`SimError::DynamicsFailed`], [`SimError::ControllerFailed`], [`SimError::StepSizeTooSmall`],
    /// [`SimError::PlantFailed`] (a plant that integrates itself failed its step) or (on a cancel
    /// request through [`ClosedLoop::progress`]) [`SimError::Cancelled`], each carrying the
    /// partial run.
    pub fn run(self) -> Result<Run, SimError> {
        self.validate()?;
        self.into_simulation()?.run()
    }

    /// The loop with its controller stack built: a [`Simulation`] of the plant and the stack.
    ///
    /// # Errors
    ///
    /// [`SimError::Control`] for stack parts that do not fit together.
    pub fn into_simulation(self) -> Result<Simulation, SimError> {
        let ClosedLoop { name, plant, model, controller, adaptation, trajectory, velocity, limits, position_sensor, velocity_sensor, monitors, settings, initial, theta_true, progress } =
            self;
        let stack = ControllerStack::new(StackParts { model, controller, adaptation, velocity, trajectory, limits, theta0: initial.theta_hat.clone() })?;
        Ok(Simulation { name, plant, controller: Box::new(stack), position_sensor, velocity_sensor, monitors, settings, initial_q: initial.q, initial_qd: initial.qd, theta_true, progress })
    }
}

/// The checks of the settings any simulation needs: duration, period, decimation, bound,
/// integrator, and what continuous time cannot have (a plant that integrates itself, sensor
/// models).
///
/// # Errors
///
/// [`SimError::BadOption`] naming the setting.
fn check_settings(s: &Settings, plant: &dyn Plant, position_sensor: &SensorChain, velocity_sensor: &SensorChain) -> Result<(), SimError> {
    let bad = |name: &str, value: String, allowed: &str| SimError::BadOption { name: name.into(), value, allowed: allowed.into() };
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
        Integrator::Dop853 { tol } if !(tol.rtol > 0.0 && tol.atol > 0.0) => return Err(bad("sampling.rtol/atol", format!("{}/{}", tol.rtol, tol.atol), "numbers > 0")),
        _ => {}
    }
    if s.mode == Mode::Continuous {
        if plant.steps_itself() {
            return Err(bad("sampling.mode", "\"continuous\"".into(), &format!("\"sampled\" for the plant \"{}\", which integrates itself", plant.name())));
        }
        if !position_sensor.is_identity() || !velocity_sensor.is_identity() {
            return Err(bad("sensor", "sensor models".into(), "a sampled loop for sensor models (sampling.mode = \"sampled\")"));
        }
    }
    Ok(())
}

/// The assumptions a loop's sensors and mode leave, in words (plant and controller add theirs).
fn loop_gaps(position_sensor: &SensorChain, velocity_sensor: &SensorChain, settings: &Settings) -> Vec<String> {
    let mut gaps = Vec::new();
    if !position_sensor.is_identity() || !velocity_sensor.is_identity() {
        gaps.push("sensor models (noise, quantisation or delay)".into());
    }
    if settings.mode == Mode::Sampled {
        gaps.push(format!(
            "a sampled controller (T = {} ms, zero-order hold, forward Euler): the inequalities are continuous-time ones, and a sampled loop holds them only up to terms that vanish as T -> 0",
            settings.period * 1e3
        ));
    }
    gaps
}

/// Any plant and any [`LoopController`] with sensors, monitors and settings: what the engine runs.
/// [`ClosedLoop`] makes one with a single arm's controller stack; the cooperative arms make one
/// with their controller.
#[derive(Debug)]
pub struct Simulation {
    /// A name carried into the run's info.
    pub name: String,
    /// What is simulated.
    pub plant: Box<dyn Plant>,
    /// What controls it.
    pub controller: Box<dyn LoopController>,
    /// Position sensor models (sampled mode).
    pub position_sensor: SensorChain,
    /// Velocity sensor models (sampled mode, measured velocity).
    pub velocity_sensor: SensorChain,
    /// Monitors and certificate settings (the KCO89 monitors need a controller stack).
    pub monitors: MonitorConfig,
    /// Run settings.
    pub settings: Settings,
    /// `q(0)`; default the controller's desired `q_d(0)`.
    pub initial_q: Option<Vec<f64>>,
    /// `q'(0)`; default `q'_d(0)`.
    pub initial_qd: Option<Vec<f64>>,
    /// The true parameters in the controller's parameterisation; default the plant's where their
    /// count matches.
    pub theta_true: Option<Vec<f64>>,
    /// Where the run reports the control steps done.
    pub progress: Option<Arc<RunProgress>>,
}

impl Simulation {
    /// Why the run does not meet the passivity theory's assumptions (plant, sensors, mode,
    /// controller), in words.
    pub fn theory_gaps(&self) -> Vec<String> {
        let mut gaps = self.plant.unmodelled_effects();
        gaps.extend(self.controller.theory_gaps());
        gaps.extend(loop_gaps(&self.position_sensor, &self.velocity_sensor, &self.settings));
        gaps
    }

    /// Runs the simulation to its final time (see [`ClosedLoop::run`]).
    ///
    /// # Errors
    ///
    /// As [`ClosedLoop::run`].
    pub fn run(self) -> Result<Run, SimError> {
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

/// The plant, the controller stack, the sensors and the monitors, and their scratch space.
struct Core {
    /// Length of the plant's state.
    ns: usize,
    /// Length of the stack's continuous state `z`.
    nz: usize,
    monitors: bool,
    eval: Eval,
    plant: Box<dyn Plant>,
    segment: usize,
    theta_true: Vec<Option<Vec<f64>>>,
    ctrl: Box<dyn LoopController>,
    position_sensor: SensorChain,
    velocity_sensor: SensorChain,
    gain_inverse: Option<Vec<f64>>,
    /// Whether every off-diagonal entry of `gain_inverse` is zero (the Lyapunov function then
    /// adds its diagonal terms only, see `gain_form`).
    gain_diagonal: bool,
    /// The sensors' outputs at the last sample.
    q_meas: Vec<f64>,
    qd_meas: Vec<f64>,
    /// The monitor rates `[v^T Phi theta~, ||v||^2]` at the last sample (sampled mode).
    monitor_rates: [f64; 2],
    h_mat: DMatrix<f64>,
    evaluations: u64,
    /// The plant's extra measurement the controller takes (grasp wrenches), and whether a sample
    /// has been taken (the first sample has no held torque to measure under).
    extra: Vec<f64>,
    sampled_once: bool,
}

impl std::fmt::Debug for Core {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Core").field("plant", &self.plant).field("controller", &self.ctrl).finish_non_exhaustive()
    }
}

impl Core {
    /// `[v^T Phi theta~, ||v||^2]` from the stack's last signals, summed in registers (the
    /// monitors are on only for a controller stack).
    #[inline]
    fn monitor_rates(&self) -> [f64; 2] {
        let Some(stack) = self.ctrl.as_stack() else { return [0.0; 2] };
        let theta = self.theta_true[self.segment].as_deref().unwrap_or(stack.theta0());
        let v = &stack.signals().v[..];
        let mut supply = 0.0;
        for ((col, th), th_true) in stack.phi().as_slice().chunks_exact(v.len()).zip(stack.theta_hat()).zip(theta) {
            let mut col_v = 0.0;
            for (c, vi) in col.iter().zip(v) {
                col_v += c * vi;
            }
            supply += (th - th_true) * col_v;
        }
        [supply, v.iter().map(|vi| vi * vi).sum()]
    }

    /// One sample of the sampled loop at `t`: the sensors read the plant, the stack steps, and
    /// the monitor rates are taken from its signals.
    fn sample(&mut self, t: f64, x: &[f64]) -> Result<(), StepError> {
        let xp = &x[..self.ns];
        self.q_meas.copy_from_slice(self.plant.positions(xp));
        self.position_sensor.measure(&mut self.q_meas);
        if !self.extra.is_empty() {
            if self.sampled_once {
                self.plant.extra_measurement(t, xp, self.ctrl.torque(), &mut self.extra);
                self.ctrl.set_extra_measurement(&self.extra);
            }
            self.sampled_once = true;
        }
        let qd = if self.ctrl.needs_measured_velocity() {
            self.qd_meas.copy_from_slice(self.plant.velocities(xp));
            self.velocity_sensor.measure(&mut self.qd_meas);
            Some(&self.qd_meas[..])
        } else {
            None
        };
        self.ctrl.advance(t, &self.q_meas, qd)?;
        if self.monitors {
            self.monitor_rates = self.monitor_rates();
        }
        Ok(())
    }

    /// The stack's continuous-time initial state from the plant's initial state.
    fn initial_continuous(&mut self, x: &mut [f64]) -> Result<(), StepError> {
        let (xp, rest) = x.split_at_mut(self.ns);
        let (z, m) = rest.split_at_mut(self.nz);
        m.fill(0.0);
        let q = self.plant.positions(xp);
        let qd = self.plant.velocities(xp);
        self.ctrl.continuous_initial_state(0.0, q, qd, z)?;
        Ok(())
    }
}

impl From<ControlError> for StepError {
    fn from(e: ControlError) -> Self {
        match e {
            ControlError::Dynamics(d) => StepError::Dynamics(d),
            other => StepError::Control(other),
        }
    }
}

impl OdeSystem for Core {
    fn dim(&self) -> usize {
        match self.eval {
            Eval::Full => self.ns + self.nz + if self.monitors { 2 } else { 0 },
            Eval::PlantOnly => self.ns,
        }
    }

    fn derivative(&mut self, t: f64, x: &[f64], dx: &mut [f64]) -> Result<(), StepError> {
        self.evaluations += 1;
        let ns = self.ns;
        if self.eval == Eval::PlantOnly {
            return self.plant.derivative(t, &x[..ns], self.ctrl.torque(), &mut dx[..ns]);
        }
        let (xp, rest) = x.split_at(ns);
        let (z, _) = rest.split_at(self.nz);
        let (dxp, drest) = dx.split_at_mut(ns);
        let (dz, dm) = drest.split_at_mut(self.nz);
        let q = self.plant.positions(xp);
        let qd = self.plant.velocities(xp);
        self.ctrl.continuous_outputs(t, q, qd, z)?;
        self.plant.derivative(t, xp, self.ctrl.torque(), dxp)?;
        self.ctrl.continuous_derivative(t, q, z, dz)?;
        if self.monitors {
            dm[..2].copy_from_slice(&self.monitor_rates());
        }
        Ok(())
    }
}

/// The channels of the logged arrays, each declared by the block that fills it: the engine's
/// time, the plant's `q`, `qd` and its own arrays, the controller's arrays, the monitors'.
struct LogChannels {
    t: Channel,
    q: Channel,
    qd: Channel,
    plant: Vec<Channel>,
    controller: Vec<Channel>,
    monitors: Option<MonitorChannels>,
    lyapunov: Option<Channel>,
}

/// The monitors' logged arrays.
struct MonitorChannels {
    h2_supply: Channel,
    h1_supply: Channel,
    v_norm2: Channel,
    storage: Channel,
    h_min_eig: Channel,
}

/// `(theta^ - theta)^T G (theta^ - theta)` for the `p x p` matrix `g` (row-major), summed term
/// by term in row order, `i` outer and `j` inner. With `diagonal` (every off-diagonal entry of
/// `g` zero, known at set-up) only the diagonal terms are added when every `theta^_i - theta_i`
/// is finite: each skipped term is then an exact `+0` or `-0`, which leaves the sum's bits as
/// they are (the sum starts at `+0`), so the result is the full sum's bit for bit.
#[inline]
fn gain_form(g: &[f64], diagonal: bool, theta_hat: &[f64], theta: &[f64]) -> f64 {
    let p = theta_hat.len();
    let mut w = 0.0;
    if diagonal && theta_hat.iter().zip(theta).all(|(a, b)| (a - b).is_finite()) {
        for i in 0..p {
            let ti = theta_hat[i] - theta[i];
            w += ti * g[i * p + i] * ti;
        }
        return w;
    }
    for i in 0..p {
        let ti = theta_hat[i] - theta[i];
        for j in 0..p {
            w += ti * g[i * p + j] * (theta_hat[j] - theta[j]);
        }
    }
    w
}

/// Appends the concatenated `row` to `channels` of the given `widths`.
#[inline]
fn put_all(log: &mut RunLog, channels: &[Channel], widths: &[usize], row: &[f64]) {
    let mut k = 0;
    for (chan, w) in channels.iter().zip(widths) {
        log.put(*chan, &row[k..k + w]);
        k += w;
    }
}

/// A running simulation: the core, the state, the integrators, the log.
struct Engine {
    core: Core,
    x: Vec<f64>,
    rk4: Rk4,
    dop: Option<Dop853>,
    log: RunLog,
    channels: LogChannels,
    /// Scratch for the plant's and the controller's logged values, and their widths.
    plant_row: Vec<f64>,
    plant_widths: Vec<usize>,
    controller_row: Vec<f64>,
    controller_widths: Vec<usize>,
    settings: Settings,
    info: RunInfo,
    monitors_config: MonitorConfig,
    theory_gaps: Vec<String>,
    switches: Vec<f64>,
    next_switch: usize,
    control_steps: u64,
    scratch: Vec<f64>,
    progress: Option<Arc<RunProgress>>,
    /// A streamed log: its writer, the rows kept in memory, and how many rows were logged.
    stream: Option<Stream>,
}

/// The state of a log streamed to a file.
struct Stream {
    writer: crate::npz::StreamWriter,
    kept: RunLog,
    keep_every: u64,
    logged: u64,
}

impl Engine {
    fn new(sim: Simulation) -> Result<Self, SimError> {
        let theory_gaps = sim.theory_gaps();
        let Simulation { name, mut plant, controller: ctrl, position_sensor, velocity_sensor, monitors: monitors_config, settings, initial_q, initial_qd, theta_true, progress } = sim;
        plant.check()?;
        check_settings(&settings, plant.as_ref(), &position_sensor, &velocity_sensor)?;
        let n = ctrl.dof();
        let p = ctrl.num_parameters();
        let info_c = ctrl.info();
        let base_parameters: Option<RunBaseParameters> = ctrl.base_parameters().map(Into::into);
        let base_parameters_known = base_parameters.is_some();
        for (what, size) in [("plant joint positions", plant.nq()), ("plant joint velocities", plant.nv())] {
            if size != n {
                return Err(SimError::Shape { argument: format!("{what} (against the controller's)"), expected: format!("({n},)"), actual: format!("({size},)") });
            }
        }
        if plant.nu() != ctrl.nu() {
            return Err(SimError::Shape { argument: "plant inputs (against the controller's torques)".into(), expected: format!("({},)", ctrl.nu()), actual: format!("({},)", plant.nu()) });
        }
        let nz = ctrl.continuous_state_dim();
        let ns = plant.state_dim();
        let extra_dim = ctrl.extra_measurement_dim();
        if extra_dim > 0 && plant.extra_measurement_dim() != extra_dim {
            return Err(SimError::Shape {
                argument: format!("the measurement the controller takes from the plant \"{}\" (grasp wrenches)", plant.name()),
                expected: format!("({extra_dim},)"),
                actual: format!("({},)", plant.extra_measurement_dim()),
            });
        }
        let switches = plant.switch_times();
        let mut thetas = vec![theta_true.or_else(|| plant.true_parameters(0, p))];
        thetas.extend((1..=switches.len()).map(|k| plant.true_parameters(k, p)));
        // the KCO89 monitors need the stack's Phi, theta^ and v, and the true parameters
        let monitors = monitors_config.enabled && ctrl.as_stack().is_some() && thetas.iter().all(|t| t.is_some());
        let dim = ns + if settings.mode == Mode::Continuous { nz } else { 0 } + if monitors { 2 } else { 0 };
        // Gamma^-1 only for the monitors' Lyapunov function (without them, not copied and not
        // scanned per run: p^2 numbers, 1,849 for the Panda in base parameters)
        let gain_inverse = if monitors { monitors_config.gain_inverse.clone().filter(|g| g.len() == p * p) } else { None };

        // the initial plant state: q(0) = q_d(0), q'(0) = q'_d(0) unless given
        let (mut q_d, mut qd_d, mut qdd_d) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        ctrl.desired_joint_motion(0.0, &mut q_d, &mut qd_d, &mut qdd_d);
        for (name, v) in [("initial.q", &initial_q), ("initial.qd", &initial_qd)] {
            if let Some(v) = v {
                if v.len() != n {
                    return Err(SimError::Shape { argument: name.into(), expected: format!("({n},)"), actual: format!("({},)", v.len()) });
                }
            }
        }
        let q0 = initial_q.unwrap_or(q_d);
        let qd0 = initial_qd.unwrap_or(qd_d);
        let mut x = vec![0.0; dim];
        plant.initial_state(&q0, &qd0, &mut x[..ns])?;

        let steps = Self::count_periods(&settings);
        let rows = steps / settings.decimation + 2;
        let mut layout = LogLayout::new();
        let plant_signals = plant.log_signals();
        let controller_signals = ctrl.log_signals();
        let channels = LogChannels {
            t: layout.scalar("t"),
            q: layout.array("q", plant.nq()),
            qd: layout.array("qd", plant.nv()),
            plant: plant_signals.iter().map(|(name, width)| layout.array(name, *width)).collect(),
            controller: controller_signals.iter().map(|(name, width)| layout.array(name, *width)).collect(),
            monitors: monitors.then(|| MonitorChannels {
                h2_supply: layout.scalar("h2_supply"),
                h1_supply: layout.scalar("h1_supply"),
                v_norm2: layout.scalar("v_norm2"),
                storage: layout.scalar("storage"),
                h_min_eig: layout.scalar("h_min_eig"),
            }),
            lyapunov: (monitors && gain_inverse.is_some()).then(|| layout.scalar("lyapunov")),
        };
        let row_bytes = 8 * layout.row_width() as u64;
        let (log, stream) = match &settings.stream {
            None => {
                // refuse a log that would not fit before anything is computed
                let d = settings.decimation;
                let logged_rows = steps / d + 1 + usize::from(steps % d != 0);
                let bytes = (logged_rows as u64).saturating_mul(row_bytes);
                // a log under 4 MiB is never what runs a machine out of memory, and reading
                // /proc and the cgroup files per run was 6 % of a batch of short runs
                if let Some(avail) = (bytes >= SMALL_LOG_BYTES).then(available_memory).flatten() {
                    if bytes > avail / 10 * 8 {
                        let decimation = ((bytes as f64 / (0.5 * avail as f64)).ceil() as usize).max(2) * settings.decimation;
                        return Err(SimError::Invalid {
                            mistakes: vec![crate::error::Mistake {
                                path: "output.decimation".into(),
                                given: format!("{} ({} rows of {} values: {:.3} GB for the log)", settings.decimation, logged_rows, layout.row_width(), bytes as f64 / 1e9),
                                allowed: format!(
                                    "a log that fits in the {:.3} GB of memory available: output.decimation >= {decimation}, or output.stream = true (with output.file) to write it to disk as the run goes",
                                    avail as f64 / 1e9
                                ),
                            }],
                        });
                    }
                }
                (layout.build(rows)?, None)
            }
            Some(path) => {
                let keep_every = (rows as u64).div_ceil(settings.keep_rows.max(1) as u64).max(1);
                let kept_rows = (rows as u64 / keep_every) as usize + 2;
                let writer = crate::npz::StreamWriter::create(path, &layout.entries())?;
                (layout.build(STREAM_CHUNK_ROWS)?, Some(Stream { writer, kept: layout.build(kept_rows)?, keep_every, logged: 0 }))
            }
        };
        let plant_widths: Vec<usize> = plant_signals.iter().map(|(_, w)| *w).collect();
        let plant_row = vec![0.0; plant_widths.iter().sum()];
        let controller_widths: Vec<usize> = controller_signals.iter().map(|(_, w)| *w).collect();
        let controller_row = vec![0.0; controller_widths.iter().sum()];
        let integrated_dim = match settings.mode {
            Mode::Continuous => dim,
            Mode::Sampled => ns,
        };
        let dop = match settings.integrator {
            Integrator::Dop853 { tol } => Some(Dop853::new(integrated_dim, tol)),
            Integrator::Rk4 { .. } => None,
        };
        let info = RunInfo {
            name,
            plant: plant.name().to_string(),
            joint_names: plant.joint_names(),
            parameter_names: info_c.parameter_names,
            base_parameters,
            identifiable: if base_parameters_known { None } else { settings.identifiable.clone() },
            theta_true: thetas[0].clone(),
            theta_true_final: thetas.last().cloned().flatten(),
            mode: match settings.mode {
                Mode::Continuous => "continuous".into(),
                Mode::Sampled => "sampled".into(),
            },
            period: settings.period,
            substeps: match settings.integrator {
                Integrator::Rk4 { substeps } => substeps,
                Integrator::Dop853 { .. } => 0,
            },
            integrator: settings.integrator.name().into(),
            controller: info_c.controller,
            adaptation: info_c.adaptation,
            velocity_source: info_c.velocity_source,
            seed: settings.seed,
            status: RunStatus::Completed,
            control_steps: 0,
            plant_steps: 0,
            evaluations: 0,
            streamed: None,
            lanes: 1,
            array_shapes: Default::default(),
        };
        let mut core = Core {
            ns,
            nz,
            monitors,
            eval: Eval::Full,
            plant,
            segment: 0,
            theta_true: thetas,
            ctrl,
            position_sensor,
            velocity_sensor,
            gain_diagonal: gain_inverse.as_ref().is_some_and(|g| (0..p * p).all(|k| k / p == k % p || g[k] == 0.0)),
            gain_inverse,
            q_meas: vec![0.0; n],
            qd_meas: vec![0.0; n],
            monitor_rates: [0.0; 2],
            h_mat: DMatrix::zeros(n, n),
            evaluations: 0,
            extra: vec![0.0; extra_dim],
            sampled_once: false,
        };
        core.position_sensor.reset(settings.seed);
        core.velocity_sensor.reset(settings.seed.wrapping_add(1));
        Ok(Engine {
            core,
            x,
            rk4: Rk4::new(integrated_dim),
            dop,
            log,
            channels,
            plant_row,
            plant_widths,
            controller_row,
            controller_widths,
            settings,
            info,
            monitors_config,
            theory_gaps,
            switches,
            next_switch: 0,
            control_steps: 0,
            scratch: vec![0.0; dim],
            progress,
            stream,
        })
    }

    /// With a streamed log: writes the rows in memory to the file once there are a chunk's worth
    /// (`all`: whatever is there), keeping every `keep_every`-th in the run.
    fn flush_stream(&mut self, all: bool) -> Result<(), SimError> {
        let Some(st) = &mut self.stream else { return Ok(()) };
        let len = self.log.len();
        if len == 0 || (!all && len < STREAM_CHUNK_ROWS) {
            return Ok(());
        }
        for k in 0..len {
            let g = st.logged + k as u64;
            // every keep_every-th row, and the run's last
            if g.is_multiple_of(st.keep_every) || (all && k + 1 == len) {
                for (dst, src) in st.kept.series.iter_mut().zip(&self.log.series) {
                    dst.data.extend_from_slice(src.row(k));
                }
            }
        }
        st.writer.append(&self.log)?;
        st.logged += len as u64;
        self.log.clear();
        Ok(())
    }

    /// Number of periods in the run (the last one may be shortened).
    fn count_periods(s: &Settings) -> usize {
        ((s.duration / s.period) - 1e-9).ceil().max(1.0) as usize
    }

    /// Appends the row of time `t` from the state and the controller's current outputs.
    fn log_row(&mut self, t: f64) {
        let ns = self.core.ns;
        let ch = &self.channels;
        let c = &mut self.core;
        let log = &mut self.log;
        let x = &self.x;
        let xp = &x[..ns];
        log.put_value(ch.t, t);
        log.put(ch.q, c.plant.positions(xp));
        log.put(ch.qd, c.plant.velocities(xp));
        if !ch.plant.is_empty() {
            c.plant.set_logged_input(c.ctrl.torque());
            c.plant.log(t, xp, &mut self.plant_row);
            put_all(log, &ch.plant, &self.plant_widths, &self.plant_row);
        }
        let z = match self.settings.mode {
            Mode::Continuous => Some(&x[ns..ns + c.nz]),
            Mode::Sampled => None,
        };
        c.ctrl.log(z, &mut self.controller_row);
        put_all(log, &ch.controller, &self.controller_widths, &self.controller_row);
        if let (Some(mc), Some(stack)) = (&ch.monitors, c.ctrl.as_stack()) {
            let m = &x[ns + if self.settings.mode == Mode::Continuous { c.nz } else { 0 }..];
            log.put_value(mc.h2_supply, m[0]);
            log.put_value(mc.h1_supply, -m[0]);
            log.put_value(mc.v_norm2, m[1]);
            let ok = matches!(c.plant.mass_matrix(xp, &mut c.h_mat), Ok(true));
            let v = &stack.signals().v;
            let st = if ok { 0.5 * quadratic_form(&c.h_mat, v) } else { f64::NAN };
            let lam = if ok { min_eigenvalue_symmetric(&mut c.h_mat) } else { f64::NAN };
            log.put_value(mc.storage, st);
            log.put_value(mc.h_min_eig, lam);
            if let (Some(li), Some(g)) = (ch.lyapunov, &c.gain_inverse) {
                let theta = c.theta_true[c.segment].as_deref().unwrap_or(stack.theta0());
                let w = gain_form(g, c.gain_diagonal, stack.theta_hat(), theta);
                log.put_value(li, st + 0.5 * w);
            }
        }
    }

    /// The next plant switch time, if any.
    fn switch_at(&self) -> Option<f64> {
        self.switches.get(self.next_switch).copied()
    }

    /// Switches the plant to its next parameter segment if that switch time is at or before `t`.
    fn maybe_switch(&mut self, t: f64, tiny: f64) -> bool {
        if let Some(ts) = self.switch_at() {
            if ts <= t + tiny {
                self.next_switch += 1;
                self.core.segment = self.next_switch;
                self.core.plant.set_segment(self.next_switch);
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
        if self.core.plant.steps_itself() {
            // an outside engine: its own integrator over the period, the torque held
            self.maybe_switch(t0, tiny);
            let ns = self.core.ns;
            let c = &mut self.core;
            c.evaluations += 1;
            return c.plant.step(t0, t1, c.ctrl.torque(), &mut self.x[..ns]);
        }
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
                    match self.switch_at() {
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
                let switch = self.switch_at();
                let Some(dop) = self.dop.as_mut() else {
                    return Err(StepError::NonFinite { what: "DOP853 buffers (not set up)" });
                };
                match switch {
                    Some(ts) if ts > t0 + tiny && ts < t1 - tiny => {
                        dop.integrate(&mut self.core, t0, ts, &mut self.x)?;
                        self.maybe_switch(ts, tiny);
                        match self.dop.as_mut() {
                            Some(dop) => dop.integrate(&mut self.core, ts, t1, &mut self.x),
                            None => Err(StepError::NonFinite { what: "DOP853 buffers (not set up)" }),
                        }
                    }
                    _ => dop.integrate(&mut self.core, t0, t1, &mut self.x),
                }
            }
        }
    }

    /// The state check after a control step.
    fn check_state(&self) -> Result<(), (&'static str, f64)> {
        if self.x.iter().any(|v| !v.is_finite()) || (self.settings.mode == Mode::Sampled && !self.core.ctrl.is_finite()) {
            return Err(("state", f64::NAN));
        }
        let xp = &self.x[..self.core.ns];
        let q = self.core.plant.positions(xp);
        let qd = self.core.plant.velocities(xp);
        let norm = q.iter().chain(qd).fold(0.0f64, |m, v| m.max(v.abs()));
        if norm > self.settings.divergence_bound {
            return Err(("bound", norm));
        }
        Ok(())
    }

    fn run(self) -> Result<Run, SimError> {
        self.run_from(0)
    }

    /// The run from control step `k0` on: from the start (`k0 = 0`), or from the state `x` at
    /// `t_{k0}` with the rows before `k0` logged (a run handed back by the lane engine).
    fn run_from(mut self, k0: usize) -> Result<Run, SimError> {
        let s = self.settings.clone();
        let k_end = Self::count_periods(&s);
        let time = |k: usize| if k >= k_end { s.duration } else { k as f64 * s.period };
        let tiny = 1e-9 * s.period;
        let rk4_fixed = matches!(s.integrator, Integrator::Rk4 { .. });
        if s.mode == Mode::Continuous {
            self.core.eval = Eval::Full;
            if k0 == 0 {
                if let Err(e) = self.core.initial_continuous(&mut self.x) {
                    return Err(self.stop_with(0.0, e));
                }
            }
        } else {
            self.core.eval = Eval::PlantOnly;
        }
        if let (Some(p), 0) = (&self.progress, k0) {
            // (a run resumed from the lanes at k0 > 0 was started there; starting again would
            // show its counter going back to 0)
            p.start(k_end);
        }
        let ns = self.core.ns;
        for k in k0..=k_end {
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
                Mode::Sampled => self.core.sample(t, &self.x),
            };
            if let Err(e) = outputs {
                return Err(self.stop_with(t, e));
            }
            if logged {
                self.log_row(t);
                if let Err(e) = self.flush_stream(false) {
                    // keep what was computed: the run stops with its rows so far
                    let reason = e.to_string();
                    let run = self.finish(RunStatus::Stopped { t, reason: format!("the streamed log could not be written: {reason}") });
                    return Err(SimError::StreamFailed { t, reason, run: Box::new(run) });
                }
            }
            if k == k_end {
                break;
            }
            let t_next = time(k + 1);
            if s.mode == Mode::Sampled && self.core.monitors {
                // forward Euler on the monitor integrals over the period (the stack advances its
                // own states at its next step)
                let h = t_next - t;
                for (xi, di) in self.x[ns..].iter_mut().zip(&self.core.monitor_rates) {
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
            StepError::Dynamics(DynamicsError::NonFiniteInput { argument, .. }) | StepError::Control(ControlError::NonFinite { argument, .. }) => {
                let what = format!("the plant or model input '{argument}'");
                let run = self.finish(RunStatus::Stopped { t, reason: format!("non-finite {argument}") });
                SimError::NonFinite { t, what, run: Box::new(run) }
            }
            StepError::Dynamics(source) => {
                let run = self.finish(RunStatus::Stopped { t, reason: source.to_string() });
                SimError::DynamicsFailed { t, source, run: Box::new(run) }
            }
            StepError::Control(source) => {
                let run = self.finish(RunStatus::Stopped { t, reason: source.to_string() });
                SimError::ControllerFailed { t, source, run: Box::new(run) }
            }
            StepError::NonFinite { what } => {
                let run = self.finish(RunStatus::Stopped { t, reason: format!("non-finite {what}") });
                SimError::NonFinite { t, what: what.into(), run: Box::new(run) }
            }
            StepError::StepSizeTooSmall { h_min } => {
                let run = self.finish(RunStatus::Stopped { t, reason: "step size too small".into() });
                SimError::StepSizeTooSmall { t, h_min, run: Box::new(run) }
            }
            StepError::Plant { message } => {
                let run = self.finish(RunStatus::Stopped { t, reason: format!("the plant failed: {message}") });
                SimError::PlantFailed { t, message, run: Box::new(run) }
            }
        }
    }

    /// The run with its info, metrics and certificate; a streamed log is completed in its file
    /// (the run keeps every `keep_every`-th row, and its metrics and certificate are those of the
    /// rows it keeps).
    fn finish(mut self, status: RunStatus) -> Run {
        let flushed = self.flush_stream(true);
        let mut info = self.info;
        info.status = status;
        info.control_steps = self.control_steps;
        info.plant_steps = self.rk4.steps + self.dop.as_ref().map_or(0, |d| d.stats.accepted);
        info.evaluations = self.core.evaluations;
        let (log, stream) = match self.stream {
            Some(st) => {
                info.streamed = Some(crate::log::StreamedLog { file: st.writer.path().display().to_string(), rows: st.writer.rows(), keep_every: st.keep_every });
                (st.kept, Some(st.writer))
            }
            None => (self.log, None),
        };
        let mut run = Run { info, log, metrics: None, cooperative_metrics: None, certificate: None };
        run.metrics = compute_metrics(&run, self.settings.metrics).ok();
        if self.core.monitors {
            run.certificate = certify(&run, &self.monitors_config, &self.theory_gaps);
        }
        if let Some(w) = stream {
            // the file gets the metadata of the run as it stands; a file that cannot be written
            // leaves the run (in memory) intact and says so in its status
            let outcome = flushed.and_then(|_| w.finish(&crate::npz::run_metadata(&run), None));
            if let Err(e) = outcome {
                run.info.status = RunStatus::Stopped { t: run.log.t().last().copied().unwrap_or(0.0), reason: format!("the streamed log could not be written: {e}") };
            }
        }
        run
    }
}

/// A run prepared by the engine and stepped by the lane engine ([`crate::lanes`]): the engine
/// builds everything (state, log layout, info, monitors) and logs every row and finishes the run
/// with its own code, while the lane engine integrates the state of several runs together. A run
/// the lane engine cannot continue (a failed or suspicious step) is handed back with
/// [`HostedRun::resume`] at the step's start, and the engine's own loop redoes that step and
/// goes on, so the run ends (or stops) exactly as it would alone.
pub(crate) struct HostedRun {
    engine: Engine,
    /// The rows given by [`HostedRun::log_row_given`] not yet in the log.
    rows: RowStager,
}

/// The rows given by the lane code not yet in a run's log, each row's values in the order of
/// `columns`; [`RowStager::flush`] moves them into the log's arrays. Writing a whole row into
/// one block, and into each array a block of rows at a time, costs less than a push into each
/// of the row's twenty-odd arrays per row. The block has its full size from the start and a row
/// is written in place (no push, no length check per value).
#[derive(Clone, Default)]
struct RowStager {
    /// `block_rows` rows of `width` values, the first `rows` of them given.
    block: Vec<f64>,
    rows: usize,
    block_rows: usize,
    /// The arrays of a row in the order of its values, with their widths (empty until set).
    columns: Vec<(Channel, usize)>,
    /// The number of values in a row.
    width: usize,
}

/// Writes the monitors' values of a row given by the lane code into `out` (5 values, 6 with
/// `lyapunov`): the supplies and `||v||^2` from the monitor integrals `m`, the storage
/// `v^T H v / 2` and the smallest eigenvalue of `H` from the mass matrix `h` (column-major;
/// `h_mat` is scratch for n > 2), and with `lyapunov` (`Gamma^-1` row-major, whether it is
/// diagonal, the true parameters) the Lyapunov function
/// `storage + (theta^ - theta)^T Gamma^-1 (theta^ - theta) / 2`, in the engine's `log_row`
/// operations (the same bits). `v` and `theta^` are where the stack's log puts them in
/// `controller_row` (after q_ref, qd_ref, qdd_ref, q_meas, qd_hat, tau, tau_cmd: `7 n` values).
#[allow(clippy::too_many_arguments)]
#[inline]
fn monitor_values(out: &mut [f64], m: &[f64], h_mat: &mut DMatrix<f64>, h: &[f64], controller_row: &[f64], n: usize, p: usize, lyapunov: Option<(&[f64], bool, &[f64])>) {
    let v = &controller_row[7 * n..8 * n];
    let theta_hat = &controller_row[8 * n..8 * n + p];
    let st = 0.5 * quadratic_form_col_major(h, v);
    let lam = min_eigenvalue_symmetric_col_major(h, h_mat);
    out[..5].copy_from_slice(&[m[0], -m[0], m[1], st, lam]);
    if let Some((g, diagonal, theta)) = lyapunov {
        out[5] = st + 0.5 * gain_form(g, diagonal, theta_hat, theta);
    }
}

/// What [`monitor_values`] reads for a row: the monitor integrals, the scratch matrix, the mass
/// matrix, the joints, the parameters and the Lyapunov function's gains and true parameters.
type GivenMonitors<'a> = (&'a [f64], &'a mut DMatrix<f64>, &'a [f64], usize, usize, Option<(&'a [f64], bool, &'a [f64])>);

/// Writes the values of a row given by the lane code into `row` (the stager's next row, in the
/// order of [`given_columns`]): `t`, `q`, `q'`, the controller's logged values, the monitors.
#[inline]
fn write_given_row(row: &mut [f64], t: f64, q: &[f64], qd: &[f64], controller_row: &[f64], monitors: Option<GivenMonitors>) {
    row[0] = t;
    let (nq, nv) = (q.len(), qd.len());
    row[1..1 + nq].copy_from_slice(q);
    row[1 + nq..1 + nq + nv].copy_from_slice(qd);
    let at = 1 + nq + nv;
    row[at..at + controller_row.len()].copy_from_slice(controller_row);
    if let Some((m, h_mat, h, n, p, lyapunov)) = monitors {
        monitor_values(&mut row[at + controller_row.len()..], m, h_mat, h, controller_row, n, p, lyapunov);
    }
}

/// The arrays of a row given by the lane code ([`HostedRun::log_row_given`]), in the order of its
/// values: the order of the engine's `log_row`.
fn given_columns(e: &Engine) -> Vec<(Channel, usize)> {
    let (ch, c) = (&e.channels, &e.core);
    let xp = &e.x[..c.ns];
    let mut columns = vec![(ch.t, 1), (ch.q, c.plant.positions(xp).len()), (ch.qd, c.plant.velocities(xp).len())];
    columns.extend(ch.controller.iter().copied().zip(e.controller_widths.iter().copied()));
    if let Some(mc) = &ch.monitors {
        columns.extend([mc.h2_supply, mc.h1_supply, mc.v_norm2, mc.storage, mc.h_min_eig].map(|m| (m, 1)));
        columns.extend(ch.lyapunov.filter(|_| c.gain_inverse.is_some()).map(|li| (li, 1)));
    }
    columns
}

/// A run of the lane code that shares everything but its numbers with a [`HostedRun`] (its
/// template, see [`HostedRun::sibling`]) and has no engine of its own: a lane group builds one
/// engine, not one per run (building an engine was about a fifth of a batch of short runs). It
/// logs its rows into a log of the template's layout and finishes with the template's info and
/// settings; a sibling that the lane code cannot take to its end gets an engine of its own then,
/// built from its scenario, which adopts its rows ([`HostedRun::adopt`]) and goes on.
pub(crate) struct Sibling {
    log: RunLog,
    rows: RowStager,
    /// Joints, parameters, and the controller's logged values per row.
    n: usize,
    p: usize,
    controller_width: usize,
    info: RunInfo,
    settings: Settings,
    /// The integrated state at the start: the template's, which depends on none of the
    /// numbers a KCO89 sibling has of its own (a Slotine-Li sibling's own, `set_own`).
    x0: Vec<f64>,
    monitors: Option<SiblingMonitors>,
}

/// A sibling's own gains, for its monitors: `Gamma^-1` row-major and the strict-passivity
/// constant (what `build_loop` gives its `MonitorConfig`).
pub(crate) struct SiblingGains {
    pub(crate) gain_inverse: Vec<f64>,
    pub(crate) strict: crate::passivity::StrictPassivity,
}

/// What a sibling with the monitors needs of its own: its Lyapunov function's `Gamma^-1`, its
/// certificate's configuration, and the template's true parameters and theory gaps.
struct SiblingMonitors {
    gain_inverse: Option<Vec<f64>>,
    gain_diagonal: bool,
    config: MonitorConfig,
    theta_true: Vec<f64>,
    theory_gaps: Vec<String>,
    /// Scratch for the mass matrix.
    h_mat: DMatrix<f64>,
    /// Where the monitor integrals start in the state.
    offset: usize,
}

impl Sibling {
    /// The integrated state at the start.
    pub(crate) fn state(&self) -> &[f64] {
        &self.x0
    }

    /// The true parameters the monitors compare `theta^` with (the template's), with the
    /// monitors.
    pub(crate) fn theta_true(&self) -> Option<&[f64]> {
        self.monitors.as_ref().map(|m| m.theta_true.as_slice())
    }

    /// Logs the row of time `t` from the state `x = [q, q', ...]` with the controller's logged
    /// values `controller_row` and the mass matrix `h` (as [`HostedRun::log_row_given`]).
    pub(crate) fn log_row_given(&mut self, t: f64, x: &[f64], controller_row: &[f64], h: &[f64]) {
        debug_assert_eq!(controller_row.len(), self.controller_width);
        let n = self.n;
        let row = self.rows.next_row(&mut self.log);
        let monitors = self.monitors.as_mut().map(|mo| (&x[mo.offset..], &mut mo.h_mat, h, n, self.p, mo.gain_inverse.as_deref().map(|g| (g, mo.gain_diagonal, mo.theta_true.as_slice()))));
        write_given_row(row, t, &x[..n], &x[n..2 * n], controller_row, monitors);
    }

    /// The run's settings (the template's).
    pub(crate) fn settings(&self) -> &Settings {
        &self.settings
    }

    /// Makes the sibling a run of its own scenario where it may differ from the template's beyond
    /// the gains (a sampled Slotine-Li sibling, [`crate::lanes_slotine_li`]): its name, its
    /// initial state `x0` (the template's layout) and its model's base-parameter values
    /// (`base_parameters` where the controller's model is in base parameters, else the
    /// identifiable set, as the engine fills its info).
    pub(crate) fn set_own(&mut self, name: &str, x0: &[f64], base_parameters: Option<RunBaseParameters>, identifiable: Option<RunBaseParameters>) {
        debug_assert_eq!(x0.len(), self.x0.len());
        self.info.name = name.to_string();
        self.x0.copy_from_slice(x0);
        if self.info.base_parameters.is_some() {
            self.info.base_parameters = base_parameters;
        } else {
            self.info.identifiable = identifiable;
        }
    }

    /// Finishes the run at its last step `k_end`, every row logged, as [`HostedRun::complete`]
    /// does.
    pub(crate) fn complete(mut self, k_end: usize, lanes: usize) -> Run {
        self.rows.flush(&mut self.log);
        let substeps = rk4_substeps(&self.settings);
        let mut info = self.info;
        info.status = RunStatus::Completed;
        info.lanes = lanes;
        info.control_steps = k_end as u64;
        info.plant_steps = k_end as u64 * substeps;
        // (in continuous time the outputs at the last step are one more evaluation, as in the
        // engine's loop; a sampled run's sample evaluates none)
        info.evaluations = 4 * k_end as u64 * substeps + u64::from(self.settings.mode == Mode::Continuous);
        let mut run = Run { info, log: self.log, metrics: None, cooperative_metrics: None, certificate: None };
        run.metrics = compute_metrics(&run, self.settings.metrics).ok();
        if let Some(mo) = &self.monitors {
            run.certificate = certify(&run, &mo.config, &mo.theory_gaps);
        }
        run
    }
}

/// The rows [`RowStager`] holds before it moves them into the log.
const STAGED_ROWS: usize = 64;

impl RowStager {
    /// Sets the arrays of a row (in the order of its values) and makes its block, of
    /// [`STAGED_ROWS`] rows or the `log_rows` the log has room for if fewer (a run of a batch that
    /// keeps every 100th row logs 21: a block of 64 would be mostly memory never used).
    fn set_columns(&mut self, columns: Vec<(Channel, usize)>, log_rows: usize) {
        self.width = columns.iter().map(|(_, w)| w).sum();
        self.columns = columns;
        self.block_rows = log_rows.clamp(1, STAGED_ROWS);
        self.block = vec![0.0; self.block_rows * self.width];
        self.rows = 0;
    }

    /// Whether no row is staged.
    fn is_empty(&self) -> bool {
        self.rows == 0
    }

    /// The next row to write (every one of its `width` values), after a full block has been
    /// moved into `log`.
    #[inline]
    fn next_row(&mut self, log: &mut RunLog) -> &mut [f64] {
        if self.rows == self.block_rows {
            self.flush(log);
        }
        let (w, r) = (self.width, self.rows);
        self.rows += 1;
        &mut self.block[r * w..(r + 1) * w]
    }

    /// Moves the staged rows into `log`'s arrays, each array's values of all of them at once.
    fn flush(&mut self, log: &mut RunLog) {
        let (width, rows) = (self.width, self.rows);
        if rows == 0 {
            return;
        }
        let block = &self.block[..rows * width];
        let mut offset = 0;
        for &(chan, w) in &self.columns {
            let data = log.column_mut(chan);
            let old = data.len();
            data.resize(old + rows * w, 0.0);
            let dst = &mut data[old..];
            match w {
                // (an array of no values, such as the state of a controller without one)
                0 => {}
                1 => gather::<1>(dst, block, width, offset),
                2 => gather::<2>(dst, block, width, offset),
                3 => gather::<3>(dst, block, width, offset),
                4 => gather::<4>(dst, block, width, offset),
                _ => {
                    for (d, r) in dst.chunks_exact_mut(w).zip(block.chunks_exact(width)) {
                        d.copy_from_slice(&r[offset..offset + w]);
                    }
                }
            }
            offset += w;
        }
        self.rows = 0;
    }
}

/// Copies the values `offset..offset + W` of each row of `block` (rows of `width` values) into
/// `dst`, row after row: one array's part of a block of rows.
#[inline(always)]
fn gather<const W: usize>(dst: &mut [f64], block: &[f64], width: usize, offset: usize) {
    for (d, r) in dst.as_chunks_mut::<W>().0.iter_mut().zip(block.chunks_exact(width)) {
        for (di, ri) in d.iter_mut().zip(&r[offset..offset + W]) {
            *di = *ri;
        }
    }
}

impl HostedRun {
    /// The engine of `sim`, its continuous initial state computed; `Err` with the simulation's
    /// own result when it cannot start (run alone).
    pub(crate) fn new(sim: Simulation) -> Result<Self, Result<Run, SimError>> {
        let mut engine = match Engine::new(sim) {
            Ok(e) => e,
            Err(e) => return Err(Err(e)),
        };
        engine.core.eval = Eval::Full;
        if engine.settings.mode != Mode::Continuous || engine.core.initial_continuous(&mut engine.x).is_err() {
            return Err(engine.run());
        }
        Ok(HostedRun { engine, rows: RowStager::default() })
    }

    /// The run's progress reporter, if it has one: the lane code reports each control step into
    /// it and checks its cancel request, as the engine's loop does (a cancelled run is handed back
    /// with [`HostedRun::resume`] at the step, where the engine stops it as it would alone).
    pub(crate) fn progress(&self) -> Option<&Arc<RunProgress>> {
        self.engine.progress.as_ref()
    }

    /// The engine of `sim` in sampled mode with a controller stack, for the sampled lanes
    /// ([`crate::lanes_slotine_li`]); `Err` with the simulation's own result when it cannot be
    /// hosted (another mode, no stack, a progress reporter) or does not build.
    pub(crate) fn new_sampled(sim: Simulation) -> Result<Self, Result<Run, SimError>> {
        let engine = match Engine::new(sim) {
            Ok(e) => e,
            Err(e) => return Err(Err(e)),
        };
        if engine.settings.mode != Mode::Sampled || engine.core.ctrl.as_stack().is_none() || engine.progress.is_some() || engine.stream.is_some() {
            return Err(engine.run());
        }
        Ok(HostedRun { engine, rows: RowStager::default() })
    }

    /// The run's controller stack, where it has one.
    pub(crate) fn stack(&self) -> Option<&adaptarm_control::ControllerStack> {
        self.engine.core.ctrl.as_stack()
    }

    /// Restores the controller stack's state (`ControllerStack::state` layout), e.g. its state
    /// after step `k - 1` before [`HostedRun::resume`] at step `k` of a sampled run; `false`
    /// (nothing changed) when there is no stack or it refuses the state.
    pub(crate) fn set_stack_state(&mut self, state: &[f64]) -> bool {
        self.engine.core.ctrl.as_stack_mut().is_some_and(|st| st.set_state(state).is_ok())
    }

    /// The integrated state `x = [q, q', z, m]` at the start.
    pub(crate) fn state(&self) -> &[f64] {
        &self.engine.x
    }

    /// Whether the monitor integrals are part of the state.
    pub(crate) fn monitors(&self) -> bool {
        self.engine.core.monitors
    }

    /// The true parameters the monitors compare `theta^` with (first segment).
    pub(crate) fn theta_true(&self) -> Option<&[f64]> {
        self.engine.core.theta_true.first().and_then(|t| t.as_deref())
    }

    /// The run's settings.
    pub(crate) fn settings(&self) -> &Settings {
        &self.engine.settings
    }

    /// Number of control periods.
    pub(crate) fn periods(&self) -> usize {
        Engine::count_periods(&self.engine.settings)
    }

    /// Number of control periods of a run with `settings`.
    pub(crate) fn periods_of(settings: &Settings) -> usize {
        Engine::count_periods(settings)
    }

    /// Logs the row of step `k` (time `t`) from the state `x`, with the engine's own outputs at
    /// `(t, x)`; `false` when they cannot be evaluated (then resume at `k`).
    pub(crate) fn log_row(&mut self, t: f64, x: &[f64]) -> bool {
        self.flush_rows();
        let e = &mut self.engine;
        e.x.copy_from_slice(x);
        if e.rk4.first_stage(&mut e.core, t, &e.x).is_err() {
            return false;
        }
        e.log_row(t);
        true
    }

    /// Logs the row of time `t` from the state `x` as [`HostedRun::log_row`] does, with the
    /// controller's logged values (`controller_row`, in the order of its `log_signals`) and the
    /// plant's mass matrix `h` (column-major `nv x nv`) computed by the caller at `(t, x)` with
    /// the engine's operations: the rest of the row (`t`, `q`, `q'`, the monitors from `x`, the
    /// storage, the smallest eigenvalue of `h`, the Lyapunov function) is the engine's
    /// `log_row` code. `false` (nothing logged) for a plant that logs arrays of its own or a
    /// controller that is not a stack: then call [`HostedRun::log_row`].
    pub(crate) fn log_row_given(&mut self, t: f64, x: &[f64], controller_row: &[f64], h: &[f64]) -> bool {
        let e = &mut self.engine;
        if !e.channels.plant.is_empty() || e.core.ctrl.as_stack().is_none() || controller_row.len() != e.controller_row.len() || h.len() != e.core.h_mat.len() {
            return false;
        }
        if self.rows.columns.is_empty() {
            self.rows.set_columns(given_columns(e), e.log.rows_capacity());
        }
        let ns = e.core.ns;
        let nz = e.core.nz;
        let ch = &e.channels;
        let c = &mut e.core;
        let xp = &x[..ns];
        let row = self.rows.next_row(&mut e.log);
        let monitors = if ch.monitors.is_some() {
            // (the stack's state z is part of x in continuous time only)
            let m = &x[ns + if e.settings.mode == Mode::Continuous { nz } else { 0 }..];
            let n = c.ctrl.dof();
            let p = c.ctrl.num_parameters();
            let lyapunov = match (ch.lyapunov, &c.gain_inverse, c.ctrl.as_stack()) {
                (Some(_), Some(g), Some(stack)) => Some((g.as_slice(), c.gain_diagonal, c.theta_true[c.segment].as_deref().unwrap_or(stack.theta0()))),
                _ => None,
            };
            Some((m, &mut c.h_mat, h, n, p, lyapunov))
        } else {
            None
        };
        write_given_row(row, t, c.plant.positions(xp), c.plant.velocities(xp), controller_row, monitors);
        true
    }

    /// Moves the staged rows into the log.
    fn flush_rows(&mut self) {
        self.rows.flush(&mut self.engine.log);
    }

    /// A [`Sibling`] of this run (before its first row): the same loop with other gains in the
    /// lane code, which logs the rows of the engine's `log_row` and finishes as the engine's
    /// `finish` does. With the monitors, `gains` are the sibling's own `Gamma^-1` (row-major,
    /// for its Lyapunov function, where this run has one) and strict-passivity constant (for its
    /// certificate). `None` where a sibling would log or finish differently: a progress
    /// reporter, a streamed log, a plant that logs arrays of its own or switches its parameters,
    /// a controller that is not a stack, a plant whose state is not `[q, q']`, or a sibling
    /// `Gamma^-1` that is not this run's shape.
    pub(crate) fn sibling(&self, gains: impl FnOnce() -> SiblingGains) -> Option<Sibling> {
        let e = &self.engine;
        let c = &e.core;
        let n = c.ctrl.dof();
        let probe: Vec<f64> = (0..c.ns).map(|i| i as f64).collect();
        let plain_state = c.ns == 2 * n && c.plant.positions(&probe) == &probe[..n] && c.plant.velocities(&probe) == &probe[n..];
        // the gains made only for the monitors, their one user (for the Panda's 70 parameters a
        // `Gamma^-1` of 4,900 values a run, made and dropped with the monitors off)
        let gains = c.monitors.then(gains);
        let gains_fit = match (&c.gain_inverse, &gains) {
            (Some(g), Some(own)) => g.len() == own.gain_inverse.len(),
            _ => true,
        };
        let eligible = e.progress.is_none() && e.stream.is_none() && e.channels.plant.is_empty() && e.switches.is_empty() && c.ctrl.as_stack().is_some() && plain_state && gains_fit && e.log.is_empty() && self.rows.is_empty();
        if !eligible {
            return None;
        }
        let monitors = gains.map(|gains| {
            let gain_inverse = c.gain_inverse.as_ref().map(|_| gains.gain_inverse);
            SiblingMonitors {
                gain_diagonal: gain_inverse.as_ref().is_some_and(|g| (0..g.len()).all(|k| k / c.ctrl.num_parameters() == k % c.ctrl.num_parameters() || g[k] == 0.0)),
                config: MonitorConfig { gain_inverse: gain_inverse.clone(), strict: gains.strict, ..e.monitors_config.clone() },
                gain_inverse,
                theta_true: c.theta_true[0].clone().unwrap_or_default(),
                theory_gaps: e.theory_gaps.clone(),
                h_mat: c.h_mat.clone(),
                offset: c.ns + if e.settings.mode == Mode::Continuous { c.nz } else { 0 },
            }
        });
        let mut rows = RowStager::default();
        rows.set_columns(given_columns(e), e.log.rows_capacity());
        Some(Sibling { log: e.log.empty_like(), rows, n, p: c.ctrl.num_parameters(), controller_width: e.controller_row.len(), info: e.info.clone(), settings: e.settings.clone(), x0: e.x.clone(), monitors })
    }

    /// Takes `sibling`'s rows as this run's (this run built from the sibling's scenario, before
    /// its first row): then [`HostedRun::resume`] goes on from them.
    pub(crate) fn adopt(&mut self, mut sibling: Sibling) {
        sibling.rows.flush(&mut sibling.log);
        self.engine.log = sibling.log;
    }

    /// Finishes the run at its last step `k_end` with the state `x` there, every row logged
    /// (the last one too, by the lane code): what [`HostedRun::resume`] at `k_end` gives when the
    /// engine's own outputs there are the ones logged. `lanes` as for `resume`.
    pub(crate) fn complete(self, k_end: usize, x: &[f64], lanes: usize) -> Run {
        let mut e = self.into_engine_at(k_end, x, lanes);
        // (in continuous time the outputs at the last step are one more evaluation of the
        // derivative, as in the engine's loop; a sampled run's sample evaluates none)
        if e.settings.mode == Mode::Continuous {
            e.core.evaluations += 1;
        }
        e.finish(RunStatus::Completed)
    }

    /// Hands the run back to the engine at step `k` with the state `x` at `t_k` (every row before
    /// `k` logged): the engine runs the rest, from the outputs at `t_k` on, and finishes it.
    /// `lanes`: the width of the lane group it was stepped in (for its info).
    pub(crate) fn resume(self, k: usize, x: &[f64], lanes: usize) -> Result<Run, SimError> {
        self.into_engine_at(k, x, lanes).run_from(k)
    }

    /// The engine at the start of step `k` with the state `x` there, every staged row in its log
    /// and its counters those of the engine's own loop at that step.
    fn into_engine_at(mut self, k: usize, x: &[f64], lanes: usize) -> Engine {
        self.flush_rows();
        let mut e = self.engine;
        e.x.copy_from_slice(x);
        e.info.lanes = lanes;
        let substeps = rk4_substeps(&e.settings);
        e.control_steps = k as u64;
        e.rk4.steps = k as u64 * substeps;
        e.core.evaluations = 4 * k as u64 * substeps;
        e
    }
}

/// The RK4 sub-steps per control period of a run with `settings` (0 for DOP853, whose steps the
/// engine counts itself).
fn rk4_substeps(settings: &Settings) -> u64 {
    match settings.integrator {
        Integrator::Rk4 { substeps } => substeps as u64,
        Integrator::Dop853 { .. } => 0,
    }
}

#[cfg(test)]
mod gain_form_tests {
    use super::gain_form;

    /// The diagonal path gives the full double sum's bits (the skipped terms are exact zeros),
    /// including `theta^ = theta` (every term zero) and negative differences.
    #[test]
    fn the_diagonal_path_is_the_full_sum_bit_for_bit() {
        let g = [5.0, 0.0, 0.0, 0.0, 0.0, 0.3, 0.0, 0.0, 0.0, 0.0, 17.0, 0.0, 0.0, 0.0, 0.0, 1e-3];
        let theta = [0.15, 0.04, 0.03, 0.025];
        for (k, theta_hat) in [[0.0, 0.002, -0.1, 0.03], theta, [1e200, -3.0, 0.1, 1e-300], [0.15, 0.0400001, 1e5, -7.0]].iter().enumerate() {
            let (fast, full) = (gain_form(&g, true, theta_hat, &theta), gain_form(&g, false, theta_hat, &theta));
            assert_eq!(fast.to_bits(), full.to_bits(), "case {k}: {fast:e} vs {full:e}");
        }
        // a non-finite difference takes the full sum (inf * 0 is NaN there)
        let inf = [f64::INFINITY, 0.0, 0.0, 0.0];
        assert!(gain_form(&g, true, &inf, &theta).is_nan() && gain_form(&g, false, &inf, &theta).is_nan());
    }
}
