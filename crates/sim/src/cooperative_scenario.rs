//! Cooperative scenario files: several arms (`[[arms]]`) carrying one rigid object (`[object]`)
//! along a desired object motion (`[object.trajectory]`), with the cooperative controller
//! (`[controller]`, `[adaptation]`), the load distribution and squeeze (`[load]`), a torque
//! disturbance, the plant's constraint stabilisation, sampling and output. Read field by field,
//! every mistake collected at once (toml_reader.rs), then checked against the arms (a grasp
//! frame that does not exist, an unreachable grasp, a planar arm in a spatial task), and built
//! into a [`crate::Simulation`] of a [`CooperativePlant`] and a [`CooperativeController`] (or zero
//! torque, `controller.kind = "none"`).
//!
//! # Format (planar poses `[x, y, angle]`; spatial `[x, y, z, roll, pitch, yaw]`)
//!
//! ```toml
//! name = "za91-coop"
//! duration = 20.0
//! space = "planar"                  # or "spatial"
//! gravity = [0.0, -9.81, 0.0]
//! [[arms]]
//! name = "arm1"
//! kind = "planar_rods"              # lengths, masses; or "urdf": urdf (path), frame
//! lengths = [0.45, 0.40, 0.15]
//! masses = [2.0, 1.5, 0.5]
//! base = [0.0, 0.0, 0.0]
//! grasp = [-0.2, 0.0, 0.0]          # the grasp frame in the object frame
//! posture = [1.9, -1.84, -0.06]     # inverse kinematics' seed (and a redundant arm's posture)
//! kd = 8.0                          # K_i (one number or one per joint)
//! lambda = 10.0                     # Lambda_i (reference = "joint")
//! estimate_scale = 1.4              # a_i^(0) = scale * the true parameters
//! gamma = 2.0                       # Gamma_i (one number)
//! null_space_gain = 0.0             # a redundant arm's pull to its posture (1/s)
//! [object]
//! mass = 1.5
//! com = [0.0, 0.0, 0.0]
//! inertia = [1e-9, 0.02, 0.02]      # principal moments about the centre of mass, object axes
//! estimate_scale = 1.4
//! gamma = 2.0
//! lambda = 10.0
//! kd = [30.0, 30.0, 3.0]
//! [object.trajectory]
//! kind = "circle_tilt"              # or "hold" (start), "waypoints" (start, start_time, times, poses)
//! start = [0.6, 0.45, 0.0]
//! radius = 0.06
//! period = 4.0
//! ramp = 1.0
//! tilt = 0.15
//! [controller]
//! kind = "za91"                     # or "none" (zero torque)
//! reference = "consistent"          # or "joint" (clik_gain)
//! [adaptation]
//! kind = "gradient"                 # or "none"
//! robust = "switching_sigma"        # or "none"; sigma0, m0 (M0 = m0 |a^(0)| per law)
//! [load]
//! shares = [1.0, 1.0]
//! moment_scale = 0.2
//! squeeze = 5.0
//! force_gain = 0.0
//! force_integral_gain = 0.0
//! [disturbance]                     # tau_d = constant + amplitude sin(2 pi frequency t)
//! constant = 0.5
//! [plant]
//! baumgarte = 20.0
//! [sampling]
//! mode = "continuous"
//! period = 0.001
//! [output]
//! decimation = 1
//! metrics_after = 10.0              # s: the "after" metrics start here (default min(10, duration / 2))
//! ```
//!
//! # The run
//!
//! [`CooperativeScenario::run`] runs the simulation and then adds what the engine's general loop
//! does not know: the Lyapunov function `lyapunov` and the certificate
//! (crate::cooperative_lyapunov, with the true arm and object models), the cooperative metrics
//! (crate::metrics::CooperativeMetrics) and the wrench arrays' row shape `(arms, 3 or 6)`
//! (`RunInfo::array_shapes`); `theta_true` is the arms' and the object's true parameters.
//!
//! # References
//!
//! SPEC.md section 3 (ZA91-coop); Zribi & Ahmad 1991.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use adaptarm_control::cooperative::pose::rotation_rpy;
use adaptarm_control::cooperative::{
    ArmKinematics, CircleTilt, CooperativeArm, CooperativeController, CooperativeObject, CooperativeParts, HoldPose, ObjectTrajectory, Pose, PoseWaypoints, ReferenceVariant, RigidObject,
    TaskSpace, ZeroTorque,
};
use adaptarm_control::{AdaptationLaw, Gradient, LoopController, Robust};
use adaptarm_dynamics::{Dynamics, Model};
use nalgebra::{Matrix3, Vector3};

use crate::closed_loop::{Integrator, Mode, Settings, Simulation};
use crate::cooperative::{holding_configuration, planar_rod_arm, CooperativePlant, CooperativePlantParts, PlantArm};
use crate::cooperative_lyapunov::{CooperativeLyapunov, CooperativeLyapunovParts, LawTerm};
use crate::disturbance::{Disturbance, SinusoidDisturbance};
use crate::error::SimError;
use crate::metrics::compute_cooperative_metrics;
use crate::passivity::MonitorConfig;
use crate::registry::{drop_stale_defaults, with_defaults, CoopArmKind, CoopControllerKind, CoopLawKind, CoopReferenceKind, CoopRobustKind, Kind, ObjectTrajectoryKind, COOP_ARM_FIELDS};
use crate::sensor::{Bias, Delay, GaussianNoise, LowPass, Quantisation, SensorChain};
use crate::toml_reader::{show, Check, PerJoint, Rule, Section};

/// One arm of a cooperative scenario.
#[derive(Clone, Debug)]
pub struct ArmSpec {
    /// Its name (`arm1`, ... by default).
    pub name: String,
    /// The arm's model (true parameters).
    pub model: Arc<Model>,
    /// The grasp frame's index.
    pub frame: usize,
    /// Base placement.
    pub base: Pose,
    /// The grasp frame in the object frame.
    pub grasp: Pose,
    /// The inverse kinematics' seed.
    pub posture: Vec<f64>,
    /// `K_i`.
    pub kd: Vec<f64>,
    /// `Lambda_i`.
    pub lambda: Vec<f64>,
    /// `a_i^(0) / a_i`.
    pub estimate_scale: f64,
    /// `Gamma_i`.
    pub gamma: f64,
    /// The null-space pull towards `posture` (1/s) of a redundant arm.
    pub null_space_gain: f64,
}

/// A cooperative scenario, validated (see the module documentation).
#[derive(Clone, Debug)]
pub struct CooperativeScenario {
    /// Name.
    pub name: String,
    /// Description.
    pub description: String,
    /// Final time (s).
    pub duration: f64,
    /// Planar or spatial.
    pub space: TaskSpace,
    /// Gravity (world).
    pub gravity: Vector3<f64>,
    /// The arms.
    pub arms: Vec<ArmSpec>,
    /// The object's true parameters.
    pub object_parameters: Vec<f64>,
    /// `a_o^(0) / a_o`.
    pub object_estimate_scale: f64,
    /// `Gamma_o`.
    pub object_gamma: f64,
    /// `Lambda_o`.
    pub object_lambda: Vec<f64>,
    /// `K_o`.
    pub object_kd: Vec<f64>,
    /// The desired object motion.
    pub trajectory: Arc<dyn ObjectTrajectory>,
    /// `"za91"` or `"none"`.
    pub controller: String,
    /// Consistent or joint references.
    pub reference: ReferenceVariant,
    /// The pseudo-inverse's damping.
    pub damping: f64,
    /// Adapting or not.
    pub adapt: bool,
    /// Switching sigma `(sigma0, m0)`: each law's `M0` is `m0` times the norm of its starting
    /// estimate (one relative setting for laws of very different sizes).
    pub switching_sigma: Option<(f64, f64)>,
    /// Load shares.
    pub shares: Vec<f64>,
    /// Moment scale (m).
    pub moment_scale: f64,
    /// Squeeze (N).
    pub squeeze: f64,
    /// `K_F`, `K_FI`.
    pub force_gains: (f64, f64),
    /// Disturbance `(constant, amplitude, frequency)` per joint.
    pub disturbance: Option<(Vec<f64>, Vec<f64>, Vec<f64>)>,
    /// Baumgarte's `alpha`.
    pub baumgarte: f64,
    /// Sampling mode, period, RK4 substeps.
    pub mode: Mode,
    /// Period (s).
    pub period: f64,
    /// RK4 substeps.
    pub substeps: usize,
    /// Log decimation.
    pub decimation: usize,
    /// Start of the "after" metrics (s).
    pub metrics_after: f64,
    /// The file's text (for the run's record).
    pub text: String,
    /// Seed of the sensors' noise.
    pub seed: u64,
    /// The sensor models (`[sensor]`).
    pub sensor: CoopSensorSpec,
    /// The scenario as read, every default filled in (the reader's defaults and the registry's).
    pub table: toml::Table,
    /// The scenario as given (before defaults; [`CooperativeScenario::with_values`] edits it).
    pub source: toml::Table,
    /// The folder relative paths resolve against.
    pub base_dir: PathBuf,
}

/// The sensor models of a cooperative scenario (`[sensor]`, sampled mode only), resolved to every
/// joint of all arms (arm after arm) and to every grasp wrench component (arm after arm).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct CoopSensorSpec {
    /// Encoder resolution (rad or m).
    pub quantisation: Option<Vec<f64>>,
    /// Position noise deviation.
    pub noise_std: Option<Vec<f64>>,
    /// Velocity noise deviation.
    pub velocity_noise_std: Option<Vec<f64>>,
    /// Delay of the joint measurements (samples).
    pub delay: usize,
    /// Wrench noise deviation (N, N m).
    pub wrench_noise_std: Option<Vec<f64>>,
    /// Wrench bias (N, N m).
    pub wrench_bias: Option<Vec<f64>>,
    /// The wrench sensors' low-pass bandwidth (rad/s).
    pub wrench_bandwidth: Option<Vec<f64>>,
}

impl CoopSensorSpec {
    fn fields(&self) -> [(&'static str, bool); 7] {
        [
            ("quantisation", self.quantisation.is_some()),
            ("noise_std", self.noise_std.is_some()),
            ("velocity_noise_std", self.velocity_noise_std.is_some()),
            ("delay", self.delay > 0),
            ("wrench_noise_std", self.wrench_noise_std.is_some()),
            ("wrench_bias", self.wrench_bias.is_some()),
            ("wrench_bandwidth", self.wrench_bandwidth.is_some()),
        ]
    }
}

/// The fields of `[sensor]` in a cooperative scenario.
pub const SENSOR_FIELDS: [&str; 7] = ["quantisation", "noise_std", "velocity_noise_std", "delay", "wrench_noise_std", "wrench_bias", "wrench_bandwidth"];

/// The defaults the reader fills in for fields that are not kinds, as `(section, field, TOML
/// text)`; section `"arms"` is every `[[arms]]` table. A kind's defaults are the registry's
/// ([`crate::registry::Kind::defaults`]); fields whose default depends on the arms or the space
/// (`gravity`, `arms[i].base`, `arms[i].posture`, `load.shares`) are filled by the reader alone.
pub const DEFAULTS: &[(&str, &str, &str)] = &[
    ("", "name", "\"cooperative\""),
    ("", "description", "\"\""),
    ("", "space", "\"planar\""),
    ("", "seed", "0"),
    ("arms", "kd", "5.0"),
    ("arms", "lambda", "10.0"),
    ("arms", "estimate_scale", "1.0"),
    ("arms", "gamma", "1.0"),
    ("arms", "null_space_gain", "0.0"),
    ("object", "com", "[0.0, 0.0, 0.0]"),
    ("object", "estimate_scale", "1.0"),
    ("object", "gamma", "1.0"),
    ("object", "lambda", "10.0"),
    ("object", "kd", "10.0"),
    ("load", "moment_scale", "0.2"),
    ("load", "squeeze", "0.0"),
    ("load", "force_gain", "0.0"),
    ("load", "force_integral_gain", "0.0"),
    ("plant", "baumgarte", "20.0"),
    ("sampling", "mode", "\"continuous\""),
    ("sampling", "period", "0.001"),
    ("sampling", "substeps", "1"),
    ("output", "decimation", "1"),
];

/// The sections the reader makes when a scenario leaves them out (its defaults then apply).
const IMPLIED_SECTIONS: [&str; 6] = ["controller", "adaptation", "load", "plant", "sampling", "output"];

fn toml_value(text: &str) -> Option<toml::Value> {
    format!("x = {text}").parse::<toml::Table>().ok().and_then(|t| t.get("x").cloned())
}

fn fill_plain(t: &mut toml::Table, section: &str) {
    for (sec, key, text) in DEFAULTS {
        if *sec == section && !t.contains_key(*key) {
            if let Some(v) = toml_value(text) {
                t.insert((*key).to_string(), v);
            }
        }
    }
}

/// `table` with every default filled in: [`DEFAULTS`] and the registry's defaults of the kinds
/// named (a missing section of [`IMPLIED_SECTIONS`] is made; tables of the wrong type are left to
/// the reader to report).
pub fn fill_defaults(table: &toml::Table) -> toml::Table {
    let mut out = table.clone();
    fill_plain(&mut out, "");
    for sec in IMPLIED_SECTIONS {
        out.entry(sec).or_insert_with(|| toml::Value::Table(toml::Table::new()));
    }
    if let Some(toml::Value::Array(arms)) = out.get_mut("arms") {
        for a in arms.iter_mut() {
            if let toml::Value::Table(t) = a {
                fill_plain(t, "arms");
            }
        }
    }
    for sec in ["object", "load", "plant", "sampling", "output"] {
        if let Some(toml::Value::Table(t)) = out.get_mut(sec) {
            fill_plain(t, sec);
        }
    }
    if let Some(toml::Value::Table(t)) = out.get_mut("controller") {
        t.entry("kind").or_insert_with(|| toml::Value::String(CoopControllerKind::Za91.name().into()));
        let mut ct = with_defaults::<CoopControllerKind>(t, "kind", Some(CoopControllerKind::Za91));
        if ct.get("kind").and_then(|v| v.as_str()) == Some(CoopControllerKind::Za91.name()) {
            ct = with_defaults::<CoopReferenceKind>(&ct, "reference", Some(CoopReferenceKind::Consistent));
        }
        *t = ct;
    }
    if let Some(toml::Value::Table(t)) = out.get_mut("adaptation") {
        t.entry("kind").or_insert_with(|| toml::Value::String(CoopLawKind::Gradient.name().into()));
        let mut at = with_defaults::<CoopLawKind>(t, "kind", Some(CoopLawKind::Gradient));
        if at.get("kind").and_then(|v| v.as_str()) == Some(CoopLawKind::Gradient.name()) {
            at = with_defaults::<CoopRobustKind>(&at, "robust", Some(CoopRobustKind::None));
        }
        *t = at;
    }
    if let Some(toml::Value::Table(o)) = out.get_mut("object") {
        if let Some(toml::Value::Table(tr)) = o.get_mut("trajectory") {
            *tr = with_defaults::<ObjectTrajectoryKind>(tr, "kind", None);
        }
    }
    out
}

/// The name of arm `i` of `arms` (its `name`, or `arm<i+1>`).
fn arm_name_of(arms: &[toml::Value], i: usize) -> String {
    arms[i].get("name").and_then(|v| v.as_str()).map(String::from).unwrap_or_else(|| format!("arm{}", i + 1))
}

/// `path` with `arms[<index>]` written `arms.<index>` (`arms[1].kd` -> `arms.1.kd`).
fn normal_path(path: &str) -> String {
    path.replace('[', ".").replace(']', "")
}

/// The index of the arm `which` of `arms`: by its name (`arm1`, or its `name`) or its index.
///
/// # Errors
///
/// A [`Mistake`](crate::Mistake) at `arms.<which>` naming every arm and the indices allowed.
fn arm_index(arms: &[toml::Value], which: &str) -> Result<usize, crate::Mistake> {
    let names: Vec<String> = (0..arms.len()).map(|k| arm_name_of(arms, k)).collect();
    names.iter().position(|n| n == which).or_else(|| which.parse::<usize>().ok().filter(|k| *k < arms.len())).ok_or_else(|| {
        let listed = names.iter().map(|n| format!("\"{n}\"")).collect::<Vec<_>>().join(", ");
        crate::Mistake {
            path: format!("arms.{which}"),
            given: format!("\"{which}\" (no such arm)"),
            allowed: format!("an arm's name ({listed}) or its index (0 to {}), e.g. arms.{}.kd", arms.len().saturating_sub(1), names.first().map(String::as_str).unwrap_or("arm1")),
        }
    })
}

/// The one spelling of a field path of a cooperative scenario's table: a field of an arm as
/// `arms.<name>.<field>` however it was given (`arms.0.kd`, `arms[0].kd` and `arms.arm1.kd` are
/// all `arms.arm1.kd`), any other path with `[<index>]` written `.<index>`. The same reading of
/// paths as [`get_field`] and [`set_field`], for callers that compare paths (a sweep that must
/// not sweep one field twice).
///
/// # Errors
///
/// A [`Mistake`](crate::Mistake) for an empty part of the path, `arms.<which>` with no
/// `[[arms]]` tables, or an arm that does not exist (naming the arms that do).
pub fn field_path(table: &toml::Table, path: &str) -> Result<String, crate::Mistake> {
    let normal = normal_path(path);
    let mut parts: Vec<String> = normal.split('.').map(String::from).collect();
    if parts.iter().any(|p| p.is_empty()) {
        return Err(crate::Mistake { path: path.to_string(), given: format!("the path \"{path}\""), allowed: "a dotted path of field names, e.g. \"load.squeeze\" or \"arms.arm1.kd\"".into() });
    }
    if parts.len() > 1 && parts[0] == "arms" {
        let Some(toml::Value::Array(arms)) = table.get("arms") else {
            return Err(crate::Mistake { path: "arms".into(), given: "no [[arms]] tables".into(), allowed: format!("[[arms]] tables, to name '{path}'") });
        };
        let k = arm_index(arms, &parts[1])?;
        parts[1] = arm_name_of(arms, k);
    }
    Ok(parts.join("."))
}

/// The value at the dotted `path` of a cooperative scenario's table (arms as in [`set_field`]),
/// if there is one.
pub fn get_field<'a>(table: &'a toml::Table, path: &str) -> Option<&'a toml::Value> {
    let normal = normal_path(path);
    let parts: Vec<&str> = normal.split('.').collect();
    let mut cur: Option<&toml::Value> = None;
    let mut tab = Some(table);
    let mut i = 0;
    while i < parts.len() {
        let part = parts[i];
        if i == 0 && part == "arms" && parts.len() > 1 {
            let arms = table.get("arms")?.as_array()?;
            let k = arm_index(arms, parts[1]).ok()?;
            cur = Some(&arms[k]);
            i += 2;
        } else {
            cur = tab?.get(part);
            i += 1;
        }
        tab = cur.and_then(|v| v.as_table());
    }
    cur
}

/// Sets the field at the dotted `path` of a cooperative scenario's table to `value` (`None`
/// removes it, so that its default applies). A field of an arm is `arms.<name>.<field>` (by the
/// arm's `name`, `arm1`, `arm2`, ... when it has none), `arms.<index>.<field>` (from 0) or
/// `arms[<index>].<field>` (the paths of the reader's messages).
///
/// # Errors
///
/// A [`Mistake`](crate::Mistake) at the path for an arm that does not exist (naming the arms
/// that do), an empty part of the path, or a path through a value that is not a table.
pub fn set_field(table: &mut toml::Table, path: &str, value: Option<toml::Value>) -> Result<(), crate::Mistake> {
    let mistake = |at: &str, given: String, allowed: String| crate::Mistake { path: at.to_string(), given, allowed };
    let normal = normal_path(path);
    let parts: Vec<&str> = normal.split('.').collect();
    if parts.iter().any(|p| p.is_empty()) {
        return Err(mistake(path, format!("the path \"{path}\""), "a dotted path of field names, e.g. \"load.squeeze\" or \"arms.arm1.kd\"".into()));
    }
    let mut cur = table;
    let mut i = 0;
    while i < parts.len() {
        let part = parts[i];
        let last = i + 1 == parts.len();
        if i == 0 && part == "arms" && !last {
            let Some(toml::Value::Array(arms)) = cur.get_mut("arms") else {
                return Err(mistake("arms", "no [[arms]] tables".into(), format!("[[arms]] tables, to set '{path}'")));
            };
            let k = arm_index(arms, parts[1])?;
            if i + 2 == parts.len() {
                match value {
                    Some(v @ toml::Value::Table(_)) => arms[k] = v,
                    Some(other) => return Err(mistake(&format!("arms[{k}]"), show(&other), "a table (an arm)".into())),
                    None => {
                        arms.remove(k);
                    }
                }
                return Ok(());
            }
            cur = match &mut arms[k] {
                toml::Value::Table(t) => t,
                other => return Err(mistake(&format!("arms[{k}]"), show(other), format!("a table, to set '{path}'"))),
            };
            i += 2;
            continue;
        }
        if last {
            match value {
                Some(v) => {
                    cur.insert(part.to_string(), v);
                }
                None => {
                    cur.remove(part);
                }
            }
            return Ok(());
        }
        if value.is_none() && !cur.contains_key(part) {
            return Ok(());
        }
        let entry = cur.entry(part.to_string()).or_insert_with(|| toml::Value::Table(toml::Table::new()));
        cur = match entry {
            toml::Value::Table(t) => t,
            other => return Err(mistake(&parts[..=i].join("."), show(other), format!("a table, to set '{path}'"))),
        };
        i += 1;
    }
    Ok(())
}

const TOP: [&str; 16] = ["name", "description", "duration", "seed", "space", "gravity", "arms", "object", "controller", "adaptation", "load", "disturbance", "sensor", "plant", "sampling", "output"];

/// Whether a scenario table describes several arms carrying an object (it has `[[arms]]`).
pub fn is_cooperative(table: &toml::Table) -> bool {
    table.contains_key("arms")
}

fn pose_from(space: TaskSpace, v: &[f64]) -> Pose {
    match space {
        TaskSpace::Planar => Pose::planar(v[0], v[1], v[2]),
        TaskSpace::Spatial => Pose::new(rotation_rpy(v[3], v[4], v[5]), Vector3::new(v[0], v[1], v[2])),
    }
}

fn pose_field(c: &mut Check, s: &Section, key: &str, space: TaskSpace, required: bool) -> Option<Pose> {
    let want = if space == TaskSpace::Planar { 3 } else { 6 };
    if !s.has(key) {
        if required {
            c.push(&s.at(key), "nothing", format!("{want} numbers (required): {}", pose_words(space)));
        }
        return None;
    }
    let v = s.numbers(c, key, Rule::Finite)?;
    if v.len() != want {
        c.push(&s.at(key), format!("{} numbers", v.len()), format!("{want} numbers in the {} task: {}", space.name(), pose_words(space)));
        return None;
    }
    Some(pose_from(space, &v))
}

fn pose_words(space: TaskSpace) -> &'static str {
    match space {
        TaskSpace::Planar => "x, y (m), angle (rad)",
        TaskSpace::Spatial => "x, y, z (m), roll, pitch, yaw (rad)",
    }
}

fn per_joint(c: &mut Check, s: &Section, key: &str, n: Option<usize>, default: f64) -> Vec<f64> {
    match s.per_joint(c, key, Rule::Positive) {
        None => vec![default; n.unwrap_or(0)],
        Some(p) => match n {
            Some(n) => p.resolve(n).unwrap_or_else(|| {
                c.push(&s.at(key), p.given_len(), format!("one number or {n} (one per joint)"));
                vec![default; n]
            }),
            None => match p {
                PerJoint::One(x) => vec![x],
                PerJoint::Each(v) => v,
            },
        },
    }
}

impl CooperativeScenario {
    /// Reads and validates a cooperative scenario from TOML text; relative URDF paths are
    /// resolved against `base_dir`.
    ///
    /// # Errors
    ///
    /// [`SimError::Parse`] for text that is not TOML; [`SimError::Invalid`] with every mistake.
    pub fn from_toml_str(text: &str, base_dir: &Path) -> Result<Self, SimError> {
        let table: toml::Table = text.parse().map_err(|e: toml::de::Error| SimError::Parse { path: "<scenario>".into(), reason: e.to_string() })?;
        Self::from_table(&table, base_dir, text)
    }

    /// Reads a cooperative scenario file.
    ///
    /// # Errors
    ///
    /// [`SimError::Io`] for a file that cannot be read; as [`CooperativeScenario::from_toml_str`].
    pub fn from_file(path: impl AsRef<Path>) -> Result<Self, SimError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|e| SimError::Io { path: path.display().to_string(), reason: e.to_string() })?;
        let dir = path.parent().map(Path::to_path_buf).unwrap_or_else(|| PathBuf::from("."));
        Self::from_toml_str(&text, &dir)
    }

    /// Reads and validates a parsed table (see [`CooperativeScenario::from_toml_str`]).
    ///
    /// # Errors
    ///
    /// [`SimError::Invalid`] with every mistake.
    pub fn from_table(table: &toml::Table, base_dir: &Path, text: &str) -> Result<Self, SimError> {
        let mut c = Check::default();
        let filled = fill_defaults(table);
        let s = parse(&mut c, &filled, base_dir, text).map(|mut s| {
            s.source = table.clone();
            s
        });
        match s {
            Some(s) if c.mistakes.is_empty() => {
                // the second pass: every grasp reachable at the trajectory's start
                let mut c2 = Check::default();
                s.check_reach(&mut c2);
                if c2.mistakes.is_empty() {
                    Ok(s)
                } else {
                    Err(SimError::Invalid { mistakes: c2.mistakes })
                }
            }
            _ => Err(SimError::Invalid { mistakes: c.mistakes }),
        }
    }

    /// A copy with fields changed (dotted paths as [`set_field`]; `None` removes a field), read
    /// and validated again.
    ///
    /// # Errors
    ///
    /// [`SimError::Invalid`] with every path that does not resolve, or else every mistake of the
    /// result.
    pub fn with_values(&self, changes: &[(String, Option<toml::Value>)]) -> Result<Self, SimError> {
        let mut table = self.source.clone();
        let mut mistakes = Vec::new();
        for (path, value) in changes {
            if let Err(m) = set_field(&mut table, path, value.clone()) {
                mistakes.push(m);
            }
        }
        if !mistakes.is_empty() {
            return Err(SimError::Invalid { mistakes });
        }
        drop_stale(&mut table);
        let text = toml::to_string(&table).unwrap_or_default();
        Self::from_table(&table, &self.base_dir, &text)
    }

    /// The arms' names, in order.
    pub fn arm_names(&self) -> Vec<String> {
        self.arms.iter().map(|a| a.name.clone()).collect()
    }

    /// The joint sensors (position, velocity) of `[sensor]`, as the single-arm runner builds
    /// them: noise then quantisation on the positions, noise on the velocities, then the delay.
    ///
    /// # Errors
    ///
    /// The sensor models' own checks.
    pub fn joint_sensors(&self) -> Result<(SensorChain, SensorChain), SimError> {
        let sn = &self.sensor;
        let n: usize = self.arms.iter().map(|a| a.model.dof()).sum();
        let mut pos = SensorChain::none();
        if let Some(v) = &sn.noise_std {
            pos.stages.push(Box::new(GaussianNoise::new(v.clone(), 1)?));
        }
        if let Some(v) = &sn.quantisation {
            pos.stages.push(Box::new(Quantisation::new(v.clone())?));
        }
        let mut vel = SensorChain::none();
        if let Some(v) = &sn.velocity_noise_std {
            vel.stages.push(Box::new(GaussianNoise::new(v.clone(), 2)?));
        }
        if sn.delay > 0 {
            pos.stages.push(Box::new(Delay::new(sn.delay, n)));
            vel.stages.push(Box::new(Delay::new(sn.delay, n)));
        }
        Ok((pos, vel))
    }

    /// Whether the controller reads the grasps' force/torque sensors (an internal-force loop).
    pub fn controller_reads_wrenches(&self) -> bool {
        self.controller != "none" && (self.force_gains.0 > 0.0 || self.force_gains.1 > 0.0)
    }

    /// The grasps' force/torque sensors of `[sensor]`: bias, then noise, then the low-pass
    /// filter, read every control period when the controller reads them, else at every logged
    /// instant.
    ///
    /// # Errors
    ///
    /// The sensor models' own checks.
    pub fn wrench_sensor(&self) -> Result<SensorChain, SimError> {
        let sn = &self.sensor;
        let mut chain = SensorChain::none();
        if let Some(b) = &sn.wrench_bias {
            chain.stages.push(Box::new(Bias::new(b.clone())?));
        }
        if let Some(v) = &sn.wrench_noise_std {
            chain.stages.push(Box::new(GaussianNoise::new(v.clone(), 3)?));
        }
        if let Some(w) = &sn.wrench_bandwidth {
            let dt = if self.controller_reads_wrenches() { self.period } else { self.period * self.decimation as f64 };
            chain.stages.push(Box::new(LowPass::new(w.clone(), dt)?));
        }
        Ok(chain)
    }

    fn plant_arms(&self) -> Vec<PlantArm> {
        self.arms.iter().map(|a| PlantArm { name: a.name.clone(), model: a.model.clone(), frame: a.frame, base: a.base, grasp: a.grasp }).collect()
    }

    fn check_reach(&self, c: &mut Check) {
        let (start, _, _) = self.trajectory.evaluate(0.0);
        for (i, a) in self.arms.iter().enumerate() {
            let arm = &self.plant_arms()[i..i + 1];
            let m = self.space.dim();
            if let Err(e) = holding_configuration(self.space, arm, &start, &vec![0.0; m], &[a.posture.clone()]) {
                c.push(&format!("arms[{i}].grasp"), format!("a grasp out of reach of {} at the object's start pose ({e})", a.name), "a grasp the arm reaches from its base (move the base, the object's start or the grasp, or give a posture near a solution)");
            }
        }
    }

    /// The joint positions and velocities holding the object at the desired start.
    ///
    /// # Errors
    ///
    /// An unreachable grasp ([`SimError::BadOption`]).
    pub fn start_state(&self) -> Result<(Vec<f64>, Vec<f64>), SimError> {
        let (start, nu6, _) = self.trajectory.evaluate(0.0);
        let mut nu = vec![0.0; self.space.dim()];
        self.space.select(&nu6, &mut nu);
        let seeds: Vec<Vec<f64>> = self.arms.iter().map(|a| a.posture.clone()).collect();
        holding_configuration(self.space, &self.plant_arms(), &start, &nu, &seeds)
    }

    /// The scenario's plant alone (arms, object, disturbance, Baumgarte).
    ///
    /// # Errors
    ///
    /// The plant builder's errors.
    pub fn plant(&self) -> Result<CooperativePlant, SimError> {
        let n: usize = self.arms.iter().map(|a| a.model.dof()).sum();
        let disturbance: Option<Arc<dyn Disturbance>> = match &self.disturbance {
            Some((c0, amp, freq)) => Some(Arc::new(SinusoidDisturbance::new(c0.clone(), amp.clone(), freq.clone(), vec![0.0; n])?)),
            None => None,
        };
        CooperativePlant::new(CooperativePlantParts {
            space: self.space,
            arms: self.plant_arms(),
            object_parameters: self.object_parameters.clone(),
            gravity: self.gravity,
            baumgarte: self.baumgarte,
            load_shares: self.shares.clone(),
            moment_scale: self.moment_scale,
            disturbance,
        })
    }

    /// The arms as the plant sees them (true models, frames, bases, grasps).
    pub fn plant_arms_public(&self) -> Vec<PlantArm> {
        self.plant_arms()
    }

    /// The simulation of the scenario: the cooperative plant and the controller.
    ///
    /// # Errors
    ///
    /// The builders' errors (parts that do not fit together).
    pub fn build(&self) -> Result<Simulation, SimError> {
        let space = self.space;
        let plant = self.plant()?.with_wrench_sensor(self.wrench_sensor()?, self.seed, self.controller_reads_wrenches());
        let (position_sensor, velocity_sensor) = self.joint_sensors()?;
        let (q0, qd0) = self.start_state()?;
        let controller: Box<dyn LoopController> = if self.controller == "none" {
            Box::new(ZeroTorque::new(q0.clone()))
        } else {
            let law = |p: usize, gamma: f64, start_norm: f64| -> Result<Option<Box<dyn AdaptationLaw>>, SimError> {
                if !self.adapt {
                    return Ok(None);
                }
                let mut g = Gradient::diagonal(&vec![gamma; p])?;
                if let Some((sigma0, m0)) = self.switching_sigma {
                    g = g.with_robust(Robust::new().with_switching_sigma(sigma0, m0 * start_norm.max(1e-12))?)?;
                }
                Ok(Some(Box::new(g)))
            };
            let mut arms = Vec::new();
            for a in &self.arms {
                let model: Arc<dyn Dynamics> = {
                    let mut m = (*a.model).clone();
                    m.gravity = a.base.rot.transpose() * self.gravity;
                    Arc::new(m)
                };
                let theta0: Vec<f64> = model.parameters().iter().map(|v| a.estimate_scale * v).collect();
                let norm = theta0.iter().map(|v| v * v).sum::<f64>().sqrt();
                arms.push(CooperativeArm {
                    name: a.name.clone(),
                    kinematics: ArmKinematics::new(a.model.clone(), a.frame, a.base, space)?,
                    grasp: a.grasp,
                    kd: a.kd.clone(),
                    lambda: a.lambda.clone(),
                    law: law(model.num_parameters(), a.gamma, norm)?,
                    theta0: Some(theta0),
                    posture: a.posture.clone(),
                    null_space_gain: a.null_space_gain,
                    model,
                });
            }
            let theta_o: Vec<f64> = self.object_parameters.iter().map(|v| self.object_estimate_scale * v).collect();
            let norm_o = theta_o.iter().map(|v| v * v).sum::<f64>().sqrt();
            let object = CooperativeObject {
                model: RigidObject::new(space, self.gravity),
                law: law(theta_o.len(), self.object_gamma, norm_o)?,
                theta0: theta_o,
                lambda: self.object_lambda.clone(),
                kd: self.object_kd.clone(),
            };
            Box::new(CooperativeController::new(CooperativeParts {
                space,
                arms,
                object,
                trajectory: self.trajectory.clone(),
                reference: self.reference,
                load_shares: self.shares.clone(),
                moment_scale: self.moment_scale,
                squeeze: self.squeeze,
                internal_force_gain: self.force_gains.0,
                internal_force_integral_gain: self.force_gains.1,
                damping: self.damping,
            })?)
        };
        Ok(Simulation {
            name: self.name.clone(),
            plant: Box::new(plant),
            controller,
            position_sensor,
            velocity_sensor,
            monitors: MonitorConfig { enabled: false, ..Default::default() },
            settings: Settings { duration: self.duration, mode: self.mode, period: self.period, integrator: Integrator::Rk4 { substeps: self.substeps }, decimation: self.decimation, seed: self.seed, ..Default::default() },
            initial_q: Some(q0),
            initial_qd: Some(qd0),
            theta_true: (self.controller != "none").then(|| self.theta_true()),
            progress: None,
        })
    }

    /// The true parameters in the controller's order: every arm's (its model's), then the
    /// object's.
    pub fn theta_true(&self) -> Vec<f64> {
        let mut theta: Vec<f64> = self.arms.iter().flat_map(|a| Dynamics::parameters(a.model.as_ref())).collect();
        theta.extend_from_slice(&self.object_parameters);
        theta
    }

    /// The Lyapunov function and certificate of this scenario's runs: the true arm and object
    /// models, the laws' gains and switching-sigma bounds (`M0 = m0 |a^(0)|` per law, as the
    /// controller has them), the reference variant.
    ///
    /// # Errors
    ///
    /// As [`CooperativeLyapunov::new`] (parts that do not fit: not for a validated scenario).
    pub fn lyapunov(&self) -> Result<CooperativeLyapunov, SimError> {
        let theta = self.theta_true();
        let mut laws = Vec::new();
        if self.adapt && self.controller != "none" {
            let m0_of = |r: std::ops::Range<usize>, scale: f64| self.switching_sigma.map(|(_, m0)| m0 * (scale * r.map(|j| theta[j] * theta[j]).sum::<f64>().sqrt()).max(1e-12));
            let mut off = 0;
            for a in &self.arms {
                let p = Dynamics::num_parameters(a.model.as_ref());
                laws.push(LawTerm { name: a.name.clone(), range: off..off + p, gamma: a.gamma, switching_sigma_m0: m0_of(off..off + p, a.estimate_scale) });
                off += p;
            }
            let p_o = self.object_parameters.len();
            laws.push(LawTerm { name: "object".into(), range: off..off + p_o, gamma: self.object_gamma, switching_sigma_m0: m0_of(off..off + p_o, self.object_estimate_scale) });
        }
        let k_min = self.arms.iter().flat_map(|a| a.kd.iter()).chain(&self.object_kd).copied().fold(f64::INFINITY, f64::min);
        CooperativeLyapunov::new(CooperativeLyapunovParts {
            space: self.space,
            arms: self.arms.iter().map(|a| a.model.clone()).collect(),
            object_parameters: self.object_parameters.clone(),
            laws,
            theta_true: theta,
            reference: self.reference.name().into(),
            zero_torque: self.controller == "none",
            k_min,
            tolerance: 1e-6,
        })
    }

    /// Adds to a run of this scenario (complete or stopped early) what the engine's loop does
    /// not compute: `lyapunov`, the certificate (with the set-up's departures from the theory,
    /// `gaps`: [`Simulation::theory_gaps`] of the built simulation), the cooperative metrics and
    /// the wrench arrays' row shape (see the module documentation).
    pub fn finish(&self, run: &mut crate::Run, gaps: &[String]) {
        let m = self.space.dim();
        let na = self.arms.len();
        for name in ["contact_wrench", "contact_wrench_measured", "internal_wrench", "wrench_desired", "internal_wrench_desired", "reference_mismatch"] {
            if run.log.get(name).is_some_and(|s| s.width == na * m) {
                run.info.array_shapes.insert(name.into(), vec![na, m]);
            }
        }
        if let Ok(l) = self.lyapunov() {
            l.apply(run, gaps);
        }
        run.cooperative_metrics = compute_cooperative_metrics(run, self.metrics_after).ok();
    }

    /// Builds and runs the scenario, and adds its Lyapunov function, certificate, metrics and
    /// array shapes ([`CooperativeScenario::finish`]).
    ///
    /// # Errors
    ///
    /// As [`CooperativeScenario::build`] and [`Simulation::run`].
    pub fn run(&self) -> Result<crate::Run, SimError> {
        let sim = self.build()?;
        let gaps = sim.theory_gaps();
        match sim.run() {
            Ok(mut run) => {
                self.finish(&mut run, &gaps);
                Ok(run)
            }
            Err(mut e) => {
                if let Some(run) = e.partial_run_mut() {
                    self.finish(run, &gaps);
                }
                Err(e)
            }
        }
    }
}

fn arm_model(c: &mut Check, s: &Section, i: usize, space: TaskSpace, gravity: Vector3<f64>, base_dir: &Path) -> Option<(Arc<Model>, usize)> {
    let kind = s.kind::<CoopArmKind>(c, "kind", true)?;
    s.kind_fields(c, "kind", kind, &arm_kind_fields());
    match kind {
        CoopArmKind::PlanarRods => {
            if space != TaskSpace::Planar {
                c.push(&s.at("kind"), "\"planar_rods\"", "an arm that moves in space (kind = \"urdf\"): the task is spatial, and planar and spatial arms do not mix");
            }
            let lengths = s.numbers(c, "lengths", Rule::Positive);
            let masses = s.numbers(c, "masses", Rule::Positive);
            let (l, m) = (lengths?, masses?);
            if l.len() != m.len() || l.is_empty() {
                c.push(&s.at("masses"), format!("{} numbers", m.len()), format!("{} numbers, one per link of lengths", l.len()));
                return None;
            }
            let model = planar_rod_arm(&format!("arm{}", i + 1), &l, &m, gravity).ok()?;
            let frame = model.frame_id("tip").ok()?;
            Some((Arc::new(model), frame))
        }
        CoopArmKind::Urdf => {
            let (Some(path), Some(frame)) = (s.string(c, "urdf"), s.string(c, "frame")) else {
                return None;
            };
            let p = Path::new(&path);
            let p = if p.is_absolute() { p.to_path_buf() } else { base_dir.join(p) };
            match adaptarm_dynamics::urdf::model_from_urdf_file(&p) {
                Ok(mut model) => {
                    model.gravity = gravity;
                    match model.frame_id(&frame) {
                        Ok(id) => Some((Arc::new(model), id)),
                        Err(_) => {
                            let names: Vec<String> = model.frames().iter().map(|f| format!("\"{}\"", f.name)).collect();
                            c.push(&s.at("frame"), format!("\"{frame}\" (not a frame of {})", p.display()), format!("one of the URDF's frames: {}", names.join(", ")));
                            None
                        }
                    }
                }
                Err(e) => {
                    c.push(&s.at("urdf"), format!("\"{path}\" ({e})"), "a readable URDF file (relative paths from the scenario's folder)");
                    None
                }
            }
        }
    }
}

/// The fields of `[[arms]]` that depend on the arm's kind (the registry's lists).
fn arm_kind_fields() -> Vec<&'static str> {
    let mut out: Vec<&'static str> = Vec::new();
    for k in CoopArmKind::ALL {
        for f in k.required().iter().chain(k.optional()) {
            if !out.contains(f) {
                out.push(f);
            }
        }
    }
    out
}

/// `fields` and, when they hold `key` (a kind field of the section, `"reference"`), every field
/// the kinds of `K` use.
fn with_fields_of<K: Kind>(mut fields: Vec<&'static str>, key: &str) -> Vec<&'static str> {
    if fields.contains(&key) {
        for k in K::ALL {
            for f in k.required().iter().chain(k.optional()) {
                if !fields.contains(f) {
                    fields.push(f);
                }
            }
        }
    }
    fields
}

/// Removes from the sections of `table` the fields their kinds do not use that hold another
/// kind's default (what a scenario with every default filled in carries from an earlier kind),
/// so that changing a kind alone stays valid.
fn drop_stale(table: &mut toml::Table) {
    if let Some(toml::Value::Table(t)) = table.get_mut("controller") {
        drop_stale_defaults::<CoopControllerKind>(t, "kind", Some(CoopControllerKind::Za91));
        drop_stale_defaults::<CoopReferenceKind>(t, "reference", Some(CoopReferenceKind::Consistent));
    }
    if let Some(toml::Value::Table(t)) = table.get_mut("adaptation") {
        drop_stale_defaults::<CoopLawKind>(t, "kind", Some(CoopLawKind::Gradient));
    }
    if let Some(toml::Value::Table(o)) = table.get_mut("object") {
        if let Some(toml::Value::Table(t)) = o.get_mut("trajectory") {
            drop_stale_defaults::<ObjectTrajectoryKind>(t, "kind", None);
        }
    }
}

/// `["kind"]` and the fields a kind of the registry uses: a section's allowed fields.
fn kind_and_fields<K: Kind>(kind: K) -> Vec<&'static str> {
    std::iter::once("kind").chain(kind.required().iter().copied()).chain(kind.optional().iter().copied()).collect()
}

fn parse(c: &mut Check, table: &toml::Table, base_dir: &Path, text: &str) -> Option<CooperativeScenario> {
    let top = Section::new("", table);
    top.unknown(c, &TOP);
    let name = top.string(c, "name").unwrap_or_else(|| "cooperative".into());
    let description = top.string(c, "description").unwrap_or_default();
    let duration = top.required_number(c, "duration", Rule::Positive);
    let seed = top.integer(c, "seed", 0).unwrap_or(0) as u64;
    let space = match top.choice(c, "space", &["planar", "spatial"]).as_deref() {
        Some("spatial") => TaskSpace::Spatial,
        _ => TaskSpace::Planar,
    };
    let gravity = match top.numbers(c, "gravity", Rule::Finite) {
        Some(g) if g.len() == 3 => Vector3::new(g[0], g[1], g[2]),
        Some(g) => {
            c.push("gravity", format!("{} numbers", g.len()), "3 numbers (m/s^2, world axes)");
            Vector3::zeros()
        }
        None => match space {
            TaskSpace::Planar => Vector3::new(0.0, -9.81, 0.0),
            TaskSpace::Spatial => Vector3::new(0.0, 0.0, -9.81),
        },
    };
    if space == TaskSpace::Planar && gravity.z != 0.0 {
        c.push("gravity", format!("{:?}", gravity.as_slice()), "gravity in the x-y plane for a planar task (z = 0)");
    }
    // arms
    let mut arms = Vec::new();
    let arm_tables: Vec<&toml::Table> = match table.get("arms") {
        Some(toml::Value::Array(a)) if !a.is_empty() => a
            .iter()
            .enumerate()
            .filter_map(|(i, v)| match v {
                toml::Value::Table(t) => Some(t),
                other => {
                    c.push(&format!("arms[{i}]"), show(other), "a table ([[arms]])");
                    None
                }
            })
            .collect(),
        Some(other) => {
            c.push("arms", show(other), "at least one [[arms]] table");
            Vec::new()
        }
        None => {
            c.push("arms", "nothing", "at least one [[arms]] table (required)");
            Vec::new()
        }
    };
    let paths: Vec<String> = (0..arm_tables.len()).map(|i| format!("arms[{i}]")).collect();
    let mut names = Vec::new();
    for (i, t) in arm_tables.iter().enumerate() {
        let s = Section::new(&paths[i], t);
        let allowed: Vec<&str> = COOP_ARM_FIELDS.iter().copied().chain(arm_kind_fields()).collect();
        s.unknown(c, &allowed);
        let arm_name = s.string(c, "name").unwrap_or_else(|| format!("arm{}", i + 1));
        if names.contains(&arm_name) {
            c.push(&s.at("name"), format!("\"{arm_name}\" (a second time)"), "a name no other arm has");
        }
        names.push(arm_name.clone());
        let model = arm_model(c, &s, i, space, gravity, base_dir);
        let n = model.as_ref().map(|(m, _)| m.dof());
        let base = pose_field(c, &s, "base", space, false).unwrap_or(Pose::IDENTITY);
        let grasp = pose_field(c, &s, "grasp", space, true);
        let posture = match (s.numbers(c, "posture", Rule::Finite), n) {
            (Some(p), Some(n)) if p.len() != n => {
                c.push(&s.at("posture"), format!("{} numbers", p.len()), format!("{n} numbers (one per joint of {arm_name})"));
                None
            }
            (Some(p), _) => Some(p),
            (None, Some(n)) => Some(vec![0.1; n]),
            (None, None) => None,
        };
        let kd = per_joint(c, &s, "kd", n, 5.0);
        let lambda = per_joint(c, &s, "lambda", n, 10.0);
        let estimate_scale = s.number(c, "estimate_scale", Rule::Positive).unwrap_or(1.0);
        let gamma = s.number(c, "gamma", Rule::Positive).unwrap_or(1.0);
        let null_space_gain = s.number(c, "null_space_gain", Rule::NonNegative).unwrap_or(0.0);
        if let (Some((model, frame)), Some(grasp), Some(posture)) = (model, grasp, posture) {
            arms.push(ArmSpec { name: arm_name, model, frame, base, grasp, posture, kd, lambda, estimate_scale, gamma, null_space_gain });
        }
    }
    // object
    let m = space.dim();
    let object_table = top.table(c, "object");
    if object_table.is_none() && !top.has("object") {
        c.push("object", "nothing", "an [object] table (required: mass, inertia, trajectory)");
    }
    let empty = toml::Table::new();
    let o = Section::new("object", object_table.unwrap_or(&empty));
    o.unknown(c, &["mass", "com", "inertia", "estimate_scale", "gamma", "lambda", "kd", "trajectory"]);
    let mass = o.required_number(c, "mass", Rule::Positive);
    let com = match o.numbers(c, "com", Rule::Finite) {
        Some(v) if v.len() == 3 => Vector3::new(v[0], v[1], v[2]),
        Some(v) => {
            c.push(&o.at("com"), format!("{} numbers", v.len()), "3 numbers (m, object frame)");
            Vector3::zeros()
        }
        None => Vector3::zeros(),
    };
    let inertia = match o.numbers(c, "inertia", Rule::NonNegative) {
        Some(v) if v.len() == 3 => Some(Matrix3::from_diagonal(&Vector3::new(v[0], v[1], v[2]))),
        Some(v) => {
            c.push(&o.at("inertia"), format!("{} numbers", v.len()), "3 principal moments (kg m^2) about the centre of mass, object axes");
            None
        }
        None => {
            c.push(&o.at("inertia"), "nothing", "3 principal moments (kg m^2, required)");
            None
        }
    };
    let object_parameters = match (mass, inertia) {
        (Some(mass), Some(i)) => match RigidObject::new(space, gravity).parameters_of(mass, &com, &i) {
            Ok(p) => Some(p),
            Err(e) => {
                c.push(&o.at("inertia"), format!("{:?}", [i[(0, 0)], i[(1, 1)], i[(2, 2)]]), format!("a physical rigid body ({e})"));
                None
            }
        },
        _ => None,
    };
    let object_estimate_scale = o.number(c, "estimate_scale", Rule::Positive).unwrap_or(1.0);
    let object_gamma = o.number(c, "gamma", Rule::Positive).unwrap_or(1.0);
    let object_lambda = per_joint(c, &o, "lambda", Some(m), 10.0);
    let object_kd = per_joint(c, &o, "kd", Some(m), 10.0);
    // object trajectory
    let tr_table = o.table(c, "trajectory");
    if tr_table.is_none() && !o.has("trajectory") {
        c.push("object.trajectory", "nothing", "an [object.trajectory] table (required: kind, start)");
    }
    let tr = Section::new("object.trajectory", tr_table.unwrap_or(&empty));
    let tkind = tr.kind::<ObjectTrajectoryKind>(c, "kind", tr_table.is_some());
    if let Some(k) = tkind {
        tr.unknown(c, &kind_and_fields(k));
    }
    let start = pose_field(c, &tr, "start", space, tr_table.is_some());
    let trajectory: Option<Arc<dyn ObjectTrajectory>> = match tkind {
        Some(ObjectTrajectoryKind::Hold) => start.map(|p| Arc::new(HoldPose::new(p)) as Arc<dyn ObjectTrajectory>),
        Some(ObjectTrajectoryKind::Waypoints) => {
            let start_time = tr.number(c, "start_time", Rule::NonNegative).unwrap_or(0.0);
            let times = tr.numbers(c, "times", Rule::Positive);
            if !tr.has("times") {
                c.push(&tr.at("times"), "nothing", "the waypoints' times (s, increasing; required by kind = \"waypoints\")");
            }
            let want = if space == TaskSpace::Planar { 3 } else { 6 };
            let poses = match tr.matrix(c, "poses", Rule::Finite) {
                Some(rows) if rows.iter().all(|r| r.len() == want) => Some(rows.iter().map(|r| pose_from(space, r)).collect::<Vec<_>>()),
                Some(_) => {
                    c.push(&tr.at("poses"), "rows of another length", format!("one row of {want} numbers per waypoint: {}", pose_words(space)));
                    None
                }
                None => {
                    if !tr.has("poses") {
                        c.push(&tr.at("poses"), "nothing", format!("one row of {want} numbers per waypoint (required by kind = \"waypoints\")"));
                    }
                    None
                }
            };
            match (start, times, poses) {
                (Some(p), Some(t), Some(ps)) => match PoseWaypoints::new(p, start_time, &t, &ps) {
                    Ok(w) => Some(Arc::new(w) as Arc<dyn ObjectTrajectory>),
                    Err(e) => {
                        c.push(&tr.at("times"), e.to_string(), "as many times as poses, increasing after start_time");
                        None
                    }
                },
                _ => None,
            }
        }
        Some(ObjectTrajectoryKind::CircleTilt) => {
            let radius = tr.number(c, "radius", Rule::NonNegative).unwrap_or(0.06);
            let period = tr.number(c, "period", Rule::Positive).unwrap_or(4.0);
            let ramp = tr.number(c, "ramp", Rule::NonNegative).unwrap_or(1.0);
            let tilt = tr.number(c, "tilt", Rule::Finite).unwrap_or(0.0);
            let start_angle = tr.number(c, "start_angle", Rule::Finite).unwrap_or(-std::f64::consts::FRAC_PI_2);
            let axis = |c: &mut Check, key: &str| match tr.numbers(c, key, Rule::Finite) {
                Some(v) if v.len() == 3 && v.iter().any(|x| *x != 0.0) => Vector3::new(v[0], v[1], v[2]),
                Some(v) => {
                    c.push(&tr.at(key), format!("{v:?}"), "3 numbers, not all zero (world axes)");
                    Vector3::z()
                }
                None => Vector3::z(),
            };
            let normal = axis(c, "normal");
            let tilt_axis = axis(c, "tilt_axis");
            if space == TaskSpace::Planar && (normal.x != 0.0 || normal.y != 0.0 || tilt_axis.x != 0.0 || tilt_axis.y != 0.0) {
                c.push(&tr.at("normal"), "an axis out of the z direction", "the z axis for a planar task (the motion stays in the x-y plane)");
            }
            match start {
                Some(p) => match CircleTilt::new(p, normal, radius, start_angle, period, ramp, tilt, tilt_axis) {
                    Ok(t) => Some(Arc::new(t) as Arc<dyn ObjectTrajectory>),
                    Err(e) => {
                        c.push("object.trajectory", e.to_string(), "a valid circle");
                        None
                    }
                },
                None => None,
            }
        }
        None => None,
    };
    // controller
    let ct = top.table(c, "controller").unwrap_or(&empty);
    let cs = Section::new("controller", ct);
    let controller_kind = cs.kind::<CoopControllerKind>(c, "kind", false).unwrap_or(CoopControllerKind::Za91);
    cs.unknown(c, &with_fields_of::<CoopReferenceKind>(kind_and_fields(controller_kind), "reference"));
    let controller = controller_kind.name().to_string();
    let reference_kind = cs.kind::<CoopReferenceKind>(c, "reference", false).unwrap_or(CoopReferenceKind::Consistent);
    cs.kind_fields(c, "reference", reference_kind, &["clik_gain"]);
    let reference = match reference_kind {
        CoopReferenceKind::Joint => ReferenceVariant::Joint { clik_gain: cs.number(c, "clik_gain", Rule::Positive).unwrap_or(20.0) },
        CoopReferenceKind::Consistent => ReferenceVariant::Consistent,
    };
    let damping = cs.number(c, "damping", Rule::NonNegative).unwrap_or(0.0);
    // adaptation
    let at = top.table(c, "adaptation").unwrap_or(&empty);
    let asec = Section::new("adaptation", at);
    let law_kind = asec.kind::<CoopLawKind>(c, "kind", false).unwrap_or(CoopLawKind::Gradient);
    asec.unknown(c, &with_fields_of::<CoopRobustKind>(kind_and_fields(law_kind), "robust"));
    let adapt = law_kind == CoopLawKind::Gradient;
    let robust_kind = asec.kind::<CoopRobustKind>(c, "robust", false).unwrap_or(CoopRobustKind::None);
    if adapt {
        asec.kind_fields(c, "robust", robust_kind, &["sigma0", "m0"]);
    }
    let switching_sigma = match robust_kind {
        CoopRobustKind::SwitchingSigma if adapt => asec.number(c, "sigma0", Rule::Positive).zip(asec.number(c, "m0", Rule::Positive)),
        _ => None,
    };
    // load
    let lt = top.table(c, "load").unwrap_or(&empty);
    let ls = Section::new("load", lt);
    ls.unknown(c, &["shares", "moment_scale", "squeeze", "force_gain", "force_integral_gain"]);
    let na = arm_tables.len();
    let shares = match ls.numbers(c, "shares", Rule::Positive) {
        Some(v) if v.len() == na => v,
        Some(v) => {
            c.push("load.shares", format!("{} numbers", v.len()), format!("{na} numbers > 0, one per arm"));
            vec![1.0; na]
        }
        None => vec![1.0; na],
    };
    let moment_scale = ls.number(c, "moment_scale", Rule::Positive).unwrap_or(0.2);
    let squeeze = ls.number(c, "squeeze", Rule::Finite).unwrap_or(0.0);
    let force_gains = (ls.number(c, "force_gain", Rule::NonNegative).unwrap_or(0.0), ls.number(c, "force_integral_gain", Rule::NonNegative).unwrap_or(0.0));
    // disturbance
    let n_total: usize = arms.iter().map(|a| a.model.dof()).sum();
    let disturbance = match top.table(c, "disturbance") {
        Some(dt) => {
            let ds = Section::new("disturbance", dt);
            ds.unknown(c, &["constant", "amplitude", "frequency"]);
            let constant = per_joint_any(c, &ds, "constant", n_total, Rule::Finite);
            let amplitude = per_joint_any(c, &ds, "amplitude", n_total, Rule::NonNegative);
            let frequency = per_joint_any(c, &ds, "frequency", n_total, Rule::NonNegative);
            Some((constant, amplitude, frequency))
        }
        None => None,
    };
    // plant, sampling, output
    let pt = top.table(c, "plant").unwrap_or(&empty);
    let ps = Section::new("plant", pt);
    ps.unknown(c, &["baumgarte"]);
    let baumgarte = ps.number(c, "baumgarte", Rule::NonNegative).unwrap_or(20.0);
    let st = top.table(c, "sampling").unwrap_or(&empty);
    let ss = Section::new("sampling", st);
    ss.unknown(c, &["mode", "period", "substeps"]);
    let mode = match ss.choice(c, "mode", &["continuous", "sampled"]).as_deref() {
        Some("sampled") => Mode::Sampled,
        _ => Mode::Continuous,
    };
    let period = ss.number(c, "period", Rule::Positive).unwrap_or(1e-3);
    let substeps = ss.integer(c, "substeps", 1).unwrap_or(1) as usize;
    if mode == Mode::Continuous && (force_gains.0 > 0.0 || force_gains.1 > 0.0) {
        c.push("load.force_gain", format!("{} (integral {})", force_gains.0, force_gains.1), "0 in continuous time (the internal-force loop feeds back the measured wrench, which depends on the torque itself): set sampling.mode = \"sampled\"");
    }
    let sensor = match top.table(c, "sensor") {
        Some(t) => parse_sensor(c, &Section::new("sensor", t), n_total, na, m, mode),
        None => CoopSensorSpec::default(),
    };
    let ot = top.table(c, "output").unwrap_or(&empty);
    let os = Section::new("output", ot);
    os.unknown(c, &["decimation", "metrics_after"]);
    let decimation = os.integer(c, "decimation", 1).unwrap_or(1) as usize;
    let metrics_after = os.number(c, "metrics_after", Rule::NonNegative).unwrap_or_else(|| duration.map_or(10.0, |d| (0.5 * d).min(10.0)));
    if arms.len() != arm_tables.len() {
        return None;
    }
    Some(CooperativeScenario {
        name,
        description,
        duration: duration?,
        space,
        gravity,
        arms,
        object_parameters: object_parameters?,
        object_estimate_scale,
        object_gamma,
        object_lambda,
        object_kd,
        trajectory: trajectory?,
        controller,
        reference,
        damping,
        adapt,
        switching_sigma,
        shares,
        moment_scale,
        squeeze,
        force_gains,
        disturbance,
        baumgarte,
        mode,
        period,
        substeps,
        decimation,
        metrics_after,
        text: text.to_string(),
        seed,
        sensor,
        table: table.clone(),
        source: toml::Table::new(),
        base_dir: base_dir.to_path_buf(),
    })
}

/// `[sensor]`: the joint sensors (one number for every joint or one per joint of all arms) and
/// the grasps' force/torque sensors (one number, one per wrench component for every arm, or one
/// per component of every arm, arm after arm); sampled mode only.
fn parse_sensor(c: &mut Check, s: &Section, n: usize, na: usize, m: usize, mode: Mode) -> CoopSensorSpec {
    s.unknown(c, &SENSOR_FIELDS);
    let spec = CoopSensorSpec {
        quantisation: joints(c, s, "quantisation", Rule::Positive, n),
        noise_std: joints(c, s, "noise_std", Rule::NonNegative, n),
        velocity_noise_std: joints(c, s, "velocity_noise_std", Rule::NonNegative, n),
        delay: s.integer(c, "delay", 0).unwrap_or(0) as usize,
        wrench_noise_std: wrenches(c, s, "wrench_noise_std", Rule::NonNegative, na, m),
        wrench_bias: wrenches(c, s, "wrench_bias", Rule::Finite, na, m),
        wrench_bandwidth: wrenches(c, s, "wrench_bandwidth", Rule::Positive, na, m),
    };
    if mode == Mode::Continuous {
        for (key, given) in spec.fields() {
            if given {
                c.push(&s.at(key), "a sensor model", "sensor models only with sampling.mode = \"sampled\" (the controller reads its sensors every period)");
            }
        }
    }
    spec
}

fn joints(c: &mut Check, s: &Section, key: &str, rule: Rule, n: usize) -> Option<Vec<f64>> {
    let p = s.per_joint(c, key, rule)?;
    Some(p.resolve(n).unwrap_or_else(|| {
        c.push(&s.at(key), p.given_len(), format!("one number or {n} (one per joint of all arms, arm after arm)"));
        vec![0.0; n]
    }))
}

fn wrenches(c: &mut Check, s: &Section, key: &str, rule: Rule, na: usize, m: usize) -> Option<Vec<f64>> {
    Some(match s.per_joint(c, key, rule)? {
        PerJoint::One(x) => vec![x; na * m],
        PerJoint::Each(v) if v.len() == m => v.repeat(na),
        PerJoint::Each(v) if v.len() == na * m => v,
        PerJoint::Each(v) => {
            c.push(&s.at(key), format!("{} numbers", v.len()), format!("one number, {m} (one per wrench component, every arm) or {} (arm after arm)", na * m));
            vec![0.0; na * m]
        }
    })
}

/// A per-joint field that may be zero (disturbance levels): one number or one per joint.
fn per_joint_any(c: &mut Check, s: &Section, key: &str, n: usize, rule: Rule) -> Vec<f64> {
    match s.per_joint(c, key, rule) {
        None => vec![0.0; n],
        Some(p) => p.resolve(n).unwrap_or_else(|| {
            c.push(&s.at(key), p.given_len(), format!("one number or {n} (one per joint of all arms)"));
            vec![0.0; n]
        }),
    }
}
