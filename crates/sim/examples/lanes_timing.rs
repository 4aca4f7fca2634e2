//! Timings of the lane engine, the fastest of several repetitions (a shared machine): the
//! 10,000-run KCO89 batch (varied gains, monitors off) in lanes and alone, and one KCO89 run
//! (monitors on, every row logged) in the lane code beside the engine and the hand-fused floor.
//!
//! `cargo run --release -p adaptarm-sim --example lanes_timing [batch_runs] [repetitions] [avx512f|avx2|scalar|one]`
//! (an instruction set: only that batch; `one`: only the one run, beside the floor in turn, with
//! no batch before it in the process). With `--features mimalloc` it allocates through mimalloc,
//! as the Python module does (crates/python/src/lib.rs); without, through glibc's malloc.

use std::path::Path;
use std::time::Instant;

use adaptarm_sim::{load_scenario, run_batch_with, run_in_engine, run_scenario, BatchOptions, Isa, Scenario};

#[cfg(feature = "mimalloc")]
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

#[path = "../benches/floor/kco89.rs"]
mod floor;

/// Fields `ids` of the process's /proc/self/stat line (Linux), read at once, as numbers (NaN
/// where one cannot be read); the fields are counted from 1 (the pid) as in proc(5).
fn stat_fields<const K: usize>(ids: [usize; K]) -> [f64; K] {
    let stat = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    // (the first field after the parenthesised name is field 3)
    let f: Vec<&str> = stat.rsplit(')').next().unwrap_or("").split_whitespace().collect();
    ids.map(|i| f.get(i.wrapping_sub(3)).and_then(|x| x.parse::<f64>().ok()).unwrap_or(f64::NAN))
}

/// The process's CPU time (user + system, all threads) from /proc, in seconds: fields 14 and 15
/// (utime, stime), in ticks of 1/100 s.
fn cpu_seconds() -> f64 {
    let [user, system] = stat_fields([14, 15]);
    (user + system) / 100.0
}

/// The fastest wall time of `reps` calls, and the CPU time of that call.
fn fastest_cpu(reps: usize, mut f: impl FnMut()) -> (f64, f64) {
    (0..reps)
        .map(|_| {
            // (the CPU time read first: reading /proc takes tens of microseconds, which would
            // be counted in a short call's wall time)
            let c = cpu_seconds();
            let t = Instant::now();
            f();
            let wall = t.elapsed().as_secs_f64();
            (wall, cpu_seconds() - c)
        })
        .fold((f64::INFINITY, f64::NAN), |a, b| if b.0 < a.0 { b } else { a })
}

/// The process's minor page faults so far (field 10 of /proc/self/stat): memory the kernel had
/// to hand out afresh.
fn minor_faults() -> f64 {
    stat_fields([10])[0]
}

fn fastest(reps: usize, f: impl FnMut()) -> f64 {
    fastest_cpu(reps, f).0
}

/// `(k1, k2)` of run `i`: a 100 x 100 grid over `[15, 25) x [25, 35)` (as the benches).
fn gains(i: usize) -> (f64, f64) {
    (15.0 + 10.0 * (i % 100) as f64 / 100.0, 25.0 + 10.0 * (i / 100) as f64 / 100.0)
}

fn main() {
    let runs: usize = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(10_000);
    let reps: usize = std::env::args().nth(2).and_then(|s| s.parse().ok()).unwrap_or(3);
    let base = load_scenario(Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/kco89.toml")).expect("kco89.toml");
    let batch_base = base.with_values(&[("output.monitors", toml::Value::Boolean(false)), ("output.decimation", toml::Value::Integer(100))]).expect("valid");
    let list = |x: &[f64]| toml::Value::Array(x.iter().map(|v| toml::Value::Float(*v)).collect());
    let scenarios: Vec<Scenario> = (0..runs)
        .map(|i| {
            let (k1, k2) = gains(i);
            batch_base.with_values(&[("controller.kv", list(&[2.0 * k1, 2.0 * k2])), ("controller.kp", list(&[k1 * k1, k2 * k2]))]).expect("valid")
        })
        .collect();
    let steps = runs as f64 * 2000.0;
    let allocator = if cfg!(feature = "mimalloc") { "mimalloc" } else { "the system's malloc" };
    println!("cores: {}, best ISA: {:?}, allocator: {allocator}", std::thread::available_parallelism().map_or(1, |n| n.get()), Isa::detect());
    let only = std::env::args().nth(3);
    for isa in [Isa::Avx512, Isa::Avx2, Isa::Scalar].into_iter().filter(|i| i.available() && only.as_deref().is_none_or(|o| o == i.name())) {
        let mut siblings = 0;
        let (t, cpu) = fastest_cpu(reps, || {
            let (out, report) = run_batch_with(&scenarios, &BatchOptions { isa: Some(isa), ..BatchOptions::default() });
            assert_eq!(report.lane_runs, runs);
            assert!(out.iter().all(|r| matches!(r, Some(Ok(_)))));
            siblings = report.siblings;
        });
        println!("batch of {runs} KCO89 runs in lanes ({}, {siblings} siblings): {:.3} s, {:.3e} plant steps/s; {:.3} CPU s, {:.3e} plant steps per CPU second", isa.name(), t, steps / t, cpu, steps / cpu);
    }
    if only.as_deref() == Some("one") {
        let one = [base.clone()];
        let opts = BatchOptions { isa: Some(Isa::Scalar), ..BatchOptions::default() };
        let t = fastest(200 * reps, || {
            std::hint::black_box(run_batch_with(&one, &opts));
        });
        println!("one KCO89 run in the lane code: {:.3} ms", t * 1e3);
        one_run_against_floor(&base, reps);
        return;
    }
    if only.is_some() {
        return;
    }
    // the hand-fused floor over the same gains, as the criterion bench kco89_floor_batch_10000
    let floor_batch = || {
        let finals = adaptarm_sim::run_many(runs, |i| {
            let (k1, k2) = gains(i);
            let g = floor::Gains { k_v: [2.0 * k1, 2.0 * k2], k_p: [k1 * k1, k2 * k2], ..floor::Gains::paper() };
            let mut log = Vec::with_capacity(2001 * floor::ROW);
            floor::run(&g, &mut log)[0]
        });
        std::hint::black_box(finals);
    };
    let (t, cpu) = fastest_cpu(reps, floor_batch);
    println!("batch of {runs} hand-fused floor runs (every row logged): {:.3} s, {:.3e} plant steps/s; {:.3} CPU s, {:.3e} plant steps per CPU second", t, steps / t, cpu, steps / cpu);
    // the lane batch (best instruction set) and the floor's batch in turn, the fastest of each:
    // this machine's speed moves within seconds, and the ratio of two timings taken one after
    // the other can be off by a third
    let best = Isa::detect();
    let (mut t_lanes, mut t_floor) = (f64::INFINITY, f64::INFINITY);
    for _ in 0..reps {
        t_lanes = t_lanes.min(fastest(1, || {
            std::hint::black_box(run_batch_with(&scenarios, &BatchOptions { isa: Some(best), ..BatchOptions::default() }));
        }));
        t_floor = t_floor.min(fastest(1, floor_batch));
    }
    println!("in turn, the fastest of {reps} each: lanes ({}) {:.3e}, floor {:.3e} plant steps/s; lanes / floor {:.2}", best.name(), steps / t_lanes, steps / t_floor, t_floor / t_lanes);
    let (t, cpu) = fastest_cpu(1, || {
        let (out, _) = run_batch_with(&scenarios, &BatchOptions { no_lanes: true, ..BatchOptions::default() });
        assert!(out.iter().all(|r| matches!(r, Some(Ok(_)))));
    });
    println!("batch of {runs} KCO89 runs alone (no lanes): {:.3} s, {:.3e} plant steps/s; {:.3} CPU s, {:.3e} plant steps per CPU second", t, steps / t, cpu, steps / cpu);
    one_run_against_floor(&base, reps);
}

/// One KCO89 run (monitors on, every row logged) in the lane code and the hand-fused floor in
/// turn, and the engine's.
fn one_run_against_floor(base: &Scenario, reps: usize) {
    let one = [base.clone()];
    // the lane code and the floor in turn, the fastest of each: the machine's speed changes
    // within seconds, and timing one after the other would compare different speeds
    let mut log = Vec::with_capacity(2001 * floor::ROW);
    // the single run's entry (`run_scenario`: `adaptarm run`, Python's `simulate`), a batch of
    // one (through the pool) and the floor in turn
    let (mut t_lane, mut t_batch, mut t_floor) = (f64::INFINITY, f64::INFINITY, f64::INFINITY);
    let faults = minor_faults();
    for _ in 0..50 * reps {
        t_lane = t_lane.min(fastest(1, || {
            run_scenario(base).expect("completes");
        }));
        t_floor = t_floor.min(fastest(4, || {
            std::hint::black_box(floor::run(&floor::Gains::paper(), &mut log));
        }));
    }
    let faults = (minor_faults() - faults) / (50 * reps) as f64;
    for _ in 0..10 * reps {
        t_batch = t_batch.min(fastest(1, || {
            let (out, _) = run_batch_with(&one, &BatchOptions { isa: Some(Isa::Scalar), ..BatchOptions::default() });
            assert!(matches!(out[0], Some(Ok(_))));
        }));
    }
    let t_engine = fastest(50 * reps, || {
        run_in_engine(base).expect("completes");
    });
    println!("one KCO89 run (2 s, 1 kHz, monitors on, every row): lane code (run_scenario) {:.3} ms, as a batch of one {:.3} ms, engine {:.3} ms, floor {:.3} ms; lane code / floor {:.2}; {faults:.0} page faults per lane-code run", t_lane * 1e3, t_batch * 1e3, t_engine * 1e3, t_floor * 1e3, t_lane / t_floor);
}
