//! Criterion benchmarks of cooperative arms (Zribi & Ahmad 1991), reported per control step
//! (criterion's throughput: the steps of one run per iteration; the set-up, inverse kinematics
//! of the start included, is made outside the timed part):
//!
//! * `za91_coop_step`: ZA91-coop (two planar 3-link arms and a bar, 6 joints, 3-D wrenches) from
//!   `python/adaptarm/data/za91_coop.toml`: `continuous_rk4` (plant, controller and laws
//!   integrated together by RK4 at 1 kHz, as the file runs) and `sampled` (the controller once
//!   per 1-ms period with a zero-order hold, one RK4 plant step, the integral internal-force loop
//!   on the measured wrenches).
//! * `two_panda_step`: two Pandas carrying a box (18 joints, 6-D wrenches) from
//!   `python/adaptarm/data/two_panda_box.toml`: `sampled` (as the file runs) and
//!   `continuous_rk4` (the internal-force loop off: it needs measured wrenches, which continuous
//!   time does not have).
//!
//! Each iteration runs 500 control steps with every 10th row logged.

use std::hint::black_box;
use std::path::Path;

use adaptarm_sim::{CooperativeScenario, Mode};
use criterion::{criterion_group, criterion_main, BatchSize, Criterion, Throughput};

const STEPS: usize = 500;

fn scenario(file: &str, mode: Mode) -> CooperativeScenario {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../python/adaptarm/data").join(file);
    let mut s = CooperativeScenario::from_file(&path).expect("the shipped scenario reads");
    s.duration = STEPS as f64 * s.period;
    s.decimation = 10;
    s.substeps = 1;
    s.mode = mode;
    match mode {
        Mode::Continuous => s.force_gains = (0.0, 0.0),
        Mode::Sampled => s.force_gains = (0.0, 50.0),
    }
    s
}

fn bench_case(c: &mut Criterion, group_name: &str, file: &str) {
    let mut group = c.benchmark_group(group_name);
    group.throughput(Throughput::Elements(STEPS as u64));
    group.sample_size(10);
    for (name, mode) in [("continuous_rk4", Mode::Continuous), ("sampled", Mode::Sampled)] {
        let s = scenario(file, mode);
        group.bench_function(name, |b| {
            b.iter_batched(|| s.build().expect("the scenario builds"), |sim| black_box(sim.run().expect("the run completes")), BatchSize::PerIteration)
        });
    }
    group.finish();
}

fn bench_cooperative(c: &mut Criterion) {
    bench_case(c, "za91_coop_step", "za91_coop.toml");
    bench_case(c, "two_panda_step", "two_panda_box.toml");
}

criterion_group!(benches, bench_cooperative);
criterion_main!(benches);
