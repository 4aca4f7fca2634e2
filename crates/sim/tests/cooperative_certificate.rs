//! A cooperative run is a first-class run: its Lyapunov function (with the true arm and object
//! models), its certificate (the balance `V + D - X = V(0)`, `V` non-increasing, the joint
//! variant's extra term, the assumptions a disturbance breaks), its metrics (checked against a
//! hand computation from the logged arrays) and its wrench arrays' shape, on short ZA91-coop runs
//! and a short two-Panda run.

use std::path::Path;

use adaptarm_sim::cooperative_lyapunov::integrate_with_error;
use adaptarm_sim::{CooperativeScenario, Run};

fn za91_text() -> String {
    std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("../../python/adaptarm/data/za91_coop.toml")).unwrap()
}

/// ZA91-coop for `duration` s at 2 ms (debug builds are slow), every row logged, with `extra`
/// text replacing what it names.
fn za91(duration: f64, changes: &[(&str, &str)]) -> (CooperativeScenario, Run) {
    let mut text = za91_text().replace("duration = 20.0", &format!("duration = {duration}")).replace("decimation = 10", "decimation = 1").replace("period = 0.001", "period = 0.002");
    for (from, to) in changes {
        assert!(text.contains(from), "{from}");
        text = text.replace(from, to);
    }
    let s = CooperativeScenario::from_toml_str(&text, Path::new(".")).unwrap();
    let run = s.run().unwrap();
    (s, run)
}

fn column(run: &Run, name: &str) -> Vec<f64> {
    run.log.get(name).unwrap_or_else(|| panic!("no array {name}")).column(0)
}

#[test]
fn the_consistent_variant_keeps_v_plus_dissipation_at_v0_and_its_certificate_says_so() {
    let (s, run) = za91(1.0, &[]);
    let v = column(&run, "lyapunov");
    let d = column(&run, "dissipation");
    let worst = (0..v.len()).map(|k| (v[k] + d[k] - v[0]).abs()).fold(0.0, f64::max);
    let rise = v.windows(2).map(|w| w[1] - w[0]).fold(f64::NEG_INFINITY, f64::max);
    println!("V(0) = {:.6}, D(end) = {:.6}, max |V + D - V(0)| = {worst:.3e} ({:.1e} of V(0)), largest rise {rise:.3e}", v[0], d[d.len() - 1], worst / v[0]);
    assert!(worst < 1e-6 * v[0], "{worst}");
    assert!(d[d.len() - 1] > 1e-3 * v[0], "the run dissipates");
    assert!(rise <= 1e-6 * v[0]);
    let c = run.certificate.as_ref().expect("a certificate");
    assert!(c.assumptions_not_met.is_empty(), "{:?}", c.assumptions_not_met);
    let balance = c.lyapunov_balance.as_ref().unwrap();
    assert!(balance.applicable && balance.held, "{}", c.text);
    // its margin is the balance's measured deviation (X is zero for consistent references)
    assert!((-balance.worst_margin - worst).abs() <= 1e-9 * v[0], "{} {worst}", balance.worst_margin);
    assert!(c.extra_term_integral.unwrap().abs() < 1e-10);
    let mono = c.lyapunov_nonincreasing.as_ref().unwrap();
    assert!(mono.applicable && mono.held);
    // beta1 + beta2 is V(0)
    assert!((c.beta1.unwrap() + c.beta2 - v[0]).abs() < 1e-12 * v[0]);
    println!("{}", c.text);
    // the true parameters are the run's, and a wrong one breaks the balance (the check can fail)
    assert_eq!(run.info.theta_true.as_ref().unwrap().len(), 64);
    let mut wrong = s.clone();
    wrong.object_parameters[0] *= 1.05;
    let c_wrong = wrong.lyapunov().unwrap().certify(&run, None, &[]).unwrap();
    assert!(!c_wrong.lyapunov_balance.as_ref().unwrap().held, "{}", c_wrong.text);
}

#[test]
fn the_joint_variant_closes_its_balance_with_the_extra_term() {
    let (_, run) = za91(1.0, &[("reference = \"consistent\"", "reference = \"joint\"\nclik_gain = 20.0")]);
    let c = run.certificate.as_ref().unwrap();
    let (v, d) = (column(&run, "lyapunov"), column(&run, "dissipation"));
    // X by hand: trapezoids of sum_i m_i^T (F_id - F_i)
    let (mis, fd, f) = (run.log.get("reference_mismatch").unwrap(), run.log.get("wrench_desired").unwrap(), run.log.get("contact_wrench").unwrap());
    let t = run.log.t();
    let rate: Vec<f64> = (0..t.len()).map(|k| (0..6).map(|j| mis.row(k)[j] * (fd.row(k)[j] - f.row(k)[j])).sum()).collect();
    let mut x = vec![0.0; t.len()];
    for k in 1..t.len() {
        x[k] = x[k - 1] + 0.5 * (t[k] - t[k - 1]) * (rate[k] + rate[k - 1]);
    }
    let x_end = x[x.len() - 1];
    assert!((c.extra_term_integral.unwrap() - x_end).abs() <= 1e-12 * x_end.abs().max(1e-12));
    let x_abs = x.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let worst = (0..v.len()).map(|k| (v[k] + d[k] - x[k] - v[0]).abs()).fold(0.0, f64::max);
    let without = (0..v.len()).map(|k| (v[k] + d[k] - v[0]).abs()).fold(0.0, f64::max);
    println!("joint: X(end) = {x_end:.3e}, largest |X| {x_abs:.3e}; max |V + D - X - V(0)| = {worst:.3e}, without X {without:.3e}\n{}", c.text);
    let balance = c.lyapunov_balance.as_ref().unwrap();
    assert!(balance.applicable && balance.held, "{}", c.text);
    // the extra term is really there: without it the balance would be off by more than its slack
    assert!(x_abs > 10.0 * balance.tolerance && without > balance.tolerance, "{x_abs} {without} {}", balance.tolerance);
    // V need not decrease for joint references: not promised
    assert!(!c.lyapunov_nonincreasing.as_ref().unwrap().applicable);
}

#[test]
fn a_disturbance_or_switching_sigma_is_named_in_the_certificate() {
    let (_, run) = za91(0.4, &[("[plant]", "[disturbance]\nconstant = 0.5\n\n[plant]")]);
    let c = run.certificate.as_ref().unwrap();
    println!("{}", c.text);
    assert_eq!(c.assumptions_not_met, ["a torque disturbance"]);
    let balance = c.lyapunov_balance.as_ref().unwrap();
    assert!(!balance.applicable && !c.lyapunov_nonincreasing.as_ref().unwrap().applicable);
    assert!(c.text.contains("Not promised for this run") && c.text.contains("a torque disturbance"));
    // the disturbance's work shows in the balance
    assert!(!balance.held, "{}", c.text);
    // switching sigma with M0 above the true parameters: V + D <= V(0), still promised
    let (_, run) = za91(0.4, &[("kind = \"gradient\"", "kind = \"gradient\"\nrobust = \"switching_sigma\"\nsigma0 = 0.5\nm0 = 1.05")]);
    let c = run.certificate.as_ref().unwrap();
    let balance = c.lyapunov_balance.as_ref().unwrap();
    assert!(c.assumptions_not_met.is_empty() && balance.applicable && balance.held && balance.statement.contains("<= V(0)"), "{}", c.text);
    // ... and with M0 below them the certificate says which law
    let (_, run) = za91(0.2, &[("kind = \"gradient\"", "kind = \"gradient\"\nrobust = \"switching_sigma\"\nsigma0 = 0.5\nm0 = 0.5")]);
    let c = run.certificate.as_ref().unwrap();
    assert_eq!(c.assumptions_not_met.len(), 3, "{:?}", c.assumptions_not_met);
    assert!(c.assumptions_not_met[0].starts_with("switching sigma of arm1 with M0"), "{:?}", c.assumptions_not_met);
    // fixed estimates 40 % off: V' gains s^T Y a~, nothing is promised
    let (_, run) = za91(0.2, &[("kind = \"gradient\"", "kind = \"none\"")]);
    let c = run.certificate.as_ref().unwrap();
    assert!(c.assumptions_not_met.len() == 1 && c.assumptions_not_met[0].starts_with("fixed estimates with errors"), "{:?}", c.assumptions_not_met);
    assert!(c.beta1.is_none() && !c.lyapunov_balance.as_ref().unwrap().applicable);
}

fn rms(t: &[f64], x: &[f64]) -> f64 {
    let mut acc = 0.0;
    for k in 0..t.len() - 1 {
        acc += 0.5 * (x[k] * x[k] + x[k + 1] * x[k + 1]) * (t[k + 1] - t[k]);
    }
    (acc / (t[t.len() - 1] - t[0])).sqrt()
}

#[test]
fn the_metrics_are_those_of_the_logged_arrays_and_the_wrenches_have_the_arms_shape() {
    let (_, run) = za91(0.4, &[("decimation = 1", "decimation = 1\nmetrics_after = 0.2")]);
    let m = run.cooperative_metrics.as_ref().expect("cooperative metrics");
    assert!(run.metrics.is_none());
    let t = run.log.t();
    let rows = t.len();
    let (pose, pose_d) = (run.log.get("object_pose").unwrap(), run.log.get("object_pose_ref").unwrap());
    let pos: Vec<f64> = (0..rows).map(|k| ((pose.row(k)[0] - pose_d.row(k)[0]).powi(2) + (pose.row(k)[1] - pose_d.row(k)[1]).powi(2)).sqrt()).collect();
    let ang: Vec<f64> = (0..rows).map(|k| (pose.row(k)[2] - pose_d.row(k)[2]).abs()).collect();
    let after: Vec<usize> = (0..rows).filter(|&k| t[k] >= 0.2).collect();
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * b.abs().max(1e-300);
    assert!(close(m.object_position_error_final.unwrap(), pos[rows - 1]));
    assert!(close(m.object_position_error_rms.unwrap(), rms(t, &pos)));
    assert!(close(m.object_position_error_max_after.unwrap(), after.iter().map(|&k| pos[k]).fold(0.0, f64::max)));
    assert!((m.object_orientation_error_final.unwrap() - ang[rows - 1]).abs() < 1e-15);
    assert!(close(m.object_orientation_error_rms.unwrap(), rms(t, &ang)));
    // the internal force rows (f_x, f_y of each arm) against their set point
    let (fi, fd) = (run.log.get("internal_wrench").unwrap(), run.log.get("internal_wrench_desired").unwrap());
    let ef: Vec<f64> = (0..rows).map(|k| [0, 1, 3, 4].iter().map(|&j| (fi.row(k)[j] - fd.row(k)[j]).powi(2)).sum::<f64>().sqrt()).collect();
    let em: Vec<f64> = (0..rows).map(|k| [2, 5].iter().map(|&j| (fi.row(k)[j] - fd.row(k)[j]).powi(2)).sum::<f64>().sqrt()).collect();
    assert!(close(m.internal_force_error_rms.unwrap(), rms(t, &ef)));
    assert!(close(m.internal_force_error_max_after.unwrap(), after.iter().map(|&k| ef[k]).fold(0.0, f64::max)));
    assert!(close(m.internal_moment_error_rms.unwrap(), rms(t, &em)));
    let res = run.log.get("grasp_residual").unwrap();
    assert_eq!(m.grasp_residual_max, res.data.iter().fold(0.0, |a: f64, b| a.max(*b)));
    // torques per arm
    let tau = run.log.get("tau").unwrap();
    assert_eq!(m.arms, ["arm1", "arm2"]);
    let arm2_peak = (0..rows).flat_map(|k| tau.row(k)[3..6].to_vec()).fold(0.0, |a: f64, b| a.max(b.abs()));
    assert_eq!(m.arm_torque_peak[1], arm2_peak);
    let arm1_norm: Vec<f64> = (0..rows).map(|k| tau.row(k)[..3].iter().map(|x| x * x).sum::<f64>().sqrt()).collect();
    assert!(close(m.arm_torque_rms[0], rms(t, &arm1_norm)));
    // parameter errors against the true parameters: 40 % off at the start, still close to it
    let theta = run.info.theta_true.as_ref().unwrap();
    let last = run.log.get("theta_hat").unwrap().last().unwrap();
    let rel = |r: std::ops::Range<usize>| r.clone().map(|j| (last[j] - theta[j]).powi(2)).sum::<f64>().sqrt() / r.map(|j| theta[j].powi(2)).sum::<f64>().sqrt();
    assert!(close(m.arm_parameter_error_relative.as_ref().unwrap()[1], rel(30..60)));
    assert!(close(m.object_parameter_error_relative.unwrap(), rel(60..64)));
    assert!(m.object_parameter_error_relative.unwrap() > 0.2 && m.object_parameter_error_relative.unwrap() < 0.45);
    assert_eq!(m.estimate_norm_max.len(), 3);
    assert!(m.energy_drift.is_none());
    println!("{m:#?}");
    // the wrenches are (N, arms, 3)
    for name in ["contact_wrench", "internal_wrench", "wrench_desired", "internal_wrench_desired", "reference_mismatch"] {
        assert_eq!(run.info.array_shapes.get(name), Some(&vec![2, 3]), "{name}");
    }
    let saved = adaptarm_sim::npz::run_to_npz(&run, None).unwrap();
    let arrays = adaptarm_sim::read_npz(&saved).unwrap();
    let cw = arrays.iter().find(|a| a.name == "contact_wrench").unwrap();
    assert_eq!(cw.shape, [rows, 2, 3]);
}

#[test]
fn zero_torque_keeps_the_energy_and_its_drift_is_a_metric() {
    let (_, run) = za91(0.2, &[("kind = \"za91\"", "kind = \"none\"")]);
    let e = column(&run, "energy");
    let drift = e.iter().map(|x| (x - e[0]).abs()).fold(0.0, f64::max);
    let m = run.cooperative_metrics.as_ref().unwrap();
    assert_eq!(m.energy_drift, Some(drift));
    assert!(m.object_position_error_rms.is_none() && m.parameter_error.is_none());
    let c = run.certificate.as_ref().unwrap();
    let balance = c.lyapunov_balance.as_ref().unwrap();
    println!("{}\nenergy drift {drift:.3e} J", c.text);
    assert!(balance.applicable && balance.held, "{}", c.text);
    assert!(run.log.get("lyapunov").is_none());
}

#[test]
fn a_two_panda_run_has_its_lyapunov_balance_in_space() {
    let Some(urdf) = adaptarm_testkit::panda_urdf() else {
        eprintln!("example-robot-data not installed: skipped");
        return;
    };
    let box_ = 0.3;
    let ready = [0.0, -0.3, 0.0, -2.0, 0.0, 1.9, 0.785, 0.02, 0.02];
    let mut arms = String::new();
    for (i, (y, roll)) in [(-0.55, -std::f64::consts::FRAC_PI_2), (0.55, std::f64::consts::FRAC_PI_2)].iter().enumerate() {
        let side = if i == 0 { -1.0 } else { 1.0 };
        let mut posture = ready;
        posture[0] = side * -0.5;
        arms += &format!(
            "[[arms]]\nname = \"panda{}\"\nkind = \"urdf\"\nurdf = \"{}\"\nframe = \"panda_hand\"\nbase = [0.0, {y}, 0.0, 0.0, 0.0, 0.0]\ngrasp = [0.0, {}, 0.0, {roll}, 0.0, 0.0]\nposture = {posture:?}\nkd = 30.0\nestimate_scale = 1.2\ngamma = 0.2\nnull_space_gain = 2.0\n\n",
            i + 1,
            urdf.display(),
            side * box_ / 2.0
        );
    }
    let inertia = 1.2 * box_ * box_ / 6.0;
    let text = format!(
        "duration = 0.06\nspace = \"spatial\"\ngravity = [0.0, 0.0, -9.81]\n\n{arms}[object]\nmass = 1.2\ninertia = [{inertia}, {inertia}, {inertia}]\nlambda = 15.0\nkd = [150.0, 150.0, 150.0, 15.0, 15.0, 15.0]\nestimate_scale = 1.2\ngamma = 0.2\n\n[object.trajectory]\nkind = \"waypoints\"\nstart = [0.45, 0.0, 0.4, 0.0, 0.0, 0.0]\nstart_time = 0.0\ntimes = [0.5]\nposes = [[0.45, 0.0, 0.45, 0.0, 0.0, 0.2]]\n\n[controller]\nkind = \"za91\"\n\n[load]\nsqueeze = 10.0\nmoment_scale = 0.15\n\n[sampling]\nperiod = 0.001\nsubsteps = 4\n"
    );
    let s = CooperativeScenario::from_toml_str(&text, Path::new(".")).unwrap();
    let run = s.run().unwrap();
    let c = run.certificate.as_ref().unwrap();
    let (v, d) = (column(&run, "lyapunov"), column(&run, "dissipation"));
    let worst = (0..v.len()).map(|k| (v[k] + d[k] - v[0]).abs()).fold(0.0, f64::max);
    println!("two Pandas: V(0) = {:.6}, D(end) = {:.3e}, max |V + D - V(0)| = {worst:.3e}\n{}", v[0], d[d.len() - 1], c.text);
    let balance = c.lyapunov_balance.as_ref().unwrap();
    assert!(balance.applicable && balance.held && worst < 1e-6 * v[0], "{}", c.text);
    assert!(c.lyapunov_nonincreasing.as_ref().unwrap().held);
    assert_eq!(run.info.array_shapes.get("contact_wrench"), Some(&vec![2, 6]));
    let m = run.cooperative_metrics.as_ref().unwrap();
    assert_eq!(m.arms, ["panda1", "panda2"]);
    assert!(m.object_orientation_error_rms.unwrap() >= 0.0 && m.grasp_residual_max < 1e-9);
    // the quadrature helper is what the certificate used for X
    let (x, _) = integrate_with_error(run.log.t(), &adaptarm_sim::cooperative_lyapunov::extra_term_rate(&run).unwrap());
    assert_eq!(c.extra_term_integral, x.last().copied());
}
