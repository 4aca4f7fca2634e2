//! Passivity certificates along a run: the inner products of KCO89's feedback loop, the bounds of
//! Theorem 3 and Propositions 5-7, and a plain statement of whether each held.
//!
//! # Math
//!
//! The error model `H (q'' - f1) + C (q' - f2) = Phi theta~ - K_D f3` is the feedback loop of
//! `H2: Phi theta~ -> v` (arm plus controller) and `H1: -v -> Phi theta~` (the update law), with
//! `<x, y>_T = int_0^T x^T y dt`. Integrated with the run:
//!
//! ```text
//! h2_supply(T) = <Phi theta~, v>_T,   h1_supply(T) = <-v, Phi theta~>_T = -h2_supply(T),
//! v_norm2(T) = ||v||^2_T
//! ```
//!
//! The inequalities checked at every logged `T`:
//!
//! ```text
//! H1 passive:                  <-v, Phi theta~>_T >= -beta1,   beta1 = theta~(0)^T Gamma^-1 theta~(0) / 2
//!                              (gradient law; K_I for the PI law of eq. 4.5)
//! H2 output strictly passive:  <Phi theta~, v>_T >= -beta2 + mu2 ||v||^2_T,
//!                              beta2 = v(0)^T H(q(0)) v(0) / 2,
//!                              mu2 = lambda alpha     (KCO89 law, Proposition 5; alpha = min_t lambda_min(H(q(t))))
//!                              mu2 = min_i K_D,ii     (Slotine-Li, Sadegh-Horowitz: H s' + C s + K_D s = Phi theta~)
//! Theorem 3 (both together):   ||v||^2_T <= (beta1 + beta2) / mu2
//! Lyapunov:                    V(t_{k+1}) - V(t_k) <= tol max(V(0), tiny)
//! ```
//!
//! An inequality is *applicable* when the theory promises it for this run: the true parameters
//! are known, the plant has no unmodelled effect (friction, disturbance, payload change,
//! saturation), the controller runs in continuous time on the measured velocity, and the law is
//! one for which the constant is known. The numbers are reported either way.
//!
//! # References
//!
//! Kelly, Carelli & Ortega 1989, Theorem 3, Propositions 5-7, eqs. 3.11, 4.5, 4.8;
//! Desoer & Vidyasagar 1975, *Feedback Systems: Input-Output Properties*, ch. VI (passivity).

use serde::Serialize;

use crate::log::Run;
use crate::lyapunov::largest_increase;

/// Which constant makes the arm-plus-controller block output strictly passive.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub enum StrictPassivity {
    /// `mu2 = lambda alpha`: the KCO89 law's filter pole `lambda` (Proposition 5).
    FilterPole {
        /// The filter pole `lambda` (1/s).
        lambda: f64,
    },
    /// `mu2 = min_i K_D,ii`: the damping of a Slotine-Li-type controller.
    Damping {
        /// `min_i K_D,ii`.
        k_d_min: f64,
    },
    /// Not known for this controller (computed torque, a user's own).
    Unknown,
}

/// What the monitors and the certificate need besides the log.
#[derive(Clone, Debug, PartialEq)]
pub struct MonitorConfig {
    /// Integrate `<Phi theta~, v>_T` and `||v||^2_T` and log `storage`, `lyapunov`, `h_min_eig`
    /// (needs the true parameters in the controller's parameterisation).
    pub enabled: bool,
    /// `Gamma^-1` of the law, row-major `p x p` (gradient `Gamma`, PI `K_I`), where known: gives
    /// `lyapunov` and `beta1`.
    pub gain_inverse: Option<Vec<f64>>,
    /// The strict-passivity constant of the controller.
    pub strict: StrictPassivity,
    /// Relative tolerance of the Lyapunov check (integration error).
    pub lyapunov_tolerance: f64,
    /// Absolute slack allowed in the passivity inequalities (integration error), relative to
    /// `1 + beta1 + beta2`.
    pub passivity_tolerance: f64,
    /// The theory that applies to the controller at hand, in words (from the registry,
    /// [`crate::registry::ControllerKind::theory`]); the certificate's first line.
    pub theory: &'static str,
}

impl Default for MonitorConfig {
    /// Enabled, no gain, unknown strict passivity, tolerances `1e-6` and `1e-6`.
    fn default() -> Self {
        MonitorConfig {
            enabled: true,
            gain_inverse: None,
            strict: StrictPassivity::Unknown,
            lyapunov_tolerance: 1e-6,
            passivity_tolerance: 1e-6,
            theory: "KCO89 Theorem 3 for a controller of the structure tau = Phi theta^ - K_D f3 (a user's own: its constants are not known)",
        }
    }
}

/// One inequality checked along a run.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Inequality {
    /// The inequality, in words and symbols.
    pub statement: String,
    /// Whether the theory promises it for this run.
    pub applicable: bool,
    /// Whether it held at every logged instant (within the tolerance).
    pub held: bool,
    /// The smallest margin `lhs - rhs` over the logged instants (>= 0 when it held exactly).
    pub worst_margin: f64,
    /// Where the smallest margin was reached (s).
    pub worst_at: f64,
    /// The slack allowed for integration error.
    pub tolerance: f64,
}

/// The passivity and Lyapunov certificate of a run.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Certificate {
    /// The theory applied, in words (which theorem, which constants).
    pub theory: String,
    /// `beta1 = theta~(0)^T Gamma^-1 theta~(0) / 2` (when the gain is known).
    pub beta1: Option<f64>,
    /// `beta2 = v(0)^T H(q(0)) v(0) / 2`.
    pub beta2: f64,
    /// `alpha = min_t lambda_min(H(q(t)))` over the logged instants.
    pub alpha: f64,
    /// `mu2` (when the controller's constant is known).
    pub mu2: Option<f64>,
    /// `<-v, Phi theta~>_T >= -beta1`.
    pub h1_passive: Option<Inequality>,
    /// `<Phi theta~, v>_T >= -beta2 + mu2 ||v||^2_T`.
    pub h2_output_strictly_passive: Option<Inequality>,
    /// `||v||^2_T <= (beta1 + beta2) / mu2` (the conclusion of Theorem 3).
    pub v_l2_bound: Option<Inequality>,
    /// `V` does not increase (when `V` is logged).
    pub lyapunov_nonincreasing: Option<Inequality>,
    /// A cooperative run's balance `V(t) + D(t) - X(t) = V(0)` (`D` the dissipation integral,
    /// `X` the joint variant's extra term; `<=` under switching sigma), or a zero-torque run's
    /// `E(t) = E(0)` (crate::cooperative_lyapunov); `None` for one arm.
    pub lyapunov_balance: Option<Inequality>,
    /// A cooperative run's `X(T) = int sum_i (G_i^T nu_r - J_i q'_ir)^T (F_id - F_i)`: the
    /// joint-reference variant's extra term, integrated (zero for consistent references).
    pub extra_term_integral: Option<f64>,
    /// Why the theory promises nothing for this run (empty when it promises what it states).
    pub assumptions_not_met: Vec<String>,
    /// Everything above as sentences, one per line.
    pub text: String,
}

fn column<'a>(run: &'a Run, name: &str) -> Option<&'a [f64]> {
    run.log.get(name).map(|s| s.data.as_slice())
}

/// The smallest margin over the rows (a NaN counts as the worst) and its time.
pub(crate) fn worst(t: &[f64], margin: impl Fn(usize) -> f64) -> (f64, f64) {
    let mut w = f64::INFINITY;
    let mut at = 0.0;
    for (k, &tk) in t.iter().enumerate() {
        let m = margin(k);
        if m < w || m.is_nan() {
            w = m;
            at = tk;
        }
    }
    (w, at)
}

/// One inequality of a certificate in words.
pub(crate) fn sentence(name: &str, q: &Inequality) -> String {
    // "did NOT hold" only where the theory promised it: elsewhere a negative margin is a
    // measurement of how far the run is from the ideal, not a failure
    let verdict = match (q.held, q.applicable) {
        (true, _) => "held",
        (false, true) => "did NOT hold",
        (false, false) => "was not met",
    };
    let promise = if q.applicable { "promised for this run" } else { "not promised for this run (see below)" };
    format!("{name}: {} {verdict} (worst margin {:.3e} at t = {:.4} s; tolerance {:.1e}; {promise}).", q.statement, q.worst_margin, q.worst_at, q.tolerance)
}



/// The certificate of `run`, from its monitor arrays; `None` when the run has none.
///
/// `gaps` says why the run does not satisfy the theory's assumptions (see the module
/// documentation; empty when it does): the engine gives them from the plant effects, the
/// sensors, the torque limits, the mode and the velocity source. With gaps, no inequality is
/// promised and the certificate says which assumptions are missing.
pub fn certify(run: &Run, config: &MonitorConfig, gaps: &[String]) -> Option<Certificate> {
    let ideal = gaps.is_empty();
    let t = column(run, "t")?;
    let h2 = column(run, "h2_supply")?;
    let h1 = column(run, "h1_supply")?;
    let vn = column(run, "v_norm2")?;
    let storage = column(run, "storage")?;
    let eig = column(run, "h_min_eig")?;
    if t.is_empty() {
        return None;
    }
    let beta2 = storage[0];
    let alpha = eig.iter().copied().fold(f64::INFINITY, f64::min);
    let beta1 = match (&config.gain_inverse, run.info.theta_true.as_ref(), run.log.get("theta_hat")) {
        (Some(g), Some(theta), Some(th)) if th.rows() > 0 => {
            let tt: Vec<f64> = th.row(0).iter().zip(theta).map(|(a, b)| a - b).collect();
            let p = tt.len();
            (g.len() == p * p).then(|| {
                let mut acc = 0.0;
                for i in 0..p {
                    for j in 0..p {
                        acc += tt[i] * g[i * p + j] * tt[j];
                    }
                }
                0.5 * acc
            })
        }
        _ => None,
    };
    let mu2 = match config.strict {
        StrictPassivity::FilterPole { lambda } => Some(lambda * alpha),
        StrictPassivity::Damping { k_d_min } => Some(k_d_min),
        StrictPassivity::Unknown => None,
    };
    let tol = config.passivity_tolerance * (1.0 + beta1.unwrap_or(0.0) + beta2);
    let mut lines = vec![format!("Theory: {}.", config.theory)];
    let h1_passive = beta1.map(|b1| {
        let (w, at) = worst(t, |k| h1[k] + b1);
        let q = Inequality {
            statement: format!("H1 (update law) passive: <-v, Phi theta~>_T >= -beta1 = {:.6e}", -b1),
            applicable: ideal,
            held: w >= -tol,
            worst_margin: w,
            worst_at: at,
            tolerance: tol,
        };
        lines.push(sentence("H1", &q));
        q
    });
    let h2_output_strictly_passive = mu2.map(|m2| {
        let (w, at) = worst(t, |k| h2[k] + beta2 - m2 * vn[k]);
        let q = Inequality {
            statement: format!("H2 (arm + controller) output strictly passive: <Phi theta~, v>_T >= -beta2 + mu2 ||v||^2_T with beta2 = {beta2:.6e}, mu2 = {m2:.6e}"),
            applicable: ideal,
            held: w >= -tol,
            worst_margin: w,
            worst_at: at,
            tolerance: tol,
        };
        lines.push(sentence("H2", &q));
        q
    });
    let v_l2_bound = match (beta1, mu2) {
        (Some(b1), Some(m2)) if m2 > 0.0 => {
            let bound = (b1 + beta2) / m2;
            let (w, at) = worst(t, |k| bound - vn[k]);
            let q = Inequality {
                statement: format!("Theorem 3: ||v||^2_T <= (beta1 + beta2) / mu2 = {bound:.6e}"),
                applicable: ideal,
                held: w >= -tol / m2,
                worst_margin: w,
                worst_at: at,
                tolerance: tol / m2,
            };
            lines.push(sentence("v in L2", &q));
            Some(q)
        }
        _ => None,
    };
    let lyapunov_nonincreasing = column(run, "lyapunov").map(|v| {
        let (inc, at) = largest_increase(t, v);
        let ltol = config.lyapunov_tolerance * v[0].abs().max(1e-12);
        let q = Inequality {
            statement: "Lyapunov function V = v^T H v / 2 + theta~^T Gamma^-1 theta~ / 2 does not increase".into(),
            applicable: ideal && beta1.is_some() && mu2.is_some(),
            held: inc <= ltol,
            worst_margin: -inc,
            worst_at: at,
            tolerance: ltol,
        };
        lines.push(sentence("Lyapunov", &q));
        q
    });
    if !ideal {
        lines.push(format!("Not promised for this run, whose set-up leaves the theory's assumptions: {}.", gaps.join("; ")));
    }
    lines.push(format!("Constants: alpha = {alpha:.6e} (smallest eigenvalue of H along the run), beta2 = {beta2:.6e}{}{}.",
        beta1.map_or(String::new(), |b| format!(", beta1 = {b:.6e}")),
        mu2.map_or(String::new(), |m| format!(", mu2 = {m:.6e}"))));
    Some(Certificate { theory: config.theory.to_string(), beta1, beta2, alpha, mu2, h1_passive, h2_output_strictly_passive, v_l2_bound, lyapunov_nonincreasing, lyapunov_balance: None, extra_term_integral: None, assumptions_not_met: gaps.to_vec(), text: lines.join("\n") })
}
