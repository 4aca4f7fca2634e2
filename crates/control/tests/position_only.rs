//! Position-only feedback blocks: the PT01 controller (desired compensation with a bounded error),
//! the PT01 velocity observer and the dirty derivative.

mod common;

use adaptarm_control::{
    regressor_point, Controller, ControlError, DirtyDerivative, Measurement, Observer, ObserverInputs, Pt01Controller,
    Pt01Observer, Reference, SlotineLi, Signals,
};
use nalgebra::{Matrix2, Vector2};

/// `steps` RK4 steps of `x' = f(t, x)` from `t0` to `t1` (the shared step of tests/common).
fn rk4<F: FnMut(f64, &[f64], &mut [f64])>(mut f: F, x: &mut [f64], t0: f64, t1: f64, steps: usize) {
    let h = (t1 - t0) / steps as f64;
    for s in 0..steps {
        common::rk4_step(&mut f, t0 + s as f64 * h, x, h);
    }
}

#[test]
fn pt01_controller_signals_by_hand() {
    let c = Pt01Controller::paper();
    let (q, qd_hat) = ([0.3, -0.2], [1.0, 0.5]);
    let (q_d, qd_d, qdd_d) = ([0.1, 0.4], [0.7, -0.3], [2.0, 1.0]);
    let m = Measurement { t: 0.0, q: &q, qd: &qd_hat };
    let r = Reference { q_d: &q_d, qd_d: &qd_d, qdd_d: &qdd_d };
    let mut s = Signals::new(2);
    c.signals(&m, &r, &[], &mut s);
    for i in 0..2 {
        let e: f64 = q[i] - q_d[i];
        let e_a = e / (1.0 + e.abs());
        let e_t = qd_hat[i] - qd_d[i] + 20.0 * e_a;
        assert!((s.v[i] - e_t).abs() < 1e-15);
        // -K_D f3 = -K_v e_T - K_p e_A
        let kp = [200.0, 30.0][i];
        assert!((c.k_d()[i] * s.f3[i] - (c.k_d()[i] * e_t + kp * e_a)).abs() < 1e-12);
        assert_eq!((s.f1[i], s.f2[i]), (qdd_d[i], qd_d[i]));
    }
    // Phi is evaluated on the desired motion, never on the estimate
    assert!(c.regressor_at_reference());
    let (pq, pqd) = regressor_point(&c, &m, &r);
    assert_eq!((pq, pqd), (&q_d[..], &qd_d[..]));
    let sl = SlotineLi::new(&[1.0, 1.0], &[1.0, 1.0]).unwrap();
    assert_eq!(regressor_point(&sl, &m, &r), (&q[..], &qd_hat[..]));
}

#[test]
fn bounded_error_stays_below_one() {
    for e in [-1e9, -10.0, -1.0, -1e-3, 0.0, 1e-3, 1.0, 10.0, 1e9] {
        let b = Pt01Controller::bounded_error(e);
        assert!(b.abs() < 1.0 && b.signum() * e.signum() >= 0.0, "{e} -> {b}");
    }
    assert!((Pt01Controller::bounded_error(1.0) - 0.5).abs() < 1e-15);
}

#[test]
fn pt01_observer_error_follows_its_linear_error_system() {
    // q(t) = sin(t) per joint with the desired acceleration equal to the true one: the observer
    // error obeys e~' = A e~ exactly, A = [[-L1, 1], [-L2, 0]]
    let (l1, l2) = (150.0, 5625.0);
    let obs = Pt01Observer::new(&[l1, l1], &[l2, l2]).unwrap().with_initial_velocity(&[3.0, -2.0]).unwrap();
    let mut x = vec![0.0; 4];
    obs.initial_state(&[0.0, 0.0], &mut x);
    assert_eq!(x, vec![0.0, 0.0, 3.0, -2.0]);
    let f = |t: f64, x: &[f64], dx: &mut [f64]| {
        let q = [t.sin(), 2.0 * t.sin()];
        let (zero, acc) = ([0.0; 2], [-t.sin(), -2.0 * t.sin()]);
        let r = Reference { q_d: &zero, qd_d: &zero, qdd_d: &acc };
        let inputs = ObserverInputs { t, q: &q, tau: &zero, reference: &r };
        obs.state_derivative(x, &inputs, dx);
    };
    let t1 = 0.05;
    rk4(f, &mut x, 0.0, t1, 5000);
    let a = Matrix2::new(-l1, 1.0, -l2, 0.0);
    let phi = (a * t1).exp();
    for (j, scale) in [(0usize, 1.0), (1, 2.0)] {
        // e~(0) = (0, x2^(0) - q'(0))
        let e0 = Vector2::new(0.0, [3.0, -2.0][j] - scale);
        let e = phi * e0;
        let err1 = x[j] - scale * t1.sin();
        let err2 = x[2 + j] - scale * t1.cos();
        assert!((err1 - e[0]).abs() < 1e-9 && (err2 - e[1]).abs() < 1e-8, "joint {j}: {err1} {err2} vs {e}");
    }
    // and the estimate decays from its initial error: double pole at -L1/2 = -75
    let mut qd_hat = [0.0; 2];
    let zero = [0.0; 2];
    let r = Reference { q_d: &zero, qd_d: &zero, qdd_d: &zero };
    obs.estimate(&x, &ObserverInputs { t: t1, q: &zero, tau: &zero, reference: &r }, &mut qd_hat);
    assert!((qd_hat[0] - t1.cos()).abs() < 0.3 * 2.0, "estimate error has shrunk");
}

#[test]
fn dirty_derivative_of_a_ramp_converges_exponentially() {
    let omega = 40.0;
    let d = DirtyDerivative::new(&[omega]).unwrap();
    let mut x = vec![0.0];
    d.initial_state(&[0.0], &mut x);
    let zero = [0.0];
    let f = |t: f64, x: &[f64], dx: &mut [f64]| {
        let r = Reference { q_d: &zero, qd_d: &zero, qdd_d: &zero };
        d.state_derivative(x, &ObserverInputs { t, q: &[t], tau: &zero, reference: &r }, dx);
    };
    rk4(f, &mut x, 0.0, 0.1, 1000);
    let mut qd_hat = [0.0];
    let r = Reference { q_d: &zero, qd_d: &zero, qdd_d: &zero };
    d.estimate(&x, &ObserverInputs { t: 0.1, q: &[0.1], tau: &zero, reference: &r }, &mut qd_hat);
    let expect = 1.0 - (-omega * 0.1f64).exp();
    assert!((qd_hat[0] - expect).abs() < 1e-9, "{} vs {expect}", qd_hat[0]);
}

#[test]
fn bad_observer_and_controller_gains_are_named() {
    let e = Pt01Observer::new(&[150.0, -1.0], &[1.0, 1.0]).unwrap_err();
    assert!(matches!(e, ControlError::BadOption { ref name, .. } if name == "l1[1]"), "{e}");
    let e = Pt01Observer::new(&[150.0], &[1.0, 1.0]).unwrap_err();
    assert!(matches!(e, ControlError::Shape { .. }), "{e}");
    let e = Pt01Controller::new(&[60.0, 8.0], &[200.0, 30.0], 0.0).unwrap_err();
    assert!(e.to_string().contains("a = 0"), "{e}");
    let e = DirtyDerivative::new(&[f64::NAN]).unwrap_err();
    assert!(e.to_string().contains("bandwidth[0]"), "{e}");
    let e = Pt01Observer::new(&[1.0], &[1.0]).unwrap().with_initial_velocity(&[f64::INFINITY]).unwrap_err();
    assert!(e.to_string().contains("x2_0[0]"), "{e}");
}
