//! Forward dynamics: joint accelerations from torques, by CRBA, RNEA and an in-place Cholesky
//! factorisation of the mass matrix (the "inertia-matrix method").
//!
//! A [`crate::Model`]'s [`crate::Dynamics::forward_dynamics`] uses the articulated-body algorithm
//! (aba.rs), which is faster; this method stays available as [`crate::Model::forward_dynamics_crba`]
//! and is what the ABA is tested against.
//!
//! # Math
//!
//! ```text
//! b   = RNEA(q, q', 0) = C(q, q') q' + G(q) + F(q')
//! H   = L L^T                                   (Cholesky, in the workspace)
//! q'' = L^-T L^-1 (tau - b)
//! ```
//!
//! # References
//!
//! Featherstone 2008, *Rigid Body Dynamics Algorithms*, ch. 6.1 (the "inertia-matrix method").

use nalgebra::DMatrix;

use crate::crba::mass_matrix_from_transforms;
use crate::error::{singular_mass_matrix, DynamicsError};
use crate::model::Model;
use crate::rnea::{rnea_into, Terms};
use crate::workspace::Workspace;

/// Factorises the symmetric positive definite `m` in place as `L L^T` (lower triangle holds `L`)
/// and writes `1 / L_jj` into `inv_diag`, so that the solves multiply instead of divide.
///
/// # Errors
///
/// [`DynamicsError::SingularMassMatrix`] when a pivot is not positive.
pub fn cholesky_in_place(m: &mut DMatrix<f64>, inv_diag: &mut [f64]) -> Result<(), DynamicsError> {
    let n = m.nrows();
    let a = m.as_mut_slice();
    // column-major: entry (r, c) at c * n + r
    for j in 0..n {
        let mut d = a[j * n + j];
        for k in 0..j {
            d -= a[k * n + j] * a[k * n + j];
        }
        // `!(d > 0)` also catches NaN
        #[allow(clippy::neg_cmp_op_on_partial_ord)]
        if !(d > 0.0) {
            return Err(singular_mass_matrix(j, d));
        }
        let d = d.sqrt();
        let inv = 1.0 / d;
        a[j * n + j] = d;
        inv_diag[j] = inv;
        for i in j + 1..n {
            let mut s = a[j * n + i];
            for k in 0..j {
                s -= a[k * n + i] * a[k * n + j];
            }
            a[j * n + i] = s * inv;
        }
    }
    Ok(())
}

/// Solves `L L^T x = b` in place in `b`, with `L` the lower triangle of `l` and `inv_diag` the
/// reciprocals of its diagonal (from [`cholesky_in_place`]).
pub fn cholesky_solve_in_place(l: &DMatrix<f64>, inv_diag: &[f64], b: &mut [f64]) {
    let n = l.nrows();
    let a = l.as_slice();
    for i in 0..n {
        let mut s = b[i];
        for k in 0..i {
            s -= a[k * n + i] * b[k];
        }
        b[i] = s * inv_diag[i];
    }
    for i in (0..n).rev() {
        let mut s = b[i];
        for k in i + 1..n {
            s -= a[i * n + k] * b[k];
        }
        b[i] = s * inv_diag[i];
    }
}

/// `q'' = H^-1 (tau - C q' - G - F)` into `qdd` (no argument checks).
///
/// # Errors
///
/// [`DynamicsError::SingularMassMatrix`].
pub(crate) fn forward_dynamics_into(
    model: &Model,
    ws: &mut Workspace,
    q: &[f64],
    qd: &[f64],
    tau: &[f64],
    qdd: &mut [f64],
) -> Result<(), DynamicsError> {
    let mut zero = std::mem::take(&mut ws.vec_a);
    zero.iter_mut().for_each(|v| *v = 0.0);
    // b = C q' + G + F  (into qdd)
    rnea_into(model, ws, q, qd, &zero, Terms { gravity: true, joint_extras: true }, qdd);
    ws.vec_a = zero;
    let mut h = std::mem::replace(&mut ws.mat, DMatrix::zeros(0, 0));
    // the RNEA left the transforms of q in the workspace
    mass_matrix_from_transforms(model, ws, &mut h);
    let mut inv_diag = std::mem::take(&mut ws.vec_b);
    let result = cholesky_in_place(&mut h, &mut inv_diag);
    if result.is_ok() {
        for (x, t) in qdd.iter_mut().zip(tau) {
            *x = t - *x;
        }
        cholesky_solve_in_place(&h, &inv_diag, qdd);
    }
    ws.vec_b = inv_diag;
    ws.mat = h;
    result
}
