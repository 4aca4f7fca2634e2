//! Sensors and actuators, alone and from the scenario file in the sampled loop: encoder
//! quantisation, seeded measurement noise, a delay in whole samples, torque saturation and rate
//! limit.

use std::path::Path;

use adaptarm_control::{ControlError, TorqueLimits};
use adaptarm_sim::sensor::{Delay, GaussianNoise, Quantisation, Sensor};
use adaptarm_sim::{run_scenario, Scenario, SimError};

const QUANTUM: f64 = std::f64::consts::TAU / 65536.0;

fn pt01(changes: &[(&str, toml::Value)]) -> Scenario {
    let s = Scenario::from_file(Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/pt01.toml")).unwrap();
    let mut all = vec![("duration", toml::Value::from(1.0)), ("output.metrics_after", 0.5.into())];
    all.extend(changes.iter().cloned());
    s.with_values(&all).unwrap()
}

#[test]
fn quantisation_rounds_to_the_encoder_grid() {
    let mut q = Quantisation::new(vec![0.1, QUANTUM]).unwrap();
    let mut v = [0.149, 1.0];
    q.measure(&mut v);
    assert!((v[0] - 0.1).abs() < 1e-15);
    assert!((v[1] - QUANTUM * (1.0 / QUANTUM).round()).abs() < 1e-15 && (v[1] - 1.0).abs() <= QUANTUM / 2.0);
    let mut v = [-0.151, 0.0];
    q.measure(&mut v);
    assert!((v[0] + 0.2).abs() < 1e-15);
    assert!(matches!(Quantisation::new(vec![0.0]), Err(SimError::BadOption { .. })));
}

#[test]
fn noise_is_seeded_zero_mean_and_of_the_given_deviation() {
    let draw = |seed: u64, stream: u64| {
        let mut n = GaussianNoise::new(vec![2e-3, 0.0], stream).unwrap();
        n.reset(seed);
        (0..20000)
            .map(|_| {
                let mut v = [1.0, 1.0];
                n.measure(&mut v);
                assert_eq!(v[1], 1.0, "zero deviation leaves the joint alone");
                v[0] - 1.0
            })
            .collect::<Vec<f64>>()
    };
    let a = draw(5, 1);
    assert_eq!(a, draw(5, 1), "same seed, same noise");
    assert_ne!(a, draw(6, 1), "another seed");
    assert_ne!(a, draw(5, 2), "another stream");
    let mean = a.iter().sum::<f64>() / a.len() as f64;
    let std = (a.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / a.len() as f64).sqrt();
    assert!(mean.abs() < 4.0 * 2e-3 / (a.len() as f64).sqrt(), "{mean}");
    assert!((std / 2e-3 - 1.0).abs() < 0.03, "{std}");
    assert!(matches!(GaussianNoise::new(vec![-1.0], 0), Err(SimError::BadOption { .. })));
}

#[test]
fn a_delay_gives_the_value_of_d_samples_before() {
    let mut d = Delay::new(3, 1);
    let out: Vec<f64> = (0..8)
        .map(|k| {
            let mut v = [k as f64 + 10.0];
            d.measure(&mut v);
            v[0]
        })
        .collect();
    assert_eq!(out, [10.0, 10.0, 10.0, 10.0, 11.0, 12.0, 13.0, 14.0], "the first value stands for the missing ones");
    d.reset(0);
    let mut v = [99.0];
    d.measure(&mut v);
    assert_eq!(v, [99.0], "reset forgets");
}

#[test]
fn saturation_and_rate_limit_shape_the_torque() {
    let mut s = TorqueLimits::none().with_saturation(&[1.0, f64::INFINITY]).unwrap();
    let mut t = [3.0, -1e9];
    s.apply(0.0, &mut t);
    assert_eq!(t, [1.0, -1e9]);
    let mut r = TorqueLimits::none().with_rate_limit(&[10.0]).unwrap();
    let mut seq = Vec::new();
    for u in [5.0, 5.0, -5.0, -5.0, 0.0] {
        let mut t = [u];
        r.apply(if seq.is_empty() { 0.0 } else { 0.1 }, &mut t);
        seq.push(t[0]);
    }
    assert_eq!(seq, [5.0, 5.0, 4.0, 3.0, 2.0], "the first passes, then at most 10 N m/s x 0.1 s per step");
    r.reset();
    let mut t = [-7.0];
    r.apply(0.1, &mut t);
    assert_eq!(t, [-7.0], "after a reset the first command passes again");
    // saturation first, then the rate limit on the saturated command
    let mut both = TorqueLimits::none().with_saturation(&[2.0]).unwrap().with_rate_limit(&[10.0]).unwrap();
    let mut seq = Vec::new();
    for u in [5.0, -5.0] {
        let mut t = [u];
        both.apply(0.1, &mut t);
        seq.push(t[0]);
    }
    assert_eq!(seq, [2.0, 1.0]);
    assert!(matches!(TorqueLimits::none().with_rate_limit(&[0.0]), Err(ControlError::BadOption { ref name, .. }) if name == "rate_limit[0]"));
    assert!(matches!(TorqueLimits::none().with_saturation(&[1.0, f64::NAN]), Err(ControlError::BadOption { ref name, .. }) if name == "saturation[1]"));
}

#[test]
fn the_scenario_sensors_reach_the_controller_in_the_sampled_loop() {
    // quantisation and a delay of 2 samples, no noise: q_meas[k] = Q(q[k - 2])
    let run = run_scenario(&pt01(&[("sensor.delay", 2.into())])).unwrap();
    let (q, qm) = (run.log.get("q").unwrap(), run.log.get("q_meas").unwrap());
    let quantise = |x: f64| QUANTUM * (x / QUANTUM).round();
    for k in 0..run.log.len() {
        let src = k.saturating_sub(2);
        for i in 0..2 {
            assert_eq!(qm.row(k)[i], quantise(q.row(src)[i]), "row {k}");
        }
    }
    // plus seeded noise: on the grid, within the noise of the delayed value, reproducible
    let noisy = pt01(&[("sensor.delay", 2.into()), ("sensor.noise_std", 1e-3.into()), ("seed", 11.into())]);
    let a = run_scenario(&noisy).unwrap();
    let b = run_scenario(&noisy).unwrap();
    assert_eq!(a.log.get("q_meas"), b.log.get("q_meas"));
    let (q, qm) = (a.log.get("q").unwrap(), a.log.get("q_meas").unwrap());
    let mut dev = Vec::new();
    for k in 2..a.log.len() {
        for i in 0..2 {
            let y = qm.row(k)[i];
            assert!(((y / QUANTUM) - (y / QUANTUM).round()).abs() < 1e-6);
            dev.push(y - q.row(k - 2)[i]);
        }
    }
    let std = (dev.iter().map(|x| x * x).sum::<f64>() / dev.len() as f64).sqrt();
    assert!((std / 1e-3 - 1.0).abs() < 0.1, "measured deviation {std}");
}

#[test]
fn the_scenario_actuators_limit_the_applied_torque() {
    let run = run_scenario(&pt01(&[("duration", 4.0.into()), ("actuator.saturation", toml::Value::Array(vec![10.0.into(), 1.0.into()])), ("actuator.rate_limit", 100.0.into())])).unwrap();
    let (tau, cmd) = (run.log.get("tau").unwrap(), run.log.get("tau_cmd").unwrap());
    let limits = [10.0, 1.0];
    let step = 100.0 * 0.004;
    assert_eq!(tau.row(0), cmd.row(0).iter().zip(limits).map(|(c, l)| c.clamp(-l, l)).collect::<Vec<_>>().as_slice(), "the first command passes the rate limit");
    let (mut saturated, mut limited) = ([false; 2], false);
    for k in 0..run.log.len() {
        for i in 0..2 {
            let t = tau.row(k)[i];
            assert!(t.abs() <= limits[i] + 1e-12);
            if k > 0 {
                assert!((t - tau.row(k - 1)[i]).abs() <= step * (1.0 + 1e-12), "row {k} joint {i}");
                limited |= (cmd.row(k)[i].clamp(-limits[i], limits[i]) - tau.row(k - 1)[i]).abs() > step;
            }
            saturated[i] |= cmd.row(k)[i].abs() > limits[i];
        }
    }
    assert!((saturated[0] || saturated[1]) && limited, "both limits were active somewhere");
}

#[test]
fn sensor_and_actuator_mistakes_name_their_field() {
    let base = Scenario::from_file(Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/pt01.toml")).unwrap();
    let first = |path: &str, v: toml::Value| match base.with_value(path, v) {
        Err(SimError::Invalid { mistakes }) => mistakes[0].path.clone(),
        other => panic!("{path}: {other:?}"),
    };
    assert_eq!(first("sensor.delay", (-1).into()), "sensor.delay");
    assert_eq!(first("sensor.delay", 1.5.into()), "sensor.delay");
    assert_eq!(first("sensor.noise_std", (-1e-4).into()), "sensor.noise_std");
    assert_eq!(first("sensor.quantisation", 0.0.into()), "sensor.quantisation");
    assert_eq!(first("sensor.quantisation", toml::Value::Array(vec![1e-4.into(); 3])), "sensor.quantisation");
    assert_eq!(first("actuator.saturation", 0.0.into()), "actuator.saturation");
    assert_eq!(first("actuator.rate_limit", (-5.0).into()), "actuator.rate_limit");
    assert_eq!(first("sensor.velocity_noise_std", 0.1.into()), "sensor.velocity_noise_std");
}
