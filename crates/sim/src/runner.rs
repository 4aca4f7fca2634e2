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

use adaptarm_control::{
    kco89_reference, AdaptationLaw, Composite, ComputedTorque, ControlError, Controller, DirtyDerivative, Elbow, FilterStart, GainMatrix, Gradient, Kco89Controller,
    PassivityBased, PdGravity, PlanarCircle, ProportionalIntegral, Pt01Controller, Pt01Observer, Quintic, Robust, SadeghHorowitz, Sinusoid, SlotineLi, Table,
    Trajectory, ViaPoints,
};
use adaptarm_dynamics::Pt01Arm;
use nalgebra::DMatrix;
use rayon::prelude::*;

use crate::progress::RunProgress;
use crate::actuator::{ActuatorChain, RateLimit, Saturation};
use crate::closed_loop::{ClosedLoop, InitialState, Integrator, Mode, Settings};
use crate::disturbance::SinusoidDisturbance;
use crate::dop853::Tolerances;
use crate::error::SimError;
use crate::log::Run;
use crate::metrics::MetricsOptions;
use crate::passivity::{MonitorConfig, StrictPassivity};
use crate::plant::{Friction, PayloadChange, Plant};
use crate::robot::build_robot;
use crate::scenario::Scenario;
use crate::sensor::{Delay, GaussianNoise, Quantisation, SensorChain};
use crate::toml_reader::{GainSpec, PerJoint};
use crate::velocity::VelocitySource;

fn each(v: &Option<PerJoint>, n: usize, default: f64) -> Vec<f64> {
    v.as_ref().and_then(|x| x.resolve(n)).unwrap_or_else(|| vec![default; n])
}

fn gain_matrix(name: &str, g: &GainSpec, p: usize) -> Result<GainMatrix, SimError> {
    Ok(match g {
        GainSpec::Scalar(x) => GainMatrix::scalar(name, *x, p)?,
        GainSpec::Diagonal(d) => GainMatrix::diagonal(name, d)?,
        GainSpec::Full(m) => GainMatrix::full(name, DMatrix::from_fn(m.len(), m.len(), |i, j| m[i][j]))?,
    })
}

/// `G^-1` row-major, for a gain given as a scalar, a diagonal or a full matrix.
fn gain_inverse(g: &GainSpec, p: usize) -> Option<Vec<f64>> {
    let mut out = vec![0.0; p * p];
    match g {
        GainSpec::Scalar(x) => (0..p).for_each(|i| out[i * p + i] = 1.0 / x),
        GainSpec::Diagonal(d) => d.iter().enumerate().for_each(|(i, x)| out[i * p + i] = 1.0 / x),
        GainSpec::Full(rows) => {
            let inv = DMatrix::from_fn(rows.len(), rows.len(), |i, j| rows[i][j]).try_inverse()?;
            (0..p * p).for_each(|k| out[k] = inv[(k / p, k % p)]);
        }
    }
    Some(out)
}

fn robust(s: &Scenario, p: usize) -> Result<Robust, SimError> {
    let mut r = Robust::new();
    if let Some(spec) = &s.adaptation.robust {
        r = match spec.leakage.as_str() {
            "sigma" => r.with_sigma(spec.sigma.unwrap_or(0.0))?,
            "switching_sigma" => r.with_switching_sigma(spec.sigma0.unwrap_or(0.0), spec.m0.unwrap_or(0.0))?,
            "e_modification" => r.with_e_modification(spec.nu.unwrap_or(0.0))?,
            _ => r,
        };
        if let Some(c) = &spec.center {
            r = r.with_leakage_center(c)?;
        }
        if let (Some(lo), Some(hi)) = (&spec.lower, &spec.upper) {
            r = r.with_projection(&each(&Some(lo.clone()), p, 0.0), &each(&Some(hi.clone()), p, 0.0))?;
        }
        if let Some(d) = spec.dead_zone {
            r = r.with_dead_zone(d)?;
        }
    }
    Ok(r)
}

fn controller(s: &Scenario, n: usize) -> Result<(Arc<dyn Controller>, StrictPassivity), SimError> {
    let c = &s.controller;
    let g = |v: &Option<PerJoint>| each(v, n, 0.0);
    let min = |v: &[f64]| v.iter().copied().fold(f64::INFINITY, f64::min);
    Ok(match c.kind.as_str() {
        "slotine_li" => {
            let kd = g(&c.kd);
            (Arc::new(SlotineLi::new(&g(&c.lambda), &kd)?), StrictPassivity::Damping { k_d_min: min(&kd) })
        }
        "sadegh_horowitz" => {
            let kd = g(&c.kd);
            (Arc::new(SadeghHorowitz::new(&g(&c.kv), &g(&c.kp), &g(&c.ki), &kd)?), StrictPassivity::Damping { k_d_min: min(&kd) })
        }
        "kco89" => {
            let lambda = match &c.lambda {
                Some(PerJoint::One(x)) => *x,
                Some(PerJoint::Each(v)) => v.first().copied().unwrap_or(0.0),
                None => 0.0,
            };
            let start = if c.filter_start.as_deref() == Some("zero_state") { FilterStart::ZeroState } else { FilterStart::ZeroOutput };
            (Arc::new(Kco89Controller::new(&g(&c.kv), &g(&c.kp), lambda)?.with_filter_start(start)), StrictPassivity::FilterPole { lambda })
        }
        "computed_torque" => (Arc::new(ComputedTorque::new(&g(&c.kv), &g(&c.kp))?), StrictPassivity::Unknown),
        "pd_gravity" => (Arc::new(PdGravity::new(&g(&c.kp), &g(&c.kd))?), StrictPassivity::Unknown),
        "pt01" => {
            let ctrl = Pt01Controller::new(&g(&c.kv), &g(&c.kp), c.a.unwrap_or(0.0))?;
            let ctrl = if c.bounded_error == Some(false) { ctrl.with_unbounded_error() } else { ctrl };
            (Arc::new(ctrl), StrictPassivity::Unknown)
        }
        _ => (Arc::new(PassivityBased::new(&g(&c.lambda), &g(&c.kd))?), StrictPassivity::Unknown),
    })
}

/// The law and the `Gamma^-1` of its Lyapunov function (where the theory gives one).
/// A law (or none) and the `Gamma^-1` of its Lyapunov function.
type LawAndGain = (Option<Box<dyn AdaptationLaw>>, Option<Vec<f64>>);

fn adaptation(s: &Scenario, n: usize, p: usize) -> Result<LawAndGain, SimError> {
    let a = &s.adaptation;
    let r = robust(s, p)?;
    // the passivity constant beta1 holds with projection but not with leakage or a dead zone
    let keeps_passivity = a.robust.as_ref().is_none_or(|x| x.leakage == "none" && x.dead_zone.is_none());
    Ok(match a.kind.as_str() {
        "gradient" => {
            let gamma = a.gamma.clone().unwrap_or(GainSpec::Scalar(1.0));
            let law = Gradient::new(gain_matrix("gamma", &gamma, p)?).with_robust(r)?;
            (Some(Box::new(law)), keeps_passivity.then(|| gain_inverse(&gamma, p)).flatten())
        }
        "pi" => {
            let k_i = a.k_i.clone().unwrap_or(GainSpec::Scalar(1.0));
            let k = a.k.clone().unwrap_or(GainSpec::Scalar(1.0));
            let law = ProportionalIntegral::new(gain_matrix("k_i", &k_i, p)?, gain_matrix("k", &k, p)?)?.with_robust(r)?;
            (Some(Box::new(law)), None)
        }
        "composite" => {
            let p0 = a.p0.clone().unwrap_or(GainSpec::Scalar(1.0));
            let mut law = Composite::new(n, gain_matrix("p0", &p0, p)?, a.omega.unwrap_or(1.0))?;
            if let Some(f) = a.forgetting {
                law = law.with_forgetting(f)?;
            }
            if a.p_min.is_some() || a.p_max.is_some() {
                law = law.with_p_bounds(a.p_min.unwrap_or(0.0), a.p_max.unwrap_or(f64::INFINITY))?;
            }
            (Some(Box::new(law.with_robust(r)?)), None)
        }
        _ => (None, None),
    })
}

fn rows(m: &[Vec<f64>]) -> DMatrix<f64> {
    let cols = m.first().map_or(0, |r| r.len());
    DMatrix::from_fn(m.len(), cols, |i, j| m[i][j])
}

/// The end-point circle of a `kind = "circle"` trajectory (link lengths default to the pt01
/// arm's).
///
/// # Errors
///
/// [`ControlError::BadOption`] for a circle the arm cannot run (see [`PlanarCircle::new`]).
pub fn circle_trajectory(s: &Scenario) -> Result<PlanarCircle, ControlError> {
    let t = &s.trajectory;
    let two = |v: &Option<Vec<f64>>, default: [f64; 2]| v.as_deref().and_then(|x| <[f64; 2]>::try_from(x).ok()).unwrap_or(default);
    let links = two(&t.link_lengths, Pt01Arm::paper().link_lengths);
    let elbow = if t.elbow.as_deref() == Some("up") { Elbow::Up } else { Elbow::Down };
    PlanarCircle::new(
        links,
        two(&t.center, [0.0, 0.0]),
        t.radius.unwrap_or(0.0),
        t.start_angle.unwrap_or(0.0),
        t.ramp.unwrap_or(2.0),
        t.cruise_cycles.unwrap_or(12.0),
        t.cycle_period.unwrap_or(1.0),
        elbow,
    )
}

fn trajectory(s: &Scenario, n: usize) -> Result<Arc<dyn Trajectory>, SimError> {
    let t = &s.trajectory;
    let z = vec![0.0; n];
    Ok(match t.kind.as_str() {
        "kco89" => Arc::new(kco89_reference()),
        "circle" => Arc::new(circle_trajectory(s)?),
        "quintic" => Arc::new(Quintic::new(t.start.as_deref().unwrap_or(&z), t.goal.as_deref().unwrap_or(&z), t.t0.unwrap_or(0.0), t.t1.unwrap_or(1.0))?),
        "via_points" => Arc::new(ViaPoints::new(t.times.as_deref().unwrap_or(&[]), &rows(t.points.as_deref().unwrap_or(&[])))?),
        "sinusoid" => Arc::new(Sinusoid::new(&each(&t.offset, n, 0.0), &each(&t.amplitude, n, 0.0), &each(&t.frequency, n, 0.0), &each(&t.phase, n, 0.0))?),
        _ => {
            let qd = t.qd.as_deref().map(rows);
            let qdd = t.qdd.as_deref().map(rows);
            Arc::new(Table::new(t.t.as_deref().unwrap_or(&[]), &rows(t.q.as_deref().unwrap_or(&[])), qd.as_ref(), qdd.as_ref())?)
        }
    })
}

/// The closed loop a scenario describes, ready to run.
///
/// # Errors
///
/// [`SimError::Invalid`] for mistakes that need the robot to be found (the scenario was
/// validated when read); [`SimError::Control`] or [`SimError::BadOption`] for a block that
/// refuses its gains.
pub fn build_loop(s: &Scenario) -> Result<ClosedLoop, SimError> {
    let robot = build_robot(s).map_err(|mistakes| SimError::Invalid { mistakes })?;
    let n = robot.plant.dof();
    let p = robot.model.num_parameters();

    let mut plant = Plant::new(robot.plant.clone());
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

    let (ctrl, strict) = controller(s, n)?;
    let (law, gain_inv) = adaptation(s, n, p)?;
    let traj = trajectory(s, n)?;
    let mut cl = ClosedLoop::new(plant, robot.model.clone(), ctrl, traj);
    cl.name = s.name.clone();
    cl.adaptation = law;
    cl.theta_true = robot.theta_true.clone();
    cl.velocity = match s.observer.kind.as_str() {
        "finite_difference" => VelocitySource::FiniteDifference,
        "dirty_derivative" => VelocitySource::Observer(Box::new(DirtyDerivative::new(&each(&s.observer.bandwidth, n, 1.0))?)),
        "pt01" => {
            let obs = Pt01Observer::new(&each(&s.observer.l1, n, 1.0), &each(&s.observer.l2, n, 1.0))?;
            let obs = match &s.observer.initial_velocity {
                Some(x2) => obs.with_initial_velocity(&each(&Some(x2.clone()), n, 0.0))?,
                None => obs,
            };
            VelocitySource::Observer(Box::new(obs))
        }
        _ => VelocitySource::Measured,
    };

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

    let mut act = ActuatorChain::none();
    if s.actuator.saturation.is_some() {
        act.stages.push(Box::new(Saturation::new(each(&s.actuator.saturation, n, f64::INFINITY))?));
    }
    if s.actuator.rate_limit.is_some() {
        act.stages.push(Box::new(RateLimit::new(each(&s.actuator.rate_limit, n, f64::INFINITY))?));
    }
    cl.actuator = act;

    cl.monitors = MonitorConfig { enabled: s.output.monitors, gain_inverse: gain_inv, strict, ..MonitorConfig::default() };
    let sm = &s.sampling;
    cl.settings = Settings {
        duration: s.duration,
        mode: if sm.mode == "sampled" { Mode::Sampled } else { Mode::Continuous },
        period: sm.period,
        integrator: if sm.integrator == "dop853" {
            Integrator::Dop853 { tol: Tolerances { rtol: sm.rtol.unwrap_or(1e-10), atol: sm.atol.unwrap_or(1e-12) } }
        } else {
            Integrator::Rk4 { substeps: sm.substeps.unwrap_or(1) }
        },
        decimation: s.output.decimation,
        divergence_bound: s.output.divergence_bound,
        seed: s.seed,
        metrics: MetricsOptions { after: s.output.metrics_after, band: s.output.settling_band },
    };
    cl.initial = InitialState { q: s.initial.q.clone(), qd: s.initial.qd.clone(), theta_hat: s.initial.theta_hat.clone() };
    Ok(cl)
}

/// Runs a whole scenario in one call: builds the loop and runs it (no file is written).
///
/// # Errors
///
/// As [`build_loop`] and [`ClosedLoop::run`] (a run that stops early returns an error carrying
/// the partial run).
pub fn run_scenario(s: &Scenario) -> Result<Run, SimError> {
    build_loop(s)?.run()
}

/// [`run_scenario`], reporting the control steps done into `progress` as it runs (another thread
/// may read it; see [`RunProgress`]).
///
/// # Errors
///
/// As [`run_scenario`].
pub fn run_scenario_with_progress(s: &Scenario, progress: Arc<RunProgress>) -> Result<Run, SimError> {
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
/// [`run_scenario`] would give.
pub fn run_batch(scenarios: &[Scenario]) -> Vec<Result<Run, SimError>> {
    scenarios.par_iter().map(run_scenario).collect()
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
