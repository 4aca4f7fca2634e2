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

use nalgebra::{DMatrix, Vector3};

use crate::coriolis::update_velocities;
use crate::model::Model;
use crate::rnea::{gravity_motion, sign, update_transforms, update_world_transforms};
use crate::spatial::{Motion, Transform};
use crate::workspace::Workspace;

/// One body's 6 x 10 regressor block, by columns `[m, h_x, h_y, h_z, I_xx, I_xy, I_yy, I_xz, I_yz, I_zz]`:
/// the moments `n` of all ten columns and the forces `f` of the first four (the six rotational
/// inertia columns have no force part in any of the blocks used here).
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct Block {
    pub(crate) n: [Vector3<f64>; 10],
    pub(crate) f: [Vector3<f64>; 4],
}

/// The block of `I a + (v x* I w + w x* I v) / 2` in body coordinates (the Slotine-Li block; with
/// `v = w = 0` it is `K(a)`, the block of `I a`).
///
/// # Math
///
/// With motions `m = (m_w, m_u)`, `[x]` the cross-product matrix and `a x (h x b) = h (a.b) - b (a.h)`,
/// the three terms reduce column by column to
///
/// ```text
/// mass:        n = 0,           f = f_m = a_u + (v_w x w_u + w_w x v_u) / 2
/// h (3 cols):  n = e_k x f_m,   f = M e_k,   M = [a_w] + S - tr(S) 1,   S = (v_w w_w^T + w_w v_w^T) / 2
/// I_o (6):     n = D_p a_w + (v_w x D_p w_w + w_w x D_p v_w) / 2,   f = 0
/// ```
///
/// where `D_p` is the derivative of `I_o` by parameter `p`; written out, e.g. for `I_xy`:
/// `n = (a_2 - S_13, a_1 + S_23, S_11 - S_22)`. Writing the columns out avoids multiplying the
/// many structural zeros, which floating point cannot fold away.
#[inline]
fn slotine_li_block(a: &Motion, v: &Motion, w: &Motion, out: &mut Block) {
    let f_m = a.lin + (v.ang.cross(&w.lin) + w.ang.cross(&v.lin)) * 0.5;
    let (v1, v2, v3) = (v.ang.x, v.ang.y, v.ang.z);
    let (w1, w2, w3) = (w.ang.x, w.ang.y, w.ang.z);
    let (a1, a2, a3) = (a.ang.x, a.ang.y, a.ang.z);
    let (s11, s22, s33) = (v1 * w1, v2 * w2, v3 * w3);
    let s12 = 0.5 * (v1 * w2 + v2 * w1);
    let s13 = 0.5 * (v1 * w3 + v3 * w1);
    let s23 = 0.5 * (v2 * w3 + v3 * w2);
    let tr = s11 + s22 + s33;
    out.f[0] = f_m;
    out.n[0] = Vector3::zeros();
    // h columns: n = e_k x f_m, f = M e_k
    out.n[1] = Vector3::new(0.0, -f_m.z, f_m.y);
    out.n[2] = Vector3::new(f_m.z, 0.0, -f_m.x);
    out.n[3] = Vector3::new(-f_m.y, f_m.x, 0.0);
    out.f[1] = Vector3::new(s11 - tr, s12 + a3, s13 - a2);
    out.f[2] = Vector3::new(s12 - a3, s22 - tr, s23 + a1);
    out.f[3] = Vector3::new(s13 + a2, s23 - a1, s33 - tr);
    // I_o columns (xx, xy, yy, xz, yz, zz)
    out.n[4] = Vector3::new(a1, s13, -s12);
    out.n[5] = Vector3::new(a2 - s13, a1 + s23, s11 - s22);
    out.n[6] = Vector3::new(-s23, a2, s12);
    out.n[7] = Vector3::new(a3 + s12, s33 - s11, a1 - s23);
    out.n[8] = Vector3::new(s22 - s33, a3 - s12, a2 + s13);
    out.n[9] = Vector3::new(s23, -s13, a3);
}

/// The block of `K(m)`, `I m = K(m) pi` (momentum, or gravity with `m = a^g`).
#[inline]
fn inertia_block(m: &Motion, out: &mut Block) {
    slotine_li_block(m, &Motion::ZERO, &Motion::ZERO, out);
}

/// `A^0 = (^i X_0)^T A` in place: a body-coordinate block moved to world coordinates,
/// `n^0 = E^T n + r x E^T f`, `f^0 = E^T f`.
#[inline]
fn block_to_world(x: &Transform, b: &mut Block) {
    for c in 0..4 {
        let f0 = x.rot.tr_mul(&b.f[c]);
        b.f[c] = f0;
        b.n[c] = x.rot.tr_mul(&b.n[c]) + x.trans.cross(&f0);
    }
    for c in 4..10 {
        b.n[c] = x.rot.tr_mul(&b.n[c]);
    }
}

/// `y[j, 10 i + c] (+)= scale * P_j . A_i[c]` for every ancestor `j` of every body `i`.
///
/// With `columns`, standard column `k` goes to column `columns[k]` of `y`, or nowhere when that is
/// [`SKIP`] (the base-parameter regressor, written without a full-size copy).
fn fill_blocks<const ACCUMULATE: bool>(model: &Model, ws: &Workspace, y: &mut DMatrix<f64>, scale: f64, columns: Option<&[usize]>) {
    let n = model.dof();
    let data = y.as_mut_slice();
    for i in 0..n {
        let block = &ws.blocks[i];
        for &j in model.ancestors_of(i) {
            let p = &ws.proj[j];
            let mut values = [0.0; 10];
            for c in 0..4 {
                values[c] = p.ang.dot(&block.n[c]) + p.lin.dot(&block.f[c]);
            }
            for c in 4..10 {
                values[c] = p.ang.dot(&block.n[c]);
            }
            for (c, value) in values.iter().enumerate() {
                let k = match columns {
                    None => 10 * i + c,
                    Some(map) if map[10 * i + c] == SKIP => continue,
                    Some(map) => map[10 * i + c],
                };
                let entry = &mut data[k * n + j];
                if ACCUMULATE {
                    *entry += scale * value;
                } else {
                    *entry = scale * value;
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

/// A standard column that a column map leaves out.
pub const SKIP: usize = usize::MAX;

/// Writes the per-joint columns (rotor, viscous, Coulomb) after the `10 n` body columns, through
/// the column map as in [`fill_blocks`].
fn fill_joint_columns(model: &Model, y: &mut DMatrix<f64>, rotor: Option<&[f64]>, viscous: Option<&[f64]>, columns: Option<&[usize]>) {
    let n = model.dof();
    let mut put = |j: usize, k: usize, value: f64| match columns {
        None => y[(j, k)] = value,
        Some(map) if map[k] == SKIP => {}
        Some(map) => y[(j, map[k])] = value,
    };
    let mut col = 10 * n;
    if model.extras.rotor_inertia {
        for j in 0..n {
            put(j, col + j, rotor.map_or(0.0, |r| r[j]));
        }
        col += n;
    }
    if model.extras.viscous {
        for j in 0..n {
            put(j, col + j, viscous.map_or(0.0, |v| v[j]));
        }
        col += n;
    }
    if model.extras.coulomb {
        for j in 0..n {
            put(j, col + j, viscous.map_or(0.0, |v| sign(v[j])));
        }
    }
}

/// The Slotine-Li regressor into `y` (n x p, sized; no argument checks), or with `columns` only
/// the mapped columns (see [`fill_blocks`]).
#[allow(clippy::too_many_arguments)]
pub(crate) fn slotine_li_into(
    model: &Model,
    ws: &mut Workspace,
    q: &[f64],
    qd: &[f64],
    qd_r: &[f64],
    qdd_r: &[f64],
    y: &mut DMatrix<f64>,
    columns: Option<&[usize]>,
) {
    update_transforms(model, ws, q);
    update_world_transforms(model, ws);
    let a_root = gravity_motion(model);
    for (i, joint) in model.joints.iter().enumerate() {
        let x = ws.x_up[i];
        // v_i = X v_p + S q'_i;  w_i = X w_p + S q'_r,i;  a_i = X a_p + S q''_r,i + (v x S q'_r + w x S q') / 2
        let (mut v, mut w, mut a) = match joint.parent {
            Some(p) => (x.apply_motion(&ws.v[p]), x.apply_motion(&ws.w[p]), x.apply_motion(&ws.a[p])),
            None => (Motion::ZERO, Motion::ZERO, x.apply_motion(&a_root)),
        };
        joint.add_subspace(&mut v, qd[i]);
        joint.add_subspace(&mut w, qd_r[i]);
        joint.add_subspace(&mut a, qdd_r[i]);
        a += (joint.cross_subspace(&v, qd_r[i]) + joint.cross_subspace(&w, qd[i])).scale(0.5);
        ws.v[i] = v;
        ws.w[i] = w;
        ws.a[i] = a;
        // A_i = K(a_i) + (v_i x* K(w_i) + w_i x* K(v_i)) / 2
        slotine_li_block(&a, &v, &w, &mut ws.blocks[i]);
        block_to_world(&ws.x_world[i], &mut ws.blocks[i]);
    }
    project_on_axes(model, ws);
    y.as_mut_slice().fill(0.0);
    fill_blocks::<false>(model, ws, y, 1.0, columns);
    fill_joint_columns(model, y, Some(qdd_r), Some(qd_r), columns);
}

/// The momentum regressor `Y_p(q, q') theta = H(q) q'` into `y` (no argument checks).
pub(crate) fn momentum_into(model: &Model, ws: &mut Workspace, q: &[f64], qd: &[f64], y: &mut DMatrix<f64>) {
    update_transforms(model, ws, q);
    update_world_transforms(model, ws);
    update_velocities(model, ws, qd);
    for i in 0..model.dof() {
        // A_i = K(v_i)
        inertia_block(&ws.v[i], &mut ws.blocks[i]);
        block_to_world(&ws.x_world[i], &mut ws.blocks[i]);
    }
    project_on_axes(model, ws);
    y.as_mut_slice().fill(0.0);
    fill_blocks::<false>(model, ws, y, 1.0, None);
    fill_joint_columns(model, y, Some(qd), None, None);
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
        inertia_block(&a, &mut ws.blocks[i]);
        block_to_world(&ws.x_world[i], &mut ws.blocks[i]);
    }
    project_on_axes(model, ws);
    y.as_mut_slice().fill(0.0);
    fill_blocks::<false>(model, ws, y, 1.0, None);
    // - C^T q' = - dT/dq:  A_i = K(v_i),  P_j = v_j x S_j
    for (i, joint) in model.joints.iter().enumerate() {
        inertia_block(&ws.v[i], &mut ws.blocks[i]);
        block_to_world(&ws.x_world[i], &mut ws.blocks[i]);
        ws.proj[i] = ws.x_world[i].inv_apply_motion(&ws.v[i].cross_motion(&joint.motion_subspace()));
    }
    fill_blocks::<true>(model, ws, y, -1.0, None);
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::spatial::{momentum_regressor, Force};

    fn motion(a: [f64; 6]) -> Motion {
        Motion::new(Vector3::new(a[0], a[1], a[2]), Vector3::new(a[3], a[4], a[5]))
    }

    /// The reduced closed forms equal `K(a) + (v x* K(w) + w x* K(v)) / 2` computed column by
    /// column with the generic spatial operations.
    #[test]
    fn slotine_li_block_matches_generic_formula() {
        let a = motion([0.3, -1.2, 0.7, 2.0, -0.4, 9.8]);
        let v = motion([0.5, 0.2, -0.9, 0.1, 0.8, -0.3]);
        let w = motion([-0.4, 0.6, 0.3, -0.7, 0.2, 0.5]);
        let mut b = Block::default();
        slotine_li_block(&a, &v, &w, &mut b);
        let (ka, kv, kw) = (momentum_regressor(&a), momentum_regressor(&v), momentum_regressor(&w));
        for c in 0..10 {
            let g = v.cross_force(&kw[c]) + w.cross_force(&kv[c]);
            let expect = ka[c] + Force::new(g.ang * 0.5, g.lin * 0.5);
            assert!((b.n[c] - expect.ang).norm() < 1e-14, "moment of column {c}");
            let f = if c < 4 { b.f[c] } else { Vector3::zeros() };
            assert!((f - expect.lin).norm() < 1e-14, "force of column {c}");
        }
        let mut k = Block::default();
        inertia_block(&a, &mut k);
        for c in 0..10 {
            assert!((k.n[c] - ka[c].ang).norm() < 1e-15);
            let f = if c < 4 { k.f[c] } else { Vector3::zeros() };
            assert!((f - ka[c].lin).norm() < 1e-15);
        }
    }
}
