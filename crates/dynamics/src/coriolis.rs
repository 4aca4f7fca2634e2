//! The Christoffel Coriolis matrix `C(q, q')` by one forward and one backward sweep in world
//! coordinates (O(n d) for depth `d`), and the bilinear Coriolis term `C(q, x) y` by a polarised
//! Newton-Euler pass (O(n), for the Slotine-Li torque).
//!
//! The Christoffel form is the unique `C` with `C(q, x) y = C(q, y) x` (the symbols `Gamma_ijk` are
//! symmetric in `j, k`) and `C(q, x) x` equal to the Coriolis and centrifugal torque. Both
//! constructions give exactly that `C`, and with it `H' = C + C^T`, so `x^T (H' - 2C) x = 0`.
//!
//! # Math
//!
//! The matrix. With world-coordinate joint axes `S_i`, body velocities `v_i`, body inertias `I_i`
//! and `J_k` the Jacobian of body `k`, `H = sum_k J_k^T I_k J_k` and
//! `C = sum_k J_k^T (I_k J_k' + B_k J_k)` with the body Coriolis matrix
//! `B_k = ((v_k x*) I_k - I_k (v_k x) + (I_k v_k) xbar) / 2 = (I_k' + (h_k) xbar) / 2`
//! (`h_k = I_k v_k`, `(h xbar) m = m x* h`; `I_k'` symmetric, `h xbar` skew, so `B + B^T = I'`
//! and `C + C^T = H'`). The antisymmetric part of `B` cancels that of `J' y`, which makes it the
//! Christoffel `C`. Since column `j` of `J_k` is `S_j` for every ancestor `j` of `k`, the sums
//! collapse onto composite (subtree) quantities:
//!
//! ```text
//! forward:   v_i = v_p + S_i q'_i,   S_i' = v_p x S_i,   h_i = I_i v_i          (world coordinates)
//!            I_i' = v_i x* I_i - I_i v_i x:   m' = 0,   (m c)' = w x h + m u,
//!                   I_o' = [w] I_o - I_o [w] + 2 (u . h) 1 - h u^T - u h^T     (v_i = (w, u), h = m c)
//! backward:  I^C_i, I'^C_i, h^C_i: sums over the subtree of i (one addition into the parent)
//!            F1 = I^C S_i' + (I'^C S_i + S_i x* h^C) / 2,   F2 = I^C S_i,   F3 = (I'^C S_i - S_i x* h^C) / 2
//!            C_ii = S_i . F1;   for every strict ancestor j of i:
//!            C_ji = S_j . F1,   C_ij = S_j' . F2 + S_j . F3
//! ```
//! Entries of joints on different branches are zero. Rotor inertia (constant) and friction have no
//! share in `C`.
//!
//! The bilinear term. Polarising the velocity products of the RNEA:
//!
//! ```text
//! v_i = X_i v_p + S_i x_i,   w_i = X_i w_p + S_i y_i
//! a_i = X_i a_p + S_i z_i + (v_i x S_i y_i + w_i x S_i x_i) / 2           (a_root = -g or 0)
//! f_i = I_i a_i + (v_i x* I_i w_i + w_i x* I_i v_i) / 2
//! tau_i = S_i^T f_i,   f_p += X_i^T f_i
//! ```
//! gives `tau = H(q) z + C(q, x) y + [G(q)]`.
//!
//! # References
//!
//! Echeandia & Wensing 2021, "Numerical methods to compute the Coriolis matrix and Christoffel
//! symbols for rigid-body systems", J. Comput. Nonlinear Dynam. 16(9) (the composite `I^C`, `B^C`
//! recursion, Algorithm 1; here in world coordinates with `B^C` kept as `I'^C` and `h^C`);
//! Niemeyer & Slotine 1991, "Performance in adaptive manipulator control" (modified Newton-Euler);
//! Featherstone 2008, *Rigid Body Dynamics Algorithms*, ch. 2.9 (`I' = v x* I - I v x`);
//! Kelly, Carelli & Ortega 1989, Property 1.

use nalgebra::{DMatrix, Matrix3, Vector3};

use crate::model::Model;
use crate::rnea::{gravity_motion, update_transforms};
use crate::spatial::{Force, Motion, SpatialInertia};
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
        ws.f[i] = inertia.mul_motion(&a) + Force::new(gyro.ang * 0.5, gyro.lin * 0.5);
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

/// `I' = v x* I - I v x` of a world-coordinate rigid-body inertia moving with `v = (w, u)`, as an
/// inertia-shaped triple (its mass entry is `m' = 0`): `(m c)' = w x h + m u` and
/// `I_o' = [w] I_o - I_o [w] + 2 (u . h) 1 - h u^T - u h^T`.
#[inline(always)]
fn inertia_rate(inertia: &SpatialInertia, v: &Motion) -> SpatialInertia {
    let (w, u, h) = (&v.ang, &v.lin, &inertia.h);
    // M = [w] I_o column by column; [w] I_o - I_o [w] = M + M^T (I_o symmetric)
    let io = &inertia.i_o;
    let m = Matrix3::from_columns(&[w.cross(&io.column(0).into_owned()), w.cross(&io.column(1).into_owned()), w.cross(&io.column(2).into_owned())]);
    let uh = 2.0 * u.dot(h);
    let mut i_o = Matrix3::zeros();
    for a in 0..3 {
        for b in a..3 {
            let mut x = m[(a, b)] + m[(b, a)] - h[a] * u[b] - u[a] * h[b];
            if a == b {
                x += uh;
            }
            i_o[(a, b)] = x;
            i_o[(b, a)] = x;
        }
    }
    SpatialInertia { mass: 0.0, h: w.cross(h) + u * inertia.mass, i_o }
}

/// `S` of a joint in world coordinates, from its body's `^i X_0`: `(E^T a, r x E^T a)` revolute,
/// `(0, E^T a)` prismatic (`r` the body origin in world coordinates).
#[inline(always)]
fn world_subspace(model: &Model, ws: &Workspace, i: usize) -> Motion {
    use crate::model::{AxisKind, JointKind};
    let joint = &model.joints[i];
    let x = &ws.x_world[i];
    // E^T a: for a coordinate axis, a row of E
    let axis: Vector3<f64> = match joint.axis_kind {
        AxisKind::X => x.rot.row(0).transpose(),
        AxisKind::Y => x.rot.row(1).transpose(),
        AxisKind::Z => x.rot.row(2).transpose(),
        AxisKind::General => x.rot.tr_mul(&joint.axis),
    };
    match joint.kind {
        JointKind::Revolute => Motion::new(axis, x.trans.cross(&axis)),
        JointKind::Prismatic => Motion::new(Vector3::zeros(), axis),
    }
}

/// `C(q, q')` into `c` (n x n, sized; no argument checks).
pub(crate) fn coriolis_matrix_into(model: &Model, ws: &mut Workspace, q: &[f64], qd: &[f64], c: &mut DMatrix<f64>) {
    let n = model.dof();
    update_transforms(model, ws, q);
    // forward: world transforms, axes and their rates, velocities, inertias, momenta, inertia rates
    for (i, joint) in model.joints.iter().enumerate() {
        let v_parent = match joint.parent {
            Some(p) => {
                ws.x_world[i] = ws.x_up[i].compose(&ws.x_world[p]);
                ws.v[p]
            }
            None => {
                ws.x_world[i] = ws.x_up[i];
                Motion::ZERO
            }
        };
        let s = world_subspace(model, ws, i);
        // S_i' = v_p x S_i (= v_i x S_i)
        ws.w[i] = v_parent.cross_motion(&s);
        let v = v_parent + s.scale(qd[i]);
        let inertia = joint.inertia.transform_to_parent(&ws.x_world[i]);
        ws.f[i] = inertia.mul_motion(&v);
        ws.dic[i] = inertia_rate(&inertia, &v);
        ws.ic[i] = inertia;
        ws.proj[i] = s;
        ws.v[i] = v;
    }
    // backward: composites, then the row and column of each joint against its ancestors
    let data = c.as_mut_slice();
    data.fill(0.0);
    for i in (0..n).rev() {
        let (s, sd) = (ws.proj[i], ws.w[i]);
        let (ic, dic, hc) = (&ws.ic[i], &ws.dic[i], &ws.f[i]);
        let f2 = ic.mul_motion(&s);
        let ds = dic.mul_motion(&s);
        let sh = s.cross_force(hc);
        let f1 = ic.mul_motion(&sd) + (ds + sh).scale(0.5);
        let f3 = (ds - sh).scale(0.5);
        // column-major: C_rk at data[k n + r]
        data[i * n + i] = s.dot(&f1);
        let mut j = i;
        while let Some(p) = model.joints[j].parent {
            j = p;
            data[i * n + j] = ws.proj[j].dot(&f1);
            data[j * n + i] = ws.w[j].dot(&f2) + ws.proj[j].dot(&f3);
        }
        if let Some(p) = model.joints[i].parent {
            let (ic, dic, hc) = (ws.ic[i], ws.dic[i], ws.f[i]);
            ws.ic[p] += ic;
            ws.dic[p] += dic;
            ws.f[p] += hc;
        }
    }
}
