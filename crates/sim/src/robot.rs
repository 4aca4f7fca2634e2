//! Building the arms of a scenario: the plant (true parameters, and after a payload change), the
//! controller's model (standard or base parameterisation, parameters scaled or given), and the
//! true parameters in the model's parameterisation.
//!
//! # Math
//!
//! ```text
//! payload on the last body:  I_n <- I_n + I(m, c, I_c)                  (spatial inertias add)
//! scaled model:              theta_model = s theta_plant                (e.g. s = 1.3: 30 % off)
//! base parameterisation:     theta_b = K theta,  true theta_b = K theta_plant   (K from the model's
//!                            kinematics; the same map for plant and model)
//! ```
//!
//! A URDF robot's parsed model and base-parameter map are reused from earlier runs of the same
//! robot in the process (robot_cache.rs).
//!
//! # References
//!
//! Featherstone 2008, section 2.13 (adding inertias); Gautier 1991 (base parameters).

use std::sync::{Arc, OnceLock};

use adaptarm_dynamics::base_parameters::{BaseParameterArm, BaseParameters};
use adaptarm_dynamics::spatial::SpatialInertia;
use adaptarm_dynamics::{Dynamics, InertiaCheck, Kco89Arm, Model, Pt01Arm};
use nalgebra::{Matrix3, Vector3};

use crate::error::Mistake;
use crate::robot_cache::{self, BaseKey};
use crate::registry::{Parameterisation, RobotKind};
use crate::scenario::Scenario;

/// The arms of a scenario.
#[derive(Clone, Debug)]
pub struct BuiltRobot {
    /// The plant's true dynamics.
    pub plant: Arc<dyn Dynamics>,
    /// The plant after the payload change.
    pub plant_after: Option<Arc<dyn Dynamics>>,
    /// The controller's model.
    pub model: Arc<dyn Dynamics>,
    /// True parameters in the model's parameterisation.
    pub theta_true: Option<Vec<f64>>,
    /// True parameters after the payload change, in the model's parameterisation.
    pub theta_true_after: Option<Vec<f64>>,
    /// For a URDF arm whose model is in standard parameters: the arm's base-parameter set, through
    /// which the metrics read the identifiable part of the estimate (`None` otherwise: the model
    /// is in base parameters already, or a closed-form arm with a minimal set).
    pub identifiable: Option<BaseParameters>,
}

fn mistake(path: &str, given: impl Into<String>, allowed: impl Into<String>) -> Mistake {
    Mistake { path: path.into(), given: given.into(), allowed: allowed.into() }
}

fn fixed<const N: usize>(path: &str, v: &[f64], what: &str) -> Result<[f64; N], Mistake> {
    v.try_into().map_err(|_| mistake(path, format!("{} numbers", v.len()), format!("{N} numbers ({what})")))
}

/// A standard-parameterisation arm of either family, so the model can be re-parameterised.
#[derive(Clone, Debug)]
enum Arm {
    Kco89(Kco89Arm),
    Pt01(Pt01Arm),
    /// (shared: a batch's runs of one robot section clone the pointer, not the tree)
    Tree(Arc<Model>),
}

impl Arm {
    fn dynamics(self) -> Arc<dyn Dynamics> {
        match self {
            Arm::Kco89(a) => Arc::new(a),
            Arm::Pt01(a) => Arc::new(a),
            Arm::Tree(m) => m,
        }
    }

    fn parameters(&self) -> Vec<f64> {
        match self {
            Arm::Kco89(a) => a.theta.to_vec(),
            Arm::Pt01(a) => a.p.to_vec(),
            Arm::Tree(m) => m.parameters(),
        }
    }

    /// The same arm with other standard parameters (lengths checked by the caller).
    fn with_parameters(&self, theta: &[f64]) -> Result<Arm, Mistake> {
        Ok(match self {
            Arm::Kco89(_) => Arm::Kco89(Kco89Arm::new(fixed("model.parameters", theta, "theta1..theta4")?)),
            Arm::Pt01(a) => Arm::Pt01(Pt01Arm::new(fixed("model.parameters", theta, "p1..p3")?, a.link_lengths)),
            Arm::Tree(m) => Arm::Tree(Arc::new(m.with_parameters(theta).map_err(|e| mistake("model.parameters", format!("{} numbers", theta.len()), e.to_string()))?)),
        })
    }
}

/// The plant's arms of a scenario, before its controller's model is made ([`build_robot_from`]):
/// the plant, the plant after a payload change, and for a URDF robot what its base-parameter
/// set is computed from.
#[derive(Clone, Debug)]
pub(crate) struct PlantArms {
    plant: Arm,
    after: Option<Arm>,
    key: Option<BaseKey>,
    /// The true parameters' base values, made by the first run in base parameters built from
    /// these arms or a copy of them, and shared by the others (see [`TrueBase`]).
    true_base: Arc<OnceLock<TrueBase>>,
}

/// The plant's and the payload-changed plant's base values `map theta` for the base set whose
/// map is `map`: the same for every run of one plant whose base set is the robot's cached one
/// (the same `Arc`), so made once per plant, not once per run (two of the four `43 x 70`
/// projections of each short Panda run in a batch).
#[derive(Debug)]
struct TrueBase {
    map: Arc<nalgebra::DMatrix<f64>>,
    plant: Option<Vec<f64>>,
    after: Option<Vec<f64>>,
}

/// The plant's arms of `s` (see [`PlantArms`]).
///
/// # Errors
///
/// As [`build_robot`], for the mistakes of the `[robot]` section and `plant.payload`.
pub(crate) fn plant_arms(s: &Scenario) -> Result<PlantArms, Vec<Mistake>> {
    let r = &s.robot;
    let mut errors = Vec::new();
    let mut key = None;
    let plant = match r.kind {
        RobotKind::Kco89 => match &r.parameters {
            None => Some(Arm::Kco89(Kco89Arm::paper())),
            Some(p) => fixed::<4>("robot.parameters", p, "theta1..theta4 of the KCO89 arm").map(|a| Arm::Kco89(Kco89Arm::new(a))).map_err(|m| errors.push(m)).ok(),
        },
        RobotKind::Pt01 => match &r.parameters {
            None => Some(Arm::Pt01(Pt01Arm::paper())),
            Some(p) => fixed::<3>("robot.parameters", p, "p1..p3 of the PT01 arm").map(|a| Arm::Pt01(Pt01Arm::new(a, Pt01Arm::paper().link_lengths))).map_err(|m| errors.push(m)).ok(),
        },
        RobotKind::Urdf => {
            let path = s.urdf_path().unwrap_or_default();
            // the scenario reader admits only the two names
            let check = r.inertia_check.as_deref().and_then(InertiaCheck::from_name).unwrap_or_default();
            match robot_cache::urdf_model(&path, check) {
                Err(e) => {
                    errors.push(mistake("robot.urdf", format!("\"{}\"", path.display()), format!("a readable, valid URDF file ({e})")));
                    None
                }
                Ok((mut m, text)) => {
                    let positions = r.fixed_positions.as_ref().and_then(|p| p.resolve(r.fixed_joints.len())).unwrap_or_else(|| vec![0.0; r.fixed_joints.len()]);
                    let locked: Vec<(String, f64)> = r.fixed_joints.iter().cloned().zip(positions).collect();
                    if !locked.is_empty() {
                        let pairs: Vec<(&str, f64)> = locked.iter().map(|(j, x)| (j.as_str(), *x)).collect();
                        match m.locked(&pairs) {
                            Ok(reduced) => m = reduced,
                            Err(e) => errors.push(mistake("robot.fixed_joints", format!("{:?}", r.fixed_joints), format!("joints of the URDF's moving joints {:?} ({e})", m.joint_names))),
                        }
                    }
                    if let Some(g) = &r.gravity {
                        if g.len() == 3 {
                            m.gravity = Vector3::new(g[0], g[1], g[2]);
                        }
                    }
                    key = Some(BaseKey { urdf: text.into(), inertia_check: check, locked, gravity: [m.gravity.x, m.gravity.y, m.gravity.z] });
                    Some(Arm::Tree(Arc::new(m)))
                }
            }
        }
    };
    let Some(plant) = plant else {
        return Err(errors);
    };
    let after = match &s.plant.payload {
        None => None,
        Some(pl) => match &plant {
            Arm::Tree(m) => pl.mass.map(|mass| {
                let com = pl.com.as_ref().filter(|c| c.len() == 3).map_or(Vector3::zeros(), |c| Vector3::new(c[0], c[1], c[2]));
                let i_c = pl.inertia.as_ref().filter(|i| i.len() == 6).map_or(Matrix3::zeros(), |i| Matrix3::new(i[0], i[1], i[3], i[1], i[2], i[4], i[3], i[4], i[5]));
                let mut m2 = Model::clone(m);
                if let Some(last) = m2.joints.last_mut() {
                    last.inertia += SpatialInertia::from_com(mass, com, i_c);
                }
                Arm::Tree(Arc::new(m2))
            }),
            other => pl.parameters.as_ref().and_then(|p| other.with_parameters(p).map_err(|mut m| {
                m.path = "plant.payload.parameters".into();
                errors.push(m)
            }).ok()),
        },
    };
    if errors.is_empty() {
        Ok(PlantArms { plant, after, key, true_base: Arc::default() })
    } else {
        Err(errors)
    }
}

/// Whether [`plant_arms`] gives `a` and `b` the same arms: it reads only the `[robot]` section
/// (with the URDF file's path, which `base_dir` resolves) and `plant.payload`, so scenarios
/// equal in those get equal plants (the arms built for one serve the other, as a batch's lane
/// groups use them: one URDF parse per batch, not one per run).
pub(crate) fn same_plant(a: &Scenario, b: &Scenario) -> bool {
    a.robot == b.robot && a.urdf_path() == b.urdf_path() && a.plant.payload == b.plant.payload
}

/// Builds the plant, the plant after a payload change, the controller's model and the true
/// parameters in the model's parameterisation.
///
/// # Errors
///
/// The mistakes found: an unreadable or invalid URDF, unknown fixed joints, parameter lists of
/// the wrong length, a base parameter set that cannot be computed.
pub fn build_robot(s: &Scenario) -> Result<BuiltRobot, Vec<Mistake>> {
    build_robot_from(s, plant_arms(s)?)
}

/// [`build_robot`] of `s` from its plant's arms `arms` (`plant_arms(s)`, or those of a scenario
/// with the same plant, [`same_plant`]): the controller's model from the `[model]` section.
///
/// # Errors
///
/// As [`build_robot`], for the mistakes of the `[model]` section.
pub(crate) fn build_robot_from(s: &Scenario, arms: PlantArms) -> Result<BuiltRobot, Vec<Mistake>> {
    let PlantArms { plant, after, key, true_base } = arms;
    let theta_plant = plant.parameters();
    let theta_after = after.as_ref().map(Arm::parameters);
    let model_theta: Vec<f64> = match &s.model.parameters {
        Some(p) if p.len() == theta_plant.len() => p.clone(),
        Some(_) => theta_plant.clone(),
        None => theta_plant.iter().map(|x| x * s.model.parameter_scale).collect(),
    };
    let model_arm = plant.with_parameters(&model_theta).map_err(|m| vec![m])?;
    let model_std = model_arm.dynamics();
    let mut identifiable = None;
    let (model, theta_true, theta_true_after): (Arc<dyn Dynamics>, _, _) = if s.model.parameterisation == Parameterisation::Base {
        let base = match key {
            // a URDF robot: the set computed for the same robot before, if any
            Some(key) => robot_cache::base_set(model_std.as_ref(), key).and_then(|b| BaseParameterArm::with_base(model_std, b)),
            None => BaseParameterArm::new(model_std),
        }
        .map_err(|e| vec![mistake("model.parameterisation", "\"base\"", format!("a robot whose base parameters can be computed ({e})"))])?;
        // (the base values of the true parameters made before for the same plant and map, else
        // made now and kept for the plant's later runs)
        let (tt, ta) = match true_base.get().filter(|t| Arc::ptr_eq(&t.map, &base.base.map)) {
            Some(t) => (t.plant.clone(), t.after.clone()),
            None => {
                let tt = base.base.project(&theta_plant).ok();
                let ta = theta_after.as_ref().and_then(|t| base.base.project(t).ok());
                let _ = true_base.set(TrueBase { map: base.base.map.clone(), plant: tt.clone(), after: ta.clone() });
                (tt, ta)
            }
        };
        (Arc::new(base), tt, ta)
    } else {
        // the identifiable directions of a URDF arm's standard parameters (the same set the base
        // parameterisation would use; computed once per robot and cached); a set that cannot be
        // computed only leaves the base-parameter metrics out
        identifiable = key.and_then(|key| robot_cache::base_set(model_std.as_ref(), key).ok());
        (model_std, Some(theta_plant), theta_after)
    };
    Ok(BuiltRobot { plant: plant.dynamics(), plant_after: after.map(Arm::dynamics), model, theta_true, theta_true_after, identifiable })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A run in base parameters of the package's demo arm with `parameter_scale = scale`.
    fn demo(scale: f64) -> Scenario {
        let text = format!(
            "duration = 0.01\n[robot]\nkind = \"urdf\"\nurdf = \"demo_arm.urdf\"\n[model]\nparameterisation = \"base\"\nparameter_scale = {scale:?}\n\
             [controller]\nkind = \"slotine_li\"\nlambda = 4.0\nkd = 5\n[adaptation]\nkind = \"gradient\"\ngamma = 0.5\n\
             [trajectory]\nkind = \"sinusoid\"\noffset = 0.1\namplitude = 0.3\nfrequency = 0.5\n"
        );
        Scenario::from_toml_str(&text, std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../../python/adaptarm/data"))).expect("a valid scenario")
    }

    /// Robots built from copies of one plant's arms share the true parameters' base values: the
    /// first build makes them, the later ones (other model parameters) take them, and every
    /// build's `theta_true` has the bits of `map theta` of the plant, as a robot built alone.
    #[test]
    fn copies_of_a_plants_arms_share_the_true_base_values() {
        let (a, b) = (demo(1.3), demo(0.7));
        let arms = plant_arms(&a).expect("the demo arm's plant");
        assert!(arms.true_base.get().is_none());
        let first = build_robot_from(&a, arms.clone()).expect("a robot");
        let made = arms.true_base.get().expect("made by the first build");
        assert_eq!(made.plant, first.theta_true);
        let second = build_robot_from(&b, arms.clone()).expect("a robot");
        let alone = build_robot(&b).expect("a robot");
        let bits = |v: &Option<Vec<f64>>| v.as_ref().map(|v| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>());
        assert!(first.theta_true.is_some());
        assert_eq!(bits(&second.theta_true), bits(&alone.theta_true));
        assert_eq!(bits(&first.theta_true), bits(&alone.theta_true));
        // the models differ (their own base values), the true values do not
        assert_ne!(second.model.parameters(), first.model.parameters());
        assert_eq!(second.model.parameters(), alone.model.parameters());
    }
}
