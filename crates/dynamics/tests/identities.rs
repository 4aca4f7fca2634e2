//! The identities every arm's dynamics must satisfy, checked through the [`Dynamics`] interface on
//! random trees (mixed axes, prismatic joints, branches), with rotor inertia and friction, and on the
//! papers' closed-form arms.

mod common;

use adaptarm_dynamics::base_parameters::{base_parameters, BaseParameterArm, SplitMix64};
use adaptarm_dynamics::{Dynamics, DynamicsError, Kco89Arm, Model, Pt01Arm};
use common::{planar_2r, random_tree, random_vec};
use nalgebra::{DMatrix, DVector, Vector3};
use std::sync::Arc;

fn max_abs(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max)
}

fn theta(arm: &dyn Dynamics) -> DVector<f64> {
    DVector::from_vec(arm.parameters())
}

struct State {
    q: Vec<f64>,
    qd: Vec<f64>,
    qdd: Vec<f64>,
    qd_r: Vec<f64>,
    qdd_r: Vec<f64>,
}

fn state(rng: &mut SplitMix64, n: usize) -> State {
    State {
        q: random_vec(rng, n, 3.0),
        qd: random_vec(rng, n, 2.0),
        qdd: random_vec(rng, n, 2.0),
        qd_r: random_vec(rng, n, 2.0),
        qdd_r: random_vec(rng, n, 2.0),
    }
}

fn mat_vec(m: &DMatrix<f64>, x: &[f64]) -> Vec<f64> {
    (m * DVector::from_column_slice(x)).as_slice().to_vec()
}

fn add(a: &[f64], b: &[f64]) -> Vec<f64> {
    a.iter().zip(b).map(|(x, y)| x + y).collect()
}

/// Every identity of DESIGN.md on one arm at a few random states.
fn check_identities(arm: &dyn Dynamics, seed: u64, friction_free: bool) -> bool {
    let n = arm.dof();
    let p = arm.num_parameters();
    let th = theta(arm);
    let mut ws = arm.workspace();
    let mut rng = SplitMix64::new(seed);
    let (mut h, mut c, mut y) = (DMatrix::zeros(n, n), DMatrix::zeros(n, n), DMatrix::zeros(n, p));
    let (mut tau, mut g) = (vec![0.0; n], vec![0.0; n]);
    let mut coupled = false;
    for _ in 0..5 {
        let s = state(&mut rng, n);
        arm.rnea(&mut ws, &s.q, &s.qd, &s.qdd, &mut tau).unwrap();
        arm.mass_matrix(&mut ws, &s.q, &mut h).unwrap();
        arm.coriolis_matrix(&mut ws, &s.q, &s.qd, &mut c).unwrap();
        arm.gravity(&mut ws, &s.q, &mut g).unwrap();
        let scale = 1.0 + tau.iter().fold(0.0f64, |a, b| a.max(b.abs()));

        // inverse-dynamics regressor: Y(q, q', q', q'') theta = RNEA
        arm.regressor(&mut ws, &s.q, &s.qd, &s.qd, &s.qdd, &mut y).unwrap();
        let yt = mat_vec(&y, th.as_slice());
        assert!(max_abs(&yt, &tau) < 1e-11 * scale, "Y theta vs rnea: {}", max_abs(&yt, &tau));

        // H symmetric
        assert!((&h - h.transpose()).abs().max() < 1e-12);
        if friction_free {
            // RNEA = H q'' + C q' + G
            let rhs = add(&add(&mat_vec(&h, &s.qdd), &mat_vec(&c, &s.qd)), &g);
            assert!(max_abs(&rhs, &tau) < 1e-11 * scale, "H qdd + C qd + G vs rnea");
            // Slotine-Li: Y(q, q', q'_r, q''_r) theta = H q''_r + C(q, q') q'_r + G
            arm.regressor(&mut ws, &s.q, &s.qd, &s.qd_r, &s.qdd_r, &mut y).unwrap();
            let slotine = add(&add(&mat_vec(&h, &s.qdd_r), &mat_vec(&c, &s.qd_r)), &g);
            assert!(max_abs(&mat_vec(&y, th.as_slice()), &slotine) < 1e-11 * scale, "Slotine-Li regressor");
        }

        // CRBA columns equal RNEA with unit accelerations (minus bias)
        let zero = vec![0.0; n];
        let mut bias = vec![0.0; n];
        arm.rnea(&mut ws, &s.q, &zero, &zero, &mut bias).unwrap();
        for j in 0..n {
            let mut e = vec![0.0; n];
            e[j] = 1.0;
            let mut col = vec![0.0; n];
            arm.rnea(&mut ws, &s.q, &zero, &e, &mut col).unwrap();
            let diff: Vec<f64> = col.iter().zip(&bias).map(|(a, b)| a - b).collect();
            assert!(max_abs(&diff, h.column(j).as_slice()) < 1e-12 * scale, "CRBA column {j}");
        }

        // H' by central differences along q'; C + C^T = H', and x^T (H' - 2C) x = 0
        let eps = 1e-6;
        let qp: Vec<f64> = s.q.iter().zip(&s.qd).map(|(q, v)| q + eps * v).collect();
        let qm: Vec<f64> = s.q.iter().zip(&s.qd).map(|(q, v)| q - eps * v).collect();
        let (mut hp, mut hm) = (DMatrix::zeros(n, n), DMatrix::zeros(n, n));
        arm.mass_matrix(&mut ws, &qp, &mut hp).unwrap();
        arm.mass_matrix(&mut ws, &qm, &mut hm).unwrap();
        let hdot = (hp - hm) / (2.0 * eps);
        coupled |= hdot.abs().max() > 1e-3;
        let sym = &c + c.transpose() - &hdot;
        assert!(sym.abs().max() < 1e-6 * (1.0 + hdot.abs().max()), "C + C^T - H' = {}", sym.abs().max());
        let x = DVector::from_vec(random_vec(&mut rng, n, 1.0));
        let skew = (x.transpose() * (&hdot - &c * 2.0) * &x)[(0, 0)];
        assert!(skew.abs() < 1e-6 * (1.0 + hdot.abs().max()), "x^T (H' - 2C) x = {skew}");

        // Christoffel symmetry C(q, x) y = C(q, y) x
        let (xv, yv) = (random_vec(&mut rng, n, 1.0), random_vec(&mut rng, n, 1.0));
        let (mut cx, mut cy) = (DMatrix::zeros(n, n), DMatrix::zeros(n, n));
        arm.coriolis_matrix(&mut ws, &s.q, &xv, &mut cx).unwrap();
        arm.coriolis_matrix(&mut ws, &s.q, &yv, &mut cy).unwrap();
        assert!(max_abs(&mat_vec(&cx, &yv), &mat_vec(&cy, &xv)) < 1e-12 * scale, "Christoffel symmetry");

        // momentum regressor: Y_p theta = H q'
        arm.momentum_regressor(&mut ws, &s.q, &s.qd, &mut y).unwrap();
        if friction_free {
            assert!(max_abs(&mat_vec(&y, th.as_slice()), &mat_vec(&h, &s.qd)) < 1e-12 * scale, "momentum");
            // Y_g theta = G - C^T q'
            arm.gravity_coriolis_transpose_regressor(&mut ws, &s.q, &s.qd, &mut y).unwrap();
            let expect: Vec<f64> = g.iter().zip(mat_vec(&c.transpose(), &s.qd)).map(|(a, b)| a - b).collect();
            assert!(max_abs(&mat_vec(&y, th.as_slice()), &expect) < 1e-11 * scale, "G - C^T qd");
        }

        // forward dynamics inverts inverse dynamics
        let mut qdd = vec![0.0; n];
        arm.forward_dynamics(&mut ws, &s.q, &s.qd, &tau, &mut qdd).unwrap();
        assert!(max_abs(&qdd, &s.qdd) < 1e-9 * (1.0 + s.qdd.iter().fold(0.0f64, |a, b| a.max(b.abs()))), "forward dynamics");

        // energy: T = q'^T H q' / 2, dU/dq = G
        let t = arm.kinetic_energy(&mut ws, &s.q, &s.qd).unwrap();
        let t2 = 0.5 * DVector::from_column_slice(&s.qd).dot(&DVector::from_vec(mat_vec(&h, &s.qd)));
        assert!((t - t2).abs() < 1e-12 * (1.0 + t.abs()));
        for j in 0..n {
            let (mut qp, mut qm) = (s.q.clone(), s.q.clone());
            qp[j] += 1e-6;
            qm[j] -= 1e-6;
            let du = (arm.potential_energy(&mut ws, &qp).unwrap() - arm.potential_energy(&mut ws, &qm).unwrap()) / 2e-6;
            assert!((du - g[j]).abs() < 1e-6 * (1.0 + g[j].abs()), "dU/dq_{j} = {du} vs G = {}", g[j]);
        }
    }
    coupled
}

#[test]
fn random_trees_satisfy_every_identity() {
    let mut coupled = 0;
    for seed in 0..12 {
        let model = random_tree(2 + (seed as usize % 7), 100 + seed);
        coupled += check_identities(&model, seed, true) as usize;
    }
    // the finite-difference checks of H' compared something that moves, not zeros with zeros
    assert!(coupled >= 10, "only {coupled} of 12 trees had a configuration-dependent H");
}

#[test]
fn rotor_inertia_and_friction_enter_regressor_and_dynamics() {
    let mut model = random_tree(5, 7);
    model.set_rotor_inertia(&[0.1, 0.2, 0.05, 0.3, 0.01]).unwrap();
    model.set_friction(&[0.5, 0.1, 0.2, 0.0, 0.3], &[0.2, 0.1, 0.0, 0.4, 0.05]).unwrap();
    assert_eq!(model.num_parameters(), 10 * 5 + 3 * 5);
    check_identities(&model, 3, false);
    // the momentum regressor carries the rotor inertia: Y_p theta = H q' (H includes I_a)
    let mut ws = model.workspace();
    let n = 5;
    let mut rng = SplitMix64::new(9);
    let s = state(&mut rng, n);
    let mut h = DMatrix::zeros(n, n);
    let mut y = DMatrix::zeros(n, model.num_parameters());
    model.mass_matrix(&mut ws, &s.q, &mut h).unwrap();
    model.momentum_regressor(&mut ws, &s.q, &s.qd, &mut y).unwrap();
    let th = model.parameters();
    assert!(max_abs(&mat_vec(&y, &th), &mat_vec(&h, &s.qd)) < 1e-12);
    // Slotine-Li: friction evaluated at q'_r
    let mut plain = model.clone();
    plain.set_friction(&[0.0; 5], &[0.0; 5]).unwrap();
    let mut y_plain = DMatrix::zeros(n, plain.num_parameters());
    model.regressor(&mut ws, &s.q, &s.qd, &s.qd_r, &s.qdd_r, &mut y).unwrap();
    plain.regressor(&mut ws, &s.q, &s.qd, &s.qd_r, &s.qdd_r, &mut y_plain).unwrap();
    let with = mat_vec(&y, &th);
    let without = mat_vec(&y_plain, &plain.parameters());
    for j in 0..n {
        let sign = if s.qd_r[j] > 0.0 { 1.0 } else { -1.0 };
        let expect = without[j] + model.viscous[j] * s.qd_r[j] + model.coulomb[j] * sign;
        assert!((with[j] - expect).abs() < 1e-12, "friction column of joint {j}");
    }
}

#[test]
fn closed_form_arms_satisfy_every_identity() {
    assert!(check_identities(&Kco89Arm::paper(), 1, true));
    assert!(check_identities(&Pt01Arm::paper(), 2, true));
}

#[test]
fn pt01_closed_form_equals_its_tree() {
    // a 2R planar tree whose link 2 has its centre of mass on its x axis: p3 = m2 l1 c2x
    let model = planar_2r(Vector3::new(0.4, 0.0, 0.0));
    // identify (p1, p2, p3) of the closed form from the tree by matching H at q2 = +-pi/2 and 0
    let mut ws = model.workspace();
    let mut h = DMatrix::zeros(2, 2);
    model.mass_matrix(&mut ws, &[0.0, std::f64::consts::FRAC_PI_2], &mut h).unwrap();
    let (p1, p2) = (h[(0, 0)], h[(1, 1)]);
    model.mass_matrix(&mut ws, &[0.0, 0.0], &mut h).unwrap();
    let p3 = h[(0, 1)] - p2;
    let arm = Pt01Arm::new([p1, p2, p3], [1.0, 1.0]);
    let mut ws2 = arm.workspace();
    let mut rng = SplitMix64::new(5);
    let (mut t1, mut t2) = (vec![0.0; 2], vec![0.0; 2]);
    for _ in 0..10 {
        let s = state(&mut rng, 2);
        model.rnea(&mut ws, &s.q, &s.qd, &s.qdd, &mut t1).unwrap();
        arm.rnea(&mut ws2, &s.q, &s.qd, &s.qdd, &mut t2).unwrap();
        assert!(max_abs(&t1, &t2) < 1e-12, "tree {t1:?} vs closed form {t2:?}");
    }
}

#[test]
fn base_parameter_counts_match_the_papers() {
    // KCO89 arm as a URDF-like tree: planar 2R, horizontal, link 2 centre of mass off its axis
    let kco = planar_2r(Vector3::new(0.4, 0.1, 0.0));
    assert_eq!(base_parameters(&kco, 1e-8).unwrap().count(), 4);
    let names = base_parameters(&kco, 1e-8).unwrap().names;
    assert_eq!(*names, ["link1.Izz + link2.m", "link2.mcx", "link2.mcy", "link2.Izz"]);
    // the closed-form arms are minimal already: 4 and 3
    assert_eq!(base_parameters(&Kco89Arm::paper(), 1e-8).unwrap().count(), 4);
    assert_eq!(base_parameters(&Pt01Arm::paper(), 1e-8).unwrap().count(), 3);
}

#[test]
fn base_regressor_reproduces_the_full_one() {
    for seed in 0..4 {
        let model: Arc<dyn Dynamics> = Arc::new(random_tree(4 + seed as usize, 40 + seed));
        let arm = BaseParameterArm::new(model.clone()).unwrap();
        let n = arm.dof();
        let r = arm.num_parameters();
        assert!(r < model.num_parameters() && r > 0);
        let mut ws = arm.workspace();
        let mut ws_full = model.workspace();
        let mut rng = SplitMix64::new(seed);
        let s = state(&mut rng, n);
        let (mut y_b, mut y) = (DMatrix::zeros(n, r), DMatrix::zeros(n, model.num_parameters()));
        arm.regressor(&mut ws, &s.q, &s.qd, &s.qd_r, &s.qdd_r, &mut y_b).unwrap();
        model.regressor(&mut ws_full, &s.q, &s.qd, &s.qd_r, &s.qdd_r, &mut y).unwrap();
        let full = mat_vec(&y, &model.parameters());
        let reduced = mat_vec(&y_b, &arm.parameters());
        assert!(max_abs(&full, &reduced) < 1e-9 * (1.0 + full.iter().fold(0.0f64, |a, b| a.max(b.abs()))));
        check_identities(&arm, seed, true);
        // the base set is minimal: computing it again on the base arm keeps every column
        assert_eq!(base_parameters(&arm, 1e-8).unwrap().count(), r);
    }
}

#[test]
fn wrong_shapes_and_nan_are_errors_naming_the_argument() {
    let model: Model = random_tree(3, 1);
    let mut ws = model.workspace();
    let mut tau = vec![0.0; 3];
    let e = model.rnea(&mut ws, &[0.0; 2], &[0.0; 3], &[0.0; 3], &mut tau).unwrap_err();
    assert_eq!(e, DynamicsError::Shape { argument: "q".into(), expected: "(3,)".into(), actual: "(2,)".into() });
    let e = model.rnea(&mut ws, &[0.0; 3], &[0.0, f64::NAN, 0.0], &[0.0; 3], &mut tau).unwrap_err();
    assert!(matches!(e, DynamicsError::NonFiniteInput { ref argument, index: 1, .. } if argument == "qd"));
    let mut h = DMatrix::zeros(2, 3);
    let e = model.mass_matrix(&mut ws, &[0.0; 3], &mut h).unwrap_err();
    assert!(e.to_string().contains("expected (3, 3)"), "{e}");
    let mut other = Kco89Arm::paper().workspace();
    assert!(model.rnea(&mut other, &[0.0; 3], &[0.0; 3], &[0.0; 3], &mut tau).is_err());
    let e = Kco89Arm::paper().rnea(&mut other, &[0.0; 3], &[0.0; 2], &[0.0; 2], &mut [0.0; 2]).unwrap_err();
    assert!(matches!(e, DynamicsError::Shape { .. }));
}

#[test]
fn singular_mass_matrix_is_an_error() {
    let mut model = random_tree(2, 3);
    for j in &mut model.joints {
        j.inertia = adaptarm_dynamics::spatial::SpatialInertia::ZERO;
    }
    let mut ws = model.workspace();
    let e = model.forward_dynamics(&mut ws, &[0.0; 2], &[0.0; 2], &[1.0; 2], &mut [0.0; 2]).unwrap_err();
    assert!(matches!(e, DynamicsError::SingularMassMatrix { .. }));
}

#[test]
fn regressor_columns_writes_exactly_the_mapped_columns() {
    use adaptarm_dynamics::regressor::SKIP;
    let tree = random_tree(4, 77);
    let arms: [&dyn Dynamics; 2] = [&tree, &Kco89Arm::paper()];
    for arm in arms {
        let (n, p) = (arm.dof(), arm.num_parameters());
        let mut ws = arm.workspace();
        let mut rng = SplitMix64::new(4);
        let s = state(&mut rng, n);
        let mut full = DMatrix::zeros(n, p);
        arm.regressor(&mut ws, &s.q, &s.qd, &s.qd_r, &s.qdd_r, &mut full).unwrap();
        // keep every third column, in reverse order
        let kept: Vec<usize> = (0..p).filter(|k| k % 3 == 0).collect();
        let mut map = vec![SKIP; p];
        for (out, &k) in kept.iter().rev().enumerate() {
            map[k] = out;
        }
        let mut y = DMatrix::from_element(n, kept.len(), f64::NAN);
        arm.regressor_columns(&mut ws, &s.q, &s.qd, &s.qd_r, &s.qdd_r, &map, &mut y).unwrap();
        for (out, &k) in kept.iter().rev().enumerate() {
            assert_eq!(y.column(out), full.column(k), "column {k}");
        }
        // a map of the wrong length, a target out of range, a matrix of the wrong width
        assert!(matches!(arm.regressor_columns(&mut ws, &s.q, &s.qd, &s.qd_r, &s.qdd_r, &map[1..], &mut y), Err(DynamicsError::Shape { .. })));
        let mut bad = map.clone();
        bad[0] = kept.len();
        assert!(matches!(arm.regressor_columns(&mut ws, &s.q, &s.qd, &s.qd_r, &s.qdd_r, &bad, &mut y), Err(DynamicsError::Shape { .. })));
        let mut narrow = DMatrix::zeros(n, kept.len() - 1);
        assert!(matches!(arm.regressor_columns(&mut ws, &s.q, &s.qd, &s.qd_r, &s.qdd_r, &map, &mut narrow), Err(DynamicsError::Shape { .. })));
    }
}
