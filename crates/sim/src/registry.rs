//! The one registry of kinds: every robot, plant engine, controller, adaptation law, leakage,
//! velocity source, trajectory, sampling mode, integrator and parameterisation a scenario can
//! name is a variant of one enum here, with its name, a one-line summary, the fields it requires
//! and the ones it accepts. Scenario validation, the runner's builders (exhaustive `match`es, no fallback), the
//! adaptive flag, the certificate's theory and constants, the Python and command-line lists and
//! the documentation of the scenario format all come from these enums.
//!
//! Adding a controller: write its block in `crates/control` (one file), then add one variant to
//! [`ControllerKind`] here (its line in `kinds!`, its gains' builder arm in
//! [`ControllerKind::build`], its passivity constant in [`ControllerKind::strict_passivity`] and
//! its theory in [`ControllerKind::theory`]); the compiler points at each `match` that needs it.

use std::sync::Arc;

use adaptarm_control::{
    kco89_reference, AdaptationLaw, Composite, ComputedTorque, Controller, DirtyDerivative, Elbow, FilterStart, GainMatrix, Gradient, Kco89Controller, PassivityBased,
    PdGravity, PlanarCircle, ProportionalIntegral, Pt01Controller, Pt01Observer, Quintic, Robust, SadeghHorowitz, Sinusoid, SlotineLi, Table, Trajectory,
    VelocitySource, ViaPoints,
};
use adaptarm_dynamics::Pt01Arm;
use nalgebra::DMatrix;
use serde::Serialize;

use crate::error::SimError;
use crate::passivity::StrictPassivity;
use crate::scenario::{AdaptationSpec, ControllerSpec, ObserverSpec, RobustSpec, Scenario, TrajectorySpec};
use crate::toml_reader::{GainSpec, PerJoint};

/// What every kind enum offers: its scenario field, its variants and, per variant, its name,
/// summary and fields.
pub trait Kind: Copy + Eq + std::fmt::Debug + 'static {
    /// The scenario field that names the kind (`"controller.kind"`).
    const FIELD: &'static str;
    /// Every variant, in the order they are documented.
    const ALL: &'static [Self];
    /// The name used in scenario files.
    fn name(self) -> &'static str;
    /// One line on what it is.
    fn summary(self) -> &'static str;
    /// The fields of its section it requires.
    fn required(self) -> &'static [&'static str];
    /// The fields of its section it accepts besides the required ones.
    fn optional(self) -> &'static [&'static str];

    /// The defaults of its optional fields that have one, as TOML text (`("substeps", "1")`):
    /// validation fills them in, so a scenario written back out states them.
    fn defaults(self) -> &'static [(&'static str, &'static str)];

    /// The variant called `name`.
    fn from_name(name: &str) -> Option<Self> {
        Self::ALL.iter().copied().find(|k| k.name() == name)
    }

    /// Every variant's name.
    fn names() -> Vec<&'static str> {
        Self::ALL.iter().map(|k| k.name()).collect()
    }

    /// `"a", "b" or "c"`-style text for error messages.
    fn allowed() -> String {
        let quoted: Vec<String> = Self::names().iter().map(|n| format!("\"{n}\"")).collect();
        format!("one of {}", quoted.join(", "))
    }

    /// Whether the variant uses field `key` (required or optional).
    fn uses(self, key: &str) -> bool {
        self.required().contains(&key) || self.optional().contains(&key)
    }
}

macro_rules! kinds {
    ($(#[$meta:meta])* pub enum $enum:ident ($field:literal) {
        $( $(#[$vmeta:meta])* $variant:ident = $name:literal, $summary:literal, required [$($req:literal),* $(,)?], optional [$($opt:literal),* $(,)?] $(, defaults [$(($dk:literal, $dv:literal)),* $(,)?])?; )*
    }) => {
        $(#[$meta])*
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
        pub enum $enum {
            $( $(#[$vmeta])* $variant, )*
        }

        impl Kind for $enum {
            const FIELD: &'static str = $field;
            const ALL: &'static [Self] = &[$($enum::$variant),*];
            fn name(self) -> &'static str {
                match self { $($enum::$variant => $name,)* }
            }
            fn summary(self) -> &'static str {
                match self { $($enum::$variant => $summary,)* }
            }
            fn required(self) -> &'static [&'static str] {
                match self { $($enum::$variant => &[$($req),*],)* }
            }
            fn optional(self) -> &'static [&'static str] {
                match self { $($enum::$variant => &[$($opt),*],)* }
            }
            fn defaults(self) -> &'static [(&'static str, &'static str)] {
                match self { $($enum::$variant => &[$($(($dk, $dv)),*)?],)* }
            }
        }

        impl Serialize for $enum {
            fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
                s.serialize_str(self.name())
            }
        }

        impl std::fmt::Display for $enum {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str(self.name())
            }
        }
    };
}

kinds! {
    /// The simulated robot (`robot.kind`).
    pub enum RobotKind ("robot.kind") {
        /// Kelly, Carelli & Ortega 1989's 2-link arm in closed form.
        Kco89 = "kco89", "the closed-form 2-link arm of Kelly, Carelli & Ortega 1989, section 4.4 (absolute angles, horizontal plane)", required [], optional ["parameters"];
        /// Pagilla & Tomizuka 2001's direct-drive arm in closed form.
        Pt01 = "pt01", "the closed-form 2-link direct-drive arm of Pagilla & Tomizuka 2001 (relative angles, horizontal plane)", required [], optional ["parameters"];
        /// Any URDF kinematic tree.
        Urdf = "urdf", "any URDF tree (revolute, continuous, prismatic and fixed joints)", required ["urdf"], optional ["fixed_joints", "fixed_positions", "gravity", "inertia_check"], defaults [("inertia_check", "\"physical\"")];
    }
}

kinds! {
    /// What integrates the plant (`plant.engine`).
    pub enum PlantEngine ("plant.engine") {
        /// adaptarm's own plant (`ArmPlant` under the engine's integrator).
        Adaptarm = "adaptarm", "adaptarm's own plant: the true arm's forward dynamics integrated by sampling.integrator", required [], optional [];
        /// MuJoCo, built and stepped by the Python package.
        Mujoco = "mujoco", "MuJoCo (the Python package mujoco, pip install adaptarm[mujoco]): the arm as an MJCF model (URDF inertias kept exactly), mj_step at sampling.period / substeps, the controller sampled with a zero-order hold; run from Python (adaptarm.simulate, adaptarm run)", required [], optional ["mujoco_integrator"];
    }
}

kinds! {
    /// MuJoCo's integrator for `plant.engine = "mujoco"` (`plant.mujoco_integrator`, MuJoCo's
    /// `opt.integrator`).
    pub enum MujocoIntegrator ("plant.mujoco_integrator") {
        /// mjINT_RK4.
        Rk4 = "rk4", "MuJoCo's classical 4th-order Runge-Kutta (mjINT_RK4): the same scheme as adaptarm's RK4 at the same step (the default here)", required [], optional [];
        /// mjINT_EULER, MuJoCo's own default.
        Euler = "euler", "MuJoCo's default, semi-implicit Euler (mjINT_EULER: velocity first, then position with the new velocity; joint damping implicit)", required [], optional [];
        /// mjINT_IMPLICITFAST.
        Implicitfast = "implicitfast", "MuJoCo's implicit-in-velocity Euler without the Coriolis derivatives (mjINT_IMPLICITFAST)", required [], optional [];
        /// mjINT_IMPLICIT.
        Implicit = "implicit", "MuJoCo's implicit-in-velocity Euler (mjINT_IMPLICIT)", required [], optional [];
    }
}

kinds! {
    /// The controller (`controller.kind`), every one of the KCO89 structure
    /// `tau = Phi(q, q', f1, f2) theta^ - K_D f3`.
    pub enum ControllerKind ("controller.kind") {
        /// Slotine & Li 1987.
        SlotineLi = "slotine_li", "Slotine-Li: f1 = q''_d - Lambda e', f2 = q'_d - Lambda e, f3 = s (adaptive)", required ["lambda", "kd"], optional [];
        /// Sadegh & Horowitz 1990 (KCO89 eq. 3.6).
        SadeghHorowitz = "sadegh_horowitz", "Sadegh-Horowitz (KCO89 eq. 3.6): PID reference acceleration, f2 = int f1 (adaptive)", required ["kv", "kp", "ki", "kd"], optional [];
        /// Kelly, Carelli & Ortega 1989 eqs. 4.1-4.4.
        Kco89 = "kco89", "KCO89 computed torque plus compensation with the filter (p + lambda) v = e'' + K_v e' + K_p e (adaptive)", required ["kv", "kp", "lambda"], optional ["filter_start"], defaults [("filter_start", "\"zero_output\"")];
        /// Computed torque with fixed parameters.
        ComputedTorque = "computed_torque", "computed torque with fixed parameters: f1 = q''_d - K_v e' - K_p e, f2 = q'", required ["kv", "kp"], optional [];
        /// PD plus gravity compensation.
        PdGravity = "pd_gravity", "PD plus gravity compensation with fixed parameters", required ["kp", "kd"], optional [];
        /// Slotine-Li's signals with fixed parameters.
        PassivityBased = "passivity_based", "passivity-based (Slotine-Li signals) with fixed parameters", required ["lambda", "kd"], optional [];
        /// Pagilla & Tomizuka 2001's desired-compensation controller.
        Pt01 = "pt01", "Pagilla-Tomizuka 2001: desired compensation Y_d theta^ with the bounded error e_A (adaptive, position-only)", required ["kv", "kp", "a"], optional ["bounded_error"], defaults [("bounded_error", "true")];
    }
}

kinds! {
    /// The adaptation law (`adaptation.kind`).
    pub enum LawKind ("adaptation.kind") {
        /// Fixed estimates.
        None = "none", "no adaptation: theta^ stays at theta^(0)", required [], optional [];
        /// `theta^' = -Gamma Phi^T v`.
        Gradient = "gradient", "gradient: theta^' = -Gamma Phi^T v", required ["gamma"], optional ["gain_scale", "robust"], defaults [("gain_scale", "\"absolute\"")];
        /// KCO89 eq. 4.5.
        Pi = "pi", "proportional + integral (KCO89 eq. 4.5): theta^ = -K_I int Phi^T v - K Phi^T v + theta^(0)", required ["k_i", "k"], optional ["gain_scale", "robust"], defaults [("gain_scale", "\"absolute\"")];
        /// KCO89 eq. 4.6, Slotine & Li 1987b.
        Composite = "composite", "composite (KCO89 eq. 4.6): theta^' = -P (Phi^T v + W^T eps), P' = -P W^T W P", required ["p0", "omega"], optional ["gain_scale", "forgetting", "p_min", "p_max", "robust"], defaults [("gain_scale", "\"absolute\"")];
    }
}

kinds! {
    /// The leakage of a law's robust modifications (`adaptation.robust.leakage`).
    pub enum LeakageKind ("adaptation.robust.leakage") {
        /// No leakage.
        None = "none", "no leakage", required [], optional [];
        /// Fixed sigma.
        Sigma = "sigma", "fixed sigma-modification: -sigma Gamma (theta^ - theta_0) (Ioannou & Kokotovic 1983)", required ["sigma"], optional ["center"];
        /// Switching sigma.
        SwitchingSigma = "switching_sigma", "switching sigma (Ioannou & Tsakalis 1986; Zribi & Ahmad 1991, Theorem 2): leakage only beyond |theta^ - theta_0| > M0", required ["sigma0", "m0"], optional ["center"];
        /// e-modification.
        EModification = "e_modification", "e-modification: -nu ||v|| Gamma (theta^ - theta_0) (Narendra & Annaswamy 1987)", required ["nu"], optional ["center"];
    }
}

kinds! {
    /// Where the controller's velocity comes from (`observer.kind`).
    pub enum VelocityKind ("observer.kind") {
        /// The measured velocity.
        Measured = "none", "the measured velocity", required [], optional [];
        /// One-step finite differences.
        FiniteDifference = "finite_difference", "one-step finite differences of the measured positions (sampled mode only)", required [], optional [];
        /// A dirty derivative.
        DirtyDerivative = "dirty_derivative", "dirty derivative omega p / (p + omega) of the measured positions", required ["bandwidth"], optional [];
        /// Pagilla & Tomizuka 2001's observer.
        Pt01 = "pt01", "the velocity observer of Pagilla & Tomizuka 2001 (x1^' = x2^ + L1 e, x2^' = q''_d + L2 e)", required ["l1", "l2"], optional ["initial_velocity"], defaults [("initial_velocity", "0.0")];
    }
}

kinds! {
    /// The desired motion (`trajectory.kind`).
    pub enum TrajectoryKind ("trajectory.kind") {
        /// KCO89 section 4.4's reference.
        Kco89 = "kco89", "the KCO89 reference: joint 1 quintic 0 -> 1 rad in 0.5 s, joint 2 at 1.745 rad", required [], optional [];
        /// A quintic rest-to-rest move.
        Quintic = "quintic", "quintic rest-to-rest move from start (at t0) to goal (at t1)", required ["start", "goal", "t1"], optional ["t0"], defaults [("t0", "0.0")];
        /// A cubic spline through via points.
        ViaPoints = "via_points", "a C2 cubic spline through points at times", required ["times", "points"], optional [];
        /// Per-joint sinusoids.
        Sinusoid = "sinusoid", "offset + amplitude sin(2 pi frequency t + phase), per joint", required ["amplitude", "frequency"], optional ["offset", "phase"], defaults [("offset", "0.0"), ("phase", "0.0")];
        /// A table of samples.
        Table = "table", "a table of times and positions (velocities and accelerations optional), interpolated", required ["t", "q"], optional ["qd", "qdd"];
        /// An end-point circle of a planar 2-link arm.
        Circle = "circle", "the end point of a planar 2-link arm runs a circle (inverse kinematics, exact derivatives)", required ["center", "radius"], optional ["link_lengths", "start_angle", "ramp", "cruise_cycles", "cycle_period", "elbow"],
            defaults [("start_angle", "0.0"), ("ramp", "2.0"), ("cruise_cycles", "12.0"), ("cycle_period", "1.0"), ("elbow", "\"down\"")];
    }
}

kinds! {
    /// How the controller runs (`sampling.mode`).
    pub enum ModeKind ("sampling.mode") {
        /// Integrated with the plant.
        Continuous = "continuous", "the controller integrated together with the plant (KCO89's continuous-time case)", required [], optional [];
        /// Every `period` with a zero-order hold.
        Sampled = "sampled", "the controller executed every period with a zero-order hold, its states by forward Euler", required [], optional [];
    }
}

kinds! {
    /// The integrator (`sampling.integrator`).
    pub enum IntegratorKind ("sampling.integrator") {
        /// Classical RK4.
        Rk4 = "rk4", "classical RK4 with substeps equal steps per period", required [], optional ["substeps"], defaults [("substeps", "1")];
        /// Adaptive DOP853.
        Dop853 = "dop853", "adaptive Dormand-Prince 8(5,3), stepping exactly onto each period's end", required [], optional ["rtol", "atol"], defaults [("rtol", "1e-10"), ("atol", "1e-12")];
    }
}

kinds! {
    /// The controller model's parameters (`model.parameterisation`).
    pub enum Parameterisation ("model.parameterisation") {
        /// 10 per body.
        Standard = "standard", "the standard parameters, 10 per body", required [], optional [];
        /// A minimal set.
        Base = "base", "a numerical minimal (base) parameter set; the true values projected onto it", required [], optional [];
    }
}

// ---- cooperative scenarios (several arms carrying one object, cooperative_scenario.rs) --------
//
// The kinds of a cooperative scenario file (`[[arms]]`, `[object]`). Their `FIELD`s are the
// cooperative file's own paths; [`cooperative_registry`] lists them apart from the single-arm
// kinds above, whose fields of the same name (`controller.kind`) take other kinds.

kinds! {
    /// An arm of a cooperative scenario (`arms[i].kind`).
    pub enum CoopArmKind ("arms.kind") {
        /// A planar serial arm of uniform rods.
        PlanarRods = "planar_rods", "a planar serial arm of uniform rods in the x-y plane (revolute joints about z, rod i of lengths[i] m and masses[i] kg), grasping with the frame at its tip; planar tasks only", required ["lengths", "masses"], optional [];
        /// Any URDF tree.
        Urdf = "urdf", "any URDF tree (relative paths from the scenario's folder), grasping with its frame `frame` (a link or fixed-joint frame)", required ["urdf", "frame"], optional [];
    }
}

kinds! {
    /// The cooperative controller (`controller.kind` of a cooperative scenario).
    pub enum CoopControllerKind ("controller.kind") {
        /// Zribi & Ahmad 1991, Theorem 1 (the project's reconstruction).
        Za91 = "za91", "Zribi & Ahmad 1991, Theorem 1 (the project's reconstruction): object Slotine-Li wrench W_d = Y_o a_o^ - K_o s_o split by the load distribution plus the squeeze, arm torques Y_i a_i^ - K_i s_i + J_i^T F_id (adaptive)", required [], optional ["reference", "damping"], defaults [("reference", "\"consistent\""), ("damping", "0.0")];
        /// Zero torque.
        None = "none", "zero torque on every joint (plant checks: the object falls with the arms); za91's fields are accepted and unused, so a file switches with one change", required [], optional ["reference", "damping"];
    }
}

kinds! {
    /// How a cooperative controller makes the arms' reference velocities (`controller.reference`).
    pub enum CoopReferenceKind ("controller.reference") {
        /// `J_i q_ir' = G_i^T nu_r`.
        Consistent = "consistent", "consistent references J_i q_ir' = G_i^T nu_r (a damped pseudo-inverse, redundant arms' null space to their posture): V' = -sum s_i^T K_i s_i - s_o^T K_o s_o exactly", required [], optional [];
        /// ZA91's own variant: joint references from inverse kinematics.
        Joint = "joint", "the paper's variant: q_id from inverse kinematics of the desired grasps (closed-loop IK at clik_gain), q_ir' = q_id' - Lambda_i (q_i - q_id); V' gains a term the certificate reports", required [], optional ["clik_gain"], defaults [("clik_gain", "20.0")];
    }
}

kinds! {
    /// The desired object motion (`object.trajectory.kind`).
    pub enum ObjectTrajectoryKind ("object.trajectory.kind") {
        /// A circle with a tilt.
        CircleTilt = "circle_tilt", "the object's origin on a circle through start (radius, about normal, from start_angle) and a tilt tilt sin(2 pi t / period) about tilt_axis, with a smooth start of ramp s", required ["start"], optional ["radius", "period", "ramp", "tilt", "start_angle", "normal", "tilt_axis"],
            defaults [("radius", "0.06"), ("period", "4.0"), ("ramp", "1.0"), ("tilt", "0.0"), ("start_angle", "-1.5707963267948966"), ("normal", "[0.0, 0.0, 1.0]"), ("tilt_axis", "[0.0, 0.0, 1.0]")];
        /// Hold the start pose.
        Hold = "hold", "hold the object still at start (a non-exciting motion: ZA91 Theorem 2's case)", required ["start"], optional [];
        /// Rest-to-rest moves through poses.
        Waypoints = "waypoints", "rest-to-rest quintic moves from start through poses at times (after start_time)", required ["start", "times", "poses"], optional ["start_time"], defaults [("start_time", "0.0")];
    }
}

kinds! {
    /// The cooperative adaptation law (`adaptation.kind` of a cooperative scenario): one law per
    /// arm and one for the object.
    pub enum CoopLawKind ("adaptation.kind") {
        /// The gradient law.
        Gradient = "gradient", "gradient laws a_i^' = -Gamma_i Y_i^T s_i per arm and a_o^' = -Gamma_o Y_o^T s_o (gains: arms[i].gamma, object.gamma)", required [], optional ["robust"], defaults [("robust", "\"none\"")];
        /// Fixed estimates.
        None = "none", "no adaptation: the estimates stay at estimate_scale times the true parameters", required [], optional [];
    }
}

kinds! {
    /// The robust modification of the cooperative laws (`adaptation.robust`).
    pub enum CoopRobustKind ("adaptation.robust") {
        /// None.
        None = "none", "no modification (the plain gradient law)", required [], optional [];
        /// Switching sigma.
        SwitchingSigma = "switching_sigma", "switching sigma (Zribi & Ahmad 1991, Theorem 2): leakage sigma0 beyond |a^| > M0 per law, M0 = m0 |a^(0)|", required ["sigma0", "m0"], optional [];
    }
}

/// Fields every `[[arms]]` table takes whatever its kind.
pub const COOP_ARM_FIELDS: &[&str] = &["name", "kind", "base", "grasp", "posture", "kd", "lambda", "estimate_scale", "gamma", "null_space_gain"];

/// Every cooperative kind of the registry, one category per field of a cooperative scenario.
pub fn cooperative_registry() -> Vec<KindCategory> {
    vec![
        entries(plain::<CoopArmKind>),
        entries(plain::<CoopControllerKind>),
        entries(plain::<CoopReferenceKind>),
        entries(plain::<ObjectTrajectoryKind>),
        entries(plain::<CoopLawKind>),
        entries(plain::<CoopRobustKind>),
        entries(plain::<ModeKind>),
    ]
}

impl Default for PlantEngine {
    /// adaptarm's own plant.
    fn default() -> Self {
        PlantEngine::Adaptarm
    }
}

/// The registry as data: for every kind enum, its field and its variants with their summaries,
/// fields and flags (`adaptive` for controllers), for the Python and command-line lists and the
/// documentation of the scenario format.
#[derive(Clone, Debug, Serialize)]
pub struct KindEntry {
    /// The name in scenario files.
    pub name: &'static str,
    /// One line on what it is.
    pub summary: &'static str,
    /// Required fields.
    pub required: &'static [&'static str],
    /// Optional fields.
    pub optional: &'static [&'static str],
    /// The defaults validation fills in for optional fields that have one, as TOML text
    /// (`("substeps", "1")`; [`Kind::defaults`]).
    pub defaults: &'static [(&'static str, &'static str)],
    /// Controllers: whether an adaptation law may drive it.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub adaptive: Option<bool>,
    /// Controllers: the theory its certificate applies.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub theory: Option<&'static str>,
    /// Controllers: what each gain is, as a role several kinds share where a gain has the same
    /// meaning and units ([`ControllerKind::gain_roles`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gain_roles: Option<&'static [(&'static str, &'static str)]>,
}

/// One kind enum of the registry.
#[derive(Clone, Debug, Serialize)]
pub struct KindCategory {
    /// The scenario field (`"controller.kind"`).
    pub field: &'static str,
    /// Its variants.
    pub kinds: Vec<KindEntry>,
}

/// What a controller entry adds to the common ones: adaptive flag, theory, gain roles.
type Extra = (Option<bool>, Option<&'static str>, Option<&'static [(&'static str, &'static str)]>);

fn plain<K: Kind>(_: K) -> Extra {
    (None, None, None)
}

fn entries<K: Kind>(extra: impl Fn(K) -> Extra) -> KindCategory {
    KindCategory {
        field: K::FIELD,
        kinds: K::ALL
            .iter()
            .map(|&k| {
                let (adaptive, theory, gain_roles) = extra(k);
                KindEntry { name: k.name(), summary: k.summary(), required: k.required(), optional: k.optional(), defaults: k.defaults(), adaptive, theory, gain_roles }
            })
            .collect(),
    }
}

/// `table` with the defaults of its kind (named at `key`, or `default` when absent) filled in
/// for the fields it does not give; an unknown kind leaves it as it is (validation reports it).
pub fn with_defaults<K: Kind>(table: &toml::Table, key: &str, default: Option<K>) -> toml::Table {
    let kind = match table.get(key) {
        None => default,
        Some(toml::Value::String(name)) => K::from_name(name),
        Some(_) => None,
    };
    let mut out = table.clone();
    if let Some(kind) = kind {
        for (field, text) in kind.defaults() {
            if !out.contains_key(*field) {
                if let Some(v) = default_value(text) {
                    out.insert((*field).to_string(), v);
                }
            }
        }
    }
    out
}

/// A default's TOML text as a value.
fn default_value(text: &str) -> Option<toml::Value> {
    format!("x = {text}").parse::<toml::Table>().ok().and_then(|t| t.get("x").cloned())
}

/// Removes from `table` the fields its kind (named at `key`, or `default`) does not use that hold
/// the value another kind of the same enum fills in as its default: what a scenario written back
/// out carries from an earlier kind, so that changing the kind alone stays valid.
pub fn drop_stale_defaults<K: Kind>(table: &mut toml::Table, key: &str, default: Option<K>) {
    let kind = match table.get(key) {
        None => default,
        Some(toml::Value::String(name)) => K::from_name(name),
        Some(_) => None,
    };
    let Some(kind) = kind else { return };
    let stale: Vec<String> = table
        .iter()
        .filter(|(field, value)| {
            !kind.uses(field) && K::ALL.iter().any(|k| k.defaults().iter().any(|(f, text)| f == field && default_value(text).as_ref() == Some(*value)))
        })
        .map(|(field, _)| field.clone())
        .collect();
    for field in stale {
        table.remove(&field);
    }
}

/// Every kind of the registry, one category per scenario field.
pub fn registry() -> Vec<KindCategory> {
    vec![
        entries(plain::<RobotKind>),
        entries(plain::<PlantEngine>),
        entries(plain::<MujocoIntegrator>),
        entries(|k: ControllerKind| (Some(k.is_adaptive()), Some(k.theory()), Some(k.gain_roles()))),
        entries(plain::<LawKind>),
        entries(plain::<LeakageKind>),
        entries(plain::<VelocityKind>),
        entries(plain::<TrajectoryKind>),
        entries(plain::<ModeKind>),
        entries(plain::<IntegratorKind>),
        entries(plain::<Parameterisation>),
    ]
}

// ---- builders --------------------------------------------------------------------------------

/// The per-joint values of an optional field, or `default` for every joint.
pub(crate) fn each(v: &Option<PerJoint>, n: usize, default: f64) -> Vec<f64> {
    v.as_ref().and_then(|x| x.resolve(n)).unwrap_or_else(|| vec![default; n])
}

pub(crate) fn gain_matrix(name: &str, g: &GainSpec, p: usize) -> Result<GainMatrix, SimError> {
    Ok(match g {
        GainSpec::Scalar(x) => GainMatrix::scalar(name, *x, p)?,
        GainSpec::Diagonal(d) => GainMatrix::diagonal(name, d)?,
        GainSpec::Full(m) => GainMatrix::full(name, DMatrix::from_fn(m.len(), m.len(), |i, j| m[i][j]))?,
    })
}

/// `G_jk scale_j scale_k`: the gain in the form it is given when the scale is all ones, else a
/// diagonal (scalar, diagonal) or a full matrix.
pub(crate) fn scaled_gain(g: &GainSpec, scale: &[f64]) -> GainSpec {
    if scale.iter().all(|s| *s == 1.0) {
        return g.clone();
    }
    match g {
        GainSpec::Scalar(x) => GainSpec::Diagonal(scale.iter().map(|s| x * s * s).collect()),
        GainSpec::Diagonal(d) => GainSpec::Diagonal(d.iter().zip(scale).map(|(x, s)| x * s * s).collect()),
        GainSpec::Full(rows) => GainSpec::Full(rows.iter().enumerate().map(|(j, r)| r.iter().enumerate().map(|(k, x)| x * scale[j] * scale[k]).collect()).collect()),
    }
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

/// A required gain of a validated section (validation reports it missing, so this is reached
/// only through a hand-made spec).
fn required<'a, T>(value: &'a Option<T>, field: &str) -> Result<&'a T, SimError> {
    value.as_ref().ok_or_else(|| SimError::BadOption { name: field.into(), value: "nothing".into(), allowed: "a value (required by its kind)".into() })
}

impl ControllerKind {
    /// Whether an adaptation law may drive it (its `v` is a passivity output).
    pub fn is_adaptive(self) -> bool {
        match self {
            ControllerKind::SlotineLi | ControllerKind::SadeghHorowitz | ControllerKind::Kco89 | ControllerKind::Pt01 => true,
            ControllerKind::ComputedTorque | ControllerKind::PdGravity | ControllerKind::PassivityBased => false,
        }
    }

    /// What each of its gains is, as a role shared by every kind where a gain has the same meaning
    /// and units (`e = q - q_d`, `s = e' + Lambda e`): `Lambda` (1/s, the sliding surface,
    /// `q'_r = q'_d - Lambda e`), `K_D` (N m s, the feedback on `s` or on KCO89's `v`), `K_v` and
    /// `K_p` (1/s, 1/s^2: `f1 = q''_d - K_v e' - K_p e - ...`), `K_i` (1/s^3, Sadegh-Horowitz's
    /// integral), `D_tau` (N m s, a damping torque per velocity error), and `<kind>.<gain>` for a
    /// gain no other kind has. Comparisons give gains of one role the same value.
    pub fn gain_roles(self) -> &'static [(&'static str, &'static str)] {
        match self {
            ControllerKind::SlotineLi | ControllerKind::PassivityBased => &[("lambda", "Lambda"), ("kd", "K_D")],
            ControllerKind::SadeghHorowitz => &[("kv", "K_v"), ("kp", "K_p"), ("ki", "K_i"), ("kd", "K_D")],
            ControllerKind::Kco89 => &[("kv", "K_v"), ("kp", "K_p"), ("lambda", "kco89.lambda")],
            ControllerKind::ComputedTorque => &[("kv", "K_v"), ("kp", "K_p")],
            ControllerKind::PdGravity => &[("kp", "pd_gravity.kp"), ("kd", "D_tau")],
            ControllerKind::Pt01 => &[("kv", "D_tau"), ("kp", "pt01.kp"), ("a", "pt01.a")],
        }
    }

    /// The theory the run's certificate applies to this controller, in words.
    pub fn theory(self) -> &'static str {
        match self {
            ControllerKind::SlotineLi => {
                "KCO89 Theorem 3 with the Slotine-Li error system H s' + C s + K_D s = Phi theta~ (KCO89 Remark 3): H2 output strictly passive with mu2 = min K_D"
            }
            ControllerKind::SadeghHorowitz => "KCO89 Theorem 3 with the Sadegh-Horowitz error system (KCO89 eq. 3.6): H2 output strictly passive with mu2 = min K_D",
            ControllerKind::Kco89 => "KCO89 Theorem 3 with Proposition 5: H (v' + lambda v) + C v = Phi theta~, H2 output strictly passive with mu2 = lambda alpha",
            ControllerKind::ComputedTorque => "no passivity claim: computed torque with fixed parameters (the error dynamics are linear only with exact parameters)",
            ControllerKind::PdGravity => "no passivity claim: PD plus gravity with fixed parameters (Takegaki & Arimoto 1981: stable set points, not tracking)",
            ControllerKind::PassivityBased => {
                "fixed-parameter Slotine-Li: H s' + C s + K_D s = Phi theta~ with a constant theta~, so H2 is output strictly passive (mu2 = min K_D) but no law closes the loop"
            }
            ControllerKind::Pt01 => "Pagilla & Tomizuka 2001 (desired compensation with a velocity observer): KCO89's H1/H2 inequalities are not its theorem; the numbers are reported, not promised",
        }
    }

    /// The strict-passivity constant of its `H2` block.
    pub fn strict_passivity(self, c: &ControllerSpec, n: usize) -> StrictPassivity {
        let min = |v: &[f64]| v.iter().copied().fold(f64::INFINITY, f64::min);
        match self {
            ControllerKind::SlotineLi | ControllerKind::SadeghHorowitz => StrictPassivity::Damping { k_d_min: min(&each(&c.kd, n, 0.0)) },
            ControllerKind::Kco89 => StrictPassivity::FilterPole { lambda: kco89_lambda(c) },
            ControllerKind::ComputedTorque | ControllerKind::PdGravity | ControllerKind::PassivityBased | ControllerKind::Pt01 => StrictPassivity::Unknown,
        }
    }

    /// The controller of a validated `[controller]` section for `n` joints.
    ///
    /// # Errors
    ///
    /// [`SimError::Control`] for gains the block refuses.
    pub fn build(self, c: &ControllerSpec, n: usize) -> Result<Arc<dyn Controller>, SimError> {
        let g = |v: &Option<PerJoint>| each(v, n, 0.0);
        Ok(match self {
            ControllerKind::SlotineLi => Arc::new(SlotineLi::new(&g(&c.lambda), &g(&c.kd))?),
            ControllerKind::SadeghHorowitz => Arc::new(SadeghHorowitz::new(&g(&c.kv), &g(&c.kp), &g(&c.ki), &g(&c.kd))?),
            ControllerKind::Kco89 => {
                let start = match c.filter_start.as_deref() {
                    None | Some("zero_output") => FilterStart::ZeroOutput,
                    Some("zero_state") => FilterStart::ZeroState,
                    Some(other) => return Err(SimError::BadOption { name: "controller.filter_start".into(), value: format!("\"{other}\""), allowed: "\"zero_output\" or \"zero_state\"".into() }),
                };
                Arc::new(Kco89Controller::new(&g(&c.kv), &g(&c.kp), kco89_lambda(c))?.with_filter_start(start))
            }
            ControllerKind::ComputedTorque => Arc::new(ComputedTorque::new(&g(&c.kv), &g(&c.kp))?),
            ControllerKind::PdGravity => Arc::new(PdGravity::new(&g(&c.kp), &g(&c.kd))?),
            ControllerKind::PassivityBased => Arc::new(PassivityBased::new(&g(&c.lambda), &g(&c.kd))?),
            ControllerKind::Pt01 => {
                let ctrl = Pt01Controller::new(&g(&c.kv), &g(&c.kp), *required(&c.a, "controller.a")?)?;
                Arc::new(if c.bounded_error == Some(false) { ctrl.with_unbounded_error() } else { ctrl })
            }
        })
    }
}

/// The KCO89 filter pole: one number (validation refuses a list for this kind).
pub(crate) fn kco89_lambda(c: &ControllerSpec) -> f64 {
    match &c.lambda {
        Some(PerJoint::One(x)) => *x,
        Some(PerJoint::Each(v)) => v.first().copied().unwrap_or(0.0),
        None => 0.0,
    }
}

impl LeakageKind {
    /// `r` with this leakage and the section's constants.
    ///
    /// # Errors
    ///
    /// [`SimError::Control`] for constants the modification refuses.
    pub fn apply(self, r: Robust, spec: &RobustSpec) -> Result<Robust, SimError> {
        Ok(match self {
            LeakageKind::None => r,
            LeakageKind::Sigma => r.with_sigma(*required(&spec.sigma, "adaptation.robust.sigma")?)?,
            LeakageKind::SwitchingSigma => r.with_switching_sigma(*required(&spec.sigma0, "adaptation.robust.sigma0")?, *required(&spec.m0, "adaptation.robust.m0")?)?,
            LeakageKind::EModification => r.with_e_modification(*required(&spec.nu, "adaptation.robust.nu")?)?,
        })
    }
}

/// The robust modifications of a validated `[adaptation.robust]` section for `p` parameters.
///
/// # Errors
///
/// [`SimError::Control`] for constants the modifications refuse.
pub fn robust(spec: Option<&RobustSpec>, p: usize) -> Result<Robust, SimError> {
    let mut r = Robust::new();
    if let Some(spec) = spec {
        r = spec.leakage.apply(r, spec)?;
        if spec.center.is_some() {
            r = r.with_leakage_center(&each(&spec.center, p, 0.0))?;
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

/// A law (or none) and the `Gamma^-1` of its Lyapunov function where the theory gives one.
pub type LawAndGain = (Option<Box<dyn AdaptationLaw>>, Option<Vec<f64>>);

impl LawKind {
    /// The law of a validated `[adaptation]` section for `n` joints and `p` parameters, and the
    /// `Gamma^-1` of its Lyapunov function (gradient law without leakage or dead zone, whose H1
    /// passivity constant `beta1` the theory gives).
    ///
    /// # Errors
    ///
    /// [`SimError::Control`] for gains the law refuses.
    ///
    /// `scale` multiplies the gains entry by entry (`G_jk scale_j scale_k`): ones for
    /// `gain_scale = "absolute"`, each parameter's size for `"relative"`
    /// ([`crate::advice::relative_gain_scale`]).
    pub fn build(self, a: &AdaptationSpec, n: usize, p: usize, scale: &[f64]) -> Result<LawAndGain, SimError> {
        let r = robust(a.robust.as_ref(), p)?;
        let scaled = |g: &GainSpec| scaled_gain(g, scale);
        // the passivity constant beta1 holds with projection but not with leakage or a dead zone
        let keeps_passivity = a.robust.as_ref().is_none_or(|x| x.leakage == LeakageKind::None && x.dead_zone.is_none());
        Ok(match self {
            LawKind::None => (None, None),
            LawKind::Gradient => {
                let gamma = scaled(required(&a.gamma, "adaptation.gamma")?);
                let law = Gradient::new(gain_matrix("gamma", &gamma, p)?).with_robust(r)?;
                (Some(Box::new(law)), keeps_passivity.then(|| gain_inverse(&gamma, p)).flatten())
            }
            LawKind::Pi => {
                let law = ProportionalIntegral::new(gain_matrix("k_i", &scaled(required(&a.k_i, "adaptation.k_i")?), p)?, gain_matrix("k", &scaled(required(&a.k, "adaptation.k")?), p)?)?.with_robust(r)?;
                (Some(Box::new(law)), None)
            }
            LawKind::Composite => {
                let mut law = Composite::new(n, gain_matrix("p0", &scaled(required(&a.p0, "adaptation.p0")?), p)?, *required(&a.omega, "adaptation.omega")?)?;
                if let Some(f) = a.forgetting {
                    law = law.with_forgetting(f)?;
                }
                if a.p_min.is_some() || a.p_max.is_some() {
                    law = law.with_p_bounds(a.p_min.unwrap_or(0.0), a.p_max.unwrap_or(f64::INFINITY))?;
                }
                (Some(Box::new(law.with_robust(r)?)), None)
            }
        })
    }
}

impl VelocityKind {
    /// The velocity source of a validated `[observer]` section for `n` joints.
    ///
    /// # Errors
    ///
    /// [`SimError::Control`] for gains the observer refuses.
    pub fn build(self, o: &ObserverSpec, n: usize) -> Result<VelocitySource, SimError> {
        Ok(match self {
            VelocityKind::Measured => VelocitySource::Measured,
            VelocityKind::FiniteDifference => VelocitySource::FiniteDifference,
            VelocityKind::DirtyDerivative => VelocitySource::Observer(Box::new(DirtyDerivative::new(&each(&o.bandwidth, n, 1.0))?)),
            VelocityKind::Pt01 => {
                let obs = Pt01Observer::new(&each(&o.l1, n, 1.0), &each(&o.l2, n, 1.0))?;
                let obs = match &o.initial_velocity {
                    Some(x2) => obs.with_initial_velocity(&each(&Some(x2.clone()), n, 0.0))?,
                    None => obs,
                };
                VelocitySource::Observer(Box::new(obs))
            }
        })
    }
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
/// [`adaptarm_control::ControlError::BadOption`] for a circle the arm cannot run (see
/// [`PlanarCircle::new`]).
pub fn circle_trajectory(t: &TrajectorySpec) -> Result<PlanarCircle, adaptarm_control::ControlError> {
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

impl TrajectoryKind {
    /// The trajectory of a validated `[trajectory]` section for `n` joints.
    ///
    /// # Errors
    ///
    /// [`SimError::Control`] for a motion the block refuses.
    pub fn build(self, t: &TrajectorySpec, n: usize) -> Result<Arc<dyn Trajectory>, SimError> {
        Ok(match self {
            TrajectoryKind::Kco89 => Arc::new(kco89_reference()),
            TrajectoryKind::Circle => Arc::new(circle_trajectory(t)?),
            TrajectoryKind::Quintic => Arc::new(Quintic::new(&each(&t.start, n, 0.0), &each(&t.goal, n, 0.0), t.t0.unwrap_or(0.0), *required(&t.t1, "trajectory.t1")?)?),
            TrajectoryKind::ViaPoints => Arc::new(ViaPoints::new(required(&t.times, "trajectory.times")?, &rows(required(&t.points, "trajectory.points")?))?),
            TrajectoryKind::Sinusoid => Arc::new(Sinusoid::new(&each(&t.offset, n, 0.0), &each(&t.amplitude, n, 0.0), &each(&t.frequency, n, 0.0), &each(&t.phase, n, 0.0))?),
            TrajectoryKind::Table => {
                let qd = t.qd.as_deref().map(rows);
                let qdd = t.qdd.as_deref().map(rows);
                Arc::new(Table::new(required(&t.t, "trajectory.t")?, &rows(required(&t.q, "trajectory.q")?), qd.as_ref(), qdd.as_ref())?)
            }
        })
    }
}

/// The trajectory of a scenario ([`TrajectoryKind::build`] of its `[trajectory]` section).
///
/// # Errors
///
/// As [`TrajectoryKind::build`].
pub fn scenario_trajectory(s: &Scenario, n: usize) -> Result<Arc<dyn Trajectory>, SimError> {
    s.trajectory.kind.build(&s.trajectory, n)
}
