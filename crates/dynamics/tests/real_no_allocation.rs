//! The scalar-generic ABA, regressor and projection allocate nothing after set-up (their
//! workspace and outputs are the caller's), on `f64` and in lanes: a counting global allocator
//! around many calls on a branched random tree.

mod common;

use std::sync::Arc;

use adaptarm_dynamics::base_parameters::BaseParameterArm;
use adaptarm_dynamics::{aba_real, base_column_map, project_real, slotine_li_real, BodyParameters, Lanes, Real, RealWorkspace};
use adaptarm_testkit::{count_allocations, CountingAllocator};

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

fn allocations<R: Real>(reps: usize) -> usize {
    let model = common::random_tree(6, 31);
    let n = model.dof();
    let p = model.num_parameters();
    let arm = BaseParameterArm::new(Arc::new(model.clone())).unwrap();
    let r = arm.base.count();
    let map = base_column_map(&arm.base);
    let params = BodyParameters::<R>::splat(&model);
    let mut ws = RealWorkspace::<R>::new(&model);
    let q: Vec<R> = (0..n).map(|i| R::splat(0.1 * i as f64)).collect();
    let qd: Vec<R> = (0..n).map(|i| R::splat(0.3 - 0.05 * i as f64)).collect();
    let theta: Vec<R> = (0..p).map(|k| R::splat(0.01 * k as f64)).collect();
    let (mut out, mut y, mut y_b, mut theta_b) = (vec![R::zero(); n], vec![R::zero(); n * p], vec![R::zero(); n * r], vec![R::zero(); r]);
    count_allocations(|| {
        for _ in 0..reps {
            let _ = aba_real(&model, &params, &mut ws, &q, &qd, &qd, &mut out).unwrap();
            slotine_li_real(&model, &mut ws, &q, &qd, &q, &qd, None, &mut y).unwrap();
            slotine_li_real(&model, &mut ws, &q, &qd, &q, &qd, Some(&map), &mut y_b).unwrap();
            project_real(&arm.base, &theta, &mut theta_b).unwrap();
        }
    })
    .0
}

#[test]
fn real_algorithms_allocate_nothing() {
    assert_eq!(allocations::<f64>(50), 0, "f64");
    assert_eq!(allocations::<Lanes<4>>(50), 0, "4 lanes");
    assert_eq!(allocations::<Lanes<8>>(50), 0, "8 lanes");
}
