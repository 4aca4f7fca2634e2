//! The Christoffel Coriolis matrix `C(q, q')` and the bilinear Coriolis term `C(q, x) y`, by a
//! polarised Newton-Euler recursion, O(n) per product.
//!
//! The Christoffel form is the unique `C` with `C(q, x) y = C(q, y) x` (the symbols `Gamma_ijk` are
//! symmetric in `j, k`) and `C(q, x) x` equal to the Coriolis and centrifugal torque. Polarising the
//! velocity-product terms of the RNEA therefore gives `C(q, x) y` exactly; it also gives
//! `x^T (H' - 2C) x = 0`.
//!
//! # Math
//!
//! ```text
//! v_i = X_i v_p + S_i x_i,   w_i = X_i w_p + S_i y_i
//! a_i = X_i a_p + S_i z_i + (v_i x S_i y_i + w_i x S_i x_i) / 2           (a_root = -g or 0)
//! f_i = I_i a_i + (v_i x* I_i w_i + w_i x* I_i v_i) / 2
//! tau_i = S_i^T f_i,   f_p += X_i^T f_i
//! ```
//! gives `tau = H(q) z + C(q, x) y + [G(q)]`. The matrix is assembled column by column,
//! `C(q, q') e_k`, which costs O(n^2).
//!
//! # References
//!
//! Niemeyer & Slotine 1991, "Performance in adaptive manipulator control" (modified Newton-Euler);
//! Echeandia & Wensing 2021, "Numerical methods to compute the Coriolis matrix and Christoffel
//! symbols for rigid-body systems"; Kelly, Carelli & Ortega 1989, Property 1.

use nalgebra::DMatrix;

use crate::model::Model;
use crate::rnea::{gravity_motion, update_transforms};
use crate::spatial::Motion;
use crate::workspace::Workspace;

/// Body velocities `v_i = J_i x` into `ws.v` (call after [`update_transforms`]).
#[inline]
pub(crate) fn update_velocities(model: &Model, ws: &mut Workspace, x: &[f64]) {
    for (i, joint) in model.joints.iter().enumerate() {
        let vj = joint.motion_subspace().scale(x[i]);
        ws.v[i] = match joint.parent {
            Some(p) => ws.x_up[i].apply_motion(&ws.v[p]) + vj,
            None => vj,
        };
    }
}

/// `tau = H(q) z + C(q, x) y + [G(q)]` with `ws.x_up` and `ws.v` (velocities for `x`) already set.
/// `z = None` means zero. No rotor or friction terms.
pub(crate) fn polarised_pass(model: &Model, ws: &mut Workspace, x: &[f64], y: &[f64], z: Option<&[f64]>, gravity: bool, tau: &mut [f64]) {
    let a_root = if gravity { gravity_motion(model) } else { Motion::ZERO };
    for (i, joint) in model.joints.iter().enumerate() {
        let xi = &ws.x_up[i];
        let s = joint.motion_subspace();
        let sy = s.scale(y[i]);
        let sx = s.scale(x[i]);
        let v = ws.v[i];
        // w_i = X_i w_p + S y_i
        let (w, a_p) = match joint.parent {
            Some(p) => (xi.apply_motion(&ws.w[p]) + sy, xi.apply_motion(&ws.a[p])),
            None => (sy, xi.apply_motion(&a_root)),
        };
        // a_i = X_i a_p + S z_i + (v_i x S y_i + w_i x S x_i) / 2
        let mut a = a_p + (v.cross_motion(&sy) + w.cross_motion(&sx)).scale(0.5);
        if let Some(z) = z {
            a += s.scale(z[i]);
        }
        // f_i = I a_i + (v x* I w + w x* I v) / 2
        let inertia = &joint.inertia;
        let iv = inertia.mul_motion(&v);
        let iw = inertia.mul_motion(&w);
        let gyro = v.cross_force(&iw) + w.cross_force(&iv);
        ws.f[i] = inertia.mul_motion(&a) + crate::spatial::Force::new(gyro.ang * 0.5, gyro.lin * 0.5);
        ws.w[i] = w;
        ws.a[i] = a;
    }
    for i in (0..model.dof()).rev() {
        let joint = &model.joints[i];
        tau[i] = joint.project(&ws.f[i]);
        if let Some(p) = joint.parent {
            let fp = ws.x_up[i].inv_apply_force(&ws.f[i]);
            ws.f[p] += fp;
        }
    }
}

/// `C(q, q')` into `c` (n x n, sized; no argument checks).
pub(crate) fn coriolis_matrix_into(model: &Model, ws: &mut Workspace, q: &[f64], qd: &[f64], c: &mut DMatrix<f64>) {
    update_transforms(model, ws, q);
    update_velocities(model, ws, qd);
    let n = model.dof();
    let mut e = std::mem::take(&mut ws.vec_a);
    let mut col = std::mem::take(&mut ws.vec_b);
    e.iter_mut().for_each(|v| *v = 0.0);
    for k in 0..n {
        // column k = C(q, q') e_k
        e[k] = 1.0;
        polarised_pass(model, ws, qd, &e, None, false, &mut col);
        e[k] = 0.0;
        for (r, value) in col.iter().enumerate() {
            c[(r, k)] = *value;
        }
    }
    ws.vec_a = e;
    ws.vec_b = col;
}
