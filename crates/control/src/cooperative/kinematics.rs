//! One arm's grasp frame in the world: its placement, Jacobian `J` (local-world-aligned: the
//! velocity of the grasp point and the angular velocity, world axes), the Jacobian's time
//! derivative `J'` as a matrix (needed on vectors other than `q'`), and the bias `J' q'`; for
//! an arm whose base sits anywhere in the world.
//!
//! # Math
//!
//! With the world Jacobian's columns `S_j = [r_j x a_j; a_j]` (revolute) or `[a_j; 0]`
//! (prismatic) from [`adaptarm_dynamics::Model::frame_jacobian`] (base coordinates), the spatial
//! velocity of the bodies before joint `j`, `v_b(j) = (u, w) = sum_{k < j} S_k q'_k` (the
//! columns of joints off the frame's path are zero, and a model's parents come before their
//! children, so `k < j` is "on the path before `j`"), and `S_j' = v_b(j) x S_j` (Featherstone's
//! `a_i = a_p + v_i x S_i q'_i`), the local-world-aligned column and its derivative are
//!
//! ```text
//! J_j  = [lin_j + a_j x p;  a_j]
//! J_j' = [(w x lin_j + u x a_j) + (w x a_j) x p + a_j x v_p;  w x a_j],   v_p = J q'
//! ```
//!
//! (`lin_j, a_j` the linear and angular rows of `S_j`, `p` the grasp point), and `J' q'` is the
//! frame's classical bias acceleration. A base at `(R_b, t_b)` rotates all of them by `R_b` and
//! moves the placement.
//!
//! # References
//!
//! Featherstone 2008, sec. 2.9-2.11 and 5.3; Pinocchio, `getFrameJacobianTimeVariation`
//! (`LOCAL_WORLD_ALIGNED`), which this matches.

use std::sync::Arc;

use adaptarm_dynamics::{Dynamics, Model, Reference, Workspace};
use nalgebra::{DMatrix, Vector3};

use crate::cooperative::linalg::{cholesky_in_place, cholesky_solve, mat_t_vec};
use crate::cooperative::pose::{log_rotation, Pose, TaskSpace};
use crate::error::ControlError;

/// An arm's grasp frame and what the cooperative controller and plant compute of it at each
/// evaluation (see the module documentation).
#[derive(Debug)]
pub struct ArmKinematics {
    model: Arc<Model>,
    frame: usize,
    base: Pose,
    space: TaskSpace,
    ws: Workspace,
    jw: DMatrix<f64>,
    p_base: Vector3<f64>,
    zeros: Vec<f64>,
    /// The grasp frame's world placement at the last update.
    pub placement: Pose,
    /// `J` in task rows (`m x n`, row-major), world axes.
    pub jacobian: Vec<f64>,
    /// `J'` in task rows (`m x n`, row-major).
    pub jacobian_dot: Vec<f64>,
    /// `J q'` (`m`): the grasp frame's twist.
    pub twist: Vec<f64>,
    /// `J' q'` (`m`).
    pub bias: Vec<f64>,
}

impl Clone for ArmKinematics {
    fn clone(&self) -> Self {
        ArmKinematics {
            model: self.model.clone(),
            frame: self.frame,
            base: self.base,
            space: self.space,
            ws: Dynamics::workspace(self.model.as_ref()),
            jw: self.jw.clone(),
            p_base: self.p_base,
            zeros: self.zeros.clone(),
            placement: self.placement,
            jacobian: self.jacobian.clone(),
            jacobian_dot: self.jacobian_dot.clone(),
            twist: self.twist.clone(),
            bias: self.bias.clone(),
        }
    }
}

impl ArmKinematics {
    /// The grasp frame `frame` of `model` (a frame index), with the arm's base at `base` in the
    /// world, in `space`.
    ///
    /// # Errors
    ///
    /// [`ControlError::BadOption`] for a frame index out of range.
    pub fn new(model: Arc<Model>, frame: usize, base: Pose, space: TaskSpace) -> Result<Self, ControlError> {
        if frame >= model.frames().len() {
            return Err(ControlError::BadOption { name: "grasp frame".into(), value: format!("#{frame}"), allowed: format!("a frame index below {}", model.frames().len()) });
        }
        let n = model.dof();
        let m = space.dim();
        Ok(ArmKinematics {
            ws: Dynamics::workspace(model.as_ref()),
            jw: DMatrix::zeros(6, n),
            p_base: Vector3::zeros(),
            zeros: vec![0.0; n],
            model,
            frame,
            base,
            space,
            placement: Pose::IDENTITY,
            jacobian: vec![0.0; m * n],
            jacobian_dot: vec![0.0; m * n],
            twist: vec![0.0; m],
            bias: vec![0.0; m],
        })
    }

    /// Number of joints.
    pub fn dof(&self) -> usize {
        self.model.dof()
    }

    /// The arm's kinematic model.
    pub fn model(&self) -> &Arc<Model> {
        &self.model
    }

    /// The grasp frame's index.
    pub fn frame(&self) -> usize {
        self.frame
    }

    /// The base's placement in the world.
    pub fn base(&self) -> &Pose {
        &self.base
    }

    /// The task space.
    pub fn space(&self) -> TaskSpace {
        self.space
    }

    /// The grasp frame's world placement at `q` only (no Jacobian).
    ///
    /// # Errors
    ///
    /// The model's errors ([`ControlError::Dynamics`]).
    pub fn placement_at(&mut self, q: &[f64]) -> Result<Pose, ControlError> {
        let (rot, pos) = self.model.frame_placement(&mut self.ws, q, self.frame)?;
        Ok(self.base.compose(&Pose::new(rot, pos)))
    }

    /// Placement, `J`, `J'`, `J q'` and `J' q'` at `(q, q')` (see the module documentation):
    /// [`ArmKinematics::set_configuration`] then [`ArmKinematics::set_velocity`].
    ///
    /// # Errors
    ///
    /// The model's errors ([`ControlError::Dynamics`]).
    pub fn update(&mut self, q: &[f64], qd: &[f64]) -> Result<(), ControlError> {
        self.set_configuration(q)?;
        self.set_velocity(qd);
        Ok(())
    }

    /// Placement and `J` at `q` (`J'`, the twist and the bias wait for
    /// [`ArmKinematics::set_velocity`]).
    ///
    /// # Errors
    ///
    /// The model's errors ([`ControlError::Dynamics`]).
    pub fn set_configuration(&mut self, q: &[f64]) -> Result<(), ControlError> {
        let n = self.model.dof();
        // one pass for the placement and the world Jacobian (the bias at zero velocity is unused)
        let mut unused = [0.0; 6];
        let (rot, pos) = self.model.frame_kinematics(&mut self.ws, q, &self.zeros, self.frame, Reference::World, &mut self.jw, &mut unused)?;
        self.p_base = pos;
        let r_b = self.base.rot;
        let rows = self.space.rows();
        let jw = self.jw.as_slice();
        for j in 0..n {
            let lin = Vector3::new(jw[6 * j], jw[6 * j + 1], jw[6 * j + 2]);
            let a = Vector3::new(jw[6 * j + 3], jw[6 * j + 4], jw[6 * j + 5]);
            let jl = r_b * (lin + a.cross(&pos));
            let ja = r_b * a;
            let six = [jl.x, jl.y, jl.z, ja.x, ja.y, ja.z];
            for (i, &r) in rows.iter().enumerate() {
                self.jacobian[i * n + j] = six[r];
            }
        }
        self.placement = self.base.compose(&Pose::new(rot, pos));
        Ok(())
    }

    /// `J'`, `J q'` and `J' q'` at the configuration of the last
    /// [`ArmKinematics::set_configuration`] and the velocity `qd`.
    pub fn set_velocity(&mut self, qd: &[f64]) {
        let n = self.model.dof();
        let p = self.p_base;
        let jw = self.jw.as_slice();
        let col = |j: usize| (Vector3::new(jw[6 * j], jw[6 * j + 1], jw[6 * j + 2]), Vector3::new(jw[6 * j + 3], jw[6 * j + 4], jw[6 * j + 5]));
        // v_p = sum_j (lin_j + a_j x p) q'_j  (base coordinates)
        let mut v_p = Vector3::zeros();
        for j in 0..n {
            let (lin, a) = col(j);
            v_p += (lin + a.cross(&p)) * qd[j];
        }
        let r_b = self.base.rot;
        let rows = self.space.rows();
        let m = rows.len();
        // the bodies' spatial velocity before joint j: (u, w)
        let (mut u, mut w) = (Vector3::zeros(), Vector3::zeros());
        let mut bias_lin = Vector3::zeros();
        let mut bias_ang = Vector3::zeros();
        for j in 0..n {
            let (lin, a) = col(j);
            // J_j' = [(w x lin_j + u x a_j) + (w x a_j) x p + a_j x v_p;  w x a_j]
            let dl = r_b * (w.cross(&lin) + u.cross(&a) + w.cross(&a).cross(&p) + a.cross(&v_p));
            let da = r_b * w.cross(&a);
            let dsix = [dl.x, dl.y, dl.z, da.x, da.y, da.z];
            for (i, &r) in rows.iter().enumerate() {
                self.jacobian_dot[i * n + j] = dsix[r];
            }
            bias_lin += dl * qd[j];
            bias_ang += da * qd[j];
            u += lin * qd[j];
            w += a * qd[j];
        }
        let v_world = r_b * v_p;
        let w_world = r_b * w;
        self.space.join(&v_world, &w_world, &mut self.twist[..m]);
        self.space.join(&bias_lin, &bias_ang, &mut self.bias[..m]);
    }
}

impl ArmKinematics {
    /// The task error of the grasp frame's placement at the last update against `target`:
    /// `[p - p_t; log(R R_t^T)]` in task coordinates (into `out`, `m` long).
    pub fn pose_error(&self, target: &Pose, out: &mut [f64]) {
        let e_p = self.placement.pos - target.pos;
        let phi = log_rotation(&(self.placement.rot * target.rot.transpose()));
        self.space.join(&e_p, &phi, out);
    }

    /// Inverse kinematics: a configuration `q` that puts the grasp frame at `target`, by damped
    /// Newton (Levenberg-Marquardt) steps from `seed` (for a redundant arm, the solution nearest
    /// the seed along the steps). Returns `q` and the final error's norm (m and rad mixed; `<
    /// 1e-12` when it converged). Planning, not feedback: it allocates.
    ///
    /// # Errors
    ///
    /// The model's errors ([`ControlError::Dynamics`]); a seed of the wrong length
    /// ([`ControlError::Shape`]).
    pub fn inverse_kinematics(&mut self, target: &Pose, seed: &[f64]) -> Result<(Vec<f64>, f64), ControlError> {
        let n = self.model.dof();
        let m = self.space.dim();
        if seed.len() != n {
            return Err(ControlError::Shape { argument: "IK seed".into(), expected: format!("({n},)"), actual: format!("({},)", seed.len()) });
        }
        let mut q = seed.to_vec();
        let mut e = vec![0.0; m];
        let mut a = vec![0.0; m * m];
        let mut best = (q.clone(), f64::INFINITY);
        for _ in 0..400 {
            self.set_configuration(&q)?;
            self.pose_error(target, &mut e);
            let norm = e.iter().map(|x| x * x).sum::<f64>().sqrt();
            if norm < best.1 {
                best = (q.clone(), norm);
            }
            if norm < 1e-13 {
                break;
            }
            // dq = -J^T (J J^T + mu^2 1)^-1 e, the step at most 0.3 (rad or m)
            let mu2 = 1e-10 + 1e-2 * norm * norm;
            let j = &self.jacobian;
            for r in 0..m {
                for c in 0..m {
                    a[r * m + c] = (0..n).map(|k| j[r * n + k] * j[c * n + k]).sum::<f64>() + if r == c { mu2 } else { 0.0 };
                }
            }
            if cholesky_in_place(&mut a, m).is_some() {
                break;
            }
            let mut y = e.clone();
            cholesky_solve(&a, m, &mut y);
            let mut dq = vec![0.0; n];
            mat_t_vec(j, m, n, &y, &mut dq);
            let step = dq.iter().map(|x| x * x).sum::<f64>().sqrt();
            let scale = if step > 0.3 { 0.3 / step } else { 1.0 };
            for k in 0..n {
                q[k] -= scale * dq[k];
            }
        }
        self.set_configuration(&best.0)?;
        Ok(best)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use adaptarm_dynamics::spatial::SpatialInertia;
    use adaptarm_dynamics::JointKind;
    use nalgebra::Matrix3;

    /// A spatial 4-joint arm with a prismatic joint and general axes.
    fn arm() -> Arc<Model> {
        let mut m = Model::new("t", "base");
        let inertia = SpatialInertia::from_com(1.0, Vector3::new(0.1, 0.0, 0.0), Matrix3::identity() * 0.01);
        let r = adaptarm_dynamics::spatial::rpy(0.2, -0.1, 0.3);
        let b0 = m.add_joint("j0", "l0", JointKind::Revolute, None, (Matrix3::identity(), Vector3::new(0.0, 0.0, 0.1)), Vector3::z(), inertia).unwrap();
        let b1 = m.add_joint("j1", "l1", JointKind::Revolute, Some(b0), (r, Vector3::new(0.3, 0.0, 0.0)), Vector3::new(0.0, 1.0, 0.2), inertia).unwrap();
        let b2 = m.add_joint("j2", "l2", JointKind::Prismatic, Some(b1), (Matrix3::identity(), Vector3::new(0.2, 0.1, 0.0)), Vector3::new(1.0, 0.0, 0.3), inertia).unwrap();
        let b3 = m.add_joint("j3", "l3", JointKind::Revolute, Some(b2), (r.transpose(), Vector3::new(0.1, 0.0, 0.2)), Vector3::x(), inertia).unwrap();
        let _ = b3;
        let f = m.frame_id("l3").unwrap();
        m.add_frame("grasp", f, (adaptarm_dynamics::spatial::rpy(0.5, 0.1, -0.2), Vector3::new(0.05, 0.02, 0.1))).unwrap();
        Arc::new(m)
    }

    #[test]
    fn jacobian_derivative_matches_finite_differences_and_the_bias() {
        let model = arm();
        let frame = model.frame_id("grasp").unwrap();
        let base = Pose::new(adaptarm_dynamics::spatial::rpy(0.1, 0.4, -0.6), Vector3::new(1.0, -0.5, 0.3));
        let mut k = ArmKinematics::new(model.clone(), frame, base, TaskSpace::Spatial).unwrap();
        let q = [0.3, -0.7, 0.15, 1.1];
        let qd = [0.5, -0.4, 0.3, 0.9];
        k.update(&q, &qd).unwrap();
        let (jac, jdot, bias, twist) = (k.jacobian.clone(), k.jacobian_dot.clone(), k.bias.clone(), k.twist.clone());
        let h = 1e-6;
        let shifted = |s: f64| -> Vec<f64> {
            let mut kk = ArmKinematics::new(model.clone(), frame, base, TaskSpace::Spatial).unwrap();
            let qq: Vec<f64> = q.iter().zip(&qd).map(|(a, b)| a + s * b).collect();
            kk.update(&qq, &qd).unwrap();
            kk.jacobian
        };
        let (jp, jm) = (shifted(h), shifted(-h));
        for i in 0..24 {
            let fd = (jp[i] - jm[i]) / (2.0 * h);
            assert!((fd - jdot[i]).abs() < 1e-7, "J'[{i}] {fd} vs {}", jdot[i]);
        }
        // J q' is the twist, J' q' the bias; the placement's origin moves at the linear twist
        for i in 0..6 {
            let jq: f64 = (0..4).map(|j| jac[i * 4 + j] * qd[j]).sum();
            let jdq: f64 = (0..4).map(|j| jdot[i * 4 + j] * qd[j]).sum();
            assert!((jq - twist[i]).abs() < 1e-13 && (jdq - bias[i]).abs() < 1e-13);
        }
        let mut p = |s: f64| {
            let qq: Vec<f64> = q.iter().zip(&qd).map(|(a, b)| a + s * b).collect();
            k.placement_at(&qq).unwrap().pos
        };
        let v = (p(h) - p(-h)) / (2.0 * h);
        assert!((v - Vector3::new(twist[0], twist[1], twist[2])).norm() < 1e-8);
    }
}
