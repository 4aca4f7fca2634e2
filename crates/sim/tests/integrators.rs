//! The integrators: RK4's order, DOP853's tolerance and its energy conservation on an arm.

mod common;

use std::sync::Arc;

use adaptarm_dynamics::Dynamics;
use adaptarm_sim::{Dop853, FnSystem, OdeSystem, Rk4, StepError, Tolerances};

/// `x'' = -w^2 x` as a first-order system; exact solution `x = cos(w t)`, `x' = -w sin(w t)`.
fn oscillator(w: f64) -> FnSystem<impl FnMut(f64, &[f64], &mut [f64])> {
    FnSystem::new(2, move |_t, x, dx| {
        dx[0] = x[1];
        dx[1] = -w * w * x[0];
    })
}

fn rk4_error(steps: usize) -> f64 {
    let w = 3.0;
    let mut sys = oscillator(w);
    let mut rk4 = Rk4::new(2);
    let mut x = [1.0, 0.0];
    let t1 = 2.0;
    rk4.integrate(&mut sys, 0.0, t1, steps, &mut x).unwrap();
    ((x[0] - (w * t1).cos()).powi(2) + (x[1] + w * (w * t1).sin()).powi(2)).sqrt()
}

#[test]
fn rk4_is_fourth_order_on_a_linear_ode() {
    // halving the step divides the global error by 2^4
    let e: Vec<f64> = [100, 200, 400, 800].iter().map(|&s| rk4_error(s)).collect();
    for k in 0..3 {
        let order = (e[k] / e[k + 1]).log2();
        assert!((order - 4.0).abs() < 0.1, "observed order {order} between {} and {} steps (errors {e:?})", 100 << k, 200 << k);
    }
    assert!(e[3] < 1e-7, "{e:?}");
}

#[test]
fn rk4_counts_its_steps_and_reports_errors_of_the_system() {
    struct Failing;
    impl OdeSystem for Failing {
        fn dim(&self) -> usize {
            1
        }
        fn derivative(&mut self, t: f64, _x: &[f64], dx: &mut [f64]) -> Result<(), StepError> {
            if t > 0.5 {
                return Err(StepError::NonFinite { what: "test" });
            }
            dx[0] = 1.0;
            Ok(())
        }
    }
    let mut rk4 = Rk4::new(1);
    let mut x = [0.0];
    let e = rk4.integrate(&mut Failing, 0.0, 1.0, 10, &mut x).unwrap_err();
    assert_eq!(e, StepError::NonFinite { what: "test" });
    assert_eq!(rk4.steps, 5, "steps ending at 0.1 .. 0.5 succeed; the one whose stages reach past 0.5 fails");
}

/// Logistic growth `y' = r y (1 - y)`: `y = 1 / (1 + (1/y0 - 1) exp(-r t))`; and an oscillator.
#[test]
fn dop853_meets_its_tolerance_on_odes_with_known_solutions() {
    let r = 2.0;
    let y0: f64 = 0.1;
    let exact = |t: f64| 1.0 / (1.0 + (1.0 / y0 - 1.0) * (-r * t).exp());
    let mut last_err = f64::INFINITY;
    for tol in [1e-6, 1e-9, 1e-12] {
        let mut sys = FnSystem::new(1, move |_t, x, dx| dx[0] = r * x[0] * (1.0 - x[0]));
        let mut dop = Dop853::new(1, Tolerances { rtol: tol, atol: tol });
        let mut x = [y0];
        dop.integrate(&mut sys, 0.0, 5.0, &mut x).unwrap();
        let err = (x[0] - exact(5.0)).abs();
        assert!(err < 10.0 * tol, "tol {tol}: error {err}");
        assert!(err <= last_err, "tighter tolerance, smaller error: {err} after {last_err}");
        last_err = err;
    }
    for tol in [1e-8, 1e-11] {
        let w = 5.0;
        let mut sys = oscillator(w);
        let mut dop = Dop853::new(2, Tolerances { rtol: tol, atol: tol });
        let mut x = [1.0, 0.0];
        let t1 = 10.0;
        // in pieces, as the closed loop calls it (exactly onto each end time)
        for k in 0..100 {
            dop.integrate(&mut sys, k as f64 * 0.1, (k + 1) as f64 * 0.1, &mut x).unwrap();
        }
        let err = (x[0] - (w * t1).cos()).abs().max((x[1] + w * (w * t1).sin()).abs() / w);
        // 100 pieces, each within tolerance; global error grows with the 8 periods crossed
        assert!(err < 1e3 * tol, "tol {tol}: error {err}");
        assert!(dop.stats.rejected < dop.stats.accepted, "{:?}", dop.stats);
    }
}

#[test]
fn dop853_conserves_the_energy_of_an_unforced_frictionless_arm() {
    let arm: Arc<dyn Dynamics> = Arc::new(common::panda_like());
    let n = arm.dof();
    let mut ws = arm.workspace();
    let zero = vec![0.0; n];
    let arm2 = arm.clone();
    let mut ws2 = arm.workspace();
    let mut sys = FnSystem::new(2 * n, move |_t, x, dx| {
        let (q, qd) = x.split_at(n);
        dx[..n].copy_from_slice(qd);
        arm2.forward_dynamics(&mut ws2, q, qd, &zero, &mut dx[n..]).unwrap();
    });
    let energy = |ws: &mut adaptarm_dynamics::Workspace, x: &[f64]| {
        let (q, qd) = x.split_at(n);
        (arm.kinetic_energy(ws, q, qd).unwrap(), arm.potential_energy(ws, q).unwrap())
    };
    let mut x: Vec<f64> = (0..2 * n).map(|i| if i < n { 0.3 * (i as f64) - 0.8 } else { 0.5 * ((i as f64) * 1.3).sin() }).collect();
    let (t0, u0) = energy(&mut ws, &x);
    let mut dop = Dop853::new(2 * n, Tolerances { rtol: 1e-12, atol: 1e-12 });
    dop.integrate(&mut sys, 0.0, 2.0, &mut x).unwrap();
    let (t1, u1) = energy(&mut ws, &x);
    let scale = t0.abs() + u0.abs();
    let drift = ((t1 + u1) - (t0 + u0)).abs() / scale;
    assert!(drift < 1e-9, "relative energy drift {drift:e} (T0 = {t0}, U0 = {u0}, T1 = {t1}, U1 = {u1}); {:?}", dop.stats);
    assert!((t1 - t0).abs() > 1e-3 * scale, "the arm moved: kinetic energy changed from {t0} to {t1}");
}
