//! The closed loop of the reference case ZA91-coop (SPEC.md section 3): two planar 3-link arms
//! carrying a bar on a circle with a tilt, arm and bar estimates 40 % off, the project's
//! cooperative adaptive controller on the cooperative plant.

use std::sync::Arc;

use adaptarm_control::cooperative::{
    ArmKinematics, CircleTilt, CooperativeArm, CooperativeController, CooperativeObject, CooperativeParts, ReferenceVariant, RigidObject, TaskSpace,
};
use adaptarm_control::{AdaptationLaw, Gradient};
use adaptarm_dynamics::Dynamics;
use adaptarm_sim::cooperative::za91_coop;
use adaptarm_sim::{CooperativePlant, CooperativePlantParts, Integrator, Mode, MonitorConfig, Run, Settings, Simulation};
use nalgebra::{DMatrix, Vector3};

const GAMMA_ARM: f64 = 2.0;
const GAMMA_OBJECT: f64 = 2.0;
const SQUEEZE: f64 = 5.0;
/// RK4 at 2 ms (the debug build is slow; `adaptarm reproduce zribi1991` runs the 20 s at 1 ms).
const PERIOD: f64 = 2e-3;
/// 10 s of convergence and 2 s of the claims (a full revolution of the circle is 4 s).
const DURATION: f64 = 12.0;

struct Case {
    run: Run,
    true_arms: Vec<Arc<adaptarm_dynamics::Model>>,
    bar: Vec<f64>,
}

fn simulate(reference: ReferenceVariant, duration: f64) -> Case {
    simulate_with(reference, duration, 0.0, Mode::Continuous)
}

fn simulate_with(reference: ReferenceVariant, duration: f64, force_integral: f64, mode: Mode) -> Case {
    let (arms, bar, start, seeds) = za91_coop().unwrap();
    let g = Vector3::new(0.0, -9.81, 0.0);
    let space = TaskSpace::Planar;
    let mut ctrl_arms = Vec::new();
    for (a, seed) in arms.iter().zip(&seeds) {
        let model: Arc<dyn Dynamics> = a.model.clone();
        let p = model.num_parameters();
        let theta0: Vec<f64> = model.parameters().iter().map(|v| 1.4 * v).collect();
        let law: Box<dyn AdaptationLaw> = Box::new(Gradient::diagonal(&vec![GAMMA_ARM; p]).unwrap());
        ctrl_arms.push(CooperativeArm {
            name: a.name.clone(),
            model,
            kinematics: ArmKinematics::new(a.model.clone(), a.frame, a.base, space).unwrap(),
            grasp: a.grasp,
            kd: vec![8.0; 3],
            lambda: vec![10.0; 3],
            law: Some(law),
            theta0: Some(theta0),
            posture: seed.clone(),
            null_space_gain: 0.0,
        });
    }
    let object = CooperativeObject {
        model: RigidObject::new(space, g),
        theta0: bar.iter().map(|v| 1.4 * v).collect(),
        law: Some(Box::new(Gradient::diagonal(&[GAMMA_OBJECT; 4]).unwrap())),
        lambda: vec![10.0; 3],
        kd: vec![30.0, 30.0, 3.0],
    };
    let trajectory = Arc::new(CircleTilt::new(start, Vector3::z(), 0.06, -std::f64::consts::FRAC_PI_2, 4.0, 1.0, 0.15, Vector3::z()).unwrap());
    let controller = CooperativeController::new(CooperativeParts {
        space,
        arms: ctrl_arms,
        object,
        trajectory,
        reference,
        load_shares: vec![1.0, 1.0],
        moment_scale: 0.2,
        squeeze: SQUEEZE,
        internal_force_gain: 0.0,
        internal_force_integral_gain: force_integral,
        damping: 0.0,
    })
    .unwrap();
    let true_arms = arms.iter().map(|a| a.model.clone()).collect();
    let plant = CooperativePlant::new(CooperativePlantParts {
        space,
        arms,
        object_parameters: bar.clone(),
        gravity: g,
        baumgarte: 20.0,
        load_shares: vec![1.0, 1.0],
        moment_scale: 0.2,
        disturbance: None,
    })
    .unwrap();
    let sim = Simulation {
        name: "za91-coop".into(),
        plant: Box::new(plant),
        controller: Box::new(controller),
        position_sensor: Default::default(),
        velocity_sensor: Default::default(),
        monitors: MonitorConfig { enabled: false, ..Default::default() },
        settings: Settings { duration, mode, period: PERIOD, integrator: Integrator::Rk4 { substeps: 1 }, decimation: 1, ..Default::default() },
        initial_q: None,
        initial_qd: None,
        theta_true: None,
        progress: None,
    };
    Case { run: sim.run().unwrap(), true_arms, bar }
}

/// `V = sum s_i^T H_i s_i / 2 + s_o^T M_o s_o / 2 + a~^T Gamma^-1 a~ / 2` at every logged row,
/// from the logged signals and the true models.
fn lyapunov(case: &Case) -> Vec<f64> {
    let log = &case.run.log;
    let (q, s_arms, s_o, pose, theta) = (log.get("q").unwrap(), log.get("s_arms").unwrap(), log.get("s_object").unwrap(), log.get("object_pose").unwrap(), log.get("theta_hat").unwrap());
    let object = RigidObject::new(TaskSpace::Planar, Vector3::new(0.0, -9.81, 0.0));
    let mut theta_true: Vec<f64> = case.true_arms.iter().flat_map(|m| Dynamics::parameters(m.as_ref())).collect();
    theta_true.extend_from_slice(&case.bar);
    let p_arms: usize = case.true_arms.iter().map(|m| Dynamics::num_parameters(m.as_ref())).sum();
    let mut h = DMatrix::zeros(3, 3);
    let mut out = Vec::new();
    for k in 0..log.len() {
        let mut v = 0.0;
        for (i, m) in case.true_arms.iter().enumerate() {
            let mut model = (**m).clone();
            model.gravity = Vector3::new(0.0, -9.81, 0.0);
            let mut ws = Dynamics::workspace(&model);
            model.mass_matrix(&mut ws, &q.row(k)[3 * i..3 * i + 3], &mut h).unwrap();
            let s = nalgebra::DVector::from_row_slice(&s_arms.row(k)[3 * i..3 * i + 3]);
            v += 0.5 * (s.transpose() * &h * &s)[(0, 0)];
        }
        let p = pose.row(k);
        let rot = adaptarm_control::cooperative::Pose::planar(p[0], p[1], p[2]).rot;
        let mut mo = [0.0; 9];
        object.mass_matrix(&rot, &case.bar, &mut mo);
        let so = s_o.row(k);
        v += 0.5 * (0..3).map(|r| (0..3).map(|c| so[r] * mo[r * 3 + c] * so[c]).sum::<f64>()).sum::<f64>();
        let th = theta.row(k);
        for j in 0..th.len() {
            let gamma = if j < p_arms { GAMMA_ARM } else { GAMMA_OBJECT };
            v += 0.5 * (th[j] - theta_true[j]).powi(2) / gamma;
        }
        out.push(v);
    }
    out
}

fn after(run: &Run, name: &str, t0: f64, cols: std::ops::Range<usize>) -> f64 {
    let s = run.log.get(name).unwrap();
    let t = run.log.t();
    (0..s.rows()).filter(|&k| t[k] >= t0).flat_map(|k| s.row(k)[cols.clone()].to_vec()).fold(0.0f64, |m, v| m.max(v.abs()))
}

/// `V + D - X` at every row (`D` the logged dissipation, `X` the trapezoidal integral of the
/// joint variant's extra term `sum_i (G_i^T nu_r - J_i q'_ir)^T (F_id - F_i)`), and `X` itself.
fn balance(case: &Case) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let v = lyapunov(case);
    let log = &case.run.log;
    let d = log.get("dissipation").unwrap().column(0);
    let (mis, fd, f) = (log.get("reference_mismatch").unwrap(), log.get("wrench_desired").unwrap(), log.get("contact_wrench").unwrap());
    let t = log.t();
    let rate = |k: usize| -> f64 { (0..6).map(|j| mis.row(k)[j] * (fd.row(k)[j] - f.row(k)[j])).sum() };
    let mut x = vec![0.0];
    for k in 1..log.len() {
        x.push(x[k - 1] + 0.5 * (t[k] - t[k - 1]) * (rate(k) + rate(k - 1)));
    }
    let w: Vec<f64> = (0..log.len()).map(|k| v[k] + d[k] - x[k]).collect();
    (v, w, x)
}

fn check_tracking_and_squeeze(run: &Run) -> f64 {
    let pos = after(run, "object_pose_error", 10.0, 0..2);
    let ang = after(run, "object_pose_error", 10.0, 2..3);
    let first = after(run, "object_pose_error", 0.0, 0..2);
    let residual = after(run, "grasp_residual", 0.0, 0..2);
    println!("pose error after 10 s: {pos:.3e} m, {ang:.3e} rad (largest over the run {first:.3e} m); grasp residual {residual:.3e}");
    assert!(pos < 1e-3 && ang < 5e-3, "{pos} m, {ang} rad");
    assert!(residual < 1e-9, "grasp residual {residual}");
    let sq = run.log.get("squeeze").unwrap().column(0);
    let t = run.log.t();
    let sq_err = sq.iter().zip(t).filter(|(_, &tk)| tk >= 10.0).map(|(s, _)| (s - SQUEEZE).abs()).fold(0.0, f64::max);
    println!("squeeze after 10 s within {sq_err:.3e} N of its set point {SQUEEZE} N");
    let tau = after(run, "tau", 0.0, 0..6);
    println!("largest torque {tau:.3} N m");
    sq_err
}

#[test]
fn consistent_references_track_the_bar_with_a_non_increasing_lyapunov_function() {
    let case = simulate(ReferenceVariant::Consistent, DURATION);
    let sq_err = check_tracking_and_squeeze(&case.run);
    // without the internal-force loop the arms' parameter errors load the grasps: the squeeze is
    // off its set point (the next test closes the loop)
    assert!(sq_err > 0.05 * SQUEEZE, "{sq_err}");
    // the references are consistent: no extra term
    let mis = after(&case.run, "reference_mismatch", 0.0, 0..6);
    assert!(mis < 1e-12, "G^T nu_r - J q'_r = {mis}");
    // V' = -s^T K s - s_o^T K_o s_o: V + D constant, V non-increasing
    let (v, w, _) = balance(&case);
    let w0 = w[0];
    let worst = w.iter().map(|wk| (wk - w0).abs()).fold(0.0, f64::max);
    let rise = v.windows(2).map(|p| p[1] - p[0]).fold(f64::NEG_INFINITY, f64::max);
    let d = case.run.log.get("dissipation").unwrap().column(0);
    println!("V(0) = {w0:.6}, V(end) = {:.6}, D(end) = {:.6}, max |V + D - V(0)| = {worst:.3e}, largest change of V per row {rise:.3e}", v[v.len() - 1], d[d.len() - 1]);
    assert!(worst < 1e-6 * w0, "V + D drifts by {worst} (V(0) = {w0})");
    assert!(rise < 1e-9 * w0, "V rises by {rise}");
    assert!(d[d.len() - 1] > 1e-3 * w0);
}

#[test]
fn joint_references_track_the_bar_and_their_extra_term_closes_the_balance() {
    let case = simulate(ReferenceVariant::Joint { clik_gain: 20.0 }, DURATION);
    check_tracking_and_squeeze(&case.run);
    let (v, w, x) = balance(&case);
    let w0 = w[0];
    let worst = w.iter().map(|wk| (wk - w0).abs()).fold(0.0, f64::max);
    let mis = after(&case.run, "reference_mismatch", 0.0, 0..6);
    let x_abs = x.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    println!(
        "joint variant: V(0) = {w0:.6}, V(end) = {:.6}, extra term's integral X(end) = {:.3e} (largest |X| {x_abs:.3e}), largest mismatch {mis:.3e}, max |V + D - X - V(0)| = {worst:.3e}",
        v[v.len() - 1],
        x[x.len() - 1]
    );
    // the mismatch is really there, and V' = -s^T K s - s_o^T K_o s_o + extra accounts for V
    assert!(mis > 1e-6);
    assert!(worst < 1e-5 * w0 + 1e-3 * x_abs, "V + D - X drifts by {worst} (V(0) = {w0}, |X| up to {x_abs})");
}

#[test]
fn the_internal_force_loop_holds_the_squeeze_at_its_set_point() {
    let case = simulate_with(ReferenceVariant::Consistent, DURATION, 50.0, Mode::Sampled);
    let sq_err = check_tracking_and_squeeze(&case.run);
    assert!(sq_err < 0.01 * SQUEEZE, "squeeze off its set point by {sq_err} N");
    // the whole internal wrench (not only its squeeze) at the set point
    let (fi, fd) = (case.run.log.get("internal_wrench").unwrap(), case.run.log.get("internal_wrench_desired").unwrap());
    let t = case.run.log.t();
    let worst = (0..fi.rows()).filter(|&k| t[k] >= 10.0).flat_map(|k| (0..6).map(move |j| (fi.row(k)[j] - fd.row(k)[j]).abs())).fold(0.0, f64::max);
    println!("internal wrench after 10 s within {worst:.3e} of the desired one");
    assert!(worst < 0.05, "{worst}");
}
