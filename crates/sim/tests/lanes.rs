//! The lane engine: every run of a lane batch is the same run as alone (`run_scenario`, the lane
//! code on `f64`), bit for bit in every logged array, with each instruction set this CPU has,
//! and the general engine's run (`run_in_engine`, the libm's `sin`/`cos` where the lane code has
//! its own vectorised ones) to 1e-12 in every logged array; a run that stops early stops alone
//! with its partial log while its lane-mates go on; runs of another structure take the ordinary
//! path.

mod common;

use std::path::Path;

use adaptarm_sim::{load_scenario, run_batch, run_batch_with, run_in_engine, run_scenario, BatchOptions, Isa, Run, Scenario, SimError};

fn kco89() -> Scenario {
    load_scenario(Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/kco89.toml")).unwrap()
}

fn num(x: f64) -> toml::Value {
    toml::Value::Float(x)
}

fn list(x: &[f64]) -> toml::Value {
    toml::Value::Array(x.iter().map(|v| num(*v)).collect())
}

/// Run `i` of a batch with varied gains, estimates, true parameters and initial states.
fn varied(base: &Scenario, i: usize) -> Scenario {
    let f = i as f64;
    let mut changes = vec![
        ("controller.kv", list(&[40.0 + f, 60.0 - 0.5 * f])),
        ("controller.kp", list(&[400.0 + 10.0 * f, 900.0 - 7.0 * f])),
        ("controller.lambda", num(30.0 + 0.3 * f)),
        ("adaptation.gamma", num(0.1 + 0.02 * f)),
        ("initial.theta_hat", list(&[0.01 * f, 0.002 * f, 0.0, 0.03])),
        ("robot.parameters", list(&[0.15 * (1.0 + 0.01 * f), 0.04, 0.03, 0.025 * (1.0 - 0.01 * f)])),
        ("initial.q", list(&[0.01 * (i % 3) as f64, 1.745 - 0.02 * (i % 2) as f64])),
    ];
    if i % 2 == 1 {
        changes.push(("controller.filter_start", toml::Value::String("zero_state".into())));
    }
    base.with_values(&changes).unwrap()
}

/// Every array bit for bit, and the metrics, certificate, status and counts.
fn assert_same_run(lane: &Run, alone: &Run, what: &str) {
    assert_eq!(lane.log.names(), alone.log.names(), "{what}: arrays");
    for (a, b) in lane.log.series.iter().zip(&alone.log.series) {
        assert_eq!(a.data.len(), b.data.len(), "{what}: {} rows", a.name);
        for (k, (x, y)) in a.data.iter().zip(&b.data).enumerate() {
            assert!(x.to_bits() == y.to_bits(), "{what}: {}[{k}] is {x:e} in lanes, {y:e} alone", a.name);
        }
    }
    assert_eq!(format!("{:?}", lane.metrics), format!("{:?}", alone.metrics), "{what}: metrics");
    assert_eq!(format!("{:?}", lane.certificate), format!("{:?}", alone.certificate), "{what}: certificate");
    let mut info = lane.info.clone();
    info.lanes = alone.info.lanes;
    assert_eq!(info, alone.info, "{what}: info");
}

/// Every array to 1e-12 (relative to `max(1, |value|)`), and the same status and counts.
fn assert_close_to_engine(lane: &Result<Run, SimError>, engine: &Result<Run, SimError>, what: &str) -> f64 {
    let (a, b) = match (lane, engine) {
        (Ok(a), Ok(b)) => (a, b),
        (a, b) => panic!("{what}: {:?} in the lane code, {:?} in the engine", a.as_ref().map(|_| ()), b.as_ref().map(|_| ())),
    };
    let d = common::largest_difference(a, b, what);
    assert!(d <= 1e-12, "{what}: the lane code differs from the engine by {d:e}");
    let mut info = a.info.clone();
    info.lanes = b.info.lanes;
    assert_eq!(info, b.info, "{what}: info");
    d
}

fn assert_same_result(lane: &Result<Run, SimError>, alone: &Result<Run, SimError>, what: &str) {
    match (lane, alone) {
        (Ok(a), Ok(b)) => assert_same_run(a, b, what),
        (Err(a), Err(b)) => {
            assert_eq!(std::mem::discriminant(a), std::mem::discriminant(b), "{what}: {a} vs {b}");
            assert_eq!(a.to_string(), b.to_string(), "{what}");
            assert_same_run(a.partial_run().unwrap(), b.partial_run().unwrap(), what);
        }
        (a, b) => panic!("{what}: {:?} in lanes, {:?} alone", a.as_ref().map(|_| ()), b.as_ref().map(|_| ())),
    }
}

fn isas() -> Vec<Isa> {
    [Isa::Avx512, Isa::Avx2, Isa::Scalar].into_iter().filter(|i| i.available()).collect()
}

#[test]
fn every_run_of_a_lane_batch_is_the_run_alone_bit_for_bit() {
    let base = kco89().with_values(&[("duration", num(1.0))]).unwrap();
    // 19 runs: two full groups of 8 and a partial one with AVX-512
    let scenarios: Vec<Scenario> = (0..19).map(|i| varied(&base, i)).collect();
    let alone: Vec<_> = scenarios.iter().map(run_scenario).collect();
    assert!(alone.iter().all(|r| r.is_ok()));
    for (i, (a, s)) in alone.iter().zip(&scenarios).enumerate() {
        assert_close_to_engine(a, &run_in_engine(s), &format!("run {i} alone"));
    }
    // the runs really differ
    let last = |r: &Result<Run, SimError>| r.as_ref().unwrap().log.get("theta_hat").unwrap().data.last().copied().unwrap();
    assert_ne!(last(&alone[0]).to_bits(), last(&alone[1]).to_bits());
    for isa in isas() {
        let (runs, report) = run_batch_with(&scenarios, &BatchOptions { isa: Some(isa), ..BatchOptions::default() });
        assert_eq!(report.lane_runs, 19, "{isa:?}");
        assert_eq!(report.isa, isa);
        assert_eq!(report.groups, 19usize.div_ceil(isa.width()));
        for (i, (r, a)) in runs.iter().zip(&alone).enumerate() {
            let r = r.as_ref().unwrap();
            assert_same_result(r, a, &format!("{isa:?} run {i}"));
            assert_eq!(r.as_ref().unwrap().info.lanes, isa.width());
        }
    }
}

#[test]
fn lanes_with_monitors_off_decimation_and_substeps_are_the_runs_alone() {
    let base = kco89()
        .with_values(&[("duration", num(0.7)), ("output.monitors", toml::Value::Boolean(false)), ("output.decimation", toml::Value::Integer(7)), ("sampling.substeps", toml::Value::Integer(3))])
        .unwrap();
    let scenarios: Vec<Scenario> = (0..5).map(|i| varied(&base, i)).collect();
    for isa in isas() {
        let (runs, report) = run_batch_with(&scenarios, &BatchOptions { isa: Some(isa), ..BatchOptions::default() });
        assert_eq!(report.lane_runs, 5);
        for (i, (r, s)) in runs.iter().zip(&scenarios).enumerate() {
            assert_same_result(r.as_ref().unwrap(), &run_scenario(s), &format!("{isa:?} run {i}"));
            assert_close_to_engine(r.as_ref().unwrap(), &run_in_engine(s), &format!("{isa:?} run {i} against the engine"));
        }
    }
}

/// The lane code (alone and in lanes) against the general engine over the whole shipped KCO89
/// scenario (2 s, monitors and every row): to 1e-12 in every array, metrics to 1e-12 too.
#[test]
fn the_lane_code_agrees_with_the_engine_to_1e_12_over_the_shipped_kco89_run() {
    let s = kco89();
    let (lane, engine) = (run_scenario(&s), run_in_engine(&s));
    let d = assert_close_to_engine(&lane, &engine, "kco89.toml");
    eprintln!("kco89.toml: the lane code differs from the engine by at most {d:e} (relative to max(1, |x|))");
    let (lm, em) = (lane.as_ref().unwrap().metrics.as_ref().unwrap(), engine.as_ref().unwrap().metrics.as_ref().unwrap());
    for (a, b) in lm.rms_error.iter().zip(&em.rms_error).chain(lm.peak_error.iter().zip(&em.peak_error)) {
        assert!((a - b).abs() <= 1e-12 * b.abs().max(1.0), "metrics: {a:e} vs {b:e}");
    }
    let varied_runs: Vec<Scenario> = (0..8).map(|i| varied(&s, i)).collect();
    let (runs, _) = run_batch_with(&varied_runs, &BatchOptions::default());
    for (i, (r, v)) in runs.iter().zip(&varied_runs).enumerate() {
        let d = assert_close_to_engine(r.as_ref().unwrap(), &run_in_engine(v), &format!("varied run {i} in lanes"));
        eprintln!("varied run {i}: {d:e}");
    }
}

#[test]
fn a_run_that_stops_early_stops_alone_and_its_lane_mates_go_on() {
    let base = kco89().with_values(&[("duration", num(1.0))]).unwrap();
    let mut scenarios: Vec<Scenario> = (0..8).map(|i| varied(&base, i)).collect();
    // diverges past the bound
    scenarios[2] = scenarios[2].with_values(&[("adaptation.gamma", num(1000.0))]).unwrap();
    // no bound to speak of: the state overflows and goes non-finite
    scenarios[5] = scenarios[5].with_values(&[("adaptation.gamma", num(1e6)), ("output.divergence_bound", num(1e300))]).unwrap();
    let alone: Vec<_> = scenarios.iter().map(run_scenario).collect();
    assert!(matches!(alone[2], Err(SimError::Diverged { .. })), "{:?}", alone[2].as_ref().err());
    assert!(matches!(alone[5], Err(SimError::NonFinite { .. }) | Err(SimError::DynamicsFailed { .. })), "{:?}", alone[5].as_ref().err());
    for isa in isas() {
        let (runs, _) = run_batch_with(&scenarios, &BatchOptions { isa: Some(isa), ..BatchOptions::default() });
        for (i, (r, a)) in runs.iter().zip(&alone).enumerate() {
            assert_same_result(r.as_ref().unwrap(), a, &format!("{isa:?} run {i}"));
            if i != 2 && i != 5 {
                assert!(r.as_ref().unwrap().is_ok(), "{isa:?} run {i} completes");
                assert_close_to_engine(r.as_ref().unwrap(), &run_in_engine(&scenarios[i]), &format!("{isa:?} run {i} against the engine"));
            }
        }
        let partial = runs[2].as_ref().unwrap().as_ref().unwrap_err().partial_run().unwrap();
        let rows = partial.log.get("t").unwrap().rows();
        assert!(rows > 1 && rows < 1001, "{isa:?}: the stopped run keeps its {rows} rows");
    }
}

/// Run `i` of a gain sweep: the runs differ in the gains alone (monitors off, as a batch).
fn gains_only(base: &Scenario, i: usize) -> Scenario {
    let f = i as f64;
    base.with_values(&[
        ("controller.kv", list(&[40.0 + f, 60.0 - 0.5 * f])),
        ("controller.kp", list(&[400.0 + 10.0 * f, 900.0 - 7.0 * f])),
        ("controller.lambda", num(30.0 + 0.3 * f)),
        ("adaptation.gamma", num(0.1 + 0.02 * f)),
    ])
    .unwrap()
}

#[test]
fn a_gain_sweep_shares_one_engine_per_group_and_each_run_is_the_run_alone() {
    let base = kco89().with_values(&[("duration", num(1.0)), ("output.monitors", toml::Value::Boolean(false)), ("output.decimation", toml::Value::Integer(3))]).unwrap();
    let mut scenarios: Vec<Scenario> = (0..19).map(|i| gains_only(&base, i)).collect();
    let clean = scenarios.clone();
    // a sibling that diverges half-way: its engine is built then and goes on from its rows
    scenarios[2] = scenarios[2].with_values(&[("adaptation.gamma", num(1000.0))]).unwrap();
    // another initial state: it builds its own engine in the group
    scenarios[6] = scenarios[6].with_values(&[("initial.q", list(&[0.01, 1.745]))]).unwrap();
    let alone: Vec<_> = scenarios.iter().map(run_scenario).collect();
    assert!(matches!(alone[2], Err(SimError::Diverged { .. })), "{:?}", alone[2].as_ref().err());
    for isa in isas() {
        let (runs, report) = run_batch_with(&scenarios, &BatchOptions { isa: Some(isa), ..BatchOptions::default() });
        for (i, (r, a)) in runs.iter().zip(&alone).enumerate() {
            assert_same_result(r.as_ref().unwrap(), a, &format!("{isa:?} run {i}"));
            if i != 2 {
                assert_close_to_engine(r.as_ref().unwrap(), &run_in_engine(&scenarios[i]), &format!("{isa:?} run {i} against the engine"));
            }
        }
        let partial = runs[2].as_ref().unwrap().as_ref().unwrap_err().partial_run().unwrap();
        let rows = partial.log.get("t").unwrap().rows();
        assert!(rows > 1 && rows < 334, "{isa:?}: the stopped sibling keeps its {rows} rows");
        // every run but the first of each group shares its engine (one group per run on the
        // scalar path); run 6 never does (and runs 2 and 6 are not the first of a group)
        let groups = report.groups;
        if isa.width() > 1 {
            assert_eq!(report.siblings, 19 - groups - 1, "{isa:?}");
        } else {
            assert_eq!(report.siblings, 0);
        }
        let (_, report) = run_batch_with(&clean, &BatchOptions { isa: Some(isa), ..BatchOptions::default() });
        assert_eq!(report.siblings, if isa.width() > 1 { 19 - report.groups } else { 0 }, "{isa:?}");
    }
    // with the monitors on, each sibling has its own Lyapunov function (its Gamma^-1) and
    // certificate (its filter pole): every array, the certificate and the info as alone, and
    // each within 1e-12 of the engine
    let monitored: Vec<Scenario> = clean.iter().map(|s| s.with_values(&[("output.monitors", toml::Value::Boolean(true))]).unwrap()).collect();
    for isa in isas() {
        let (runs, report) = run_batch_with(&monitored, &BatchOptions { isa: Some(isa), ..BatchOptions::default() });
        assert_eq!(report.siblings, if isa.width() > 1 { 19 - report.groups } else { 0 }, "monitors {isa:?}");
        for (i, (r, s)) in runs.iter().zip(&monitored).enumerate() {
            let run = r.as_ref().unwrap();
            assert_same_result(run, &run_scenario(s), &format!("monitors {isa:?}: run {i}"));
            assert_close_to_engine(run, &run_in_engine(s), &format!("monitors {isa:?}: run {i} against the engine"));
            let ok = run.as_ref().unwrap();
            assert!(ok.log.get("lyapunov").is_some() && ok.certificate.is_some(), "monitors {isa:?}: run {i}");
        }
    }
    // another initial state: each run builds its own engine
    let moved: Vec<Scenario> = clean.iter().enumerate().map(|(i, s)| s.with_values(&[("initial.q", list(&[0.001 * i as f64, 1.745]))]).unwrap()).collect();
    let (runs, report) = run_batch_with(&moved, &BatchOptions::default());
    assert_eq!(report.siblings, 0);
    assert_eq!(report.lane_runs, 19);
    for (i, (r, s)) in runs.iter().zip(&moved).enumerate() {
        assert_same_result(r.as_ref().unwrap(), &run_scenario(s), &format!("initial states: run {i}"));
    }
}

#[test]
fn runs_of_another_structure_take_the_ordinary_path_in_the_same_batch() {
    let base = kco89().with_values(&[("duration", num(0.5))]).unwrap();
    let sampled = base.with_values(&[("sampling.mode", toml::Value::String("sampled".into()))]).unwrap();
    let scenarios = vec![varied(&base, 1), sampled.clone(), varied(&base, 2)];
    let (runs, report) = run_batch_with(&scenarios, &BatchOptions::default());
    assert_eq!(report.lane_runs, 2);
    assert_eq!(runs[1].as_ref().unwrap().as_ref().unwrap().info.lanes, 1);
    for (r, s) in runs.iter().zip(&scenarios) {
        assert_same_result(r.as_ref().unwrap(), &run_scenario(s), "mixed batch");
    }
    // the sampled run is the engine's own
    assert_same_result(runs[1].as_ref().unwrap(), &run_in_engine(&sampled), "the sampled run");
    // run_batch is the same batch
    for (r, s) in run_batch(&scenarios).iter().zip(&scenarios) {
        assert_same_result(r, &run_scenario(s), "run_batch");
    }
    // run_scenario runs the lane structure in the lane code on f64: the engine's run to 1e-12
    for s in &scenarios {
        assert_close_to_engine(&run_scenario(s), &run_in_engine(s), "run_scenario");
    }
    // and with lanes off every run is alone
    let (runs, report) = run_batch_with(&scenarios, &BatchOptions { no_lanes: true, ..BatchOptions::default() });
    assert_eq!(report.lane_runs, 0);
    assert!(runs.iter().all(|r| r.as_ref().unwrap().as_ref().unwrap().info.lanes == 1));
}

#[test]
fn a_streamed_log_or_an_outside_plant_keeps_a_run_out_of_the_lanes() {
    let base = kco89().with_values(&[("duration", num(0.5))]).unwrap();
    let file = std::env::temp_dir().join(format!("adaptarm_lanes_stream_{}.npz", std::process::id()));
    let streamed = base
        .with_values(&[("output.stream", toml::Value::Boolean(true)), ("output.file", toml::Value::String(file.display().to_string())), ("output.keep_rows", toml::Value::Integer(50))])
        .unwrap();
    let mujoco = base.with_values(&[("plant.engine", toml::Value::String("mujoco".into())), ("sampling.mode", toml::Value::String("sampled".into()))]).unwrap();
    let scenarios = vec![varied(&base, 1), streamed.clone(), varied(&base, 2)];
    let (runs, report) = run_batch_with(&scenarios, &BatchOptions::default());
    assert_eq!(report.lane_runs, 2, "the streamed run runs alone");
    let run = runs[1].as_ref().unwrap().as_ref().unwrap();
    assert_eq!(run.info.lanes, 1);
    assert!(run.info.streamed.is_some());
    assert_eq!(run.log.t().last(), Some(&0.5), "the streamed run keeps its last row");
    // alone too: the engine streams it
    let alone = run_scenario(&streamed).unwrap();
    assert!(alone.info.streamed.is_some() && alone.log.len() <= 52);
    let _ = std::fs::remove_file(&file);
    // an outside plant is never run on adaptarm's own plant by the lane code
    assert!(run_scenario(&mujoco).is_err(), "a MuJoCo scenario needs the MuJoCo plant");
}
