//! Each controller's signals against hand-computed values, its documented errors, the KCO89
//! filter against its defining transfer function, the KCO89 closed loop (4.8), and a user's own
//! controller through the same structure.

mod common;

use adaptarm_control::{
    kco89_torque, ComputedTorque, ControlError, Controller, FilterStart, Kco89Controller, Measurement, PassivityBased, PdGravity, Reference,
    SadeghHorowitz, Signals, SlotineLi,
};
use adaptarm_dynamics::{Dynamics, Kco89Arm};
use common::{arm3, coriolis, mass_matrix, mat_vec, rk4_step, Motion};
use nalgebra::DMatrix;

// The state of the hand computations: e = (0.2, -0.3), e' = (0.3, 1.4).
const Q: [f64; 2] = [0.3, -0.2];
const QD: [f64; 2] = [0.5, 1.0];
const Q_D: [f64; 2] = [0.1, 0.1];
const QD_D: [f64; 2] = [0.2, -0.4];
const QDD_D: [f64; 2] = [1.0, 2.0];

fn at_state() -> (Measurement<'static>, Reference<'static>) {
    (Measurement { t: 0.7, q: &Q, qd: &QD }, Reference { q_d: &Q_D, qd_d: &QD_D, qdd_d: &QDD_D })
}

fn assert_close(got: &[f64], want: &[f64], tol: f64, what: &str) {
    assert_eq!(got.len(), want.len(), "{what}: lengths");
    for (i, (g, w)) in got.iter().zip(want).enumerate() {
        assert!((g - w).abs() <= tol, "{what}[{i}] = {g}, expected {w}");
    }
}

fn signals_of(c: &dyn Controller, x: &[f64]) -> Signals {
    let (m, r) = at_state();
    let mut s = Signals::new(2);
    c.signals(&m, &r, x, &mut s);
    s
}

#[test]
fn slotine_li_signals_by_hand() {
    let c = SlotineLi::new(&[2.0, 3.0], &[5.0, 7.0]).unwrap();
    let s = signals_of(&c, &[]);
    // f1 = q''_d - Lambda e' = (1 - 0.6, 2 - 4.2); f2 = q'_d - Lambda e = (0.2 - 0.4, -0.4 + 0.9)
    assert_close(&s.f1, &[0.4, -2.2], 1e-14, "f1");
    assert_close(&s.f2, &[-0.2, 0.5], 1e-14, "f2");
    // s = q' - f2 = e' + Lambda e = (0.7, 0.5)
    assert_close(&s.f3, &[0.7, 0.5], 1e-14, "f3");
    assert_close(&s.v, &[0.7, 0.5], 1e-14, "v");
    assert_eq!(c.k_d(), &[5.0, 7.0]);
    assert_eq!((c.name(), c.dof(), c.state_dim(), c.is_adaptive()), ("slotine_li", 2, 0, true));
}

#[test]
fn passivity_based_shares_slotine_li_signals_and_is_not_adaptive() {
    let sl = SlotineLi::new(&[2.0, 3.0], &[5.0, 7.0]).unwrap();
    let pb = PassivityBased::new(&[2.0, 3.0], &[5.0, 7.0]).unwrap();
    assert_eq!(signals_of(&pb, &[]), signals_of(&sl, &[]));
    assert_eq!((pb.name(), pb.is_adaptive(), pb.k_d()), ("passivity_based", false, &[5.0, 7.0][..]));
    // with the exact parameters: tau = H q''_r + C q'_r - K_D s
    let arm = Kco89Arm::paper();
    let s = signals_of(&pb, &[]);
    let (m, r) = at_state();
    let mut ws = arm.workspace();
    let mut phi = DMatrix::zeros(2, 4);
    let mut tau = [0.0; 2];
    kco89_torque(&arm, &mut ws, &pb, &m, &r, &s, &arm.parameters(), &mut phi, &mut tau).unwrap();
    let h = mass_matrix(&arm, &Q);
    let c = coriolis(&arm, &Q, &QD);
    let hq = mat_vec(&h, &s.f1);
    let cq = mat_vec(&c, &s.f2);
    let want: Vec<f64> = (0..2).map(|i| hq[i] + cq[i] - pb.k_d()[i] * s.f3[i]).collect();
    assert_close(&tau, &want, 1e-13, "tau");
}

#[test]
fn sadegh_horowitz_signals_by_hand() {
    let c = SadeghHorowitz::new(&[2.0, 3.0], &[4.0, 5.0], &[1.0, 2.0], &[10.0, 10.0]).unwrap();
    let x = [0.1, -0.2, 0.05, 0.3]; // z1, z2
    let s = signals_of(&c, &x);
    // f1 = q''_d - K_v e' - K_p e - K_i z1
    assert_close(&s.f1, &[1.0 - 0.6 - 0.8 - 0.1, 2.0 - 4.2 + 1.5 + 0.4], 1e-14, "f1");
    // f2 = q'_d - K_v e - K_p z1 - K_i z2
    assert_close(&s.f2, &[0.2 - 0.4 - 0.4 - 0.05, -0.4 + 0.9 + 1.0 - 0.6], 1e-14, "f2");
    assert_close(&s.v, &[0.5 + 0.65, 1.0 - 0.9], 1e-14, "v");
    assert_close(&s.f3, &s.v.clone(), 0.0, "f3");
    let (m, r) = at_state();
    let mut dx = [9.0; 4];
    c.state_derivative(&m, &r, &x, &mut dx);
    assert_close(&dx, &[0.2, -0.3, 0.1, -0.2], 1e-14, "z'");
    let mut x0 = [9.0; 4];
    c.initial_state(&m, &r, &mut x0);
    assert_eq!(x0, [0.0; 4]);
    assert_eq!((c.name(), c.state_dim(), c.is_adaptive(), c.k_d()), ("sadegh_horowitz", 4, true, &[10.0, 10.0][..]));
}

#[test]
fn sadegh_horowitz_f2_is_the_integral_of_f1() {
    // along an analytic motion, integrate the controller state and int f1 together
    let c = SadeghHorowitz::new(&[3.0, 2.0], &[4.0, 6.0], &[2.0, 1.0], &[1.0, 1.0]).unwrap();
    let q = Motion { a: vec![0.2, -0.1], b: vec![0.5, 0.8], w: vec![3.0, 5.0], c: vec![0.1, 0.7] };
    let qd = Motion { a: vec![0.0, 0.3], b: vec![0.4, -0.2], w: vec![2.0, 7.0], c: vec![-0.3, 0.2] };
    let sig = |t: f64, z: &[f64]| {
        let (qq, qqd, _) = q.at(t);
        let (d, dd, ddd) = qd.at(t);
        let mut s = Signals::new(2);
        c.signals(&Measurement { t, q: &qq, qd: &qqd }, &Reference { q_d: &d, qd_d: &dd, qdd_d: &ddd }, z, &mut s);
        s
    };
    // x = (z1, z2, int f1)
    let mut x = vec![0.0; 6];
    let f2_0 = sig(0.0, &x[..4]).f2;
    let h = 1e-3;
    let mut f = |t: f64, x: &[f64], dx: &mut [f64]| {
        let (qq, qqd, _) = q.at(t);
        let (d, dd, ddd) = qd.at(t);
        let (m, r) = (Measurement { t, q: &qq, qd: &qqd }, Reference { q_d: &d, qd_d: &dd, qdd_d: &ddd });
        c.state_derivative(&m, &r, &x[..4], &mut dx[..4]);
        let s = sig(t, &x[..4]);
        dx[4] = s.f1[0];
        dx[5] = s.f1[1];
    };
    for k in 0..2000 {
        rk4_step(&mut f, k as f64 * h, &mut x, h);
    }
    let s = sig(2.0, &x[..4]);
    assert_close(&s.f2, &[f2_0[0] + x[4], f2_0[1] + x[5]], 1e-9, "f2(T) - f2(0) vs int f1");
}

#[test]
fn kco89_signals_by_hand() {
    let c = Kco89Controller::new(&[2.0, 3.0], &[4.0, 5.0], 6.0).unwrap();
    let w = [0.1, -0.5];
    let s = signals_of(&c, &w);
    // v = w + e'; f1 = q''_d - K_v e' - K_p e; f2 = q' - v; f3 = 0
    assert_close(&s.v, &[0.4, 0.9], 1e-14, "v");
    assert_close(&s.f1, &[-0.4, -0.7], 1e-14, "f1");
    assert_close(&s.f2, &[0.1, 0.1], 1e-14, "f2");
    assert_eq!(s.f3, vec![0.0, 0.0]);
    assert_eq!(c.k_d(), &[0.0, 0.0]);
    let (m, r) = at_state();
    let mut dw = [0.0; 2];
    c.state_derivative(&m, &r, &w, &mut dw);
    // w' = -lambda w - (lambda - K_v) e' + K_p e
    assert_close(&dw, &[-0.6 - 4.0 * 0.3 + 0.8, 3.0 - 3.0 * 1.4 - 1.5], 1e-14, "w'");
    let mut w0 = [9.0; 2];
    c.initial_state(&m, &r, &mut w0);
    assert_close(&w0, &[-0.3, -1.4], 0.0, "w(0) = -e'(0)");
    assert_close(&signals_of(&c, &w0).v, &[0.0, 0.0], 1e-15, "v(0)");
    let z = c.clone().with_filter_start(FilterStart::ZeroState);
    z.initial_state(&m, &r, &mut w0);
    assert_eq!(w0, [0.0, 0.0]);
    assert_close(&signals_of(&z, &w0).v, &[0.3, 1.4], 1e-15, "v(0) = e'(0)");
    assert_eq!((c.name(), c.state_dim(), c.is_adaptive()), ("kco89", 2, true));
    let p = Kco89Controller::paper();
    assert_eq!(p.lambda(), 30.0);
}

#[test]
fn kco89_filter_solves_its_transfer_function() {
    // (p + lambda) v = e'' + K_v e' + K_p e, integrated directly with the analytic e'',
    // against v = w + e' from the acceleration-free realisation
    let (k_v, k_p, lambda) = ([40.0, 60.0], [400.0, 900.0], 30.0);
    let q = Motion { a: vec![0.3, -0.2], b: vec![0.6, 0.4], w: vec![4.0, 9.0], c: vec![0.2, -1.0] };
    let qd = Motion { a: vec![0.1, 0.0], b: vec![0.5, 0.7], w: vec![3.0, 6.0], c: vec![0.0, 0.5] };
    let err = |t: f64| {
        let (a, b, c) = q.at(t);
        let (d, e, f) = qd.at(t);
        ((0..2).map(|i| a[i] - d[i]).collect::<Vec<_>>(), (0..2).map(|i| b[i] - e[i]).collect::<Vec<_>>(), (0..2).map(|i| c[i] - f[i]).collect::<Vec<_>>())
    };
    for start in [FilterStart::ZeroOutput, FilterStart::ZeroState] {
        let c = Kco89Controller::new(&k_v, &k_p, lambda).unwrap().with_filter_start(start);
        let refs = |t: f64| (q.at(t), qd.at(t));
        let ((q0, qd0, _), (d0, dd0, ddd0)) = refs(0.0);
        // x = (w, v_reference)
        let mut x = vec![0.0; 4];
        c.initial_state(&Measurement { t: 0.0, q: &q0, qd: &qd0 }, &Reference { q_d: &d0, qd_d: &dd0, qdd_d: &ddd0 }, &mut x[..2]);
        let (_, ed0, _) = err(0.0);
        for i in 0..2 {
            x[2 + i] = x[i] + ed0[i];
        }
        if start == FilterStart::ZeroOutput {
            assert!(x[2].abs() < 1e-15 && x[3].abs() < 1e-15);
        }
        let mut f = |t: f64, x: &[f64], dx: &mut [f64]| {
            let ((qq, qqd, _), (d, dd, ddd)) = refs(t);
            c.state_derivative(&Measurement { t, q: &qq, qd: &qqd }, &Reference { q_d: &d, qd_d: &dd, qdd_d: &ddd }, &x[..2], &mut dx[..2]);
            let (e, ed, edd) = err(t);
            for i in 0..2 {
                dx[2 + i] = -lambda * x[2 + i] + edd[i] + k_v[i] * ed[i] + k_p[i] * e[i];
            }
        };
        let h = 1e-4;
        let mut worst = 0.0f64;
        let mut scale = 0.0f64;
        for k in 0..10_000 {
            rk4_step(&mut f, k as f64 * h, &mut x, h);
            let t = (k + 1) as f64 * h;
            let (_, ed, _) = err(t);
            for i in 0..2 {
                worst = worst.max((x[i] + ed[i] - x[2 + i]).abs());
                scale = scale.max(x[2 + i].abs());
            }
        }
        assert!(scale > 1.0, "the test motion must excite the filter ({scale})");
        assert!(worst < 1e-9 * scale, "{start:?}: |v - v_ref| = {worst} (scale {scale})");
    }
}

#[test]
fn kco89_closed_loop_is_the_error_model_4_8() {
    // H (v' + lambda v) + C v = Phi theta~ at random states of the Kco89 arm and a 3-joint arm
    use adaptarm_dynamics::base_parameters::SplitMix64;
    let arms: Vec<Box<dyn Dynamics>> = vec![Box::new(Kco89Arm::paper()), Box::new(arm3(false))];
    let mut rng = SplitMix64::new(7);
    for arm in &arms {
        let n = arm.dof();
        let p = arm.num_parameters();
        let c = Kco89Controller::new(&vec![15.0; n], &vec![50.0; n], 8.0).unwrap();
        let mut ws = arm.workspace();
        for _ in 0..20 {
            let r = |rng: &mut SplitMix64| common::random_vec(rng, n, 1.0);
            let (q, qd, q_d, qd_d, qdd_d, w) = (r(&mut rng), r(&mut rng), r(&mut rng), r(&mut rng), r(&mut rng), r(&mut rng));
            let theta = arm.parameters();
            let theta_hat: Vec<f64> = theta.iter().map(|t| t + rng.uniform(-0.5, 0.5)).collect();
            let (m, rf) = (Measurement { t: 0.0, q: &q, qd: &qd }, Reference { q_d: &q_d, qd_d: &qd_d, qdd_d: &qdd_d });
            let mut s = Signals::new(n);
            c.signals(&m, &rf, &w, &mut s);
            let mut phi = DMatrix::zeros(n, p);
            let mut tau = vec![0.0; n];
            kco89_torque(arm.as_ref(), &mut ws, &c, &m, &rf, &s, &theta_hat, &mut phi, &mut tau).unwrap();
            let mut qdd = vec![0.0; n];
            arm.forward_dynamics(&mut ws, &q, &qd, &tau, &mut qdd).unwrap();
            let mut dw = vec![0.0; n];
            c.state_derivative(&m, &rf, &w, &mut dw);
            // v' = w' + e''
            let vd: Vec<f64> = (0..n).map(|i| dw[i] + qdd[i] - qdd_d[i]).collect();
            let h = mass_matrix(arm.as_ref(), &q);
            let cm = coriolis(arm.as_ref(), &q, &qd);
            let lhs_in: Vec<f64> = (0..n).map(|i| vd[i] + c.lambda() * s.v[i]).collect();
            let hv = mat_vec(&h, &lhs_in);
            let cv = mat_vec(&cm, &s.v);
            let err: Vec<f64> = (0..p).map(|j| theta_hat[j] - theta[j]).collect();
            let rhs = mat_vec(&phi, &err);
            for i in 0..n {
                assert!((hv[i] + cv[i] - rhs[i]).abs() < 1e-9 * (1.0 + rhs[i].abs()), "row {i}: {} vs {}", hv[i] + cv[i], rhs[i]);
            }
        }
    }
}

#[test]
fn computed_torque_and_pd_gravity_signals_by_hand() {
    let ct = ComputedTorque::new(&[2.0, 3.0], &[4.0, 5.0]).unwrap();
    let s = signals_of(&ct, &[]);
    assert_close(&s.f1, &[-0.4, -0.7], 1e-14, "f1");
    assert_close(&s.f2, &QD, 0.0, "f2 = q'");
    assert_eq!((s.f3.clone(), s.v.clone()), (vec![0.0; 2], vec![0.0; 2]));
    assert_eq!((ct.name(), ct.is_adaptive(), ct.k_d()), ("computed_torque", false, &[0.0, 0.0][..]));

    let pd = PdGravity::new(&[4.0, 5.0], &[2.0, 10.0]).unwrap();
    let s = signals_of(&pd, &[]);
    assert_eq!((s.f1.clone(), s.f2.clone(), s.v.clone()), (vec![0.0; 2], vec![0.0; 2], vec![0.0; 2]));
    // f3 = e' + K_d^-1 K_p e = (0.3 + 2 * 0.2, 1.4 + 0.5 * (-0.3))
    assert_close(&s.f3, &[0.7, 1.25], 1e-14, "f3");
    assert_eq!((pd.name(), pd.is_adaptive(), pd.k_d()), ("pd_gravity", false, &[2.0, 10.0][..]));
}

#[test]
fn pd_gravity_torque_is_gravity_minus_pd_on_an_arm_with_gravity() {
    let arm = arm3(false);
    let pd = PdGravity::new(&[40.0, 30.0, 20.0], &[4.0, 3.0, 5.0]).unwrap();
    let (q, qd) = ([0.3, -0.5, 0.1], [0.4, 0.2, -0.3]);
    let (q_d, qd_d, qdd_d) = ([0.1, 0.0, 0.2], [0.0, 0.1, 0.0], [9.0, 9.0, 9.0]);
    let m = Measurement { t: 0.0, q: &q, qd: &qd };
    let mut s = Signals::new(3);
    let r = Reference { q_d: &q_d, qd_d: &qd_d, qdd_d: &qdd_d };
    pd.signals(&m, &r, &[], &mut s);
    let mut ws = arm.workspace();
    let mut phi = DMatrix::zeros(3, arm.num_parameters());
    let mut tau = [0.0; 3];
    kco89_torque(&arm, &mut ws, &pd, &m, &r, &s, &arm.parameters(), &mut phi, &mut tau).unwrap();
    let mut g = [0.0; 3];
    arm.gravity(&mut ws, &q, &mut g).unwrap();
    let want: Vec<f64> = (0..3).map(|i| g[i] - pd.k_p()[i] * (q[i] - q_d[i]) - pd.k_d()[i] * (qd[i] - qd_d[i])).collect();
    assert!(g.iter().any(|x| x.abs() > 1.0), "gravity must matter in this test");
    assert_close(&tau, &want, 1e-12, "tau");
}

#[test]
fn computed_torque_with_exact_parameters_gives_the_linear_error_dynamics() {
    // e'' + K_v e' + K_p e = 0 when the model is exact
    let arm = arm3(true);
    let ct = ComputedTorque::new(&[10.0, 12.0, 14.0], &[25.0, 36.0, 49.0]).unwrap();
    let (q, qd) = ([0.3, -0.5, 0.1], [0.4, 0.2, -0.3]);
    let (q_d, qd_d, qdd_d) = ([0.1, 0.0, 0.2], [0.0, 0.1, 0.0], [1.0, -2.0, 0.5]);
    let m = Measurement { t: 0.0, q: &q, qd: &qd };
    let mut s = Signals::new(3);
    let r = Reference { q_d: &q_d, qd_d: &qd_d, qdd_d: &qdd_d };
    ct.signals(&m, &r, &[], &mut s);
    let mut ws = arm.workspace();
    let mut phi = DMatrix::zeros(3, arm.num_parameters());
    let mut tau = [0.0; 3];
    kco89_torque(&arm, &mut ws, &ct, &m, &r, &s, &arm.parameters(), &mut phi, &mut tau).unwrap();
    let mut qdd = [0.0; 3];
    arm.forward_dynamics(&mut ws, &q, &qd, &tau, &mut qdd).unwrap();
    for i in 0..3 {
        let (e, ed, edd) = (q[i] - q_d[i], qd[i] - qd_d[i], qdd[i] - qdd_d[i]);
        let k_v = [10.0, 12.0, 14.0][i];
        let k_p = [25.0, 36.0, 49.0][i];
        assert!((edd + k_v * ed + k_p * e).abs() < 1e-9, "joint {i}");
    }
}

/// A user's own controller: PD about a feedforward of the desired motion,
/// `f1 = q''_d`, `f2 = q'_d`, `f3 = e' + e`, `K_D = k`.
#[derive(Debug)]
struct FeedforwardPd {
    k: Vec<f64>,
}

impl Controller for FeedforwardPd {
    fn name(&self) -> &str {
        "feedforward_pd"
    }
    fn dof(&self) -> usize {
        self.k.len()
    }
    fn state_dim(&self) -> usize {
        0
    }
    fn initial_state(&self, _m: &Measurement, _r: &Reference, _x0: &mut [f64]) {}
    fn signals(&self, m: &Measurement, r: &Reference, _x: &[f64], out: &mut Signals) {
        for i in 0..self.k.len() {
            out.f1[i] = r.qdd_d[i];
            out.f2[i] = r.qd_d[i];
            out.f3[i] = (m.qd[i] - r.qd_d[i]) + (m.q[i] - r.q_d[i]);
            out.v[i] = 0.0;
        }
    }
    fn state_derivative(&self, _m: &Measurement, _r: &Reference, _x: &[f64], _dx: &mut [f64]) {}
    fn k_d(&self) -> &[f64] {
        &self.k
    }
    fn is_adaptive(&self) -> bool {
        false
    }
}

#[test]
fn a_user_controller_runs_through_the_same_structure() {
    let arm = Kco89Arm::paper();
    let user: Box<dyn Controller> = Box::new(FeedforwardPd { k: vec![3.0, 4.0] });
    let s = signals_of(user.as_ref(), &[]);
    let (m, r) = at_state();
    let mut ws = arm.workspace();
    let mut phi = DMatrix::zeros(2, 4);
    let mut tau = [0.0; 2];
    kco89_torque(&arm, &mut ws, user.as_ref(), &m, &r, &s, &arm.parameters(), &mut phi, &mut tau).unwrap();
    // tau = H(q) q''_d + C(q, q') q'_d - K (e' + e)
    let hq = mat_vec(&mass_matrix(&arm, &Q), &QDD_D);
    let cq = mat_vec(&coriolis(&arm, &Q, &QD), &QD_D);
    let want = [hq[0] + cq[0] - 3.0 * (0.3 + 0.2), hq[1] + cq[1] - 4.0 * (1.4 - 0.3)];
    assert_close(&tau, &want, 1e-13, "tau");
    assert_eq!(user.name(), "feedforward_pd");
}

fn bad(e: Result<impl std::fmt::Debug, ControlError>, name: &str) {
    match e {
        Err(ControlError::BadOption { name: got, value, allowed }) => {
            assert_eq!(got, name);
            assert!(!value.is_empty() && !allowed.is_empty());
        }
        other => panic!("expected BadOption naming {name}, got {other:?}"),
    }
}

fn shape(e: Result<impl std::fmt::Debug, ControlError>, argument: &str) {
    match e {
        Err(ControlError::Shape { argument: got, .. }) => assert_eq!(got, argument),
        other => panic!("expected Shape naming {argument}, got {other:?}"),
    }
}

#[test]
fn every_documented_controller_error() {
    bad(SlotineLi::new(&[1.0, 0.0], &[1.0, 1.0]), "lambda[1]");
    bad(SlotineLi::new(&[1.0, f64::NAN], &[1.0, 1.0]), "lambda[1]");
    bad(SlotineLi::new(&[1.0, 1.0], &[-1.0, 1.0]), "k_d[0]");
    shape(SlotineLi::new(&[1.0, 1.0], &[1.0]), "k_d");
    shape(SlotineLi::new(&[], &[]), "lambda");
    bad(PassivityBased::new(&[1.0], &[0.0]), "k_d[0]");
    bad(SadeghHorowitz::new(&[0.0], &[1.0], &[0.0], &[1.0]), "k_v[0]");
    bad(SadeghHorowitz::new(&[1.0], &[-1.0], &[0.0], &[1.0]), "k_p[0]");
    bad(SadeghHorowitz::new(&[1.0], &[1.0], &[-1.0], &[1.0]), "k_i[0]");
    bad(SadeghHorowitz::new(&[1.0], &[1.0], &[0.0], &[0.0]), "k_d[0]");
    // Routh-Hurwitz: k_i < k_v k_p
    bad(SadeghHorowitz::new(&[1.0, 2.0], &[1.0, 3.0], &[0.5, 6.0], &[1.0, 1.0]), "k_i[1]");
    bad(SadeghHorowitz::new(&[1.0], &[0.0], &[0.5], &[1.0]), "k_i[0]");
    assert!(SadeghHorowitz::new(&[1.0], &[0.0], &[0.0], &[1.0]).is_ok());
    shape(SadeghHorowitz::new(&[1.0, 1.0], &[1.0, 1.0], &[0.0], &[1.0, 1.0]), "k_i");
    bad(Kco89Controller::new(&[1.0], &[1.0], 0.0), "lambda");
    bad(Kco89Controller::new(&[0.0], &[1.0], 1.0), "k_v[0]");
    bad(Kco89Controller::new(&[1.0], &[f64::INFINITY], 1.0), "k_p[0]");
    shape(Kco89Controller::new(&[1.0], &[1.0, 2.0], 1.0), "k_p");
    bad(ComputedTorque::new(&[1.0], &[0.0]), "k_p[0]");
    bad(ComputedTorque::new(&[-1.0], &[1.0]), "k_v[0]");
    shape(ComputedTorque::new(&[1.0], &[1.0, 1.0]), "k_p");
    bad(PdGravity::new(&[0.0], &[1.0]), "k_p[0]");
    bad(PdGravity::new(&[1.0], &[0.0]), "k_d[0]");
    shape(PdGravity::new(&[1.0, 1.0], &[1.0]), "k_d");
    // the message names the option, the value and what is allowed
    let msg = SlotineLi::new(&[1.0, -2.0], &[1.0, 1.0]).unwrap_err().to_string();
    assert_eq!(msg, "lambda[1] = -2; allowed: a finite value > 0");
}

#[test]
fn kco89_torque_rejects_a_wrong_theta_length() {
    let arm = Kco89Arm::paper();
    let c = SlotineLi::new(&[1.0, 1.0], &[1.0, 1.0]).unwrap();
    let s = signals_of(&c, &[]);
    let (m, r) = at_state();
    let mut ws = arm.workspace();
    let mut phi = DMatrix::zeros(2, 4);
    let mut tau = [0.0; 2];
    let e = kco89_torque(&arm, &mut ws, &c, &m, &r, &s, &[0.1; 3], &mut phi, &mut tau);
    assert!(matches!(e, Err(ControlError::Shape { ref argument, .. }) if argument == "theta_hat"));
}
