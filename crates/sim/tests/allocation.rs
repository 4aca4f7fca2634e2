//! The hot path allocates nothing: a run of twice the length makes exactly as many heap
//! allocations as a short one (everything is allocated at set-up, the log with its full
//! capacity), in continuous and sampled mode, with RK4 and DOP853.

mod common;

use adaptarm_sim::{Dop853, FnSystem, Integrator, Mode, Rk4, Tolerances};
use adaptarm_testkit::{count_allocations as count, CountingAllocator};

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

#[test]
fn integrator_steps_do_not_allocate() {
    let mut sys = FnSystem::new(2, |_t, x: &[f64], dx: &mut [f64]| {
        dx[0] = x[1];
        dx[1] = -x[0];
    });
    let mut rk4 = Rk4::new(2);
    let mut dop = Dop853::new(2, Tolerances { rtol: 1e-10, atol: 1e-10 });
    let mut x = [1.0, 0.0];
    let (n, _) = count(|| rk4.integrate(&mut sys, 0.0, 1.0, 1000, &mut x).unwrap());
    assert_eq!(n, 0, "RK4");
    let (n, _) = count(|| dop.integrate(&mut sys, 0.0, 10.0, &mut x).unwrap());
    assert_eq!(n, 0, "DOP853 {:?}", dop.stats);
}

#[test]
fn a_closed_loop_run_allocates_only_at_set_up() {
    type Configure = fn(&mut adaptarm_sim::ClosedLoop);
    let cases: [(&str, Configure); 3] = [
        ("continuous rk4", |_| {}),
        ("continuous dop853", |cl| cl.settings.integrator = Integrator::Dop853 { tol: Tolerances { rtol: 1e-9, atol: 1e-9 } }),
        ("sampled rk4", |cl| {
            cl.settings.mode = Mode::Sampled;
            cl.settings.integrator = Integrator::Rk4 { substeps: 3 };
        }),
    ];
    for (name, configure) in cases {
        let allocations = |duration: f64| {
            let mut cl = common::kco89_loop();
            cl.settings.duration = duration;
            configure(&mut cl);
            cl.monitors.enabled = true;
            let (n, run) = count(move || cl.run().map(|r| r.log.len()));
            (n, run.unwrap())
        };
        let (short, rows_short) = allocations(0.5);
        let (long, rows_long) = allocations(1.0);
        assert!(rows_long > rows_short);
        assert_eq!(short, long, "{name}: a run twice as long made {long} allocations instead of {short}");
    }
}

#[test]
fn a_position_only_run_with_sensors_and_actuators_allocates_only_at_set_up() {
    // PT01: observer, desired regressor, quantisation, seeded noise, delay, saturation, rate limit
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/pt01.toml");
    let base = adaptarm_sim::Scenario::from_file(path).unwrap();
    let allocations = |duration: f64| {
        let s = base
            .with_values(&[
                ("duration", duration.into()),
                ("output.metrics_after", 0.0.into()),
                ("sensor.noise_std", 1e-4.into()),
                ("sensor.delay", 1.into()),
                ("actuator.saturation", 100.0.into()),
                ("actuator.rate_limit", 1e4.into()),
            ])
            .unwrap();
        let cl = adaptarm_sim::build_loop(&s).unwrap();
        let (n, run) = count(move || cl.run().map(|r| r.log.len()));
        (n, run.unwrap())
    };
    let (short, rows_short) = allocations(0.5);
    let (long, rows_long) = allocations(1.0);
    assert!(rows_long > rows_short);
    assert_eq!(short, long, "a run twice as long made {long} allocations instead of {short}");
}
