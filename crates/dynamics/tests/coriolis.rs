//! The Christoffel matrix of `coriolis.rs` (one sweep over composite inertias) against two
//! independent constructions, on random trees with every joint kind (revolute and prismatic, on
//! coordinate and general axes, chains and branches) and on a URDF tree with revolute, continuous
//! and prismatic joints:
//!
//! * the polarised Newton-Euler pass, column by column: `C(q, q') e_k` is the Slotine-Li torque
//!   `H 0 + C(q, q') e_k + G` minus `G` (`Model::slotine_li_torque`, a different recursion);
//! * the Christoffel symbols of the first kind from central differences of the CRBA's `H`:
//!   `C_ij = sum_k (dH_ij/dq_k + dH_ik/dq_j - dH_jk/dq_i) q'_k / 2`.

mod common;

use adaptarm_dynamics::base_parameters::SplitMix64;
use adaptarm_dynamics::model::AxisKind;
use adaptarm_dynamics::{Dynamics, JointKind, Model};
use common::{random_tree, random_vec};
use nalgebra::DMatrix;

/// `C(q, q')` column by column from the polarised pass: `slotine_li_torque(q, q', e_k, 0) - G`.
fn polarised_columns(model: &Model, q: &[f64], qd: &[f64]) -> DMatrix<f64> {
    let n = model.dof();
    let mut ws = model.workspace();
    let (zero, mut g, mut col) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    model.gravity(&mut ws, q, &mut g).unwrap();
    let mut c = DMatrix::zeros(n, n);
    for k in 0..n {
        let mut e = vec![0.0; n];
        e[k] = 1.0;
        model.slotine_li_torque(&mut ws, q, qd, &e, &zero, &mut col).unwrap();
        for r in 0..n {
            c[(r, k)] = col[r] - g[r];
        }
    }
    c
}

/// `C(q, q')` from the Christoffel symbols of central differences of `H` (step `eps`).
fn christoffel_from_mass_matrix(model: &Model, q: &[f64], qd: &[f64], eps: f64) -> DMatrix<f64> {
    let n = model.dof();
    let mut ws = model.workspace();
    // dh[k] = dH/dq_k
    let mut dh = Vec::with_capacity(n);
    for k in 0..n {
        let (mut qp, mut qm) = (q.to_vec(), q.to_vec());
        qp[k] += eps;
        qm[k] -= eps;
        let (mut hp, mut hm) = (DMatrix::zeros(n, n), DMatrix::zeros(n, n));
        model.mass_matrix(&mut ws, &qp, &mut hp).unwrap();
        model.mass_matrix(&mut ws, &qm, &mut hm).unwrap();
        dh.push((hp - hm) / (2.0 * eps));
    }
    DMatrix::from_fn(n, n, |i, j| (0..n).map(|k| 0.5 * (dh[k][(i, j)] + dh[j][(i, k)] - dh[i][(j, k)]) * qd[k]).sum())
}

/// The new `C`, its output filled with NaN first (every entry must be written).
fn coriolis(model: &Model, q: &[f64], qd: &[f64]) -> DMatrix<f64> {
    let n = model.dof();
    let mut ws = model.workspace();
    let mut c = DMatrix::from_element(n, n, f64::NAN);
    model.coriolis_matrix(&mut ws, q, qd, &mut c).unwrap();
    c
}

fn check_against_oracles(model: &Model, rng: &mut SplitMix64, what: &str) {
    let n = model.dof();
    for _ in 0..3 {
        let q = random_vec(rng, n, 3.0);
        let qd = random_vec(rng, n, 2.0);
        let c = coriolis(model, &q, &qd);
        assert!(c.iter().all(|x| x.is_finite()), "{what}: C has unwritten entries");
        let scale = 1.0 + c.abs().max();
        let polarised = polarised_columns(model, &q, &qd);
        let diff = (&c - &polarised).abs().max();
        assert!(diff < 1e-12 * scale, "{what}: C against the polarised passes: {diff:e}");
        let fd = christoffel_from_mass_matrix(model, &q, &qd, 1e-5);
        let diff = (&c - &fd).abs().max();
        assert!(diff < 1e-7 * scale, "{what}: C against Christoffel symbols of dH/dq: {diff:e}");
        // entries between joints on different branches are zero
        for i in 0..n {
            for j in 0..n {
                let related = i == j || is_ancestor(model, i, j) || is_ancestor(model, j, i);
                if !related {
                    assert_eq!(c[(i, j)], 0.0, "{what}: C[{i}, {j}] across branches");
                }
            }
        }
    }
}

/// Whether `a` is a strict ancestor of `b`.
fn is_ancestor(model: &Model, a: usize, b: usize) -> bool {
    let mut j = b;
    while let Some(p) = model.joints[j].parent {
        if p == a {
            return true;
        }
        j = p;
    }
    false
}

#[test]
fn random_trees_with_every_joint_kind_match_two_independent_constructions() {
    let mut rng = SplitMix64::new(2021);
    let (mut prismatic, mut revolute, mut general, mut coordinate, mut branches) = (0, 0, 0, 0, 0);
    for seed in 0..16u64 {
        let model = random_tree(2 + (seed as usize % 9), 500 + seed);
        for (i, joint) in model.joints.iter().enumerate() {
            match joint.kind {
                JointKind::Prismatic => prismatic += 1,
                JointKind::Revolute => revolute += 1,
            }
            match joint.axis_kind {
                AxisKind::General => general += 1,
                _ => coordinate += 1,
            }
            if joint.parent.is_some() && joint.parent != Some(i - 1) {
                branches += 1;
            }
        }
        check_against_oracles(&model, &mut rng, &format!("random tree {seed}"));
    }
    // the trees exercised what they claim to
    assert!(prismatic >= 5 && revolute >= 5 && general >= 5 && coordinate >= 5 && branches >= 5, "{prismatic} {revolute} {general} {coordinate} {branches}");
}

#[test]
fn rotor_inertia_and_friction_leave_c_unchanged() {
    let plain = random_tree(6, 77);
    let mut extra = plain.clone();
    extra.set_rotor_inertia(&[0.1, 0.2, 0.05, 0.3, 0.01, 0.4]).unwrap();
    extra.set_friction(&[0.5, 0.1, 0.2, 0.0, 0.3, 0.7], &[0.2, 0.1, 0.0, 0.4, 0.05, 0.3]).unwrap();
    let mut rng = SplitMix64::new(5);
    let (q, qd) = (random_vec(&mut rng, 6, 3.0), random_vec(&mut rng, 6, 2.0));
    assert_eq!(coriolis(&plain, &q, &qd), coriolis(&extra, &q, &qd));
    check_against_oracles(&extra, &mut rng, "tree with rotor inertia and friction");
}

/// A branched URDF tree: revolute and continuous joints on general axes, a prismatic one, a fixed
/// joint merged into its parent, two branches off the second body.
const URDF: &str = r#"<robot name="mixed">
  <link name="base"/>
  <link name="a"><inertial><origin xyz="0.1 0 0.2" rpy="0.1 0.2 0.3"/><mass value="2.0"/><inertia ixx="0.05" ixy="0.001" ixz="0" iyy="0.04" iyz="0.002" izz="0.03"/></inertial></link>
  <link name="b"><inertial><origin xyz="0 0.15 0.05"/><mass value="1.5"/><inertia ixx="0.03" ixy="0" ixz="0.001" iyy="0.02" iyz="0" izz="0.025"/></inertial></link>
  <link name="c"><inertial><origin xyz="0.05 -0.1 0"/><mass value="0.8"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.012" iyz="0" izz="0.009"/></inertial></link>
  <link name="d"><inertial><origin xyz="0 0 0.1"/><mass value="0.6"/><inertia ixx="0.006" ixy="0" ixz="0" iyy="0.005" iyz="0" izz="0.004"/></inertial></link>
  <link name="e"><inertial><origin xyz="0.02 0.03 0.04"/><mass value="0.4"/><inertia ixx="0.002" ixy="0" ixz="0" iyy="0.003" iyz="0" izz="0.002"/></inertial></link>
  <link name="tool"><inertial><origin xyz="0 0 0.03"/><mass value="0.3"/><inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial></link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="a"/><origin xyz="0 0 0.3"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="10" velocity="2"/></joint>
  <joint name="j2" type="continuous"><parent link="a"/><child link="b"/><origin xyz="0.1 0 0.2" rpy="1.2 0 0.4"/><axis xyz="0.6 0.8 0"/></joint>
  <joint name="j3" type="prismatic"><parent link="b"/><child link="c"/><origin xyz="0 0.3 0" rpy="0 0.5 0"/><axis xyz="0.2 -0.3 0.93"/><limit lower="-0.5" upper="0.5" effort="10" velocity="1"/></joint>
  <joint name="j4" type="revolute"><parent link="b"/><child link="d"/><origin xyz="0.2 0 0.1" rpy="0 -0.7 0.2"/><axis xyz="1 0 0"/><limit lower="-3" upper="3" effort="10" velocity="2"/></joint>
  <joint name="j5" type="continuous"><parent link="d"/><child link="e"/><origin xyz="0 0.1 0.2"/><axis xyz="0 1 0"/></joint>
  <joint name="tool_joint" type="fixed"><parent link="e"/><child link="tool"/><origin xyz="0 0 0.1" rpy="0.3 0 0"/></joint>
</robot>"#;

#[test]
fn urdf_tree_with_continuous_prismatic_and_branches_matches() {
    let model = adaptarm_dynamics::urdf::model_from_urdf_str(URDF).unwrap();
    assert_eq!(model.dof(), 5);
    assert_eq!(model.joints[3].parent, Some(1), "j4 branches off b beside j3");
    check_against_oracles(&model, &mut SplitMix64::new(8), "URDF tree");
}
