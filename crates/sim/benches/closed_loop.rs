//! Criterion benchmarks of the closed loop:
//!
//! * `kco89_2s_rk4_1khz`: the KCO89-sim case (2 s, continuous time, RK4 at 1 kHz, monitors on,
//!   every row logged), set-up included; and the same with monitors off.
//! * `panda_slotine_li_1khz`: a Panda (URDF, fingers fixed) Slotine-Li closed loop with gradient
//!   adaptation on the base parameters, 1 kHz, one RK4 plant step per control step; reported per
//!   control step (criterion's throughput: 1000 steps per iteration).
//! * `panda_stack_step`: one `ControllerStack::step` for the Panda (Slotine-Li, gradient law on
//!   the base parameters, measured velocity): the controller alone, as a user's loop calls it.
//! * `batch_10000_kco89`: 10,000 KCO89 runs with varied gains over all cores (2e7 plant steps).
//! * `batch_10000_kco89_lanes`: the same 10,000 runs as scenarios through `run_batch_with`, runs
//!   stepped together in SIMD lanes (the best instruction set of the CPU; issue 11), and
//!   `kco89_lane_code_one_run`: one KCO89 run (monitors on, every row) in the lane code on `f64`.
//! * `kco89_floor`: the same KCO89 case hand-fused into one fixed-size function
//!   (`benches/floor/kco89.rs`), single-thread and as the batch: the floor of this machine, the
//!   yardstick for the engine's overhead.
//!
//! The Panda is loaded from `ADAPTARM_PANDA_URDF` when set, else from example-robot-data's copy
//! found through `python3`; where neither exists the Panda bench is skipped, and says so.

use std::hint::black_box;
use std::sync::Arc;

use adaptarm_control::{kco89_reference, ControllerStack, Gradient, Kco89Controller, SlotineLi, Sinusoid, StackParts};
use adaptarm_dynamics::base_parameters::BaseParameterArm;
use adaptarm_dynamics::{Dynamics, Kco89Arm};
use adaptarm_sim::{run_many, ArmPlant, ClosedLoop, Integrator, Mode, Settings, StrictPassivity};
use criterion::{criterion_group, criterion_main, Criterion, Throughput};

#[path = "floor/kco89.rs"]
mod floor;

fn kco89_loop(k1: f64, k2: f64, monitors: bool) -> ClosedLoop {
    let arm: Arc<dyn Dynamics> = Arc::new(Kco89Arm::paper());
    let ctrl = Kco89Controller::new(&[2.0 * k1, 2.0 * k2], &[k1 * k1, k2 * k2], 30.0).expect("valid gains");
    let mut cl = ClosedLoop::new(ArmPlant::new(arm.clone()), arm, Arc::new(ctrl), Arc::new(kco89_reference()))
        .with_adaptation(Box::new(Gradient::diagonal(&[0.2; 4]).expect("valid gain")));
    cl.initial.theta_hat = Some(vec![0.0; 4]);
    let mut g = vec![0.0; 16];
    (0..4).for_each(|i| g[i * 5] = 5.0);
    cl.monitors.gain_inverse = Some(g);
    cl.monitors.strict = StrictPassivity::FilterPole { lambda: 30.0 };
    cl.monitors.enabled = monitors;
    cl.settings = Settings { duration: 2.0, mode: Mode::Continuous, period: 1e-3, integrator: Integrator::Rk4 { substeps: 1 }, ..Settings::default() };
    cl
}

fn panda_loop(plant: Arc<dyn Dynamics>, model: Arc<dyn Dynamics>, steps: usize) -> ClosedLoop {
    let n = plant.dof();
    let p = model.num_parameters();
    let traj = Sinusoid::new(&[0.0, -0.4, 0.0, -2.0, 0.0, 1.6, 0.8], &[0.3; 7], &[0.5; 7], &[std::f64::consts::FRAC_PI_2; 7]).expect("valid sinusoid");
    let ctrl = SlotineLi::new(&[10.0; 7], &[20.0, 20.0, 10.0, 10.0, 2.0, 2.0, 0.5]).expect("valid gains");
    let mut cl = ClosedLoop::new(ArmPlant::new(plant), model.clone(), Arc::new(ctrl), Arc::new(traj))
        .with_adaptation(Box::new(Gradient::diagonal(&vec![0.5; p]).expect("valid gain")));
    cl.initial.theta_hat = Some(model.parameters().iter().map(|x| 1.3 * x).collect());
    cl.monitors.enabled = false;
    cl.settings = Settings { duration: steps as f64 * 1e-3, period: 1e-3, integrator: Integrator::Rk4 { substeps: 1 }, decimation: 10, ..Settings::default() };
    assert_eq!(n, 7);
    cl
}

fn bench_kco89(c: &mut Criterion) {
    c.bench_function("kco89_2s_rk4_1khz", |b| b.iter(|| black_box(kco89_loop(20.0, 30.0, true).run().expect("the run completes"))));
    c.bench_function("kco89_2s_rk4_1khz_no_monitors", |b| b.iter(|| black_box(kco89_loop(20.0, 30.0, false).run().expect("the run completes"))));
}

fn bench_panda(c: &mut Criterion) {
    let Some(path) = adaptarm_testkit::panda_urdf() else {
        eprintln!("panda.urdf not found (set ADAPTARM_PANDA_URDF); skipping the Panda benchmark");
        return;
    };
    let model = adaptarm_dynamics::urdf::model_from_urdf_file(&path)
        .and_then(|m| m.locked(&[("panda_finger_joint1", 0.0), ("panda_finger_joint2", 0.0)]))
        .expect("panda.urdf loads");
    let plant: Arc<dyn Dynamics> = Arc::new(model);
    let base: Arc<dyn Dynamics> = Arc::new(BaseParameterArm::new(plant.clone()).expect("base parameters"));
    let steps = 1000;
    let mut group = c.benchmark_group("panda_slotine_li_1khz");
    group.throughput(Throughput::Elements(steps as u64));
    group.sample_size(20);
    group.bench_function("base_parameters_per_control_step", |b| b.iter(|| black_box(panda_loop(plant.clone(), base.clone(), steps).run().expect("the run completes"))));
    group.bench_function("standard_parameters_per_control_step", |b| b.iter(|| black_box(panda_loop(plant.clone(), plant.clone(), steps).run().expect("the run completes"))));
    // the deployable loop: the controller once per step (zero-order hold), one RK4 plant step
    group.bench_function("sampled_base_parameters_per_control_step", |b| {
        b.iter(|| {
            let mut cl = panda_loop(plant.clone(), base.clone(), steps);
            cl.settings.mode = Mode::Sampled;
            black_box(cl.run().expect("the run completes"))
        })
    });
    group.finish();

    // the controller stack alone: one step per iteration, at a moving state
    let p = base.num_parameters();
    let traj = Sinusoid::new(&[0.0, -0.4, 0.0, -2.0, 0.0, 1.6, 0.8], &[0.3; 7], &[0.5; 7], &[std::f64::consts::FRAC_PI_2; 7]).expect("valid sinusoid");
    let ctrl = SlotineLi::new(&[10.0; 7], &[20.0, 20.0, 10.0, 10.0, 2.0, 2.0, 0.5]).expect("valid gains");
    let parts = StackParts::new(base.clone(), Arc::new(ctrl), Arc::new(traj))
        .with_adaptation(Box::new(Gradient::diagonal(&vec![0.5; p]).expect("valid gain")))
        .with_theta0(base.parameters().iter().map(|x| 1.3 * x).collect());
    let mut stack = ControllerStack::new(parts).expect("the stack fits together");
    let mut tau = [0.0; 7];
    let mut k = 0u64;
    c.bench_function("panda_stack_step", |b| {
        b.iter(|| {
            k += 1;
            let t = k as f64 * 1e-3;
            let q = [0.01 * (t.sin()), -0.4, 0.0, -2.0, 0.0, 1.6, 0.8];
            let qd = [0.01 * t.cos(), 0.1, 0.0, 0.0, 0.0, 0.0, 0.0];
            stack.step(t, black_box(&q), Some(black_box(&qd)), &mut tau).expect("the step succeeds");
            black_box(tau[0])
        })
    });
}

/// `(k1, k2)` of run `i` of a batch: a 100 x 100 grid over `[15, 25) x [25, 35)`.
fn batch_gains(i: usize) -> (f64, f64) {
    (15.0 + 10.0 * (i % 100) as f64 / 100.0, 25.0 + 10.0 * (i / 100) as f64 / 100.0)
}

fn bench_batch(c: &mut Criterion) {
    let runs = 10_000;
    let mut group = c.benchmark_group("batch_10000_kco89");
    group.throughput(Throughput::Elements(runs as u64 * 2000));
    group.sample_size(10);
    group.bench_function("plant_steps", |b| {
        b.iter(|| {
            let finals = run_many(runs, |i| {
                let (k1, k2) = batch_gains(i);
                let mut cl = kco89_loop(k1, k2, false);
                cl.settings.decimation = 100;
                let run = cl.run().expect("the run completes");
                run.log.get("q").and_then(|q| q.last().map(|r| r[0])).unwrap_or(f64::NAN)
            });
            black_box(finals)
        })
    });
    group.finish();
}

fn bench_lanes(c: &mut Criterion) {
    let base = adaptarm_sim::load_scenario(std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/kco89.toml")).expect("kco89.toml");
    let batch_base = base.with_values(&[("output.monitors", toml::Value::Boolean(false)), ("output.decimation", toml::Value::Integer(100))]).expect("valid");
    let list = |x: &[f64]| toml::Value::Array(x.iter().map(|v| toml::Value::Float(*v)).collect());
    let runs = 10_000;
    let scenarios: Vec<adaptarm_sim::Scenario> = (0..runs)
        .map(|i| {
            let (k1, k2) = batch_gains(i);
            batch_base.with_values(&[("controller.kv", list(&[2.0 * k1, 2.0 * k2])), ("controller.kp", list(&[k1 * k1, k2 * k2]))]).expect("valid")
        })
        .collect();
    let mut group = c.benchmark_group("batch_10000_kco89_lanes");
    group.throughput(Throughput::Elements(runs as u64 * 2000));
    group.sample_size(10);
    group.bench_function("plant_steps", |b| b.iter(|| black_box(adaptarm_sim::run_batch_with(&scenarios, &adaptarm_sim::BatchOptions::default()))));
    group.finish();
    let one = [base];
    let scalar = adaptarm_sim::BatchOptions { isa: Some(adaptarm_sim::Isa::Scalar), ..adaptarm_sim::BatchOptions::default() };
    c.bench_function("kco89_lane_code_one_run", |b| b.iter(|| black_box(adaptarm_sim::run_batch_with(&one, &scalar))));
}

fn bench_floor(c: &mut Criterion) {
    let mut log = Vec::with_capacity(2001 * floor::ROW);
    c.bench_function("kco89_floor_2s_rk4_1khz", |b| b.iter(|| black_box(floor::run(&floor::Gains::paper(), &mut log))));
    let runs = 10_000;
    let mut group = c.benchmark_group("kco89_floor_batch_10000");
    group.throughput(Throughput::Elements(runs as u64 * 2000));
    group.sample_size(10);
    group.bench_function("plant_steps", |b| {
        b.iter(|| {
            black_box(run_many(runs, |i| {
                let (k1, k2) = batch_gains(i);
                let g = floor::Gains { k_v: [2.0 * k1, 2.0 * k2], k_p: [k1 * k1, k2 * k2], ..floor::Gains::paper() };
                let mut log = Vec::with_capacity(2001 * floor::ROW);
                floor::run(&g, &mut log)[0]
            }))
        })
    });
    group.finish();
}

criterion_group!(benches, bench_lanes, bench_kco89, bench_panda, bench_batch, bench_floor);
criterion_main!(benches);
