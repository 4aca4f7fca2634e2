//! Loops and systems shared by the simulator tests.
#![allow(dead_code)]

use std::sync::Arc;

use adaptarm_control::{kco89_reference, Gradient, Kco89Controller};
use adaptarm_dynamics::{Dynamics, Kco89Arm};
use adaptarm_sim::{ArmPlant, ClosedLoop, Integrator, Mode, Run, Settings, StrictPassivity};

/// `Gamma^-1` of `Gamma = g I` (p x p), row-major.
pub fn diag_inverse(g: f64, p: usize) -> Vec<f64> {
    let mut m = vec![0.0; p * p];
    for i in 0..p {
        m[i * p + i] = 1.0 / g;
    }
    m
}

/// The KCO89-sim reference case (SPEC.md section 2) as a closed loop: continuous time, RK4 at
/// 1 kHz, gradient law with Gamma = 0.2 I, theta^(0) = 0.
pub fn kco89_loop() -> ClosedLoop {
    let arm: Arc<dyn Dynamics> = Arc::new(Kco89Arm::paper());
    let mut cl = ClosedLoop::new(ArmPlant::new(arm.clone()), arm, Arc::new(Kco89Controller::paper()), Arc::new(kco89_reference()))
        .with_adaptation(Box::new(Gradient::diagonal(&[0.2; 4]).unwrap()));
    cl.initial.theta_hat = Some(vec![0.0; 4]);
    cl.monitors.gain_inverse = Some(diag_inverse(0.2, 4));
    cl.monitors.strict = StrictPassivity::FilterPole { lambda: 30.0 };
    cl.settings = Settings { duration: 2.0, mode: Mode::Continuous, period: 1e-3, integrator: Integrator::Rk4 { substeps: 1 }, ..Settings::default() };
    cl
}

use adaptarm_dynamics::spatial::{rpy, SpatialInertia};
use adaptarm_dynamics::{JointKind, Model};
use nalgebra::{Matrix3, Vector3};

/// The Panda's joint origins (xyz, rpy), all axes z.
const PANDA_ORIGINS: [([f64; 3], [f64; 3]); 7] = [
    ([0.0, 0.0, 0.333], [0.0, 0.0, 0.0]),
    ([0.0, 0.0, 0.0], [-std::f64::consts::FRAC_PI_2, 0.0, 0.0]),
    ([0.0, -0.316, 0.0], [std::f64::consts::FRAC_PI_2, 0.0, 0.0]),
    ([0.0825, 0.0, 0.0], [std::f64::consts::FRAC_PI_2, 0.0, 0.0]),
    ([-0.0825, 0.384, 0.0], [-std::f64::consts::FRAC_PI_2, 0.0, 0.0]),
    ([0.0, 0.0, 0.0], [std::f64::consts::FRAC_PI_2, 0.0, 0.0]),
    ([0.088, 0.0, 0.0], [std::f64::consts::FRAC_PI_2, 0.0, 0.0]),
];

/// A 7-joint chain with the Panda's kinematics and made-up inertias, gravity on.
pub fn panda_like() -> Model {
    let mut m = Model::new("panda_like", "world");
    for (i, (xyz, r)) in PANDA_ORIGINS.iter().enumerate() {
        let inertia = SpatialInertia::from_com(
            2.0 - 0.2 * i as f64,
            Vector3::new(0.01, -0.02, 0.03),
            Matrix3::new(0.02, 0.001, 0.0, 0.001, 0.03, 0.002, 0.0, 0.002, 0.025),
        );
        let parent = if i == 0 { None } else { Some(i - 1) };
        let pose = (rpy(r[0], r[1], r[2]), Vector3::new(xyz[0], xyz[1], xyz[2]));
        m.add_joint(&format!("joint{}", i + 1), &format!("link{}", i + 1), JointKind::Revolute, parent, pose, Vector3::z(), inertia).unwrap();
    }
    m
}


/// The largest difference of two runs' logs over every array, relative to
/// `max(1, |engine value|)`; the same arrays and row counts, and a non-finite difference only
/// where both hold the same bits (the lane tests compare a lane run with the engine's).
pub fn largest_difference(lane: &Run, engine: &Run, what: &str) -> f64 {
    assert_eq!(lane.log.names(), engine.log.names(), "{what}: arrays");
    let mut worst = 0.0f64;
    for (a, b) in lane.log.series.iter().zip(&engine.log.series) {
        assert_eq!(a.data.len(), b.data.len(), "{what}: {} rows", a.name);
        for (k, (x, y)) in a.data.iter().zip(&b.data).enumerate() {
            let d = (x - y).abs() / y.abs().max(1.0);
            assert!(d.is_finite() || x.to_bits() == y.to_bits(), "{what}: {}[{k}] is {x:e} in the lanes, {y:e} in the engine", a.name);
            worst = worst.max(if d.is_finite() { d } else { 0.0 });
        }
    }
    worst
}
