//! One call runs a whole scenario; one call runs a batch over all cores.
//!
//! Batches are deterministic: each run depends only on its own scenario (and seed), never on the
//! thread it ran on or on the other runs, so the same inputs give the same runs bit for bit
//! whatever the number of threads. Results come back in the order of the inputs.
//!
//! # References
//!
//! MuJoCo's `python/mujoco/rollout.cc` (batch rollouts, one independent state per run); rayon's
//! work-stealing `par_iter`.

use std::path::Path;
use std::sync::Arc;

use adaptarm_control::{ControllerStack, StackParts, TorqueLimits};
use adaptarm_dynamics::Dynamics;
use rayon::prelude::*;

use crate::closed_loop::{ClosedLoop, InitialState, Integrator, Mode, Settings};
use crate::disturbance::SinusoidDisturbance;
use crate::dop853::Tolerances;
use crate::error::SimError;
use crate::log::Run;
use crate::metrics::MetricsOptions;
use crate::passivity::MonitorConfig;
use crate::plant::{ArmPlant, Friction, PayloadChange, Plant};
use crate::progress::RunProgress;
use crate::registry::{each, IntegratorKind, ModeKind, PlantEngine};
use crate::robot::{build_robot, BuiltRobot};
use crate::scenario::{Scenario, StackSpec};
use crate::sensor::{Delay, GaussianNoise, Quantisation, SensorChain};

/// The closed loop a scenario describes, ready to run. Every block comes from its kind's builder
/// in the registry ([`crate::registry`]).
///
/// # Errors
///
/// [`SimError::Invalid`] for mistakes that need the robot to be found (the scenario was
/// validated when read); [`SimError::Control`] or [`SimError::BadOption`] for a block that
/// refuses its gains; [`SimError::BadOption`] for `plant.engine = "mujoco"`, whose plant this
/// crate cannot build (the Python package builds it and passes it to [`build_loop_with`]).
pub fn build_loop(s: &Scenario) -> Result<ClosedLoop, SimError> {
    if s.plant.engine != PlantEngine::Adaptarm {
        return Err(SimError::BadOption {
            name: "plant.engine".into(),
            value: format!("\"{}\"", s.plant.engine),
            allowed: "\"adaptarm\" here: an outside engine's plant is built by its own package (for \"mujoco\": adaptarm.simulate in Python) and given to adaptarm_sim::build_loop_with".into(),
        });
    }
    build_loop_with(s, |_, arm| Ok(Box::new(arm)))
}

/// The scenario's plant as adaptarm simulates it: the true arm with its friction, payload change
/// and disturbance.
fn arm_plant(s: &Scenario, robot: &BuiltRobot) -> Result<ArmPlant, SimError> {
    let n = robot.plant.dof();
    let mut plant = ArmPlant::new(robot.plant.clone());
    if s.plant.viscous.is_some() || s.plant.coulomb.is_some() {
        let mut f = Friction::new(each(&s.plant.viscous, n, 0.0), each(&s.plant.coulomb, n, 0.0))?;
        f.smoothing = s.plant.coulomb_smoothing;
        plant = plant.with_friction(f);
    }
    if let (Some(pl), Some(after)) = (&s.plant.payload, &robot.plant_after) {
        plant = plant.with_payload(PayloadChange { time: pl.time, dynamics: after.clone(), true_parameters: robot.theta_true_after.clone() });
    }
    if let Some(d) = &s.plant.disturbance {
        let mut dist = SinusoidDisturbance::new(each(&d.constant, n, 0.0), each(&d.amplitude, n, 0.0), each(&d.frequency, n, 0.0), each(&d.phase, n, 0.0))?;
        dist.start = d.start;
        dist.end = d.end.unwrap_or(f64::INFINITY);
        plant = plant.with_disturbance(Arc::new(dist));
    }
    Ok(plant)
}

/// [`build_loop`] with the plant made by `plant` from the scenario's [`ArmPlant`] (whatever
/// `plant.engine` says): the way an outside engine's plant (MuJoCo, built by the Python package)
/// enters the loop, with everything else (controller stack, sensors, monitors, settings, initial
/// state, true parameters) exactly as for adaptarm's own plant.
///
/// # Errors
///
/// As [`build_loop`] (except the refusal of `plant.engine`), and whatever `plant` returns.
pub fn build_loop_with(s: &Scenario, plant: impl FnOnce(&Scenario, ArmPlant) -> Result<Box<dyn Plant>, SimError>) -> Result<ClosedLoop, SimError> {
    let robot = build_robot(s).map_err(|mistakes| SimError::Invalid { mistakes })?;
    build_loop_of(s, robot, plant)
}

/// [`build_loop`] of `s` with its robot already built: `robot` must be what
/// [`build_robot`]`(s)` gives (a batch's lane groups build it from plant arms made once for the
/// runs that share the robot section, `crate::robot::same_plant`), so the loop is the one
/// `build_loop` makes.
///
/// # Errors
///
/// As [`build_loop`], but for the robot's own mistakes.
pub(crate) fn build_loop_given(s: &Scenario, robot: BuiltRobot) -> Result<ClosedLoop, SimError> {
    if s.plant.engine != PlantEngine::Adaptarm {
        return build_loop(s);
    }
    build_loop_of(s, robot, |_, arm| Ok(Box::new(arm)))
}

fn build_loop_of(s: &Scenario, robot: BuiltRobot, plant: impl FnOnce(&Scenario, ArmPlant) -> Result<Box<dyn Plant>, SimError>) -> Result<ClosedLoop, SimError> {
    let n = robot.plant.dof();
    let arm = arm_plant(s, &robot)?;

    let (parts, gain_inv) = stack_parts(&StackSpec::of(s), &robot.model)?;
    let mut cl = ClosedLoop::from_boxed_parts(plant(s, arm)?, parts);
    cl.name = s.name.clone();
    cl.theta_true = robot.theta_true.clone();

    let sn = &s.sensor;
    let mut pos = SensorChain::none();
    if sn.noise_std.is_some() {
        pos.stages.push(Box::new(GaussianNoise::new(each(&sn.noise_std, n, 0.0), 1)?));
    }
    if sn.quantisation.is_some() {
        pos.stages.push(Box::new(Quantisation::new(each(&sn.quantisation, n, 1.0))?));
    }
    let mut vel = SensorChain::none();
    if sn.velocity_noise_std.is_some() {
        vel.stages.push(Box::new(GaussianNoise::new(each(&sn.velocity_noise_std, n, 0.0), 2)?));
    }
    if sn.delay > 0 {
        pos.stages.push(Box::new(Delay::new(sn.delay, n)));
        vel.stages.push(Box::new(Delay::new(sn.delay, n)));
    }
    cl.position_sensor = pos;
    cl.velocity_sensor = vel;

    let c = &s.controller;
    cl.monitors = MonitorConfig { enabled: s.output.monitors, gain_inverse: gain_inv, strict: c.kind.strict_passivity(c, n), theory: c.kind.theory(), ..MonitorConfig::default() };
    let sm = &s.sampling;
    cl.settings = Settings {
        duration: s.duration,
        mode: match sm.mode {
            ModeKind::Continuous => Mode::Continuous,
            ModeKind::Sampled => Mode::Sampled,
        },
        period: sm.period,
        integrator: match sm.integrator {
            IntegratorKind::Dop853 => Integrator::Dop853 { tol: Tolerances { rtol: sm.rtol.unwrap_or(1e-10), atol: sm.atol.unwrap_or(1e-12) } },
            IntegratorKind::Rk4 => Integrator::Rk4 { substeps: sm.substeps.unwrap_or(1) },
        },
        decimation: s.output.decimation,
        divergence_bound: s.output.divergence_bound,
        seed: s.seed,
        metrics: MetricsOptions { after: s.output.metrics_after, band: s.output.band() },
        stream: if s.output.stream { s.output.file.as_ref().map(std::path::PathBuf::from) } else { None },
        keep_rows: s.output.keep_rows,
        identifiable: robot.identifiable.as_ref().map(Into::into),
    };
    let p = robot.model.num_parameters();
    let resolve = |v: &Option<crate::toml_reader::PerJoint>, len: usize| v.as_ref().and_then(|x| x.resolve(len));
    cl.initial = InitialState { q: resolve(&s.initial.q, n), qd: resolve(&s.initial.qd, n), theta_hat: resolve(&s.initial.theta_hat, p) };
    Ok(cl)
}

/// The parts of the controller stack that a scenario's controller-side sections describe for the
/// controller's `model`: the
/// controller, law, velocity source, trajectory, torque limits and `theta^(0)`, each from its
/// kind's builder in the registry; and the `Gamma^-1` of the law's Lyapunov function where the
/// theory gives one.
///
/// # Errors
///
/// [`SimError::Control`] or [`SimError::BadOption`] for a block that refuses its gains.
pub fn stack_parts(s: &StackSpec, model: &Arc<dyn Dynamics>) -> Result<(StackParts, Option<Vec<f64>>), SimError> {
    let n = model.dof();
    let p = model.num_parameters();
    let c = &s.controller;
    let ctrl = c.kind.build(c, n)?;
    let theta0 = s.theta_hat.as_ref().and_then(|t| t.resolve(p));
    let scale = if s.adaptation.gain_scale_relative() { crate::advice::relative_gain_scale(&model.parameters(), theta0.as_deref()) } else { vec![1.0; p] };
    let (law, gain_inv) = s.adaptation.kind.build(&s.adaptation, n, p, &scale)?;
    let traj = s.trajectory.kind.build(&s.trajectory, n)?;
    let mut limits = TorqueLimits::none();
    if let Some(sat) = &s.actuator.saturation {
        let values = sat.resolve(n, model.effort_limits()).map_err(|reason| SimError::Invalid {
            mistakes: vec![crate::error::Mistake { path: "actuator.saturation".into(), given: reason, allowed: "numbers > 0, or \"urdf\" for a URDF robot with effort limits".into() }],
        })?;
        limits = limits.with_saturation(&values)?;
    }
    if s.actuator.rate_limit.is_some() {
        limits = limits.with_rate_limit(&each(&s.actuator.rate_limit, n, f64::INFINITY))?;
    }
    let mut parts = StackParts::new(model.clone(), ctrl, traj).with_velocity(s.observer.kind.build(&s.observer, n)?).with_limits(limits);
    parts.adaptation = law;
    parts.theta0 = theta0;
    Ok((parts, gain_inv))
}

/// The controller stack a scenario describes, ready to step in any loop: the same object the
/// engine runs in its sampled mode ([`adaptarm_control::ControllerStack::step`]).
///
/// # Errors
///
/// As [`build_loop`].
pub fn build_stack(s: &Scenario) -> Result<ControllerStack, SimError> {
    let robot = build_robot(s).map_err(|mistakes| SimError::Invalid { mistakes })?;
    let (parts, _) = stack_parts(&StackSpec::of(s), &robot.model)?;
    Ok(ControllerStack::new(parts)?)
}

/// Runs a whole scenario in one call: builds the loop and runs it (no file is written). A KCO89
/// run of the lane structure ([`crate::lanes`]) is stepped by the lane code on `f64`: bit for
/// bit the same run in a lane batch, and the engine's run ([`run_in_engine`]) to 1e-12 in every
/// logged array (its `sin`/`cos` are vectorisable ones within 1 ulp of the libm's).
///
/// # Errors
///
/// As [`build_loop`] and [`ClosedLoop::run`] (a run that stops early returns an error carrying
/// the partial run).
pub fn run_scenario(s: &Scenario) -> Result<Run, SimError> {
    // a run of the lane structure runs in the lane code on f64 (bit for bit the run in a lane
    // batch; the engine's run to 1e-12, its sin/cos being vectorisable ones: see crate::lanes)
    if let Some(result) = crate::lanes::run_alone(s, None) {
        return result;
    }
    run_in_engine(s)
}

/// [`run_scenario`] on the engine's ordinary path, never the lane code.
///
/// # Errors
///
/// As [`run_scenario`].
pub fn run_in_engine(s: &Scenario) -> Result<Run, SimError> {
    build_loop(s)?.run()
}

/// [`run_scenario`], reporting the control steps done into `progress` as it runs (another thread
/// may read it; see [`RunProgress`]): the same run bit for bit (a run of the lane structure is
/// stepped by the lane code here too).
///
/// # Errors
///
/// As [`run_scenario`].
pub fn run_scenario_with_progress(s: &Scenario, progress: Arc<RunProgress>) -> Result<Run, SimError> {
    if let Some(result) = crate::lanes::run_alone(s, Some(progress.clone())) {
        return result;
    }
    let mut cl = build_loop(s)?;
    cl.progress = Some(progress);
    cl.run()
}

/// Runs a scenario and, when `output.file` is set, saves the run there (relative paths from the
/// current directory; see [`crate::npz`]). A run that stops early is saved too, then its error
/// returned.
///
/// # Errors
///
/// As [`run_scenario`], and [`SimError::Io`] when the file cannot be written.
pub fn run_scenario_and_save(s: &Scenario) -> Result<Run, SimError> {
    let result = run_scenario(s);
    if s.output.stream {
        // the engine has written the whole log to the file as it went
        return result;
    }
    if let Some(file) = &s.output.file {
        let run = match &result {
            Ok(r) => Some(r),
            Err(e) => e.partial_run(),
        };
        if let Some(run) = run {
            crate::npz::save_run(Path::new(file), run, Some(&s.to_toml_string()))?;
        }
    }
    result
}

/// Runs every scenario over all cores; results in input order, each the same as
/// [`run_scenario`] would give. Runs of one structure share SIMD lanes where they can
/// ([`crate::lanes`]; `RunInfo::lanes` says which did); [`crate::run_batch_with`] also reports it.
pub fn run_batch(scenarios: &[Scenario]) -> Vec<Result<Run, SimError>> {
    let (runs, _) = crate::lanes::run_batch_with(scenarios, &crate::lanes::BatchOptions::default());
    // without a cancel flag no run is skipped
    runs.into_iter().zip(scenarios).map(|(r, s)| r.unwrap_or_else(|| run_scenario(s))).collect()
}

/// Runs `count` jobs `job(0) .. job(count - 1)` over all cores (e.g. build a loop with varied
/// gains, run it, keep its metrics); results in index order.
pub fn run_many<T: Send, F: Fn(usize) -> T + Sync>(count: usize, job: F) -> Vec<T> {
    (0..count).into_par_iter().map(&job).collect()
}

/// Copies of `base` with the field at the dotted `path` set to each of `values` (a gain sweep).
///
/// # Errors
///
/// [`SimError::Invalid`] naming the first value that makes the scenario invalid.
pub fn sweep(base: &Scenario, path: &str, values: &[toml::Value]) -> Result<Vec<Scenario>, SimError> {
    values.iter().map(|v| base.with_value(path, v.clone())).collect()
}

/// The controller stack of validated controller-side sections for `model` (an arm given apart,
/// e.g. a Python `Robot`).
///
/// # Errors
///
/// As [`stack_parts`], and [`SimError::Control`] for parts that do not fit the model.
pub fn build_stack_for(spec: &StackSpec, model: &Arc<dyn Dynamics>) -> Result<ControllerStack, SimError> {
    let (parts, _) = stack_parts(spec, model)?;
    Ok(ControllerStack::new(parts)?)
}
