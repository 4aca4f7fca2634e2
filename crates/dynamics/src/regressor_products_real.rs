//! The two products of the Slotine-Li regressor that an adaptive controller and its gradient law
//! use, `Y theta` and `Y^T s`, in `O(n)` without forming the `n x p` matrix `Y`: over a [`Real`]
//! number type, in full or in base form (through the same column map as
//! [`crate::slotine_li_real`]).
//!
//! # Math
//!
//! The regressor of regressor_real.rs (which see) has one 6 x 10 block `A_i` per body `i`
//! (Slotine & Li's `I a + (v x* I w + w x* I v) / 2`, linear in the body's ten inertial
//! parameters `pi_i`) and the entry `Y[j, 10 i + c] = S_j . A_i[c]` for every ancestor `j` of `i`
//! (zero elsewhere), plus the per-joint columns (rotor `q''_r,j`, viscous `q'_r,j`, Coulomb
//! `sign(q'_r,j)`, in row `j`). Summing over the tree instead of the matrix, in each body's own
//! coordinates (the same `v_i`, `w_i`, `a_i` and blocks as the regressor; `X_i = ^iX_p`):
//!
//! ```text
//! Y theta:   f_i = A_i pi_i;   F_i = f_i + sum_{children k} X_k^T F_k;   (Y theta)_j = S_j . F_j
//!            (+ rotor, viscous, Coulomb parameters times their per-joint entries)
//! Y^T s:     W_i = X_i W_p + S_i s_i   (W_root = 0);   (Y^T s)_{10 i + c} = W_i . A_i[c]
//!            (+ s_j times each per-joint entry)
//! ```
//!
//! `W_i` is the motion `sum_{j ancestor of i} s_j S_j` (a velocity with `s` for `q'`), so
//! `W_i . A_i[c] = sum_j s_j Y[j, 10 i + c]`; `F_j` is the force the subtree below joint `j`
//! transmits, so `S_j . F_j = sum_i sum_c Y[j, 10 i + c] pi_{10 i + c}`. In base form
//! (`Y_b = Y[:, independent]`), `pi` is `theta_b` put at the independent columns and zero at the
//! others, and `Y_b^T s` is `Y^T s` at the independent columns.
//!
//! Per body this is four motion transforms, one force transform and about 80 multiply-adds for
//! the block's products, where forming `Y` moves the block to world coordinates (ten columns) and
//! takes a 6-D dot product per column per ancestor, and the two products then take `2 n r` more
//! (for the Panda in base form, 7 x 43 = 301 each).
//!
//! # Agreement
//!
//! The sums are taken in another order than `Y` and then `Y theta`, so they agree with
//! [`crate::slotine_li_real`]'s products to rounding, not bit for bit (1e-12 relative to the
//! size of the terms in crates/dynamics/tests/real_algorithms.rs, on the Panda, UR5, Baxter, a
//! branched tree and random trees, full and base form, on `f64` and in lanes).
//!
//! # References
//!
//! Slotine & Li 1987 (the controller `tau = Y theta^ - K_D s` and the law `theta^' = -Gamma Y^T s`);
//! Atkeson, An & Hollerbach 1986 (the body-wise linearity in the inertial parameters);
//! Featherstone 2008, ch. 5.3 (the recursive Newton-Euler passes these follow).

use crate::error::DynamicsError;
use crate::model::Model;
use crate::real::Real;
use crate::regressor::SKIP;
use crate::regressor_real::{check_inputs, each_of, slotine_li_block, width, Block};
use crate::spatial_real::{add_subspace, check_len, cross_subspace, gravity_motion, joint_transform, subspace_dot, Force, Motion, RealWorkspace, V3};

/// A column map for [`slotine_li_products_real_with`], checked once: one entry per standard
/// parameter of its model, the standard columns mapped to ascending columns (each column from at
/// most one standard column, as [`crate::base_column_map`] gives) or [`SKIP`], and the number of
/// columns it makes. A caller that computes the products at every step of a run checks its map
/// here once instead of at every call (the check and the width were about 1 % of a batch of
/// short Panda runs in lanes).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ProductColumns<'a> {
    map: Option<&'a [usize]>,
    p: usize,
    width: usize,
}

impl<'a> ProductColumns<'a> {
    /// `columns` checked for `model` (`None`: all standard columns).
    ///
    /// # Errors
    ///
    /// [`DynamicsError::Shape`] if `columns` is not one entry per standard parameter of `model`
    /// or does not map the standard columns to ascending columns.
    pub fn new(model: &Model, columns: Option<&'a [usize]>) -> Result<Self, DynamicsError> {
        let p = model.num_parameters();
        if let Some(map) = columns {
            check_len("columns", map, p)?;
            let mut last = None;
            for &k in map.iter().filter(|&&k| k != SKIP) {
                if last.is_some_and(|l| k <= l) {
                    return Err(DynamicsError::Shape {
                        argument: "columns".into(),
                        expected: "standard columns mapped to ascending columns, each column from at most one (as base_column_map gives)".into(),
                        actual: format!("column {k} after column {}", last.unwrap_or(0)),
                    });
                }
                last = Some(k);
            }
        }
        Ok(ProductColumns { map: columns, p, width: width(p, columns) })
    }

    /// The number of columns (`theta`'s and `Y^T s`'s length).
    pub fn width(&self) -> usize {
        self.width
    }
}

/// `Y theta` into `y_theta` (`n` numbers) and `Y^T s` into `y_t_s` (one per column) for the
/// Slotine-Li regressor `Y(q, q', q'_r, q''_r)` of [`crate::slotine_li_real`] with the same
/// `columns` (`None`: all standard columns; `Some(map)`: standard column `k` is column `map[k]`,
/// or no column where [`SKIP`], as [`crate::base_column_map`] gives), without forming `Y` (see
/// the module documentation). `theta` has one entry per column. A column no standard column maps
/// to gets `0` in `y_t_s`.
///
/// No allocation; no finiteness check of the inputs.
///
/// # Errors
///
/// [`DynamicsError::Shape`] if a vector is not `model.dof()` long, `columns` is not one entry per
/// standard parameter or does not map the standard columns to ascending columns (each column
/// from at most one standard column), `theta` or `y_t_s` is not one entry per column, or `ws`
/// was made for another number of bodies.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub fn slotine_li_products_real<R: Real>(
    model: &Model,
    ws: &mut RealWorkspace<R>,
    q: &[R],
    qd: &[R],
    qd_r: &[R],
    qdd_r: &[R],
    columns: Option<&[usize]>,
    theta: &[R],
    s: &[R],
    y_theta: &mut [R],
    y_t_s: &mut [R],
) -> Result<(), DynamicsError> {
    let columns = ProductColumns::new(model, columns)?;
    slotine_li_products_real_with(model, ws, q, qd, qd_r, qdd_r, &columns, theta, s, y_theta, y_t_s)
}

/// [`slotine_li_products_real`] with a column map checked before ([`ProductColumns::new`]): only
/// the lengths are checked here.
///
/// # Errors
///
/// [`DynamicsError::Shape`] if a vector is not `model.dof()` long, `columns` was checked for a
/// model with another number of standard parameters, `theta` or `y_t_s` is not one entry per
/// column, or `ws` was made for another number of bodies.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub fn slotine_li_products_real_with<R: Real>(
    model: &Model,
    ws: &mut RealWorkspace<R>,
    q: &[R],
    qd: &[R],
    qd_r: &[R],
    qdd_r: &[R],
    columns: &ProductColumns<'_>,
    theta: &[R],
    s: &[R],
    y_theta: &mut [R],
    y_t_s: &mut [R],
) -> Result<(), DynamicsError> {
    let n = model.dof();
    let p = model.num_parameters();
    if columns.p != p {
        return Err(DynamicsError::Shape { argument: "columns".into(), expected: format!("a column map checked for a model of {p} standard parameters"), actual: format!("one checked for {}", columns.p) });
    }
    check_inputs(model, ws, q, qd, qd_r, qdd_r, None)?;
    check_len("s", s, n)?;
    check_len("y_theta", y_theta, n)?;
    check_len("workspace parameters", &ws.pi, p)?;
    check_len("theta", theta, columns.width)?;
    check_len("y_t_s", y_t_s, columns.width)?;
    slotine_li_products_real_into(model, ws, q, qd, qd_r, qdd_r, columns.map, theta, s, y_theta, y_t_s);
    Ok(())
}

/// [`slotine_li_products_real`] without the checks.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub(crate) fn slotine_li_products_real_into<R: Real>(
    model: &Model,
    ws: &mut RealWorkspace<R>,
    q: &[R],
    qd: &[R],
    qd_r: &[R],
    qdd_r: &[R],
    columns: Option<&[usize]>,
    theta: &[R],
    s: &[R],
    y_theta: &mut [R],
    y_t_s: &mut [R],
) {
    let n = model.dof();
    let zero = R::zero();
    let column = |k: usize| match columns {
        None => k,
        Some(map) => map[k],
    };
    // pi: the standard parameters, theta's entry at each mapped column and 0 elsewhere (so the
    // passes below take no branch per column, which in lanes cost more than the products)
    for (k, pi) in ws.pi.iter_mut().enumerate() {
        let col = column(k);
        *pi = if col == SKIP { zero } else { theta[col] };
    }
    let a_root = gravity_motion::<R>(model);
    let half = R::splat(0.5);
    let mut block = Block::<R>::zero();
    // root to leaves: v_i, w_i, a_i (the regressor's) and W_i = X_i W_p + S_i s_i (kept in `proj`)
    for (i, joint) in model.joints.iter().enumerate() {
        let x = joint_transform(joint, q[i]);
        ws.x_up[i] = x;
        let (mut v, mut w, mut a, mut big_w) = match joint.parent {
            Some(p) => (x.apply_motion_inlined(&ws.v[p]), x.apply_motion_inlined(&ws.w[p]), x.apply_motion_inlined(&ws.a[p]), x.apply_motion_inlined(&ws.proj[p])),
            None => (Motion::zero(), Motion::zero(), x.apply_motion_inlined(&a_root), Motion::zero()),
        };
        add_subspace(joint, &mut v, qd[i]);
        add_subspace(joint, &mut w, qd_r[i]);
        add_subspace(joint, &mut a, qdd_r[i]);
        add_subspace(joint, &mut big_w, s[i]);
        a += (cross_subspace(joint, &v, qd_r[i]) + cross_subspace(joint, &w, qd[i])).scale(half);
        ws.v[i] = v;
        ws.w[i] = w;
        ws.a[i] = a;
        ws.proj[i] = big_w;
    }
    // body by body (no recursion: a separate pass, so the kinematics' chain and these
    // independent products do not compete for registers): f_i = A_i pi_i (kept in `f`) and
    // (Y^T s)_{10 i + c} = W_i . A_i[c] for every standard column (kept in `grad`)
    for i in 0..n {
        let (v, w, a, big_w) = (ws.v[i], ws.w[i], ws.a[i], ws.proj[i]);
        slotine_li_block(&a, &v, &w, &mut block);
        let pi = &ws.pi[10 * i..10 * i + 10];
        let grad = &mut ws.grad[10 * i..10 * i + 10];
        // the mass and first-moment columns have a force part, the rotational-inertia ones not
        // (two partial sums for the moment: shorter chains of dependent multiply-adds)
        let mut f = Force::<R>::zero();
        each_of!(c in [0, 1, 2, 3] => {
            f.ang = block.n[c].mul_add_scalar(pi[c], &f.ang);
            f.lin = block.f[c].mul_add_scalar(pi[c], &f.lin);
            grad[c] = big_w.lin.dot_add(&block.f[c], big_w.ang.dot(&block.n[c]));
        });
        let mut m = V3::<R>::zeros();
        each_of!(c in [4, 5, 6, 7, 8, 9] => {
            m = block.n[c].mul_add_scalar(pi[c], &m);
            grad[c] = big_w.ang.dot(&block.n[c]);
        });
        f.ang += m;
        ws.f[i] = f;
    }
    // leaves to root: F_p += X_i^T F_i;  (Y theta)_i = S_i . F_i
    for i in (0..n).rev() {
        let joint = &model.joints[i];
        let f = ws.f[i];
        y_theta[i] = subspace_dot(joint, &f);
        if let Some(p) = joint.parent {
            let to_parent = ws.x_up[i].tr_apply_force(&f);
            ws.f[p] += to_parent;
        }
    }
    // per-joint columns: rotor q''_r,j, viscous q'_r,j, Coulomb sign(q'_r,j), each in row j
    #[inline(always)]
    fn per_joint<R: Real>(n: usize, first: usize, entry: impl Fn(usize) -> R, pi: &[R], s: &[R], y_theta: &mut [R], grad: &mut [R]) {
        for j in 0..n {
            let e = entry(j);
            y_theta[j] = e.mul_add(pi[first + j], y_theta[j]);
            grad[first + j] = e * s[j];
        }
    }
    let mut first = 10 * n;
    if model.extras.rotor_inertia {
        per_joint(n, first, |j| qdd_r[j], &ws.pi, s, y_theta, &mut ws.grad);
        first += n;
    }
    if model.extras.viscous {
        per_joint(n, first, |j| qd_r[j], &ws.pi, s, y_theta, &mut ws.grad);
        first += n;
    }
    if model.extras.coulomb {
        per_joint(n, first, |j| qd_r[j].sign(), &ws.pi, s, y_theta, &mut ws.grad);
    }
    // Y^T s at the mapped columns (a column no standard column maps to is a zero column of Y)
    if columns.is_some() {
        y_t_s.fill(zero);
    }
    for (k, &g) in ws.grad.iter().enumerate() {
        let col = column(k);
        if col != SKIP {
            y_t_s[col] = g;
        }
    }
}
