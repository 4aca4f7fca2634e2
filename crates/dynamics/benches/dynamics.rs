//! Criterion benchmarks of the dynamics core on the 7-joint Panda arm (fingers fixed).
//!
//! The Panda is loaded from `ADAPTARM_PANDA_URDF` when set, else from example-robot-data's copy
//! found through `python3`; where neither exists the benchmark uses a built-in chain with the
//! Panda's kinematics (`panda_like`), and says so.

use std::hint::black_box;

use adaptarm_dynamics::spatial::{rpy, SpatialInertia};
use adaptarm_dynamics::{Dynamics, JointKind, Model};
use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::{DMatrix, Matrix3, Vector3};

/// The Panda's joint origins (xyz, rpy), all axes z.
const PANDA_ORIGINS: [([f64; 3], [f64; 3]); 7] = [
    ([0.0, 0.0, 0.333], [0.0, 0.0, 0.0]),
    ([0.0, 0.0, 0.0], [-std::f64::consts::FRAC_PI_2, 0.0, 0.0]),
    ([0.0, -0.316, 0.0], [std::f64::consts::FRAC_PI_2, 0.0, 0.0]),
    ([0.0825, 0.0, 0.0], [std::f64::consts::FRAC_PI_2, 0.0, 0.0]),
    ([-0.0825, 0.384, 0.0], [-std::f64::consts::FRAC_PI_2, 0.0, 0.0]),
    ([0.0, 0.0, 0.0], [std::f64::consts::FRAC_PI_2, 0.0, 0.0]),
    ([0.088, 0.0, 0.0], [std::f64::consts::FRAC_PI_2, 0.0, 0.0]),
];

fn panda_like() -> Model {
    let mut m = Model::new("panda_like", "world");
    for (i, (xyz, r)) in PANDA_ORIGINS.iter().enumerate() {
        let inertia = SpatialInertia::from_com(
            2.0,
            Vector3::new(0.01, -0.02, 0.03),
            Matrix3::new(0.02, 0.001, 0.0, 0.001, 0.03, 0.002, 0.0, 0.002, 0.025),
        );
        let parent = if i == 0 { None } else { Some(i - 1) };
        let pose = (rpy(r[0], r[1], r[2]), Vector3::new(xyz[0], xyz[1], xyz[2]));
        m.add_joint(&format!("joint{}", i + 1), &format!("link{}", i + 1), JointKind::Revolute, parent, pose, Vector3::z(), inertia)
            .expect("valid built-in model");
    }
    m
}

/// The Panda arm with its two finger joints fixed, or the built-in stand-in.
fn panda() -> (Model, &'static str) {
    if let Some(path) = adaptarm_testkit::panda_urdf() {
        let model = adaptarm_dynamics::urdf::model_from_urdf_file(&path)
            .and_then(|m| m.locked(&[("panda_finger_joint1", 0.0), ("panda_finger_joint2", 0.0)]));
        if let Ok(model) = model {
            return (model, "panda.urdf (example-robot-data), fingers fixed");
        }
    }
    (panda_like(), "built-in Panda-like chain")
}

fn bench(c: &mut Criterion) {
    let (model, what) = panda();
    eprintln!("benchmark model: {what}, {} joints", model.dof());
    let n = model.dof();
    let mut ws = model.workspace();
    let q: Vec<f64> = (0..n).map(|i| 0.3 + 0.1 * i as f64).collect();
    let qd: Vec<f64> = (0..n).map(|i| -0.5 + 0.2 * i as f64).collect();
    let qdd: Vec<f64> = (0..n).map(|i| 0.7 - 0.15 * i as f64).collect();
    let qd_r: Vec<f64> = (0..n).map(|i| 0.2 - 0.1 * i as f64).collect();
    let mut tau = vec![0.0; n];
    let mut y = DMatrix::zeros(n, model.num_parameters());
    let mut h = DMatrix::zeros(n, n);
    let mut c_mat = DMatrix::zeros(n, n);
    c.bench_function("panda rnea", |b| {
        b.iter(|| model.rnea(&mut ws, black_box(&q), black_box(&qd), black_box(&qdd), &mut tau).unwrap())
    });
    c.bench_function("panda forward dynamics", |b| {
        b.iter(|| model.forward_dynamics(&mut ws, black_box(&q), black_box(&qd), black_box(&qdd), &mut tau).unwrap())
    });
    c.bench_function("panda forward dynamics by crba + cholesky", |b| {
        b.iter(|| model.forward_dynamics_crba(&mut ws, black_box(&q), black_box(&qd), black_box(&qdd), &mut tau).unwrap())
    });
    c.bench_function("panda slotine-li regressor", |b| {
        b.iter(|| model.regressor(&mut ws, black_box(&q), black_box(&qd), black_box(&qd_r), black_box(&qdd), &mut y).unwrap())
    });
    c.bench_function("panda mass matrix", |b| b.iter(|| model.mass_matrix(&mut ws, black_box(&q), &mut h).unwrap()));
    c.bench_function("panda coriolis matrix", |b| {
        b.iter(|| model.coriolis_matrix(&mut ws, black_box(&q), black_box(&qd), &mut c_mat).unwrap())
    });
    c.bench_function("panda momentum regressor", |b| {
        b.iter(|| model.momentum_regressor(&mut ws, black_box(&q), black_box(&qd), &mut y).unwrap())
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(50).measurement_time(std::time::Duration::from_secs(2)).warm_up_time(std::time::Duration::from_millis(500));
    targets = bench
}
criterion_main!(benches);
