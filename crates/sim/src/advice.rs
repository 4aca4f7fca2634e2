//! Advice before a run: where the gains, the period and the arm's inertia put the sampled loop or
//! the integrator past its stability limit. Each [`Warning`] names the field, the joint, the
//! numbers and the change that would fix it; a scenario carries its warnings
//! ([`crate::Scenario::warnings`]) and the command line prints them before it runs.
//!
//! # Math
//!
//! Each joint is taken on its own with its inertia `h_i = H_ii(q(0))` of the true plant, and each
//! block's fastest closed-loop pole `lambda` is estimated from its gains (`e = q - q_d`):
//!
//! ```text
//! Slotine-Li, passivity-based, Sadegh-Horowitz:  h s' = -K_D s           lambda = K_D,i / h_i   (and Lambda_i)
//! PD plus gravity:                                h e'' + K_d e' + K_p e = 0   roots of h p^2 + K_d p + K_p
//! computed torque, KCO89 (f1):                    e'' + K_v e' + K_p e = 0     roots of p^2 + K_v p + K_p (and KCO89's lambda)
//! PT01:                                           h e'' + K_v e' + (K_v a + K_p) e = 0
//! observers:                                      dirty derivative omega; PT01 roots of p^2 + L1 p + L2
//! gradient adaptation (Phi along the desired motion, H):  omega_a^2 = lambda_max(H^-1/2 Phi Gamma Phi^T H^-1/2)
//! ```
//!
//! For a sampled loop the whole discrete map of one period is also linearised numerically: the
//! state `x = [q, q', the controller stack's state]` at a few instants of the desired motion, the
//! map `x_k -> x_{k+1}` (the stack's step, then the plant's RK4 sub-steps under the held torque),
//! its Jacobian `J` by central differences and its spectral radius `rho(J)`. `rho > 1.2` means a
//! perturbation grows fast from one sample to the next: the loop as built (every controller, law,
//! observer and limit of the registry, with their couplings) is likely unstable there. The
//! estimates below name the block and the joint.
//!
//! An adaptation law with one gain for parameters whose sizes span more than three orders of
//! magnitude is warned about too: relative to its size the smallest estimate then moves
//! `(max / min)^2` times faster than the largest; the fix is `gain_scale = "relative"`.
//!
//! A sampled loop (zero-order hold, forward Euler, period `T`) is warned about when `T |lambda| > 1`
//! (forward Euler itself is unstable beyond 2; the hold's delay takes about half of that), an
//! integrator step `h` of RK4 when `h |lambda| > 2.5` (its stability interval ends at 2.78 on the
//! negative real axis). These are estimates for one joint at a time, so a warning says "likely",
//! and no warning does not prove stability.
//!
//! # References
//!
//! Franklin, Powell & Workman 1998, *Digital Control of Dynamic Systems*, ch. 4 and 6 (sampled
//! poles, the hold's delay); Hairer & Wanner 1996, *Solving ODEs II*, IV.2 (stability of explicit
//! Runge-Kutta methods); Slotine & Li 1991, *Applied Nonlinear Control*, 9.2 (the adaptation
//! loop's bandwidth).

use nalgebra::{DMatrix, SymmetricEigen};
use serde::Serialize;

use crate::registry::{each, ControllerKind, IntegratorKind, LawKind, ModeKind, VelocityKind};
use crate::robot::BuiltRobot;
use crate::scenario::Scenario;
use crate::toml_reader::GainSpec;

/// One piece of advice: a field, what about it is likely unstable, and what would fix it.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Warning {
    /// The dotted path of the field at the origin (`"controller.kd"`).
    pub path: String,
    /// What is likely wrong, with the numbers.
    pub message: String,
    /// The change that would fix it.
    pub fix: String,
}

impl std::fmt::Display for Warning {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}: {}; {}", self.path, self.message, self.fix)
    }
}

/// Sampled: `T |lambda|` above this is likely unstable (or badly damped).
pub const SAMPLED_LIMIT: f64 = 1.0;
/// RK4: `h |lambda|` above this is past the stability interval's end (2.78) within a margin.
pub const RK4_LIMIT: f64 = 2.5;
/// Parameters whose sizes span more than this ratio (three orders of magnitude) want
/// `gain_scale = "relative"`.
pub const SPREAD_LIMIT: f64 = 1e3;

/// The largest root magnitude of `a p^2 + b p + c` (`a > 0`).
fn quadratic_root(a: f64, b: f64, c: f64) -> f64 {
    let d = b * b - 4.0 * a * c;
    if d >= 0.0 {
        (b.abs() + d.sqrt()) / (2.0 * a)
    } else {
        (c / a).abs().sqrt()
    }
}

/// The largest root magnitude of `p^3 + a p^2 + b p + c` (companion-matrix eigenvalues).
fn cubic_root(a: f64, b: f64, c: f64) -> f64 {
    let m = DMatrix::from_row_slice(3, 3, &[-a, -b, -c, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0]);
    spectral_radius(m).unwrap_or(f64::NAN)
}

/// The largest eigenvalue magnitude of a square matrix (real Schur form with an iteration cap:
/// `None` when it does not converge).
fn spectral_radius(m: DMatrix<f64>) -> Option<f64> {
    let schur = nalgebra::linalg::Schur::try_new(m, 1e-12, 100_000)?;
    Some(schur.complex_eigenvalues().iter().map(|z| z.norm()).fold(0.0, f64::max))
}

/// One block's fastest pole per joint, with the field it comes from.
struct Pole {
    path: &'static str,
    joint: Option<usize>,
    lambda: f64,
    /// What to change, given the largest allowed `|lambda|`.
    fix: Box<dyn Fn(f64) -> String>,
}

fn joint_poles(s: &Scenario, h: &[f64]) -> Vec<Pole> {
    let n = h.len();
    let c = &s.controller;
    let g = |v| each(v, n, 0.0);
    let mut out = Vec::new();
    let mut push = |path: &'static str, joint: Option<usize>, lambda: f64, fix: Box<dyn Fn(f64) -> String>| {
        if lambda.is_finite() && lambda > 0.0 {
            out.push(Pole { path, joint, lambda, fix });
        }
    };
    match c.kind {
        ControllerKind::SlotineLi | ControllerKind::PassivityBased | ControllerKind::SadeghHorowitz => {
            let kd = g(&c.kd);
            for i in 0..n {
                let hi = h[i];
                push("controller.kd", Some(i), kd[i] / hi, Box::new(move |lim| format!("kd[{i}] <= {:.3e} (H_{i}{i} = {hi:.3e} kg m^2 times the limit)", lim * hi)));
            }
            if c.kind == ControllerKind::SadeghHorowitz {
                let (kv, kp, ki) = (g(&c.kv), g(&c.kp), g(&c.ki));
                for i in 0..n {
                    push("controller.kv", Some(i), cubic_root(kv[i], kp[i], ki[i]), Box::new(|_| "smaller kv, kp, ki (the reference's poles)".into()));
                }
            } else {
                let lam = g(&c.lambda);
                for i in 0..n {
                    push("controller.lambda", Some(i), lam[i], Box::new(move |lim| format!("lambda[{i}] <= {lim:.3e}")));
                }
            }
        }
        ControllerKind::PdGravity => {
            let (kp, kd) = (g(&c.kp), g(&c.kd));
            for i in 0..n {
                let hi = h[i];
                push("controller.kd", Some(i), quadratic_root(hi, kd[i], kp[i]), Box::new(move |lim| format!("kd[{i}] <= {:.3e} and kp[{i}] <= {:.3e} (H_{i}{i} = {hi:.3e})", lim * hi, lim * lim * hi / 4.0)));
            }
        }
        ControllerKind::ComputedTorque | ControllerKind::Kco89 => {
            let (kv, kp) = (g(&c.kv), g(&c.kp));
            for i in 0..n {
                push("controller.kv", Some(i), quadratic_root(1.0, kv[i], kp[i]), Box::new(move |lim| format!("kv[{i}] <= {lim:.3e} and kp[{i}] <= {:.3e}", lim * lim / 4.0)));
            }
            if c.kind == ControllerKind::Kco89 {
                let lam = g(&c.lambda);
                push("controller.lambda", None, lam[0], Box::new(|lim| format!("lambda <= {lim:.3e}")));
            }
        }
        ControllerKind::Pt01 => {
            let (kv, kp) = (g(&c.kv), g(&c.kp));
            let a = c.a.unwrap_or(0.0);
            for i in 0..n {
                let hi = h[i];
                push("controller.kv", Some(i), quadratic_root(hi, kv[i], kv[i] * a + kp[i]), Box::new(move |lim| format!("kv[{i}] <= {:.3e} (H_{i}{i} = {hi:.3e})", lim * hi)));
            }
        }
    }
    let o = &s.observer;
    match o.kind {
        VelocityKind::Measured | VelocityKind::FiniteDifference => {}
        VelocityKind::DirtyDerivative => {
            let w = each(&o.bandwidth, n, 0.0);
            for i in 0..n {
                push("observer.bandwidth", Some(i), w[i], Box::new(move |lim| format!("bandwidth[{i}] <= {lim:.3e} rad/s")));
            }
        }
        VelocityKind::Pt01 => {
            let (l1, l2) = (each(&o.l1, n, 0.0), each(&o.l2, n, 0.0));
            for i in 0..n {
                push("observer.l1", Some(i), quadratic_root(1.0, l1[i], l2[i]), Box::new(move |lim| format!("l1[{i}] <= {lim:.3e} and l2[{i}] <= {:.3e}", lim * lim / 4.0)));
            }
        }
    }
    out
}

/// `Gamma` of a law as a dense `p x p` matrix, where it has one fixed gain (`gamma`, `k_i`, `p0`).
fn law_gain(s: &Scenario, p: usize, scale: &[f64]) -> Option<(DMatrix<f64>, &'static str)> {
    let a = &s.adaptation;
    let (gain, path) = match a.kind {
        LawKind::None => return None,
        LawKind::Gradient => (a.gamma.as_ref()?, "adaptation.gamma"),
        LawKind::Pi => (a.k_i.as_ref()?, "adaptation.k_i"),
        LawKind::Composite => (a.p0.as_ref()?, "adaptation.p0"),
    };
    let mut m = match gain {
        GainSpec::Scalar(x) => DMatrix::from_diagonal_element(p, p, *x),
        GainSpec::Diagonal(d) if d.len() == p => DMatrix::from_diagonal(&nalgebra::DVector::from_column_slice(d)),
        GainSpec::Full(rows) if rows.len() == p => DMatrix::from_fn(p, p, |i, j| rows[i][j]),
        _ => return None,
    };
    for i in 0..p {
        for j in 0..p {
            m[(i, j)] *= scale[i] * scale[j];
        }
    }
    Some((m, path))
}

/// The adaptation loop's frequency `omega_a`, from `Phi` along the desired motion (the worst of
/// a few instants) and the plant's `H` there.
fn adaptation_frequency(s: &Scenario, built: &BuiltRobot, gamma: &DMatrix<f64>) -> Option<f64> {
    let n = built.plant.dof();
    let p = built.model.num_parameters();
    let traj = s.trajectory.kind.build(&s.trajectory, n).ok()?;
    let (mut q, mut qd, mut qdd) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    let mut ws = built.model.workspace();
    let mut pws = built.plant.workspace();
    let mut phi = DMatrix::zeros(n, p);
    let mut h = DMatrix::zeros(n, n);
    let mut worst = 0.0f64;
    for k in 0..=8 {
        let t = s.duration * k as f64 / 8.0;
        traj.evaluate(t, &mut q, &mut qd, &mut qdd);
        built.model.regressor(&mut ws, &q, &qd, &qd, &qdd, &mut phi).ok()?;
        built.plant.mass_matrix(&mut pws, &q, &mut h).ok()?;
        let l = h.clone().cholesky()?;
        // H^-1/2 Phi Gamma Phi^T H^-1/2 through L^-1 (H = L L^T): same eigenvalues
        let a = l.l().solve_lower_triangular(&phi)?;
        let m = &a * gamma * a.transpose();
        let top = SymmetricEigen::new(m).eigenvalues.iter().copied().fold(0.0, f64::max);
        worst = worst.max(top.max(0.0).sqrt());
    }
    Some(worst)
}

/// The per-parameter scale of `adaptation.gain_scale = "relative"`: each parameter's size
/// `max(|theta_model_j|, |theta^(0)_j|, 1e-3 max_k |theta_model_k|)`, so that `Gamma = g diag(scale^2)`
/// moves every estimate at the same relative rate.
pub fn relative_gain_scale(model_theta: &[f64], theta0: Option<&[f64]>) -> Vec<f64> {
    let top = model_theta.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let floor = 1e-3 * if top > 0.0 { top } else { 1.0 };
    model_theta.iter().enumerate().map(|(j, x)| x.abs().max(theta0.and_then(|t| t.get(j)).map_or(0.0, |t| t.abs())).max(floor)).collect()
}

/// The spectral radius above which the linearised sampled loop is reported as growing. The
/// frozen-time map of a time-varying adaptive loop can show radii slightly above 1 and still be
/// stable (a UR10 with a relative gradient gain of 50 showed 1.15 and tracked), so only a
/// clear growth is reported.
pub const RADIUS_LIMIT: f64 = 1.2;

/// The largest spectral radius of the linearised one-period map of the sampled loop over a few
/// instants of the desired motion, and the instant (see the module documentation); `None` when
/// the loop cannot be built or stepped there.
pub fn sampled_loop_radius(s: &Scenario, built: &BuiltRobot) -> Option<(f64, f64)> {
    let n = built.plant.dof();
    let period = s.sampling.period;
    let substeps = s.sampling.substeps.unwrap_or(1).max(1);
    let mut stack = crate::runner::build_stack(s).ok()?;
    let mut plant = crate::plant::ArmPlant::new(built.plant.clone());
    let traj = stack.trajectory().clone();
    let ls = stack.state_len();
    // the entries of the stack's state that are states (not the time, the phase or outputs)
    let names = stack.state_names();
    let vary: Vec<usize> = (0..ls).filter(|&k| !(names[k] == "t_last" || names[k] == "phase" || names[k].starts_with("theta_hat"))).collect();
    let dim = 2 * n + vary.len();
    let mut rk4 = crate::rk4::Rk4::new(2 * n);
    let (mut q, mut qd, mut qdd) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    let mut tau = vec![0.0; n];
    let mut worst: Option<(f64, f64)> = None;
    let times: Vec<f64> = (1..=3).map(|k| s.duration * k as f64 / 4.0).filter(|t| t + 2.0 * period < s.duration).collect();
    for &t in &times {
        traj.evaluate(t - period, &mut q, &mut qd, &mut qdd);
        // a representative stack state: reset on the desired motion one period before, one step
        let measured = |v: &[f64]| stack.needs_measured_velocity().then(|| v.to_vec());
        let qdm = measured(&qd);
        stack.reset(t - period, &q, qdm.as_deref()).ok()?;
        stack.step(t - period, &q, qdm.as_deref(), &mut tau).ok()?;
        traj.evaluate(t, &mut q, &mut qd, &mut qdd);
        let s0 = stack.state();
        let mut x0 = Vec::with_capacity(dim);
        x0.extend_from_slice(&q);
        x0.extend_from_slice(&qd);
        x0.extend(vary.iter().map(|&k| s0[k]));
        // the map of one period, from x to x_next
        let mut map = |x: &[f64], out: &mut [f64]| -> Option<()> {
            let mut st = s0.clone();
            for (j, &k) in vary.iter().enumerate() {
                st[k] = x[2 * n + j];
            }
            stack.set_state(&st).ok()?;
            let qd_in = stack.needs_measured_velocity().then_some(&x[n..2 * n]);
            stack.step(t, &x[..n], qd_in, &mut tau).ok()?;
            let mut xp = x[..2 * n].to_vec();
            let h = period / substeps as f64;
            let mut sys = crate::ode::FnSystem::new(2 * n, |tt: f64, xx: &[f64], dx: &mut [f64]| {
                let _ = crate::plant::Plant::derivative(&mut plant, tt, xx, &tau, dx);
            });
            for j in 0..substeps {
                rk4.step(&mut sys, t + j as f64 * h, h, &mut xp).ok()?;
            }
            out[..2 * n].copy_from_slice(&xp);
            let st = stack.state();
            for (j, &k) in vary.iter().enumerate() {
                out[2 * n + j] = st[k];
            }
            Some(())
        };
        let mut jac = DMatrix::zeros(dim, dim);
        let (mut fp, mut fm) = (vec![0.0; dim], vec![0.0; dim]);
        let mut xv = x0.clone();
        for c in 0..dim {
            let d = 1e-7 * (1.0 + x0[c].abs());
            xv[c] = x0[c] + d;
            map(&xv, &mut fp)?;
            xv[c] = x0[c] - d;
            map(&xv, &mut fm)?;
            xv[c] = x0[c];
            for r in 0..dim {
                jac[(r, c)] = (fp[r] - fm[r]) / (2.0 * d);
            }
        }
        if jac.iter().any(|v| !v.is_finite()) {
            continue;
        }
        let Some(rho) = spectral_radius(jac) else { continue };
        if worst.is_none_or(|(w, _)| rho > w) {
            worst = Some((rho, t));
        }
    }
    worst
}

/// The warnings of scenario `s` (see the module documentation): the linearised sampled loop's
/// growth, and per block and joint the poles past the step's limit.
///
/// # Errors
///
/// As [`crate::robot::build_robot`] (a scenario read from a file has been validated, so this is
/// reached only through a hand-made one).
pub fn scenario_warnings(s: &Scenario) -> Result<Vec<Warning>, crate::SimError> {
    let built = crate::robot::build_robot(s).map_err(|mistakes| crate::SimError::Invalid { mistakes })?;
    let mut out = Vec::new();
    if s.sampling.mode == ModeKind::Sampled {
        if let Some((rho, t)) = sampled_loop_radius(s, &built) {
            if rho > RADIUS_LIMIT {
                out.push(Warning {
                    path: "sampling.period".into(),
                    message: format!(
                        "the sampled loop (T = {} ms) is likely unstable: linearised about the desired motion at t = {t:.3} s, a perturbation grows by {rho:.4} per period",
                        s.sampling.period * 1e3
                    ),
                    fix: "a shorter period, or smaller gains (see the warnings below for the block and the joint)".into(),
                });
            }
        }
    }
    out.extend(stability_warnings(s, &built));
    Ok(out)
}

/// The pole estimates of scenario `s` for its built robot (see the module documentation).
pub fn stability_warnings(s: &Scenario, built: &BuiltRobot) -> Vec<Warning> {
    let n = built.plant.dof();
    let p = built.model.num_parameters();
    let mut q0 = vec![0.0; n];
    match s.initial.q.as_ref().and_then(|x| x.resolve(n)) {
        Some(q) => q0 = q,
        None => {
            if let Ok(traj) = s.trajectory.kind.build(&s.trajectory, n) {
                let (mut a, mut b) = (vec![0.0; n], vec![0.0; n]);
                traj.evaluate(0.0, &mut q0, &mut a, &mut b);
            }
        }
    }
    let mut hm = DMatrix::zeros(n, n);
    if built.plant.mass_matrix(&mut built.plant.workspace(), &q0, &mut hm).is_err() {
        return Vec::new();
    }
    let h: Vec<f64> = (0..n).map(|i| hm[(i, i)]).collect();
    let (step, limit, what) = match s.sampling.mode {
        ModeKind::Sampled => (s.sampling.period, SAMPLED_LIMIT, format!("the sampled loop (T = {} ms)", s.sampling.period * 1e3)),
        ModeKind::Continuous => match s.sampling.integrator {
            IntegratorKind::Rk4 => {
                let h = s.sampling.period / s.sampling.substeps.unwrap_or(1) as f64;
                (h, RK4_LIMIT, format!("RK4 (step {} ms)", h * 1e3))
            }
            // an adaptive integrator shrinks its steps instead
            IntegratorKind::Dop853 => return Vec::new(),
        },
    };
    let mut out = Vec::new();
    let names = built.plant.joint_names();
    for pole in joint_poles(s, &h) {
        let x = step * pole.lambda;
        if x > limit {
            let joint = pole.joint.map_or(String::new(), |i| format!(" of joint {i} ('{}')", names.get(i).map_or("", String::as_str)));
            out.push(Warning {
                path: pole.path.into(),
                message: format!("{what} is likely unstable: the pole{joint} at {:.3e} 1/s times the step gives {x:.2} > {limit}", pole.lambda),
                fix: format!("{}, or a step below {:.3e} ms", (pole.fix)(limit / step), limit / pole.lambda * 1e3),
            });
        }
    }
    let scale = if s.adaptation.gain_scale_relative() {
        relative_gain_scale(&built.model.parameters(), s.initial.theta_hat.as_ref().and_then(|t| t.resolve(p)).as_deref())
    } else {
        vec![1.0; p]
    };
    // one gain for parameters whose sizes span orders of magnitude: relative to its size, the
    // smallest parameter moves (max / min)^2 times faster than the largest
    if !s.adaptation.gain_scale_relative() && s.adaptation.kind != LawKind::None {
        let theta = built.model.parameters();
        let top = theta.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        let sizes: Vec<f64> = theta.iter().map(|x| x.abs()).filter(|&x| x > 1e-9 * top).collect();
        let small = sizes.iter().copied().fold(f64::INFINITY, f64::min);
        if top > 0.0 && small.is_finite() && top / small > SPREAD_LIMIT {
            let path = match s.adaptation.kind {
                LawKind::Gradient => "adaptation.gamma",
                LawKind::Pi => "adaptation.k_i",
                _ => "adaptation.p0",
            };
            out.push(Warning {
                path: path.into(),
                message: format!(
                    "the model's parameters span {:.1} orders of magnitude ({small:.2e} to {top:.2e}), so one gain moves the smallest, relative to its size, {:.1e} times faster than the largest: a gain small enough for them is too slow for the others, and one fast enough for the others likely drives the small ones (and the loop) unstable",
                    (top / small).log10(),
                    (top / small).powi(2)
                ),
                fix: "adaptation.gain_scale = \"relative\" (the gain then multiplies each parameter's size squared, so one number suits all of them)".into(),
            });
        }
    }
    if let Some((gamma, path)) = law_gain(s, p, &scale) {
        if let Some(w) = adaptation_frequency(s, built, &gamma) {
            let x = step * w;
            if x > limit {
                let factor = (limit / x).powi(2);
                out.push(Warning {
                    path: path.into(),
                    message: format!("{what} is likely unstable through the adaptation: Phi Gamma Phi^T / H along the desired motion gives a loop at {w:.3e} rad/s, times the step {x:.2} > {limit}"),
                    fix: format!("a gain about {factor:.2e} times this one, or adaptation.gain_scale = \"relative\" (one number for parameters of every size)"),
                });
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn roots_are_the_largest_magnitudes() {
        assert!((quadratic_root(1.0, 3.0, 2.0) - 2.0).abs() < 1e-12);
        assert!((quadratic_root(1.0, 0.0, 4.0) - 2.0).abs() < 1e-12);
        assert!((cubic_root(6.0, 11.0, 6.0) - 3.0).abs() < 1e-9);
        let s = relative_gain_scale(&[2.0, 0.0, -1e-9], Some(&[0.0, 0.5, 0.0]));
        assert_eq!(s, vec![2.0, 0.5, 2e-3]);
    }
}
