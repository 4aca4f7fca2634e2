//! The hot-path algorithms allocate nothing after set-up: checked with a counting global allocator
//! around many calls of each, on a branched random tree and on the closed-form arms.

mod common;

use adaptarm_dynamics::base_parameters::BaseParameterArm;
use adaptarm_dynamics::{Dynamics, Kco89Arm, Model, Reference, Workspace};
use adaptarm_testkit::{count_allocations, CountingAllocator};
use nalgebra::DMatrix;

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

/// Calls every algorithm of `arm` `reps` times and returns how many allocations happened.
fn allocations_in_calls(arm: &dyn Dynamics, reps: usize) -> usize {
    let n = arm.dof();
    let p = arm.num_parameters();
    let mut ws = arm.workspace();
    let q: Vec<f64> = (0..n).map(|i| 0.1 * i as f64).collect();
    let qd: Vec<f64> = (0..n).map(|i| 0.3 - 0.05 * i as f64).collect();
    let mut out = vec![0.0; n];
    let mut h = DMatrix::zeros(n, n);
    let mut y = DMatrix::zeros(n, p);
    count_allocations(|| {
        for _ in 0..reps {
            arm.rnea(&mut ws, &q, &qd, &qd, &mut out).unwrap();
            arm.forward_dynamics(&mut ws, &q, &qd, &qd, &mut out).unwrap();
            arm.mass_matrix(&mut ws, &q, &mut h).unwrap();
            arm.coriolis_matrix(&mut ws, &q, &qd, &mut h).unwrap();
            arm.gravity(&mut ws, &q, &mut out).unwrap();
            arm.regressor(&mut ws, &q, &qd, &q, &qd, &mut y).unwrap();
            arm.momentum_regressor(&mut ws, &q, &qd, &mut y).unwrap();
            arm.gravity_coriolis_transpose_regressor(&mut ws, &q, &qd, &mut y).unwrap();
            let _ = arm.kinetic_energy(&mut ws, &q, &qd).unwrap() + arm.potential_energy(&mut ws, &q).unwrap();
        }
    })
    .0
}

#[test]
fn algorithms_allocate_nothing_after_set_up() {
    let tree = common::random_tree(7, 11);
    // the counter itself works: a Vec allocates
    let (n, v) = count_allocations(|| std::hint::black_box(vec![1.0f64; 16]));
    assert!(n > 0 && v.len() == 16);
    assert_eq!(allocations_in_calls(&tree, 100), 0, "tree");
    // forward dynamics both ways: the ABA (through `forward_dynamics` above) and CRBA + Cholesky
    let (mut ws, n) = (tree.workspace(), tree.dof());
    let (q, mut qdd) = (vec![0.2; n], vec![0.0; n]);
    let (n, _) = count_allocations(|| {
        for _ in 0..100 {
            tree.forward_dynamics_crba(&mut ws, &q, &q, &q, &mut qdd).unwrap();
            tree.forward_dynamics(&mut ws, &q, &q, &q, &mut qdd).unwrap();
        }
    });
    assert_eq!(n, 0, "tree, forward dynamics by CRBA + Cholesky");
    assert_eq!(allocations_in_calls(&Kco89Arm::paper(), 100), 0, "KCO89 arm");
    let base = BaseParameterArm::new(std::sync::Arc::new(tree)).unwrap();
    assert_eq!(allocations_in_calls(&base, 100), 0, "base-parameter arm");
}

/// Calls every frame algorithm of `model` on every frame and reference, `reps` times, with `ws`.
fn allocations_in_frame_calls(model: &Model, ws: &mut Workspace, reps: usize) -> usize {
    let n = model.dof();
    let q: Vec<f64> = (0..n).map(|i| 0.1 * i as f64).collect();
    let qd: Vec<f64> = (0..n).map(|i| 0.3 - 0.05 * i as f64).collect();
    let mut j = DMatrix::zeros(6, n);
    let mut bias = [0.0; 6];
    count_allocations(|| {
        for _ in 0..reps {
            for f in 0..model.frames().len() {
                for r in Reference::ALL {
                    let _ = model.frame_placement(ws, &q, f).unwrap();
                    model.frame_jacobian(ws, &q, f, r, &mut j).unwrap();
                    model.frame_bias_acceleration(ws, &q, &qd, f, r, &mut bias).unwrap();
                    let _ = model.frame_kinematics(ws, &q, &qd, f, r, &mut j, &mut bias).unwrap();
                }
            }
        }
    })
    .0
}

#[test]
fn frame_algorithms_allocate_nothing_after_set_up() {
    let mut tree = common::random_tree(7, 12);
    tree.add_frame("grasp", 5, (nalgebra::Matrix3::identity(), nalgebra::Vector3::new(0.1, 0.0, 0.2))).unwrap();
    let mut ws = tree.workspace();
    assert_eq!(allocations_in_frame_calls(&tree, &mut ws, 20), 0, "tree");
    // through a base-parameter arm's kinematics, with its workspace
    let base = BaseParameterArm::new(std::sync::Arc::new(tree)).unwrap();
    let mut ws = base.workspace();
    let model = base.kinematics().unwrap();
    assert_eq!(allocations_in_frame_calls(model, &mut ws, 20), 0, "base-parameter arm");
}
