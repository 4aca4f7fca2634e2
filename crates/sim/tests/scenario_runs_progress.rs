//! A run reports its progress into a shared counter that another thread can read while it runs.

use std::sync::Arc;

use adaptarm_sim::{load_scenario, run_scenario_with_progress, RunProgress, RunStatus, SimError};

#[test]
fn a_run_reports_every_control_step_and_ends_complete() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenarios/kco89.toml");
    let s = load_scenario(path).unwrap();
    let progress = Arc::new(RunProgress::new());
    assert_eq!((progress.get(), progress.fraction()), ((0, 0), 0.0));
    // a reader thread sees the counter rise while the run goes on
    let reader = {
        let progress = progress.clone();
        std::thread::spawn(move || {
            let mut seen = Vec::new();
            for _ in 0..2000 {
                seen.push(progress.get().0);
                if progress.fraction() >= 1.0 {
                    break;
                }
                std::thread::yield_now();
            }
            seen
        })
    };
    let run = run_scenario_with_progress(&s, progress.clone()).unwrap();
    let seen = reader.join().unwrap();
    assert!(seen.windows(2).all(|w| w[0] <= w[1]), "progress never goes back");
    // 2 s at 1 ms: 2000 control steps, all done
    assert_eq!(progress.get(), (2000, 2000));
    assert_eq!(progress.fraction(), 1.0);
    assert_eq!(run.log.len(), 2001);
}

#[test]
fn a_cancel_request_stops_the_run_at_the_next_step_and_keeps_its_rows() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenarios/kco89.toml");
    // a long run (200 s, 200,000 steps), cancelled from another thread once it is under way
    let s = load_scenario(path).unwrap().with_values(&[("duration", toml::Value::Float(200.0))]).unwrap();
    let progress = Arc::new(RunProgress::new());
    let canceller = {
        let progress = progress.clone();
        std::thread::spawn(move || {
            while progress.get().0 < 1000 {
                std::thread::yield_now();
            }
            progress.cancel();
        })
    };
    let err = run_scenario_with_progress(&s, progress.clone()).unwrap_err();
    canceller.join().unwrap();
    assert!(progress.is_cancelled());
    let SimError::Cancelled { t, run } = err else { panic!("expected Cancelled, got {err}") };
    let done = progress.get().0;
    assert!((1000..200_000).contains(&done), "stopped after {done} steps");
    // every step done is logged (decimation 1), and the stop time is the last step's
    assert_eq!(run.log.len(), done);
    assert!((t - done as f64 * 1e-3).abs() < 1e-9, "t = {t}, {done} steps");
    assert_eq!(run.info.status, RunStatus::Stopped { t, reason: "cancelled".into() });
    assert!(format!("{}", SimError::Cancelled { t, run }).contains("cancelled at t ="));
}

#[test]
fn a_run_cancelled_before_it_starts_stops_at_once() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenarios/kco89.toml");
    let s = load_scenario(path).unwrap();
    let progress = Arc::new(RunProgress::new());
    progress.cancel();
    match run_scenario_with_progress(&s, progress) {
        Err(SimError::Cancelled { t, run }) => assert!(t == 0.0 && run.log.is_empty()),
        other => panic!("expected Cancelled at t = 0, got {other:?}"),
    }
}

/// With a progress reporter, a run is the same run bit for bit (a run of the lane structure is
/// stepped by the lane code either way; the engine's path differs from it in the last bits).
#[test]
fn a_run_with_progress_is_the_run_without_bit_for_bit() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenarios/kco89.toml");
    let s = load_scenario(path).unwrap();
    let plain = adaptarm_sim::run_scenario(&s).unwrap();
    let watched = run_scenario_with_progress(&s, Arc::new(RunProgress::new())).unwrap();
    assert_eq!(plain.log.names(), watched.log.names());
    for (a, b) in plain.log.series.iter().zip(&watched.log.series) {
        let bits = |x: &[f64]| x.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&a.data), bits(&b.data), "{}", a.name);
    }
    assert_eq!(plain.metrics, watched.metrics);
}
