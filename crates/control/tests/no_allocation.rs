//! The per-call methods of every controller, adaptation law (with robust modifications on) and
//! trajectory allocate nothing after construction: checked with a counting global allocator.
//! Only the measuring thread counts, so the test harness's own threads cannot disturb it.

use adaptarm_control::{
    kco89_reference, AdaptationInputs, AdaptationLaw, Composite, ComputedTorque, Controller, GainMatrix, Gradient, Kco89Controller, Measurement,
    PassivityBased, PdGravity, ProportionalIntegral, Reference, Robust, SadeghHorowitz, Signals, Sinusoid, SlotineLi, Table, Trajectory, ViaPoints,
};
use adaptarm_testkit::{count_allocations, CountingAllocator};
use nalgebra::DMatrix;

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

/// Allocations made by 100 calls of `f`.
fn count(mut f: impl FnMut()) -> usize {
    count_allocations(|| {
        for _ in 0..100 {
            f();
        }
    })
    .0
}

#[test]
fn per_call_methods_allocate_nothing() {
    let n = 2;
    let (q, qd, q_d, qd_d, qdd_d) = ([0.3, -0.2], [0.5, 1.0], [0.1, 0.1], [0.2, -0.4], [1.0, 2.0]);
    let m = Measurement { t: 0.3, q: &q, qd: &qd };
    let r = Reference { q_d: &q_d, qd_d: &qd_d, qdd_d: &qdd_d };
    let controllers: Vec<Box<dyn Controller>> = vec![
        Box::new(SlotineLi::new(&[2.0, 3.0], &[1.0, 1.0]).unwrap()),
        Box::new(PassivityBased::new(&[2.0, 3.0], &[1.0, 1.0]).unwrap()),
        Box::new(SadeghHorowitz::new(&[2.0, 3.0], &[4.0, 5.0], &[1.0, 1.0], &[1.0, 1.0]).unwrap()),
        Box::new(Kco89Controller::paper()),
        Box::new(ComputedTorque::new(&[2.0, 3.0], &[4.0, 5.0]).unwrap()),
        Box::new(PdGravity::new(&[2.0, 3.0], &[4.0, 5.0]).unwrap()),
    ];
    let mut s = Signals::new(n);
    let mut x = [0.1; 4];
    let mut dx = [0.0; 4];
    for c in &controllers {
        let k = c.state_dim();
        let allocations = count(|| {
            c.initial_state(&m, &r, &mut x[..k]);
            c.signals(&m, &r, &x[..k], &mut s);
            c.state_derivative(&m, &r, &x[..k], &mut dx[..k]);
        });
        assert_eq!(allocations, 0, "{}", c.name());
    }

    let p = 3;
    let phi = DMatrix::from_row_slice(2, 3, &[1.0, 2.0, 0.0, 0.0, -1.0, 3.0]);
    let y_p = DMatrix::from_row_slice(2, 3, &[0.2, -0.1, 0.4, 0.3, 0.5, -0.2]);
    let y_g = DMatrix::from_row_slice(2, 3, &[1.0, 0.0, -0.5, 0.2, 0.1, 0.3]);
    let v = [0.5, -1.0];
    let inputs = AdaptationInputs { t: 0.0, phi: &phi, v: &v, y_p: &y_p, y_g: &y_g, tau: &[0.3, 0.1] };
    let full = DMatrix::from_row_slice(3, 3, &[2.0, 0.3, 0.1, 0.3, 1.0, 0.0, 0.1, 0.0, 0.5]);
    let robust = Robust::new().with_switching_sigma(0.1, 0.01).unwrap().with_projection(&[-0.2; 3], &[0.2; 3]).unwrap().with_dead_zone(1e-3).unwrap();
    let laws: Vec<Box<dyn AdaptationLaw>> = vec![
        Box::new(Gradient::diagonal(&[1.0; 3]).unwrap().with_robust(robust.clone()).unwrap()),
        Box::new(Gradient::matrix(full.clone()).unwrap().with_robust(Robust::new().with_e_modification(0.1).unwrap()).unwrap()),
        Box::new(
            ProportionalIntegral::new(GainMatrix::full("k_i", full.clone()).unwrap(), GainMatrix::full("k", full.clone()).unwrap())
                .unwrap()
                .with_robust(robust.clone())
                .unwrap(),
        ),
        Box::new(
            Composite::new(n, GainMatrix::full("p0", full).unwrap(), 5.0)
                .unwrap()
                .with_forgetting(0.1)
                .unwrap()
                .with_p_bounds(0.1, 10.0)
                .unwrap()
                .with_robust(robust.with_leakage_center(&[0.1; 3]).unwrap())
                .unwrap(),
        ),
    ];
    let theta0 = [0.1, -0.1, 0.05];
    let mut th = vec![0.0; p];
    for mut law in laws {
        let mut x = vec![0.0; law.state_dim()];
        let mut dx = vec![0.0; law.state_dim()];
        let allocations = count(|| {
            law.initial_state(&theta0, &mut x);
            law.initialise_filters(&inputs, &mut x);
            law.check_inputs(&inputs).unwrap();
            law.theta_hat(&x, &inputs, &mut th);
            law.state_derivative(&x, &inputs, &mut dx);
        });
        assert_eq!(allocations, 0, "{}", law.name());
    }

    let trajectories: Vec<Box<dyn Trajectory>> = vec![
        Box::new(kco89_reference()),
        Box::new(Sinusoid::new(&[0.0; 2], &[1.0; 2], &[1.0; 2], &[0.0; 2]).unwrap()),
        Box::new(ViaPoints::new(&[0.0, 1.0, 2.0], &DMatrix::from_row_slice(3, 2, &[0.0, 0.0, 1.0, 0.5, 0.0, 1.0])).unwrap()),
        Box::new(Table::new(&[0.0, 1.0, 2.0], &DMatrix::from_row_slice(3, 2, &[0.0, 0.0, 1.0, 0.5, 0.0, 1.0]), None, None).unwrap()),
    ];
    let (mut a, mut b, mut c) = ([0.0; 2], [0.0; 2], [0.0; 2]);
    for tr in &trajectories {
        let allocations = count(|| {
            for k in 0..30 {
                tr.evaluate(0.1 * k as f64 - 0.5, &mut a, &mut b, &mut c);
            }
        });
        assert_eq!(allocations, 0);
    }
}
