//! The PT01 reference case (SPEC.md section 4, PT01-exp) and position-only feedback in the
//! closed loop: the paper's figures as targets from both initial estimates, the passivity-based
//! comparison at 4 ms and 2 ms, the regressor on the desired motion, the observer's transient
//! bound (and what the bounded error buys), and the encoder-noise comparison of the observers.

use std::path::Path;

use adaptarm_control::{Observer, ObserverInputs, Pt01Controller, Trajectory};
use adaptarm_dynamics::{Dynamics, Pt01Arm};
use adaptarm_sim::VelocitySource;
use adaptarm_sim::{build_loop, run_scenario, Run, Scenario};

const TRUE_P: [f64; 3] = [3.5, 0.3, 0.45];
const L1: f64 = 150.0;
const L2: f64 = 5625.0;
const QUANTUM: f64 = std::f64::consts::TAU / 65536.0;

fn scenario(file: &str) -> Scenario {
    Scenario::from_file(Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios").join(file)).unwrap()
}

fn pt01() -> Scenario {
    scenario("pt01.toml")
}

fn with(s: &Scenario, changes: &[(&str, toml::Value)]) -> Scenario {
    s.with_values(changes).unwrap()
}

fn list(v: &[f64]) -> toml::Value {
    toml::Value::Array(v.iter().map(|x| (*x).into()).collect())
}

/// Peak of `|x_i(k)|` over the rows with `t > after`, per joint.
fn peak_after(run: &Run, after: f64, x: impl Fn(usize, usize) -> f64) -> Vec<f64> {
    let t = run.log.t();
    let n = run.log.get("q").unwrap().width;
    (0..n).map(|i| (0..t.len()).filter(|&k| t[k] > after).map(|k| x(k, i).abs()).fold(0.0, f64::max)).collect()
}

fn position_error(run: &Run) -> impl Fn(usize, usize) -> f64 + '_ {
    let (q, r) = (run.log.get("q").unwrap(), run.log.get("q_ref").unwrap());
    move |k, i| q.row(k)[i] - r.row(k)[i]
}

fn estimation_error(run: &Run) -> impl Fn(usize, usize) -> f64 + '_ {
    let (h, qd) = (run.log.get("qd_hat").unwrap(), run.log.get("qd").unwrap());
    move |k, i| h.row(k)[i] - qd.row(k)[i]
}

#[test]
fn pt01_meets_the_papers_figures_from_both_initial_estimates() {
    for theta0 in [[1.5, 0.01, 0.3], [6.0, 0.5, 0.6]] {
        let s = with(&pt01(), &[("initial.theta_hat", list(&theta0))]);
        let run = run_scenario(&s).unwrap();
        assert_eq!(run.info.controller, "pt01");
        assert_eq!(run.info.velocity_source, "pt01");
        assert_eq!(run.info.mode, "sampled");
        assert_eq!(run.info.control_steps, 4000, "16 s at 4 ms");
        // the measured positions are on the 16-bit encoder grid
        let qm = run.log.get("q_meas").unwrap();
        assert!(qm.data.iter().all(|y| ((y / QUANTUM) - (y / QUANTUM).round()).abs() < 1e-6));
        // position error after the first cycle: about 0.01 rad (joint 1), 0.015 rad (joint 2)
        let e = peak_after(&run, 2.0, position_error(&run));
        assert!(e[0] <= 0.01 && e[1] <= 0.015, "theta^(0) = {theta0:?}: peak |e| after 2 s = {e:?}");
        // velocity-estimation error within 0.2 rad/s after the initial transient
        let v = peak_after(&run, 0.5, estimation_error(&run));
        assert!(v[0] <= 0.2 && v[1] <= 0.2, "theta^(0) = {theta0:?}: peak |qd_hat - qd| after 0.5 s = {v:?}");
        // the estimates converge close to the true values
        let last = run.log.get("theta_hat").unwrap().last().unwrap().to_vec();
        for j in 0..3 {
            let rel = (last[j] - TRUE_P[j]).abs() / TRUE_P[j];
            assert!(rel <= 0.05, "theta^(0) = {theta0:?}: p{} = {} is {:.1} % off", j + 1, last[j], 100.0 * rel);
        }
        // and they move away from the initial estimate (adaptation is on)
        assert!((last[0] - theta0[0]).abs() > 1.0);
        // qd_hat is the observer's x2^ (the second half of its state), not the true velocity
        let xo = run.log.get("observer_state").unwrap();
        let qh = run.log.get("qd_hat").unwrap();
        for k in [0, 1, 100, 3999] {
            assert_eq!(&xo.row(k)[2..4], qh.row(k));
        }
        assert_ne!(qh.row(100), run.log.get("qd").unwrap().row(100));
    }
}

#[test]
fn the_passivity_based_controller_on_finite_differences_does_better_at_2_ms_than_at_4_ms() {
    let at_4 = run_scenario(&scenario("pt01_passivity.toml")).unwrap();
    let at_2 = run_scenario(&with(&scenario("pt01_passivity.toml"), &[("sampling.period", 0.002.into()), ("sampling.substeps", 2.into())])).unwrap();
    assert_eq!(at_4.info.velocity_source, "finite_difference");
    assert_eq!(at_2.info.control_steps, 8000);
    let e4 = peak_after(&at_4, 0.0, position_error(&at_4));
    let e2 = peak_after(&at_2, 0.0, position_error(&at_2));
    for i in 0..2 {
        assert!(e2[i] < e4[i], "joint {}: peak |e| {} at 2 ms, {} at 4 ms", i + 1, e2[i], e4[i]);
    }
    // similar to PT01's figures at 4 ms: within the same bounds
    assert!(e4[0] <= 0.01 && e4[1] <= 0.015, "{e4:?}");
    // the estimate it used is the one-step difference of the quantised positions
    let (qm, qh) = (at_4.log.get("q_meas").unwrap(), at_4.log.get("qd_hat").unwrap());
    for k in [1, 500, 2000] {
        for i in 0..2 {
            let fd = (qm.row(k)[i] - qm.row(k - 1)[i]) / 0.004;
            assert!((qh.row(k)[i] - fd).abs() < 1e-9);
        }
    }
}

#[test]
fn the_pt01_torque_uses_the_desired_regressor_and_the_observer_velocity() {
    // theta^ fixed (no adaptation) so the torque at each sample is a function of the logged row
    let none = toml::Value::Table(toml::toml! { kind = "none" });
    let s = with(&pt01(), &[("adaptation", none), ("observer.initial_velocity", list(&[0.3, -0.2])), ("duration", 1.0.into()), ("output.metrics_after", 0.5.into())]);
    let run = run_scenario(&s).unwrap();
    let arm = Pt01Arm::paper();
    let mut ws = arm.workspace();
    let theta = [1.5, 0.01, 0.3];
    let ctrl = Pt01Controller::paper();
    let g = |name: &str| run.log.get(name).unwrap();
    let mut y = nalgebra::DMatrix::zeros(2, 3);
    let mut worst: f64 = 0.0;
    for k in [0, 1, 7, 120, 249] {
        let (qm, qh, qr, qdr, qddr) = (g("q_meas").row(k), g("qd_hat").row(k), g("q_ref").row(k), g("qd_ref").row(k), g("qdd_ref").row(k));
        // Y_d = Y(q_d, q'_d, q'_d, q''_d): no measured (or estimated) velocity in the regressor
        arm.regressor(&mut ws, qr, qdr, qdr, qddr, &mut y).unwrap();
        for i in 0..2 {
            let e_a = Pt01Controller::bounded_error(qm[i] - qr[i]);
            let e_t = (qh[i] - qdr[i]) + ctrl.a() * e_a;
            let ff: f64 = (0..3).map(|j| y[(i, j)] * theta[j]).sum();
            let tau = ff - ctrl.k_v()[i] * e_t - ctrl.k_p()[i] * e_a;
            worst = worst.max((tau - g("tau_cmd").row(k)[i]).abs());
        }
    }
    assert!(worst < 1e-9, "tau = Y_d theta^ - K_v e_T^ - K_p e_A reproduced to {worst}");
    // the first estimate is the given initial velocity estimate
    assert_eq!(g("qd_hat").row(0), &[0.3, -0.2]);
}

/// `M^k` for the forward-Euler observer error matrix `M = I + T [[-L1, 1], [-L2, 0]]`.
fn observer_powers(t: f64, count: usize) -> Vec<[[f64; 2]; 2]> {
    let m = [[1.0 - L1 * t, t], [-L2 * t, 1.0]];
    let mut out = Vec::with_capacity(count);
    let mut p = [[1.0, 0.0], [0.0, 1.0]];
    for _ in 0..count {
        out.push(p);
        let mut next = [[0.0; 2]; 2];
        for i in 0..2 {
            for j in 0..2 {
                next[i][j] = m[i][0] * p[0][j] + m[i][1] * p[1][j];
            }
        }
        p = next;
    }
    out
}

/// The transient bound of the sampled PT01 observer (crates/control/src/pt01_observer.rs),
/// sample by sample, for joint `i`: with `u_j = x_d''[j] - (x2[j+1] - x2[j]) / T` (the mean
/// acceleration error over sample j), `d_j = y[j] - x1[j]` (the encoder error) and
/// `r_j = x1[j+1] - x1[j] - T x2[j]` (the plant's motion within the sample),
///
/// ```text
/// e~[k] = M^k e~[0] + sum_{j<k} M^(k-1-j) (T (L1 d_j - r_j / T), T (u_j + L2 d_j))
/// |e~2[k]| <= |[M^k e~[0]]_2| + T sum_j ( |[M^(k-1-j)]_22| |u_j| + |L1 [.]_21 + L2 [.]_22| |d_j| ) + sum_j |[.]_21| |r_j|
/// ```
///
/// Returns the bound per row, the a-priori form
/// `h_k |e~2(0)| + (L1/L2) max |u| + c_d max |d| + c_r max |r| + |[M^k]_21| |d_0|`, and
/// `max |u|`; and checks on the way that the signed sum (the identity) reproduces `e~2[k]`.
fn observer_bound(run: &Run, i: usize, period: f64) -> (Vec<f64>, Vec<f64>, f64) {
    let g = |name: &str| run.log.get(name).unwrap();
    let (q, qd, qm, qddr) = (g("q"), g("qd"), g("q_meas"), g("qdd_ref"));
    let rows = run.log.len();
    let pw = observer_powers(period, rows);
    let u: Vec<f64> = (0..rows - 1).map(|j| qddr.row(j)[i] - (qd.row(j + 1)[i] - qd.row(j)[i]) / period).collect();
    let d: Vec<f64> = (0..rows).map(|j| qm.row(j)[i] - q.row(j)[i]).collect();
    let r: Vec<f64> = (0..rows - 1).map(|j| q.row(j + 1)[i] - q.row(j)[i] - period * qd.row(j)[i]).collect();
    let e0 = [g("observer_state").row(0)[i] - q.row(0)[i], g("qd_hat").row(0)[i] - qd.row(0)[i]];
    let max = |v: &[f64]| v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let (umax, dmax, rmax) = (max(&u), max(&d), max(&r));
    let c_d: f64 = pw.iter().map(|p| period * (L1 * p[1][0] + L2 * p[1][1]).abs()).sum();
    let c_r: f64 = pw.iter().map(|p| p[1][0].abs()).sum();
    let c_u: f64 = pw.iter().map(|p| period * p[1][1].abs()).sum();
    assert!((c_u - L1 / L2).abs() < 1e-6 * c_u, "T sum |h_k| = L1 / L2 (the kernel is positive): {c_u}");
    let mut pointwise = vec![0.0; rows];
    let mut apriori = vec![0.0; rows];
    for k in 0..rows {
        let free = pw[k][1][0] * e0[0] + pw[k][1][1] * e0[1];
        let (mut b, mut exact) = (free.abs(), free);
        for j in 0..k {
            let p = &pw[k - 1 - j];
            b += period * (p[1][1].abs() * u[j].abs() + (L1 * p[1][0] + L2 * p[1][1]).abs() * d[j].abs()) + p[1][0].abs() * r[j].abs();
            exact += period * (p[1][1] * u[j] + (L1 * p[1][0] + L2 * p[1][1]) * d[j]) - p[1][0] * r[j];
        }
        let actual = g("qd_hat").row(k)[i] - qd.row(k)[i];
        assert!((exact - actual).abs() <= 1e-9 * (1.0 + actual.abs()), "joint {} row {k}: the error system gives {exact}, the run {actual}", i + 1);
        pointwise[k] = b;
        apriori[k] = pw[k][1][1].abs() * e0[1].abs() + (L1 / L2) * umax + c_d * dmax + c_r * rmax + pw[k][1][0].abs() * e0[0].abs();
    }
    (pointwise, apriori, umax)
}

#[test]
fn a_large_initial_observer_error_stays_within_the_stated_bound() {
    // x2^(0) = 5 rad/s with the arm at rest: e~2(0) = 5 rad/s on both joints
    let s = with(&pt01(), &[("observer.initial_velocity", list(&[5.0, 5.0])), ("duration", 2.0.into()), ("output.metrics_after", 0.5.into())]);
    let run = run_scenario(&s).unwrap();
    let err = estimation_error(&run);
    let t = run.log.t().to_vec();
    for i in 0..2 {
        assert_eq!(err(0, i), 5.0);
        let (pointwise, apriori, umax) = observer_bound(&run, i, 0.004);
        for k in 0..t.len() {
            let e = err(k, i).abs();
            assert!(e <= pointwise[k] * (1.0 + 1e-9) + 1e-12, "joint {} t = {}: |e~2| = {e} above the bound {}", i + 1, t[k], pointwise[k]);
            assert!(pointwise[k] <= apriori[k] * (1.0 + 1e-9));
        }
        // the bound is not loose where it matters: the initial error itself, then the forgetting
        assert!(pointwise[0] >= 5.0 && pointwise[0] < 5.001);
        // forgotten: after 0.1 s the free response is below 1 % and the error within 0.2 rad/s
        // forgotten: the free response h_k e~2(0) is below 1 % of e~2(0) after 0.1 s; what is left
        // is the acceleration error the kick itself caused (the input term of the bound), gone
        // within PT01's 0.2 rad/s by 0.5 s
        let pw = observer_powers(0.004, 26);
        assert!(pw[25][1][1].abs() < 0.01, "h_k after 0.1 s: {}", pw[25][1][1]);
        let late = peak_after(&run, 0.5, &err)[i];
        assert!(late < 0.2, "joint {}: |e~2| after 0.5 s = {late}", i + 1);
        assert!(umax.is_finite() && umax > 0.0);
    }
    // the transient leaves the tracking within PT01's figures after the first cycle
    let s = with(&pt01(), &[("observer.initial_velocity", list(&[5.0, 5.0]))]);
    let run = run_scenario(&s).unwrap();
    let e = peak_after(&run, 2.0, position_error(&run));
    assert!(e[0] <= 0.01 && e[1] <= 0.015, "{e:?}");
}

#[test]
fn the_bounded_error_caps_the_position_feedback_and_with_it_the_observer_transient() {
    // a large initial position error: 2 rad on each joint
    let q0 = {
        let traj = adaptarm_control::PlanarCircle::pt01();
        let (mut q, mut qd, mut qdd) = ([0.0; 2], [0.0; 2], [0.0; 2]);
        traj.evaluate(0.0, &mut q, &mut qd, &mut qdd);
        [q[0] + 2.0, q[1] + 2.0]
    };
    let base = with(&pt01(), &[("initial.q", list(&q0)), ("duration", 4.0.into())]);
    let bounded = run_scenario(&base).unwrap();
    let plain = run_scenario(&with(&base, &[("controller.bounded_error", false.into())])).unwrap();
    let ctrl = Pt01Controller::paper();
    for (run, is_bounded) in [(&bounded, true), (&plain, false)] {
        let g = |name: &str| run.log.get(name).unwrap();
        // the position-error part of the torque: (K_p + a K_v) e_A (or e)
        for i in 0..2 {
            let cap = ctrl.k_p()[i] + ctrl.a() * ctrl.k_v()[i];
            let peak = (0..run.log.len())
                .map(|k| {
                    let e = g("q_meas").row(k)[i] - g("q_ref").row(k)[i];
                    cap * if is_bounded { Pt01Controller::bounded_error(e) } else { e }
                })
                .fold(0.0f64, |m, x| m.max(x.abs()));
            if is_bounded {
                assert!(peak < cap, "joint {}: (K_p + a K_v) |e_A| = {peak} below K_p + a K_v = {cap}", i + 1);
            } else {
                assert!(peak > 1.9 * cap, "joint {}: with e the feedback reaches {peak} = (K_p + a K_v) |e(0)|", i + 1);
            }
        }
        // both transients obey the observer's bound
        for i in 0..2 {
            let (pointwise, _, _) = observer_bound(run, i, 0.004);
            let err = estimation_error(run);
            assert!((0..run.log.len()).all(|k| err(k, i).abs() <= pointwise[k] * (1.0 + 1e-9) + 1e-12));
        }
    }
    // what the bound buys: a smaller acceleration error, so a smaller observer transient and torque
    let (_, _, u_bounded) = observer_bound(&bounded, 1, 0.004);
    let (_, _, u_plain) = observer_bound(&plain, 1, 0.004);
    assert!(u_bounded < 0.5 * u_plain, "max |x_d'' - q''| of joint 2: {u_bounded} with e_A, {u_plain} with e");
    let vb = peak_after(&bounded, 0.0, estimation_error(&bounded));
    let vp = peak_after(&plain, 0.0, estimation_error(&plain));
    assert!(vb[1] < 0.5 * vp[1], "peak velocity-estimation error of joint 2: {} with e_A, {} with e", vb[1], vp[1]);
    let tb = peak_after(&bounded, 0.0, |k, i| bounded.log.get("tau").unwrap().row(k)[i]);
    let tp = peak_after(&plain, 0.0, |k, i| plain.log.get("tau").unwrap().row(k)[i]);
    assert!(tb[0] < 0.5 * tp[0] && tb[1] < 0.5 * tp[1], "peak torque {tb:?} with e_A, {tp:?} with e");
    // both recover: semi-global convergence from 2 rad
    for run in [&bounded, &plain] {
        let e = peak_after(run, 3.0, position_error(run));
        assert!(e[0] < 0.02 && e[1] < 0.02, "{e:?}");
    }
}

/// RMS of `qd_hat - qd` over `t >= 0.5 s`, per joint, from the run's metrics.
fn estimation_rms(run: &Run) -> Vec<f64> {
    run.metrics.as_ref().unwrap().velocity_estimation_rms_after.clone()
}

#[test]
fn encoder_noise_rms_of_each_observer_at_4_and_2_ms() {
    let sigma = 1e-4;
    let observers: [(&str, toml::Value); 3] = [
        ("pt01", toml::Value::Table(toml::toml! { kind = "pt01" l1 = 150.0 l2 = 5625.0 })),
        ("dirty_derivative", toml::Value::Table(toml::toml! { kind = "dirty_derivative" bandwidth = 150.0 })),
        ("finite_difference", toml::Value::Table(toml::toml! { kind = "finite_difference" })),
    ];
    let mut table = std::collections::BTreeMap::new();
    for (period, substeps) in [(0.004, 4), (0.002, 2)] {
        for (name, obs) in &observers {
            for noise in [0.0, sigma] {
                let mut changes = vec![
                    ("observer", obs.clone()),
                    ("sampling.period", period.into()),
                    ("sampling.substeps", (substeps as i64).into()),
                    ("output.metrics_after", 0.5.into()),
                    ("seed", 3.into()),
                ];
                if noise > 0.0 {
                    changes.push(("sensor.noise_std", noise.into()));
                }
                let run = run_scenario(&with(&pt01(), &changes)).unwrap();
                assert_eq!(run.info.velocity_source, *name);
                let rms = estimation_rms(&run);
                assert!(rms.iter().all(|x| x.is_finite() && *x > 0.0), "{name} at {period}: {rms:?}");
                table.insert((name.to_string(), (period * 1e3) as i64, noise > 0.0), rms);
            }
        }
    }
    let get = |name: &str, ms: i64, noisy: bool| table[&(name.to_string(), ms, noisy)].clone();
    // finite differences: the noise adds sqrt(2) sigma / T in quadrature, so the RMS grows as T shrinks
    for ms in [4, 2] {
        let t = ms as f64 * 1e-3;
        let expected = std::f64::consts::SQRT_2 * sigma / t;
        let (noisy, clean) = (get("finite_difference", ms, true), get("finite_difference", ms, false));
        for i in 0..2 {
            let added = (noisy[i].powi(2) - clean[i].powi(2)).max(0.0).sqrt();
            assert!((added / expected - 1.0).abs() < 0.2, "T = {ms} ms joint {}: noise part {added} vs sqrt(2) sigma / T = {expected}", i + 1);
        }
    }
    let (fd4, fd2) = (get("finite_difference", 4, true), get("finite_difference", 2, true));
    assert!(fd2[0] > 1.5 * fd4[0] && fd2[1] > 1.5 * fd4[1], "{fd4:?} -> {fd2:?}");
    // the PT01 observer filters the noise: below finite differences at both periods
    for ms in [4, 2] {
        let (p, f) = (get("pt01", ms, true), get("finite_difference", ms, true));
        assert!(p[0] < f[0] && p[1] < f[1], "{ms} ms: pt01 {p:?}, finite difference {f:?}");
    }
    for ((name, ms, noisy), rms) in &table {
        eprintln!("{name:>18} {ms} ms noise {noisy:>5}: {rms:.4?}");
    }
}

/// A user's own observer (any `impl Observer` of the control crate runs in the loop): the
/// estimate is always zero, the state counts time.
#[derive(Debug)]
struct Zero;

impl Observer for Zero {
    fn name(&self) -> &str {
        "zero"
    }
    fn dof(&self) -> usize {
        2
    }
    fn state_dim(&self) -> usize {
        1
    }
    fn initial_state(&self, _q0: &[f64], x0: &mut [f64]) {
        x0[0] = 0.0;
    }
    fn estimate(&self, _x: &[f64], _inputs: &ObserverInputs, qd_hat: &mut [f64]) {
        qd_hat.fill(0.0);
    }
    fn state_derivative(&self, _x: &[f64], _inputs: &ObserverInputs, dx: &mut [f64]) {
        dx[0] = 1.0;
    }
}

#[test]
fn any_control_observer_runs_in_the_loop() {
    let mut cl = build_loop(&with(&pt01(), &[("duration", 0.2.into()), ("output.metrics_after", 0.1.into())])).unwrap();
    cl.velocity = VelocitySource::Observer(Box::new(Zero));
    let run = cl.run().unwrap();
    assert_eq!(run.info.velocity_source, "zero");
    assert!(run.log.get("qd_hat").unwrap().data.iter().all(|x| *x == 0.0));
    let xo = run.log.get("observer_state").unwrap();
    assert!((xo.last().unwrap()[0] - 0.2).abs() < 1e-9, "forward Euler once per sample");
}

/// The mistakes of a PT01-style scenario text (the file with `replace` applied).
fn mistakes_of(replace: &[(&str, &str)], extra: &str) -> Vec<adaptarm_sim::Mistake> {
    let mut text = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/pt01.toml")).unwrap();
    for (a, b) in replace {
        assert!(text.contains(a), "{a}");
        text = text.replace(a, b);
    }
    text.push_str(extra);
    match Scenario::from_toml_str(&text, Path::new(".")) {
        Err(adaptarm_sim::SimError::Invalid { mistakes }) => mistakes,
        Err(e) => panic!("{e}"),
        Ok(_) => Vec::new(),
    }
}

#[test]
fn the_position_only_blocks_and_the_circle_are_validated_from_the_file() {
    assert!(mistakes_of(&[], "").is_empty());
    assert!(Scenario::from_file(Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/pt01_passivity.toml")).is_ok());
    let one = |replace: &[(&str, &str)], extra: &str, path: &str| {
        let m = mistakes_of(replace, extra);
        assert_eq!(m.len(), 1, "{path}: {m:#?}");
        assert_eq!(m[0].path, path, "{m:#?}");
        m[0].clone()
    };
    // the controller's gains
    let m = one(&[("a = 20.0 ", "# a")], "", "controller.a");
    assert!(m.allowed.contains("required by kind = \"pt01\""), "{m}");
    one(&[("a = 20.0 ", "a = -1.0 ")], "", "controller.a");
    one(&[("kv = [60.0, 8.0]", "kv = [60.0, 8.0, 1.0]")], "", "controller.kv");
    let m = one(&[("kind = \"pt01\"                       # tau", "kind = \"kco89\" # "), ("a = 20.0 ", "lambda = 20.0\na = 1.0 ")], "", "controller.a");
    assert!(m.allowed.contains("kind = \"kco89\" uses"), "{m}");
    one(&[("a = 20.0 ", "a = 20.0\nbounded_error = 1 ")], "", "controller.bounded_error");
    assert!(mistakes_of(&[("a = 20.0 ", "a = 20.0\nbounded_error = false ")], "").is_empty());
    // the observer's
    one(&[("l2 = 5625.0", "# l2")], "", "observer.l2");
    one(&[("# initial_velocity = [0.0, 0.0]", "initial_velocity = [1.0, 2.0, 3.0]")], "", "observer.initial_velocity");
    assert!(mistakes_of(&[("# initial_velocity = [0.0, 0.0]", "initial_velocity = 5.0")], "").is_empty());
    // the circle
    one(&[("radius = 0.15", "# radius")], "", "trajectory.radius");
    let m = one(&[("radius = 0.15", "radius = 0.5")], "", "trajectory.radius");
    assert!(m.allowed.contains("reachable"), "{m}");
    one(&[("center = [0.6, 0.2]", "center = [0.6, 0.2, 0.0]")], "", "trajectory.center");
    one(&[("elbow = \"down\"", "elbow = \"sideways\"")], "", "trajectory.elbow");
    one(&[("cycle_period = 1.0", "cycle_period = 1.0\nphase = 0.0")], "", "trajectory.phase");
    // (on the kco89 arm the gains' lengths are wrong too; the circle's own mistake is among them)
    let m = mistakes_of(&[("kind = \"pt01\"                       # H", "kind = \"kco89\" # ")], "");
    let m = m.iter().find(|m| m.path == "trajectory.kind").expect("a mistake at trajectory.kind");
    assert!(m.allowed.contains("relative angles"), "{m}");
}

#[test]
fn the_circle_scenario_gives_the_circle_trajectory() {
    let cl = build_loop(&pt01()).unwrap();
    let circle = adaptarm_control::PlanarCircle::pt01();
    let (mut a, mut b) = ([[0.0; 2]; 3], [[0.0; 2]; 3]);
    for t in [0.0, 0.7, 2.0, 9.3, 15.1, 16.0] {
        let [q, qd, qdd] = &mut a;
        cl.trajectory.evaluate(t, q, qd, qdd);
        let [q, qd, qdd] = &mut b;
        circle.evaluate(t, q, qd, qdd);
        assert_eq!(a, b);
    }
    assert_eq!(circle.duration(), 16.0);
    assert_eq!(circle.cycles(), 14.0);
}
