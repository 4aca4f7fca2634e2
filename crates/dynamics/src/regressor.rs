//! Regressors, linear in the parameters, by direct recursions (no differentiation of anything):
//! the Slotine-Li regressor `Y(q, q', q'_r, q''_r)`, the momentum regressor `Y_p(q, q')` and the
//! regressor `Y_g(q, q')` of `G(q) - C(q, q')^T q' + F(q')` that composite adaptation filters.
//!
//! Each is built from one 6 x 10 block `A_i` per body, with `f_i = A_i pi_i` the body's share of the
//! force, and one projection vector `P_j` per joint; block `(j, i)` of the regressor is
//! `P_j^T A_i` for every ancestor `j` of `i` (itself included), zero otherwise. Blocks and projections
//! are moved to world coordinates once, so each entry costs one 6-D dot product.
//!
//! # Math
//!
//! ```text
//! K(m) pi = I(pi) m                                          (momentum_regressor in spatial.rs)
//! Slotine-Li:   v_i = X_i v_p + S_i q'_i,   w_i = X_i w_p + S_i q'_r,i
//!               a_i = X_i a_p + S_i q''_r,i + (v_i x S_i q'_r,i + w_i x S_i q'_i) / 2,   a_root = -g
//!               A_i = K(a_i) + (v_i x* K(w_i) + w_i x* K(v_i)) / 2,          P_j = S_j
//! momentum:     A_i = K(v_i),                                               P_j = S_j
//! G - C^T q':   A_i = K(a^g_i)  with P_j = S_j,   minus  A_i = K(v_i) with P_j = v_j x S_j
//!               (C^T q' = dT/dq and dT/dq_j = (v_j x S_j)^T sum_{i in subtree(j)} I_i v_i)
//! per joint:    rotor q''_r,j, viscous q'_r,j, Coulomb sign(q'_r,j)   (Slotine-Li)
//!               rotor q'_j (momentum);  viscous q'_j, Coulomb sign(q'_j) (G - C^T q' + F)
//! ```
//!
//! # References
//!
//! Slotine & Li 1987, "On the adaptive control of robot manipulators"; Niemeyer & Slotine 1991
//! (modified Newton-Euler); Atkeson, An & Hollerbach 1986 (the linear form of the body dynamics);
//! Kelly, Carelli & Ortega 1989, Property 3 and eq. 4.6 (filtered regressor without acceleration).

use nalgebra::DMatrix;

use crate::coriolis::update_velocities;
use crate::model::Model;
use crate::rnea::{gravity_motion, sign, update_transforms, update_world_transforms};
use crate::spatial::{momentum_regressor, Force, Motion};
use crate::workspace::Workspace;

/// `(v x* K(w) + w x* K(v)) / 2 + K(a)` column by column.
#[inline]
fn slotine_li_block(a: &Motion, v: &Motion, w: &Motion) -> [Force; 10] {
    let ka = momentum_regressor(a);
    let kv = momentum_regressor(v);
    let kw = momentum_regressor(w);
    let mut out = [Force::ZERO; 10];
    for c in 0..10 {
        let g = v.cross_force(&kw[c]) + w.cross_force(&kv[c]);
        out[c] = Force::new(ka[c].ang + g.ang * 0.5, ka[c].lin + g.lin * 0.5);
    }
    out
}

/// Moves body-coordinate blocks into world coordinates: `A^0 = (^i X_0)^T A`.
#[inline]
fn block_to_world(ws: &mut Workspace, i: usize, block: &[Force; 10]) {
    let x = ws.x_world[i];
    for (dst, src) in ws.blocks[i].iter_mut().zip(block.iter()) {
        *dst = x.inv_apply_force(src);
    }
}

/// `y[j, 10 i + c] (+)= scale * P_j . A_i[c]` for every ancestor `j` of every body `i`.
fn fill_blocks(model: &Model, ws: &Workspace, y: &mut DMatrix<f64>, scale: f64, accumulate: bool) {
    for i in 0..model.dof() {
        let block = &ws.blocks[i];
        for &j in model.ancestors_of(i) {
            let p = &ws.proj[j];
            for (c, col) in block.iter().enumerate() {
                let value = scale * p.dot(col);
                let entry = &mut y[(j, 10 * i + c)];
                if accumulate {
                    *entry += value;
                } else {
                    *entry = value;
                }
            }
        }
    }
}

/// `P_j = S_j` in world coordinates.
#[inline]
fn project_on_axes(model: &Model, ws: &mut Workspace) {
    for (j, joint) in model.joints.iter().enumerate() {
        ws.proj[j] = ws.x_world[j].inv_apply_motion(&joint.motion_subspace());
    }
}

/// Writes the per-joint columns (rotor, viscous, Coulomb) after the `10 n` body columns.
fn fill_joint_columns(model: &Model, y: &mut DMatrix<f64>, rotor: Option<&[f64]>, viscous: Option<&[f64]>) {
    let n = model.dof();
    let mut col = 10 * n;
    if model.extras.rotor_inertia {
        for j in 0..n {
            y[(j, col + j)] = rotor.map_or(0.0, |r| r[j]);
        }
        col += n;
    }
    if model.extras.viscous {
        for j in 0..n {
            y[(j, col + j)] = viscous.map_or(0.0, |v| v[j]);
        }
        col += n;
    }
    if model.extras.coulomb {
        for j in 0..n {
            y[(j, col + j)] = viscous.map_or(0.0, |v| sign(v[j]));
        }
    }
}

/// The Slotine-Li regressor into `y` (n x p, sized; no argument checks).
pub(crate) fn slotine_li_into(model: &Model, ws: &mut Workspace, q: &[f64], qd: &[f64], qd_r: &[f64], qdd_r: &[f64], y: &mut DMatrix<f64>) {
    update_transforms(model, ws, q);
    update_world_transforms(model, ws);
    let a_root = gravity_motion(model);
    for (i, joint) in model.joints.iter().enumerate() {
        let x = ws.x_up[i];
        let s = joint.motion_subspace();
        let s_qd = s.scale(qd[i]);
        let s_qdr = s.scale(qd_r[i]);
        // v_i = X v_p + S q'_i;  w_i = X w_p + S q'_r,i;  a_i = X a_p + S q''_r,i + (v x S q'_r + w x S q') / 2
        let (v, w, a_p) = match joint.parent {
            Some(p) => (x.apply_motion(&ws.v[p]) + s_qd, x.apply_motion(&ws.w[p]) + s_qdr, x.apply_motion(&ws.a[p])),
            None => (s_qd, s_qdr, x.apply_motion(&a_root)),
        };
        let a = a_p + s.scale(qdd_r[i]) + (v.cross_motion(&s_qdr) + w.cross_motion(&s_qd)).scale(0.5);
        ws.v[i] = v;
        ws.w[i] = w;
        ws.a[i] = a;
        // A_i = K(a_i) + (v_i x* K(w_i) + w_i x* K(v_i)) / 2
        let block = slotine_li_block(&a, &v, &w);
        block_to_world(ws, i, &block);
    }
    project_on_axes(model, ws);
    y.fill(0.0);
    fill_blocks(model, ws, y, 1.0, false);
    fill_joint_columns(model, y, Some(qdd_r), Some(qd_r));
}

/// The momentum regressor `Y_p(q, q') theta = H(q) q'` into `y` (no argument checks).
pub(crate) fn momentum_into(model: &Model, ws: &mut Workspace, q: &[f64], qd: &[f64], y: &mut DMatrix<f64>) {
    update_transforms(model, ws, q);
    update_world_transforms(model, ws);
    update_velocities(model, ws, qd);
    for i in 0..model.dof() {
        // A_i = K(v_i)
        let block = momentum_regressor(&ws.v[i]);
        block_to_world(ws, i, &block);
    }
    project_on_axes(model, ws);
    y.fill(0.0);
    fill_blocks(model, ws, y, 1.0, false);
    fill_joint_columns(model, y, Some(qd), None);
}

/// The regressor of `G(q) - C(q, q')^T q' + F(q')` into `y` (no argument checks).
pub(crate) fn gravity_coriolis_transpose_into(model: &Model, ws: &mut Workspace, q: &[f64], qd: &[f64], y: &mut DMatrix<f64>) {
    update_transforms(model, ws, q);
    update_world_transforms(model, ws);
    update_velocities(model, ws, qd);
    // gravity: a^g_i = X_i a^g_p, a^g_root = -g;  A_i = K(a^g_i), P_j = S_j
    let a_root = gravity_motion(model);
    for (i, joint) in model.joints.iter().enumerate() {
        let a = match joint.parent {
            Some(p) => ws.x_up[i].apply_motion(&ws.a[p]),
            None => ws.x_up[i].apply_motion(&a_root),
        };
        ws.a[i] = a;
        let block = momentum_regressor(&a);
        block_to_world(ws, i, &block);
    }
    project_on_axes(model, ws);
    y.fill(0.0);
    fill_blocks(model, ws, y, 1.0, false);
    // - C^T q' = - dT/dq:  A_i = K(v_i),  P_j = v_j x S_j
    for (i, joint) in model.joints.iter().enumerate() {
        let block = momentum_regressor(&ws.v[i]);
        block_to_world(ws, i, &block);
        ws.proj[i] = ws.x_world[i].inv_apply_motion(&ws.v[i].cross_motion(&joint.motion_subspace()));
    }
    fill_blocks(model, ws, y, -1.0, true);
    // F(q'): rotor inertia has no share here (it sits in the momentum)
    let n = model.dof();
    if model.extras.rotor_inertia {
        for j in 0..n {
            y[(j, 10 * n + j)] = 0.0;
        }
    }
    let mut col = 10 * n + if model.extras.rotor_inertia { n } else { 0 };
    if model.extras.viscous {
        for j in 0..n {
            y[(j, col + j)] = qd[j];
        }
        col += n;
    }
    if model.extras.coulomb {
        for j in 0..n {
            y[(j, col + j)] = sign(qd[j]);
        }
    }
}
