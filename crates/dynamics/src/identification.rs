//! Least-squares identification of base parameters from measured motion and torque: the
//! estimate, its standard deviations and the condition number of the stacked regressor.
//!
//! # Math
//!
//! ```text
//! W = [Y_b(q_1, q'_1, q'_1, q''_1); ...; Y_b(q_N, ...)]   (N n x r),   y = [tau_1; ...; tau_N]
//! W = U S V^T (thin SVD),   theta_b^ = V S^-1 U^T y                      (least squares)
//! sigma^2 = |y - W theta_b^|^2 / (N n - r)                               (residual variance)
//! cov(theta_b^) = sigma^2 (W^T W)^-1 = sigma^2 V S^-2 V^T,   std_i = sqrt(cov_ii)
//! cond(W) = s_max / s_min
//! ```
//!
//! The standard deviations assume torque errors that are independent, of one variance and zero
//! mean (ordinary least squares); a regressor with condition number `1e4` and more says the motion
//! does not excite some base parameter (its deviation is then large).
//!
//! # References
//!
//! Gautier & Khalil 1990, "Exciting trajectories for the identification of base inertial
//! parameters of robots"; Khalil & Dombre 2002, sec. 12.4-12.5; Golub & Van Loan 2013, sec. 5.5.

use nalgebra::{DMatrix, DVector};

use crate::base_parameters::BaseParameters;
use crate::dynamics::Dynamics;
use crate::error::DynamicsError;

/// The result of [`least_squares`]: the estimate and how well the data determine it.
#[derive(Clone, Debug, PartialEq)]
pub struct Identification {
    /// The least-squares estimate (`r`).
    pub values: Vec<f64>,
    /// The standard deviation of each estimate, `sqrt(sigma^2 [(W^T W)^-1]_ii)` (`r`); infinite
    /// for a direction the data do not determine.
    pub std: Vec<f64>,
    /// The covariance `sigma^2 (W^T W)^-1` (`r x r`).
    pub covariance: DMatrix<f64>,
    /// `s_max / s_min` of the stacked regressor (infinite when it is rank deficient).
    pub condition_number: f64,
    /// The residual standard deviation `sigma`.
    pub residual_std: f64,
    /// Rows of the stacked regressor, `N n`.
    pub rows: usize,
}

/// The least-squares solution of `w theta = y` with its standard deviations and the condition
/// number of `w` (see the module's equations).
///
/// Singular values below `max(m, r) eps s_max` count as zero: the estimate is then the one of
/// least norm, the deviations along that direction are infinite and so is the condition number.
///
/// # Errors
///
/// [`DynamicsError::Shape`] if `y` does not have one entry per row of `w`, or `w` has no more rows
/// than columns (no residual variance).
pub fn least_squares(w: &DMatrix<f64>, y: &[f64]) -> Result<Identification, DynamicsError> {
    let (m, r) = w.shape();
    crate::error::check_vector("tau", y, m)?;
    if m <= r {
        return Err(DynamicsError::Shape {
            argument: "regressor".into(),
            expected: format!("more rows than its {r} columns (N dof > {r})"),
            actual: format!("({m}, {r})"),
        });
    }
    let svd = w.clone().svd(true, true);
    let (Some(u), Some(v_t)) = (svd.u.as_ref(), svd.v_t.as_ref()) else {
        return Err(DynamicsError::Shape { argument: "regressor".into(), expected: "a matrix whose SVD converges".into(), actual: format!("({m}, {r})") });
    };
    let s = &svd.singular_values;
    let s_max = s.iter().copied().fold(0.0, f64::max);
    let cutoff = (m.max(r) as f64) * f64::EPSILON * s_max;
    let yv = DVector::from_column_slice(y);
    // theta = V S^+ U^T y
    let uty = u.transpose() * &yv;
    let mut theta = DVector::zeros(r);
    let mut inv_s2 = vec![0.0; s.len()];
    for k in 0..s.len() {
        if s[k] > cutoff {
            theta += v_t.row(k).transpose() * (uty[k] / s[k]);
            inv_s2[k] = 1.0 / (s[k] * s[k]);
        } else {
            inv_s2[k] = f64::INFINITY;
        }
    }
    let residual = &yv - w * &theta;
    let sigma2 = residual.norm_squared() / (m - r) as f64;
    // cov = sigma^2 V S^-2 V^T (a zero singular value: infinite variance along its direction)
    let mut covariance = DMatrix::<f64>::zeros(r, r);
    for k in 0..s.len() {
        let vk = v_t.row(k);
        for i in 0..r {
            for j in 0..r {
                let t = vk[i] * vk[j];
                if t != 0.0 {
                    covariance[(i, j)] += sigma2 * inv_s2[k] * t;
                }
            }
        }
    }
    let std = (0..r).map(|i| covariance[(i, i)].sqrt()).collect();
    let s_min = s.iter().copied().fold(f64::INFINITY, f64::min);
    let condition_number = if s_min > cutoff { s_max / s_min } else { f64::INFINITY };
    Ok(Identification { values: theta.as_slice().to_vec(), std, covariance, condition_number, residual_std: sigma2.sqrt(), rows: m })
}

/// Identifies the base parameters `base` of `arm` from `N` measured rows of positions,
/// velocities, accelerations and torques (`q`, `qd`, `qdd`, `tau`, each `N n` row-major): the
/// base inverse-dynamics regressors `Y_b(q_k, q'_k, q'_k, q''_k)` stacked, then [`least_squares`].
///
/// # Errors
///
/// [`DynamicsError::Shape`] for lengths that are not `N n` for one `N`, a `base` of another arm,
/// or `N n <= r`; any error of the regressor (naming the argument at fault).
pub fn identify(arm: &dyn Dynamics, base: &BaseParameters, q: &[f64], qd: &[f64], qdd: &[f64], tau: &[f64]) -> Result<Identification, DynamicsError> {
    let (n, p, r) = (arm.dof(), arm.num_parameters(), base.count());
    if base.map.ncols() != p {
        return Err(DynamicsError::Shape { argument: "base".into(), expected: format!("a base parameter set of {p} standard parameters"), actual: format!("one of {}", base.map.ncols()) });
    }
    let rows = q.len() / n.max(1);
    for (name, x) in [("q", q), ("qd", qd), ("qdd", qdd), ("tau", tau)] {
        crate::error::check_vector(name, x, rows * n)?;
    }
    let mut column_map = vec![crate::regressor::SKIP; p];
    for (b, &k) in base.independent.iter().enumerate() {
        column_map[k] = b;
    }
    let mut ws = arm.workspace();
    let mut y_b = DMatrix::zeros(n, r);
    let mut w = DMatrix::zeros(rows * n, r);
    for k in 0..rows {
        let at = k * n..(k + 1) * n;
        arm.regressor_columns(&mut ws, &q[at.clone()], &qd[at.clone()], &qd[at.clone()], &qdd[at], &column_map, &mut y_b)?;
        w.view_mut((k * n, 0), (n, r)).copy_from(&y_b);
    }
    least_squares(&w, tau)
}
