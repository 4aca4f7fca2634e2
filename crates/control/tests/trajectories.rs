//! Trajectories: boundary conditions, interpolation exactness, continuity, derivatives against
//! central finite differences, and every documented error.

use adaptarm_control::{kco89_reference, ControlError, Quintic, Sinusoid, Table, Trajectory, ViaPoints};
use nalgebra::DMatrix;

fn eval(tr: &dyn Trajectory, t: f64) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let n = tr.dof();
    let (mut q, mut qd, mut qdd) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    tr.evaluate(t, &mut q, &mut qd, &mut qdd);
    (q, qd, qdd)
}

/// `q'` and `q''` against central differences of `q` and `q'` at `t`.
fn assert_derivatives_consistent(tr: &dyn Trajectory, t: f64, tol: f64) {
    let h = 1e-6;
    let (_, qd, qdd) = eval(tr, t);
    let (qp, qdp, _) = eval(tr, t + h);
    let (qm, qdm, _) = eval(tr, t - h);
    for i in 0..tr.dof() {
        let fd_v = (qp[i] - qm[i]) / (2.0 * h);
        let fd_a = (qdp[i] - qdm[i]) / (2.0 * h);
        assert!((fd_v - qd[i]).abs() < tol * (1.0 + qd[i].abs()), "t = {t}, joint {i}: q' = {} vs FD {fd_v}", qd[i]);
        assert!((fd_a - qdd[i]).abs() < tol * (1.0 + qdd[i].abs()), "t = {t}, joint {i}: q'' = {} vs FD {fd_a}", qdd[i]);
    }
}

fn close(a: &[f64], b: &[f64], tol: f64) -> bool {
    a.iter().zip(b).all(|(x, y)| (x - y).abs() <= tol)
}

#[test]
fn quintic_meets_its_boundary_conditions_and_holds() {
    let tr = Quintic::new(&[0.5, -1.0], &[2.0, 1.0], 1.0, 3.0).unwrap();
    for t in [-1.0, 0.0, 1.0] {
        let (q, qd, qdd) = eval(&tr, t);
        assert!(close(&q, &[0.5, -1.0], 1e-15) && close(&qd, &[0.0; 2], 1e-15) && close(&qdd, &[0.0; 2], 1e-15), "t = {t}");
    }
    for t in [3.0, 3.5, 100.0] {
        let (q, qd, qdd) = eval(&tr, t);
        assert!(close(&q, &[2.0, 1.0], 1e-15) && close(&qd, &[0.0; 2], 1e-15) && close(&qdd, &[0.0; 2], 1e-15), "t = {t}");
    }
    // midpoint: half way, peak speed 15/8 dq/T, zero acceleration
    let (q, qd, qdd) = eval(&tr, 2.0);
    assert!(close(&q, &[1.25, 0.0], 1e-14));
    assert!(close(&qd, &[15.0 / 8.0 * 1.5 / 2.0, 15.0 / 8.0 * 2.0 / 2.0], 1e-14));
    assert!(close(&qdd, &[0.0; 2], 1e-13));
    // peak acceleration 10/sqrt(3) dq/T^2 at tau = 1/2 - sqrt(3)/6
    let (_, _, qdd) = eval(&tr, 1.0 + 2.0 * (0.5 - 3f64.sqrt() / 6.0));
    assert!((qdd[0] - 10.0 / 3f64.sqrt() * 1.5 / 4.0).abs() < 1e-12);
    for k in 1..40 {
        assert_derivatives_consistent(&tr, 1.0 + 2.0 * k as f64 / 40.0, 1e-6);
    }
    // continuous into the holds
    assert_derivatives_consistent(&tr, 1.0, 1e-5);
    assert_derivatives_consistent(&tr, 3.0, 1e-5);
    assert_eq!(tr.times(), (1.0, 3.0));
}

#[test]
fn the_kco89_reference() {
    let tr = kco89_reference();
    assert_eq!(tr.dof(), 2);
    let (q, qd, _) = eval(&tr, 0.0);
    assert!(close(&q, &[0.0, 1.745], 0.0) && close(&qd, &[0.0, 0.0], 0.0));
    let (q, _, _) = eval(&tr, 0.25);
    assert!(close(&q, &[0.5, 1.745], 1e-15));
    for t in [0.5, 1.0, 2.0] {
        let (q, qd, qdd) = eval(&tr, t);
        assert!(close(&q, &[1.0, 1.745], 1e-15) && close(&qd, &[0.0; 2], 0.0) && close(&qdd, &[0.0; 2], 0.0), "t = {t}");
    }
    for k in 0..50 {
        let t = k as f64 * 0.01 + 0.005;
        let (_, qd, qdd) = eval(&tr, t);
        assert!(qd[1] == 0.0 && qdd[1] == 0.0, "joint 2 holds");
        assert_derivatives_consistent(&tr, t, 1e-6);
    }
}

#[test]
fn sinusoid_values_and_derivatives() {
    let tr = Sinusoid::new(&[0.1, -0.2], &[0.5, 1.0], &[0.5, 2.0], &[0.3, 0.0]).unwrap();
    let (q, qd, qdd) = eval(&tr, 0.0);
    assert!(close(&q, &[0.1 + 0.5 * 0.3f64.sin(), -0.2], 1e-15));
    assert!(close(&qd, &[0.5 * std::f64::consts::PI * 0.3f64.cos(), 4.0 * std::f64::consts::PI], 1e-14));
    assert!(qdd[1].abs() < 1e-15);
    for k in 0..30 {
        assert_derivatives_consistent(&tr, 0.137 * k as f64, 1e-6);
    }
}

#[test]
fn via_points_pass_through_the_points_with_continuous_acceleration() {
    let times = [0.0, 0.4, 1.0, 1.5, 2.5];
    let points = DMatrix::from_row_slice(5, 2, &[0.0, 1.0, 0.5, 0.8, -0.2, 1.5, 0.3, 1.5, 1.0, 0.0]);
    let tr = ViaPoints::new(&times, &points).unwrap();
    assert_eq!(tr.dof(), 2);
    for (k, &t) in times.iter().enumerate() {
        let (q, _, _) = eval(&tr, t);
        assert!(close(&q, &[points[(k, 0)], points[(k, 1)]], 1e-14), "point {k}");
    }
    // rest at both ends
    for t in [0.0, 2.5, -1.0, 4.0] {
        let (_, qd, qdd) = eval(&tr, t);
        assert!(close(&qd, &[0.0; 2], 1e-12) && close(&qdd, &[0.0; 2], 1e-12), "t = {t}");
    }
    // q, q', q'' continuous across every knot
    let eps = 1e-9;
    for &t in &times[1..4] {
        let (a, ad, add) = eval(&tr, t - eps);
        let (b, bd, bdd) = eval(&tr, t + eps);
        assert!(close(&a, &b, 1e-7) && close(&ad, &bd, 1e-6) && close(&add, &bdd, 1e-5), "knot at {t}: {add:?} vs {bdd:?}");
    }
    for k in 1..60 {
        assert_derivatives_consistent(&tr, 2.5 * k as f64 / 60.0 + 1e-3, 1e-5);
    }
    // two points: the rest-to-rest quintic
    let two = ViaPoints::new(&[1.0, 3.0], &DMatrix::from_row_slice(2, 2, &[0.5, -1.0, 2.0, 1.0])).unwrap();
    let quintic = Quintic::new(&[0.5, -1.0], &[2.0, 1.0], 1.0, 3.0).unwrap();
    for k in 0..=20 {
        let t = 0.5 + 3.0 * k as f64 / 20.0;
        let (a, ad, add) = eval(&two, t);
        let (b, bd, bdd) = eval(&quintic, t);
        assert!(close(&a, &b, 1e-13) && close(&ad, &bd, 1e-12) && close(&add, &bdd, 1e-11), "t = {t}");
    }
}

#[test]
fn table_interpolants_are_exact_for_their_polynomials() {
    let t: Vec<f64> = vec![0.0, 0.3, 0.5, 1.1, 1.6, 2.0];
    // q only: a natural spline reproduces a straight line
    let line = DMatrix::from_fn(t.len(), 1, |k, _| 2.0 * t[k] - 0.5);
    let tr = Table::new(&t, &line, None, None).unwrap();
    for k in 0..40 {
        let s = 2.0 * k as f64 / 40.0 + 0.01;
        let (q, qd, qdd) = eval(&tr, s);
        assert!((q[0] - (2.0 * s - 0.5)).abs() < 1e-13 && (qd[0] - 2.0).abs() < 1e-12 && qdd[0].abs() < 1e-11, "s = {s}");
    }
    // q and q': cubic Hermite reproduces a cubic
    let cubic = |s: f64| (1.0 - 2.0 * s + 0.5 * s * s - 0.7 * s * s * s, -2.0 + s - 2.1 * s * s, 1.0 - 4.2 * s);
    let q = DMatrix::from_fn(t.len(), 1, |k, _| cubic(t[k]).0);
    let qd = DMatrix::from_fn(t.len(), 1, |k, _| cubic(t[k]).1);
    let tr = Table::new(&t, &q, Some(&qd), None).unwrap();
    for k in 0..40 {
        let s = 2.0 * k as f64 / 40.0 + 0.01;
        let (a, ad, add) = eval(&tr, s);
        let (b, bd, bdd) = cubic(s);
        assert!((a[0] - b).abs() < 1e-13 && (ad[0] - bd).abs() < 1e-12 && (add[0] - bdd).abs() < 1e-11, "s = {s}");
    }
    // q, q' and q'': quintic Hermite reproduces a quintic
    let c = [0.2, -1.0, 0.5, 0.3, -0.4, 0.1];
    let quintic = |s: f64| {
        let x: f64 = (0..6).map(|m| c[m] * s.powi(m as i32)).sum();
        let xd: f64 = (1..6).map(|m| m as f64 * c[m] * s.powi(m as i32 - 1)).sum();
        let xdd: f64 = (2..6).map(|m| (m * (m - 1)) as f64 * c[m] * s.powi(m as i32 - 2)).sum();
        (x, xd, xdd)
    };
    let q = DMatrix::from_fn(t.len(), 1, |k, _| quintic(t[k]).0);
    let qd = DMatrix::from_fn(t.len(), 1, |k, _| quintic(t[k]).1);
    let qdd = DMatrix::from_fn(t.len(), 1, |k, _| quintic(t[k]).2);
    let tr = Table::new(&t, &q, Some(&qd), Some(&qdd)).unwrap();
    for k in 0..40 {
        let s = 2.0 * k as f64 / 40.0 + 0.01;
        let (a, ad, add) = eval(&tr, s);
        let (b, bd, bdd) = quintic(s);
        assert!((a[0] - b).abs() < 1e-12 && (ad[0] - bd).abs() < 1e-11 && (add[0] - bdd).abs() < 1e-10, "s = {s}");
    }
    // outside the samples: the end samples held at rest
    let (a, ad, add) = eval(&tr, 5.0);
    assert!((a[0] - quintic(2.0).0).abs() < 1e-13 && ad[0] == 0.0 && add[0] == 0.0);
    let (a, _, _) = eval(&tr, -1.0);
    assert!((a[0] - quintic(0.0).0).abs() < 1e-15);
    assert_eq!(tr.times(), &t[..]);
}

#[test]
fn table_spline_of_a_sampled_sine_converges_and_is_consistent() {
    let n = 201;
    let t: Vec<f64> = (0..n).map(|k| 2.0 * k as f64 / (n - 1) as f64).collect();
    let q = DMatrix::from_fn(n, 2, |k, j| (3.0 * t[k] + j as f64).sin());
    let tr = Table::new(&t, &q, None, None).unwrap();
    for k in 0..50 {
        // away from the natural ends, where the spline's q'' = 0 differs from the sine's
        let s = 0.5 + k as f64 / 50.0;
        let (a, ad, add) = eval(&tr, s);
        for j in 0..2 {
            let x = 3.0 * s + j as f64;
            assert!((a[j] - x.sin()).abs() < 1e-7 && (ad[j] - 3.0 * x.cos()).abs() < 1e-5 && (add[j] + 9.0 * x.sin()).abs() < 1e-2, "s = {s}");
        }
        assert_derivatives_consistent(&tr, s + 1e-3, 1e-5);
    }
}

fn bad<T: std::fmt::Debug>(e: Result<T, ControlError>, name: &str) {
    assert!(matches!(e, Err(ControlError::BadOption { name: ref got, .. }) if got == name), "{e:?} should name {name}");
}

fn shape<T: std::fmt::Debug>(e: Result<T, ControlError>, argument: &str) {
    assert!(matches!(e, Err(ControlError::Shape { argument: ref got, .. }) if got == argument), "{e:?} should name {argument}");
}

#[test]
fn every_documented_trajectory_error() {
    shape(Quintic::new(&[0.0], &[1.0, 2.0], 0.0, 1.0), "q1");
    shape(Quintic::new(&[], &[], 0.0, 1.0), "q0");
    bad(Quintic::new(&[f64::NAN], &[1.0], 0.0, 1.0), "q0[0]");
    bad(Quintic::new(&[0.0], &[f64::INFINITY], 0.0, 1.0), "q1[0]");
    bad(Quintic::new(&[0.0], &[1.0], f64::NAN, 1.0), "t0");
    bad(Quintic::new(&[0.0], &[1.0], 1.0, 1.0), "t1");
    bad(Quintic::new(&[0.0], &[1.0], 0.0, f64::INFINITY), "t1");
    shape(Sinusoid::new(&[0.0], &[1.0, 1.0], &[1.0], &[0.0]), "amplitude");
    bad(Sinusoid::new(&[0.0], &[1.0], &[-1.0], &[0.0]), "frequency[0]");
    bad(Sinusoid::new(&[0.0], &[1.0], &[1.0], &[f64::NAN]), "phase[0]");
    let p = DMatrix::from_row_slice(3, 1, &[0.0, 1.0, 2.0]);
    shape(ViaPoints::new(&[0.0], &DMatrix::zeros(1, 1)), "times");
    shape(ViaPoints::new(&[0.0, 1.0], &p), "points");
    bad(ViaPoints::new(&[0.0, 1.0, 1.0], &p), "times[2]");
    bad(ViaPoints::new(&[0.0, f64::NAN, 2.0], &p), "times[1]");
    bad(ViaPoints::new(&[0.0, 1.0, 2.0], &DMatrix::from_row_slice(3, 1, &[0.0, f64::NAN, 2.0])), "points[1, 0]");
    shape(Table::new(&[0.0, 1.0, 2.0], &DMatrix::zeros(3, 0), None, None), "q");
    shape(Table::new(&[0.0], &DMatrix::zeros(1, 1), None, None), "t");
    shape(Table::new(&[0.0, 1.0], &p, None, None), "q");
    bad(Table::new(&[0.0, f64::INFINITY, 2.0], &p, None, None), "t[1]");
    bad(Table::new(&[0.0, 1.0, 2.0], &DMatrix::from_row_slice(3, 1, &[0.0, 1.0, f64::NAN]), None, None), "q[2, 0]");
    shape(Sinusoid::new(&[], &[], &[], &[]), "offset");
    bad(Table::new(&[0.0, 2.0, 1.0], &p, None, None), "t[2]");
    shape(Table::new(&[0.0, 1.0, 2.0], &p, Some(&DMatrix::zeros(3, 2)), None), "qd");
    shape(Table::new(&[0.0, 1.0, 2.0], &p, Some(&p), Some(&DMatrix::zeros(2, 1))), "qdd");
    bad(Table::new(&[0.0, 1.0, 2.0], &p, Some(&DMatrix::from_row_slice(3, 1, &[0.0, f64::NAN, 0.0])), None), "qd[1, 0]");
    bad(Table::new(&[0.0, 1.0, 2.0], &p, None, Some(&p)), "qdd");
    let msg = Table::new(&[0.0, 2.0, 1.0], &p, None, None).unwrap_err().to_string();
    assert_eq!(msg, "t[2] = 1; allowed: strictly increasing times: > t[1] = 2");
}
