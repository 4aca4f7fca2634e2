//! Closed-loop Lyapunov facts checked pointwise at random states, with the plant's acceleration
//! from forward dynamics, and `H'` and the passivity output's rate `v'` by finite differences along
//! the motion (independent of the `C` used inside and of the controller's own `f1`).
//!
//! With `theta~ = theta^ - theta`:
//!
//! * Slotine-Li + gradient: `V = s^T H s / 2 + theta~^T Gamma^-1 theta~ / 2`, `V' = -s^T K_D s`.
//! * KCO89 + gradient: `V = v^T H v / 2 + theta~^T Gamma^-1 theta~ / 2`, `V' = -lambda v^T H v`.
//! * Slotine-Li + PI (`theta^ = theta_i - K Phi^T s`):
//!   `V = s^T H s / 2 + (theta_i - theta)^T K_I^-1 (theta_i - theta) / 2`,
//!   `V' = -s^T K_D s - (Phi^T s)^T K (Phi^T s)`.
//! * Slotine-Li + composite (filters consistent, `tau_f = W theta`):
//!   `V = s^T H s / 2 + theta~^T P^-1 theta~ / 2`, `V' = -s^T K_D s - |eps|^2 / 2`.
//!
//! Diagonal and full gains; a sign error anywhere (controller, torque, law) breaks the equality.

mod common;

use adaptarm_control::{
    kco89_torque, AdaptationInputs, AdaptationLaw, Composite, Controller, GainMatrix, Gradient, Kco89Controller, Measurement, ProportionalIntegral,
    Reference, Signals, SlotineLi,
};
use adaptarm_dynamics::base_parameters::SplitMix64;
use adaptarm_dynamics::{Dynamics, Kco89Arm};
use common::{arm3, mass_matrix, mass_matrix_rate, mat_vec, quad, random_vec};
use nalgebra::DMatrix;

/// The closed loop at one state: the passivity output `v`, its rate `v'`, the stored-energy rate
/// `v^T H v' + v^T H' v / 2`, `Phi`, `H`.
struct ClosedLoop {
    v: Vec<f64>,
    energy_rate: f64,
    phi: DMatrix<f64>,
    h: DMatrix<f64>,
    q: Vec<f64>,
    qd: Vec<f64>,
}

/// A random state of `arm` under `controller` with estimate `theta_hat`.
fn closed_loop(arm: &dyn Dynamics, controller: &dyn Controller, theta_hat: &[f64], rng: &mut SplitMix64) -> ClosedLoop {
    let n = arm.dof();
    let p = arm.num_parameters();
    let mut ws = arm.workspace();
    let r = |rng: &mut SplitMix64| random_vec(rng, n, 1.0);
    let (q, qd, q_d, qd_d, qdd_d) = (r(rng), r(rng), r(rng), r(rng), r(rng));
    let xc = random_vec(rng, controller.state_dim(), 0.5);
    let m = Measurement { t: 0.0, q: &q, qd: &qd };
    let rf = Reference { q_d: &q_d, qd_d: &qd_d, qdd_d: &qdd_d };
    let mut s = Signals::new(n);
    controller.signals(&m, &rf, &xc, &mut s);
    let mut phi = DMatrix::zeros(n, p);
    let mut tau = vec![0.0; n];
    kco89_torque(arm, &mut ws, controller, &m, &rf, &s, theta_hat, &mut phi, &mut tau).unwrap();
    let mut qdd = vec![0.0; n];
    arm.forward_dynamics(&mut ws, &q, &qd, &tau, &mut qdd).unwrap();
    let mut dxc = vec![0.0; controller.state_dim()];
    controller.state_derivative(&m, &rf, &xc, &mut dxc);
    // v' by a central difference along the closed-loop motion (q, q', q_d, q'_d, x_c move with
    // their derivatives), so that it does not rely on what the controller says f1 is
    let step = 1e-6;
    let v_at = |sign: f64| {
        let mv = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x + sign * step * y).collect::<Vec<f64>>();
        let (q1, qd1, qdes1, qddes1, xc1) = (mv(&q, &qd), mv(&qd, &qdd), mv(&q_d, &qd_d), mv(&qd_d, &qdd_d), mv(&xc, &dxc));
        let mut s1 = Signals::new(n);
        controller.signals(&Measurement { t: 0.0, q: &q1, qd: &qd1 }, &Reference { q_d: &qdes1, qd_d: &qddes1, qdd_d: &qdd_d }, &xc1, &mut s1);
        s1.v
    };
    let (vp, vm) = (v_at(1.0), v_at(-1.0));
    let v_dot: Vec<f64> = (0..n).map(|i| (vp[i] - vm[i]) / (2.0 * step)).collect();
    let h = mass_matrix(arm, &q);
    let h_dot = mass_matrix_rate(arm, &q, &qd);
    let energy_rate = quad(&s.v, &h, &v_dot) + 0.5 * quad(&s.v, &h_dot, &s.v);
    ClosedLoop { v: s.v, energy_rate, phi, h, q, qd }
}

fn spd(p: usize, rng: &mut SplitMix64) -> DMatrix<f64> {
    let a = DMatrix::from_fn(p, p, |_, _| rng.uniform(-0.3, 0.3));
    &a * a.transpose() + DMatrix::identity(p, p) * 0.2
}

fn arms() -> Vec<Box<dyn Dynamics>> {
    vec![Box::new(Kco89Arm::paper()), Box::new(arm3(false))]
}

fn perturbed(theta: &[f64], rng: &mut SplitMix64) -> Vec<f64> {
    theta.iter().map(|t| t + rng.uniform(-0.3, 0.3)).collect()
}

fn assert_rate(v_dot: f64, expected: f64, what: &str) {
    assert!(expected <= 0.0, "{what}: the theory's V' must be <= 0 ({expected})");
    assert!((v_dot - expected).abs() < 1e-6 * (1.0 + expected.abs()), "{what}: V' = {v_dot}, theory {expected}");
}

/// `V'` of a gradient law's closed loop: `energy_rate + theta~^T Gamma^-1 theta^'`.
fn gradient_rate(arm: &dyn Dynamics, controller: &dyn Controller, law: &mut Gradient, rng: &mut SplitMix64) -> (f64, ClosedLoop) {
    let theta = arm.parameters();
    let theta_hat = perturbed(&theta, rng);
    let cl = closed_loop(arm, controller, &theta_hat, rng);
    let empty = DMatrix::zeros(0, 0);
    let inputs = AdaptationInputs { t: 0.0, phi: &cl.phi, v: &cl.v, y_p: &empty, y_g: &empty, tau: &[] };
    law.check_inputs(&inputs).unwrap();
    let mut theta_dot = vec![0.0; theta.len()];
    law.state_derivative(&theta_hat, &inputs, &mut theta_dot);
    let gamma_inv = law.gamma().to_matrix().try_inverse().unwrap();
    let err: Vec<f64> = (0..theta.len()).map(|j| theta_hat[j] - theta[j]).collect();
    (cl.energy_rate + quad(&err, &gamma_inv, &theta_dot), cl)
}

#[test]
fn slotine_li_with_gradient_has_v_dot_equal_to_minus_s_kd_s() {
    let mut rng = SplitMix64::new(11);
    for arm in &arms() {
        let (n, p) = (arm.dof(), arm.num_parameters());
        let k_d: Vec<f64> = (0..n).map(|i| 2.0 + i as f64).collect();
        let controller = SlotineLi::new(&vec![5.0; n], &k_d).unwrap();
        for mut law in [Gradient::diagonal(&vec![0.2; p]).unwrap(), Gradient::matrix(spd(p, &mut rng)).unwrap()] {
            for _ in 0..25 {
                let (rate, cl) = gradient_rate(arm.as_ref(), &controller, &mut law, &mut rng);
                let expected = -(0..n).map(|i| k_d[i] * cl.v[i] * cl.v[i]).sum::<f64>();
                assert_rate(rate, expected, "Slotine-Li + gradient");
            }
        }
    }
}

#[test]
fn kco89_with_gradient_has_v_dot_equal_to_minus_lambda_v_h_v() {
    let mut rng = SplitMix64::new(12);
    for arm in &arms() {
        let (n, p) = (arm.dof(), arm.num_parameters());
        let controller = Kco89Controller::new(&vec![40.0; n], &vec![400.0; n], 30.0).unwrap();
        for mut law in [Gradient::diagonal(&vec![0.2; p]).unwrap(), Gradient::matrix(spd(p, &mut rng)).unwrap()] {
            for _ in 0..25 {
                let (rate, cl) = gradient_rate(arm.as_ref(), &controller, &mut law, &mut rng);
                assert_rate(rate, -controller.lambda() * quad(&cl.v, &cl.h, &cl.v), "KCO89 + gradient");
            }
        }
    }
}

#[test]
fn slotine_li_with_proportional_integral_law() {
    let mut rng = SplitMix64::new(13);
    for arm in &arms() {
        let (n, p) = (arm.dof(), arm.num_parameters());
        let controller = SlotineLi::new(&vec![4.0; n], &vec![3.0; n]).unwrap();
        let laws = [
            ProportionalIntegral::diagonal(&vec![0.3; p], &vec![0.05; p]).unwrap(),
            ProportionalIntegral::new(GainMatrix::full("k_i", spd(p, &mut rng)).unwrap(), GainMatrix::full("k", spd(p, &mut rng) * 0.1).unwrap()).unwrap(),
        ];
        for mut law in laws {
            for _ in 0..25 {
                let theta = arm.parameters();
                let theta_i = perturbed(&theta, &mut rng);
                // the controller uses theta^ = theta_i - K Phi^T s, and Phi does not depend on theta^
                let probe = closed_loop(arm.as_ref(), &controller, &theta, &mut rng.clone());
                let empty = DMatrix::zeros(0, 0);
                let inputs = AdaptationInputs { t: 0.0, phi: &probe.phi, v: &probe.v, y_p: &empty, y_g: &empty, tau: &[] };
                let mut theta_hat = vec![0.0; p];
                law.theta_hat(&theta_i, &inputs, &mut theta_hat);
                let cl = closed_loop(arm.as_ref(), &controller, &theta_hat, &mut rng);
                assert_eq!(cl.v, probe.v);
                let mut d_theta_i = vec![0.0; p];
                law.state_derivative(&theta_i, &inputs, &mut d_theta_i);
                let k_i_inv = law.k_i().to_matrix().try_inverse().unwrap();
                let err: Vec<f64> = (0..p).map(|j| theta_i[j] - theta[j]).collect();
                let rate = cl.energy_rate + quad(&err, &k_i_inv, &d_theta_i);
                let g: Vec<f64> = (0..p).map(|j| (0..n).map(|i| cl.phi[(i, j)] * cl.v[i]).sum()).collect();
                let expected = -3.0 * cl.v.iter().map(|x| x * x).sum::<f64>() - quad(&g, &law.k().to_matrix(), &g);
                assert_rate(rate, expected, "Slotine-Li + PI");
            }
        }
    }
}

#[test]
fn slotine_li_with_composite_law() {
    let mut rng = SplitMix64::new(14);
    for arm in &arms() {
        let (n, p) = (arm.dof(), arm.num_parameters());
        let controller = SlotineLi::new(&vec![4.0; n], &vec![3.0; n]).unwrap();
        let omega = 7.0;
        let mut law = Composite::new(n, GainMatrix::full("p0", spd(p, &mut rng)).unwrap(), omega).unwrap();
        let mut ws = arm.workspace();
        for _ in 0..25 {
            let theta = arm.parameters();
            let theta_hat = perturbed(&theta, &mut rng);
            let cl = closed_loop(arm.as_ref(), &controller, &theta_hat, &mut rng);
            let (mut y_p, mut y_g) = (DMatrix::zeros(n, p), DMatrix::zeros(n, p));
            arm.momentum_regressor(&mut ws, &cl.q, &cl.qd, &mut y_p).unwrap();
            arm.gravity_coriolis_transpose_regressor(&mut ws, &cl.q, &cl.qd, &mut y_g).unwrap();
            // a state with P SPD, a random Z and tau_f = W theta (the filters' invariant)
            let pm = spd(p, &mut rng);
            let z = DMatrix::from_fn(n, p, |_, _| rng.uniform(-0.5, 0.5));
            let w = &y_p * omega + &z;
            let tau_f = mat_vec(&w, &theta);
            let mut x = theta_hat.clone();
            x.extend_from_slice(pm.as_slice());
            x.extend_from_slice(z.as_slice());
            x.extend_from_slice(&tau_f);
            assert_eq!(x.len(), law.state_dim());
            let tau = vec![0.3; n];
            let inputs = AdaptationInputs { t: 0.0, phi: &cl.phi, v: &cl.v, y_p: &y_p, y_g: &y_g, tau: &tau };
            law.check_inputs(&inputs).unwrap();
            let mut dx = vec![0.0; law.state_dim()];
            law.state_derivative(&x, &inputs, &mut dx);
            let p_inv = pm.clone().try_inverse().unwrap();
            let dp = DMatrix::from_column_slice(p, p, &dx[p..p + p * p]);
            let err: Vec<f64> = (0..p).map(|j| theta_hat[j] - theta[j]).collect();
            // V' = energy + theta~^T P^-1 theta^' + theta~^T (P^-1)' theta~ / 2,  (P^-1)' = -P^-1 P' P^-1
            let dp_inv = -(&p_inv * &dp * &p_inv);
            let rate = cl.energy_rate + quad(&err, &p_inv, &dx[..p]) + 0.5 * quad(&err, &dp_inv, &err);
            let eps = mat_vec(&w, &err);
            let expected = -3.0 * cl.v.iter().map(|x| x * x).sum::<f64>() - 0.5 * eps.iter().map(|e| e * e).sum::<f64>();
            assert_rate(rate, expected, "Slotine-Li + composite");
        }
    }
}
