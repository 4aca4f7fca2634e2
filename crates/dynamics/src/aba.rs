//! Forward dynamics by the articulated-body algorithm (ABA), O(n): joint accelerations from torques
//! in three passes over the tree, with no mass matrix.
//!
//! # Math
//!
//! Table 7.1 of Featherstone 2008 with every spatial quantity in world (root) coordinates, so that
//! the backward pass adds articulated inertias without transforming them (`X^T I^a X` of the body
//! coordinate form is one 6 x 6 congruence per body; moving each rigid inertia to world coordinates
//! once in the first pass is cheaper). `S_i` is joint `i`'s motion subspace in world coordinates;
//! it moves with the body, `dS_i/dt = v_i x S_i`, which gives the velocity-product term `c_i`.
//!
//! ```text
//! forward (i = 0 .. n-1, p = parent(i)):
//!   ^iX_0 = X_J(q_i) X_T,i ^pX_0;   S_i = ^0X_i S_i,body
//!   v_i   = v_p + S_i q'_i                            (v_root = 0)
//!   c_i   = v_i x S_i q'_i
//!   I^A_i = ^iX_0^T I_i ^iX_0;   p^A_i = v_i x* I^A_i v_i
//! backward (i = n-1 .. 0):
//!   U_i = I^A_i S_i
//!   D_i = S_i^T U_i + I_a,i
//!   u_i = tau_i - F_v,i q'_i - F_c,i sign(q'_i) - S_i^T p^A_i
//!   I^a_i = I^A_i - U_i D_i^-1 U_i^T;   p^a_i = p^A_i + I^a_i c_i + U_i D_i^-1 u_i
//!   I^A_p += I^a_i;   p^A_p += p^a_i
//! forward (i = 0 .. n-1):
//!   a'_i  = a_p + c_i                                 (a_root = -g: gravity as a base acceleration)
//!   q''_i = D_i^-1 (u_i - U_i^T a'_i)
//!   a_i   = a'_i + S_i q''_i
//! ```
//!
//! This is `q'' = H^-1 (tau - C q' - G - F(q'))` with the same `H`, `C`, `G` and `F` as the RNEA
//! (rnea.rs) and the CRBA (crba.rs): the rotor inertia `I_a,i q''_i` and the friction `F_i(q'_i)` of
//! the RNEA's `tau_i` act on joint `i` alone, so they enter `D_i` and `u_i` only. `D_i` is the
//! Schur complement of the descendants of `i` in `H`, that is the `i`-th pivot of the factorisation
//! `H = L^T D L` taken from the leaves to the root; so every `D_i > 0` exactly when `H` is positive
//! definite, the condition the Cholesky method (forward_dynamics.rs) checks.
//!
//! # References
//!
//! Featherstone 2008, *Rigid Body Dynamics Algorithms*, ch. 7.3, table 7.1; Featherstone 2005,
//! "Efficient factorization of the joint-space inertia matrix for branched kinematic trees",
//! IJRR 24(6) (the `L^T D L` factorisation); Pinocchio's `abaWorldConvention`
//! (`include/pinocchio/algorithm/aba.hxx`) for the world coordinates.

use nalgebra::Vector3;

use crate::error::{singular_mass_matrix, DynamicsError};
use crate::model::{AxisKind, Joint, JointKind, Model};
use crate::rnea::{gravity_motion, sign};
use crate::spatial::{ArticulatedInertia, Motion, Transform};
use crate::workspace::Workspace;

/// `^0X_i S_i`: the joint's motion subspace in world coordinates, given `x_world = ^iX_0`. For a
/// coordinate axis `e_k` the world axis is row `k` of the rotation.
#[inline(always)]
fn world_subspace(joint: &Joint, x_world: &Transform) -> Motion {
    let axis = match joint.axis_kind {
        AxisKind::X => x_world.rot.row(0).transpose(),
        AxisKind::Y => x_world.rot.row(1).transpose(),
        AxisKind::Z => x_world.rot.row(2).transpose(),
        AxisKind::General => x_world.rot.tr_mul(&joint.axis),
    };
    match joint.kind {
        // (a, r x a) with r the body origin in world coordinates
        JointKind::Revolute => Motion::new(axis, x_world.trans.cross(&axis)),
        JointKind::Prismatic => Motion::new(Vector3::zeros(), axis),
    }
}

/// `q'' = H^-1 (tau - C q' - G - F(q'))` into `qdd` by the ABA (no argument checks).
///
/// # Errors
///
/// [`DynamicsError::SingularMassMatrix`] with the first joint (from the leaves) whose `D_i` is not
/// positive, and that `D_i`; `qdd` then holds no result.
pub(crate) fn aba_into(model: &Model, ws: &mut Workspace, q: &[f64], qd: &[f64], tau: &[f64], qdd: &mut [f64]) -> Result<(), DynamicsError> {
    let n = model.dof();
    for (i, joint) in model.joints.iter().enumerate() {
        // ^iX_0 = X_J(q_i) X_T,i ^pX_0;  S_i = ^0X_i S_i,body
        let x_up = joint.transform(q[i]);
        let (x_world, v_p) = match joint.parent {
            Some(p) => (x_up.compose(&ws.x_world[p]), ws.v[p]),
            None => (x_up, Motion::ZERO),
        };
        let s = world_subspace(joint, &x_world);
        // v_i = v_p + S_i q'_i;  c_i = v_i x S_i q'_i  (kept in `a` until the last pass)
        let s_qd = s.scale(qd[i]);
        let v = v_p + s_qd;
        ws.a[i] = v.cross_motion(&s_qd);
        // I^A_i = ^iX_0^T I_i ^iX_0;  p^A_i = v_i x* I^A_i v_i
        let inertia = joint.inertia.transform_to_parent(&x_world);
        ws.f[i] = v.cross_force(&inertia.mul_motion(&v));
        ws.ia[i] = ArticulatedInertia::from(inertia);
        ws.v[i] = v;
        ws.proj[i] = s;
        ws.x_world[i] = x_world;
    }
    for i in (0..n).rev() {
        let joint = &model.joints[i];
        let s = &ws.proj[i];
        // U_i = I^A_i S_i;  D_i = S_i^T U_i + I_a,i
        let u_col = ws.ia[i].mul_motion(s);
        let d = s.dot(&u_col) + model.rotor_inertia[i];
        // `!(d > 0)` also catches NaN
        #[allow(clippy::neg_cmp_op_on_partial_ord)]
        if !(d > 0.0) {
            return Err(singular_mass_matrix(i, d));
        }
        let d_inv = 1.0 / d;
        // u_i = tau_i - F_v,i q'_i - F_c,i sign(q'_i) - S_i^T p^A_i  (kept in `qdd` until the last pass)
        let u = tau[i] - model.viscous[i] * qd[i] - model.coulomb[i] * sign(qd[i]) - s.dot(&ws.f[i]);
        qdd[i] = u;
        ws.vec_b[i] = d_inv;
        ws.u_aba[i] = u_col;
        if let Some(p) = joint.parent {
            // I^a_i = I^A_i - U_i D_i^-1 U_i^T;  p^a_i = p^A_i + I^a_i c_i + U_i D_i^-1 u_i
            let ia = ws.ia[i].sub_outer(&u_col, d_inv);
            let pa = ws.f[i] + ia.mul_motion(&ws.a[i]) + u_col.scale(u * d_inv);
            // I^A_p += I^a_i;  p^A_p += p^a_i
            ws.ia[p] += ia;
            ws.f[p] += pa;
        }
    }
    let a_root = gravity_motion(model);
    for (i, joint) in model.joints.iter().enumerate() {
        // a'_i = a_p + c_i
        let a_p = match joint.parent {
            Some(p) => ws.a[p],
            None => a_root,
        };
        let a = a_p + ws.a[i];
        // q''_i = D_i^-1 (u_i - U_i^T a'_i)
        let qdd_i = (qdd[i] - a.dot(&ws.u_aba[i])) * ws.vec_b[i];
        qdd[i] = qdd_i;
        // a_i = a'_i + S_i q''_i
        ws.a[i] = a + ws.proj[i].scale(qdd_i);
    }
    Ok(())
}
