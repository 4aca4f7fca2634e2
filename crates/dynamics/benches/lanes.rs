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
use adaptarm_dynamics::{aba_real, base_column_map, slotine_li_products_real, slotine_li_real, BodyParameters, Dynamics, Lanes, Model, Real, RealWorkspace};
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
    theta: Vec<R>,
    y_t_s: Vec<R>,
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
            theta: state(r, 0.5, 0.01),
            y_t_s: vec![R::zero(); r],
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

/// `Y_b theta` and `Y_b^T s` in `O(n)` (regressor_products_real.rs), with `tau` for `theta`'s
/// first entries and `qdd` for the products' outputs (the numbers do not matter for the cost).
#[inline(always)]
fn products_case<R: Real>(model: &Model, map: &[usize], c: &mut Case<R>) {
    let r = c.theta.len();
    slotine_li_products_real(model, &mut c.ws, &c.q, &c.qd, &c.qd_r, &c.qdd_r, Some(map), &c.theta, &c.tau, &mut c.qdd, &mut c.y_t_s[..r]).unwrap()
}

/// The same two products from the formed `Y_b` (the regressor, then the two matrix-vector
/// products as the lane step took them before the products).
#[inline(always)]
fn regressor_products_case<R: Real>(model: &Model, map: &[usize], c: &mut Case<R>) {
    slotine_li_real(model, &mut c.ws, &c.q, &c.qd, &c.qd_r, &c.qdd_r, Some(map), &mut c.y_b).unwrap();
    let (n, r) = (c.q.len(), c.theta.len());
    for i in 0..n {
        let mut sum = R::zero();
        for j in 0..r {
            sum = c.y_b[j * n + i].mul_add(c.theta[j], sum);
        }
        c.qdd[i] = sum;
    }
    for j in 0..r {
        let mut dot = R::zero();
        for i in 0..n {
            dot = c.y_b[j * n + i].mul_add(c.tau[i], dot);
        }
        c.y_t_s[j] = dot;
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn products_avx2(model: &Model, map: &[usize], c: &mut Case<Lanes<4>>) {
    products_case(model, map, c)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn regressor_products_avx2(model: &Model, map: &[usize], c: &mut Case<Lanes<4>>) {
    regressor_products_case(model, map, c)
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
#[target_feature(enable = "avx2,fma")]
fn aba_avx2(model: &Model, c: &mut Case<Lanes<4>>) -> <Lanes<4> as Real>::Mask {
    aba_case(model, c)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn regressor_avx2(model: &Model, map: &[usize], c: &mut Case<Lanes<4>>) {
    regressor_case(model, map, c)
}

/// The state and gains of one control step of the Panda Slotine-Li sampled structure, per lane.
struct Step<R: Real> {
    case: Case<R>,
    /// The state every call starts from (`q`, `q'`, `theta^`).
    start: (Vec<R>, Vec<R>, Vec<R>),
    theta: Vec<R>,
    s: Vec<R>,
    k: [Vec<R>; 4],
    v: [Vec<R>; 4],
    q_stage: Vec<R>,
}

/// The arithmetic of one 1 kHz control step of the README's Panda Slotine-Li case, for the cost
/// floor only (not the engine's step, which the lanes have not taken over yet): the base
/// regressor `Y_b(q, q', q'_r, q''_r)`, `tau = Y_b theta^ - K_D s`, the gradient law's Euler
/// update `theta^ -= T Gamma Y_b^T s`, then one RK4 step of the arm with `tau` held (four ABAs).
#[inline(always)]
fn control_step<R: Real>(model: &Model, map: &[usize], st: &mut Step<R>) {
    let n = model.dof();
    let r = st.theta.len();
    let (lambda, kd, gamma_t, h) = (R::splat(5.0), R::splat(10.0), R::splat(1e-3 * 0.5), 1e-3);
    let c = &mut st.case;
    // every call from the same state: the bench repeats one step, and a state left to drift
    // leaves the vectorised `sin_cos`'s range (the libm's `sincos` was 9 % of this case's
    // profile before), so the case would time more than one control step's arithmetic
    c.q.copy_from_slice(&st.start.0);
    c.qd.copy_from_slice(&st.start.1);
    st.theta.copy_from_slice(&st.start.2);
    for i in 0..n {
        // reference at rest: q'_r = -lambda e, q''_r = -lambda e', s = q' - q'_r
        c.qd_r[i] = -lambda * (c.q[i] - R::splat(0.1));
        c.qdd_r[i] = -lambda * c.qd[i];
        st.s[i] = c.qd[i] - c.qd_r[i];
    }
    slotine_li_real(model, &mut c.ws, &c.q, &c.qd, &c.qd_r, &c.qdd_r, Some(map), &mut c.y_b).unwrap();
    for i in 0..n {
        let mut t = R::zero() - kd * st.s[i];
        for k in 0..r {
            t += c.y_b[k * n + i] * st.theta[k];
        }
        c.tau[i] = t;
    }
    for k in 0..r {
        let mut d = R::zero();
        for i in 0..n {
            d += c.y_b[k * n + i] * st.s[i];
        }
        st.theta[k] -= gamma_t * d;
    }
    // RK4 of (q, q') with tau held: stage j has velocity v_j and acceleration k_j = ABA(q_j, v_j, tau)
    let (h2, hr, h6, two) = (R::splat(0.5 * h), R::splat(h), R::splat(h / 6.0), R::splat(2.0));
    aba_real(model, &c.params, &mut c.ws, &c.q, &c.qd, &c.tau, &mut st.k[0]).unwrap();
    st.v[0].copy_from_slice(&c.qd);
    for (j, scale) in [(1usize, h2), (2, h2), (3, hr)] {
        for i in 0..n {
            st.q_stage[i] = c.q[i] + scale * st.v[j - 1][i];
            st.v[j][i] = c.qd[i] + scale * st.k[j - 1][i];
        }
        let (_, todo) = st.k.split_at_mut(j);
        aba_real(model, &c.params, &mut c.ws, &st.q_stage, &st.v[j], &c.tau, &mut todo[0]).unwrap();
    }
    for i in 0..n {
        c.q[i] += h6 * (st.v[0][i] + two * (st.v[1][i] + st.v[2][i]) + st.v[3][i]);
        c.qd[i] += h6 * (st.k[0][i] + two * (st.k[1][i] + st.k[2][i]) + st.k[3][i]);
    }
}

impl<R: Real> Step<R> {
    fn new(model: &Model, base: &BaseParameterArm) -> Self {
        let n = model.dof();
        let r = base.base.count();
        let z = || vec![R::zero(); n];
        let case = Case::new(model, r);
        let theta: Vec<R> = base.base.values.iter().map(|&x| R::splat(x * 0.8)).collect();
        Step {
            start: (case.q.clone(), case.qd.clone(), theta.clone()),
            case,
            theta,
            s: z(),
            k: [z(), z(), z(), z()],
            v: [z(), z(), z(), z()],
            q_stage: z(),
        }
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
fn step_avx512(model: &Model, map: &[usize], st: &mut Step<Lanes<8>>) {
    control_step(model, map, st)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn step_avx2(model: &Model, map: &[usize], st: &mut Step<Lanes<4>>) {
    control_step(model, map, st)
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
        if std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma") {
            let mut c4 = Case::<Lanes<4>>::new(&model, r);
            g.throughput(Throughput::Elements(4));
            // SAFETY: the CPU has AVX2 and FMA (checked above)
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
        if std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma") {
            let mut c4 = Case::<Lanes<4>>::new(&model, r);
            g.throughput(Throughput::Elements(4));
            // SAFETY: the CPU has AVX2 and FMA (checked above)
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

    // Y_b theta and Y_b^T s: in O(n) (regressor_products_real.rs) against the formed Y_b
    let mut g = c.benchmark_group("lanes_panda_base_regressor_products");
    g.throughput(Throughput::Elements(1));
    g.bench_function("products_real_f64", |b| b.iter(|| products_case(&model, &map, black_box(&mut one))));
    g.bench_function("regressor_then_products_real_f64", |b| b.iter(|| regressor_products_case(&model, &map, black_box(&mut one))));
    #[cfg(target_arch = "x86_64")]
    {
        if std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma") {
            let mut c4 = Case::<Lanes<4>>::new(&model, r);
            g.throughput(Throughput::Elements(4));
            // SAFETY: the CPU has AVX2 and FMA (checked above)
            g.bench_function("products_lanes4_avx2", |b| b.iter(|| unsafe { products_avx2(&model, &map, black_box(&mut c4)) }));
            // SAFETY: as above
            g.bench_function("regressor_then_products_lanes4_avx2", |b| b.iter(|| unsafe { regressor_products_avx2(&model, &map, black_box(&mut c4)) }));
        }
    }
    g.finish();

    // one control step per run (the cost floor of the lanes, see `control_step`)
    let mut g = c.benchmark_group("lanes_panda_slotine_li_step_floor");
    g.throughput(Throughput::Elements(1));
    let mut s1 = Step::<f64>::new(&model, &arm);
    g.bench_function("real_f64", |b| b.iter(|| control_step(&model, &map, black_box(&mut s1))));
    #[cfg(target_arch = "x86_64")]
    {
        if std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma") {
            let mut s4 = Step::<Lanes<4>>::new(&model, &arm);
            g.throughput(Throughput::Elements(4));
            // SAFETY: the CPU has AVX2 and FMA (checked above)
            g.bench_function("lanes4_avx2", |b| b.iter(|| unsafe { step_avx2(&model, &map, black_box(&mut s4)) }));
        }
        if std::is_x86_feature_detected!("avx512f") {
            let mut s8 = Step::<Lanes<8>>::new(&model, &arm);
            g.throughput(Throughput::Elements(8));
            // SAFETY: the CPU has AVX-512F (checked above)
            g.bench_function("lanes8_avx512", |b| b.iter(|| unsafe { step_avx512(&model, &map, black_box(&mut s8)) }));
        }
    }
    g.finish();
}

criterion_group!(benches, bench);criterion_main!(benches);
