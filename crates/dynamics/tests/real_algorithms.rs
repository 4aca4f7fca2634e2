//! The scalar-generic ABA and Slotine-Li regressor (aba_real.rs, regressor_real.rs) against the
//! `f64` algorithms (aba.rs, regressor.rs, base_parameters.rs): the `f64` instance against
//! `Dynamics::forward_dynamics` / `Dynamics::regressor` of the same `Model` (and of a
//! `BaseParameterArm` over it) to 1e-12 (relative to `max(1, |value|)`: the same operations in
//! the same order, but `Real::sin_cos` is real.rs's vectorisable `sin_cos`, within 1 ulp of the
//! libm the `f64` algorithms call; with no joint angle in play, the projection, bit for bit), and
//! every lane of `Lanes<8>` and `Lanes<4>` against the `f64` instance on that lane's own state and
//! body numbers to 1e-12 (the lanes fuse the spatial algebra's multiply-adds, `Real::mul_add`;
//! the projection, with none, bit for bit). On the Panda (fingers locked, and with
//! them), UR5 and Baxter of example-robot-data where installed, a hand-written branched URDF and
//! random trees, each with and without rotor inertia and friction.

mod common;

use std::sync::Arc;

use adaptarm_dynamics::base_parameters::{BaseParameterArm, SplitMix64};
use adaptarm_dynamics::urdf::{model_from_urdf_file, model_from_urdf_str};
use adaptarm_dynamics::{
    aba_real, base_column_map, project_real, slotine_li_products_real, slotine_li_products_real_with, slotine_li_real, ProductColumns, BodyParameters, Dynamics, DynamicsError, Lanes, Model, Real, RealWorkspace,
};
use common::{random_tree, random_vec};
use nalgebra::DMatrix;

const BRANCHED: &str = r#"<robot name="branched">
  <link name="world"/>
  <link name="base"><inertial><origin xyz="0 0 0.1"/><mass value="4"/><inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.05"/></inertial></link>
  <link name="turret"><inertial><origin xyz="0.05 0 0.1" rpy="0.1 0.2 0.3"/><mass value="2"/><inertia ixx="0.03" ixy="0.001" ixz="0" iyy="0.02" iyz="0.002" izz="0.025"/></inertial></link>
  <link name="slide"><inertial><origin xyz="0 0.1 0"/><mass value="1.2"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.015"/></inertial></link>
  <link name="forearm"><inertial><origin xyz="0.2 0.01 0" rpy="0.3 -0.2 0.1"/><mass value="1.5"/><inertia ixx="0.005" ixy="0" ixz="0.001" iyy="0.04" iyz="0" izz="0.04"/></inertial></link>
  <link name="mast"><inertial><origin xyz="0 0 0.2"/><mass value="0.8"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.002"/></inertial></link>
  <joint name="fix_base" type="fixed"><parent link="world"/><child link="base"/><origin xyz="0 0 0.05"/></joint>
  <joint name="yaw" type="continuous"><parent link="base"/><child link="turret"/><origin xyz="0 0 0.2"/><axis xyz="0 0 1"/></joint>
  <joint name="reach" type="prismatic"><parent link="turret"/><child link="slide"/><origin xyz="0.1 0 0.3" rpy="0 0.4 0"/><axis xyz="1 1 0"/><limit lower="-0.2" upper="0.3" effort="100" velocity="1"/></joint>
  <joint name="elbow" type="revolute"><parent link="slide"/><child link="forearm"/><origin xyz="0.05 0 0"/><axis xyz="0.3 -1 0.2"/><limit lower="-2" upper="2" effort="50" velocity="2"/></joint>
  <joint name="mast" type="revolute"><parent link="turret"/><child link="mast"/><origin xyz="-0.1 0 0.3"/><axis xyz="1 0 0"/><limit lower="-1" upper="1" effort="10" velocity="1"/></joint>
</robot>"#;

/// The Panda (fingers locked first: the closed loop's arm), UR5 and Baxter where installed, the
/// branched URDF and random trees; each also with rotor inertia and friction.
fn models() -> Vec<(String, Model)> {
    let mut base = Vec::new();
    match adaptarm_testkit::example_robot_data_dir() {
        Some(dir) => {
            let panda = model_from_urdf_file(dir.join("panda_description/urdf/panda.urdf")).unwrap();
            base.push(("panda, fingers locked".to_string(), panda.locked(&[("panda_finger_joint1", 0.0), ("panda_finger_joint2", 0.0)]).unwrap()));
            base.push(("panda".to_string(), panda));
            for rel in ["ur_description/urdf/ur5_robot.urdf", "baxter_description/urdf/baxter.urdf"] {
                base.push((rel.to_string(), model_from_urdf_file(dir.join(rel)).unwrap()));
            }
        }
        None => eprintln!("example-robot-data not found (set ADAPTARM_ROBOTS_DIR): only the hand-written and random trees are checked"),
    }
    base.push(("branched".into(), model_from_urdf_str(BRANCHED).unwrap()));
    for seed in 0..6 {
        base.push((format!("random tree {seed}"), random_tree(2 + seed as usize, 900 + seed)));
    }
    let mut rng = SplitMix64::new(23);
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

/// Whether two numbers have the same bits (NaN counts as the same NaN).
fn same(a: f64, b: f64) -> bool {
    a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan())
}

/// Every value to 1e-12 relative to `max(1, |value|)`.
fn assert_close(name: &str, what: &str, got: &[f64], want: &[f64]) {
    assert_eq!(got.len(), want.len(), "{name}: {what} length");
    for (k, (g, w)) in got.iter().zip(want).enumerate() {
        assert!((g - w).abs() <= 1e-12 * w.abs().max(1.0), "{name}: {what}[{k}] = {g:e}, f64 algorithm {w:e} (differ by {:e})", g - w);
    }
}

/// Every value to 1e-12 relative to `max(1, max_k |want_k|)`: for an ABA's `q''`, whose rounding
/// is relative to the whole vector (H^-1 mixes the joints), not to each entry (at the Panda's
/// random states of `lanes_aba_is_f64_aba` an entry of about 1 beside one of 1.4e3 was 2e-12 from
/// the `f64` ABA's, 1.5e-15 of the vector, after a reordering of the inertia transform's shift).
fn assert_close_normwise(name: &str, what: &str, got: &[f64], want: &[f64]) {
    assert_eq!(got.len(), want.len(), "{name}: {what} length");
    let scale = want.iter().fold(1.0f64, |m, w| m.max(w.abs()));
    for (k, (g, w)) in got.iter().zip(want).enumerate() {
        assert!((g - w).abs() <= 1e-12 * scale, "{name}: {what}[{k}] = {g:e}, f64 algorithm {w:e} (differ by {:e}; largest |{what}| {scale:e})", g - w);
    }
}

fn assert_same(name: &str, what: &str, got: &[f64], want: &[f64]) {
    assert_eq!(got.len(), want.len(), "{name}: {what} length");
    for (k, (g, w)) in got.iter().zip(want).enumerate() {
        assert!(same(*g, *w), "{name}: {what}[{k}] = {g:e}, f64 algorithm {w:e} (differ by {:e})", g - w);
    }
}

/// The `f64` instance of `aba_real` is `Dynamics::forward_dynamics` of the model to 1e-12.
#[test]
fn aba_real_on_f64_is_aba_to_1e_12() {
    for (name, model) in &models() {
        let n = model.dof();
        let mut ws = model.workspace();
        let mut rws = RealWorkspace::<f64>::new(model);
        let params = BodyParameters::<f64>::splat(model);
        let mut rng = SplitMix64::new(5);
        let (mut want, mut got) = (vec![0.0; n], vec![0.0; n]);
        for _ in 0..20 {
            let q = random_vec(&mut rng, n, 3.0);
            let qd = random_vec(&mut rng, n, 2.0);
            let tau = random_vec(&mut rng, n, 10.0);
            model.forward_dynamics(&mut ws, &q, &qd, &tau, &mut want).unwrap();
            let singular = aba_real(model, &params, &mut rws, &q, &qd, &tau, &mut got).unwrap();
            assert!(!singular, "{name}: a positive definite arm reported singular");
            assert_close(name, "qdd", &got, &want);
        }
    }
}

/// Lane `k` of `aba_real` on `Lanes<W>` is the `f64` instance of `aba_real` on arm `k` (its own
/// inertias and friction) at state `k`, to 1e-12 of its largest `|q''|` (the lanes fuse the spatial algebra's
/// multiply-adds, `Real::mul_add`; the `f64` instance rounds each product).
fn lanes_aba_is_f64_aba<const W: usize>()
where
    adaptarm_dynamics::Width<W>: adaptarm_dynamics::LaneWidth,
{
    for (name, model) in &models() {
        let n = model.dof();
        let theta = model.parameters();
        // each lane its own arm: the parameters scaled (a physical body stays physical)
        let arms: Vec<Model> = (0..W).map(|k| model.with_parameters(&theta.iter().map(|x| x * (1.0 + 0.07 * k as f64)).collect::<Vec<_>>()).unwrap()).collect();
        let mut params = BodyParameters::<Lanes<W>>::splat(model);
        for (k, arm) in arms.iter().enumerate() {
            params.set_lane(k, arm).unwrap();
        }
        let mut rws = RealWorkspace::<Lanes<W>>::new(model);
        let mut ws = RealWorkspace::<f64>::new(model);
        let mut rng = SplitMix64::new(11);
        for _ in 0..10 {
            let states: Vec<[Vec<f64>; 3]> = (0..W).map(|_| [random_vec(&mut rng, n, 3.0), random_vec(&mut rng, n, 2.0), random_vec(&mut rng, n, 10.0)]).collect();
            let lanes = |v: usize| -> Vec<Lanes<W>> { (0..n).map(|i| Lanes::from_fn(|k| states[k][v][i])).collect() };
            let (q, qd, tau) = (lanes(0), lanes(1), lanes(2));
            let mut qdd = vec![Lanes::<W>::splat(0.0); n];
            let singular = aba_real(model, &params, &mut rws, &q, &qd, &tau, &mut qdd).unwrap();
            assert!(!<Lanes<W> as Real>::any(singular), "{name}: reported singular");
            let mut want = vec![0.0; n];
            for (k, arm) in arms.iter().enumerate() {
                aba_real(arm, &BodyParameters::<f64>::splat(arm), &mut ws, &states[k][0], &states[k][1], &states[k][2], &mut want).unwrap();
                let got: Vec<f64> = qdd.iter().map(|x| x.lane(k)).collect();
                assert_close_normwise(&format!("{name}, lane {k} of {W}"), "qdd", &got, &want);
            }
        }
    }
}

#[test]
fn aba_real_in_8_lanes_is_f64_aba_of_each_lane() {
    lanes_aba_is_f64_aba::<8>();
}

#[test]
fn aba_real_in_4_lanes_is_f64_aba_of_each_lane() {
    lanes_aba_is_f64_aba::<4>();
}

/// A lane whose arm has a massless leaf (a zero pivot `D_i`) is reported singular, as the `f64`
/// ABA refuses that arm; its lane-mates are still the `f64` results.
#[test]
fn a_singular_lane_is_reported_and_alone() {
    let model = random_tree(4, 77);
    let n = model.dof();
    let mut theta = model.parameters();
    // the last body: no mass, no inertia
    let last = 10 * (n - 1);
    theta[last..last + 10].fill(0.0);
    let empty = model.with_parameters(&theta).unwrap();
    let mut ws = model.workspace();
    let (q, qd, tau) = (vec![0.3; n], vec![0.2; n], vec![1.0; n]);
    let mut want = vec![0.0; n];
    assert!(matches!(empty.forward_dynamics(&mut ws, &q, &qd, &tau, &mut want), Err(DynamicsError::SingularMassMatrix { .. })));
    aba_real(&model, &BodyParameters::<f64>::splat(&model), &mut RealWorkspace::<f64>::new(&model), &q, &qd, &tau, &mut want).unwrap();
    let mut params = BodyParameters::<Lanes<4>>::splat(&model);
    params.set_lane(2, &empty).unwrap();
    let mut rws = RealWorkspace::<Lanes<4>>::new(&model);
    let splat = |v: &[f64]| v.iter().map(|&x| Lanes::<4>::splat(x)).collect::<Vec<_>>();
    let mut qdd = vec![Lanes::<4>::splat(0.0); n];
    let singular = aba_real(&model, &params, &mut rws, &splat(&q), &splat(&qd), &splat(&tau), &mut qdd).unwrap();
    assert_eq!(singular.0, [false, false, true, false]);
    for k in [0, 1, 3] {
        assert_close("lane-mate", "qdd", &qdd.iter().map(|x| x.lane(k)).collect::<Vec<_>>(), &want);
    }
    // the f64 instance says the same of the empty arm alone
    let mut rws1 = RealWorkspace::<f64>::new(&model);
    let mut out = vec![0.0; n];
    assert!(aba_real(&model, &BodyParameters::<f64>::splat(&empty), &mut rws1, &q, &qd, &tau, &mut out).unwrap());
}

/// Wrong lengths are shape errors naming the argument.
#[test]
fn wrong_lengths_are_shape_errors() {
    let model = random_tree(3, 4);
    let params = BodyParameters::<f64>::splat(&model);
    let mut rws = RealWorkspace::<f64>::new(&model);
    let mut out = vec![0.0; 3];
    let err = aba_real(&model, &params, &mut rws, &[0.0; 2], &[0.0; 3], &[0.0; 3], &mut out).unwrap_err();
    assert!(matches!(err, DynamicsError::Shape { ref argument, .. } if argument == "q"), "{err}");
    let mut y = vec![0.0; 3 * 29];
    let err = slotine_li_real(&model, &mut rws, &[0.0; 3], &[0.0; 3], &[0.0; 3], &[0.0; 3], None, &mut y).unwrap_err();
    assert!(matches!(err, DynamicsError::Shape { ref argument, .. } if argument == "y"), "{err}");
    let mut other = RealWorkspace::<f64>::new(&random_tree(2, 4));
    let err = aba_real(&model, &params, &mut other, &[0.0; 3], &[0.0; 3], &[0.0; 3], &mut out).unwrap_err();
    assert!(matches!(err, DynamicsError::Shape { ref argument, .. } if argument == "workspace"), "{err}");
}

/// The `f64` instance of `slotine_li_real` is `Dynamics::regressor` of the model, and through
/// `base_column_map` that of a `BaseParameterArm` over it, to 1e-12; `project_real` is
/// `BaseParameters::project` bit for bit.
#[test]
fn slotine_li_real_on_f64_is_the_regressor_to_1e_12() {
    for (name, model) in &models() {
        let n = model.dof();
        let p = model.num_parameters();
        let arm = BaseParameterArm::new(Arc::new(model.clone())).unwrap();
        let r = arm.base.count();
        let map = base_column_map(&arm.base);
        let mut ws = model.workspace();
        let mut ws_b = arm.workspace();
        let mut rws = RealWorkspace::<f64>::new(model);
        let (mut y, mut y_b) = (DMatrix::zeros(n, p), DMatrix::zeros(n, r));
        let (mut got, mut got_b) = (vec![0.0; n * p], vec![0.0; n * r]);
        let mut rng = SplitMix64::new(7);
        for _ in 0..10 {
            let s: Vec<Vec<f64>> = [3.0, 2.0, 2.0, 5.0].iter().map(|&a| random_vec(&mut rng, n, a)).collect();
            model.regressor(&mut ws, &s[0], &s[1], &s[2], &s[3], &mut y).unwrap();
            slotine_li_real(model, &mut rws, &s[0], &s[1], &s[2], &s[3], None, &mut got).unwrap();
            assert_close(name, "Y", &got, y.as_slice());
            arm.regressor(&mut ws_b, &s[0], &s[1], &s[2], &s[3], &mut y_b).unwrap();
            slotine_li_real(model, &mut rws, &s[0], &s[1], &s[2], &s[3], Some(&map), &mut got_b).unwrap();
            assert_close(name, "Y_b", &got_b, y_b.as_slice());
            let theta = random_vec(&mut rng, p, 1.0);
            let mut theta_b = vec![0.0; r];
            project_real(&arm.base, &theta, &mut theta_b).unwrap();
            assert_same(name, "theta_b", &theta_b, &arm.base.project(&theta).unwrap());
        }
    }
}

/// Lane `k` of the regressor (full and base form) on `Lanes<8>` is the `f64` instance at lane
/// `k`'s numbers to 1e-12 (fused multiply-adds, as for the ABA), the projection bit for bit.
#[test]
fn slotine_li_real_in_lanes_is_f64_of_each_lane() {
    const W: usize = 8;
    for (name, model) in &models() {
        let n = model.dof();
        let p = model.num_parameters();
        let arm = BaseParameterArm::new(Arc::new(model.clone())).unwrap();
        let r = arm.base.count();
        let map = base_column_map(&arm.base);
        let mut rws = RealWorkspace::<Lanes<W>>::new(model);
        let mut rws1 = RealWorkspace::<f64>::new(model);
        let mut rng = SplitMix64::new(13);
        for _ in 0..4 {
            let states: Vec<Vec<Vec<f64>>> = (0..W).map(|_| [3.0, 2.0, 2.0, 5.0].iter().map(|&a| random_vec(&mut rng, n, a)).collect()).collect();
            let lanes = |v: usize| -> Vec<Lanes<W>> { (0..n).map(|i| Lanes::from_fn(|k| states[k][v][i])).collect() };
            let (q, qd, qd_r, qdd_r) = (lanes(0), lanes(1), lanes(2), lanes(3));
            let (mut y, mut y_b) = (vec![Lanes::<W>::splat(0.0); n * p], vec![Lanes::<W>::splat(0.0); n * r]);
            slotine_li_real(model, &mut rws, &q, &qd, &qd_r, &qdd_r, None, &mut y).unwrap();
            slotine_li_real(model, &mut rws, &q, &qd, &qd_r, &qdd_r, Some(&map), &mut y_b).unwrap();
            let thetas: Vec<Vec<f64>> = (0..W).map(|_| random_vec(&mut rng, p, 1.0)).collect();
            let theta: Vec<Lanes<W>> = (0..p).map(|j| Lanes::from_fn(|k| thetas[k][j])).collect();
            let mut theta_b = vec![Lanes::<W>::splat(0.0); r];
            project_real(&arm.base, &theta, &mut theta_b).unwrap();
            for k in 0..W {
                let s = &states[k];
                let (mut want, mut want_b, mut want_t) = (vec![0.0; n * p], vec![0.0; n * r], vec![0.0; r]);
                slotine_li_real(model, &mut rws1, &s[0], &s[1], &s[2], &s[3], None, &mut want).unwrap();
                slotine_li_real(model, &mut rws1, &s[0], &s[1], &s[2], &s[3], Some(&map), &mut want_b).unwrap();
                project_real(&arm.base, &thetas[k], &mut want_t).unwrap();
                let lane = |v: &[Lanes<W>]| v.iter().map(|x| x.lane(k)).collect::<Vec<_>>();
                let tag = format!("{name}, lane {k}");
                assert_close(&tag, "Y", &lane(&y), &want);
                assert_close(&tag, "Y_b", &lane(&y_b), &want_b);
                assert_same(&tag, "theta_b", &lane(&theta_b), &want_t);
            }
        }
    }
}

/// `Y theta` and `Y^T s` of `y` (column-major, `n` rows), each entry with the sum of the sizes of
/// its terms (the scale its rounding is relative to).
fn products(y: &[f64], n: usize, theta: &[f64], s: &[f64]) -> [(Vec<f64>, Vec<f64>); 2] {
    let r = theta.len();
    let y_theta = (0..n).map(|j| (0..r).map(|k| y[k * n + j] * theta[k]).sum()).collect();
    let y_theta_size = (0..n).map(|j| (0..r).map(|k| (y[k * n + j] * theta[k]).abs()).sum()).collect();
    let y_t_s = (0..r).map(|k| (0..n).map(|j| y[k * n + j] * s[j]).sum()).collect();
    let y_t_s_size = (0..r).map(|k| (0..n).map(|j| (y[k * n + j] * s[j]).abs()).sum()).collect();
    [(y_theta, y_theta_size), (y_t_s, y_t_s_size)]
}

/// Every value to 1e-12 relative to `max(1, size)`, `size` the sum of the sizes of its terms.
fn assert_close_to_sum(name: &str, what: &str, got: &[f64], (want, size): &(Vec<f64>, Vec<f64>)) {
    assert_eq!(got.len(), want.len(), "{name}: {what} length");
    for (k, ((g, w), z)) in got.iter().zip(want).zip(size).enumerate() {
        assert!((g - w).abs() <= 1e-12 * z.max(1.0), "{name}: {what}[{k}] = {g:e}, from Y {w:e} (differ by {:e}, terms of size {z:e})", g - w);
    }
}

/// `slotine_li_products_real` is `Y theta` and `Y^T s` of `slotine_li_real`'s `Y` (full and base
/// form) to 1e-12 relative to the size of the terms, on `f64` and in each lane of `Lanes<4>`, on
/// every tree of [`models`] (branched trees, prismatic and general axes, rotor inertia and
/// friction columns).
#[test]
fn slotine_li_products_real_are_y_theta_and_y_transpose_s() {
    const W: usize = 4;
    for (name, model) in &models() {
        let n = model.dof();
        let p = model.num_parameters();
        let arm = BaseParameterArm::new(Arc::new(model.clone())).unwrap();
        let r = arm.base.count();
        let map = base_column_map(&arm.base);
        let mut rws = RealWorkspace::<f64>::new(model);
        let mut lws = RealWorkspace::<Lanes<W>>::new(model);
        let mut rng = SplitMix64::new(29);
        for round in 0..4 {
            for (columns, width, form) in [(None, p, "full"), (Some(&map[..]), r, "base")] {
                let states: Vec<Vec<Vec<f64>>> = (0..W).map(|_| [3.0, 2.0, 2.0, 5.0, 1.0].iter().map(|&a| random_vec(&mut rng, n, a)).collect()).collect();
                let thetas: Vec<Vec<f64>> = (0..W).map(|_| random_vec(&mut rng, width, 1.0)).collect();
                let lanes = |v: usize| -> Vec<Lanes<W>> { (0..n).map(|i| Lanes::from_fn(|k| states[k][v][i])).collect() };
                let theta: Vec<Lanes<W>> = (0..width).map(|j| Lanes::from_fn(|k| thetas[k][j])).collect();
                let (mut yt, mut yts) = (vec![Lanes::<W>::splat(0.0); n], vec![Lanes::<W>::splat(9.0); width]);
                slotine_li_products_real(model, &mut lws, &lanes(0), &lanes(1), &lanes(2), &lanes(3), columns, &theta, &lanes(4), &mut yt, &mut yts).unwrap();
                for k in 0..W {
                    let st = &states[k];
                    let mut y = vec![0.0; n * width];
                    slotine_li_real(model, &mut rws, &st[0], &st[1], &st[2], &st[3], columns, &mut y).unwrap();
                    let [want_t, want_s] = products(&y, n, &thetas[k], &st[4]);
                    let (mut yt1, mut yts1) = (vec![0.0; n], vec![9.0; width]);
                    slotine_li_products_real(model, &mut rws, &st[0], &st[1], &st[2], &st[3], columns, &thetas[k], &st[4], &mut yt1, &mut yts1).unwrap();
                    let tag = format!("{name}, {form} form, round {round}");
                    assert_close_to_sum(&tag, "Y theta (f64)", &yt1, &want_t);
                    assert_close_to_sum(&tag, "Y^T s (f64)", &yts1, &want_s);
                    let lane = |v: &[Lanes<W>]| v.iter().map(|x| x.lane(k)).collect::<Vec<_>>();
                    assert_close_to_sum(&format!("{tag}, lane {k}"), "Y theta", &lane(&yt), &want_t);
                    assert_close_to_sum(&format!("{tag}, lane {k}"), "Y^T s", &lane(&yts), &want_s);
                }
            }
        }
    }
}

/// The products refuse wrong lengths and a column map that is not ascending (two standard
/// columns into one, or out of order), naming what was wrong, and write nothing.
#[test]
fn slotine_li_products_real_refuse_wrong_shapes_and_maps() {
    let model = random_tree(3, 77);
    let (n, p) = (model.dof(), model.num_parameters());
    let mut ws = RealWorkspace::<f64>::new(&model);
    let x = vec![0.1; n];
    let theta = vec![1.0; p];
    let (mut yt, mut yts) = (vec![5.0; n], vec![5.0; p]);
    let err = slotine_li_products_real(&model, &mut ws, &x, &x, &x, &x, None, &theta[..p - 1], &x, &mut yt, &mut yts).unwrap_err();
    assert!(matches!(&err, DynamicsError::Shape { argument, .. } if argument == "theta"), "{err}");
    let err = slotine_li_products_real(&model, &mut ws, &x, &x[..n - 1], &x, &x, None, &theta, &x, &mut yt, &mut yts).unwrap_err();
    assert!(matches!(&err, DynamicsError::Shape { argument, .. } if argument == "qd"), "{err}");
    let mut twice: Vec<usize> = (0..p).collect();
    twice[3] = 2;
    let err = slotine_li_products_real(&model, &mut ws, &x, &x, &x, &x, Some(&twice), &theta, &x, &mut yt, &mut yts).unwrap_err();
    assert!(matches!(&err, DynamicsError::Shape { argument, .. } if argument == "columns"), "{err}");
    assert!(err.to_string().contains("ascending"), "{err}");
    assert!(yt.iter().chain(&yts).all(|&v| v == 5.0), "nothing written");
}

/// A column map checked once (`ProductColumns`) gives the products' bits at every call, and is
/// refused where it does not fit: a map that is not ascending or not one entry per standard
/// parameter when checked, a map checked for another model's parameters, and the lengths
/// (`theta`, `y_t_s`) of its width when used; nothing is written on a refusal.
#[test]
fn product_columns_checked_once_give_the_products_bits() {
    let model = random_tree(3, 78);
    let other = random_tree(4, 79);
    let (n, p) = (model.dof(), model.num_parameters());
    let arm = BaseParameterArm::new(Arc::new(model.clone())).unwrap();
    let map = base_column_map(&arm.base);
    let r = arm.base.count();
    let mut rng = SplitMix64::new(31);
    let mut ws = RealWorkspace::<f64>::new(&model);
    for (columns, width) in [(None, p), (Some(&map[..]), r)] {
        let checked = ProductColumns::new(&model, columns).unwrap();
        assert_eq!(checked.width(), width);
        for _ in 0..3 {
            let st: Vec<Vec<f64>> = [3.0, 2.0, 2.0, 5.0, 1.0].iter().map(|&a| random_vec(&mut rng, n, a)).collect();
            let theta = random_vec(&mut rng, width, 1.0);
            let (mut yt0, mut yts0) = (vec![0.0; n], vec![0.0; width]);
            slotine_li_products_real(&model, &mut ws, &st[0], &st[1], &st[2], &st[3], columns, &theta, &st[4], &mut yt0, &mut yts0).unwrap();
            let (mut yt1, mut yts1) = (vec![0.0; n], vec![0.0; width]);
            slotine_li_products_real_with(&model, &mut ws, &st[0], &st[1], &st[2], &st[3], &checked, &theta, &st[4], &mut yt1, &mut yts1).unwrap();
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!((bits(&yt0), bits(&yts0)), (bits(&yt1), bits(&yts1)));
        }
    }
    let mut twice: Vec<usize> = (0..p).collect();
    twice[3] = 2;
    let err = ProductColumns::new(&model, Some(&twice)).unwrap_err();
    assert!(matches!(&err, DynamicsError::Shape { argument, .. } if argument == "columns") && err.to_string().contains("ascending"), "{err}");
    let err = ProductColumns::new(&model, Some(&twice[..p - 1])).unwrap_err();
    assert!(matches!(&err, DynamicsError::Shape { argument, .. } if argument == "columns"), "{err}");
    let x = vec![0.1; n];
    let (mut yt, mut yts) = (vec![5.0; n], vec![5.0; p]);
    let foreign = ProductColumns::new(&other, None).unwrap();
    let err = slotine_li_products_real_with(&model, &mut ws, &x, &x, &x, &x, &foreign, &vec![1.0; p], &x, &mut yt, &mut yts).unwrap_err();
    assert!(matches!(&err, DynamicsError::Shape { argument, .. } if argument == "columns"), "{err}");
    let base = ProductColumns::new(&model, Some(&map)).unwrap();
    let err = slotine_li_products_real_with(&model, &mut ws, &x, &x, &x, &x, &base, &vec![1.0; p], &x, &mut yt, &mut yts).unwrap_err();
    assert!(matches!(&err, DynamicsError::Shape { argument, .. } if argument == "theta"), "{err}");
    assert!(yt.iter().chain(&yts).all(|&v| v == 5.0), "nothing written");
}
