//! Forward dynamics by the articulated-body algorithm over a [`Real`] number type: the ABA of
//! aba.rs on `f64` or on SIMD lanes of independent runs of one tree (each lane with its own state,
//! torque and body numbers; the kinematics shared).
//!
//! # Math
//!
//! Table 7.1 of Featherstone 2008 in world coordinates, exactly as aba.rs (which see):
//!
//! ```text
//! forward:   ^iX_0 = X_J(q_i) X_T,i ^pX_0;  S_i = ^0X_i S_i,body;  v_i = v_p + S_i q'_i
//!            c_i = v_i x S_i q'_i;  I^A_i = ^iX_0^T I_i ^iX_0;  p^A_i = v_i x* I^A_i v_i
//! backward:  U_i = I^A_i S_i;  D_i = S_i^T U_i + I_a,i
//!            u_i = tau_i - F_v,i q'_i - F_c,i sign(q'_i) - S_i^T p^A_i
//!            I^A_p += I^A_i - U_i D_i^-1 U_i^T;  p^A_p += p^A_i + I^a_i c_i + U_i D_i^-1 u_i
//! forward:   a'_i = a_p + c_i  (a_root = -g);  q''_i = D_i^-1 (u_i - U_i^T a'_i);  a_i = a'_i + S_i q''_i
//! ```
//!
//! # Bit-identity
//!
//! The operations and their order are those of aba.rs, so [`aba_real`] on `f64` gives the bits of
//! `Dynamics::forward_dynamics` of a `Model` (crates/dynamics/tests/real_algorithms.rs checks it on
//! the Panda, UR5, Baxter and random trees), and each lane of a [`crate::Lanes`] instance that
//! instance for that lane's inputs to within a rounding per multiply-add (the spatial algebra's
//! are fused in lanes, [`crate::Real::mul_add`]; to 1e-12 in the tests). The one difference is the singular case: aba.rs
//! returns at the first `D_i <= 0` (from the leaves), the lanes cannot, so [`aba_real`] finishes
//! every lane and returns a mask of the lanes that had one (their `q''` is then no result).
//!
//! # References
//!
//! Featherstone 2008, *Rigid Body Dynamics Algorithms*, ch. 7.3, table 7.1; Pinocchio's
//! `abaWorldConvention`; IEEE 754-2019, sections 5.4 and 5.4.1 (correctly rounded operations,
//! and the fused multiply-add).

use crate::error::DynamicsError;
use crate::model::{AxisKind, Joint, JointKind, Model};
use crate::real::Real;
use crate::spatial_real::{
    check_len, gravity_motion, joint_transform, splat3, ArticulatedInertia, BodyParameters, Motion, RealWorkspace, Transform, V3,
};

/// `^0X_i S_i`: the joint's motion subspace in world coordinates (aba.rs's `world_subspace`).
#[inline(always)]
fn world_subspace<R: Real>(joint: &Joint, x_world: &Transform<R>) -> Motion<R> {
    let axis = match joint.axis_kind {
        AxisKind::X => x_world.rot.row(0),
        AxisKind::Y => x_world.rot.row(1),
        AxisKind::Z => x_world.rot.row(2),
        AxisKind::General => x_world.rot.tr_mul_inlined(&splat3::<R>(&joint.axis)),
    };
    match joint.kind {
        JointKind::Revolute => Motion::new(axis, x_world.trans.cross(&axis)),
        JointKind::Prismatic => Motion::new(V3::zeros(), axis),
    }
}

/// `q'' = H^-1 (tau - C q' - G - F(q'))` into `qdd` by the ABA, for the tree `model` with the body
/// numbers `params` (lane by lane), in the scratch space `ws`; returns the lanes whose mass matrix
/// is not positive definite (some pivot `D_i` not positive, or NaN), whose `qdd` is no result.
///
/// No allocation; no finiteness check of the inputs (a non-finite input gives non-finite outputs
/// or a singular lane, as in aba.rs).
///
/// # Errors
///
/// [`DynamicsError::Shape`] if a slice is not `model.dof()` long or `params` / `ws` were made for
/// another number of bodies.
#[inline(always)]
pub fn aba_real<R: Real>(
    model: &Model,
    params: &BodyParameters<R>,
    ws: &mut RealWorkspace<R>,
    q: &[R],
    qd: &[R],
    tau: &[R],
    qdd: &mut [R],
) -> Result<R::Mask, DynamicsError> {
    let n = model.dof();
    check_len("q", q, n)?;
    check_len("qd", qd, n)?;
    check_len("tau", tau, n)?;
    check_len("qdd", qdd, n)?;
    check_len("params.inertia", &params.inertia, n)?;
    check_len("params.rotor_inertia", &params.rotor_inertia, n)?;
    check_len("params.viscous", &params.viscous, n)?;
    check_len("params.coulomb", &params.coulomb, n)?;
    check_len("workspace", &ws.x_world, n)?;
    Ok(aba_real_into(model, params, ws, q, qd, tau, qdd))
}

/// [`aba_real`] without the length checks.
#[inline(always)]
pub(crate) fn aba_real_into<R: Real>(
    model: &Model,
    params: &BodyParameters<R>,
    ws: &mut RealWorkspace<R>,
    q: &[R],
    qd: &[R],
    tau: &[R],
    qdd: &mut [R],
) -> R::Mask {
    let n = model.dof();
    // every array cut to the `n` bodies once, so that the passes' `[i]` (i < n) need no bounds
    // check (the workspace was made for `n` bodies, the slices are `n` long: the checks of
    // `aba_real`); a parent's `[p]` keeps its check
    let joints = &model.joints[..n];
    let (q, qd, tau, qdd) = (&q[..n], &qd[..n], &tau[..n], &mut qdd[..n]);
    let (inertia, rotor, viscous, coulomb) = (&params.inertia[..n], &params.rotor_inertia[..n], &params.viscous[..n], &params.coulomb[..n]);
    let RealWorkspace { x_world, v: ws_v, a: ws_a, f: ws_f, ia: ws_ia, u_aba, d_inv: ws_d_inv, proj, .. } = ws;
    let (x_world, ws_v, ws_a, ws_f, ws_ia, u_aba, ws_d_inv, proj) =
        (&mut x_world[..n], &mut ws_v[..n], &mut ws_a[..n], &mut ws_f[..n], &mut ws_ia[..n], &mut u_aba[..n], &mut ws_d_inv[..n], &mut proj[..n]);
    for i in 0..n {
        let joint = &joints[i];
        // ^iX_0 = X_J(q_i) X_T,i ^pX_0;  S_i = ^0X_i S_i,body
        let x_up = joint_transform(joint, q[i]);
        let (x_w, v_p) = match joint.parent {
            Some(p) => (x_up.compose(&x_world[p]), ws_v[p]),
            None => (x_up, Motion::zero()),
        };
        let s = world_subspace(joint, &x_w);
        // v_i = v_p + S_i q'_i;  c_i = v_i x S_i q'_i  (kept in `a` until the last pass)
        let s_qd = s.scale(qd[i]);
        let v = v_p + s_qd;
        ws_a[i] = v.cross_motion(&s_qd);
        // I^A_i = ^iX_0^T I_i ^iX_0;  p^A_i = v_i x* I^A_i v_i
        let body = inertia[i].transform_to_parent(&x_w);
        ws_f[i] = v.cross_force(&body.mul_motion(&v));
        ws_ia[i] = ArticulatedInertia::from_rigid(&body);
        ws_v[i] = v;
        proj[i] = s;
        x_world[i] = x_w;
    }
    let zero = R::zero();
    // 0 while every D_i > 0, NaN once one is not: 1 / sqrt(D_i) is finite exactly for
    // 0 < D_i <= inf (NaN below 0 and for NaN, infinite at +-0); one mask at the end
    let mut chk = zero;
    for i in (0..n).rev() {
        let joint = &joints[i];
        let s = proj[i];
        // U_i = I^A_i S_i;  D_i = S_i^T U_i + I_a,i
        let u_col = ws_ia[i].mul_motion(&s);
        let d = s.dot(&u_col) + rotor[i];
        chk += (R::one() / d.sqrt()) * zero;
        let d_inv = R::one() / d;
        // u_i = tau_i - F_v,i q'_i - F_c,i sign(q'_i) - S_i^T p^A_i  (kept in `qdd` until the last pass)
        let u = tau[i] - viscous[i] * qd[i] - coulomb[i] * qd[i].sign() - s.dot(&ws_f[i]);
        qdd[i] = u;
        ws_d_inv[i] = d_inv;
        u_aba[i] = u_col;
        if let Some(p) = joint.parent {
            // I^a_i = I^A_i - U_i D_i^-1 U_i^T;  p^a_i = p^A_i + I^a_i c_i + U_i D_i^-1 u_i
            let ia = ws_ia[i].sub_outer(&u_col, d_inv);
            let pa = ws_f[i] + ia.mul_motion(&ws_a[i]) + u_col.scale(u * d_inv);
            // I^A_p += I^a_i;  p^A_p += p^a_i
            ws_ia[p] += ia;
            ws_f[p] += pa;
        }
    }
    let a_root = gravity_motion::<R>(model);
    for i in 0..n {
        let joint = &joints[i];
        // a'_i = a_p + c_i
        let a_p = match joint.parent {
            Some(p) => ws_a[p],
            None => a_root,
        };
        let a = a_p + ws_a[i];
        // q''_i = D_i^-1 (u_i - U_i^T a'_i)
        let qdd_i = (qdd[i] - a.dot(&u_aba[i])) * ws_d_inv[i];
        qdd[i] = qdd_i;
        // a_i = a'_i + S_i q''_i
        ws_a[i] = a + proj[i].scale(qdd_i);
    }
    R::mask_not(chk.is_finite())
}
