//! The Slotine-Li regressor `Y(q, q', q'_r, q''_r)` over a [`Real`] number type, in full or in
//! base form (through a column map), and the projection `theta_b = map theta` onto the base
//! parameters: regressor.rs and base_parameters.rs on `f64` or on SIMD lanes of independent runs
//! of one tree.
//!
//! # Math
//!
//! As regressor.rs (which see): one 6 x 10 block per body, moved once to world coordinates, and one
//! 6-D dot product per entry,
//!
//! ```text
//! v_i = X_i v_p + S_i q'_i,   w_i = X_i w_p + S_i q'_r,i
//! a_i = X_i a_p + S_i q''_r,i + (v_i x S_i q'_r,i + w_i x S_i q'_i) / 2,   a_root = -g
//! A_i = K(a_i) + (v_i x* K(w_i) + w_i x* K(v_i)) / 2,   Y[j, 10 i + c] = S_j . A_i[c]  (j ancestor of i)
//! per joint: rotor q''_r,j, viscous q'_r,j, Coulomb sign(q'_r,j)
//! base form: Y_b = Y[:, independent],   theta_b = map theta          (base_parameters.rs)
//! ```
//!
//! # Bit-identity
//!
//! The operations and their order are those of regressor.rs's `slotine_li_into`, so the `f64`
//! instance of [`slotine_li_real`] gives the bits of `Dynamics::regressor` of a `Model` (and with
//! [`base_column_map`] those of a `BaseParameterArm` over it); [`project_real`] adds the products
//! in the order of nalgebra's `DMatrix * DVector` (column by column), the bits of
//! `BaseParameters::project`. Each lane of a [`crate::Lanes`] instance gives the `f64` instance's
//! regressor to within a rounding per multiply-add (fused in lanes, [`crate::Real::mul_add`]) and
//! its projection bit for bit. crates/dynamics/tests/real_algorithms.rs checks all three.
//!
//! # References
//!
//! Slotine & Li 1987; Atkeson, An & Hollerbach 1986; Gautier 1991 (base parameters).

use crate::base_parameters::BaseParameters;
use crate::error::DynamicsError;
use crate::model::Model;
use crate::real::Real;
use crate::regressor::SKIP;
use crate::spatial_real::{
    add_subspace, check_len, cross_subspace, gravity_motion, joint_transform, motion_subspace, Motion, RealWorkspace, Transform, V3,
};

/// One body's regressor block over `R` (regressor.rs's `Block`): the moments of the ten columns
/// and the forces of the first four.
#[derive(Clone, Copy, Debug)]
pub struct Block<R: Real> {
    pub(crate) n: [V3<R>; 10],
    pub(crate) f: [V3<R>; 4],
}

impl<R: Real> Block<R> {
    /// All zero.
    pub fn zero() -> Self {
        Block { n: [V3::zeros(); 10], f: [V3::zeros(); 4] }
    }
}

/// The Slotine-Li block `I a + (v x* I w + w x* I v) / 2` in body coordinates, column by column
/// (regressor.rs's `slotine_li_block`, which gives the closed forms).
#[inline(always)]
pub(crate) fn slotine_li_block<R: Real>(a: &Motion<R>, v: &Motion<R>, w: &Motion<R>, out: &mut Block<R>) {
    let half = R::splat(0.5);
    let z = R::zero();
    let f_m = a.lin + (v.ang.cross(&w.lin) + w.ang.cross(&v.lin)).scale(half);
    let (v1, v2, v3) = (v.ang[0], v.ang[1], v.ang[2]);
    let (w1, w2, w3) = (w.ang[0], w.ang[1], w.ang[2]);
    let (a1, a2, a3) = (a.ang[0], a.ang[1], a.ang[2]);
    let (s11, s22, s33) = (v1 * w1, v2 * w2, v3 * w3);
    let s12 = half * (v1 * w2 + v2 * w1);
    let s13 = half * (v1 * w3 + v3 * w1);
    let s23 = half * (v2 * w3 + v3 * w2);
    let tr = s11 + s22 + s33;
    out.f[0] = f_m;
    out.n[0] = V3::zeros();
    // h columns: n = e_k x f_m, f = M e_k
    out.n[1] = V3::new(z, -f_m[2], f_m[1]);
    out.n[2] = V3::new(f_m[2], z, -f_m[0]);
    out.n[3] = V3::new(-f_m[1], f_m[0], z);
    out.f[1] = V3::new(s11 - tr, s12 + a3, s13 - a2);
    out.f[2] = V3::new(s12 - a3, s22 - tr, s23 + a1);
    out.f[3] = V3::new(s13 + a2, s23 - a1, s33 - tr);
    // I_o columns (xx, xy, yy, xz, yz, zz)
    out.n[4] = V3::new(a1, s13, -s12);
    out.n[5] = V3::new(a2 - s13, a1 + s23, s11 - s22);
    out.n[6] = V3::new(-s23, a2, s12);
    out.n[7] = V3::new(a3 + s12, s33 - s11, a1 - s23);
    out.n[8] = V3::new(s22 - s33, a3 - s12, a2 + s13);
    out.n[9] = V3::new(s23, -s13, a3);
}

/// `$body` for `$c` = each listed index, written out: a loop over the columns would be vectorised
/// by LLVM across the columns (with gathers), not across the lanes inside each number.
macro_rules! each_of {
    ($c:ident in [$($k:literal),*] => $body:block) => {{
        $({ let $c: usize = $k; $body })*
    }};
}
pub(crate) use each_of;

/// `A^0 = (^i X_0)^T A` in place: `n^0 = E^T n + r x E^T f`, `f^0 = E^T f`.
#[inline(always)]
fn block_to_world<R: Real>(x: &Transform<R>, b: &mut Block<R>) {
    each_of!(c in [0, 1, 2, 3] => {
        let f0 = x.rot.tr_mul(&b.f[c]);
        b.f[c] = f0;
        b.n[c] = x.rot.tr_mul(&b.n[c]) + x.trans.cross(&f0);
    });
    each_of!(c in [4, 5, 6, 7, 8, 9] => {
        b.n[c] = x.rot.tr_mul(&b.n[c]);
    });
}

/// The number of columns a regressor written through `columns` has: `p` without a map, else one
/// more than the largest mapped column.
#[inline(always)]
pub(crate) fn width(p: usize, columns: Option<&[usize]>) -> usize {
    match columns {
        None => p,
        Some(map) => map.iter().filter(|&&k| k != SKIP).map(|&k| k + 1).max().unwrap_or(0),
    }
}

/// Standard column -> base column (or [`SKIP`]) of a base parameter set: the map a
/// `BaseParameterArm` writes its regressor through, for [`slotine_li_real`].
pub fn base_column_map(base: &BaseParameters) -> Vec<usize> {
    let mut map = vec![SKIP; base.map.ncols()];
    for (b, &k) in base.independent.iter().enumerate() {
        map[k] = b;
    }
    map
}

/// `Y(q, q', q'_r, q''_r)`, with `Y theta = H(q) q''_r + C(q, q') q'_r + G(q) + F(q'_r)`, into `y`
/// (column-major, `n` rows), lane by lane; with `columns`, standard column `k` goes to column
/// `columns[k]` or nowhere ([`SKIP`]): with [`base_column_map`] it is the base-form `Y_b`.
///
/// No allocation; no finiteness check of the inputs.
///
/// # Errors
///
/// [`DynamicsError::Shape`] if a vector is not `model.dof()` long, `columns` is not one entry per
/// standard parameter, `y` is not `n` times the number of columns long, or `ws` was made for
/// another number of bodies.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub fn slotine_li_real<R: Real>(
    model: &Model,
    ws: &mut RealWorkspace<R>,
    q: &[R],
    qd: &[R],
    qd_r: &[R],
    qdd_r: &[R],
    columns: Option<&[usize]>,
    y: &mut [R],
) -> Result<(), DynamicsError> {
    check_inputs(model, ws, q, qd, qd_r, qdd_r, columns)?;
    check_len("y", y, model.dof() * width(model.num_parameters(), columns))?;
    slotine_li_real_into(model, ws, q, qd, qd_r, qdd_r, columns, y);
    Ok(())
}

/// The checks of the inputs a Slotine-Li regressor is made of (this function's and
/// regressor_products_real.rs's): the four joint vectors `model.dof()` long, the workspace made
/// for as many bodies, `columns` one entry per standard parameter.
#[inline(always)]
pub(crate) fn check_inputs<R: Real>(model: &Model, ws: &RealWorkspace<R>, q: &[R], qd: &[R], qd_r: &[R], qdd_r: &[R], columns: Option<&[usize]>) -> Result<(), DynamicsError> {
    let n = model.dof();
    check_len("q", q, n)?;
    check_len("qd", qd, n)?;
    check_len("qd_r", qd_r, n)?;
    check_len("qdd_r", qdd_r, n)?;
    check_len("workspace", &ws.x_world, n)?;
    if let Some(map) = columns {
        check_len("columns", map, model.num_parameters())?;
    }
    Ok(())
}

/// [`slotine_li_real`] without the checks.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub(crate) fn slotine_li_real_into<R: Real>(
    model: &Model,
    ws: &mut RealWorkspace<R>,
    q: &[R],
    qd: &[R],
    qd_r: &[R],
    qdd_r: &[R],
    columns: Option<&[usize]>,
    y: &mut [R],
) {
    let n = model.dof();
    // X_i = X_J(q_i) X_T,i;  ^iX_0 = X_i ^pX_0
    for (i, joint) in model.joints.iter().enumerate() {
        ws.x_up[i] = joint_transform(joint, q[i]);
    }
    for (i, joint) in model.joints.iter().enumerate() {
        ws.x_world[i] = match joint.parent {
            Some(p) => ws.x_up[i].compose(&ws.x_world[p]),
            None => ws.x_up[i],
        };
    }
    let a_root = gravity_motion::<R>(model);
    let half = R::splat(0.5);
    for (i, joint) in model.joints.iter().enumerate() {
        let x = ws.x_up[i];
        // v_i = X v_p + S q'_i;  w_i = X w_p + S q'_r,i;  a_i = X a_p + S q''_r,i + (v x S q'_r + w x S q') / 2
        let (mut v, mut w, mut a) = match joint.parent {
            Some(p) => (x.apply_motion(&ws.v[p]), x.apply_motion(&ws.w[p]), x.apply_motion(&ws.a[p])),
            None => (Motion::zero(), Motion::zero(), x.apply_motion(&a_root)),
        };
        add_subspace(joint, &mut v, qd[i]);
        add_subspace(joint, &mut w, qd_r[i]);
        add_subspace(joint, &mut a, qdd_r[i]);
        a += (cross_subspace(joint, &v, qd_r[i]) + cross_subspace(joint, &w, qd[i])).scale(half);
        ws.v[i] = v;
        ws.w[i] = w;
        ws.a[i] = a;
        // A_i = K(a_i) + (v_i x* K(w_i) + w_i x* K(v_i)) / 2, in world coordinates
        slotine_li_block(&a, &v, &w, &mut ws.blocks[i]);
        block_to_world(&ws.x_world[i], &mut ws.blocks[i]);
    }
    // P_j = S_j in world coordinates
    for (j, joint) in model.joints.iter().enumerate() {
        ws.proj[j] = ws.x_world[j].inv_apply_motion(&motion_subspace(joint));
    }
    y.fill(R::zero());
    // y[j, 10 i + c] = P_j . A_i[c] for every ancestor j of every body i
    for i in 0..n {
        let block = &ws.blocks[i];
        for &j in model.ancestors_of(i) {
            let pj = &ws.proj[j];
            // regressor.rs writes `1.0 * value`, the same bits
            let mut put = |c: usize, value: R| match columns {
                None => y[(10 * i + c) * n + j] = value,
                Some(map) if map[10 * i + c] == SKIP => {}
                Some(map) => y[map[10 * i + c] * n + j] = value,
            };
            each_of!(c in [0, 1, 2, 3] => {
                put(c, pj.ang.dot(&block.n[c]) + pj.lin.dot(&block.f[c]));
            });
            each_of!(c in [4, 5, 6, 7, 8, 9] => {
                put(c, pj.ang.dot(&block.n[c]));
            });
        }
    }
    // per-joint columns: rotor q''_r,j, viscous q'_r,j, Coulomb sign(q'_r,j)
    let mut put = |j: usize, k: usize, value: R| match columns {
        None => y[k * n + j] = value,
        Some(map) if map[k] == SKIP => {}
        Some(map) => y[map[k] * n + j] = value,
    };
    let mut col = 10 * n;
    if model.extras.rotor_inertia {
        for j in 0..n {
            put(j, col + j, qdd_r[j]);
        }
        col += n;
    }
    if model.extras.viscous {
        for j in 0..n {
            put(j, col + j, qd_r[j]);
        }
        col += n;
    }
    if model.extras.coulomb {
        for j in 0..n {
            put(j, col + j, qd_r[j].sign());
        }
    }
}

/// `theta_b = map theta` into `theta_b`, lane by lane (`BaseParameters::project`, the same
/// products summed in the same order: column by column).
///
/// # Errors
///
/// [`DynamicsError::Shape`] if `theta` is not one entry per standard parameter or `theta_b` one
/// per base parameter.
#[inline(always)]
pub fn project_real<R: Real>(base: &BaseParameters, theta: &[R], theta_b: &mut [R]) -> Result<(), DynamicsError> {
    let (r, p) = base.map.shape();
    check_len("theta", theta, p)?;
    check_len("theta_b", theta_b, r)?;
    if p == 0 {
        theta_b.fill(R::zero());
        return Ok(());
    }
    // column 0 sets, the others add: y = map[:, 0] theta_0 + map[:, 1] theta_1 + ...
    for (i, out) in theta_b.iter_mut().enumerate() {
        *out = R::splat(base.map[(i, 0)]) * theta[0];
    }
    for j in 1..p {
        for (i, out) in theta_b.iter_mut().enumerate() {
            *out = R::splat(base.map[(i, j)]) * theta[j] + *out;
        }
    }
    Ok(())
}
