//! Least-squares identification of base parameters: exact data give the base values, the
//! reported deviations are the spread of the estimate over repeated noisy experiments, and data
//! that do not excite a direction say so (infinite deviation and condition number).

mod common;

use adaptarm_dynamics::base_parameters::{base_parameters, SplitMix64, DEFAULT_TOL};
use adaptarm_dynamics::identification::{identify, least_squares};
use adaptarm_dynamics::{Dynamics, DynamicsError};
use common::{planar_2r, random_tree};
use nalgebra::{DMatrix, Vector3};

/// `rows` random states of `arm` and their torques, row-major.
fn data(arm: &dyn Dynamics, rows: usize, seed: u64) -> (Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>) {
    let n = arm.dof();
    let mut rng = SplitMix64::new(seed);
    let mut draw = |s: f64| (0..rows * n).map(|_| rng.uniform(-s, s)).collect::<Vec<f64>>();
    let (q, qd, qdd) = (draw(3.0), draw(2.0), draw(2.0));
    let mut ws = arm.workspace();
    let mut tau = vec![0.0; rows * n];
    for k in 0..rows {
        let at = k * n..(k + 1) * n;
        arm.rnea(&mut ws, &q[at.clone()], &qd[at.clone()], &qdd[at.clone()], &mut tau[at]).unwrap();
    }
    (q, qd, qdd, tau)
}

/// A standard normal sample (Box-Muller).
fn normal(rng: &mut SplitMix64) -> f64 {
    let (u1, u2) = (rng.uniform(f64::EPSILON, 1.0), rng.uniform(0.0, 1.0));
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

#[test]
fn exact_data_give_the_base_values() {
    for seed in 0..3 {
        let arm = random_tree(4 + seed as usize, 300 + seed);
        let base = base_parameters(&arm, DEFAULT_TOL).unwrap();
        let (q, qd, qdd, tau) = data(&arm, 40, seed);
        let fit = identify(&arm, &base, &q, &qd, &qdd, &tau).unwrap();
        for (x, y) in fit.values.iter().zip(&base.values) {
            assert!((x - y).abs() <= 1e-8 * (1.0 + y.abs()), "{x} vs {y}");
        }
        assert!(fit.residual_std < 1e-10, "{}", fit.residual_std);
        assert!(fit.condition_number.is_finite() && fit.condition_number >= 1.0);
        assert_eq!(fit.rows, 40 * arm.dof());
    }
}

#[test]
fn the_reported_deviations_are_the_spread_over_repeated_experiments() {
    let arm = planar_2r(Vector3::new(0.4, 0.1, 0.0));
    let base = base_parameters(&arm, DEFAULT_TOL).unwrap();
    let (q, qd, qdd, tau) = data(&arm, 60, 7);
    let noise = 0.05;
    let mut rng = SplitMix64::new(99);
    let trials = 400;
    let r = base.count();
    let (mut sum, mut sum2, mut reported) = (vec![0.0; r], vec![0.0; r], vec![0.0; r]);
    let mut sigma2 = 0.0;
    for _ in 0..trials {
        let noisy: Vec<f64> = tau.iter().map(|t| t + noise * normal(&mut rng)).collect();
        let fit = identify(&arm, &base, &q, &qd, &qdd, &noisy).unwrap();
        for i in 0..r {
            let e = fit.values[i] - base.values[i];
            sum[i] += e;
            sum2[i] += e * e;
            reported[i] += fit.std[i] / trials as f64;
        }
        sigma2 += fit.residual_std.powi(2) / trials as f64;
    }
    // the residual variance is unbiased: its mean over the trials is the noise's variance
    assert!((sigma2.sqrt() / noise - 1.0).abs() < 0.02, "sigma {} for noise {noise}", sigma2.sqrt());
    for i in 0..r {
        let mean = sum[i] / trials as f64;
        let spread = (sum2[i] / trials as f64 - mean * mean).sqrt();
        // 400 trials: the sample deviation is within about 7 % of the true one (2 sigma)
        assert!((spread / reported[i] - 1.0).abs() < 0.15, "parameter {i}: spread {spread:e}, reported {:e}", reported[i]);
        assert!(mean.abs() < 4.0 * spread / (trials as f64).sqrt(), "parameter {i}: biased ({mean:e})");
    }
}

#[test]
fn data_that_do_not_excite_a_direction_say_so() {
    let arm = planar_2r(Vector3::new(0.4, 0.1, 0.0));
    let base = base_parameters(&arm, DEFAULT_TOL).unwrap();
    // at rest, in a horizontal plane, with one acceleration pattern: the torque sees only H q''
    let rows = 20;
    let q = [0.3, 0.5].repeat(rows);
    let qd = vec![0.0; 2 * rows];
    let qdd = [1.0, 0.0].repeat(rows);
    let mut ws = arm.workspace();
    let mut tau = vec![0.0; 2 * rows];
    for k in 0..rows {
        arm.rnea(&mut ws, &q[2 * k..2 * k + 2], &qd[2 * k..2 * k + 2], &qdd[2 * k..2 * k + 2], &mut tau[2 * k..2 * k + 2]).unwrap();
    }
    let fit = identify(&arm, &base, &q, &qd, &qdd, &tau).unwrap();
    assert_eq!(fit.condition_number, f64::INFINITY);
    assert!(fit.std.iter().any(|s| s.is_infinite()), "{:?}", fit.std);
}

#[test]
fn too_few_rows_and_wrong_lengths_are_shape_errors() {
    let arm = planar_2r(Vector3::new(0.4, 0.1, 0.0));
    let base = base_parameters(&arm, DEFAULT_TOL).unwrap();
    let (q, qd, qdd, tau) = data(&arm, 2, 1);
    assert!(matches!(identify(&arm, &base, &q, &qd, &qdd, &tau), Err(DynamicsError::Shape { .. })));
    let (q, qd, qdd, tau) = data(&arm, 10, 1);
    assert!(matches!(identify(&arm, &base, &q, &qd, &qdd, &tau[1..]), Err(DynamicsError::Shape { ref argument, .. }) if argument == "tau"));
    assert!(matches!(least_squares(&DMatrix::zeros(5, 2), &[0.0; 4]), Err(DynamicsError::Shape { .. })));
}
