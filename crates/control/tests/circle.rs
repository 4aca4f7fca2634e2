//! The end-point circle of a planar two-link arm (PT01-exp's desired motion): inverse kinematics
//! against forward kinematics, analytic derivatives against finite differences, the speed
//! profile (14 cycles in 16 s, rest at both ends, continuous up to the jerk), both elbow branches
//! and the reachability checks.

use adaptarm_control::{ControlError, Elbow, PlanarCircle, Trajectory};

fn eval(c: &PlanarCircle, t: f64) -> ([f64; 2], [f64; 2], [f64; 2]) {
    let (mut q, mut qd, mut qdd) = ([0.0; 2], [0.0; 2], [0.0; 2]);
    c.evaluate(t, &mut q, &mut qd, &mut qdd);
    (q, qd, qdd)
}

#[test]
fn the_joints_put_the_end_point_on_the_circle() {
    for elbow in [Elbow::Down, Elbow::Up] {
        let c = PlanarCircle::new([0.5, 0.5], [0.6, 0.2], 0.15, 0.0, 2.0, 12.0, 1.0, elbow).unwrap();
        for k in 0..=1600 {
            let t = k as f64 * 0.01;
            let (q, _, _) = eval(&c, t);
            let p = c.forward_kinematics(&q);
            let (target, _, _) = c.end_point(t);
            assert!((p[0] - target[0]).abs() < 1e-12 && (p[1] - target[1]).abs() < 1e-12, "t = {t}");
            let r = (p[0] - 0.6).hypot(p[1] - 0.2);
            assert!((r - 0.15).abs() < 1e-12);
            assert_eq!(q[1] > 0.0, elbow == Elbow::Down, "branch at t = {t}");
        }
    }
    // the start: (0.75, 0.2), elbow down
    let (q, qd, qdd) = eval(&PlanarCircle::pt01(), 0.0);
    assert_eq!(PlanarCircle::pt01().end_point(0.0).0, [0.75, 0.2]);
    assert!((q[1] - 0.205f64.acos()).abs() < 1e-12, "cos q2 = (0.6025 - 0.5) / 0.5");
    assert_eq!((qd, qdd), ([0.0; 2], [0.0; 2]), "at rest");
}

#[test]
fn velocities_and_accelerations_are_the_derivatives_of_the_positions() {
    let c = PlanarCircle::pt01();
    let h = 1e-5;
    let mut worst = (0.0f64, 0.0f64);
    for k in 1..1600 {
        let t = k as f64 * 0.01 + 0.003;
        let (qm, qdm, _) = eval(&c, t - h);
        let (_, qd, qdd) = eval(&c, t);
        let (qp, qdp, _) = eval(&c, t + h);
        for i in 0..2 {
            worst.0 = worst.0.max(((qp[i] - qm[i]) / (2.0 * h) - qd[i]).abs());
            worst.1 = worst.1.max(((qdp[i] - qdm[i]) / (2.0 * h) - qdd[i]).abs());
        }
        // the analytic and numerical values are not the same arrays
        assert_ne!(qd, qdd);
    }
    assert!(worst.0 < 1e-6 && worst.1 < 1e-5, "{worst:?}");
}

#[test]
fn fourteen_cycles_in_sixteen_seconds_with_smooth_ramps() {
    let c = PlanarCircle::pt01();
    assert_eq!(c.duration(), 16.0);
    assert_eq!(c.cycles(), 14.0);
    let s = |t: f64| c.progress(t);
    assert_eq!(s(0.0), (0.0, 0.0, 0.0));
    assert!((s(2.0).0 - 1.0).abs() < 1e-12, "the first cycle over the first 2 s");
    assert!((s(14.0).0 - 13.0).abs() < 1e-12, "12 cycles of 1 s");
    assert_eq!(s(16.0), (14.0, 0.0, 0.0));
    assert_eq!(s(20.0), (14.0, 0.0, 0.0), "held at rest after the end");
    assert_eq!(s(-1.0), (0.0, 0.0, 0.0));
    // constant speed of one cycle per second in the middle
    for t in [2.0, 5.5, 13.99] {
        assert_eq!((s(t).1, s(t).2), (1.0, 0.0));
    }
    // s, s', s'' continuous at the four joins (and s''' too: s'' is flat on both sides)
    let e = 1e-7;
    for tj in [0.0, 2.0, 14.0, 16.0] {
        let (a, b) = (s(tj - e), s(tj + e));
        assert!((a.0 - b.0).abs() < 1e-6 && (a.1 - b.1).abs() < 1e-6 && (a.2 - b.2).abs() < 1e-6, "join at {tj}: {a:?} {b:?}");
        let (a2, b2) = (s(tj - 1e-3).2, s(tj + 1e-3).2);
        assert!(a2.abs() < 1e-4 && b2.abs() < 1e-4, "s'' flat at {tj}: {a2} {b2}");
    }
    // progress never goes backwards
    let mut last = -1.0;
    for k in 0..=3200 {
        let now = s(k as f64 * 0.005).0;
        assert!(now >= last);
        last = now;
    }
    // joint-space motion ends where it began (whole cycles), at rest
    let (q0, _, _) = eval(&c, 0.0);
    let (q1, qd1, qdd1) = eval(&c, 16.0);
    assert!((q0[0] - q1[0]).abs() < 1e-9 && (q0[1] - q1[1]).abs() < 1e-9);
    assert!(qd1.iter().chain(&qdd1).all(|x| x.abs() < 1e-9));
}

#[test]
fn a_circle_the_arm_cannot_run_is_refused_naming_the_option() {
    let make = |center: [f64; 2], r: f64| PlanarCircle::new([0.5, 0.5], center, r, 0.0, 2.0, 12.0, 1.0, Elbow::Down);
    for (center, r) in [([0.6, 0.2], 0.5), ([0.9, 0.2], 0.15), ([0.05, 0.0], 0.1), ([0.1, 0.0], 0.3)] {
        match make(center, r) {
            Err(ControlError::BadOption { name, allowed, .. }) => {
                assert_eq!(name, "radius");
                assert!(allowed.contains("reachable"), "{allowed}");
            }
            other => panic!("{center:?} {r}: {other:?}"),
        }
    }
    let bad = |e: Result<PlanarCircle, ControlError>| match e {
        Err(ControlError::BadOption { name, .. }) => name,
        other => panic!("{other:?}"),
    };
    assert_eq!(bad(make([0.6, 0.2], -0.1)), "radius");
    assert_eq!(bad(PlanarCircle::new([0.5, -0.5], [0.6, 0.2], 0.15, 0.0, 2.0, 12.0, 1.0, Elbow::Down)), "link_lengths[1]");
    assert_eq!(bad(PlanarCircle::new([0.5, 0.5], [0.6, f64::NAN], 0.15, 0.0, 2.0, 12.0, 1.0, Elbow::Down)), "center[1]");
    assert_eq!(bad(PlanarCircle::new([0.5, 0.5], [0.6, 0.2], 0.15, 0.0, 0.0, 12.0, 1.0, Elbow::Down)), "ramp");
    assert_eq!(bad(PlanarCircle::new([0.5, 0.5], [0.6, 0.2], 0.15, 0.0, 2.0, -1.0, 1.0, Elbow::Down)), "cruise_cycles");
    assert_eq!(bad(PlanarCircle::new([0.5, 0.5], [0.6, 0.2], 0.15, 0.0, 2.0, 12.0, 0.0, Elbow::Down)), "cycle_period");
    assert_eq!(bad(PlanarCircle::new([0.5, 0.5], [0.6, 0.2], 0.15, f64::INFINITY, 2.0, 12.0, 1.0, Elbow::Down)), "start_angle");
}

#[test]
fn a_circle_crossing_the_negative_x_axis_keeps_q1_continuous() {
    // centre behind the base: atan2 would jump by 2 pi at the negative x-axis
    let c = PlanarCircle::new([0.5, 0.5], [-0.6, 0.0], 0.15, 0.0, 2.0, 2.0, 1.0, Elbow::Up).unwrap();
    let mut last = eval(&c, 0.0).0;
    for k in 1..=6000 {
        let (q, _, _) = eval(&c, k as f64 * 1e-3);
        assert!((q[0] - last[0]).abs() < 0.05, "q1 jumps at t = {}", k as f64 * 1e-3);
        last = q;
    }
}
