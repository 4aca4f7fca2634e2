//! Scenario files: one TOML file describes a whole simulation (robot, plant effects, the
//! controller's model, controller, adaptation law, observer, sensors, actuators, trajectory,
//! sampling, duration, initial state and outputs), validated with one clear message per mistake.
//!
//! # Format
//!
//! ```toml
//! name = "kco89"                  # optional
//! description = "..."             # optional
//! duration = 2.0                  # s, required
//! seed = 0                        # randomness of sensor noise
//!
//! [robot]                         # required
//! kind = "kco89"                  # "kco89" | "pt01" | "urdf"
//! # parameters = [...]            # closed-form arms: the true parameters (default: the paper's)
//! # urdf = "arm.urdf"             # kind = "urdf": path, relative to the scenario file
//! # fixed_joints = ["finger1"]    # urdf: joints locked (at fixed_positions, default 0)
//! # fixed_positions = [0.0]
//! # gravity = [0, 0, -9.81]       # urdf: override the gravity vector
//! # inertia_check = "physical"    # urdf: "physical" (triangle inequality too) | "semidefinite"
//!
//! [plant]                         # effects on the simulated arm only
//! # engine = "adaptarm"           # | "mujoco": MuJoCo integrates the arm (sampled mode; run from
//! #                               #   Python; see adaptarm.mujoco_plant)
//! # mujoco_integrator = "rk4"     # mujoco: | "euler" (MuJoCo's default) | "implicitfast" | "implicit"
//! # viscous = 0.1                 # unmodelled friction per joint (one number or a list)
//! # coulomb = 0.05
//! # coulomb_smoothing = 0.0       # velocity scale of tanh(q'/eps); 0: exact sign
//! # [plant.payload]               # true parameters change at `time`
//! # time = 1.0
//! # mass = 0.5                    # urdf: a point mass (plus optional inertia) on the last body
//! # com = [0, 0, 0.1]             #       in its frame; inertia = [Ixx, Ixy, Iyy, Ixz, Iyz, Izz]
//! # parameters = [...]            # closed-form arms: the true parameters after the change
//! # [plant.disturbance]           # d_i(t) = constant_i + amplitude_i sin(2 pi frequency_i t + phase_i)
//! # constant = 0.0
//! # amplitude = 0.5
//! # frequency = 1.0
//! # phase = 0.0
//! # start = 0.0                   # s; end = ... optional
//!
//! [model]                         # the controller's model of the arm
//! # parameterisation = "standard" # | "base" (a numerical minimal set; true values projected)
//! # parameter_scale = 1.3         # multiply the true parameters (e.g. 30 % off); default 1
//! # parameters = [...]            # or give them (standard parameterisation of the robot)
//!
//! [controller]                    # required
//! kind = "kco89"                  # "slotine_li" (lambda, kd) | "sadegh_horowitz" (kv, kp, ki, kd)
//! kv = [40, 60]                   # | "kco89" (kv, kp, lambda, filter_start) | "computed_torque" (kv, kp)
//! kp = [400, 900]                 # | "pd_gravity" (kp, kd) | "passivity_based" (lambda, kd)
//! lambda = 30                     # | "pt01" (kv, kp, a, bounded_error): desired compensation, Y_d theta^
//! # filter_start = "zero_output"  # kco89: | "zero_state"
//! # a = 20                        # pt01: weight of the bounded error e_A in e_T^ = (qd_hat - q'_d) + a e_A
//! # bounded_error = true          # pt01: false replaces e_A by e (an ablation, not PT01's law)
//!
//! [adaptation]
//! kind = "gradient"               # "none" | "gradient" (gamma) | "pi" (k_i, k) | "composite" (p0, omega,
//! gamma = 0.2                     #   forgetting, p_min, p_max); gains: number, list or matrix
//! # gain_scale = "absolute"       # | "relative": each parameter's gain entry times its size squared
//! # [adaptation.robust]
//! # leakage = "sigma"             # "none" | "sigma" (sigma) | "switching_sigma" (sigma0, m0) | "e_modification" (nu)
//! # center = [...]                # the leakage pulls towards it (default 0)
//! # lower = [...]                 # projection onto lower <= theta^ <= upper
//! # upper = [...]
//! # dead_zone = 0.01              # no adaptation while |v| < dead_zone
//!
//! [observer]                      # where the controller's velocity comes from
//! kind = "none"                   # "none" (measured) | "finite_difference" (sampled) | "dirty_derivative"
//!                                 # (bandwidth) | "pt01" (l1, l2, initial_velocity)
//! # initial_velocity = [0, 0]     # pt01: x2^(0), the initial velocity estimate (default 0)
//! [sensor]                        # sampled mode only
//! # quantisation = 9.5874e-5      # encoder resolution per joint
//! # noise_std = 1e-4              # seeded Gaussian position noise
//! # velocity_noise_std = 0.0
//! # delay = 0                     # in samples
//!
//! [actuator]
//! # saturation = 10.0             # |tau_i| <= saturation_i; "urdf": the URDF's <limit effort=...>
//! # rate_limit = 1000.0           # sampled mode: |tau_i[k] - tau_i[k-1]| <= rate_limit_i T
//!
//! [trajectory]                    # required
//! kind = "kco89"                  # "kco89" | "quintic" (start, goal, t0, t1) | "via_points" (times,
//!                                 # points) | "sinusoid" (offset, amplitude, frequency, phase) |
//!                                 # "table" (t, q, qd, qdd) | "circle" (below)
//! # kind = "circle"               # the end point of a planar 2-link arm (relative angles) runs a circle:
//! # center = [0.6, 0.2]           # m (required)
//! # radius = 0.15                 # m (required)
//! # link_lengths = [0.5, 0.5]     # m; default the pt01 arm's (required for other robots)
//! # start_angle = 0.0             # rad about the centre
//! # ramp = 2.0                    # s to speed up (and to slow down); each ramp covers ramp / (2 cycle_period) cycles
//! # cruise_cycles = 12            # cycles at constant speed between the ramps
//! # cycle_period = 1.0            # s per cruise cycle
//! # elbow = "down"                # "down" (q2 > 0) | "up" (q2 < 0)
//! [sampling]
//! mode = "continuous"             # | "sampled"
//! period = 0.001                  # s: integration step (continuous) or control period T (sampled)
//! substeps = 1                    # RK4 steps per period
//! integrator = "rk4"              # | "dop853" (rtol, atol)
//!
//! [initial]
//! # q = [0, 1.745]                # default: q_d(0)
//! # qd = [0, 0]                   # default: q'_d(0)
//! theta_hat = [0, 0, 0, 0]        # default: the controller model's parameters
//!
//! [output]
//! decimation = 1                  # log every k-th period
//! # file = "out/kco89.npz"        # where run_scenario_and_save writes the run
//! monitors = true                 # passivity and Lyapunov monitors
//! metrics_after = 0.5             # s: the "after" metrics start here (default min(0.5, duration / 4))
//! # settling_band = 1e-3          # rad: the settling-time band; default settling_fraction = 0.02
//!                                 # of the motion's size (its largest joint range or initial error)
//! divergence_bound = 1e6          # stop when |q| or |q'| exceeds it
//! # stream = false                # true: write the log to `file` in chunks as the run goes
//! # keep_rows = 100000            # with stream: the most rows the returned run keeps in memory
//! ```
//!
//! Every per-joint (or per-parameter) field takes one number for all of them or a list; every
//! default of the chosen kinds is filled in and written back by `to_toml_string`.
//!
//! # Validation
//!
//! Parsing collects every mistake before failing: a value of the wrong type or out of range, a
//! choice not on the list, a missing required field, an unknown field, a field the chosen kind
//! does not use, a list whose length does not match the robot's joints or the model's parameters,
//! a combination the mode does not allow. Each [`Mistake`] names the dotted path of the field,
//! what was given and what is allowed; [`SimError::Invalid`] holds them all.

use std::path::{Path, PathBuf};

use serde::Serialize;

use crate::error::{Mistake, SimError};
use crate::registry::{drop_stale_defaults, with_defaults, ControllerKind, IntegratorKind, Kind, LawKind, LeakageKind, ModeKind, MujocoIntegrator, Parameterisation, PlantEngine, RobotKind, TrajectoryKind, VelocityKind};
use crate::robot::build_robot;
use crate::toml_reader::{join, Check, GainSpec, PerJoint, Rule, Section};

/// The robot: a closed-form arm of the papers or a URDF file.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RobotSpec {
    /// Which robot.
    pub kind: RobotKind,
    /// The URDF path (kind `"urdf"`), relative to the scenario file.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub urdf: Option<String>,
    /// Joints locked (URDF).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub fixed_joints: Vec<String>,
    /// Their positions (default 0; one number for all of them, or one per fixed joint).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fixed_positions: Option<PerJoint>,
    /// True parameters of a closed-form arm.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub parameters: Option<Vec<f64>>,
    /// Gravity override (URDF).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gravity: Option<Vec<f64>>,
    /// How the URDF's link inertias are checked: `"physical"` (default) or `"semidefinite"`
    /// (see [`adaptarm_dynamics::InertiaCheck`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub inertia_check: Option<String>,
}

/// A payload change.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PayloadSpec {
    /// When (s).
    pub time: f64,
    /// Mass added to the last body (URDF).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mass: Option<f64>,
    /// Its centre of mass in the last body's frame.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub com: Option<Vec<f64>>,
    /// Its inertia about its centre of mass, `[Ixx, Ixy, Iyy, Ixz, Iyz, Izz]`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub inertia: Option<Vec<f64>>,
    /// The true parameters after the change (closed-form arms).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub parameters: Option<Vec<f64>>,
}

/// A bounded torque disturbance.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct DisturbanceSpec {
    /// Constants.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub constant: Option<PerJoint>,
    /// Amplitudes.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub amplitude: Option<PerJoint>,
    /// Frequencies (Hz).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub frequency: Option<PerJoint>,
    /// Phases (rad).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub phase: Option<PerJoint>,
    /// Start time (s).
    pub start: f64,
    /// End time (s).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub end: Option<f64>,
}

/// Effects on the simulated arm only, and what integrates it.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct PlantSpec {
    /// What integrates the plant (default adaptarm's own).
    pub engine: PlantEngine,
    /// MuJoCo's integrator (`engine = "mujoco"` only; default RK4 there).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mujoco_integrator: Option<MujocoIntegrator>,
    /// Viscous friction.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub viscous: Option<PerJoint>,
    /// Coulomb friction.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub coulomb: Option<PerJoint>,
    /// Smoothing velocity of the Coulomb sign.
    pub coulomb_smoothing: f64,
    /// Payload change.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub payload: Option<PayloadSpec>,
    /// Disturbance.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub disturbance: Option<DisturbanceSpec>,
}

/// The controller's model of the arm.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ModelSpec {
    /// Standard or base parameters.
    pub parameterisation: Parameterisation,
    /// Factor on the true parameters.
    pub parameter_scale: f64,
    /// Explicit standard parameters.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub parameters: Option<Vec<f64>>,
}

impl Default for ModelSpec {
    fn default() -> Self {
        ModelSpec { parameterisation: Parameterisation::Standard, parameter_scale: 1.0, parameters: None }
    }
}

/// The controller and its gains.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ControllerSpec {
    /// Its kind.
    pub kind: ControllerKind,
    /// `Lambda` (slotine_li, passivity_based) or the filter pole (kco89).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lambda: Option<PerJoint>,
    /// `K_D`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub kd: Option<PerJoint>,
    /// `K_v`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub kv: Option<PerJoint>,
    /// `K_p`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub kp: Option<PerJoint>,
    /// `K_i`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ki: Option<PerJoint>,
    /// KCO89 filter start.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub filter_start: Option<String>,
    /// PT01's bounded-error weight `a`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub a: Option<f64>,
    /// PT01: `false` uses `e` in place of `e_A` (default `true`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub bounded_error: Option<bool>,
}

/// Robust modifications of the adaptation law.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RobustSpec {
    /// The leakage.
    pub leakage: LeakageKind,
    /// Fixed sigma.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sigma: Option<f64>,
    /// Switching sigma's `sigma0`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sigma0: Option<f64>,
    /// Switching sigma's `M0`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub m0: Option<f64>,
    /// e-modification's `nu`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub nu: Option<f64>,
    /// The leakage centre (one number for every parameter, or one per parameter).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub center: Option<PerJoint>,
    /// Projection lower bounds.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lower: Option<PerJoint>,
    /// Projection upper bounds.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub upper: Option<PerJoint>,
    /// Dead-zone width on `|v|`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub dead_zone: Option<f64>,
}

/// The adaptation law and its gains.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct AdaptationSpec {
    /// The law.
    pub kind: LawKind,
    /// Gradient `Gamma`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gamma: Option<GainSpec>,
    /// PI integral gain.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub k_i: Option<GainSpec>,
    /// PI proportional gain.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub k: Option<GainSpec>,
    /// Composite `P(0)`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub p0: Option<GainSpec>,
    /// Composite filter bandwidth.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub omega: Option<f64>,
    /// Composite forgetting factor.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub forgetting: Option<f64>,
    /// Composite lower bound on `P`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub p_min: Option<f64>,
    /// Composite upper bound on `P`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub p_max: Option<f64>,
    /// `"absolute"` (the gains as given) or `"relative"` (each parameter's entry scaled by its
    /// size squared, so one number suits parameters of every size).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gain_scale: Option<String>,
    /// Robust modifications.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub robust: Option<RobustSpec>,
}

impl AdaptationSpec {
    /// Whether the gains are relative to each parameter's size.
    pub fn gain_scale_relative(&self) -> bool {
        self.gain_scale.as_deref() == Some("relative")
    }
}

impl Default for AdaptationSpec {
    fn default() -> Self {
        AdaptationSpec { kind: LawKind::None, gain_scale: None, gamma: None, k_i: None, k: None, p0: None, omega: None, forgetting: None, p_min: None, p_max: None, robust: None }
    }
}

/// The velocity source.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ObserverSpec {
    /// The velocity source.
    pub kind: VelocityKind,
    /// Dirty-derivative bandwidth (rad/s).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub bandwidth: Option<PerJoint>,
    /// PT01 gain `L1`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub l1: Option<PerJoint>,
    /// PT01 gain `L2`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub l2: Option<PerJoint>,
    /// PT01 initial velocity estimate `x2^(0)` (default 0).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub initial_velocity: Option<PerJoint>,
}

impl Default for ObserverSpec {
    fn default() -> Self {
        ObserverSpec { kind: VelocityKind::Measured, bandwidth: None, l1: None, l2: None, initial_velocity: None }
    }
}

/// Sensor models.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct SensorSpec {
    /// Encoder resolution.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub quantisation: Option<PerJoint>,
    /// Position noise deviation.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub noise_std: Option<PerJoint>,
    /// Velocity noise deviation.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub velocity_noise_std: Option<PerJoint>,
    /// Delay in samples.
    pub delay: usize,
}

/// Actuator models.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct ActuatorSpec {
    /// Torque limits: numbers, or the URDF's effort limits.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub saturation: Option<LimitSpec>,
    /// Rate limits.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rate_limit: Option<PerJoint>,
}

/// A per-joint limit given as numbers or taken from the robot's description.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(untagged)]
pub enum LimitSpec {
    /// One number for every joint, or one per joint.
    Values(PerJoint),
    /// `"urdf"`: the URDF's `<limit effort=...>` of each joint.
    #[serde(serialize_with = "serialize_urdf")]
    Urdf,
}

fn serialize_urdf<S: serde::Serializer>(s: S) -> Result<S::Ok, S::Error> {
    s.serialize_str("urdf")
}

impl LimitSpec {
    /// The limits for an arm of `n` joints whose description gives `from_urdf` (`None` for an
    /// arm with no description of its actuators).
    ///
    /// # Errors
    ///
    /// What is wrong, in words: a list of another length, `"urdf"` for an arm without a URDF,
    /// or a URDF that gives no effort limit at all.
    pub fn resolve(&self, n: usize, from_urdf: Option<Vec<f64>>) -> Result<Vec<f64>, String> {
        match self {
            LimitSpec::Values(v) => v.resolve(n).ok_or_else(|| format!("{} for {n} joints", v.given_len())),
            LimitSpec::Urdf => match from_urdf {
                None => Err("\"urdf\" for an arm with no URDF (the closed-form arms have no effort limits)".into()),
                Some(l) if l.iter().all(|x| x.is_infinite()) => Err("\"urdf\" for a URDF that gives no <limit effort=...> on any moving joint".into()),
                Some(l) => Ok(l),
            },
        }
    }
}

/// The desired motion.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TrajectorySpec {
    /// The trajectory.
    pub kind: TrajectoryKind,
    /// Quintic start (one number for every joint, or one per joint).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub start: Option<PerJoint>,
    /// Quintic goal (one number for every joint, or one per joint).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub goal: Option<PerJoint>,
    /// Quintic start time.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub t0: Option<f64>,
    /// Quintic end time.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub t1: Option<f64>,
    /// Via-point times.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub times: Option<Vec<f64>>,
    /// Via points, one row per time.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub points: Option<Vec<Vec<f64>>>,
    /// Sinusoid offset.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub offset: Option<PerJoint>,
    /// Sinusoid amplitude.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub amplitude: Option<PerJoint>,
    /// Sinusoid frequency (Hz).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub frequency: Option<PerJoint>,
    /// Sinusoid phase (rad).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub phase: Option<PerJoint>,
    /// Table times.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub t: Option<Vec<f64>>,
    /// Table positions, one row per time.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub q: Option<Vec<Vec<f64>>>,
    /// Table velocities.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub qd: Option<Vec<Vec<f64>>>,
    /// Table accelerations.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub qdd: Option<Vec<Vec<f64>>>,
    /// Circle centre (m).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub center: Option<Vec<f64>>,
    /// Circle radius (m).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub radius: Option<f64>,
    /// Circle: the arm's link lengths (m).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub link_lengths: Option<Vec<f64>>,
    /// Circle: polar angle of the start about the centre (rad).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub start_angle: Option<f64>,
    /// Circle: speed-up and slow-down time (s).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ramp: Option<f64>,
    /// Circle: cycles at constant speed.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cruise_cycles: Option<f64>,
    /// Circle: period of a cruise cycle (s).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cycle_period: Option<f64>,
    /// Circle: `"down"` (q2 > 0) or `"up"`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub elbow: Option<String>,
}

/// Sampling and integration.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SamplingSpec {
    /// Continuous or sampled.
    pub mode: ModeKind,
    /// Period (s).
    pub period: f64,
    /// RK4 steps per period (default 1).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub substeps: Option<usize>,
    /// The integrator.
    pub integrator: IntegratorKind,
    /// DOP853 relative tolerance (default `1e-10`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rtol: Option<f64>,
    /// DOP853 absolute tolerance (default `1e-12`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub atol: Option<f64>,
}

impl Default for SamplingSpec {
    fn default() -> Self {
        SamplingSpec { mode: ModeKind::Continuous, period: 1e-3, substeps: None, integrator: IntegratorKind::Rk4, rtol: None, atol: None }
    }
}

/// The initial state.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct InitialSpec {
    /// `q(0)` (default `q_d(0)`; one number for every joint, or one per joint).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub q: Option<PerJoint>,
    /// `q'(0)` (default `q'_d(0)`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub qd: Option<PerJoint>,
    /// `theta^(0)` (default the model's parameters; one number for every parameter, or one per
    /// parameter).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub theta_hat: Option<PerJoint>,
}

/// Outputs.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct OutputSpec {
    /// Log every k-th period.
    pub decimation: usize,
    /// Where to save the run.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub file: Option<String>,
    /// Monitors on.
    pub monitors: bool,
    /// Start of the "after" metrics (s); default `min(0.5, duration / 4)`.
    pub metrics_after: f64,
    /// Settling band in the joints' units (rad or m); when absent the band is
    /// `settling_fraction` of the motion's size.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub settling_band: Option<f64>,
    /// The settling band as a fraction of the motion's size (default 0.02); not with
    /// `settling_band`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub settling_fraction: Option<f64>,
    /// Divergence bound.
    pub divergence_bound: f64,
    /// Write the log to `file` in chunks while the run goes, so memory stays bounded (the run
    /// returned keeps at most `keep_rows` of its rows).
    pub stream: bool,
    /// With `stream`: the most rows the returned run keeps.
    pub keep_rows: usize,
}

impl OutputSpec {
    /// The settling band the metrics use.
    pub fn band(&self) -> crate::metrics::SettlingBand {
        match self.settling_band {
            Some(b) => crate::metrics::SettlingBand::Absolute(b),
            None => crate::metrics::SettlingBand::Relative(self.settling_fraction.unwrap_or(DEFAULT_SETTLING_FRACTION)),
        }
    }
}

/// The default settling band: 2 % of the motion's size.
pub const DEFAULT_SETTLING_FRACTION: f64 = 0.02;

impl Default for OutputSpec {
    fn default() -> Self {
        OutputSpec {
            decimation: 1,
            file: None,
            monitors: true,
            metrics_after: 0.5,
            settling_band: None,
            settling_fraction: Some(DEFAULT_SETTLING_FRACTION),
            divergence_bound: 1e6,
            stream: false,
            keep_rows: 100_000,
        }
    }
}

/// A whole simulation, as read from a scenario file (see the module documentation).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Scenario {
    /// A name for the run.
    pub name: String,
    /// Free text.
    pub description: String,
    /// Final time (s).
    pub duration: f64,
    /// Seed of the run's randomness.
    pub seed: u64,
    /// The robot.
    pub robot: RobotSpec,
    /// Plant effects.
    pub plant: PlantSpec,
    /// The controller's model.
    pub model: ModelSpec,
    /// The controller.
    pub controller: ControllerSpec,
    /// The adaptation law.
    pub adaptation: AdaptationSpec,
    /// The velocity source.
    pub observer: ObserverSpec,
    /// Sensors.
    pub sensor: SensorSpec,
    /// Actuators.
    pub actuator: ActuatorSpec,
    /// The desired motion.
    pub trajectory: TrajectorySpec,
    /// Sampling and integration.
    pub sampling: SamplingSpec,
    /// The initial state.
    pub initial: InitialSpec,
    /// Outputs.
    pub output: OutputSpec,
    /// The directory relative paths are resolved against (the scenario file's).
    #[serde(skip)]
    pub base_dir: PathBuf,
}

/// The sections of a scenario that make a controller stack, for an arm given apart (a `Robot`
/// in Python, a model in Rust): `[controller]`, `[adaptation]`, `[observer]`, `[actuator]`,
/// `[trajectory]` and `theta_hat` (`initial.theta_hat` in a scenario file).
#[derive(Clone, Debug, PartialEq)]
pub struct StackSpec {
    /// The controller.
    pub controller: ControllerSpec,
    /// The adaptation law (default none).
    pub adaptation: AdaptationSpec,
    /// The velocity source (default measured).
    pub observer: ObserverSpec,
    /// The torque limits (default none).
    pub actuator: ActuatorSpec,
    /// The desired motion.
    pub trajectory: TrajectorySpec,
    /// `theta^(0)` (default the model's parameters).
    pub theta_hat: Option<PerJoint>,
}

impl StackSpec {
    /// The controller-side sections of scenario `s`.
    pub fn of(s: &Scenario) -> StackSpec {
        StackSpec {
            controller: s.controller.clone(),
            adaptation: s.adaptation.clone(),
            observer: s.observer.clone(),
            actuator: s.actuator.clone(),
            trajectory: s.trajectory.clone(),
            theta_hat: s.initial.theta_hat.clone(),
        }
    }

    /// Reads and validates the sections from a table `{controller = {...}, adaptation = {...},
    /// observer = {...}, actuator = {...}, trajectory = {...}, theta_hat = [...]}` for an arm of
    /// `n` joints whose model has `p` parameters, collecting every mistake as a scenario file's
    /// validation does.
    ///
    /// # Errors
    ///
    /// [`SimError::Invalid`] with every mistake found.
    pub fn from_table(table: &toml::Table, n: usize, p: usize) -> Result<StackSpec, SimError> {
        let mut c = Check::default();
        let top = Section::new("", table);
        top.unknown(&mut c, &["controller", "adaptation", "observer", "actuator", "trajectory", "theta_hat"]);
        let controller = section(&mut c, &top, "controller", true).and_then(|t| parse_controller(&mut c, Section::new("controller", t)));
        let adaptation = match section(&mut c, &top, "adaptation", false) {
            Some(t) => parse_adaptation(&mut c, Section::new("adaptation", t)),
            None => Some(AdaptationSpec::default()),
        };
        let observer = match section(&mut c, &top, "observer", false) {
            Some(t) => parse_observer(&mut c, Section::new("observer", t)),
            None => ObserverSpec::default(),
        };
        let actuator = match section(&mut c, &top, "actuator", false) {
            Some(t) => parse_actuator(&mut c, Section::new("actuator", t)),
            None => ActuatorSpec::default(),
        };
        let trajectory = section(&mut c, &top, "trajectory", true).and_then(|t| parse_trajectory(&mut c, Section::new("trajectory", t)));
        let theta_hat = top.per_joint(&mut c, "theta_hat", Rule::Finite);
        if let (Some(ctrl), Some(law)) = (&controller, &adaptation) {
            adaptive_check(&mut c, ctrl, law);
        }
        check_stack_dimensions(&mut c, controller.as_ref(), adaptation.as_ref(), &observer, &actuator, trajectory.as_ref(), &theta_hat, n, p);
        let spec = match (controller, adaptation, trajectory) {
            (Some(controller), Some(adaptation), Some(trajectory)) => Some(StackSpec { controller, adaptation, observer, actuator, trajectory, theta_hat }),
            _ => None,
        };
        if let Some(spec) = &spec {
            if spec.trajectory.kind == TrajectoryKind::Circle {
                if n != 2 {
                    c.push("trajectory.kind", "\"circle\"", format!("a planar 2-joint arm with relative angles (this arm has {n} joints)"));
                } else if let Err(e) = crate::registry::circle_trajectory(&spec.trajectory) {
                    c.push("trajectory.radius", spec.trajectory.radius.map_or("nothing".into(), |r| r.to_string()), e.to_string());
                }
            }
        }
        match spec {
            Some(spec) if c.mistakes.is_empty() => Ok(spec),
            _ => Err(SimError::Invalid { mistakes: c.mistakes }),
        }
    }
}

/// A fixed-parameter controller takes no adaptation law.
fn adaptive_check(c: &mut Check, ctrl: &ControllerSpec, law: &AdaptationSpec) {
    if !ctrl.kind.is_adaptive() && law.kind != LawKind::None {
        let adaptive: Vec<&str> = ControllerKind::ALL.iter().filter(|k| k.is_adaptive()).map(|k| k.name()).collect();
        c.push("adaptation.kind", format!("\"{}\"", law.kind), format!("\"none\" with the non-adaptive controller \"{}\" (adaptive ones: {})", ctrl.kind, adaptive.join(", ")));
    }
}

/// Whether a controller kind is adaptive ([`ControllerKind::is_adaptive`] of the registry).
pub fn controller_is_adaptive(kind: &str) -> bool {
    ControllerKind::from_name(kind).is_some_and(ControllerKind::is_adaptive)
}

impl Scenario {
    /// Reads and validates a scenario from TOML text; relative paths are resolved against
    /// `base_dir`.
    ///
    /// # Errors
    ///
    /// [`SimError::Parse`] for text that is not TOML; [`SimError::Invalid`] with every mistake
    /// found.
    pub fn from_toml_str(text: &str, base_dir: &Path) -> Result<Scenario, SimError> {
        Self::from_toml_str_named(text, base_dir, "<string>")
    }

    fn from_toml_str_named(text: &str, base_dir: &Path, source: &str) -> Result<Scenario, SimError> {
        let table: toml::Table = text.parse().map_err(|e: toml::de::Error| SimError::Parse { path: source.to_string(), reason: e.to_string().trim().to_string() })?;
        Self::from_table(&table, base_dir)
    }

    /// Reads and validates the scenario file at `path`.
    ///
    /// # Errors
    ///
    /// [`SimError::Io`] when it cannot be read; otherwise as [`Scenario::from_toml_str`].
    pub fn from_file(path: impl AsRef<Path>) -> Result<Scenario, SimError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|e| SimError::Io { path: path.display().to_string(), reason: e.to_string() })?;
        let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
        Self::from_toml_str_named(&text, &dir, &path.display().to_string())
    }

    /// Reads and validates a scenario from a parsed TOML table.
    ///
    /// # Errors
    ///
    /// [`SimError::Invalid`] with every mistake found.
    pub fn from_table(table: &toml::Table, base_dir: &Path) -> Result<Scenario, SimError> {
        let mut c = Check::default();
        let s = parse(&mut c, table, base_dir);
        if let Some(s) = &s {
            check_dimensions(&mut c, s);
        }
        match s {
            Some(s) if c.mistakes.is_empty() => Ok(s),
            _ => Err(SimError::Invalid { mistakes: c.mistakes }),
        }
    }

    /// Reads and validates a table made by editing a scenario's [`Scenario::to_table`]: first the
    /// defaults it carries for a kind it no longer has are dropped (see
    /// [`crate::registry::drop_stale_defaults`]), so that changing a kind alone stays valid.
    ///
    /// # Errors
    ///
    /// As [`Scenario::from_table`].
    pub fn from_edited_table(mut table: toml::Table, base_dir: &Path) -> Result<Scenario, SimError> {
        drop_all_stale_defaults(&mut table);
        Scenario::from_table(&table, base_dir)
    }

    /// The scenario as a TOML table (the same structure the file has).
    pub fn to_table(&self) -> toml::Table {
        toml::Table::try_from(self).expect("a scenario serialises to a TOML table")
    }

    /// The scenario as TOML text that [`Scenario::from_toml_str`] reads back to an equal scenario.
    pub fn to_toml_string(&self) -> String {
        toml::to_string(self).expect("a scenario serialises to TOML")
    }

    /// A copy with the field at the dotted `path` (e.g. `"controller.kp"`, `"adaptation.gamma"`)
    /// set to `value`, validated again.
    ///
    /// # Errors
    ///
    /// [`SimError::Invalid`] when the result has mistakes (or `path` crosses a non-table).
    pub fn with_value(&self, path: &str, value: toml::Value) -> Result<Scenario, SimError> {
        self.with_values(&[(path, value)])
    }

    /// A copy with several fields set (dotted paths), validated once at the end, so that fields
    /// that only make sense together (a new trajectory kind and its fields) can change together.
    ///
    /// # Errors
    ///
    /// [`SimError::Invalid`] when the result has mistakes (or a path crosses a non-table).
    pub fn with_values(&self, changes: &[(&str, toml::Value)]) -> Result<Scenario, SimError> {
        let mut table = self.to_table();
        for (path, value) in changes {
            let parts: Vec<&str> = path.split('.').collect();
            let mut cur = &mut table;
            for (i, part) in parts.iter().enumerate() {
                if i + 1 == parts.len() {
                    cur.insert(part.to_string(), value.clone());
                    break;
                }
                let entry = cur.entry(part.to_string()).or_insert_with(|| toml::Value::Table(toml::Table::new()));
                match entry {
                    toml::Value::Table(t) => cur = t,
                    other => {
                        return Err(SimError::Invalid {
                            mistakes: vec![Mistake { path: parts[..=i].join("."), given: crate::toml_reader::show(other), allowed: format!("a table, to set '{path}'") }],
                        })
                    }
                }
            }
        }
        Scenario::from_edited_table(table, &self.base_dir)
    }

    /// The URDF path resolved against the scenario's directory.
    pub fn urdf_path(&self) -> Option<PathBuf> {
        self.robot.urdf.as_ref().map(|u| {
            let p = Path::new(u);
            if p.is_absolute() {
                p.to_path_buf()
            } else {
                self.base_dir.join(p)
            }
        })
    }
}

/// Drops the defaults a scenario written back out carries for a kind it no longer has (see
/// [`drop_stale_defaults`]), section by section.
fn drop_all_stale_defaults(table: &mut toml::Table) {
    if let Some(toml::Value::Table(t)) = table.get_mut("robot") {
        drop_stale_defaults::<RobotKind>(t, "kind", None);
    }
    if let Some(toml::Value::Table(t)) = table.get_mut("controller") {
        drop_stale_defaults::<ControllerKind>(t, "kind", None);
    }
    if let Some(toml::Value::Table(t)) = table.get_mut("adaptation") {
        drop_stale_defaults::<LawKind>(t, "kind", Some(LawKind::None));
    }
    if let Some(toml::Value::Table(t)) = table.get_mut("observer") {
        drop_stale_defaults::<VelocityKind>(t, "kind", Some(VelocityKind::Measured));
    }
    if let Some(toml::Value::Table(t)) = table.get_mut("trajectory") {
        drop_stale_defaults::<TrajectoryKind>(t, "kind", None);
    }
    if let Some(toml::Value::Table(t)) = table.get_mut("sampling") {
        drop_stale_defaults::<IntegratorKind>(t, "integrator", Some(IntegratorKind::Rk4));
    }
    // a band given in place of the default fraction
    if let Some(toml::Value::Table(t)) = table.get_mut("output") {
        if t.contains_key("settling_band") && t.get("settling_fraction") == Some(&toml::Value::Float(DEFAULT_SETTLING_FRACTION)) {
            t.remove("settling_fraction");
        }
    }
}

/// Reads and validates the scenario file at `path` ([`Scenario::from_file`]).
///
/// # Errors
///
/// As [`Scenario::from_file`].
pub fn load_scenario(path: impl AsRef<Path>) -> Result<Scenario, SimError> {
    Scenario::from_file(path)
}

/// The first pass: types, ranges, choices, required and unknown fields, and the combinations
/// that do not need the robot.
fn parse(c: &mut Check, table: &toml::Table, base_dir: &Path) -> Option<Scenario> {
    let top = Section::new("", table);
    top.unknown(
        c,
        &["name", "description", "duration", "seed", "robot", "plant", "model", "controller", "adaptation", "observer", "sensor", "actuator", "trajectory", "sampling", "initial", "output"],
    );
    let name = top.string(c, "name").unwrap_or_default();
    let description = top.string(c, "description").unwrap_or_default();
    let duration = top.required_number(c, "duration", Rule::Positive);
    let seed = top.integer(c, "seed", 0).unwrap_or(0) as u64;

    // each kind's defaults are filled in before its section is read, so that the scenario states
    // them (to_toml writes every default)
    let filled = |t: Option<&toml::Table>, fill: &dyn Fn(&toml::Table) -> toml::Table| t.map(fill);
    let robot_t = filled(section(c, &top, "robot", true), &|t| with_defaults::<RobotKind>(t, "kind", None));
    let robot = robot_t.as_ref().and_then(|t| parse_robot(c, Section::new("robot", t)));
    let plant = match section(c, &top, "plant", false) {
        Some(t) => parse_plant(c, Section::new("plant", t)),
        None => PlantSpec::default(),
    };
    let model = match section(c, &top, "model", false) {
        Some(t) => parse_model(c, Section::new("model", t)),
        None => ModelSpec::default(),
    };
    let empty = toml::Table::new();
    let controller_t = filled(section(c, &top, "controller", true), &|t| with_defaults::<ControllerKind>(t, "kind", None));
    let controller = controller_t.as_ref().and_then(|t| parse_controller(c, Section::new("controller", t)));
    let adaptation_t = with_defaults::<LawKind>(section(c, &top, "adaptation", false).unwrap_or(&empty), "kind", Some(LawKind::None));
    let adaptation = parse_adaptation(c, Section::new("adaptation", &adaptation_t));
    let observer_t = with_defaults::<VelocityKind>(section(c, &top, "observer", false).unwrap_or(&empty), "kind", Some(VelocityKind::Measured));
    let observer = parse_observer(c, Section::new("observer", &observer_t));
    let sensor = match section(c, &top, "sensor", false) {
        Some(t) => parse_sensor(c, Section::new("sensor", t)),
        None => SensorSpec::default(),
    };
    let actuator = match section(c, &top, "actuator", false) {
        Some(t) => parse_actuator(c, Section::new("actuator", t)),
        None => ActuatorSpec::default(),
    };
    let trajectory_t = filled(section(c, &top, "trajectory", true), &|t| with_defaults::<TrajectoryKind>(t, "kind", None));
    let trajectory = trajectory_t.as_ref().and_then(|t| parse_trajectory(c, Section::new("trajectory", t)));
    let sampling_t = with_defaults::<IntegratorKind>(section(c, &top, "sampling", false).unwrap_or(&empty), "integrator", Some(IntegratorKind::Rk4));
    let sampling = parse_sampling(c, Section::new("sampling", &sampling_t));
    let initial = match section(c, &top, "initial", false) {
        Some(t) => parse_initial(c, Section::new("initial", t)),
        None => InitialSpec::default(),
    };
    let (mut output, metrics_after_given) = match section(c, &top, "output", false) {
        Some(t) => parse_output(c, Section::new("output", t)),
        None => (OutputSpec::default(), false),
    };
    if let (Some(d), false) = (duration, metrics_after_given) {
        // the default adapts to a short run instead of contradicting it
        output.metrics_after = output.metrics_after.min(0.25 * d);
    }

    // combinations that need no robot
    if let (Some(ctrl), Some(law)) = (&controller, &adaptation) {
        adaptive_check(c, ctrl, law);
    }
    mujoco_check(c, &plant, &sampling);
    if sampling.mode == ModeKind::Continuous {
        if observer.kind == VelocityKind::FiniteDifference {
            c.push("observer.kind", "\"finite_difference\"", "\"none\", \"dirty_derivative\" or \"pt01\" in continuous mode (finite differences need sampling.mode = \"sampled\")");
        }
        for (key, v) in [("quantisation", &sensor.quantisation), ("noise_std", &sensor.noise_std), ("velocity_noise_std", &sensor.velocity_noise_std)] {
            if v.is_some() {
                c.push(&format!("sensor.{key}"), "a sensor model", "sensor models only with sampling.mode = \"sampled\"");
            }
        }
        if sensor.delay > 0 {
            c.push("sensor.delay", sensor.delay.to_string(), "0 in continuous mode (a delay in samples needs sampling.mode = \"sampled\")");
        }
        if actuator.rate_limit.is_some() {
            c.push("actuator.rate_limit", "a rate limit", "rate limits only with sampling.mode = \"sampled\"");
        }
    }
    if observer.kind != VelocityKind::Measured && sensor.velocity_noise_std.is_some() {
        c.push("sensor.velocity_noise_std", "a velocity noise", format!("velocity noise only with a measured velocity (observer.kind = \"none\", not \"{}\")", observer.kind));
    }
    if let (Some(d), Some(p)) = (duration, &plant.payload) {
        if p.time >= d {
            c.push("plant.payload.time", p.time.to_string(), format!("a time > 0 and < duration = {d}"));
        }
    }
    if let Some(d) = duration {
        if sampling.period > d {
            c.push("sampling.period", sampling.period.to_string(), format!("a period <= duration = {d}"));
        }
        if output.metrics_after > d {
            c.push("output.metrics_after", output.metrics_after.to_string(), format!("a time <= duration = {d}"));
        }
    }

    Some(Scenario {
        name,
        description,
        duration: duration?,
        seed,
        robot: robot?,
        plant,
        model,
        controller: controller?,
        adaptation: adaptation?,
        observer,
        sensor,
        actuator,
        trajectory: trajectory?,
        sampling,
        initial,
        output,
        base_dir: base_dir.to_path_buf(),
    })
}

fn section<'a>(c: &mut Check, top: &Section<'a>, key: &str, required: bool) -> Option<&'a toml::Table> {
    if required && !top.has(key) {
        c.push(key, "nothing", format!("a [{key}] section (required)"));
        return None;
    }
    top.table(c, key)
}

fn parse_robot(c: &mut Check, s: Section) -> Option<RobotSpec> {
    let fields = ["urdf", "fixed_joints", "fixed_positions", "parameters", "gravity", "inertia_check"];
    let mut all = vec!["kind"];
    all.extend(fields);
    s.unknown(c, &all);
    let kind = s.kind::<RobotKind>(c, "kind", true);
    let urdf = s.string(c, "urdf");
    let fixed_joints = s.strings(c, "fixed_joints").unwrap_or_default();
    let fixed_positions = s.per_joint(c, "fixed_positions", Rule::Finite);
    let parameters = s.numbers(c, "parameters", Rule::Finite);
    let gravity = s.numbers(c, "gravity", Rule::Finite);
    let inertia_check = s.choice(c, "inertia_check", &["physical", "semidefinite"]);
    let kind = kind?;
    s.kind_fields(c, "kind", kind, &fields);
    if let Some(g) = &gravity {
        if g.len() != 3 {
            c.push(&s.at("gravity"), format!("{} numbers", g.len()), "3 numbers (x, y, z in m/s^2)");
        }
    }
    if let Some(p) = &fixed_positions {
        if p.resolve(fixed_joints.len()).is_none() {
            c.push(&s.at("fixed_positions"), p.given_len(), format!("one number or {} numbers, one per fixed joint", fixed_joints.len()));
        }
    }
    Some(RobotSpec { kind, urdf, fixed_joints, fixed_positions, parameters, gravity, inertia_check })
}

fn parse_plant(c: &mut Check, s: Section) -> PlantSpec {
    s.unknown(c, &["engine", "mujoco_integrator", "viscous", "coulomb", "coulomb_smoothing", "payload", "disturbance"]);
    let engine = s.kind::<PlantEngine>(c, "engine", false).unwrap_or_default();
    let mujoco_integrator = s.kind::<MujocoIntegrator>(c, "mujoco_integrator", false);
    s.kind_fields(c, "engine", engine, &["mujoco_integrator"]);
    let mujoco_integrator = (engine == PlantEngine::Mujoco).then(|| mujoco_integrator.unwrap_or(MujocoIntegrator::Rk4));
    let viscous = s.per_joint(c, "viscous", Rule::NonNegative);
    let coulomb = s.per_joint(c, "coulomb", Rule::NonNegative);
    let coulomb_smoothing = s.number(c, "coulomb_smoothing", Rule::NonNegative).unwrap_or(0.0);
    let path_payload = join(s.path, "payload");
    let payload = s.table(c, "payload").and_then(|t| {
        let p = Section::new(&path_payload, t);
        p.unknown(c, &["time", "mass", "com", "inertia", "parameters"]);
        let time = p.required_number(c, "time", Rule::Positive);
        let mass = p.number(c, "mass", Rule::NonNegative);
        let com = p.numbers(c, "com", Rule::Finite);
        let inertia = p.numbers(c, "inertia", Rule::Finite);
        let parameters = p.numbers(c, "parameters", Rule::Finite);
        if let Some(v) = &com {
            if v.len() != 3 {
                c.push(&p.at("com"), format!("{} numbers", v.len()), "3 numbers (x, y, z in the last body's frame, m)");
            }
        }
        if let Some(v) = &inertia {
            if v.len() != 6 {
                c.push(&p.at("inertia"), format!("{} numbers", v.len()), "6 numbers [Ixx, Ixy, Iyy, Ixz, Iyz, Izz] about the payload's centre of mass");
            }
        }
        if mass.is_none() && parameters.is_none() && !p.has("mass") && !p.has("parameters") {
            c.push(&p.at("mass"), "nothing", "a mass (URDF robots) or plant.payload.parameters (closed-form arms)");
        }
        Some(PayloadSpec { time: time?, mass, com, inertia, parameters })
    });
    let path_dist = join(s.path, "disturbance");
    let disturbance = s.table(c, "disturbance").map(|t| {
        let d = Section::new(&path_dist, t);
        d.unknown(c, &["constant", "amplitude", "frequency", "phase", "start", "end"]);
        let spec = DisturbanceSpec {
            constant: d.per_joint(c, "constant", Rule::Finite),
            amplitude: d.per_joint(c, "amplitude", Rule::Finite),
            frequency: d.per_joint(c, "frequency", Rule::NonNegative),
            phase: d.per_joint(c, "phase", Rule::Finite),
            start: d.number(c, "start", Rule::NonNegative).unwrap_or(0.0),
            end: d.number(c, "end", Rule::Positive),
        };
        if let Some(e) = spec.end {
            if e <= spec.start {
                c.push(&d.at("end"), e.to_string(), format!("a time > start = {}", spec.start));
            }
        }
        spec
    });
    PlantSpec { engine, mujoco_integrator, viscous, coulomb, coulomb_smoothing, payload, disturbance }
}

/// What MuJoCo cannot run as adaptarm's plant would (`plant.engine = "mujoco"`): a continuous-time
/// controller (MuJoCo steps itself), an adaptive integrator, and Coulomb friction (MuJoCo's
/// `frictionloss` is a soft constraint with stiction, not `Fc sgn(q')` or `Fc tanh(q'/eps)`).
fn mujoco_check(c: &mut Check, plant: &PlantSpec, sampling: &SamplingSpec) {
    if plant.engine != PlantEngine::Mujoco {
        return;
    }
    if sampling.mode == ModeKind::Continuous {
        c.push("sampling.mode", "\"continuous\"", "\"sampled\" with plant.engine = \"mujoco\" (MuJoCo integrates the arm itself; the controller runs every sampling.period with a zero-order hold)");
    }
    if sampling.integrator != IntegratorKind::Rk4 {
        c.push(
            "sampling.integrator",
            format!("\"{}\"", sampling.integrator),
            "\"rk4\" with plant.engine = \"mujoco\" (MuJoCo's step is sampling.period / sampling.substeps; plant.mujoco_integrator chooses MuJoCo's integrator)",
        );
    }
    if plant.coulomb.is_some() {
        c.push(
            "plant.coulomb",
            "Coulomb friction",
            "nothing with plant.engine = \"mujoco\": MuJoCo's dry friction (frictionloss) is a soft constraint with stiction, not adaptarm's Fc sgn(q') or Fc tanh(q'/eps) (viscous friction is carried over as joint damping)",
        );
    }
}

fn parse_model(c: &mut Check, s: Section) -> ModelSpec {
    s.unknown(c, &["parameterisation", "parameter_scale", "parameters"]);
    let parameterisation = s.kind::<Parameterisation>(c, "parameterisation", false).unwrap_or(Parameterisation::Standard);
    let parameter_scale = s.number(c, "parameter_scale", Rule::Finite).unwrap_or(1.0);
    let parameters = s.numbers(c, "parameters", Rule::Finite);
    if parameters.is_some() && s.has("parameter_scale") {
        c.push(&s.at("parameter_scale"), parameter_scale.to_string(), "nothing when model.parameters are given (one or the other)");
    }
    ModelSpec { parameterisation, parameter_scale, parameters }
}

fn parse_controller(c: &mut Check, s: Section) -> Option<ControllerSpec> {
    let fields = ["lambda", "kd", "kv", "kp", "ki", "filter_start", "a", "bounded_error"];
    let mut all = vec!["kind"];
    all.extend(fields);
    s.unknown(c, &all);
    let kind = s.kind::<ControllerKind>(c, "kind", true);
    let lambda = s.per_joint(c, "lambda", Rule::Positive);
    let spec = ControllerSpec {
        kind: kind?,
        lambda: lambda.clone(),
        kd: s.per_joint(c, "kd", Rule::Positive),
        kv: s.per_joint(c, "kv", Rule::Positive),
        kp: s.per_joint(c, "kp", Rule::Positive),
        ki: s.per_joint(c, "ki", Rule::Positive),
        filter_start: s.choice(c, "filter_start", &["zero_output", "zero_state"]),
        a: s.number(c, "a", Rule::Positive),
        bounded_error: s.boolean(c, "bounded_error"),
    };
    s.kind_fields(c, "kind", spec.kind, &fields);
    if spec.kind == ControllerKind::Kco89 {
        if let Some(PerJoint::Each(v)) = &spec.lambda {
            c.push(&s.at("lambda"), format!("{} numbers", v.len()), "one number: the KCO89 filter pole is a scalar (Proposition 5)");
        }
    }
    Some(spec)
}

fn parse_robust(c: &mut Check, s: Section) -> RobustSpec {
    s.unknown(c, &["leakage", "sigma", "sigma0", "m0", "nu", "center", "lower", "upper", "dead_zone"]);
    let leakage = s.kind::<LeakageKind>(c, "leakage", false).unwrap_or(LeakageKind::None);
    let spec = RobustSpec {
        leakage,
        sigma: s.number(c, "sigma", Rule::Positive),
        sigma0: s.number(c, "sigma0", Rule::Positive),
        m0: s.number(c, "m0", Rule::Positive),
        nu: s.number(c, "nu", Rule::Positive),
        center: s.per_joint(c, "center", Rule::Finite),
        lower: s.per_joint(c, "lower", Rule::Finite),
        upper: s.per_joint(c, "upper", Rule::Finite),
        dead_zone: s.number(c, "dead_zone", Rule::Positive),
    };
    s.kind_fields(c, "leakage", leakage, &["sigma", "sigma0", "m0", "nu", "center"]);
    if s.has("lower") != s.has("upper") {
        let missing = if s.has("lower") { "upper" } else { "lower" };
        c.push(&s.at(missing), "nothing", "both lower and upper for a projection");
    }
    spec
}

fn parse_adaptation(c: &mut Check, s: Section) -> Option<AdaptationSpec> {
    let fields = ["gamma", "k_i", "k", "p0", "omega", "forgetting", "p_min", "p_max", "gain_scale", "robust"];
    let mut all = vec!["kind"];
    all.extend(fields);
    s.unknown(c, &all);
    let kind = if s.has("kind") { s.kind::<LawKind>(c, "kind", true) } else { Some(LawKind::None) };
    let path_robust = join(s.path, "robust");
    let robust = s.table(c, "robust").map(|t| parse_robust(c, Section::new(&path_robust, t)));
    let spec = AdaptationSpec {
        kind: kind?,
        gamma: s.gain(c, "gamma"),
        k_i: s.gain(c, "k_i"),
        k: s.gain(c, "k"),
        p0: s.gain(c, "p0"),
        omega: s.number(c, "omega", Rule::Positive),
        forgetting: s.number(c, "forgetting", Rule::NonNegative),
        p_min: s.number(c, "p_min", Rule::NonNegative),
        p_max: s.number(c, "p_max", Rule::Positive),
        gain_scale: s.choice(c, "gain_scale", &["absolute", "relative"]),
        robust,
    };
    s.kind_fields(c, "kind", spec.kind, &fields);
    if let (Some(lo), Some(hi)) = (spec.p_min, spec.p_max) {
        if lo > hi {
            c.push(&s.at("p_min"), lo.to_string(), format!("a bound <= p_max = {hi}"));
        }
    }
    Some(spec)
}

fn parse_observer(c: &mut Check, s: Section) -> ObserverSpec {
    let fields = ["bandwidth", "l1", "l2", "initial_velocity"];
    let mut all = vec!["kind"];
    all.extend(fields);
    s.unknown(c, &all);
    let kind = s.kind::<VelocityKind>(c, "kind", false).unwrap_or(VelocityKind::Measured);
    let spec = ObserverSpec {
        kind,
        bandwidth: s.per_joint(c, "bandwidth", Rule::Positive),
        l1: s.per_joint(c, "l1", Rule::Positive),
        l2: s.per_joint(c, "l2", Rule::Positive),
        initial_velocity: s.per_joint(c, "initial_velocity", Rule::Finite),
    };
    s.kind_fields(c, "kind", kind, &fields);
    spec
}

fn parse_sensor(c: &mut Check, s: Section) -> SensorSpec {
    s.unknown(c, &["quantisation", "noise_std", "velocity_noise_std", "delay"]);
    SensorSpec {
        quantisation: s.per_joint(c, "quantisation", Rule::Positive),
        noise_std: s.per_joint(c, "noise_std", Rule::NonNegative),
        velocity_noise_std: s.per_joint(c, "velocity_noise_std", Rule::NonNegative),
        delay: s.integer(c, "delay", 0).unwrap_or(0) as usize,
    }
}

fn parse_actuator(c: &mut Check, s: Section) -> ActuatorSpec {
    s.unknown(c, &["saturation", "rate_limit"]);
    let saturation = match s.get("saturation") {
        Some(toml::Value::String(text)) if text == "urdf" => Some(LimitSpec::Urdf),
        Some(toml::Value::String(other)) => {
            c.push(&s.at("saturation"), format!("\"{other}\""), "numbers > 0 (one for every joint, or one per joint; inf for no limit) or \"urdf\" (the URDF's effort limits)");
            None
        }
        _ => s.per_joint(c, "saturation", Rule::PositiveOrInf).map(LimitSpec::Values),
    };
    ActuatorSpec { saturation, rate_limit: s.per_joint(c, "rate_limit", Rule::PositiveOrInf) }
}

fn parse_trajectory(c: &mut Check, s: Section) -> Option<TrajectorySpec> {
    let all = [
        "kind", "start", "goal", "t0", "t1", "times", "points", "offset", "amplitude", "frequency", "phase", "t", "q", "qd", "qdd", "center", "radius", "link_lengths", "start_angle",
        "ramp", "cruise_cycles", "cycle_period", "elbow",
    ];
    s.unknown(c, &all);
    let kind = s.kind::<TrajectoryKind>(c, "kind", true);
    let spec = TrajectorySpec {
        kind: kind?,
        start: s.per_joint(c, "start", Rule::Finite),
        goal: s.per_joint(c, "goal", Rule::Finite),
        t0: s.number(c, "t0", Rule::NonNegative),
        t1: s.number(c, "t1", Rule::Positive),
        times: s.numbers(c, "times", Rule::NonNegative),
        points: s.matrix(c, "points", Rule::Finite),
        offset: s.per_joint(c, "offset", Rule::Finite),
        amplitude: s.per_joint(c, "amplitude", Rule::Finite),
        frequency: s.per_joint(c, "frequency", Rule::NonNegative),
        phase: s.per_joint(c, "phase", Rule::Finite),
        t: s.numbers(c, "t", Rule::NonNegative),
        q: s.matrix(c, "q", Rule::Finite),
        qd: s.matrix(c, "qd", Rule::Finite),
        qdd: s.matrix(c, "qdd", Rule::Finite),
        center: s.numbers(c, "center", Rule::Finite),
        radius: s.number(c, "radius", Rule::Positive),
        link_lengths: s.numbers(c, "link_lengths", Rule::Positive),
        start_angle: s.number(c, "start_angle", Rule::Finite),
        ramp: s.number(c, "ramp", Rule::Positive),
        cruise_cycles: s.number(c, "cruise_cycles", Rule::NonNegative),
        cycle_period: s.number(c, "cycle_period", Rule::Positive),
        elbow: s.choice(c, "elbow", &["down", "up"]),
    };
    s.kind_fields(c, "kind", spec.kind, &all[1..]);
    if let (Some(t0), Some(t1)) = (spec.t0, spec.t1) {
        if t1 <= t0 {
            c.push(&s.at("t1"), t1.to_string(), format!("a time > t0 = {t0}"));
        }
    }
    for (key, times) in [("times", &spec.times), ("t", &spec.t)] {
        if let Some(ts) = times {
            if ts.len() < 2 {
                c.push(&s.at(key), format!("{} times", ts.len()), "at least 2 times");
            } else if let Some(k) = (1..ts.len()).find(|&k| ts[k] <= ts[k - 1]) {
                c.push(&format!("{}[{k}]", s.at(key)), ts[k].to_string(), format!("a time > {} (times strictly increasing)", ts[k - 1]));
            }
        }
    }
    for (rows_key, times, m) in [("points", &spec.times, &spec.points), ("q", &spec.t, &spec.q), ("qd", &spec.t, &spec.qd), ("qdd", &spec.t, &spec.qdd)] {
        if let (Some(ts), Some(m)) = (times, m) {
            if m.len() != ts.len() {
                c.push(&s.at(rows_key), format!("{} rows", m.len()), format!("{} rows, one per time", ts.len()));
            }
        }
    }
    for (key, v) in [("center", &spec.center), ("link_lengths", &spec.link_lengths)] {
        if let Some(v) = v {
            if v.len() != 2 {
                c.push(&s.at(key), format!("{} numbers", v.len()), "2 numbers (the arm's plane)");
            }
        }
    }
    if spec.qdd.is_some() && spec.qd.is_none() && spec.kind == TrajectoryKind::Table {
        c.push(&s.at("qdd"), "accelerations without velocities", "qdd only together with qd");
    }
    Some(spec)
}

fn parse_sampling(c: &mut Check, s: Section) -> SamplingSpec {
    s.unknown(c, &["mode", "period", "substeps", "integrator", "rtol", "atol"]);
    let d = SamplingSpec::default();
    let spec = SamplingSpec {
        mode: s.kind::<ModeKind>(c, "mode", false).unwrap_or(d.mode),
        period: s.number(c, "period", Rule::Positive).unwrap_or(d.period),
        substeps: s.integer(c, "substeps", 1).map(|x| x as usize),
        integrator: s.kind::<IntegratorKind>(c, "integrator", false).unwrap_or(d.integrator),
        rtol: s.number(c, "rtol", Rule::Positive),
        atol: s.number(c, "atol", Rule::Positive),
    };
    s.kind_fields(c, "integrator", spec.integrator, &["substeps", "rtol", "atol"]);
    spec
}

fn parse_initial(c: &mut Check, s: Section) -> InitialSpec {
    s.unknown(c, &["q", "qd", "theta_hat"]);
    InitialSpec { q: s.per_joint(c, "q", Rule::Finite), qd: s.per_joint(c, "qd", Rule::Finite), theta_hat: s.per_joint(c, "theta_hat", Rule::Finite) }
}

/// The `[output]` section, and whether it gave `metrics_after` (whose default depends on the
/// duration).
fn parse_output(c: &mut Check, s: Section) -> (OutputSpec, bool) {
    s.unknown(c, &["decimation", "file", "monitors", "metrics_after", "settling_band", "settling_fraction", "divergence_bound", "stream", "keep_rows"]);
    let d = OutputSpec::default();
    let settling_band = s.number(c, "settling_band", Rule::Positive);
    let fraction = s.number(c, "settling_fraction", Rule::Positive);
    if s.has("settling_band") && s.has("settling_fraction") {
        c.push(&s.at("settling_fraction"), crate::toml_reader::show(s.get("settling_fraction").expect("present")), "nothing with settling_band (one or the other: a band in rad or m, or a fraction of the motion's size)");
    }
    let spec = OutputSpec {
        decimation: s.integer(c, "decimation", 1).map(|x| x as usize).unwrap_or(d.decimation),
        file: s.string(c, "file"),
        monitors: s.boolean(c, "monitors").unwrap_or(d.monitors),
        metrics_after: s.number(c, "metrics_after", Rule::NonNegative).unwrap_or(d.metrics_after),
        settling_fraction: if settling_band.is_some() { None } else { fraction.or(d.settling_fraction) },
        settling_band,
        divergence_bound: s.number(c, "divergence_bound", Rule::Positive).unwrap_or(d.divergence_bound),
        stream: s.boolean(c, "stream").unwrap_or(d.stream),
        keep_rows: s.integer(c, "keep_rows", 2).map(|x| x as usize).unwrap_or(d.keep_rows),
    };
    if spec.stream && spec.file.is_none() {
        c.push(&s.at("stream"), "true", "true only with output.file (the .npz the log is written to)");
    }
    (spec, s.has("metrics_after"))
}

fn len_check(c: &mut Check, path: &str, v: &Option<PerJoint>, n: usize, what: &str) {
    if let Some(v) = v {
        if v.resolve(n).is_none() {
            c.push(path, v.given_len(), format!("one number or {n} numbers ({what})"));
        }
    }
}

fn vec_check(c: &mut Check, path: &str, v: &Option<Vec<f64>>, n: usize, what: &str) {
    if let Some(v) = v {
        if v.len() != n {
            c.push(path, format!("{} numbers", v.len()), format!("{n} numbers ({what})"));
        }
    }
}

fn gain_check(c: &mut Check, path: &str, g: &Option<GainSpec>, p: usize) {
    match g {
        Some(GainSpec::Diagonal(d)) if d.len() != p => c.push(path, format!("{} numbers", d.len()), format!("one number, {p} numbers (a diagonal) or a {p} x {p} matrix, one per model parameter")),
        Some(GainSpec::Full(m)) => {
            if m.len() != p || m.iter().any(|r| r.len() != p) {
                c.push(path, format!("a {} x {} matrix", m.len(), m.first().map_or(0, |r| r.len())), format!("a {p} x {p} symmetric positive definite matrix"));
            } else {
                let dm = nalgebra::DMatrix::from_fn(p, p, |i, j| m[i][j]);
                let sym = (dm.clone() - dm.transpose()).abs().max() <= 1e-12 * dm.abs().max();
                if !sym || dm.cholesky().is_none() {
                    c.push(path, "a matrix that is not symmetric positive definite", "a symmetric positive definite matrix");
                }
            }
        }
        _ => {}
    }
}

fn columns_check(c: &mut Check, path: &str, m: &Option<Vec<Vec<f64>>>, n: usize) {
    if let Some(m) = m {
        if let Some(r) = m.first() {
            if r.len() != n {
                c.push(path, format!("rows of {} numbers", r.len()), format!("rows of {n} numbers, one per joint"));
            }
        }
    }
}

/// The second pass: loads the robot and checks every length against its joints and the model's
/// parameters.
fn check_dimensions(c: &mut Check, s: &Scenario) {
    let built = match build_robot(s) {
        Ok(b) => b,
        Err(e) => {
            c.mistakes.extend(e);
            return;
        }
    };
    let n = built.plant.dof();
    let p_std = built.plant.num_parameters();
    let p = built.model.num_parameters();
    let joints = "one per joint";
    len_check(c, "plant.viscous", &s.plant.viscous, n, joints);
    len_check(c, "plant.coulomb", &s.plant.coulomb, n, joints);
    if let Some(d) = &s.plant.disturbance {
        for (key, v) in [("constant", &d.constant), ("amplitude", &d.amplitude), ("frequency", &d.frequency), ("phase", &d.phase)] {
            len_check(c, &format!("plant.disturbance.{key}"), v, n, joints);
        }
    }
    check_stack_dimensions(c, Some(&s.controller), Some(&s.adaptation), &s.observer, &s.actuator, Some(&s.trajectory), &s.initial.theta_hat, n, p);
    if let Some(LimitSpec::Urdf) = &s.actuator.saturation {
        if let Err(reason) = LimitSpec::Urdf.resolve(n, built.model.effort_limits()) {
            c.push("actuator.saturation", "\"urdf\"", format!("numbers > 0 here: {reason}"));
        }
    }
    for (key, v) in [("quantisation", &s.sensor.quantisation), ("noise_std", &s.sensor.noise_std), ("velocity_noise_std", &s.sensor.velocity_noise_std)] {
        len_check(c, &format!("sensor.{key}"), v, n, joints);
    }
    len_check(c, "initial.q", &s.initial.q, n, joints);
    len_check(c, "initial.qd", &s.initial.qd, n, joints);
    vec_check(c, "model.parameters", &s.model.parameters, p_std, "the robot's standard parameters");
    if let Some(pl) = &s.plant.payload {
        if s.robot.kind == RobotKind::Urdf {
            if pl.parameters.is_some() {
                c.push("plant.payload.parameters", "a parameter list", "mass, com and inertia for a URDF robot");
            }
        } else {
            if pl.mass.is_some() || pl.com.is_some() || pl.inertia.is_some() {
                c.push("plant.payload.mass", "a mass", format!("plant.payload.parameters ({p_std} numbers) for the closed-form arm \"{}\"", s.robot.kind));
            }
            vec_check(c, "plant.payload.parameters", &pl.parameters, p_std, "the arm's true parameters after the change");
        }
    }
    let t = &s.trajectory;
    if t.kind == TrajectoryKind::Circle {
        if n != 2 || s.robot.kind == RobotKind::Kco89 {
            c.push("trajectory.kind", "\"circle\"", format!("a planar 2-joint arm with relative angles (robot.kind = \"pt01\" or a 2-joint URDF; this robot: \"{}\" with {n} joints{})", s.robot.kind, if s.robot.kind == RobotKind::Kco89 { ", absolute angles" } else { "" }));
        } else if t.link_lengths.is_none() && s.robot.kind != RobotKind::Pt01 {
            c.push("trajectory.link_lengths", "nothing", "the arm's 2 link lengths (m; required unless robot.kind = \"pt01\")");
        } else if t.radius.is_none() || t.center.as_ref().is_none_or(|c| c.len() != 2) || t.link_lengths.as_ref().is_some_and(|l| l.len() != 2) {
            // reported in the first pass
        } else if let Err(e) = crate::registry::circle_trajectory(t) {
            c.push("trajectory.radius", t.radius.map_or("nothing".into(), |r| r.to_string()), e.to_string());
        }
    }
}

/// The dimension checks of the controller-side sections against an arm of `n` joints whose
/// model has `p` parameters: gains per joint or per parameter, bounds, the motion's columns,
/// `theta^(0)`; each section that was read (a section with mistakes of its own is `None`).
#[allow(clippy::too_many_arguments)]
fn check_stack_dimensions(
    c: &mut Check,
    controller: Option<&ControllerSpec>,
    adaptation: Option<&AdaptationSpec>,
    observer: &ObserverSpec,
    actuator: &ActuatorSpec,
    trajectory: Option<&TrajectorySpec>,
    theta_hat: &Option<PerJoint>,
    n: usize,
    p: usize,
) {
    let joints = "one per joint";
    if let Some(ctrl) = controller {
        for (key, v) in [("lambda", &ctrl.lambda), ("kd", &ctrl.kd), ("kv", &ctrl.kv), ("kp", &ctrl.kp), ("ki", &ctrl.ki)] {
            len_check(c, &format!("controller.{key}"), v, n, joints);
        }
    }
    if let Some(a) = adaptation {
        for (key, g) in [("gamma", &a.gamma), ("k_i", &a.k_i), ("k", &a.k), ("p0", &a.p0)] {
            gain_check(c, &format!("adaptation.{key}"), g, p);
        }
    }
    if let Some(r) = adaptation.and_then(|a| a.robust.as_ref()) {
        len_check(c, "adaptation.robust.center", &r.center, p, "one per model parameter");
        len_check(c, "adaptation.robust.lower", &r.lower, p, "one per model parameter");
        len_check(c, "adaptation.robust.upper", &r.upper, p, "one per model parameter");
        if let (Some(lo), Some(hi)) = (r.lower.as_ref().and_then(|l| l.resolve(p)), r.upper.as_ref().and_then(|u| u.resolve(p))) {
            if let Some(j) = (0..p).find(|&j| lo[j] > hi[j]) {
                c.push(&format!("adaptation.robust.lower[{j}]"), lo[j].to_string(), format!("a bound <= upper[{j}] = {}", hi[j]));
            }
        }
    }
    let o = observer;
    for (key, v) in [("bandwidth", &o.bandwidth), ("l1", &o.l1), ("l2", &o.l2), ("initial_velocity", &o.initial_velocity)] {
        len_check(c, &format!("observer.{key}"), v, n, joints);
    }
    if let Some(LimitSpec::Values(v)) = &actuator.saturation {
        len_check(c, "actuator.saturation", &Some(v.clone()), n, joints);
    }
    len_check(c, "actuator.rate_limit", &actuator.rate_limit, n, joints);
    if let Some(t) = trajectory {
        len_check(c, "trajectory.start", &t.start, n, joints);
        len_check(c, "trajectory.goal", &t.goal, n, joints);
        for (key, v) in [("offset", &t.offset), ("amplitude", &t.amplitude), ("frequency", &t.frequency), ("phase", &t.phase)] {
            len_check(c, &format!("trajectory.{key}"), v, n, joints);
        }
        columns_check(c, "trajectory.points", &t.points, n);
        for (key, m) in [("q", &t.q), ("qd", &t.qd), ("qdd", &t.qdd)] {
            columns_check(c, &format!("trajectory.{key}"), m, n);
        }
    }
    len_check(c, "initial.theta_hat", theta_hat, p, "one per model parameter");
}
