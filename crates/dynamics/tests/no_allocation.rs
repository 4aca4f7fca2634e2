//! The hot-path algorithms allocate nothing after set-up: checked with a counting global allocator
//! around many calls of each, on a branched random tree and on the closed-form arms.

mod common;

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicUsize, Ordering};

use adaptarm_dynamics::base_parameters::BaseParameterArm;
use adaptarm_dynamics::{Dynamics, Kco89Arm};
use nalgebra::DMatrix;

struct Counting;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

thread_local! {
    /// Only the measuring thread counts: the test harness's own threads allocate as they please.
    static COUNTING: Cell<bool> = const { Cell::new(false) };
}

fn count_one() {
    if COUNTING.try_with(|c| c.get()).unwrap_or(false) {
        ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
    }
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count_one();
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count_one();
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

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
    let before = ALLOCATIONS.load(Ordering::SeqCst);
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
    ALLOCATIONS.load(Ordering::SeqCst) - before
}

#[test]
fn algorithms_allocate_nothing_after_set_up() {
    COUNTING.with(|c| c.set(true));
    let tree = common::random_tree(7, 11);
    // the counter itself works: a Vec allocates
    let before = ALLOCATIONS.load(Ordering::SeqCst);
    let v = std::hint::black_box(vec![1.0f64; 16]);
    assert!(ALLOCATIONS.load(Ordering::SeqCst) > before && v.len() == 16);
    assert_eq!(allocations_in_calls(&tree, 100), 0, "tree");
    // forward dynamics both ways: the ABA (through `forward_dynamics` above) and CRBA + Cholesky
    let (mut ws, n) = (tree.workspace(), tree.dof());
    let (q, mut qdd) = (vec![0.2; n], vec![0.0; n]);
    let before = ALLOCATIONS.load(Ordering::SeqCst);
    for _ in 0..100 {
        tree.forward_dynamics_crba(&mut ws, &q, &q, &q, &mut qdd).unwrap();
        tree.forward_dynamics(&mut ws, &q, &q, &q, &mut qdd).unwrap();
    }
    assert_eq!(ALLOCATIONS.load(Ordering::SeqCst) - before, 0, "tree, forward dynamics by CRBA + Cholesky");
    assert_eq!(allocations_in_calls(&Kco89Arm::paper(), 100), 0, "KCO89 arm");
    let base = BaseParameterArm::new(std::sync::Arc::new(tree)).unwrap();
    assert_eq!(allocations_in_calls(&base, 100), 0, "base-parameter arm");
}
