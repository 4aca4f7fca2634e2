//! The sampled Slotine-Li lane group on the Panda (example-robot-data's URDF, fingers locked):
//! every run of a lane batch agrees with the same run alone in the engine (`run_in_engine`) to
//! 1e-12 in every logged array, with each instruction set this CPU has; a run that stops early
//! stops as alone (the same error at the same time, the same partial log) while its lane-mates
//! go on; runs of other structures take the ordinary path in the same batch.

mod common;

use std::path::Path;

use adaptarm_sim::{load_scenario, run_batch_map, run_batch_with, run_in_engine, run_scenario, BatchOptions, Isa, Run, Scenario, SimError};

fn num(x: f64) -> toml::Value {
    toml::Value::Float(x)
}

fn list(x: &[f64]) -> toml::Value {
    toml::Value::Array(x.iter().map(|v| num(*v)).collect())
}

/// The Panda Slotine-Li case of crates/sim/tests/panda.rs, sampled at 1 kHz, short.
fn panda(urdf: &Path, parameterisation: &str) -> Scenario {
    let text = format!(
        r#"
duration = 0.04
[robot]
kind = "urdf"
urdf = "{}"
fixed_joints = ["panda_finger_joint1", "panda_finger_joint2"]
[model]
parameterisation = "{parameterisation}"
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
decimation = 1
metrics_after = 0.0
"#,
        urdf.display()
    );
    Scenario::from_toml_str(&text, Path::new(".")).unwrap()
}

/// Run `i` of a batch with varied gains, estimates and initial states.
fn varied(base: &Scenario, i: usize) -> Scenario {
    let f = i as f64;
    let kd: Vec<f64> = [20.0, 20.0, 10.0, 10.0, 2.0, 2.0, 0.5].iter().map(|k| k * (1.0 + 0.05 * f)).collect();
    // q_d(0) = offset + amplitude, moved a little
    let q0: Vec<f64> = [0.3, -0.2, 0.3, -1.7, 0.3, 1.9, 1.1].iter().enumerate().map(|(j, q)| q + 0.002 * f * (j as f64 - 3.0)).collect();
    base.with_values(&[
        ("controller.lambda", num(10.0 + 0.5 * f)),
        ("controller.kd", list(&kd)),
        ("adaptation.gamma", num(0.5 + 0.1 * f)),
        ("model.parameter_scale", num(1.3 - 0.02 * f)),
        ("initial.q", list(&q0)),
    ])
    .unwrap()
}

/// Every array to 1e-12, the same info (but the lane width) and, for a stopped run, the same
/// error at the same time with the same partial log.
fn assert_close_to_engine(lane: &Result<Run, SimError>, engine: &Result<Run, SimError>, what: &str) -> f64 {
    let (a, b) = match (lane, engine) {
        (Ok(a), Ok(b)) => (a, b),
        (Err(a), Err(b)) => {
            assert_eq!(std::mem::discriminant(a), std::mem::discriminant(b), "{what}: {a} in lanes, {b} in the engine");
            if let (SimError::Diverged { t: ta, norm: na, .. }, SimError::Diverged { t: tb, norm: nb, .. }) = (a, b) {
                assert_eq!(ta, tb, "{what}: the time it diverged");
                assert!((na - nb).abs() <= 1e-12 * nb.abs().max(1.0), "{what}: norm {na:e} vs {nb:e}");
            }
            (a.partial_run().unwrap(), b.partial_run().unwrap())
        }
        (a, b) => panic!("{what}: {:?} in lanes, {:?} in the engine", a.as_ref().err().map(|e| e.to_string()), b.as_ref().err().map(|e| e.to_string())),
    };
    let d = common::largest_difference(a, b, what);
    assert!(d <= 1e-12, "{what}: the lanes differ from the engine by {d:e}");
    let mut info = a.info.clone();
    info.lanes = b.info.lanes;
    assert_eq!(info, b.info, "{what}: info");
    d
}

/// A run that blows up (each step multiplies the state by ~1e6, and the lanes' last-bit
/// differences from the engine grow with the nonlinear terms): the same error at the same time
/// with as many rows, every array to 1e-12 while the engine's state is inside `|x| < 10`, and to
/// 1e-6 (relative) in the rows of the blow-up.
fn assert_explosion_as_in_engine(lane: &Result<Run, SimError>, engine: &Result<Run, SimError>, what: &str) {
    let (Err(a), Err(b)) = (lane, engine) else { panic!("{what}: both stop") };
    assert_eq!(std::mem::discriminant(a), std::mem::discriminant(b), "{what}: {a} in lanes, {b} in the engine");
    let (ra, rb) = (a.partial_run().unwrap(), b.partial_run().unwrap());
    assert_eq!(ra.log.t(), rb.log.t(), "{what}: the rows' times");
    let (q, qd) = (rb.log.get("q").unwrap(), rb.log.get("qd").unwrap());
    let calm = (0..q.rows()).take_while(|&k| q.row(k).iter().chain(qd.row(k)).all(|x| x.abs() < 10.0)).count();
    assert!(calm >= 1, "{what}: {calm} calm rows");
    // past 1e12 rad an angle's last bit is 1e-4 rad or more, and its sine is a function of that
    // bit: the lanes' fused multiply-adds round differently from the engine's separate products,
    // so from that row on the two explosions differ in value (not in their stop or rows)
    let meaningful = (0..q.rows()).take_while(|&k| q.row(k).iter().all(|x| x.abs() < 1e12)).count();
    assert!(meaningful > calm, "{what}: {meaningful} rows with meaningful angles, {calm} calm");
    for (sa, sb) in ra.log.series.iter().zip(&rb.log.series) {
        for k in 0..meaningful {
            let tol = if k < calm { 1e-12 } else { 1e-6 };
            for (x, y) in sa.row(k).iter().zip(sb.row(k)) {
                assert!((x - y).abs() <= tol * y.abs().max(1.0) || x.to_bits() == y.to_bits(), "{what}: {}[row {k}] is {x:e} in lanes, {y:e} in the engine", sa.name);
            }
        }
    }
}

fn isas() -> Vec<Isa> {
    [Isa::Avx512, Isa::Avx2, Isa::Scalar].into_iter().filter(|i| i.available()).collect()
}

fn urdf() -> Option<std::path::PathBuf> {
    let u = adaptarm_testkit::panda_urdf();
    if u.is_none() {
        eprintln!("panda.urdf not found (set ADAPTARM_PANDA_URDF); skipping");
    }
    u
}

#[test]
fn every_panda_run_of_a_lane_batch_agrees_with_the_run_alone_to_1e_12() {
    let Some(urdf) = urdf() else { return };
    for parameterisation in ["base", "standard"] {
        let base = panda(&urdf, parameterisation);
        // 11 runs: a full group of 8 and a partial one of 3 with AVX-512
        let scenarios: Vec<Scenario> = (0..11).map(|i| varied(&base, i)).collect();
        let engine: Vec<_> = scenarios.iter().map(run_in_engine).collect();
        assert!(engine.iter().all(|r| r.is_ok()), "{parameterisation}: every run completes");
        // the runs really differ
        let last = |r: &Result<Run, SimError>| r.as_ref().unwrap().log.get("theta_hat").unwrap().data.last().copied().unwrap();
        assert_ne!(last(&engine[0]).to_bits(), last(&engine[1]).to_bits());
        for isa in isas() {
            let (runs, report) = run_batch_with(&scenarios, &BatchOptions { isa: Some(isa), ..BatchOptions::default() });
            assert_eq!(report.lane_runs, 11, "{parameterisation} {isa:?}");
            assert_eq!(report.isa, isa);
            assert_eq!(report.groups, 11usize.div_ceil(isa.width()), "{parameterisation} {isa:?}");
            // every run but each group's first is a sibling of it (no engine of its own)
            assert_eq!(report.siblings, 11 - report.groups, "{parameterisation} {isa:?}");
            let mut worst = 0.0f64;
            for (i, (r, e)) in runs.iter().zip(&engine).enumerate() {
                let r = r.as_ref().unwrap();
                worst = worst.max(assert_close_to_engine(r, e, &format!("{parameterisation} {isa:?} run {i}")));
                assert_eq!(r.as_ref().unwrap().info.lanes, isa.width());
            }
            eprintln!("{parameterisation} {isa:?}: lanes within {worst:e} of the engine");
        }
    }
}

/// A job steps several lane groups in turn in one set of lane buffers (on one thread, a key
/// with 16 groups or more has jobs of two groups or more): every run of such a batch agrees with
/// the run alone to 1e-12, as in a job of one group; nothing of a group is left in the buffers
/// for the next (the runs of each group start from their own numbers and states).
#[test]
fn groups_stepped_in_turn_in_one_set_of_buffers_agree_with_the_runs_alone() {
    let Some(urdf) = urdf() else { return };
    let mut base = panda(&urdf, "base");
    base.duration = 0.01;
    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
    for isa in isas() {
        // 18 groups (or more): two groups per job on one thread; the numbers of the first 11
        // runs of `varied` (later ones blow up at these gains, see the explosion test below)
        let runs = 18 * isa.width() + 1;
        let scenarios: Vec<Scenario> = (0..runs).map(|i| varied(&base, i % 11)).collect();
        let (batch, report) = pool.install(|| run_batch_with(&scenarios, &BatchOptions { isa: Some(isa), ..BatchOptions::default() }));
        assert_eq!(report.lane_runs, runs, "{isa:?}");
        assert_eq!(report.groups, runs.div_ceil(isa.width()), "{isa:?}");
        for (i, (r, s)) in batch.iter().zip(&scenarios).enumerate() {
            assert_close_to_engine(r.as_ref().unwrap(), &run_in_engine(s), &format!("{isa:?} run {i}"));
        }
    }
}

#[test]
fn a_batch_of_shared_scenarios_gives_the_bits_of_a_batch_of_owned_ones() {
    // Python's batch hands the engine its scenarios shared (`Arc`), not copied: the same runs,
    // bit for bit in every logged array, with the same report
    let Some(urdf) = urdf() else { return };
    let mut base = panda(&urdf, "base");
    base.duration = 0.01;
    let owned: Vec<Scenario> = (0..9).map(|i| varied(&base, i)).collect();
    let shared: Vec<std::sync::Arc<Scenario>> = owned.iter().cloned().map(std::sync::Arc::new).collect();
    for isa in isas() {
        let opts = BatchOptions { isa: Some(isa), ..BatchOptions::default() };
        let (a, ra) = run_batch_with(&owned, &opts);
        let (b, rb) = run_batch_map(&shared, &opts, |_, r| r);
        assert_eq!((ra.lane_runs, ra.groups), (rb.lane_runs, rb.groups), "{isa:?}");
        assert_eq!(rb.lane_runs, 9, "{isa:?}");
        for (i, (x, y)) in a.iter().zip(&b).enumerate() {
            let (x, y) = (x.as_ref().unwrap().as_ref().unwrap(), y.as_ref().unwrap().as_ref().unwrap());
            assert_eq!(x.info.name, y.info.name, "{isa:?} run {i}");
            assert_eq!(x.log.series.len(), y.log.series.len(), "{isa:?} run {i}");
            for (sx, sy) in x.log.series.iter().zip(&y.log.series) {
                let bits = |d: &[f64]| d.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(&sx.data), bits(&sy.data), "{isa:?} run {i}: {}", sx.name);
            }
        }
    }
}

#[test]
fn a_batch_of_two_plants_gives_each_run_its_own_plant() {
    // the batch makes each robot section's arms once and shares them between its lane groups:
    // the runs of the second plant (other gravity, a finger locked elsewhere) must get theirs
    let Some(urdf) = urdf() else { return };
    let base = panda(&urdf, "base").with_values(&[("duration", num(0.02))]).unwrap();
    let other = base.with_values(&[("robot.gravity", list(&[0.0, 1.5, -9.0])), ("robot.fixed_positions", list(&[0.01, 0.03]))]).unwrap();
    let scenarios: Vec<Scenario> = (0..6).map(|i| varied(if i % 2 == 0 { &base } else { &other }, i)).collect();
    let engine: Vec<_> = scenarios.iter().map(run_in_engine).collect();
    let last = |r: &Result<Run, SimError>| r.as_ref().unwrap().log.get("q").unwrap().data.last().copied().unwrap();
    // the two plants really differ (same numbers of run 0 on the other plant)
    assert_ne!(last(&engine[0]).to_bits(), last(&run_in_engine(&varied(&other, 0))).to_bits());
    for isa in isas() {
        let (runs, report) = run_batch_with(&scenarios, &BatchOptions { isa: Some(isa), ..BatchOptions::default() });
        assert_eq!(report.lane_runs, 6, "{isa:?}");
        for (i, (r, e)) in runs.iter().zip(&engine).enumerate() {
            assert_close_to_engine(r.as_ref().unwrap(), e, &format!("{isa:?} run {i}"));
        }
    }
}

#[test]
fn panda_lanes_with_monitors_off_decimation_and_substeps_agree_with_the_runs_alone() {
    let Some(urdf) = urdf() else { return };
    let base = panda(&urdf, "base")
        .with_values(&[("duration", num(0.0305)), ("output.monitors", toml::Value::Boolean(false)), ("output.decimation", toml::Value::Integer(4)), ("sampling.substeps", toml::Value::Integer(2))])
        .unwrap();
    let scenarios: Vec<Scenario> = (0..5).map(|i| varied(&base, i)).collect();
    for isa in isas() {
        let (runs, report) = run_batch_with(&scenarios, &BatchOptions { isa: Some(isa), ..BatchOptions::default() });
        assert_eq!(report.lane_runs, 5);
        for (i, (r, s)) in runs.iter().zip(&scenarios).enumerate() {
            let r = r.as_ref().unwrap();
            assert_close_to_engine(r, &run_in_engine(s), &format!("{isa:?} run {i}"));
            // the shortened last period and its final row are there
            assert_eq!(r.as_ref().unwrap().log.t().last(), Some(&0.0305));
        }
    }
}

#[test]
fn a_panda_run_that_stops_early_stops_as_alone_and_its_lane_mates_go_on() {
    let Some(urdf) = urdf() else { return };
    let base = panda(&urdf, "base").with_values(&[("duration", num(0.06))]).unwrap();
    let mut scenarios: Vec<Scenario> = (0..10).map(|i| varied(&base, i)).collect();
    // the wrist starts 0.4 rad off: its velocity peaks near 9 rad/s at step 11, past a bound of 5
    scenarios[2] = scenarios[2].with_values(&[("initial.q", list(&[0.3, -0.2, 0.3, -1.7, 0.3, 1.9, 1.5])), ("output.divergence_bound", num(5.0))]).unwrap();
    // a wrist damping RK4 at 1 kHz cannot integrate (h K_D / H_77 ~ 100), with no bound to speak
    // of: it grows by ~1e6 a step and overflows past any bound (or to infinity)
    scenarios[5] = scenarios[5].with_values(&[("controller.kd", list(&[20.0, 20.0, 10.0, 10.0, 2.0, 2.0, 700.0])), ("output.divergence_bound", num(1e300))]).unwrap();
    // a bound below the start: it stops after its first step
    scenarios[8] = scenarios[8].with_values(&[("output.divergence_bound", num(1.5))]).unwrap();
    // the wrist's damping of run 5 with the others' bound: it differs from them in its numbers
    // alone, so it is a sibling (no engine of its own) until its step fails and the engine,
    // built then with its rows, stops it
    // (lanes 0-3 of the second group of four: run 4 its first, with its engine)
    scenarios[6] = scenarios[6].with_values(&[("controller.kd", list(&[20.0, 20.0, 10.0, 10.0, 2.0, 2.0, 700.0]))]).unwrap();
    let engine: Vec<_> = scenarios.iter().map(run_in_engine).collect();
    assert!(matches!(engine[2], Err(SimError::Diverged { .. })), "{:?}", engine[2].as_ref().err().map(|e| e.to_string()));
    assert!(matches!(engine[5], Err(SimError::Diverged { .. }) | Err(SimError::NonFinite { .. }) | Err(SimError::DynamicsFailed { .. })), "{:?}", engine[5].as_ref().err().map(|e| e.to_string()));
    assert!(matches!(engine[8], Err(SimError::Diverged { .. })), "{:?}", engine[8].as_ref().err().map(|e| e.to_string()));
    assert!(matches!(engine[6], Err(SimError::Diverged { .. }) | Err(SimError::NonFinite { .. }) | Err(SimError::DynamicsFailed { .. })), "{:?}", engine[6].as_ref().err().map(|e| e.to_string()));
    for isa in isas() {
        let (runs, report) = run_batch_with(&scenarios, &BatchOptions { isa: Some(isa), ..BatchOptions::default() });
        assert_eq!(report.lane_runs, 10, "{isa:?}: the stopped runs were lane runs");
        // (groups of one run with the scalar code: no siblings)
        assert!(report.siblings > 0 || isa.width() == 1, "{isa:?}: {report:?}");
        for (i, (r, e)) in runs.iter().zip(&engine).enumerate() {
            let r = r.as_ref().unwrap();
            if i == 5 || i == 6 {
                assert_explosion_as_in_engine(r, e, &format!("{isa:?} run {i}"));
                continue;
            }
            assert_close_to_engine(r, e, &format!("{isa:?} run {i}"));
            if ![2, 6, 8].contains(&i) {
                assert!(r.is_ok(), "{isa:?} run {i} completes");
            }
        }
        let rows = |i: usize| runs[i].as_ref().unwrap().as_ref().unwrap_err().partial_run().unwrap().log.get("t").unwrap().rows();
        assert_eq!(rows(2), 8, "{isa:?}: the diverged run keeps its rows up to step 7 (the state at step 8 is past the bound)");
        assert!(rows(5) > 2, "{isa:?}: the overflowing run keeps its {} rows", rows(5));
        assert_eq!(rows(8), 1, "{isa:?}: the run stopped after its first step keeps its first row");
    }
}

#[test]
fn other_structures_take_the_ordinary_path_beside_the_panda_lanes() {
    let Some(urdf) = urdf() else { return };
    let base = panda(&urdf, "base").with_values(&[("duration", num(0.01))]).unwrap();
    let kco89 = load_scenario(Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/kco89.toml")).unwrap().with_values(&[("duration", num(0.5))]).unwrap();
    let continuous = base.with_values(&[("sampling.mode", toml::Value::String("continuous".into()))]).unwrap();
    let friction = base.with_values(&[("plant.viscous", list(&[0.1; 7]))]).unwrap();
    let other_trajectory = varied(&base, 1).with_values(&[("trajectory.frequency", num(0.7))]).unwrap();
    let scenarios = vec![varied(&base, 1), kco89.clone(), continuous.clone(), varied(&base, 2), friction.clone(), other_trajectory.clone(), varied(&base, 3)];
    let (runs, report) = run_batch_with(&scenarios, &BatchOptions::default());
    // 4 Panda lane runs in 2 groups (one trajectory each), the KCO89 run in its own lanes
    assert_eq!(report.lane_runs, 5);
    assert_eq!(report.groups, 3);
    for (i, (r, s)) in runs.iter().zip(&scenarios).enumerate() {
        assert_close_to_engine(r.as_ref().unwrap(), &run_in_engine(s), &format!("mixed batch run {i}"));
    }
    for i in [2, 4] {
        assert_eq!(runs[i].as_ref().unwrap().as_ref().unwrap().info.lanes, 1, "run {i} alone");
    }
    // run_scenario is the engine's run for the Panda
    assert_close_to_engine(&run_scenario(&scenarios[0]), &run_in_engine(&scenarios[0]), "run_scenario");
    // with lanes off every run is alone
    let (runs, report) = run_batch_with(&scenarios, &BatchOptions { no_lanes: true, ..BatchOptions::default() });
    assert_eq!(report.lane_runs, 0);
    assert!(runs.iter().all(|r| r.as_ref().unwrap().as_ref().unwrap().info.lanes == 1));
}


