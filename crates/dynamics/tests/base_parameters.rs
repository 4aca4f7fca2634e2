//! The base-parameter set is a property of the arm: the first independent regressor columns in
//! parameter order. It does not change with the sampled states, with the parameters' values or
//! with the columns' scales, and it is what an independent rank computation (SVD of every
//! leading block of columns) says the first basis is.

mod common;

use adaptarm_dynamics::base_parameters::{base_parameters, independent_columns, BaseParameterArm, SplitMix64, DEFAULT_TOL};
use adaptarm_dynamics::urdf::model_from_urdf_file;
use adaptarm_dynamics::{Dynamics, Kco89Arm, Model, Pt01Arm};
use common::{planar_2r, random_tree};
use nalgebra::{DMatrix, Vector3};

/// Inverse-dynamics regressors of `arm` stacked at `samples` states drawn from `seed` with
/// positions in `[-qmax, qmax]` and rates in `[-2, 2]`.
fn stacked(arm: &dyn Dynamics, samples: usize, seed: u64, qmax: f64) -> DMatrix<f64> {
    let (n, p) = (arm.dof(), arm.num_parameters());
    let mut rng = SplitMix64::new(seed);
    let mut ws = arm.workspace();
    let mut y = DMatrix::zeros(n, p);
    let mut w = DMatrix::zeros(samples * n, p);
    for s in 0..samples {
        let q: Vec<f64> = (0..n).map(|_| rng.uniform(-qmax, qmax)).collect();
        let qd: Vec<f64> = (0..n).map(|_| rng.uniform(-2.0, 2.0)).collect();
        let qdd: Vec<f64> = (0..n).map(|_| rng.uniform(-2.0, 2.0)).collect();
        arm.regressor(&mut ws, &q, &qd, &qd, &qdd, &mut y).unwrap();
        w.view_mut((s * n, 0), (n, p)).copy_from(&y);
    }
    w
}

fn max_abs_diff(a: &DMatrix<f64>, b: &DMatrix<f64>) -> f64 {
    assert_eq!(a.shape(), b.shape());
    (a - b).abs().max()
}

/// The arms of these tests: random trees, the planar 2R, the papers' closed-form arms, and the
/// example-robot-data robots where installed.
fn arms() -> Vec<(String, Box<dyn Dynamics>)> {
    let mut out: Vec<(String, Box<dyn Dynamics>)> = Vec::new();
    for seed in 0..6 {
        out.push((format!("random tree {seed}"), Box::new(random_tree(3 + seed as usize, 70 + seed))));
    }
    out.push(("planar 2R".into(), Box::new(planar_2r(Vector3::new(0.4, 0.1, 0.0)))));
    out.push(("KCO89".into(), Box::new(Kco89Arm::paper())));
    out.push(("PT01".into(), Box::new(Pt01Arm::paper())));
    if let Some(dir) = adaptarm_testkit::example_robot_data_dir() {
        for rel in ["panda_description/urdf/panda.urdf", "ur_description/urdf/ur5_robot.urdf"] {
            out.push((rel.into(), Box::new(model_from_urdf_file(dir.join(rel)).unwrap())));
        }
    }
    out
}

#[test]
fn the_kept_columns_are_the_first_basis_by_an_independent_computation() {
    // the first basis in column order is the one whose columns are independent (SVD) and where
    // every other column lies in the span of the kept columns before it (nalgebra's QR)
    for (name, arm) in arms() {
        let w = stacked(arm.as_ref(), 3 * arm.num_parameters() / arm.dof() + 20, 1, 3.0);
        let bp = base_parameters(arm.as_ref(), DEFAULT_TOL).unwrap();
        let kept = w.select_columns(bp.independent.iter());
        let sv = kept.clone().svd(false, false).singular_values;
        let (lo, hi) = (sv.iter().copied().fold(f64::INFINITY, f64::min), sv.iter().copied().fold(0.0, f64::max));
        assert!(lo > 1e-6 * hi, "{name}: the kept columns are nearly dependent (singular values {lo:e} .. {hi:e})");
        let q = kept.qr().q();
        for j in 0..w.ncols() {
            if bp.independent.contains(&j) {
                continue;
            }
            let k = bp.independent.iter().filter(|&&c| c < j).count();
            let qk = q.columns(0, k);
            let wj = w.column(j);
            let residual = (wj - qk * (qk.transpose() * wj)).norm();
            assert!(residual <= 1e-9 * wj.norm().max(1e-300) || wj.norm() <= 1e-9 * hi, "{name}: column {j} is not in the span of the {k} kept columns before it (residual {residual:e} of {:e})", wj.norm());
        }
    }
}

#[test]
fn the_set_and_map_do_not_depend_on_the_sampled_states() {
    for (name, arm) in arms() {
        let bp = base_parameters(arm.as_ref(), DEFAULT_TOL).unwrap();
        let p = arm.num_parameters();
        for (seed, samples, qmax) in [(11, 3 * p / arm.dof() + 20, 3.0), (12, 2 * p / arm.dof() + 5, 1.0), (13, 40 + p, 6.0)] {
            let w = stacked(arm.as_ref(), samples, seed, qmax);
            let (independent, map) = independent_columns(&w, DEFAULT_TOL);
            assert_eq!(independent, *bp.independent, "{name}, states from seed {seed}");
            let scale = bp.map.abs().max().max(1.0);
            assert!(max_abs_diff(&map, &bp.map) < 1e-8 * scale, "{name}, seed {seed}: map differs by {:e}", max_abs_diff(&map, &bp.map));
        }
    }
}

#[test]
fn the_set_and_map_do_not_depend_on_the_parameter_values_or_the_columns_scales() {
    for (name, arm) in arms() {
        let bp = base_parameters(arm.as_ref(), DEFAULT_TOL).unwrap();
        let w = stacked(arm.as_ref(), 3 * arm.num_parameters() / arm.dof() + 20, 5, 3.0);
        // a column in other units (x s_j, within three decades) is the same column: the same set, and
        // map'[i, j] = map[i, j] s_j / s_(independent i)
        let mut rng = SplitMix64::new(9);
        let s: Vec<f64> = (0..w.ncols()).map(|_| 10f64.powf(rng.uniform(-1.5, 1.5))).collect();
        let mut ws = w.clone();
        for (j, sj) in s.iter().enumerate() {
            ws.column_mut(j).scale_mut(*sj);
        }
        let (independent, map) = independent_columns(&ws, DEFAULT_TOL);
        assert_eq!(independent, *bp.independent, "{name}: scaled columns");
        for (i, &k) in independent.iter().enumerate() {
            for j in 0..w.ncols() {
                let expected = bp.map[(i, j)] * s[j] / s[k];
                assert!((map[(i, j)] - expected).abs() <= 1e-7 * expected.abs().max(1e-3), "{name}: map[{i}, {j}] {} vs {expected}", map[(i, j)]);
            }
        }
    }
    // an arm with other inertial parameters has the same set, names' structure and map
    for seed in 0..4 {
        let tree = random_tree(4 + seed as usize, 90 + seed);
        let other: Vec<f64> = tree.parameters().iter().map(|x| 0.7 * x).collect();
        let (a, b) = (base_parameters(&tree, DEFAULT_TOL).unwrap(), base_parameters(&tree.with_parameters(&other).unwrap(), DEFAULT_TOL).unwrap());
        assert_eq!(a.independent, b.independent);
        assert_eq!(a.map, b.map, "the map is computed from the kinematics alone");
        assert_eq!(a.names, b.names);
    }
}

#[test]
fn a_distal_mass_is_regrouped_into_the_proximal_parameters() {
    // planar 2R with link 1 of length 1 (horizontal, so link 1's mass moments do nothing): the
    // textbook set {Izz1 + m2 l1^2, mcx2, mcy2, Izz2}
    let arm = planar_2r(Vector3::new(0.4, 0.1, 0.0));
    let bp = base_parameters(&arm, DEFAULT_TOL).unwrap();
    assert_eq!(*bp.names, ["link1.Izz + link2.m", "link2.mcx", "link2.mcy", "link2.Izz"]);
    // every dependent column is a combination of kept columns before it only
    for (i, &k) in bp.independent.iter().enumerate() {
        for j in 0..k {
            if !bp.independent.contains(&j) {
                assert_eq!(bp.map[(i, j)], 0.0, "base parameter {i} takes column {j} from before its own column {k}");
            }
        }
    }
}

#[test]
fn every_entry_point_gives_the_same_set() {
    // BaseParameterArm::new and base_parameters agree to the last bit
    let tree: Model = random_tree(6, 3);
    let arm = BaseParameterArm::new(std::sync::Arc::new(tree.clone())).unwrap();
    assert_eq!(arm.base, base_parameters(&tree, DEFAULT_TOL).unwrap());
}

#[test]
fn a_base_arm_shares_its_names_and_arms_of_one_set_share_them_too() {
    // the shared names are the names, and the set's own Arc: copies of an arm with other
    // parameters (as a batch's runs make them) hand out the same one
    let tree: Model = random_tree(6, 3);
    let arm = BaseParameterArm::new(std::sync::Arc::new(tree.clone())).unwrap();
    let names = arm.shared_parameter_names();
    assert_eq!(*names, arm.parameter_names());
    assert!(std::sync::Arc::ptr_eq(&names, &arm.base.names));
    let scaled: Vec<f64> = tree.parameters().iter().map(|x| 1.3 * x).collect();
    let other = BaseParameterArm::with_base(std::sync::Arc::new(tree.with_parameters(&scaled).unwrap()), arm.base.clone()).unwrap();
    assert!(std::sync::Arc::ptr_eq(&other.shared_parameter_names(), &names));
    // an arm without shared names makes them afresh, equal to its names
    assert_eq!(*tree.shared_parameter_names(), tree.parameter_names());
}
