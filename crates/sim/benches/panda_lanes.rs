//! Criterion benchmark of the Panda Slotine-Li lanes (issue 11): a batch of 1,000 Panda
//! (example-robot-data's URDF, fingers locked) Slotine-Li runs with gradient adaptation on the
//! base parameters, sampled at 1 kHz with one RK4 plant step per control step, 0.1 s each
//! (100 control steps), gains, estimates and initial states varied, through `run_batch_with`:
//! in SIMD lanes (the best instruction set of the CPU, then AVX2 and the scalar lane code where
//! the CPU has them), and the same runs with `no_lanes` (each run alone in the engine).
//! Criterion's throughput is in control steps (elements/s = control steps per second).
//!
//! Before criterion's samples, one pass of each is timed by wall clock and by the process's CPU
//! time (`/proc/self/stat`), printed as control steps per second and per CPU second: the machine
//! is shared, and CPU time is the figure that does not depend on what else runs.
//!
//! `ADAPTARM_PANDA_LANES_CASES=lanes,no_lanes` (a comma list of `lanes`, `avx2`, `scalar`,
//! `no_lanes`) keeps only those cases.
//!
//! The Panda is `ADAPTARM_PANDA_URDF` or example-robot-data's copy (found through `python3`);
//! without either the bench is skipped, and says so.

use std::path::Path;
use std::time::Instant;

use adaptarm_sim::{run_batch_with, BatchOptions, Isa, Scenario};
use criterion::{criterion_group, criterion_main, Criterion, Throughput};

/// Runs in the batch.
const RUNS: usize = 1000;
/// Control steps per run (0.1 s at 1 kHz).
const STEPS: usize = 100;

/// The Panda case of `benches/compare_peers.py` (`panda_scenario(urdf, "slotine_li")`, sampled,
/// monitors off, every 10th row logged), 0.1 s.
fn panda(urdf: &Path) -> Scenario {
    let text = format!(
        r#"
duration = 0.1
[robot]
kind = "urdf"
urdf = "{}"
fixed_joints = ["panda_finger_joint1", "panda_finger_joint2"]
[model]
parameterisation = "base"
parameter_scale = 1.3
[controller]
kind = "slotine_li"
lambda = 10
kd = [20, 20, 10, 10, 2, 2, 0.5]
[adaptation]
kind = "gradient"
gamma = 0.5
[trajectory]
kind = "sinusoid"
offset = [0.0, -0.4, 0.0, -2.0, 0.0, 1.6, 0.8]
amplitude = [0.3, 0.2, 0.3, 0.3, 0.3, 0.3, 0.3]
frequency = 0.5
phase = 1.5707963267948966
[sampling]
mode = "sampled"
period = 0.001
[output]
decimation = 10
monitors = false
metrics_after = 0.0
"#,
        urdf.display()
    );
    Scenario::from_toml_str(&text, Path::new(".")).expect("the Panda scenario reads")
}

/// `RUNS` runs with varied gains, estimates and initial states.
fn batch(urdf: &Path) -> Vec<Scenario> {
    let base = panda(urdf);
    let num = toml::Value::Float;
    let list = |x: &[f64]| toml::Value::Array(x.iter().map(|v| toml::Value::Float(*v)).collect());
    (0..RUNS)
        .map(|i| {
            let f = (i % 50) as f64 / 50.0;
            let kd: Vec<f64> = [20.0, 20.0, 10.0, 10.0, 2.0, 2.0, 0.5].iter().map(|k| k * (0.8 + 0.4 * f)).collect();
            let q0: Vec<f64> = [0.3, -0.2, 0.3, -1.7, 0.3, 1.9, 1.1].iter().enumerate().map(|(j, q)| q + 0.01 * f * (j as f64 - 3.0)).collect();
            base.with_values(&[
                ("controller.lambda", num(8.0 + 4.0 * f)),
                ("controller.kd", list(&kd)),
                ("adaptation.gamma", num(0.2 + (i % 7) as f64 * 0.1)),
                ("model.parameter_scale", num(1.1 + 0.4 * f)),
                ("initial.q", list(&q0)),
            ])
            .expect("valid changes")
        })
        .collect()
}

/// The process's user + system CPU time (s), from `/proc/self/stat` (clock ticks of 1/100 s);
/// `None` where it cannot be read.
fn cpu_seconds() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    // the fields after the command name (which is in parentheses and may hold spaces)
    let rest = &stat[stat.rfind(')')? + 2..];
    let fields: Vec<&str> = rest.split_whitespace().collect();
    let utime: f64 = fields.get(11)?.parse().ok()?;
    let stime: f64 = fields.get(12)?.parse().ok()?;
    Some((utime + stime) / 100.0)
}

/// One timed pass of the batch: wall and CPU control steps per second, and the lane runs.
fn timed(scenarios: &[Scenario], opts: &BatchOptions, what: &str) {
    let (c0, t0) = (cpu_seconds(), Instant::now());
    let (runs, report) = run_batch_with(scenarios, opts);
    let wall = t0.elapsed().as_secs_f64();
    let cpu = c0.and_then(|c0| cpu_seconds().map(|c1| c1 - c0));
    let completed = runs.iter().filter(|r| matches!(r, Some(Ok(_)))).count();
    let steps = (RUNS * STEPS) as f64;
    let per_cpu = cpu.map_or("?".to_string(), |c| format!("{:.3e} per CPU s ({c:.3} CPU s)", steps / c));
    eprintln!(
        "{what}: {:.3e} control steps/s wall ({wall:.3} s), {per_cpu}; {} of {RUNS} runs in lanes ({}), {completed} completed",
        steps / wall,
        report.lane_runs,
        report.isa.name()
    );
}

fn bench(c: &mut Criterion) {
    let Some(urdf) = adaptarm_testkit::panda_urdf() else {
        eprintln!("panda.urdf not found (set ADAPTARM_PANDA_URDF); the Panda lanes bench is skipped");
        return;
    };
    let scenarios = batch(&urdf);
    let cases: Vec<(&str, BatchOptions)> = {
        let mut v = vec![("lanes", BatchOptions::default())];
        for isa in [Isa::Avx2, Isa::Scalar] {
            if isa.available() && isa != Isa::detect() {
                v.push((isa.name(), BatchOptions { isa: Some(isa), ..BatchOptions::default() }));
            }
        }
        v.push(("no_lanes", BatchOptions { no_lanes: true, ..BatchOptions::default() }));
        v
    };
    // ADAPTARM_PANDA_LANES_CASES=lanes,no_lanes (a comma list) keeps only those cases
    let only = std::env::var("ADAPTARM_PANDA_LANES_CASES").ok();
    let cases: Vec<(&str, BatchOptions)> = cases.into_iter().filter(|(name, _)| only.as_deref().is_none_or(|o| o.split(',').any(|x| x == *name))).collect();
    for (name, opts) in &cases {
        timed(&scenarios, opts, &format!("panda_slotine_li_batch_1000 {name}"));
    }
    let mut g = c.benchmark_group("panda_slotine_li_batch_1000");
    g.sample_size(10);
    g.throughput(Throughput::Elements((RUNS * STEPS) as u64));
    for (name, opts) in &cases {
        g.bench_function(*name, |b| b.iter(|| run_batch_with(&scenarios, opts)));
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
