//! Poses, rotations and the object's tracking error for the cooperative controller and plant:
//! the task space of the arms (planar or spatial), rotation logarithms, quaternions, and the
//! error `e_o`, the reference twist `nu_r` and its derivative.
//!
//! Everything is computed in three dimensions; a planar task (the vertical x-y plane, rotations
//! about z) keeps the rows `v_x, v_y, w_z` of every twist and wrench (`[0, 1, 5]` of a
//! six-vector, linear part first), where the out-of-plane components vanish identically.
//!
//! # Math
//!
//! Twists `nu = [v; w]` (velocity of the frame origin and angular velocity, world axes: the
//! local-world-aligned convention of Pinocchio), wrenches `[f; n]` about the same point.
//!
//! ```text
//! position error    e_p = p - p_d                           e_p' = v - v_d
//! rotation error    R_e = R R_d^T,  phi = log(R_e)          phi' = J_l^-1(phi) w_e,  w_e = w - R_e w_d
//! reference twist   nu_r = [v_d - L_p e_p;  R_e w_d - L_R phi]
//! its derivative    nu_r' = [a_d - L_p e_p';  w_e x (R_e w_d) + R_e w_d' - L_R phi']
//! J_l^-1(phi) = I - S(phi)/2 + (1/th^2 - (1 + cos th) / (2 th sin th)) S(phi)^2,  th = |phi|
//! ```
//!
//! On `s_o = nu - nu_r = 0` the errors obey `e_p' = -L_p e_p`, `phi' = -L_R phi` (for a scalar
//! `L_R`, since `J_l^-1(phi) phi = phi`): `R_e w_d` (not `w_d`) makes the rotation error converge
//! while the desired frame turns. In the plane `R_e w_d = w_d`, `J_l^-1(phi) w_e = w_e` and
//! `phi = theta - theta_d` (wrapped to `(-pi, pi]`).
//!
//! # References
//!
//! Murray, Li & Sastry 1994, *A Mathematical Introduction to Robotic Manipulation*, ch. 2
//! (exponential coordinates); Bullo & Murray 1995, "Proportional derivative (PD) control on the
//! Euclidean group" (the error on SE(3)); Sola, Deray & Atchuthan 2018, "A micro Lie theory for
//! state estimation in robotics", appendix B (`J_l^-1` of SO(3)); Shepperd 1978 (quaternion from
//! a rotation matrix).

use nalgebra::{Matrix3, Vector3};

/// Whether the arms and the object move in the vertical x-y plane (three task coordinates
/// `x, y, angle about z`) or in space (six).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum TaskSpace {
    /// The x-y plane; twists `[v_x, v_y, w_z]`, wrenches `[f_x, f_y, n_z]`.
    Planar,
    /// Space; twists `[v; w]`, wrenches `[f; n]`.
    Spatial,
}

const PLANAR_ROWS: [usize; 3] = [0, 1, 5];
const SPATIAL_ROWS: [usize; 6] = [0, 1, 2, 3, 4, 5];

impl TaskSpace {
    /// Number of task coordinates `m` (3 or 6): the length of a twist or wrench.
    pub fn dim(self) -> usize {
        match self {
            TaskSpace::Planar => 3,
            TaskSpace::Spatial => 6,
        }
    }

    /// Which rows of a six-vector `[linear; angular]` the task keeps.
    pub fn rows(self) -> &'static [usize] {
        match self {
            TaskSpace::Planar => &PLANAR_ROWS,
            TaskSpace::Spatial => &SPATIAL_ROWS,
        }
    }

    /// Length of a logged pose: `x, y, angle` (planar) or `x, y, z, q_w, q_x, q_y, q_z`.
    pub fn pose_len(self) -> usize {
        match self {
            TaskSpace::Planar => 3,
            TaskSpace::Spatial => 7,
        }
    }

    /// `"planar"` or `"spatial"`.
    pub fn name(self) -> &'static str {
        match self {
            TaskSpace::Planar => "planar",
            TaskSpace::Spatial => "spatial",
        }
    }

    /// The task coordinates of a six-vector `[lin; ang]` into `out` (`m` long).
    #[inline]
    pub fn select(self, six: &[f64; 6], out: &mut [f64]) {
        for (o, &r) in out.iter_mut().zip(self.rows()) {
            *o = six[r];
        }
    }

    /// A six-vector `[lin; ang]` from task coordinates (zeros elsewhere).
    #[inline]
    pub fn embed(self, x: &[f64]) -> [f64; 6] {
        let mut six = [0.0; 6];
        for (&r, &v) in self.rows().iter().zip(x) {
            six[r] = v;
        }
        six
    }

    /// The linear and angular parts of task coordinates as three-vectors.
    #[inline]
    pub fn split(self, x: &[f64]) -> (Vector3<f64>, Vector3<f64>) {
        let s = self.embed(x);
        (Vector3::new(s[0], s[1], s[2]), Vector3::new(s[3], s[4], s[5]))
    }

    /// Task coordinates from linear and angular three-vectors.
    #[inline]
    pub fn join(self, lin: &Vector3<f64>, ang: &Vector3<f64>, out: &mut [f64]) {
        let six = [lin.x, lin.y, lin.z, ang.x, ang.y, ang.z];
        self.select(&six, out);
    }
}

/// A rigid placement: `rot` maps the frame's coordinates to world coordinates, `pos` is its
/// origin in world coordinates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pose {
    /// Rotation (columns: the frame's axes in world coordinates).
    pub rot: Matrix3<f64>,
    /// Origin (world coordinates).
    pub pos: Vector3<f64>,
}

impl Default for Pose {
    fn default() -> Self {
        Pose::IDENTITY
    }
}

impl Pose {
    /// The world frame.
    pub const IDENTITY: Pose = Pose { rot: Matrix3::new(1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0), pos: Vector3::new(0.0, 0.0, 0.0) };

    /// A pose from rotation and origin.
    pub fn new(rot: Matrix3<f64>, pos: Vector3<f64>) -> Self {
        Pose { rot, pos }
    }

    /// A planar pose: origin `(x, y, 0)`, rotated by `angle` about z.
    pub fn planar(x: f64, y: f64, angle: f64) -> Self {
        Pose { rot: rot_z(angle), pos: Vector3::new(x, y, 0.0) }
    }

    /// `self * other`: `other` given in `self`'s coordinates, expressed in the world.
    #[inline]
    pub fn compose(&self, other: &Pose) -> Pose {
        Pose { rot: self.rot * other.rot, pos: self.pos + self.rot * other.pos }
    }

    /// The inverse placement.
    #[inline]
    pub fn inverse(&self) -> Pose {
        let rt = self.rot.transpose();
        Pose { rot: rt, pos: -(rt * self.pos) }
    }

    /// The planar angle about z, `atan2(R_10, R_00)`.
    #[inline]
    pub fn angle(&self) -> f64 {
        self.rot[(1, 0)].atan2(self.rot[(0, 0)])
    }

    /// The logged pose: `x, y, angle` (planar) or `x, y, z, q_w, q_x, q_y, q_z`.
    pub fn write(&self, space: TaskSpace, out: &mut [f64]) {
        match space {
            TaskSpace::Planar => {
                out[0] = self.pos.x;
                out[1] = self.pos.y;
                out[2] = self.angle();
            }
            TaskSpace::Spatial => {
                out[..3].copy_from_slice(self.pos.as_slice());
                out[3..7].copy_from_slice(&quaternion_from_rotation(&self.rot));
            }
        }
    }
}

/// The rotation by `angle` about z.
#[inline]
pub fn rot_z(angle: f64) -> Matrix3<f64> {
    let (s, c) = angle.sin_cos();
    Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0)
}

/// The rotation `R_z(yaw) R_y(pitch) R_x(roll)` (URDF's `rpy`).
pub fn rotation_rpy(roll: f64, pitch: f64, yaw: f64) -> Matrix3<f64> {
    adaptarm_dynamics::spatial::rpy(roll, pitch, yaw)
}

/// `S(a)`, with `S(a) b = a x b`.
#[inline]
pub fn skew(a: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -a.z, a.y, a.z, 0.0, -a.x, -a.y, a.x, 0.0)
}

/// The unit quaternion `[w, x, y, z]` (with `w >= 0`) of a rotation matrix (Shepperd's method).
pub fn quaternion_from_rotation(r: &Matrix3<f64>) -> [f64; 4] {
    let tr = r[(0, 0)] + r[(1, 1)] + r[(2, 2)];
    let q = if tr > r[(0, 0)].max(r[(1, 1)]).max(r[(2, 2)]) {
        let s = 2.0 * (1.0 + tr).sqrt();
        [0.25 * s, (r[(2, 1)] - r[(1, 2)]) / s, (r[(0, 2)] - r[(2, 0)]) / s, (r[(1, 0)] - r[(0, 1)]) / s]
    } else if r[(0, 0)] >= r[(1, 1)] && r[(0, 0)] >= r[(2, 2)] {
        let s = 2.0 * (1.0 + r[(0, 0)] - r[(1, 1)] - r[(2, 2)]).sqrt();
        [(r[(2, 1)] - r[(1, 2)]) / s, 0.25 * s, (r[(0, 1)] + r[(1, 0)]) / s, (r[(0, 2)] + r[(2, 0)]) / s]
    } else if r[(1, 1)] >= r[(2, 2)] {
        let s = 2.0 * (1.0 + r[(1, 1)] - r[(0, 0)] - r[(2, 2)]).sqrt();
        [(r[(0, 2)] - r[(2, 0)]) / s, (r[(0, 1)] + r[(1, 0)]) / s, 0.25 * s, (r[(1, 2)] + r[(2, 1)]) / s]
    } else {
        let s = 2.0 * (1.0 + r[(2, 2)] - r[(0, 0)] - r[(1, 1)]).sqrt();
        [(r[(1, 0)] - r[(0, 1)]) / s, (r[(0, 2)] + r[(2, 0)]) / s, (r[(1, 2)] + r[(2, 1)]) / s, 0.25 * s]
    };
    let n = (q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]).sqrt();
    let sign = if q[0] < 0.0 { -1.0 } else { 1.0 };
    [sign * q[0] / n, sign * q[1] / n, sign * q[2] / n, sign * q[3] / n]
}

/// The rotation matrix of the quaternion `[w, x, y, z]` (normalised first).
pub fn rotation_from_quaternion(q: &[f64]) -> Matrix3<f64> {
    let n = (q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]).sqrt();
    let (w, x, y, z) = (q[0] / n, q[1] / n, q[2] / n, q[3] / n);
    Matrix3::new(
        1.0 - 2.0 * (y * y + z * z),
        2.0 * (x * y - w * z),
        2.0 * (x * z + w * y),
        2.0 * (x * y + w * z),
        1.0 - 2.0 * (x * x + z * z),
        2.0 * (y * z - w * x),
        2.0 * (x * z - w * y),
        2.0 * (y * z + w * x),
        1.0 - 2.0 * (x * x + y * y),
    )
}

/// `q' = [0, w] (x) q / 2`: the derivative of the unit quaternion `[w, x, y, z]` of a frame
/// turning at the world angular velocity `w`.
#[inline]
pub fn quaternion_derivative(q: &[f64], w: &Vector3<f64>, dq: &mut [f64]) {
    dq[0] = -0.5 * (w.x * q[1] + w.y * q[2] + w.z * q[3]);
    dq[1] = 0.5 * (w.x * q[0] + w.y * q[3] - w.z * q[2]);
    dq[2] = 0.5 * (-w.x * q[3] + w.y * q[0] + w.z * q[1]);
    dq[3] = 0.5 * (w.x * q[2] - w.y * q[1] + w.z * q[0]);
}

/// `log(R)`: the rotation vector `phi` (axis times angle, `|phi| <= pi`) with `exp(S(phi)) = R`,
/// from the quaternion (accurate at every angle).
pub fn log_rotation(r: &Matrix3<f64>) -> Vector3<f64> {
    let q = quaternion_from_rotation(r);
    let v = Vector3::new(q[1], q[2], q[3]);
    let s = v.norm();
    if s < 1e-300 {
        return Vector3::zeros();
    }
    // theta = 2 atan2(|v|, w), w >= 0; theta / sin(theta / 2) -> 2 as theta -> 0
    let theta = 2.0 * s.atan2(q[0]);
    v * (theta / s)
}

/// `exp(S(phi))` (Rodrigues).
pub fn exp_rotation(phi: &Vector3<f64>) -> Matrix3<f64> {
    let th = phi.norm();
    let k = skew(phi);
    let (a, b) = if th < 1e-6 {
        (1.0 - th * th / 6.0, 0.5 - th * th / 24.0)
    } else {
        (th.sin() / th, (1.0 - th.cos()) / (th * th))
    };
    Matrix3::identity() + k * a + k * k * b
}

/// `J_l^-1(phi)`, the inverse left Jacobian of SO(3): `phi' = J_l^-1(phi) w_e` for
/// `R_e = exp(S(phi))` turning at `w_e` (world).
pub fn left_jacobian_inverse(phi: &Vector3<f64>) -> Matrix3<f64> {
    let th = phi.norm();
    let k = skew(phi);
    let c = if th < 1e-4 {
        1.0 / 12.0 + th * th / 720.0
    } else {
        1.0 / (th * th) - (1.0 + th.cos()) / (2.0 * th * th.sin())
    };
    Matrix3::identity() - k * 0.5 + k * k * c
}

/// The object's tracking error and reference twist at one instant (see the module
/// documentation); every vector in task coordinates (`m` long).
#[derive(Clone, Debug, PartialEq)]
pub struct TrackingError {
    /// `e_o = [p - p_d; phi]`.
    pub e: Vec<f64>,
    /// `e_o'`.
    pub e_dot: Vec<f64>,
    /// `nu_r`.
    pub nu_r: Vec<f64>,
    /// `nu_r'`.
    pub nu_r_dot: Vec<f64>,
}

impl TrackingError {
    /// Zeros for a task of `m` coordinates.
    pub fn new(m: usize) -> Self {
        TrackingError { e: vec![0.0; m], e_dot: vec![0.0; m], nu_r: vec![0.0; m], nu_r_dot: vec![0.0; m] }
    }

    /// The error of `pose` (twist `nu`) against the desired `pose_d` (twist `nu_d`, its derivative
    /// `acc_d`), with the gains `lambda` (`m`, diagonal), into `self`.
    #[allow(clippy::too_many_arguments)]
    pub fn evaluate(&mut self, space: TaskSpace, pose: &Pose, nu: &[f64], pose_d: &Pose, nu_d: &[f64], acc_d: &[f64], lambda: &[f64]) {
        let (v, w) = space.split(nu);
        let (v_d, w_d) = space.split(nu_d);
        let (a_d, wd_d) = space.split(acc_d);
        let (lam_p, lam_r) = space.split(lambda);
        let e_p = pose.pos - pose_d.pos;
        let r_e = pose.rot * pose_d.rot.transpose();
        let phi = log_rotation(&r_e);
        let re_wd = r_e * w_d;
        let w_e = w - re_wd;
        let phi_dot = left_jacobian_inverse(&phi) * w_e;
        let e_p_dot = v - v_d;
        let nu_r_lin = v_d - lam_p.component_mul(&e_p);
        let nu_r_ang = re_wd - lam_r.component_mul(&phi);
        let nu_rd_lin = a_d - lam_p.component_mul(&e_p_dot);
        let nu_rd_ang = w_e.cross(&re_wd) + r_e * wd_d - lam_r.component_mul(&phi_dot);
        space.join(&e_p, &phi, &mut self.e);
        space.join(&e_p_dot, &phi_dot, &mut self.e_dot);
        space.join(&nu_r_lin, &nu_r_ang, &mut self.nu_r);
        space.join(&nu_rd_lin, &nu_rd_ang, &mut self.nu_r_dot);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rot(phi: [f64; 3]) -> Matrix3<f64> {
        exp_rotation(&Vector3::from(phi))
    }

    #[test]
    fn log_inverts_exp_and_quaternions_round_trip() {
        for phi in [[0.0, 0.0, 0.0], [1e-9, -2e-9, 0.0], [0.3, -0.2, 0.9], [0.0, 0.0, 3.1], [2.0, 1.0, -1.5]] {
            let r = rot(phi);
            let back = log_rotation(&r);
            let want = Vector3::from(phi);
            assert!((back - want).norm() < 1e-12, "{phi:?} -> {back:?}");
            let q = quaternion_from_rotation(&r);
            assert!((rotation_from_quaternion(&q) - r).norm() < 1e-14);
        }
    }

    #[test]
    fn error_derivative_and_reference_derivative_match_finite_differences() {
        // a frame and a desired frame turning and moving; d/dt of e and nu_r by central differences
        let motion = |t: f64| -> (Pose, [f64; 6], Pose, [f64; 6], [f64; 6]) {
            let w = Vector3::new(0.4, -0.3, 0.8);
            let wd_of = |t: f64| Vector3::new(0.2 * t, 0.5, -0.3 + 0.1 * t * t);
            // the desired rotation exp(S(int w_d)) is not closed form; use a rotation about a fixed
            // axis with a varying rate instead: R_d = exp(S(a th(t))), w_d = a th'(t)
            let a = Vector3::new(0.6, 0.0, 0.8);
            let th = 0.3 * t + 0.2 * t * t;
            let (thd, thdd) = (0.3 + 0.4 * t, 0.4);
            let _ = wd_of;
            let rd = exp_rotation(&(a * th));
            let r = exp_rotation(&(w * t)) * rot([0.1, 0.2, -0.1]);
            let p = Vector3::new(t.sin(), 0.3 * t, t * t);
            let v = Vector3::new(t.cos(), 0.3, 2.0 * t);
            let pd = Vector3::new(0.1 * t, 0.0, 0.5);
            let vd = Vector3::new(0.1, 0.0, 0.0);
            let nu = [v.x, v.y, v.z, w.x, w.y, w.z];
            let nud = [vd.x, vd.y, vd.z, a.x * thd, a.y * thd, a.z * thd];
            let accd = [0.0, 0.0, 0.0, a.x * thdd, a.y * thdd, a.z * thdd];
            (Pose::new(r, p), nu, Pose::new(rd, pd), nud, accd)
        };
        let lambda = [2.0, 3.0, 4.0, 5.0, 6.0, 7.0];
        let eval = |t: f64| {
            let (pose, nu, pd, nud, accd) = motion(t);
            let mut te = TrackingError::new(6);
            te.evaluate(TaskSpace::Spatial, &pose, &nu, &pd, &nud, &accd, &lambda);
            te
        };
        let (t, h) = (0.7, 1e-5);
        let (a, b, c) = (eval(t - h), eval(t + h), eval(t));
        for i in 0..6 {
            let de = (b.e[i] - a.e[i]) / (2.0 * h);
            let dn = (b.nu_r[i] - a.nu_r[i]) / (2.0 * h);
            assert!((de - c.e_dot[i]).abs() < 1e-8, "e'[{i}]: {de} vs {}", c.e_dot[i]);
            assert!((dn - c.nu_r_dot[i]).abs() < 1e-8, "nu_r'[{i}]: {dn} vs {}", c.nu_r_dot[i]);
        }
    }

    #[test]
    fn the_plane_keeps_rows_0_1_5() {
        let mut out = [0.0; 3];
        TaskSpace::Planar.select(&[1.0, 2.0, 3.0, 4.0, 5.0, 6.0], &mut out);
        assert_eq!(out, [1.0, 2.0, 6.0]);
        assert_eq!(TaskSpace::Planar.embed(&out), [1.0, 2.0, 0.0, 0.0, 0.0, 6.0]);
        let p = Pose::planar(0.5, 0.2, 0.3);
        assert!((p.angle() - 0.3).abs() < 1e-15);
        let q = p.compose(&p.inverse());
        assert!((q.rot - Matrix3::identity()).norm() < 1e-15 && q.pos.norm() < 1e-15);
    }
}
