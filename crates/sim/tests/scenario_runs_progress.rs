//! A run reports its progress into a shared counter that another thread can read while it runs.

use std::sync::Arc;

use adaptarm_sim::{load_scenario, run_scenario_with_progress, RunProgress};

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
