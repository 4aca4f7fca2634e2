//! Inverse dynamics by the recursive Newton-Euler algorithm (RNEA), O(n).
//!
//! # Math
//!
//! ```text
//! forward (i = 0 .. n-1, p = parent(i)):
//!   X_i = X_J(q_i) X_T,i
//!   v_i = X_i v_p + S_i q'_i                          (v_root = 0)
//!   a_i = X_i a_p + S_i q''_i + v_i x S_i q'_i         (a_root = -g: gravity as a base acceleration)
//!   f_i = I_i a_i + v_i x* I_i v_i
//! backward (i = n-1 .. 0):
//!   tau_i = S_i^T f_i + I_a,i q''_i + F_v,i q'_i + F_c,i sign(q'_i)
//!   f_p  += X_i^T f_i
//! ```
//!
//! # References
//!
//! Featherstone 2008, *Rigid Body Dynamics Algorithms*, ch. 5.3, table 5.1; Luh, Walker & Paul 1980.

use crate::model::Model;
use crate::spatial::{Motion, Transform};
use crate::workspace::Workspace;

/// `sign(x)` with `sign(0) = 0` (Coulomb friction at rest contributes nothing).
#[inline]
pub fn sign(x: f64) -> f64 {
    if x > 0.0 {
        1.0
    } else if x < 0.0 {
        -1.0
    } else {
        0.0
    }
}

/// `X_i = X_J(q_i) X_T,i` for every body: the transforms from parent to body at `q`.
#[inline]
pub(crate) fn update_transforms(model: &Model, ws: &mut Workspace, q: &[f64]) {
    for (i, joint) in model.joints.iter().enumerate() {
        ws.x_up[i] = joint.transform(q[i]);
    }
}

/// `^i X_0 = X_i ^p X_0`: world-to-body transforms, from `x_up` (call [`update_transforms`] first).
#[inline]
pub(crate) fn update_world_transforms(model: &Model, ws: &mut Workspace) {
    for (i, joint) in model.joints.iter().enumerate() {
        ws.x_world[i] = match joint.parent {
            Some(p) => ws.x_up[i].compose(&ws.x_world[p]),
            None => ws.x_up[i],
        };
    }
}

/// The base acceleration that stands for gravity: `a_root = (0, -g)`.
#[inline]
pub(crate) fn gravity_motion(model: &Model) -> Motion {
    Motion::new(nalgebra::Vector3::zeros(), -model.gravity)
}

/// What [`rnea_into`] includes besides `H q'' + C q'`.
#[derive(Clone, Copy)]
pub(crate) struct Terms {
    /// Gravity `G(q)`.
    pub gravity: bool,
    /// Rotor inertia and friction `I_a q'' + F(q')`.
    pub joint_extras: bool,
}

/// Inverse dynamics into `tau` (no argument checks: the caller has checked lengths).
pub(crate) fn rnea_into(model: &Model, ws: &mut Workspace, q: &[f64], qd: &[f64], qdd: &[f64], terms: Terms, tau: &mut [f64]) {
    update_transforms(model, ws, q);
    let a_root = if terms.gravity { gravity_motion(model) } else { Motion::ZERO };
    for (i, joint) in model.joints.iter().enumerate() {
        let x: &Transform = &ws.x_up[i];
        // v_i = X_i v_p + S q'_i;  a_i = X_i a_p + S q''_i + v_i x S q'_i
        let (mut v, mut a) = match joint.parent {
            Some(p) => (x.apply_motion(&ws.v[p]), x.apply_motion(&ws.a[p])),
            None => (Motion::ZERO, x.apply_motion(&a_root)),
        };
        joint.add_subspace(&mut v, qd[i]);
        a += joint.cross_subspace(&v, qd[i]);
        joint.add_subspace(&mut a, qdd[i]);
        // f_i = I_i a_i + v_i x* I_i v_i
        let inertia = &joint.inertia;
        ws.f[i] = inertia.mul_motion(&a) + v.cross_force(&inertia.mul_motion(&v));
        ws.v[i] = v;
        ws.a[i] = a;
    }
    for i in (0..model.dof()).rev() {
        let joint = &model.joints[i];
        // tau_i = S^T f_i (+ rotor inertia and friction)
        let mut t = joint.project(&ws.f[i]);
        if terms.joint_extras {
            t += model.rotor_inertia[i] * qdd[i] + model.viscous[i] * qd[i] + model.coulomb[i] * sign(qd[i]);
        }
        tau[i] = t;
        // f_p += X_i^T f_i
        if let Some(p) = joint.parent {
            let fp = ws.x_up[i].inv_apply_force(&ws.f[i]);
            ws.f[p] += fp;
        }
    }
}
