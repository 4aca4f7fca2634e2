//! The Lyapunov function of the cooperative adaptive controller along a run, its balance with the
//! logged dissipation and the joint-reference variant's extra term, and the certificate that
//! states them with measured margins (Zribi & Ahmad 1991, Theorem 1, in the project's
//! formulation of SPEC.md section 3; the paper's own law is not legible).
//!
//! # Math
//!
//! With the true arm inertias `H_i(q_i)`, the true object inertia `M_o(R_o)` (object.rs, about
//! the object frame's origin, world axes), the logged sliding variables `s_i = q'_i - q'_ir`
//! (`s_arms`) and `s_o = nu - nu_r` (`s_object`), and the parameter errors `a~_l = a^_l - a_l` of
//! every law `l` (each arm's, then the object's; diagonal gains `Gamma_l = gamma_l I`):
//!
//! ```text
//! V(t) = sum_i s_i^T H_i(q_i) s_i / 2 + s_o^T M_o(R_o) s_o / 2 + sum_l a~_l^T Gamma_l^-1 a~_l / 2
//! V'   = -sum_i s_i^T K_i s_i - s_o^T K_o s_o + sum_i m_i^T (F_id - F_i),   m_i = G_i^T nu_r - J_i q'_ir
//! D(t) = int_0^t (sum_i s_i^T K_i s_i + s_o^T K_o s_o)      (the controller's state, logged `dissipation`)
//! X(t) = int_0^t sum_i m_i^T (F_id - F_i)                   (`reference_mismatch`, `wrench_desired`,
//!                                                            `contact_wrench`; trapezoids over the log)
//! balance:  V(t) + D(t) - X(t) = V(0)
//! ```
//!
//! Consistent references (`J_i q'_ir = G_i^T nu_r`) have `m_i = 0`: `V + D = V(0)` and `V` does
//! not increase. The joint variant (the paper's) keeps the sign-indefinite `X`, which the
//! certificate reports; `V` may then rise. Switching sigma (ZA91 Theorem 2) adds
//! `-sigma(|a^_l|) a~_l^T a^_l` to `V'` (robust.rs: `a^' = -Gamma (Y^T s + sigma a^)`), which is
//! `<= 0` for every law with `M0_l >= |a_l|` (the leakage acts only where `|a^_l| >= M0_l`, and
//! there `a~^T a^ >= |a^| (|a^| - |a|) >= 0`): the balance becomes `V + D - X <= V(0)` and `V`
//! still does not increase. A torque disturbance adds `sum_i s_i^T d_i`, which no bound here
//! covers (Theorem 2 bounds the errors only), so the certificate then says so.
//!
//! `X` is a quadrature over the logged rows, so its error is part of the balance's slack:
//! estimated as the largest difference between the trapezoidal sum and Simpson's rule (for
//! unequal pairs of intervals) on the same rows. The rest of the slack is the integrator's:
//! `tolerance * V(0)` (relative `1e-6` by default).
//!
//! With zero torque (controller `none`) there is no `V`; the certificate states that the closed
//! chain keeps its total energy `E` (arms and object): `E(t) = E(0)`.
//!
//! # References
//!
//! Zribi & Ahmad 1991, "Robust adaptive control of multiple robots in cooperative motion using
//! sigma modification" (ICRA), Theorems 1 and 2; Slotine & Li 1987 (the sliding variables);
//! Siciliano & Khatib (eds.) 2016, *Springer Handbook of Robotics*, ch. 39.

use std::ops::Range;
use std::sync::Arc;

use adaptarm_control::cooperative::pose::rotation_from_quaternion;
use adaptarm_control::cooperative::{Pose, RigidObject, TaskSpace};
use adaptarm_dynamics::{Dynamics, Model};
use nalgebra::{DMatrix, Matrix3};

use crate::error::SimError;
use crate::log::{Run, Series};
use crate::lyapunov::{largest_increase, min_eigenvalue_symmetric, quadratic_form};
use crate::passivity::{sentence, worst, Certificate, Inequality};

/// One adaptation law's part of `V`: its parameters in `theta_hat`, its gain and its
/// switching-sigma bound.
#[derive(Clone, Debug, PartialEq)]
pub struct LawTerm {
    /// `arm1`, ..., `object`.
    pub name: String,
    /// Its parameters' columns in `theta_hat`.
    pub range: Range<usize>,
    /// `gamma_l` of `Gamma_l = gamma_l I`.
    pub gamma: f64,
    /// `M0_l` of its switching-sigma leakage (absolute), `None` without.
    pub switching_sigma_m0: Option<f64>,
}

/// Everything [`CooperativeLyapunov`] needs besides the run.
#[derive(Clone, Debug)]
pub struct CooperativeLyapunovParts {
    /// Planar or spatial.
    pub space: TaskSpace,
    /// The arms' true models, in the controller's order.
    pub arms: Vec<Arc<Model>>,
    /// The object's true parameters.
    pub object_parameters: Vec<f64>,
    /// The adaptation laws (empty: fixed estimates).
    pub laws: Vec<LawTerm>,
    /// The true parameters in the controller's order (arms, then the object).
    pub theta_true: Vec<f64>,
    /// `"consistent"` or `"joint"`.
    pub reference: String,
    /// Zero torque (controller `none`): the energy statement instead of `V`.
    pub zero_torque: bool,
    /// `min` of every `K_i` and `K_o` entry (`V' <= -k_min (|s|^2 + |s_o|^2)` when ideal).
    pub k_min: f64,
    /// Relative slack of the balance and of the monotonicity (integration error), times `V(0)`.
    pub tolerance: f64,
}

/// `V`, `X` and the certificate of cooperative runs (see the module documentation).
#[derive(Clone, Debug)]
pub struct CooperativeLyapunov {
    parts: CooperativeLyapunovParts,
    object: RigidObject,
}

/// `V` along a run with its parts.
#[derive(Clone, Debug, PartialEq)]
pub struct LyapunovTrace {
    /// `V(t_k)`.
    pub v: Vec<f64>,
    /// Its kinetic part `sum s^T H s / 2 + s_o^T M_o s_o / 2` at `t_0`.
    pub kinetic0: f64,
    /// Its parameter part at `t_0`.
    pub parameter0: f64,
    /// The smallest eigenvalue of every `H_i` and of `M_o` over the rows.
    pub min_eigenvalue: f64,
}

fn need<'a>(run: &'a Run, name: &str) -> Result<&'a Series, SimError> {
    run.log.get(name).ok_or_else(|| SimError::BadOption { name: "log".into(), value: format!("a log without '{name}'"), allowed: "a cooperative run's log (the cooperative controller's and plant's arrays)".into() })
}

/// The object's rotation from a logged pose row.
fn rotation_of(space: TaskSpace, p: &[f64]) -> Matrix3<f64> {
    match space {
        TaskSpace::Planar => Pose::planar(p[0], p[1], p[2]).rot,
        TaskSpace::Spatial => rotation_from_quaternion(&p[3..7]),
    }
}

/// `X(t_k)` by trapezoids of `rate` over `t`, and the largest difference between it and
/// Simpson's rule on pairs of intervals (unequal widths allowed) at the even rows.
pub fn integrate_with_error(t: &[f64], rate: &[f64]) -> (Vec<f64>, f64) {
    let rows = t.len();
    let mut x = vec![0.0; rows];
    for k in 1..rows {
        x[k] = x[k - 1] + 0.5 * (t[k] - t[k - 1]) * (rate[k] + rate[k - 1]);
    }
    let mut simpson = 0.0;
    let mut worst: f64 = 0.0;
    let mut k = 0;
    while k + 2 < rows {
        let (h0, h1) = (t[k + 1] - t[k], t[k + 2] - t[k + 1]);
        if h0 > 0.0 && h1 > 0.0 {
            let (f0, f1, f2) = (rate[k], rate[k + 1], rate[k + 2]);
            simpson += (h0 + h1) / 6.0 * ((2.0 - h1 / h0) * f0 + (h0 + h1) * (h0 + h1) / (h0 * h1) * f1 + (2.0 - h0 / h1) * f2);
        } else {
            simpson += 0.5 * h0 * (rate[k] + rate[k + 1]) + 0.5 * h1 * (rate[k + 1] + rate[k + 2]);
        }
        k += 2;
        worst = worst.max((simpson - x[k]).abs());
    }
    (x, worst)
}

/// `sum_i m_i^T (F_id - F_i)` at every row, from `reference_mismatch`, `wrench_desired` and
/// `contact_wrench`.
///
/// # Errors
///
/// [`SimError::BadOption`] for a log without those arrays.
pub fn extra_term_rate(run: &Run) -> Result<Vec<f64>, SimError> {
    let (mis, fd, f) = (need(run, "reference_mismatch")?, need(run, "wrench_desired")?, need(run, "contact_wrench")?);
    let w = mis.width;
    Ok((0..mis.rows()).map(|k| (0..w).map(|j| mis.row(k)[j] * (fd.row(k)[j] - f.row(k)[j])).sum()).collect())
}

impl CooperativeLyapunov {
    /// Checks the parts against each other.
    ///
    /// # Errors
    ///
    /// [`SimError::Shape`] for object parameters or true parameters of the wrong length, a law
    /// outside them; [`SimError::BadOption`] for a gain that is not `> 0` or a tolerance that is
    /// not finite and `>= 0`.
    pub fn new(parts: CooperativeLyapunovParts) -> Result<Self, SimError> {
        let object = RigidObject::new(parts.space, nalgebra::Vector3::zeros());
        let p_o = object.num_parameters();
        if parts.object_parameters.len() != p_o {
            return Err(SimError::Shape { argument: "object parameters".into(), expected: format!("({p_o},)"), actual: format!("({},)", parts.object_parameters.len()) });
        }
        let p: usize = parts.arms.iter().map(|a| Dynamics::num_parameters(a.as_ref())).sum::<usize>() + p_o;
        if !parts.zero_torque && parts.theta_true.len() != p {
            return Err(SimError::Shape { argument: "theta_true".into(), expected: format!("({p},) (arms, then the object)"), actual: format!("({},)", parts.theta_true.len()) });
        }
        for l in &parts.laws {
            if l.range.end > parts.theta_true.len() {
                return Err(SimError::Shape { argument: format!("law {} parameters", l.name), expected: format!("columns within 0..{}", parts.theta_true.len()), actual: format!("{:?}", l.range) });
            }
            if !(l.gamma.is_finite() && l.gamma > 0.0) {
                return Err(SimError::BadOption { name: format!("law {} gamma", l.name), value: l.gamma.to_string(), allowed: "a finite gain > 0".into() });
            }
        }
        if !(parts.tolerance.is_finite() && parts.tolerance >= 0.0) {
            return Err(SimError::BadOption { name: "tolerance".into(), value: parts.tolerance.to_string(), allowed: "a finite relative tolerance >= 0".into() });
        }
        Ok(CooperativeLyapunov { parts, object })
    }

    /// The parts.
    pub fn parts(&self) -> &CooperativeLyapunovParts {
        &self.parts
    }

    /// `V(t_k)` at every logged row (see the module documentation), with its parts at `t_0`.
    ///
    /// # Errors
    ///
    /// [`SimError::BadOption`] for a log without `q`, `s_arms`, `s_object`, `object_pose`,
    /// `theta_hat` (a zero-torque run has no `V`); [`SimError::Shape`] for arrays of other widths
    /// than the arms' and the object's; the mass matrices' errors.
    pub fn trace(&self, run: &Run) -> Result<LyapunovTrace, SimError> {
        let (q, s_arms, s_o, pose, theta) = (need(run, "q")?, need(run, "s_arms")?, need(run, "s_object")?, need(run, "object_pose")?, need(run, "theta_hat")?);
        let space = self.parts.space;
        let m = space.dim();
        let n: usize = self.parts.arms.iter().map(|a| a.dof()).sum();
        for (name, s, w) in [("q", q, n), ("s_arms", s_arms, n), ("s_object", s_o, m), ("object_pose", pose, space.pose_len()), ("theta_hat", theta, self.parts.theta_true.len())] {
            if s.width != w {
                return Err(SimError::Shape { argument: format!("the run's '{name}'"), expected: format!("(N, {w})"), actual: format!("(N, {})", s.width) });
            }
        }
        let mut ws: Vec<_> = self.parts.arms.iter().map(|a| Dynamics::workspace(a.as_ref())).collect();
        let mut h: Vec<DMatrix<f64>> = self.parts.arms.iter().map(|a| DMatrix::zeros(a.dof(), a.dof())).collect();
        let mut mo = vec![0.0; m * m];
        let mut mo_mat = DMatrix::zeros(m, m);
        let rows = q.rows();
        let mut out = Vec::with_capacity(rows);
        let (mut kinetic0, mut parameter0) = (0.0, 0.0);
        let mut min_eig = f64::INFINITY;
        for k in 0..rows {
            let mut kinetic = 0.0;
            let mut off = 0;
            for (i, arm) in self.parts.arms.iter().enumerate() {
                let ni = arm.dof();
                arm.mass_matrix(&mut ws[i], &q.row(k)[off..off + ni], &mut h[i])?;
                kinetic += 0.5 * quadratic_form(&h[i], &s_arms.row(k)[off..off + ni]);
                let mut hc = h[i].clone();
                min_eig = min_eig.min(min_eigenvalue_symmetric(&mut hc));
                off += ni;
            }
            let rot = rotation_of(space, pose.row(k));
            self.object.mass_matrix(&rot, &self.parts.object_parameters, &mut mo);
            for r in 0..m {
                for c in 0..m {
                    mo_mat[(r, c)] = mo[r * m + c];
                }
            }
            kinetic += 0.5 * quadratic_form(&mo_mat, s_o.row(k));
            min_eig = min_eig.min(min_eigenvalue_symmetric(&mut mo_mat.clone()));
            let th = theta.row(k);
            let mut parameter = 0.0;
            for l in &self.parts.laws {
                parameter += 0.5 / l.gamma * l.range.clone().map(|j| (th[j] - self.parts.theta_true[j]).powi(2)).sum::<f64>();
            }
            if k == 0 {
                kinetic0 = kinetic;
                parameter0 = parameter;
            }
            out.push(kinetic + parameter);
        }
        Ok(LyapunovTrace { v: out, kinetic0, parameter0, min_eigenvalue: min_eig })
    }

    /// The certificate of `run` (see the module documentation). `gaps` are the set-up's
    /// departures from the theory's assumptions (the engine's: plant effects, sensors, sampling,
    /// the pseudo-inverse's damping; with fixed estimates or a switching-sigma bound below a law's
    /// true parameters, this adds its own); with gaps nothing is promised and the certificate
    /// says which assumptions are missing.
    ///
    /// # Errors
    ///
    /// As [`CooperativeLyapunov::trace`] and [`extra_term_rate`]; for a zero-torque run, a log
    /// without `energy`.
    pub fn certify(&self, run: &Run, trace: Option<&LyapunovTrace>, gaps: &[String]) -> Result<Certificate, SimError> {
        if self.parts.zero_torque {
            return self.certify_energy(run, gaps);
        }
        let owned;
        let trace = match trace {
            Some(tr) => tr,
            None => {
                owned = self.trace(run)?;
                &owned
            }
        };
        let t = run.log.t();
        let v = &trace.v;
        let d = need(run, "dissipation")?.column(0);
        let (x, quadrature) = integrate_with_error(t, &extra_term_rate(run)?);
        let joint = self.parts.reference == "joint";
        let mut gaps: Vec<String> = gaps.to_vec();
        // with fixed estimates V has no parameter part: are the estimates the true parameters?
        let errors0 = match need(run, "theta_hat")?.data.get(..self.parts.theta_true.len()) {
            Some(first) => first.iter().zip(&self.parts.theta_true).any(|(a, b)| a != b),
            None => false,
        };
        if self.parts.laws.is_empty() && errors0 {
            gaps.push("fixed estimates with errors (adaptation = none): V' gains s^T Y a~ terms of either sign".into());
        }
        let theta = &self.parts.theta_true;
        let mut leak_laws = Vec::new();
        for l in &self.parts.laws {
            if let Some(m0) = l.switching_sigma_m0 {
                let norm = l.range.clone().map(|j| theta[j] * theta[j]).sum::<f64>().sqrt();
                if m0 < norm {
                    gaps.push(format!("switching sigma of {} with M0 = {m0:.4e} below the true parameters' norm {norm:.4e}: the leakage may increase V", l.name));
                }
                leak_laws.push(l.name.clone());
            }
        }
        let ideal = gaps.is_empty();
        let leak = !leak_laws.is_empty();
        let v0 = v.first().copied().unwrap_or(0.0);
        let scale = v0.abs().max(1e-12);
        let tol = self.parts.tolerance * scale;
        let mut lines = Vec::new();
        let theory = format!(
            "Zribi & Ahmad 1991 Theorem 1 (the project's formulation, SPEC.md section 3), {} references: V = sum_i s_i^T H_i s_i / 2 + s_o^T M_o s_o / 2 + sum a~^T Gamma^-1 a~ / 2 with the true inertias and parameters, V' = -sum_i s_i^T K_i s_i - s_o^T K_o s_o{}{}",
            self.parts.reference,
            if joint { " + sum_i (G_i^T nu_r - J_i q'_ir)^T (F_id - F_i) (the joint variant's extra term, integrated as X)" } else { " (the internal wrenches do no work on consistent motions)" },
            if leak { " - sigma a~^T a^ (switching sigma, <= 0 for M0 >= |a|)" } else { "" }
        );
        lines.push(format!("Theory: {theory}."));
        // the balance V + D - X = V(0) (<= with leakage)
        let (w, at) = worst(t, |k| {
            let r = v[k] + d[k] - x[k] - v0;
            if leak {
                -r
            } else {
                -r.abs()
            }
        });
        let btol = tol + quadrature;
        let balance = Inequality {
            statement: format!(
                "V(t) + int_0^t (sum s_i^T K_i s_i + s_o^T K_o s_o) - X(t) {} V(0) = {v0:.6e}, with X(t) = int_0^t sum_i (G_i^T nu_r - J_i q'_ir)^T (F_id - F_i) (X(end) = {:.3e}, largest |X| {:.3e}; the quadrature's estimated error {quadrature:.1e} is part of the tolerance)",
                if leak { "<=" } else { "=" },
                x.last().copied().unwrap_or(0.0),
                x.iter().fold(0.0f64, |a, b| a.max(b.abs()))
            ),
            applicable: ideal,
            held: w >= -btol,
            worst_margin: w,
            worst_at: at,
            tolerance: btol,
        };
        lines.push(sentence("Balance", &balance));
        let (inc, at) = largest_increase(t, v);
        let nonincreasing = Inequality {
            statement: if joint {
                "V does not increase (not promised for joint references: their extra term has either sign)".into()
            } else {
                "V = sum_i s_i^T H_i s_i / 2 + s_o^T M_o s_o / 2 + sum a~^T Gamma^-1 a~ / 2 does not increase".into()
            },
            applicable: ideal && !joint,
            held: inc <= tol,
            worst_margin: -inc,
            worst_at: at,
            tolerance: tol,
        };
        lines.push(sentence("Lyapunov", &nonincreasing));
        if joint {
            lines.push("Joint references (the paper's variant): their extra term X has either sign, so the theory promises the balance with X, not that V decreases.".into());
        }
        if !ideal {
            lines.push(format!("Not promised for this run, whose set-up leaves the theory's assumptions: {}.", gaps.join("; ")));
        }
        let d_end = d.last().copied().unwrap_or(0.0);
        lines.push(format!(
            "Constants: V(0) = {v0:.6e} (kinetic part {:.6e}, parameter part {:.6e}), V(end) = {:.6e}, D(end) = {d_end:.6e}, smallest eigenvalue of the H_i and M_o along the run {:.6e}, smallest gain K {:.6e}.",
            trace.kinetic0,
            trace.parameter0,
            v.last().copied().unwrap_or(0.0),
            trace.min_eigenvalue,
            self.parts.k_min
        ));
        Ok(Certificate {
            theory,
            beta1: (!self.parts.laws.is_empty()).then_some(trace.parameter0),
            beta2: trace.kinetic0,
            alpha: trace.min_eigenvalue,
            mu2: Some(self.parts.k_min),
            h1_passive: None,
            h2_output_strictly_passive: None,
            v_l2_bound: None,
            lyapunov_nonincreasing: Some(nonincreasing),
            lyapunov_balance: Some(balance),
            extra_term_integral: x.last().copied(),
            assumptions_not_met: gaps,
            text: lines.join("\n"),
        })
    }

    /// Zero torque: `E(t) = E(0)`.
    fn certify_energy(&self, run: &Run, gaps: &[String]) -> Result<Certificate, SimError> {
        let t = run.log.t();
        let e = need(run, "energy")?.column(0);
        let gaps: Vec<String> = gaps.iter().filter(|g| !g.starts_with("no controller")).cloned().collect();
        let ideal = gaps.is_empty();
        let e0 = e.first().copied().unwrap_or(0.0);
        let scale = e.iter().fold(0.0f64, |a, b| a.max(b.abs())).max(1e-12);
        let tol = self.parts.tolerance * scale;
        let (w, at) = worst(t, |k| -(e[k] - e0).abs());
        let theory = "no controller (zero torque): the closed chain of arms and object keeps its total energy (the grasp wrenches do no net work on a consistent motion)".to_string();
        let balance = Inequality {
            statement: format!("E(t) = E(0) = {e0:.6e} J (arms and object, kinetic and potential)"),
            applicable: ideal,
            held: w >= -tol,
            worst_margin: w,
            worst_at: at,
            tolerance: tol,
        };
        let mut lines = vec![format!("Theory: {theory}."), sentence("Energy", &balance)];
        if !ideal {
            lines.push(format!("Not promised for this run, whose set-up leaves the theory's assumptions: {}.", gaps.join("; ")));
        }
        Ok(Certificate {
            theory,
            beta1: None,
            beta2: 0.0,
            alpha: f64::NAN,
            mu2: None,
            h1_passive: None,
            h2_output_strictly_passive: None,
            v_l2_bound: None,
            lyapunov_nonincreasing: None,
            lyapunov_balance: Some(balance),
            extra_term_integral: None,
            assumptions_not_met: gaps,
            text: lines.join("\n"),
        })
    }

    /// Adds `lyapunov` (`V`, shape `(N,)`) to the run's log and sets its certificate (see
    /// [`CooperativeLyapunov::certify`]); a run whose arrays do not allow them (a stop before the
    /// first row) is left without.
    pub fn apply(&self, run: &mut Run, gaps: &[String]) {
        if run.log.is_empty() {
            return;
        }
        let trace = if self.parts.zero_torque { None } else { self.trace(run).ok() };
        if !self.parts.zero_torque && trace.is_none() {
            return;
        }
        run.certificate = self.certify(run, trace.as_ref(), gaps).ok();
        if let Some(tr) = trace {
            if run.log.get("lyapunov").is_none() {
                run.log.series.push(Series { name: "lyapunov".into(), width: 1, scalar: true, data: tr.v });
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_quadrature_is_exact_for_lines_and_its_error_estimate_sees_curvature() {
        let t: Vec<f64> = (0..11).map(|k| 0.1 * k as f64).collect();
        let line: Vec<f64> = t.iter().map(|x| 2.0 * x + 1.0).collect();
        let (x, e) = integrate_with_error(&t, &line);
        assert!((x[10] - 2.0).abs() < 1e-14 && e < 1e-14, "{} {e}", x[10]);
        // x^2 on [0, 1]: trapezoids overestimate by h^2 / 6 = 1.667e-3, Simpson is exact
        let sq: Vec<f64> = t.iter().map(|x| x * x).collect();
        let (x, e) = integrate_with_error(&t, &sq);
        assert!((x[10] - 1.0 / 3.0 - 0.01 / 6.0).abs() < 1e-14, "{}", x[10]);
        assert!((e - 0.01 / 6.0).abs() < 1e-14, "{e}");
        // unequal intervals: Simpson's pairs are still exact for a parabola
        let t2 = [0.0, 0.1, 0.35, 0.4, 1.0];
        let sq2: Vec<f64> = t2.iter().map(|x| x * x).collect();
        let (x2, e2) = integrate_with_error(&t2, &sq2);
        let trap_error = x2[4] - 1.0 / 3.0;
        assert!((e2 - trap_error).abs() < 1e-14, "{e2} {trap_error}");
    }
}
