//! The joint-space mass matrix by the composite-rigid-body algorithm (CRBA).
//!
//! # Math
//!
//! ```text
//! I^c_i = I_i;   backward: I^c_p += X_i^T I^c_i X_i
//! H_ii  = S_i^T I^c_i S_i + I_a,i
//! F = I^c_i S_i;  for each ancestor j of i:  F = X^T F (up one level),  H_ji = H_ij = S_j^T F
//! ```
//!
//! # References
//!
//! Featherstone 2008, *Rigid Body Dynamics Algorithms*, ch. 6.2, table 6.2.

use nalgebra::DMatrix;

use crate::model::Model;
use crate::rnea::update_transforms;
use crate::workspace::Workspace;

/// `H(q)` into `h` (n x n, already sized; no argument checks).
pub(crate) fn mass_matrix_into(model: &Model, ws: &mut Workspace, q: &[f64], h: &mut DMatrix<f64>) {
    update_transforms(model, ws, q);
    mass_matrix_from_transforms(model, ws, h);
}

/// `H(q)` into `h` with `ws.x_up` already set for `q`.
pub(crate) fn mass_matrix_from_transforms(model: &Model, ws: &mut Workspace, h: &mut DMatrix<f64>) {
    let n = model.dof();
    // entries between bodies on different branches stay zero
    h.as_mut_slice().fill(0.0);
    for (i, joint) in model.joints.iter().enumerate() {
        ws.ic[i] = joint.inertia;
    }
    // I^c_p += X_i^T I^c_i X_i
    for i in (0..n).rev() {
        if let Some(p) = model.joints[i].parent {
            let up = ws.ic[i].transform_to_parent(&ws.x_up[i]);
            ws.ic[p] += up;
        }
    }
    let data = h.as_mut_slice();
    for i in 0..n {
        let joint = &model.joints[i];
        // F = I^c_i S_i;  H_ii = S_i^T F + I_a,i
        let mut f = ws.ic[i].mul_motion(&joint.motion_subspace());
        data[i * n + i] = joint.project(&f) + model.rotor_inertia[i];
        let mut j = i;
        while let Some(p) = model.joints[j].parent {
            // F = X_j^T F;  H_pi = H_ip = S_p^T F
            f = ws.x_up[j].inv_apply_force(&f);
            j = p;
            let hji = model.joints[j].project(&f);
            data[i * n + j] = hji;
            data[j * n + i] = hji;
        }
    }
}
