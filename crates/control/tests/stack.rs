//! The controller stack on its own: what a user's loop sees. Bad input is refused with the error
//! that names it and leaves the stack unchanged; a saved state resumes bit for bit; the sampled
//! step is the forward-Euler / zero-order-hold discretisation; the continuous calls match the
//! blocks they are made of; nothing in `step` allocates.

use std::sync::Arc;

use adaptarm_control::{
    kco89_reference, Composite, ControlError, ControllerStack, DirtyDerivative, GainMatrix, Gradient, Kco89Controller, Pt01Controller, Pt01Observer, Robust, SlotineLi,
    StackParts, TorqueLimits, VelocitySource,
};
use adaptarm_dynamics::{Dynamics, Kco89Arm, Pt01Arm};
use adaptarm_testkit::{count_allocations, CountingAllocator};

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

fn kco89_stack(velocity: VelocitySource, limits: TorqueLimits) -> ControllerStack {
    let arm: Arc<dyn Dynamics> = Arc::new(Kco89Arm::paper());
    let law = Gradient::new(GainMatrix::scalar("gamma", 0.2, 4).unwrap()).with_robust(Robust::new().with_switching_sigma(0.1, 0.05).unwrap()).unwrap();
    let parts = StackParts::new(arm, Arc::new(Kco89Controller::paper()), Arc::new(kco89_reference()))
        .with_adaptation(Box::new(law))
        .with_velocity(velocity)
        .with_limits(limits)
        .with_theta0(vec![0.0; 4]);
    ControllerStack::new(parts).unwrap()
}

/// A plausible measurement sequence: the KCO89 reference plus a decaying offset.
fn measurement(k: usize) -> ([f64; 2], [f64; 2]) {
    let t = k as f64 * 1e-3;
    let e = 0.05 * (-3.0 * t).exp();
    ([e + t.min(0.5), 1.745 - e], [-3.0 * e + 1.0, 3.0 * e])
}

#[test]
fn bad_input_is_refused_with_a_named_error_and_changes_nothing() {
    let mut st = kco89_stack(VelocitySource::Measured, TorqueLimits::none());
    let mut tau = [0.0; 2];
    let (q, qd) = measurement(0);
    st.step(0.0, &q, Some(&qd), &mut tau).unwrap();
    let before = st.state();
    let cases: Vec<(Result<(), ControlError>, &str)> = vec![
        (st.step(1e-3, &[0.0; 3], Some(&qd), &mut tau), "q wrong length"),
        (st.step(1e-3, &q, Some(&[0.0]), &mut tau), "qd wrong length"),
        (st.step(1e-3, &q, Some(&qd), &mut [0.0; 3]), "tau_out wrong length"),
        (st.step(1e-3, &[f64::NAN, 0.0], Some(&qd), &mut tau), "NaN q"),
        (st.step(1e-3, &q, Some(&[0.0, f64::INFINITY]), &mut tau), "inf qd"),
        (st.step(f64::NAN, &q, Some(&qd), &mut tau), "NaN t"),
        (st.step(0.0, &q, Some(&qd), &mut tau), "t not increasing"),
        (st.step(-1.0, &q, Some(&qd), &mut tau), "t backwards"),
        (st.step(1e-3, &q, None, &mut tau), "missing qd"),
    ];
    let kinds: Vec<String> = cases
        .iter()
        .map(|(r, what)| match r {
            Err(ControlError::Shape { argument, .. }) => format!("shape {argument}"),
            Err(ControlError::NonFinite { argument, index, .. }) => format!("nonfinite {argument}[{index}]"),
            Err(ControlError::TimeNotIncreasing { t, previous }) => format!("time {t} after {previous}"),
            Err(ControlError::MissingVelocity) => "missing".into(),
            other => panic!("{what}: {other:?}"),
        })
        .collect();
    assert_eq!(
        kinds,
        ["shape q", "shape qd", "shape tau_out", "nonfinite q[0]", "nonfinite qd[1]", "nonfinite t[0]", "time 0 after 0", "time -1 after 0", "missing"]
    );
    assert_eq!(st.state(), before, "refused steps leave the stack as it was");
    let msg = st.step(0.0, &q, Some(&qd), &mut tau).unwrap_err().to_string();
    assert!(msg.contains("not after the previous step") && msg.contains("reset"), "{msg}");
    // a reset allows the same time again
    st.reset(0.0, &q, Some(&qd)).unwrap();
    st.step(0.0, &q, Some(&qd), &mut tau).unwrap();
    // a state of the wrong length or with a bad phase is refused
    assert!(matches!(st.set_state(&before[1..]), Err(ControlError::Shape { .. })));
    let mut bad = before.clone();
    *bad.last_mut().unwrap() = 7.0;
    assert!(matches!(st.set_state(&bad), Err(ControlError::BadOption { .. })));
}

#[test]
fn a_saved_state_resumes_bit_for_bit() {
    for (name, velocity, limits) in [
        ("measured + limits", VelocitySource::Measured, TorqueLimits::none().with_saturation(&[5.0, 5.0]).unwrap().with_rate_limit(&[500.0, 500.0]).unwrap()),
        ("finite difference", VelocitySource::FiniteDifference, TorqueLimits::none()),
        ("dirty derivative", VelocitySource::Observer(Box::new(DirtyDerivative::new(&[200.0, 200.0]).unwrap())), TorqueLimits::none()),
    ] {
        let needs_qd = matches!(velocity, VelocitySource::Measured);
        let mut a = kco89_stack(velocity, limits.clone());
        let mut taus_a = Vec::new();
        let mut saved = None;
        for k in 0..200 {
            let (q, qd) = measurement(k);
            let mut tau = [0.0; 2];
            a.step(k as f64 * 1e-3, &q, needs_qd.then_some(&qd[..]), &mut tau).unwrap();
            taus_a.push(tau);
            if k == 99 {
                saved = Some(a.state());
            }
        }
        // a fresh stack built the same way, given the state saved after step 99
        let velocity = match name {
            "finite difference" => VelocitySource::FiniteDifference,
            "dirty derivative" => VelocitySource::Observer(Box::new(DirtyDerivative::new(&[200.0, 200.0]).unwrap())),
            _ => VelocitySource::Measured,
        };
        let mut b = kco89_stack(velocity, limits);
        b.set_state(saved.as_ref().unwrap()).unwrap();
        assert_eq!(b.state(), *saved.as_ref().unwrap(), "{name}: the state reads back as set");
        for (k, tau_a) in taus_a.iter().enumerate().skip(100) {
            let (q, qd) = measurement(k);
            let mut tau = [0.0; 2];
            b.step(k as f64 * 1e-3, &q, needs_qd.then_some(&qd[..]), &mut tau).unwrap();
            assert_eq!(tau.map(f64::to_bits), tau_a.map(f64::to_bits), "{name}: step {k}");
        }
        assert_eq!(a.state(), b.state(), "{name}: same final state");
        assert_eq!(a.state().len(), a.state_names().len());
    }
}

#[test]
fn the_sampled_step_is_forward_euler_with_a_zero_order_hold() {
    // gradient law alone: theta^_{k+1} = theta^_k + (t_{k+1} - t_k) (-Gamma Phi_k^T v_k), at
    // irregular sampling times; the first step after a reset does not advance
    let arm: Arc<dyn Dynamics> = Arc::new(Kco89Arm::paper());
    let parts = StackParts::new(arm, Arc::new(SlotineLi::new(&[5.0, 5.0], &[1.0, 1.0]).unwrap()), Arc::new(kco89_reference()))
        .with_adaptation(Box::new(Gradient::new(GainMatrix::scalar("gamma", 0.3, 4).unwrap())))
        .with_theta0(vec![0.1, 0.0, 0.0, 0.0]);
    let mut st = ControllerStack::new(parts).unwrap();
    let times = [0.0, 1e-3, 2.5e-3, 3e-3, 5e-3];
    let mut expected = [0.1, 0.0, 0.0, 0.0];
    let mut prev: Option<(f64, Vec<f64>)> = None;
    for (k, &t) in times.iter().enumerate() {
        if let Some((tp, rate)) = &prev {
            for j in 0..4 {
                expected[j] += (t - tp) * rate[j];
            }
        }
        let (q, qd) = measurement(k);
        st.advance(t, &q, Some(&qd)).unwrap();
        assert_eq!(st.theta_hat(), &expected[..], "theta^ at t = {t}");
        // rate = -Gamma Phi^T s with Slotine-Li's s = v
        let phi = st.phi();
        let v = &st.signals().v;
        let rate: Vec<f64> = (0..4).map(|j| -0.3 * (phi[(0, j)] * v[0] + phi[(1, j)] * v[1])).collect();
        prev = Some((t, rate));
    }
    assert_eq!(st.last_time(), Some(5e-3));
}

#[test]
fn a_finite_difference_starts_at_zero_and_divides_by_the_actual_interval() {
    let mut st = kco89_stack(VelocitySource::FiniteDifference, TorqueLimits::none());
    st.advance(0.0, &[0.1, 0.2], None).unwrap();
    assert_eq!(st.velocity_estimate(), &[0.0, 0.0]);
    st.advance(0.004, &[0.104, 0.19], None).unwrap();
    let v = st.velocity_estimate();
    assert!((v[0] - 1.0).abs() < 1e-12 && (v[1] + 2.5).abs() < 1e-12, "{v:?}");
}

#[test]
fn the_continuous_calls_need_a_continuous_time_stack() {
    let mut st = kco89_stack(VelocitySource::FiniteDifference, TorqueLimits::none());
    let mut z = vec![0.0; st.continuous_state_dim()];
    assert!(matches!(st.continuous_initial_state(0.0, &[0.0; 2], &[0.0; 2], &mut z), Err(ControlError::BadOption { .. })));
    let mut st = kco89_stack(VelocitySource::Measured, TorqueLimits::none().with_rate_limit(&[1.0, 1.0]).unwrap());
    assert!(matches!(st.continuous_initial_state(0.0, &[0.0; 2], &[0.0; 2], &mut z), Err(ControlError::BadOption { .. })));
    let mut st = kco89_stack(VelocitySource::Measured, TorqueLimits::none());
    assert!(matches!(st.continuous_initial_state(0.0, &[0.0; 2], &[0.0; 2], &mut z[..1]), Err(ControlError::Shape { .. })));
    st.continuous_initial_state(0.0, &[0.0, 1.745], &[0.0; 2], &mut z).unwrap();
    // the KCO89 filter starts at zero output: w(0) = -e'(0), and e'(0) = q'(0) - q'_d(0) = 0
    assert_eq!(&z[..2], &[0.0, 0.0]);
}

#[test]
fn parts_that_do_not_fit_are_refused() {
    let arm: Arc<dyn Dynamics> = Arc::new(Kco89Arm::paper());
    let c = Arc::new(Kco89Controller::paper());
    let t = Arc::new(kco89_reference());
    let e = ControllerStack::new(StackParts::new(arm.clone(), c.clone(), t.clone()).with_adaptation(Box::new(Gradient::new(GainMatrix::scalar("gamma", 1.0, 3).unwrap()))));
    assert!(matches!(e, Err(ControlError::Shape { ref argument, .. }) if argument == "adaptation law parameters"));
    let e = ControllerStack::new(StackParts::new(arm.clone(), c.clone(), t.clone()).with_theta0(vec![0.0; 5]));
    assert!(matches!(e, Err(ControlError::Shape { ref argument, .. }) if argument == "theta0"));
    let e = ControllerStack::new(StackParts::new(arm.clone(), c.clone(), t.clone()).with_limits(TorqueLimits::none().with_saturation(&[1.0; 3]).unwrap()));
    assert!(matches!(e, Err(ControlError::Shape { ref argument, .. }) if argument == "torque limits"));
    let e = ControllerStack::new(StackParts::new(arm, c, t).with_velocity(VelocitySource::Observer(Box::new(DirtyDerivative::new(&[1.0; 3]).unwrap()))));
    assert!(matches!(e, Err(ControlError::Shape { ref argument, .. }) if argument == "observer joints"));
}

#[test]
fn step_allocates_nothing() {
    // PT01 (desired compensation, observer) with composite adaptation, and KCO89 with limits and
    // finite differences: every block the step touches
    let pt01: Arc<dyn Dynamics> = Arc::new(Pt01Arm::paper());
    let traj = Arc::new(adaptarm_control::Sinusoid::new(&[0.1, 0.2], &[0.3, 0.2], &[0.5, 0.7], &[0.0, 0.0]).unwrap());
    let parts = StackParts::new(pt01, Arc::new(Pt01Controller::new(&[60.0, 8.0], &[200.0, 30.0], 20.0).unwrap()), traj)
        .with_adaptation(Box::new(Composite::new(2, GainMatrix::scalar("p0", 0.5, 3).unwrap(), 20.0).unwrap()))
        .with_velocity(VelocitySource::Observer(Box::new(Pt01Observer::new(&[150.0; 2], &[5625.0; 2]).unwrap())))
        .with_limits(TorqueLimits::none().with_saturation(&[50.0; 2]).unwrap().with_rate_limit(&[1e4; 2]).unwrap());
    let mut stacks = vec![(ControllerStack::new(parts).unwrap(), false), (kco89_stack(VelocitySource::FiniteDifference, TorqueLimits::none().with_rate_limit(&[1e3; 2]).unwrap()), false), (kco89_stack(VelocitySource::Measured, TorqueLimits::none()), true)];
    let mut saved = vec![0.0; 64];
    for (st, needs_qd) in &mut stacks {
        let mut tau = [0.0; 2];
        let (q, qd) = measurement(0);
        st.step(0.0, &q, needs_qd.then_some(&qd[..]), &mut tau).unwrap();
        let len = st.state_len();
        let (allocations, _) = count_allocations(|| {
            for k in 1..200 {
                let (q, qd) = measurement(k);
                st.step(k as f64 * 1e-3, &q, needs_qd.then_some(&qd[..]), &mut tau).unwrap();
                st.state_into(&mut saved[..len]).unwrap();
                st.set_state(&saved[..len]).unwrap();
            }
        });
        assert_eq!(allocations, 0);
    }
    let (counted, _) = count_allocations(|| vec![1.0f64; 3]);
    assert_eq!(counted, 1, "the counting allocator counts");
}

#[test]
fn a_new_stack_reads_its_initial_estimate_before_any_reset() {
    let arm: Arc<dyn Dynamics> = Arc::new(Kco89Arm::paper());
    let law = Gradient::new(GainMatrix::scalar("gamma", 0.2, 4).unwrap());
    let theta0 = vec![0.1, 0.02, 0.03, 0.04];
    let parts = StackParts::new(arm.clone(), Arc::new(Kco89Controller::paper()), Arc::new(kco89_reference())).with_adaptation(Box::new(law)).with_theta0(theta0.clone());
    let mut st = ControllerStack::new(parts).unwrap();
    assert_eq!(st.theta_hat(), &theta0[..], "theta^(0) from the start");
    let (nc, na, _) = st.state_dims();
    let before = st.state()[nc..nc + na].to_vec();
    st.reset(0.0, &[0.0, 0.0], Some(&[0.0, 0.0])).unwrap();
    assert_eq!(st.theta_hat(), &theta0[..]);
    assert_eq!(&st.state()[nc..nc + na], &before[..], "the law's state starts as reset makes it");
    // without a theta0: the model's parameters
    let parts = StackParts::new(arm.clone(), Arc::new(Kco89Controller::paper()), Arc::new(kco89_reference()));
    assert_eq!(ControllerStack::new(parts).unwrap().theta_hat(), &arm.parameters()[..]);
}
