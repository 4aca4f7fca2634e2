//! Criterion benchmarks of the frame algorithms on the Panda's end effector (`panda_hand`, fingers
//! locked with `Model::locked`): its world Jacobian (target <= 0.3 us), the other references,
//! the bias acceleration `J' q'` and all three outputs of `frame_kinematics` in one pass.
//!
//! The Panda is loaded from `ADAPTARM_PANDA_URDF` when set, else from example-robot-data's copy
//! found through `python3`; without either there is nothing to measure, and the benchmark says so.

use std::hint::black_box;

use adaptarm_dynamics::{Dynamics, Reference};
use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::DMatrix;

fn bench(c: &mut Criterion) {
    let Some(path) = adaptarm_testkit::panda_urdf() else {
        eprintln!("frames benchmark skipped: no Panda URDF (set ADAPTARM_PANDA_URDF or install example-robot-data)");
        return;
    };
    let model = adaptarm_dynamics::urdf::model_from_urdf_file(&path)
        .and_then(|m| m.locked(&[("panda_finger_joint1", 0.0), ("panda_finger_joint2", 0.0)]))
        .expect("the Panda loads and its fingers lock");
    let hand = model.frame_id("panda_hand").expect("the Panda has a panda_hand link");
    let n = model.dof();
    eprintln!("benchmark model: panda.urdf (example-robot-data), fingers locked, {n} joints; frame panda_hand");
    let mut ws = model.workspace();
    let q: Vec<f64> = (0..n).map(|i| 0.3 + 0.1 * i as f64).collect();
    let qd: Vec<f64> = (0..n).map(|i| -0.5 + 0.2 * i as f64).collect();
    let mut j = DMatrix::zeros(6, n);
    let mut bias = [0.0; 6];
    for (name, reference) in [
        ("panda hand jacobian world", Reference::World),
        ("panda hand jacobian local_world_aligned", Reference::LocalWorldAligned),
        ("panda hand jacobian local", Reference::Local),
    ] {
        c.bench_function(name, |b| {
            b.iter(|| model.frame_jacobian(&mut ws, black_box(&q), black_box(hand), reference, &mut j).unwrap())
        });
    }
    c.bench_function("panda hand placement", |b| b.iter(|| model.frame_placement(&mut ws, black_box(&q), black_box(hand)).unwrap()));
    c.bench_function("panda hand bias acceleration local_world_aligned", |b| {
        b.iter(|| {
            model.frame_bias_acceleration(&mut ws, black_box(&q), black_box(&qd), hand, Reference::LocalWorldAligned, &mut bias).unwrap()
        })
    });
    c.bench_function("panda hand frame_kinematics local_world_aligned", |b| {
        b.iter(|| {
            model.frame_kinematics(&mut ws, black_box(&q), black_box(&qd), hand, Reference::LocalWorldAligned, &mut j, &mut bias).unwrap()
        })
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(50).measurement_time(std::time::Duration::from_secs(2)).warm_up_time(std::time::Duration::from_millis(500));
    targets = bench
}
criterion_main!(benches);
