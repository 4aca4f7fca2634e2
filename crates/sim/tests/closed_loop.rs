//! Closed-loop facts: the KCO89 case tracks and is certified, RK4 agrees with DOP853, stops keep
//! their logs, sampled mode holds the torque, the same seed gives the same run, plant effects act.

mod common;

use std::path::Path;
use std::sync::{Arc, Mutex};

use adaptarm_control::{kco89_reference, Gradient, Quintic, SlotineLi, Trajectory};
use adaptarm_dynamics::{Dynamics, Kco89Arm};
use adaptarm_sim::disturbance::Disturbance;
use adaptarm_sim::{run_batch, run_in_engine, run_scenario, ArmPlant, ClosedLoop, Integrator, Mode, Scenario, SimError, StrictPassivity, Tolerances};

fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max)
}

#[test]
fn the_kco89_case_tracks_adapts_and_is_certified() {
    let run = common::kco89_loop().run().unwrap();
    assert_eq!(run.log.len(), 2001);
    assert_eq!(run.log.t()[2000], 2.0);
    let m = run.metrics.as_ref().unwrap();
    // errors converge within the 2 s, torques stay within a few N m, theta1^ approaches 0.15
    assert!(m.peak_error_after[0] < 2e-3 && m.peak_error_after[1] < 1e-3, "{m:?}");
    let e_end: Vec<f64> = (0..2).map(|i| run.log.get("q").unwrap().last().unwrap()[i] - run.log.get("q_ref").unwrap().last().unwrap()[i]).collect();
    assert!(e_end.iter().all(|e| e.abs() < 1e-4), "final errors {e_end:?}");
    assert!(m.torque_peak.iter().all(|t| *t < 10.0), "{:?}", m.torque_peak);
    let theta_end = run.log.get("theta_hat").unwrap().last().unwrap().to_vec();
    assert!((theta_end[0] - 0.15).abs() < 1e-3, "theta1^ = {}", theta_end[0]);
    let c = run.certificate.as_ref().unwrap();
    for q in [&c.h1_passive, &c.h2_output_strictly_passive, &c.v_l2_bound, &c.lyapunov_nonincreasing] {
        let q = q.as_ref().unwrap();
        assert!(q.applicable && q.held, "{}\n{}", q.statement, c.text);
    }
    assert!((c.beta1.unwrap() - 0.5 * 5.0 * (0.15f64.powi(2) + 0.04f64.powi(2) + 0.03f64.powi(2) + 0.025f64.powi(2))).abs() < 1e-15);
    assert_eq!(c.beta2, 0.0, "v(0) = 0 with the filter started at zero output");
    // the H1 supply is -<Phi theta~, v>_T, and the gradient law makes it the drop of theta~' Gamma^-1 theta~ / 2
    let h1 = run.log.get("h1_supply").unwrap().data.last().copied().unwrap();
    let tt: Vec<f64> = theta_end.iter().zip([0.15, 0.04, 0.03, 0.025]).map(|(a, b)| a - b).collect();
    let w_end = 0.5 * 5.0 * tt.iter().map(|x| x * x).sum::<f64>();
    assert!((h1 - (w_end - c.beta1.unwrap())).abs() < 1e-6, "h1 = {h1}, W(T) - W(0) = {}", w_end - c.beta1.unwrap());
    assert!(run.certificate.as_ref().unwrap().text.contains("H1"));
}

#[test]
fn rk4_at_1_khz_agrees_with_dop853_at_tight_tolerance() {
    let rk4 = common::kco89_loop().run().unwrap();
    let mut cl = common::kco89_loop();
    cl.settings.integrator = Integrator::Dop853 { tol: Tolerances { rtol: 1e-12, atol: 1e-12 } };
    let dop = cl.run().unwrap();
    assert_eq!(rk4.log.len(), dop.log.len());
    for name in ["q", "qd", "controller_state", "adaptation_state"] {
        let d = max_abs_diff(&rk4.log.get(name).unwrap().data, &dop.log.get(name).unwrap().data);
        assert!(d < 1e-6, "{name}: RK4 and DOP853 differ by {d:e}");
    }
    let d = max_abs_diff(&rk4.log.get("tau").unwrap().data, &dop.log.get("tau").unwrap().data);
    assert!(d < 1e-5, "tau: RK4 and DOP853 differ by {d:e}");
    assert!(dop.info.plant_steps > 0 && dop.info.integrator == "dop853");
}

#[test]
fn the_lyapunov_function_does_not_increase_for_slotine_li_with_the_gradient_law() {
    let arm: Arc<dyn Dynamics> = Arc::new(Kco89Arm::paper());
    let mut cl = ClosedLoop::new(ArmPlant::new(arm.clone()), arm, Arc::new(SlotineLi::new(&[10.0, 10.0], &[2.0, 1.0]).unwrap()), Arc::new(kco89_reference()))
        .with_adaptation(Box::new(Gradient::diagonal(&[0.2; 4]).unwrap()));
    cl.initial.theta_hat = Some(vec![0.0; 4]);
    cl.monitors.gain_inverse = Some(common::diag_inverse(0.2, 4));
    cl.monitors.strict = StrictPassivity::Damping { k_d_min: 1.0 };
    let run = cl.run().unwrap();
    let c = run.certificate.unwrap();
    let l = c.lyapunov_nonincreasing.as_ref().unwrap();
    assert!(l.held && l.applicable, "{}", c.text);
    assert!(c.h1_passive.unwrap().held && c.h2_output_strictly_passive.unwrap().held, "{}", c.text);
    let v = &run.log.get("lyapunov").unwrap().data;
    assert!(v[v.len() - 1] < 0.5 * v[0], "V decreased: {} -> {}", v[0], v[v.len() - 1]);
}

/// The KCO89 reference, then NaN from `t_nan` on.
#[derive(Debug)]
struct NanAfter {
    t_nan: f64,
}

impl Trajectory for NanAfter {
    fn dof(&self) -> usize {
        2
    }
    fn evaluate(&self, t: f64, q_d: &mut [f64], qd_d: &mut [f64], qdd_d: &mut [f64]) {
        kco89_reference().evaluate(t, q_d, qd_d, qdd_d);
        if t >= self.t_nan {
            q_d[0] = f64::NAN;
        }
    }
}

#[test]
fn a_run_that_produces_nan_returns_everything_logged_so_far() {
    let mut cl = common::kco89_loop();
    cl.trajectory = Arc::new(NanAfter { t_nan: 0.3 });
    let err = cl.run().unwrap_err();
    let SimError::NonFinite { t, ref what, .. } = err else { panic!("expected NonFinite, got {err}") };
    assert!((0.299..=0.3).contains(&t), "stopped at t = {t}");
    assert!(!what.is_empty());
    let run = err.partial_run().unwrap();
    let times = run.log.t();
    assert!(times.len() >= 299 && times.len() <= 301, "{} rows", times.len());
    assert!(*times.last().unwrap() < 0.3);
    assert!(run.log.series.iter().all(|s| s.rows() == times.len()), "every array has the same rows");
    assert!(run.log.get("q").unwrap().data.iter().all(|x| x.is_finite()));
    assert!(matches!(run.info.status, adaptarm_sim::RunStatus::Stopped { .. }));
    assert!(run.metrics.is_some(), "metrics of the partial run");
    assert!(err.to_string().contains("non-finite"), "{err}");
}

#[test]
fn a_run_that_diverges_stops_with_its_partial_log() {
    let mut cl = common::kco89_loop();
    cl.trajectory = Arc::new(Quintic::new(&[0.0, 0.0], &[3.0, 0.0], 0.0, 0.5).unwrap());
    cl.settings.divergence_bound = 2.5;
    let err = cl.run().unwrap_err();
    let SimError::Diverged { t, norm, bound, ref run } = err else { panic!("expected Diverged, got {err}") };
    assert_eq!(bound, 2.5);
    assert!(norm > 2.5 && t > 0.0 && t < 0.5, "t = {t}, norm = {norm}");
    assert!(run.log.len() > 10 && run.log.len() < 500, "{} rows", run.log.len());
    for name in ["q", "qd"] {
        assert!(run.log.get(name).unwrap().last().unwrap().iter().all(|x| x.abs() <= 2.5), "the rows logged are the good ones");
    }
    let run = err.into_partial_run().unwrap();
    assert_eq!(run.info.status, adaptarm_sim::RunStatus::Stopped { t, reason: "diverged".into() });
}

/// Records every torque the plant receives, with its time (adds nothing).
#[derive(Debug, Default)]
struct TorqueProbe {
    seen: Mutex<Vec<(f64, Vec<f64>)>>,
}

impl Disturbance for TorqueProbe {
    fn dof(&self) -> usize {
        2
    }
    fn add_torque(&self, t: f64, _q: &[f64], _qd: &[f64], tau: &mut [f64]) {
        self.seen.lock().unwrap().push((t, tau.to_vec()));
    }
    fn bound(&self) -> Vec<f64> {
        vec![0.0, 0.0]
    }
}

#[test]
fn sampled_mode_holds_the_torque_over_each_sample() {
    let probe = Arc::new(TorqueProbe::default());
    let mut cl = common::kco89_loop();
    cl.plant = Box::new(ArmPlant::new(Arc::new(Kco89Arm::paper())).with_disturbance(probe.clone()));
    cl.settings.mode = Mode::Sampled;
    cl.settings.period = 4e-3;
    cl.settings.duration = 0.4;
    cl.settings.integrator = Integrator::Rk4 { substeps: 4 };
    let run = cl.run().unwrap();
    assert_eq!(run.info.mode, "sampled");
    assert_eq!(run.info.control_steps, 100);
    assert_eq!(run.info.plant_steps, 400);
    let t = run.log.t().to_vec();
    let tau = run.log.get("tau").unwrap();
    let seen = probe.seen.lock().unwrap();
    assert_eq!(seen.len(), 1600, "4 stages x 4 sub-steps x 100 samples");
    for (k, w) in t.windows(2).enumerate() {
        let inside: Vec<&Vec<f64>> = seen.iter().filter(|(ts, _)| *ts > w[0] && *ts < w[1]).map(|(_, v)| v).collect();
        assert!(!inside.is_empty());
        for v in inside {
            assert_eq!(v.as_slice(), tau.row(k), "sample {k}: the plant saw another torque than the one held");
        }
    }
    // the torque changes between samples (the hold is not a constant run)
    assert_ne!(tau.row(10), tau.row(11));
    // estimates move only at samples: forward Euler on the law state
    let th = run.log.get("theta_hat").unwrap();
    assert_ne!(th.row(5), th.row(6));
    let m = run.metrics.unwrap();
    assert!(m.peak_error[0] < 0.05, "sampled at 4 ms it still tracks: {m:?}");
}

fn noisy_scenario(seed: u64) -> Scenario {
    let text = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/kco89.toml")).unwrap();
    let s = Scenario::from_toml_str(&text, Path::new(".")).unwrap();
    let s = s
        .with_values(&[
            ("sampling.mode", "sampled".into()),
            ("sampling.period", 2e-3.into()),
            ("sampling.substeps", 2.into()),
            ("sensor.noise_std", 1e-4.into()),
            ("sensor.quantisation", (std::f64::consts::TAU / 65536.0).into()),
            ("observer.kind", "dirty_derivative".into()),
            ("observer.bandwidth", 200.0.into()),
        ])
        .unwrap();
    s.with_value("seed", (seed as i64).into()).unwrap()
}

#[test]
fn the_same_seed_gives_the_same_run_bit_for_bit() {
    let a = run_scenario(&noisy_scenario(7)).unwrap();
    let b = run_scenario(&noisy_scenario(7)).unwrap();
    assert_eq!(a.log, b.log);
    let c = run_scenario(&noisy_scenario(8)).unwrap();
    assert_ne!(a.log.get("q_meas").unwrap(), c.log.get("q_meas").unwrap(), "another seed, other noise");
    // measured positions are quantised to the encoder grid plus noise
    let qm = a.log.get("q_meas").unwrap();
    let q = a.log.get("q").unwrap();
    let d = max_abs_diff(&qm.data, &q.data);
    assert!(d > 0.0 && d < 1e-3, "{d}");
    // a batch over threads gives the same runs as one by one, in order
    let batch = run_batch(&[noisy_scenario(7), noisy_scenario(8), noisy_scenario(7)]);
    assert_eq!(batch[0].as_ref().unwrap().log, a.log);
    assert_eq!(batch[1].as_ref().unwrap().log, c.log);
    assert_eq!(batch[2].as_ref().unwrap().log, a.log);
}

#[test]
fn a_payload_change_switches_the_plant_and_the_true_parameters() {
    let text = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/kco89.toml")).unwrap();
    let base = Scenario::from_toml_str(&text, Path::new(".")).unwrap().with_value("duration", 3.0.into()).unwrap();
    let after = [0.2, 0.06, 0.035, 0.025];
    let s = base.with_value("plant.payload", toml::Value::Table(toml::toml! { time = 1.5 parameters = [0.2, 0.06, 0.035, 0.025] })).unwrap();
    let run = run_scenario(&s).unwrap();
    assert_eq!(run.info.theta_true_final.as_deref(), Some(after.as_slice()));
    // the plain run in the engine, the path the payload run takes (run_scenario would take the
    // lane code, whose fused arithmetic agrees with the engine to 1e-12, not bit for bit)
    let plain = run_in_engine(&base).unwrap();
    let k = 1600; // t = 1.6 s
    let e = |r: &adaptarm_sim::Run| (r.log.get("q").unwrap().row(k)[0] - r.log.get("q_ref").unwrap().row(k)[0]).abs();
    let q_before: Vec<f64> = (0..1500).map(|k| run.log.get("q").unwrap().row(k)[0]).collect();
    let q_plain: Vec<f64> = (0..1500).map(|k| plain.log.get("q").unwrap().row(k)[0]).collect();
    assert_eq!(q_before, q_plain, "identical before the change");
    assert!(run.log.get("tau").unwrap().row(k) != plain.log.get("tau").unwrap().row(k));
    assert!(e(&run) < 1e-2, "still tracks after the change");
    // the certificate does not promise anything with a payload change
    let c = run.certificate.unwrap();
    assert!(!c.h1_passive.unwrap().applicable);
}

#[test]
fn friction_disturbance_and_saturation_act_on_the_plant_only() {
    let text = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/kco89.toml")).unwrap();
    let base = Scenario::from_toml_str(&text, Path::new(".")).unwrap();
    let s = base.with_value("actuator.saturation", 2.0.into()).unwrap();
    let run = run_scenario(&s).unwrap();
    let tau = &run.log.get("tau").unwrap().data;
    let cmd = &run.log.get("tau_cmd").unwrap().data;
    assert!(tau.iter().all(|t| t.abs() <= 2.0));
    assert!(cmd.iter().any(|t| t.abs() > 2.0), "the command exceeded the limit somewhere");
    let s = base.with_value("plant.viscous", 0.05.into()).unwrap().with_value("plant.coulomb", 0.02.into()).unwrap();
    let s = s.with_value("plant.disturbance", toml::Value::Table(toml::toml! { amplitude = 0.05 frequency = 2.0 })).unwrap();
    let with = run_scenario(&s).unwrap();
    let plain = run_scenario(&base).unwrap();
    let d = max_abs_diff(&with.log.get("q").unwrap().data, &plain.log.get("q").unwrap().data);
    assert!(d > 1e-5 && d < 0.1, "friction and disturbance move the arm a little: {d}");
    assert!(!with.certificate.unwrap().h2_output_strictly_passive.unwrap().applicable);
}

#[test]
fn finite_differences_start_at_zero_and_estimate_the_velocity() {
    let text = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/kco89.toml")).unwrap();
    let s = Scenario::from_toml_str(&text, Path::new(".")).unwrap();
    let s = s
        .with_values(&[
            ("sampling.mode", "sampled".into()),
            ("observer.kind", "finite_difference".into()),
            ("trajectory.kind", "quintic".into()),
            ("trajectory.start", toml::Value::Array(vec![0.0.into(), 1.745.into()])),
            ("trajectory.goal", toml::Value::Array(vec![1.0.into(), 1.745.into()])),
            ("trajectory.t0", 0.1.into()),
            ("trajectory.t1", 0.6.into()),
        ])
        .unwrap();
    let run = run_scenario(&s).unwrap();
    let qd_hat = run.log.get("qd_hat").unwrap();
    assert_eq!(qd_hat.row(0), &[0.0, 0.0]);
    let m = run.metrics.unwrap();
    assert!(m.velocity_estimation_peak_after[0] > 0.0 && m.velocity_estimation_peak_after[0] < 0.1, "{m:?}");
    assert_eq!(run.info.velocity_source, "finite_difference");
}

/// A plant that integrates itself (as an outside engine does): explicit Euler with 50 sub-steps
/// on the KCO89 arm.
#[derive(Debug)]
struct SelfStepping {
    arm: ArmPlant,
}

impl adaptarm_sim::Plant for SelfStepping {
    fn name(&self) -> &str {
        "self_stepping"
    }
    fn nq(&self) -> usize {
        2
    }
    fn nv(&self) -> usize {
        2
    }
    fn nu(&self) -> usize {
        2
    }
    fn joint_names(&self) -> Vec<String> {
        self.arm.joint_names()
    }
    fn check(&self) -> Result<(), SimError> {
        self.arm.check()
    }
    fn derivative(&mut self, t: f64, x: &[f64], u: &[f64], dx: &mut [f64]) -> Result<(), adaptarm_sim::StepError> {
        self.arm.derivative(t, x, u, dx)
    }
    fn steps_itself(&self) -> bool {
        true
    }
    fn step(&mut self, t0: f64, t1: f64, u: &[f64], x: &mut [f64]) -> Result<(), adaptarm_sim::StepError> {
        let h = (t1 - t0) / 50.0;
        let mut dx = [0.0; 4];
        for j in 0..50 {
            self.arm.derivative(t0 + j as f64 * h, x, u, &mut dx)?;
            for i in 0..4 {
                x[i] += h * dx[i];
            }
        }
        Ok(())
    }
    fn unmodelled_effects(&self) -> Vec<String> {
        Vec::new()
    }
    fn true_parameters(&self, segment: usize, p: usize) -> Option<Vec<f64>> {
        self.arm.true_parameters(segment, p)
    }
    fn mass_matrix(&mut self, x: &[f64], h: &mut nalgebra::DMatrix<f64>) -> Result<bool, adaptarm_sim::StepError> {
        self.arm.mass_matrix(x, h)
    }
}

#[test]
fn a_plant_that_integrates_itself_is_stepped_once_per_period() {
    let mut cl = common::kco89_loop();
    cl.plant = Box::new(SelfStepping { arm: ArmPlant::new(Arc::new(Kco89Arm::paper())) });
    // continuous time needs a plant the engine integrates
    let mut continuous = common::kco89_loop();
    continuous.plant = Box::new(SelfStepping { arm: ArmPlant::new(Arc::new(Kco89Arm::paper())) });
    let e = continuous.run().unwrap_err();
    assert!(e.to_string().contains("integrates itself"), "{e}");
    cl.settings.mode = Mode::Sampled;
    let own = cl.run().unwrap();
    let mut reference = common::kco89_loop();
    reference.settings.mode = Mode::Sampled;
    let rk4 = reference.run().unwrap();
    assert_eq!(own.info.control_steps, 2000);
    assert_eq!(own.info.evaluations, 2000, "one step call per period");
    // explicit Euler at 20 us against RK4 at 1 ms: the same motion to the Euler error
    let d = max_abs_diff(&own.log.get("q").unwrap().data, &rk4.log.get("q").unwrap().data);
    assert!(d < 1e-4 && d > 0.0, "{d:e}");
    assert!(own.certificate.is_some(), "the monitors use the plant's mass matrix");
}
