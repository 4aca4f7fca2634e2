//! Adaptation laws: outputs and updates against hand-computed values, the composite law's
//! filtered identity `W theta = tau_f` along known motions, parameter convergence from the
//! prediction error, the robust modifications' behaviour, and every documented error.

mod common;

use adaptarm_control::{AdaptationInputs, AdaptationLaw, Composite, ControlError, GainMatrix, Gradient, ProportionalIntegral, Robust};
use adaptarm_dynamics::{Dynamics, Kco89Arm};
use common::{arm3, mat_vec, rk4_step, Motion};
use nalgebra::DMatrix;

fn phi_23() -> DMatrix<f64> {
    DMatrix::from_row_slice(2, 3, &[1.0, 2.0, 0.0, 0.0, -1.0, 3.0])
}

const V: [f64; 2] = [0.5, -1.0];
// Phi^T v
const G: [f64; 3] = [0.5, 2.0, -3.0];

fn inputs<'a>(phi: &'a DMatrix<f64>, v: &'a [f64], empty: &'a DMatrix<f64>) -> AdaptationInputs<'a> {
    AdaptationInputs { t: 0.0, phi, v, y_p: empty, y_g: empty, tau: &[] }
}

fn close(a: &[f64], b: &[f64], tol: f64) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| (x - y).abs() <= tol)
}

/// Integrates a law's state under fixed inputs for `steps` RK4 steps of `h`.
fn run(law: &mut dyn AdaptationLaw, x: &mut [f64], inp: &AdaptationInputs, h: f64, steps: usize) {
    let mut f = |_t: f64, x: &[f64], dx: &mut [f64]| law.state_derivative(x, inp, dx);
    for k in 0..steps {
        rk4_step(&mut f, k as f64 * h, x, h);
    }
}

#[test]
fn gradient_by_hand_diagonal_and_full() {
    let (phi, empty) = (phi_23(), DMatrix::zeros(0, 0));
    let inp = inputs(&phi, &V, &empty);
    let mut law = Gradient::diagonal(&[0.1, 0.2, 0.3]).unwrap();
    let mut x = [0.0; 3];
    law.initial_state(&[1.0, 2.0, 3.0], &mut x);
    assert_eq!(x, [1.0, 2.0, 3.0]);
    let mut dx = [0.0; 3];
    law.state_derivative(&x, &inp, &mut dx);
    // theta^' = -Gamma Phi^T v = -(0.05, 0.4, -0.9)
    assert!(close(&dx, &[-0.05, -0.4, 0.9], 1e-15), "{dx:?}");
    let mut th = [0.0; 3];
    law.theta_hat(&x, &inp, &mut th);
    assert_eq!(th, x);
    assert_eq!((law.name(), law.num_parameters(), law.state_dim(), law.needs_filter_inputs()), ("gradient", 3, 3, false));

    let gamma = DMatrix::from_row_slice(3, 3, &[2.0, 0.5, 0.1, 0.5, 1.0, -0.2, 0.1, -0.2, 0.7]);
    let mut full = Gradient::matrix(gamma.clone()).unwrap();
    full.state_derivative(&x, &inp, &mut dx);
    let want: Vec<f64> = mat_vec(&gamma, &G).iter().map(|x| -x).collect();
    assert!(close(&dx, &want, 1e-14), "{dx:?} vs {want:?}");
}

#[test]
fn proportional_integral_output_and_integral() {
    let (phi, empty) = (phi_23(), DMatrix::zeros(0, 0));
    let inp = inputs(&phi, &V, &empty);
    let mut law = ProportionalIntegral::diagonal(&[1.0, 2.0, 3.0], &[0.5, 0.5, 1.0]).unwrap();
    let theta0 = [0.1, -0.2, 0.3];
    let mut x = [0.0; 3];
    law.initial_state(&theta0, &mut x);
    assert_eq!(x, theta0);
    // theta^ = theta_i - K Phi^T v, depends on Phi^T v at this instant
    let mut th = [0.0; 3];
    law.theta_hat(&x, &inp, &mut th);
    assert!(close(&th, &[0.1 - 0.25, -0.2 - 1.0, 0.3 + 3.0], 1e-15), "{th:?}");
    let mut dx = [0.0; 3];
    law.state_derivative(&x, &inp, &mut dx);
    assert!(close(&dx, &[-0.5, -4.0, 9.0], 1e-15), "{dx:?}");
    // constant Phi^T v for T = 2 s: theta^(T) = theta^(0) - K_I g T - K g   (eq. 4.5)
    run(&mut law, &mut x, &inp, 0.01, 200);
    law.theta_hat(&x, &inp, &mut th);
    let want = [0.1 - 1.0 * 0.5 * 2.0 - 0.25, -0.2 - 2.0 * 2.0 * 2.0 - 1.0, 0.3 + 3.0 * 3.0 * 2.0 + 3.0];
    assert!(close(&th, &want, 1e-12), "{th:?} vs {want:?}");
    assert_eq!((law.name(), law.state_dim(), law.needs_filter_inputs()), ("proportional_integral", 3, false));

    // a full K through its Cholesky factor
    let k = DMatrix::from_row_slice(3, 3, &[1.0, 0.3, 0.0, 0.3, 2.0, 0.4, 0.0, 0.4, 1.5]);
    let full = ProportionalIntegral::new(GainMatrix::diagonal("k_i", &[1.0; 3]).unwrap(), GainMatrix::full("k", k.clone()).unwrap()).unwrap();
    full.theta_hat(&theta0, &inp, &mut th);
    let kg = mat_vec(&k, &G);
    assert!(close(&th, &[theta0[0] - kg[0], theta0[1] - kg[1], theta0[2] - kg[2]], 1e-14));
}

/// Integrates the composite law along a known motion of `arm` (`v = 0`), with `tau` the exact
/// inverse dynamics; returns the largest `|W theta - tau_f|` seen, the torque scale, and the
/// final state.
fn filter_along(arm: &dyn Dynamics, motion: &Motion, omega: f64, p0: f64, initialise: bool, t_end: f64, h: f64) -> (Vec<(f64, f64)>, f64, Vec<f64>) {
    let (n, p) = (arm.dof(), arm.num_parameters());
    let theta = arm.parameters();
    let law = Composite::new(n, GainMatrix::scalar("p0", p0, p).unwrap(), omega).unwrap();
    let mut ws = arm.workspace();
    let zero_v = vec![0.0; n];
    let eval = |ws: &mut adaptarm_dynamics::Workspace, t: f64| {
        let (q, qd, qdd) = motion.at(t);
        let (mut y_p, mut y_g, mut phi) = (DMatrix::zeros(n, p), DMatrix::zeros(n, p), DMatrix::zeros(n, p));
        arm.momentum_regressor(ws, &q, &qd, &mut y_p).unwrap();
        arm.gravity_coriolis_transpose_regressor(ws, &q, &qd, &mut y_g).unwrap();
        arm.regressor(ws, &q, &qd, &qd, &qdd, &mut phi).unwrap();
        let mut tau = vec![0.0; n];
        arm.rnea(ws, &q, &qd, &qdd, &mut tau).unwrap();
        (y_p, y_g, phi, tau)
    };
    let mut x = vec![0.0; law.state_dim()];
    law.initial_state(&vec![0.0; p], &mut x);
    let (y_p, y_g, phi, tau) = eval(&mut ws, 0.0);
    if initialise {
        law.initialise_filters(&AdaptationInputs { t: 0.0, phi: &phi, v: &zero_v, y_p: &y_p, y_g: &y_g, tau: &tau }, &mut x);
    }
    let mut law = law;
    let identity_error = |law: &Composite, ws: &mut adaptarm_dynamics::Workspace, t: f64, x: &[f64]| {
        let (y_p, _, _, _) = eval(ws, t);
        let mut w = DMatrix::zeros(n, p);
        law.filtered_regressor(x, &y_p, &mut w);
        let wt = mat_vec(&w, &theta);
        let tf = law.filtered_torque(x);
        (0..n).map(|i| (wt[i] - tf[i]).abs()).fold(0.0, f64::max)
    };
    let mut errors = vec![(0.0, identity_error(&law, &mut ws, 0.0, &x))];
    let mut scale = 0.0f64;
    let steps = (t_end / h).round() as usize;
    for k in 0..steps {
        let mut f = |t: f64, x: &[f64], dx: &mut [f64]| {
            let (y_p, y_g, phi, tau) = eval(&mut ws, t);
            let inp = AdaptationInputs { t, phi: &phi, v: &zero_v, y_p: &y_p, y_g: &y_g, tau: &tau };
            law.state_derivative(x, &inp, dx);
        };
        rk4_step(&mut f, k as f64 * h, &mut x, h);
        let t = (k + 1) as f64 * h;
        let mut ws2 = arm.workspace();
        errors.push((t, identity_error(&law, &mut ws2, t, &x)));
        scale = scale.max(law.filtered_torque(&x).iter().fold(0.0f64, |a, b| a.max(b.abs())));
    }
    (errors, scale, x)
}

#[test]
fn composite_filters_give_w_theta_equal_to_tau_f_along_a_motion() {
    // the KCO89 arm, and a spatial 3-joint arm with gravity, viscous and Coulomb friction moving with
    // positive joint velocities (so sign(q') is smooth along the motion)
    let kco = Kco89Arm::paper();
    let m2 = Motion { a: vec![0.2, -0.4], b: vec![0.8, 0.5], w: vec![3.0, 5.0], c: vec![0.3, 1.1] };
    let a3 = arm3(true);
    let m3 = Motion { a: vec![1.0, 1.2, 0.5], b: vec![0.2, 0.15, 0.1], w: vec![3.0, 4.0, 2.0], c: vec![0.0, 0.5, 1.0] };
    let cases: [(&dyn Dynamics, &Motion, f64); 2] = [(&kco, &m2, 2.0), (&a3, &m3, 1.0)];
    for (arm, motion, t_end) in cases {
        let omega = 20.0;
        let (errors, scale, _) = filter_along(arm, motion, omega, 1.0, true, t_end, 2e-3);
        let worst = errors.iter().map(|e| e.1).fold(0.0, f64::max);
        assert!(scale > 0.1, "the motion must produce torque ({scale})");
        assert!(worst < 1e-8 * scale, "max |W theta - tau_f| = {worst} (torque scale {scale})");

        // without Z(0) = -omega Y_p(0) the identity error is omega Y_p(0) theta e^(-omega t): the
        // initialisation is what makes it exact
        let (errors, _, _) = filter_along(arm, motion, omega, 1.0, false, 0.3, 2e-3);
        let mut ws = arm.workspace();
        let (q0, qd0, _) = motion.at(0.0);
        let mut y_p0 = DMatrix::zeros(arm.dof(), arm.num_parameters());
        arm.momentum_regressor(&mut ws, &q0, &qd0, &mut y_p0).unwrap();
        let u0 = mat_vec(&y_p0, &arm.parameters()).iter().map(|x| (omega * x).abs()).fold(0.0, f64::max);
        assert!(u0 > 0.1);
        for (t, e) in errors.iter().step_by(25) {
            let predicted = u0 * (-omega * t).exp();
            assert!((e - predicted).abs() < 1e-6 * u0, "t = {t}: error {e}, predicted {predicted}");
        }
    }
}

#[test]
fn composite_prediction_error_alone_identifies_the_kco89_arm() {
    // v = 0: only W^T eps drives theta^, from theta^(0) = 0 along an exciting motion
    let arm = Kco89Arm::paper();
    let motion = Motion { a: vec![0.0, 0.0], b: vec![1.0, 1.5], w: vec![3.0, 7.3], c: vec![0.3, 1.1] };
    let (_, _, x) = filter_along(&arm, &motion, 20.0, 100.0, true, 4.0, 2e-3);
    let theta = arm.parameters();
    for j in 0..4 {
        assert!((x[j] - theta[j]).abs() < 1e-3 * theta[j], "theta^[{j}] = {} vs {}", x[j], theta[j]);
    }
    // P has shrunk from 100 I
    let trace: f64 = (0..4).map(|a| x[4 + a + 4 * a]).sum();
    assert!(trace < 1.0, "trace P = {trace}");
}

/// A composite state and inputs for unit checks: n = 2, p = 3.
struct CompositeCase {
    phi: DMatrix<f64>,
    y_p: DMatrix<f64>,
    y_g: DMatrix<f64>,
    tau: Vec<f64>,
    theta_hat: Vec<f64>,
    pm: DMatrix<f64>,
    z: DMatrix<f64>,
    tau_f: Vec<f64>,
    /// `(theta_hat, P, Z, tau_f)` stacked.
    x: Vec<f64>,
}

fn composite_case() -> CompositeCase {
    let phi = phi_23();
    let y_p = DMatrix::from_row_slice(2, 3, &[0.2, -0.1, 0.4, 0.3, 0.5, -0.2]);
    let y_g = DMatrix::from_row_slice(2, 3, &[1.0, 0.0, -0.5, 0.2, 0.1, 0.3]);
    let tau = vec![0.7, -0.4];
    let theta_hat = vec![0.1, 0.2, -0.3];
    let pm = DMatrix::from_row_slice(3, 3, &[2.0, 0.3, 0.1, 0.3, 1.0, 0.0, 0.1, 0.0, 0.5]);
    let z = DMatrix::from_row_slice(2, 3, &[0.05, 0.1, -0.2, 0.0, 0.3, 0.1]);
    let tau_f = vec![0.2, 0.1];
    let mut x = theta_hat.clone();
    x.extend_from_slice(pm.as_slice());
    x.extend_from_slice(z.as_slice());
    x.extend_from_slice(&tau_f);
    CompositeCase { phi, y_p, y_g, tau, theta_hat, pm, z, tau_f, x }
}

#[test]
fn composite_update_by_dense_formulas() {
    let CompositeCase { phi, y_p, y_g, tau, theta_hat, pm, z, tau_f, x } = composite_case();
    let omega = 4.0;
    let inp = AdaptationInputs { t: 0.0, phi: &phi, v: &V, y_p: &y_p, y_g: &y_g, tau: &tau };
    for lambda_f in [0.0, 0.3] {
        let mut law = Composite::new(2, GainMatrix::scalar("p0", 1.0, 3).unwrap(), omega).unwrap().with_forgetting(lambda_f).unwrap();
        assert_eq!(law.state_dim(), 3 + 9 + 6 + 2);
        let mut dx = vec![0.0; law.state_dim()];
        law.state_derivative(&x, &inp, &mut dx);
        let w = &y_p * omega + &z;
        let eps: Vec<f64> = (0..2).map(|i| mat_vec(&w, &theta_hat)[i] - tau_f[i]).collect();
        let g: Vec<f64> = (0..3).map(|j| G[j] + (0..2).map(|i| w[(i, j)] * eps[i]).sum::<f64>()).collect();
        let want_theta: Vec<f64> = mat_vec(&pm, &g).iter().map(|x| -x).collect();
        assert!(close(&dx[..3], &want_theta, 1e-14), "theta^': {:?} vs {want_theta:?}", &dx[..3]);
        let want_p = &pm * lambda_f - &pm * w.transpose() * &w * &pm;
        assert!(close(&dx[3..12], want_p.as_slice(), 1e-14), "P'");
        let want_z = -&z * omega + (&y_g - &y_p * omega) * omega;
        assert!(close(&dx[12..18], want_z.as_slice(), 1e-14), "Z'");
        assert!(close(&dx[18..], &[omega * (tau[0] - tau_f[0]), omega * (tau[1] - tau_f[1])], 1e-14), "tau_f'");
    }
    // initial state and filter initialisation
    let law = Composite::new(2, GainMatrix::diagonal("p0", &[1.0, 2.0, 3.0]).unwrap(), omega).unwrap();
    let mut x0 = vec![9.0; law.state_dim()];
    law.initial_state(&[0.1, 0.2, 0.3], &mut x0);
    assert_eq!(&x0[..3], &[0.1, 0.2, 0.3]);
    assert_eq!(&x0[3..12], &[1.0, 0.0, 0.0, 0.0, 2.0, 0.0, 0.0, 0.0, 3.0]);
    assert!(x0[12..].iter().all(|v| *v == 0.0));
    law.initialise_filters(&inp, &mut x0);
    let want_z: Vec<f64> = y_p.as_slice().iter().map(|y| -omega * y).collect();
    assert!(close(&x0[12..18], &want_z, 1e-15));
    assert_eq!(&x0[18..], &[0.0, 0.0]);
    assert_eq!((law.name(), law.needs_filter_inputs(), law.omega()), ("composite", true, omega));
}

#[test]
fn composite_p_bounds_stop_each_term() {
    let CompositeCase { phi, y_p, y_g, tau, pm, x, .. } = composite_case();
    let inp = AdaptationInputs { t: 0.0, phi: &phi, v: &V, y_p: &y_p, y_g: &y_g, tau: &tau };
    let trace = pm.trace(); // 3.5
    let base = Composite::new(2, GainMatrix::scalar("p0", 1.0, 3).unwrap(), 4.0).unwrap().with_forgetting(0.5).unwrap();
    let mut dx_free = vec![0.0; base.state_dim()];
    base.clone().state_derivative(&x, &inp, &mut dx_free);
    // above p_max: forgetting off, only -P W^T W P (trace decreasing)
    let mut above = base.clone().with_p_bounds(0.1, trace - 1.0).unwrap();
    let mut dx = vec![0.0; above.state_dim()];
    above.state_derivative(&x, &inp, &mut dx);
    let dtrace = |d: &[f64]| d[3] + d[7] + d[11];
    assert!(dtrace(&dx) < 0.0);
    assert!(close(&dx[3..12], &(0..9).map(|k| dx_free[3 + k] - 0.5 * x[3 + k]).collect::<Vec<_>>(), 1e-14));
    // below p_min: the decrease is off, only forgetting (trace increasing)
    let mut below = base.clone().with_p_bounds(trace + 1.0, 100.0).unwrap();
    below.state_derivative(&x, &inp, &mut dx);
    assert!(close(&dx[3..12], &(0..9).map(|k| 0.5 * x[3 + k]).collect::<Vec<_>>(), 1e-14));
    // with forgetting and no excitation, trace P settles at p_max instead of growing without bound
    let zero = DMatrix::zeros(2, 3);
    let still = AdaptationInputs { t: 0.0, phi: &zero, v: &[0.0, 0.0], y_p: &zero, y_g: &zero, tau: &[0.0, 0.0] };
    let mut bounded = base.with_p_bounds(0.0, 10.0).unwrap();
    let mut xs = x.clone();
    run(&mut bounded, &mut xs, &still, 0.01, 2000);
    let tr = xs[3] + xs[7] + xs[11];
    assert!((10.0..10.1).contains(&tr), "trace P = {tr}");
}

// ---- robust modifications -------------------------------------------------------------------

/// A law's estimate after a long run under the constant driving term `Phi^T v = G`.
fn drive(law: &mut dyn AdaptationLaw, t_end: f64) -> Vec<f64> {
    let (phi, empty) = (phi_23(), DMatrix::zeros(0, 0));
    let zero = DMatrix::zeros(2, 3);
    let inp = if law.needs_filter_inputs() {
        AdaptationInputs { t: 0.0, phi: &phi, v: &V, y_p: &zero, y_g: &zero, tau: &[0.0, 0.0] }
    } else {
        inputs(&phi, &V, &empty)
    };
    let mut x = vec![0.0; law.state_dim()];
    law.initial_state(&[0.0; 3], &mut x);
    law.initialise_filters(&inp, &mut x);
    let h = 0.01;
    run(law, &mut x, &inp, h, (t_end / h) as usize);
    let mut th = vec![0.0; 3];
    law.theta_hat(&x, &inp, &mut th);
    x.truncate(3);
    x
}

fn laws_with(robust: &Robust) -> Vec<Box<dyn AdaptationLaw>> {
    vec![
        Box::new(Gradient::diagonal(&[1.0, 2.0, 0.5]).unwrap().with_robust(robust.clone()).unwrap()),
        Box::new(ProportionalIntegral::diagonal(&[1.0, 2.0, 0.5], &[0.1, 0.1, 0.1]).unwrap().with_robust(robust.clone()).unwrap()),
        Box::new(Composite::new(2, GainMatrix::diagonal("p0", &[1.0, 2.0, 0.5]).unwrap(), 5.0).unwrap().with_robust(robust.clone()).unwrap()),
    ]
}

fn norm(x: &[f64]) -> f64 {
    x.iter().map(|v| v * v).sum::<f64>().sqrt()
}

#[test]
fn without_leakage_a_constant_driving_term_makes_estimates_drift() {
    for mut law in laws_with(&Robust::new()) {
        let a = norm(&drive(law.as_mut(), 50.0));
        let b = norm(&drive(law.as_mut(), 100.0));
        assert!(b > 1.9 * a && a > 50.0, "{}: |theta_i| {a} then {b}", law.name());
    }
}

#[test]
fn fixed_sigma_bounds_the_estimates_at_minus_g_over_sigma() {
    let sigma = 0.5;
    for mut law in laws_with(&Robust::new().with_sigma(sigma).unwrap()) {
        let th = drive(law.as_mut(), 100.0);
        // theta_i' = -Gamma (g + sigma theta_i)  ->  theta_i = -g / sigma
        let want: Vec<f64> = G.iter().map(|g| -g / sigma).collect();
        assert!(close(&th, &want, 1e-6), "{}: {th:?} vs {want:?}", law.name());
    }
    // with a centre: theta_i -> theta_0 - g / sigma
    let r = Robust::new().with_sigma(sigma).unwrap().with_leakage_center(&[1.0, -1.0, 2.0]).unwrap();
    let mut law = Gradient::diagonal(&[1.0; 3]).unwrap().with_robust(r).unwrap();
    let th = drive(&mut law, 100.0);
    assert!(close(&th, &[1.0 - 1.0, -1.0 - 4.0, 2.0 + 6.0], 1e-6), "{th:?}");
}

#[test]
fn switching_sigma_bounds_the_estimates_and_leaves_small_ones_alone() {
    let (sigma0, m0) = (0.5, 2.0);
    for mut law in laws_with(&Robust::new().with_switching_sigma(sigma0, m0).unwrap()) {
        let th = drive(law.as_mut(), 200.0);
        // the equilibrium g + sigma(|theta|) theta = 0 has |theta| = |g| / sigma(|theta|) > M0; bounded by
        // 2 M0 + |g| / sigma0 and settled
        let r = norm(&th);
        assert!(r > m0 && r < 2.0 * m0 + norm(&G) / sigma0, "{}: |theta| = {r}", law.name());
        let sig = if r <= 2.0 * m0 { sigma0 * (r / m0 - 1.0) } else { sigma0 };
        let residual: Vec<f64> = (0..3).map(|j| G[j] + sig * th[j]).collect();
        assert!(norm(&residual) < 1e-6, "{}: not settled, residual {residual:?}", law.name());
    }
    // below M0 the law is the plain gradient law
    let robust = Robust::new().with_switching_sigma(sigma0, m0).unwrap();
    let (phi, empty) = (phi_23(), DMatrix::zeros(0, 0));
    let inp = inputs(&phi, &V, &empty);
    let (mut plain, mut modified) = (Gradient::diagonal(&[1.0; 3]).unwrap(), Gradient::diagonal(&[1.0; 3]).unwrap().with_robust(robust).unwrap());
    let (mut a, mut b) = ([0.0; 3], [0.0; 3]);
    plain.state_derivative(&[0.5, 0.5, 0.5], &inp, &mut a);
    modified.state_derivative(&[0.5, 0.5, 0.5], &inp, &mut b);
    assert_eq!(a, b);
}

#[test]
fn e_modification_bounds_the_estimates_at_minus_g_over_nu_v() {
    let nu = 0.2;
    let v_norm = norm(&V);
    for mut law in laws_with(&Robust::new().with_e_modification(nu).unwrap()) {
        let th = drive(law.as_mut(), 200.0);
        let want: Vec<f64> = G.iter().map(|g| -g / (nu * v_norm)).collect();
        assert!(close(&th, &want, 1e-6), "{}: {th:?} vs {want:?}", law.name());
    }
}

#[test]
fn projection_keeps_the_estimates_in_their_bounds() {
    let (lo, hi) = ([-1.0, -1.0, -1.0], [1.0, 0.5, 2.0]);
    let robust = Robust::new().with_projection(&lo, &hi).unwrap();
    let (phi, empty) = (phi_23(), DMatrix::zeros(0, 0));
    for mut law in laws_with(&robust) {
        let th = drive(law.as_mut(), 50.0);
        // the integral estimate is stopped at the bound the driving term pushes it to
        // (g = (0.5, 2, -3): components 0 and 1 go down, component 2 up)
        for j in 0..3 {
            assert!(th[j] >= lo[j] - 0.05 && th[j] <= hi[j] + 0.05, "{}: theta_i[{j}] = {}", law.name(), th[j]);
        }
        assert!((th[0] + 1.0).abs() < 0.05 && (th[1] + 1.0).abs() < 0.05 && (th[2] - 2.0).abs() < 0.05, "{}: {th:?}", law.name());
    }
    // the estimate a law outputs is inside the box even when the state has stepped past it
    let law = Gradient::diagonal(&[1.0; 3]).unwrap().with_robust(robust.clone()).unwrap();
    let mut th = [0.0; 3];
    law.theta_hat(&[-1.2, 3.0, 0.0], &inputs(&phi, &V, &empty), &mut th);
    assert_eq!(th, [-1.0, 0.5, 0.0]);
    // the PI law clamps its integral state; the proportional term then acts on top
    let pi = ProportionalIntegral::diagonal(&[1.0; 3], &[0.1; 3]).unwrap().with_robust(robust).unwrap();
    pi.theta_hat(&[-1.2, 3.0, 0.0], &inputs(&phi, &V, &empty), &mut th);
    assert!(close(&th, &[-1.0 - 0.05, 0.5 - 0.2, 0.3], 1e-15), "{th:?}");
}

#[test]
fn dead_zone_stops_adaptation_while_v_is_small() {
    let robust = Robust::new().with_dead_zone(0.5).unwrap();
    let phi = phi_23();
    let zero = DMatrix::zeros(2, 3);
    let y_p = DMatrix::from_row_slice(2, 3, &[0.2, -0.1, 0.4, 0.3, 0.5, -0.2]);
    for mut law in laws_with(&robust) {
        let mut x = vec![0.0; law.state_dim()];
        law.initial_state(&[0.1, 0.2, 0.3], &mut x);
        for (v, adapting) in [([0.3, 0.3], false), ([0.4, 0.4], true)] {
            let inp = AdaptationInputs { t: 0.0, phi: &phi, v: &v, y_p: &y_p, y_g: &zero, tau: &[1.0, 1.0] };
            let mut dx = vec![0.0; law.state_dim()];
            law.state_derivative(&x, &inp, &mut dx);
            let p = law.num_parameters();
            // the estimate (and the composite law's P) freeze; the composite filters keep running
            let frozen_len = if law.needs_filter_inputs() { p + p * p } else { p };
            let moving = dx[..frozen_len].iter().any(|d| *d != 0.0);
            assert_eq!(moving, adapting, "{} at |v| = {}", law.name(), norm(&v));
            if law.needs_filter_inputs() {
                assert!(dx[frozen_len..].iter().any(|d| *d != 0.0), "composite filters must run in the dead zone");
            }
        }
    }
}

// ---- documented errors -----------------------------------------------------------------------

#[test]
fn check_inputs_names_the_argument_that_does_not_fit() {
    let phi = phi_23();
    let empty = DMatrix::zeros(0, 0);
    let law = Gradient::diagonal(&[1.0; 4]).unwrap();
    let e = law.check_inputs(&inputs(&phi, &V, &empty)).unwrap_err();
    assert_eq!(e, ControlError::Shape { argument: "phi".into(), expected: "(2, 4)".into(), actual: "(2, 3)".into() });
    let law = Gradient::diagonal(&[1.0; 3]).unwrap();
    assert!(law.check_inputs(&inputs(&phi, &V, &empty)).is_ok());
    let e = law.check_inputs(&inputs(&phi, &[1.0], &empty)).unwrap_err();
    assert!(matches!(e, ControlError::Shape { ref argument, .. } if argument == "v"));

    let c = Composite::new(2, GainMatrix::scalar("p0", 1.0, 3).unwrap(), 1.0).unwrap();
    let y = DMatrix::zeros(2, 3);
    let ok = AdaptationInputs { t: 0.0, phi: &phi, v: &V, y_p: &y, y_g: &y, tau: &[0.0, 0.0] };
    assert!(c.check_inputs(&ok).is_ok());
    let e = c.check_inputs(&AdaptationInputs { y_p: &empty, ..ok }).unwrap_err();
    assert!(matches!(e, ControlError::Shape { ref argument, .. } if argument == "y_p"));
    let e = c.check_inputs(&AdaptationInputs { y_g: &empty, ..ok }).unwrap_err();
    assert!(matches!(e, ControlError::Shape { ref argument, .. } if argument == "y_g"));
    let e = c.check_inputs(&AdaptationInputs { tau: &[0.0], ..ok }).unwrap_err();
    assert!(matches!(e, ControlError::Shape { ref argument, .. } if argument == "tau"));
    let c3 = Composite::new(3, GainMatrix::scalar("p0", 1.0, 3).unwrap(), 1.0).unwrap();
    let e = c3.check_inputs(&ok).unwrap_err();
    assert!(matches!(e, ControlError::Shape { ref argument, .. } if argument == "phi"));
}

#[test]
#[should_panic(expected = "Phi has 3 columns")]
fn a_law_asserts_the_phi_width_per_call() {
    let phi = phi_23();
    let empty = DMatrix::zeros(0, 0);
    let mut law = Gradient::diagonal(&[1.0; 4]).unwrap();
    let mut dx = [0.0; 4];
    law.state_derivative(&[0.0; 4], &inputs(&phi, &V, &empty), &mut dx);
}

#[test]
fn every_documented_law_error() {
    let bad = |e: ControlError, name: &str| assert!(matches!(e, ControlError::BadOption { name: ref got, .. } if got == name), "{e:?} should name {name}");
    bad(Gradient::diagonal(&[1.0, 0.0]).unwrap_err(), "gamma[1]");
    bad(Gradient::matrix(DMatrix::from_row_slice(2, 2, &[1.0, 0.0, 0.0, -1.0])).unwrap_err(), "gamma");
    bad(ProportionalIntegral::diagonal(&[1.0], &[-1.0]).unwrap_err(), "k[0]");
    bad(ProportionalIntegral::diagonal(&[0.0], &[1.0]).unwrap_err(), "k_i[0]");
    let e = ProportionalIntegral::diagonal(&[1.0, 1.0], &[1.0]).unwrap_err();
    assert!(matches!(e, ControlError::Shape { ref argument, .. } if argument == "k"));
    let p0 = || GainMatrix::scalar("p0", 1.0, 3).unwrap();
    bad(Composite::new(2, p0(), 0.0).unwrap_err(), "omega");
    bad(Composite::new(0, p0(), 1.0).unwrap_err(), "n");
    bad(Composite::new(2, p0(), 1.0).unwrap().with_forgetting(-0.1).unwrap_err(), "lambda_f");
    bad(Composite::new(2, p0(), 1.0).unwrap().with_p_bounds(-1.0, 1.0).unwrap_err(), "p_min");
    bad(Composite::new(2, p0(), 1.0).unwrap().with_p_bounds(2.0, 1.0).unwrap_err(), "p_max");
    bad(Composite::new(2, p0(), 1.0).unwrap().with_p_bounds(0.0, f64::NAN).unwrap_err(), "p_max");
    assert!(Composite::new(2, p0(), 1.0).unwrap().with_p_bounds(0.0, f64::INFINITY).is_ok());
    // robust options sized for another p
    let r = Robust::new().with_projection(&[0.0; 2], &[1.0; 2]).unwrap();
    for e in [
        Gradient::diagonal(&[1.0; 3]).unwrap().with_robust(r.clone()).unwrap_err(),
        ProportionalIntegral::diagonal(&[1.0; 3], &[1.0; 3]).unwrap().with_robust(r.clone()).unwrap_err(),
        Composite::new(2, p0(), 1.0).unwrap().with_robust(r.clone()).unwrap_err(),
    ] {
        assert!(matches!(e, ControlError::Shape { ref argument, .. } if argument == "lo"));
    }
}
