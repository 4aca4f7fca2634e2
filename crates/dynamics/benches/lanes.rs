//! Criterion benchmarks of the scalar-generic ABA and base-form Slotine-Li regressor
//! (aba_real.rs, regressor_real.rs) on the Panda (fingers fixed): per run, on `f64` and in SIMD
//! lanes (8 of AVX-512F, 4 of AVX2, where the CPU has them), beside the `f64` algorithms of
//! `Model` (aba.rs, and a `BaseParameterArm`'s regressor). Throughput is in runs (one ABA or
//! one regressor of one run per element), so criterion's elements/s is evaluations per second.
//!
//! The Panda is `ADAPTARM_PANDA_URDF` or example-robot-data's copy (found through `python3`).

use std::hint::black_box;
use std::sync::Arc;

use adaptarm_dynamics::base_parameters::BaseParameterArm;
use adaptarm_dynamics::{aba_real, base_column_map, slotine_li_real, BodyParameters, Dynamics, Lanes, Model, Real, RealWorkspace};
use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use nalgebra::DMatrix;

fn panda() -> Model {
    let path = adaptarm_testkit::panda_urdf().expect("the Panda's URDF (set ADAPTARM_PANDA_URDF)");
    adaptarm_dynamics::urdf::model_from_urdf_file(path)
        .and_then(|m| m.locked(&[("panda_finger_joint1", 0.0), ("panda_finger_joint2", 0.0)]))
        .expect("panda.urdf loads")
}

/// One state per lane: `q, q', tau` (and `q'_r, q''_r`) differ from lane to lane.
fn state<R: Real>(n: usize, base: f64, step: f64) -> Vec<R> {
    (0..n).map(|i| {
        let mut x = R::splat(0.0);
        for k in 0..R::LANES {
            x.set_lane(k, base + step * i as f64 + 0.01 * k as f64);
        }
        x
    }).collect()
}

struct Case<R: Real> {
    params: BodyParameters<R>,
    ws: RealWorkspace<R>,
    q: Vec<R>,
    qd: Vec<R>,
    tau: Vec<R>,
    qdd: Vec<R>,
    qd_r: Vec<R>,
    qdd_r: Vec<R>,
    y_b: Vec<R>,
}

impl<R: Real> Case<R> {
    fn new(model: &Model, r: usize) -> Self {
        let n = model.dof();
        Case {
            params: BodyParameters::splat(model),
            ws: RealWorkspace::new(model),
            q: state(n, 0.3, 0.1),
            qd: state(n, -0.5, 0.2),
            tau: state(n, 1.0, -0.4),
            qdd: vec![R::zero(); n],
            qd_r: state(n, 0.2, -0.1),
            qdd_r: state(n, 0.7, -0.15),
            y_b: vec![R::zero(); n * r],
        }
    }
}

#[inline(always)]
fn aba_case<R: Real>(model: &Model, c: &mut Case<R>) -> R::Mask {
    aba_real(model, &c.params, &mut c.ws, &c.q, &c.qd, &c.tau, &mut c.qdd).unwrap()
}

#[inline(always)]
fn regressor_case<R: Real>(model: &Model, map: &[usize], c: &mut Case<R>) {
    slotine_li_real(model, &mut c.ws, &c.q, &c.qd, &c.qd_r, &c.qdd_r, Some(map), &mut c.y_b).unwrap()
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
fn aba_avx512(model: &Model, c: &mut Case<Lanes<8>>) -> <Lanes<8> as Real>::Mask {
    aba_case(model, c)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
fn regressor_avx512(model: &Model, map: &[usize], c: &mut Case<Lanes<8>>) {
    regressor_case(model, map, c)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn aba_avx2(model: &Model, c: &mut Case<Lanes<4>>) -> <Lanes<4> as Real>::Mask {
    aba_case(model, c)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn regressor_avx2(model: &Model, map: &[usize], c: &mut Case<Lanes<4>>) {
    regressor_case(model, map, c)
}

fn bench(c: &mut Criterion) {
    let model = panda();
    let n = model.dof();
    let arm = BaseParameterArm::new(Arc::new(model.clone())).unwrap();
    let r = arm.base.count();
    let map = base_column_map(&arm.base);
    eprintln!("Panda, {n} joints, {r} base parameters");

    let mut g = c.benchmark_group("lanes_panda_aba");
    g.throughput(Throughput::Elements(1));
    {
        let mut ws = model.workspace();
        let one = Case::<f64>::new(&model, r);
        let mut qdd = vec![0.0; n];
        g.bench_function("model_f64", |b| b.iter(|| model.forward_dynamics(&mut ws, black_box(&one.q), &one.qd, &one.tau, &mut qdd).unwrap()));
    }
    let mut one = Case::<f64>::new(&model, r);
    g.bench_function("real_f64", |b| b.iter(|| black_box(aba_case(&model, black_box(&mut one)))));
    #[cfg(target_arch = "x86_64")]
    {
        if std::is_x86_feature_detected!("avx2") {
            let mut c4 = Case::<Lanes<4>>::new(&model, r);
            g.throughput(Throughput::Elements(4));
            // SAFETY: the CPU has AVX2 (checked above)
            g.bench_function("lanes4_avx2", |b| b.iter(|| black_box(unsafe { aba_avx2(&model, black_box(&mut c4)) })));
        }
        if std::is_x86_feature_detected!("avx512f") {
            let mut c8 = Case::<Lanes<8>>::new(&model, r);
            g.throughput(Throughput::Elements(8));
            // SAFETY: the CPU has AVX-512F (checked above)
            g.bench_function("lanes8_avx512", |b| b.iter(|| black_box(unsafe { aba_avx512(&model, black_box(&mut c8)) })));
        }
    }
    g.finish();

    let mut g = c.benchmark_group("lanes_panda_base_regressor");
    g.throughput(Throughput::Elements(1));
    {
        let mut ws = arm.workspace();
        let one = Case::<f64>::new(&model, r);
        let mut y = DMatrix::zeros(n, r);
        g.bench_function("model_f64", |b| b.iter(|| arm.regressor(&mut ws, black_box(&one.q), &one.qd, &one.qd_r, &one.qdd_r, &mut y).unwrap()));
    }
    g.bench_function("real_f64", |b| b.iter(|| regressor_case(&model, &map, black_box(&mut one))));
    #[cfg(target_arch = "x86_64")]
    {
        if std::is_x86_feature_detected!("avx2") {
            let mut c4 = Case::<Lanes<4>>::new(&model, r);
            g.throughput(Throughput::Elements(4));
            // SAFETY: the CPU has AVX2 (checked above)
            g.bench_function("lanes4_avx2", |b| b.iter(|| unsafe { regressor_avx2(&model, &map, black_box(&mut c4)) }));
        }
        if std::is_x86_feature_detected!("avx512f") {
            let mut c8 = Case::<Lanes<8>>::new(&model, r);
            g.throughput(Throughput::Elements(8));
            // SAFETY: the CPU has AVX-512F (checked above)
            g.bench_function("lanes8_avx512", |b| b.iter(|| unsafe { regressor_avx512(&model, &map, black_box(&mut c8)) }));
        }
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
