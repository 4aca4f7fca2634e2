//! Forward dynamics by the articulated-body algorithm (`Dynamics::forward_dynamics` of a `Model`)
//! against the inertia-matrix method (`Model::forward_dynamics_crba`: CRBA, RNEA, Cholesky) and
//! against inverse dynamics, on the Panda, UR5 and Baxter of example-robot-data (where installed),
//! on hand-written URDFs with prismatic and continuous joints and on random trees, each with and
//! without rotor inertia and friction.

mod common;

use adaptarm_dynamics::base_parameters::SplitMix64;
use adaptarm_dynamics::urdf::{model_from_urdf_file, model_from_urdf_str};
use adaptarm_dynamics::{Dynamics, DynamicsError, Model};
use common::{random_tree, random_vec};

/// The robots of example-robot-data the Python tests compare with Pinocchio, plus the Panda with
/// its fingers locked (the benchmark's arm). Empty, with a note, where the package is not installed.
fn example_robot_data_arms() -> Vec<(String, Model)> {
    let Some(dir) = adaptarm_testkit::example_robot_data_dir() else {
        eprintln!("example-robot-data not found (set ADAPTARM_ROBOTS_DIR): only built-in and hand-written models are checked");
        return Vec::new();
    };
    let mut arms = Vec::new();
    for rel in ["panda_description/urdf/panda.urdf", "ur_description/urdf/ur5_robot.urdf", "baxter_description/urdf/baxter.urdf"] {
        let model = model_from_urdf_file(dir.join(rel)).unwrap_or_else(|e| panic!("{rel}: {e}"));
        arms.push((rel.to_string(), model));
    }
    let panda = arms[0].1.locked(&[("panda_finger_joint1", 0.0), ("panda_finger_joint2", 0.0)]).unwrap();
    arms.push(("panda, fingers locked".into(), panda));
    arms
}

/// A branched arm written by hand: a continuous joint, a prismatic slide with a general axis, a
/// revolute joint about a general axis behind a fixed joint, and two prismatic fingers.
const HAND_WRITTEN: &str = r#"<robot name="hand_written">
  <link name="world"/>
  <link name="base"><inertial><origin xyz="0 0 0.1"/><mass value="4"/><inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.05"/></inertial></link>
  <link name="turret"><inertial><origin xyz="0.05 0 0.1" rpy="0.1 0.2 0.3"/><mass value="2"/><inertia ixx="0.03" ixy="0.001" ixz="0" iyy="0.02" iyz="0.002" izz="0.025"/></inertial></link>
  <link name="slide"><inertial><origin xyz="0 0.1 0"/><mass value="1.2"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.015"/></inertial></link>
  <link name="bracket"><inertial><origin xyz="0.02 0 0.01"/><mass value="0.3"/><inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial></link>
  <link name="forearm"><inertial><origin xyz="0.2 0.01 0" rpy="0.3 -0.2 0.1"/><mass value="1.5"/><inertia ixx="0.005" ixy="0" ixz="0.001" iyy="0.04" iyz="0" izz="0.04"/></inertial></link>
  <link name="finger_a"><inertial><origin xyz="0 0.01 0"/><mass value="0.1"/><inertia ixx="0.0001" ixy="0" ixz="0" iyy="0.0001" iyz="0" izz="0.0001"/></inertial></link>
  <link name="finger_b"><inertial><origin xyz="0 -0.01 0"/><mass value="0.1"/><inertia ixx="0.0001" ixy="0" ixz="0" iyy="0.0001" iyz="0" izz="0.0001"/></inertial></link>
  <link name="mast"><inertial><origin xyz="0 0 0.2"/><mass value="0.8"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.002"/></inertial></link>
  <joint name="fix_base" type="fixed"><parent link="world"/><child link="base"/><origin xyz="0 0 0.05"/></joint>
  <joint name="yaw" type="continuous"><parent link="base"/><child link="turret"/><origin xyz="0 0 0.2"/><axis xyz="0 0 1"/></joint>
  <joint name="reach" type="prismatic"><parent link="turret"/><child link="slide"/><origin xyz="0.1 0 0.3" rpy="0 0.4 0"/><axis xyz="1 1 0"/><limit lower="-0.2" upper="0.3" effort="100" velocity="1"/></joint>
  <joint name="fix_bracket" type="fixed"><parent link="slide"/><child link="bracket"/><origin xyz="0 0.2 0" rpy="0.5 0 -0.3"/></joint>
  <joint name="elbow" type="revolute"><parent link="bracket"/><child link="forearm"/><origin xyz="0.05 0 0"/><axis xyz="0.3 -1 0.2"/><limit lower="-2" upper="2" effort="50" velocity="2"/></joint>
  <joint name="finger_a" type="prismatic"><parent link="forearm"/><child link="finger_a"/><origin xyz="0.4 0.02 0"/><axis xyz="0 1 0"/><limit lower="0" upper="0.04" effort="20" velocity="0.2"/></joint>
  <joint name="finger_b" type="prismatic"><parent link="forearm"/><child link="finger_b"/><origin xyz="0.4 -0.02 0"/><axis xyz="0 -1 0"/><limit lower="0" upper="0.04" effort="20" velocity="0.2"/></joint>
  <joint name="mast" type="revolute"><parent link="turret"/><child link="mast"/><origin xyz="-0.1 0 0.3"/><axis xyz="1 0 0"/><limit lower="-1" upper="1" effort="10" velocity="1"/></joint>
</robot>"#;

/// Every model of the checks, each as it is and with rotor inertia and friction.
fn models() -> Vec<(String, Model)> {
    let mut base = example_robot_data_arms();
    base.push(("hand-written".into(), model_from_urdf_str(HAND_WRITTEN).unwrap()));
    for seed in 0..8 {
        base.push((format!("random tree {seed}"), random_tree(2 + seed as usize, 500 + seed)));
    }
    let mut rng = SplitMix64::new(17);
    let mut all = Vec::new();
    for (name, model) in base {
        let n = model.dof();
        let mut extra = model.clone();
        extra.set_rotor_inertia(&random_vec(&mut rng, n, 0.2).iter().map(|x| x.abs()).collect::<Vec<_>>()).unwrap();
        let viscous: Vec<f64> = random_vec(&mut rng, n, 0.5).iter().map(|x| x.abs()).collect();
        let coulomb: Vec<f64> = random_vec(&mut rng, n, 0.5).iter().map(|x| x.abs()).collect();
        extra.set_friction(&viscous, &coulomb).unwrap();
        all.push((name.clone(), model));
        all.push((format!("{name} with rotor inertia and friction"), extra));
    }
    all
}

fn max_abs(x: &[f64]) -> f64 {
    x.iter().fold(0.0f64, |a, b| a.max(b.abs()))
}

fn max_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max)
}

#[test]
fn aba_equals_crba_and_cholesky() {
    let models = models();
    // the hand-written URDF keeps its six moving joints (the fixed ones merged)
    let hand = &models.iter().find(|(name, _)| name == "hand-written").unwrap().1;
    assert_eq!(hand.dof(), 6);
    let mut differ = 0;
    for (name, model) in &models {
        let n = model.dof();
        let mut ws = model.workspace();
        let mut rng = SplitMix64::new(3);
        let (mut aba, mut crba) = (vec![0.0; n], vec![0.0; n]);
        for _ in 0..10 {
            let q = random_vec(&mut rng, n, 3.0);
            let qd = random_vec(&mut rng, n, 2.0);
            let tau = random_vec(&mut rng, n, 10.0);
            model.forward_dynamics(&mut ws, &q, &qd, &tau, &mut aba).unwrap();
            model.forward_dynamics_crba(&mut ws, &q, &qd, &tau, &mut crba).unwrap();
            let err = max_diff(&aba, &crba) / max_abs(&crba).max(1.0);
            assert!(err < 1e-12, "{name}: ABA vs CRBA + Cholesky, relative difference {err:e}");
            differ += (aba != crba) as usize;
        }
    }
    // two computations that round differently, not one result read twice
    assert!(differ > models.len(), "ABA and CRBA + Cholesky agree bit for bit in all but {differ} states");
}

#[test]
fn inverse_dynamics_of_aba_gives_back_the_torque() {
    for (name, model) in &models() {
        let n = model.dof();
        let mut ws = model.workspace();
        let mut rng = SplitMix64::new(8);
        let (mut qdd, mut tau_back) = (vec![0.0; n], vec![0.0; n]);
        for _ in 0..10 {
            let q = random_vec(&mut rng, n, 3.0);
            let qd = random_vec(&mut rng, n, 2.0);
            let tau = random_vec(&mut rng, n, 10.0);
            model.forward_dynamics(&mut ws, &q, &qd, &tau, &mut qdd).unwrap();
            model.rnea(&mut ws, &q, &qd, &qdd, &mut tau_back).unwrap();
            let err = max_diff(&tau_back, &tau) / max_abs(&tau).max(1.0);
            assert!(err < 1e-10, "{name}: RNEA(q, q', ABA(q, q', tau)) - tau, relative {err:e}");
        }
    }
}

#[test]
fn gravity_alone_gives_free_fall_accelerations() {
    // tau = G(q) + F(0) holds the arm still: q'' = 0 with q' = 0
    for (name, model) in &models() {
        let n = model.dof();
        let mut ws = model.workspace();
        let mut rng = SplitMix64::new(21);
        let q = random_vec(&mut rng, n, 3.0);
        let zero = vec![0.0; n];
        let (mut g, mut qdd) = (vec![0.0; n], vec![0.0; n]);
        model.gravity(&mut ws, &q, &mut g).unwrap();
        model.forward_dynamics(&mut ws, &q, &zero, &g, &mut qdd).unwrap();
        assert!(max_abs(&qdd) < 1e-9, "{name}: holding torque leaves q'' = {qdd:?}");
        // and without it the arm falls: q'' = -H^-1 G, the same both ways
        let mut crba = vec![0.0; n];
        model.forward_dynamics(&mut ws, &q, &zero, &zero, &mut qdd).unwrap();
        model.forward_dynamics_crba(&mut ws, &q, &zero, &zero, &mut crba).unwrap();
        assert!(max_diff(&qdd, &crba) <= 1e-12 * max_abs(&crba).max(1.0), "{name}: free fall");
    }
}

#[test]
fn non_positive_articulated_inertia_is_a_singular_mass_matrix() {
    // a chain whose last body has a negative moment about its joint axis: D_{n-1} = that moment
    let model = random_tree(3, 9);
    let mut theta = model.parameters();
    let last = model.dof() - 1;
    let moment = -0.25;
    // set the leaf's inertia about its joint axis (a unit vector a) to `moment`: I_o -> I_o + k a a^T
    let joint = &model.joints[last];
    let a = joint.axis;
    let s = joint.motion_subspace();
    let current = s.dot(&joint.inertia.mul_motion(&s));
    let k = moment - current;
    let block = &mut theta[10 * last..10 * last + 10];
    if joint.kind == adaptarm_dynamics::JointKind::Revolute {
        // [m, mcx, mcy, mcz, Ixx, Ixy, Iyy, Ixz, Iyz, Izz]
        block[4] += k * a.x * a.x;
        block[5] += k * a.x * a.y;
        block[6] += k * a.y * a.y;
        block[7] += k * a.x * a.z;
        block[8] += k * a.y * a.z;
        block[9] += k * a.z * a.z;
    } else {
        block[0] = moment;
    }
    let bad = model.with_parameters(&theta).unwrap();
    let mut ws = bad.workspace();
    let n = bad.dof();
    let mut qdd = vec![0.0; n];
    let e = bad.forward_dynamics(&mut ws, &vec![0.1; n], &vec![0.2; n], &vec![1.0; n], &mut qdd).unwrap_err();
    match e {
        DynamicsError::SingularMassMatrix { pivot, value } => {
            assert_eq!(pivot, last);
            assert!((value - moment).abs() < 1e-12, "pivot value {value}, expected {moment}");
        }
        other => panic!("expected SingularMassMatrix, got {other}"),
    }
    // the inertia-matrix method refuses the same model
    let e = bad.forward_dynamics_crba(&mut ws, &vec![0.1; n], &vec![0.2; n], &vec![1.0; n], &mut qdd).unwrap_err();
    assert!(matches!(e, DynamicsError::SingularMassMatrix { .. }), "{e}");
    // NaN in the model (which `with_parameters` refuses, but the fields are public) is an error
    // too, not a panic and not a NaN result
    let mut bad = model.clone();
    bad.joints[last].inertia.mass = f64::NAN;
    bad.joints[last].inertia.i_o[(0, 0)] = f64::NAN;
    bad.joints[last].inertia.i_o[(1, 1)] = f64::NAN;
    bad.joints[last].inertia.i_o[(2, 2)] = f64::NAN;
    let e = bad.forward_dynamics(&mut ws, &vec![0.1; n], &vec![0.2; n], &vec![1.0; n], &mut qdd).unwrap_err();
    assert!(matches!(e, DynamicsError::SingularMassMatrix { pivot, value } if pivot == last && value.is_nan()), "{e}");
    // and a good model still works in the same workspace afterwards
    model.forward_dynamics(&mut ws, &vec![0.1; n], &vec![0.2; n], &vec![1.0; n], &mut qdd).unwrap();
    assert!(qdd.iter().all(|x| x.is_finite()));
}

#[test]
fn crba_method_checks_its_arguments() {
    let model = random_tree(3, 1);
    let mut ws = model.workspace();
    let mut qdd = vec![0.0; 3];
    let e = model.forward_dynamics_crba(&mut ws, &[0.0; 3], &[0.0; 2], &[0.0; 3], &mut qdd).unwrap_err();
    assert_eq!(e, DynamicsError::Shape { argument: "qd".into(), expected: "(3,)".into(), actual: "(2,)".into() });
    let e = model.forward_dynamics_crba(&mut ws, &[0.0; 3], &[0.0; 3], &[0.0, f64::INFINITY, 0.0], &mut qdd).unwrap_err();
    assert!(matches!(e, DynamicsError::NonFiniteInput { ref argument, index: 1, .. } if argument == "tau"));
    let e = model.forward_dynamics_crba(&mut ws, &[0.0; 3], &[0.0; 3], &[0.0; 3], &mut [0.0; 4]).unwrap_err();
    assert!(matches!(e, DynamicsError::Shape { ref argument, .. } if argument == "qdd"));
}
