//! Spatial (6-D) vector algebra in Featherstone's convention, stored as pairs of 3-vectors.
//!
//! A motion vector is `(angular, linear)` = `(w, v)`, a force vector is `(moment, force)` = `(n, f)`,
//! both expressed in some frame's coordinates at that frame's origin. A [`Transform`] `X = ^B X_A`
//! maps motion vectors from frame A coordinates to frame B coordinates; it is stored as the rotation
//! `rot` (A coordinates to B coordinates) and `trans`, the position of B's origin in A coordinates.
//!
//! # Math
//!
//! ```text
//! X m      = (E w,  E (v - r x w))                 motion transform
//! X^* f    = (E (n - r x f),  E f)                 force transform
//! X^T f_B  = (E^T n + r x E^T f,  E^T f)           force from B back to A
//! m1 x m2  = (w1 x w2,  w1 x v2 + v1 x w2)         motion cross product
//! m x* f   = (w x n + v x f,  w x f)               force cross product
//! I m      = (I_o w + h x v,  m v - h x w)         inertia about the frame origin, h = m c
//! ```
//!
//! # References
//!
//! Featherstone 2008, *Rigid Body Dynamics Algorithms*, ch. 2.

use nalgebra::{Matrix3, Vector3};

/// A spatial motion vector `(w, v)`: angular then linear part.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Motion {
    /// Angular part `w`.
    pub ang: Vector3<f64>,
    /// Linear part `v` (velocity of the point at the frame origin).
    pub lin: Vector3<f64>,
}

/// A spatial force vector `(n, f)`: moment about the frame origin, then force.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Force {
    /// Moment `n` about the frame origin.
    pub ang: Vector3<f64>,
    /// Linear force `f`.
    pub lin: Vector3<f64>,
}

impl Motion {
    /// The zero motion.
    pub const ZERO: Motion = Motion { ang: Vector3::new(0.0, 0.0, 0.0), lin: Vector3::new(0.0, 0.0, 0.0) };

    /// `(ang, lin)`.
    #[inline]
    pub fn new(ang: Vector3<f64>, lin: Vector3<f64>) -> Self {
        Motion { ang, lin }
    }

    /// Motion cross product `self x m = (w x w2, w x v2 + v x w2)`.
    #[inline]
    pub fn cross_motion(&self, m: &Motion) -> Motion {
        Motion { ang: self.ang.cross(&m.ang), lin: self.ang.cross(&m.lin) + self.lin.cross(&m.ang) }
    }

    /// Force cross product `self x* f = (w x n + v x f, w x f)`.
    #[inline]
    pub fn cross_force(&self, f: &Force) -> Force {
        Force { ang: self.ang.cross(&f.ang) + self.lin.cross(&f.lin), lin: self.ang.cross(&f.lin) }
    }

    /// Scalar product with a force: power `w . n + v . f`.
    #[inline]
    pub fn dot(&self, f: &Force) -> f64 {
        self.ang.dot(&f.ang) + self.lin.dot(&f.lin)
    }

    /// `self * k`.
    #[inline]
    pub fn scale(&self, k: f64) -> Motion {
        Motion { ang: self.ang * k, lin: self.lin * k }
    }
}

impl std::ops::Add for Motion {
    type Output = Motion;
    #[inline]
    fn add(self, o: Motion) -> Motion {
        Motion { ang: self.ang + o.ang, lin: self.lin + o.lin }
    }
}

impl std::ops::AddAssign for Motion {
    #[inline]
    fn add_assign(&mut self, o: Motion) {
        self.ang += o.ang;
        self.lin += o.lin;
    }
}

impl Force {
    /// The zero force.
    pub const ZERO: Force = Force { ang: Vector3::new(0.0, 0.0, 0.0), lin: Vector3::new(0.0, 0.0, 0.0) };

    /// `(ang, lin)`.
    #[inline]
    pub fn new(ang: Vector3<f64>, lin: Vector3<f64>) -> Self {
        Force { ang, lin }
    }

    /// `self * k`.
    #[inline]
    pub fn scale(&self, k: f64) -> Force {
        Force { ang: self.ang * k, lin: self.lin * k }
    }
}

impl std::ops::Add for Force {
    type Output = Force;
    #[inline]
    fn add(self, o: Force) -> Force {
        Force { ang: self.ang + o.ang, lin: self.lin + o.lin }
    }
}

impl std::ops::AddAssign for Force {
    #[inline]
    fn add_assign(&mut self, o: Force) {
        self.ang += o.ang;
        self.lin += o.lin;
    }
}

impl std::ops::Sub for Force {
    type Output = Force;
    #[inline]
    fn sub(self, o: Force) -> Force {
        Force { ang: self.ang - o.ang, lin: self.lin - o.lin }
    }
}

/// A coordinate transform `^B X_A` between two frames: rotation `rot` (A coordinates to B
/// coordinates, `E`) and `trans`, the position of B's origin in A coordinates (`r`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Transform {
    /// `E`: maps A coordinates to B coordinates.
    pub rot: Matrix3<f64>,
    /// `r`: B's origin in A coordinates.
    pub trans: Vector3<f64>,
}

impl Default for Transform {
    fn default() -> Self {
        Transform::IDENTITY
    }
}

impl Transform {
    /// The identity transform.
    pub const IDENTITY: Transform = Transform {
        rot: Matrix3::new(1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0),
        trans: Vector3::new(0.0, 0.0, 0.0),
    };

    /// The transform `^B X_A` of a frame B whose pose in A is `(a_rot_b, a_pos_b)`: B's axes are the
    /// columns of `a_rot_b` in A coordinates and its origin is at `a_pos_b`.
    #[inline]
    pub fn from_pose(a_rot_b: Matrix3<f64>, a_pos_b: Vector3<f64>) -> Self {
        Transform { rot: a_rot_b.transpose(), trans: a_pos_b }
    }

    /// `X m = (E w, E (v - r x w))`.
    #[inline]
    pub fn apply_motion(&self, m: &Motion) -> Motion {
        Motion { ang: self.rot * m.ang, lin: self.rot * (m.lin - self.trans.cross(&m.ang)) }
    }

    /// `X^* f = (E (n - r x f), E f)`: a force from A coordinates to B coordinates.
    #[inline]
    pub fn apply_force(&self, f: &Force) -> Force {
        Force { ang: self.rot * (f.ang - self.trans.cross(&f.lin)), lin: self.rot * f.lin }
    }

    /// `X^{-1} m`: a motion from B coordinates back to A coordinates.
    #[inline]
    pub fn inv_apply_motion(&self, m: &Motion) -> Motion {
        let ang = self.rot.tr_mul(&m.ang);
        Motion { ang, lin: self.rot.tr_mul(&m.lin) + self.trans.cross(&ang) }
    }

    /// `X^T f`: a force from B coordinates back to A coordinates.
    #[inline]
    pub fn inv_apply_force(&self, f: &Force) -> Force {
        let lin = self.rot.tr_mul(&f.lin);
        Force { ang: self.rot.tr_mul(&f.ang) + self.trans.cross(&lin), lin }
    }

    /// Composition `self * other`: with `self = ^C X_B` and `other = ^B X_A`, gives `^C X_A`.
    #[inline]
    pub fn compose(&self, other: &Transform) -> Transform {
        Transform { rot: self.rot * other.rot, trans: other.trans + other.rot.tr_mul(&self.trans) }
    }

    /// The inverse `^A X_B`.
    #[inline]
    pub fn inverse(&self) -> Transform {
        Transform { rot: self.rot.transpose(), trans: -(self.rot * self.trans) }
    }

    /// The pose of B in A: rotation (columns are B's axes in A) and origin.
    #[inline]
    pub fn pose(&self) -> (Matrix3<f64>, Vector3<f64>) {
        (self.rot.transpose(), self.trans)
    }
}

/// The rigid-body inertia of one body about its frame's origin, in its frame's coordinates:
/// mass `m`, first moment `h = m c` and rotational inertia `I_o` about the origin.
///
/// # Math
///
/// ```text
/// I_o = I_c + m (|c|^2 1 - c c^T)          (parallel axis)
/// I m = (I_o w + h x v,  m v - h x w)
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpatialInertia {
    /// Mass `m`.
    pub mass: f64,
    /// First moment `h = m c`.
    pub h: Vector3<f64>,
    /// Rotational inertia about the frame origin (symmetric).
    pub i_o: Matrix3<f64>,
}

impl Default for SpatialInertia {
    fn default() -> Self {
        SpatialInertia::ZERO
    }
}

impl SpatialInertia {
    /// The inertia of nothing.
    pub const ZERO: SpatialInertia =
        SpatialInertia { mass: 0.0, h: Vector3::new(0.0, 0.0, 0.0), i_o: Matrix3::new(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0) };

    /// From mass, centre of mass `c` and rotational inertia `i_c` about the centre of mass, all in
    /// the frame's coordinates.
    pub fn from_com(mass: f64, c: Vector3<f64>, i_c: Matrix3<f64>) -> Self {
        let i_o = i_c + (Matrix3::identity() * c.norm_squared() - c * c.transpose()) * mass;
        SpatialInertia { mass, h: c * mass, i_o }
    }

    /// The 10 standard parameters `[m, m c_x, m c_y, m c_z, I_xx, I_xy, I_yy, I_xz, I_yz, I_zz]`
    /// (inertia about the frame origin).
    pub fn to_parameters(&self) -> [f64; 10] {
        let i = &self.i_o;
        [self.mass, self.h.x, self.h.y, self.h.z, i[(0, 0)], i[(0, 1)], i[(1, 1)], i[(0, 2)], i[(1, 2)], i[(2, 2)]]
    }

    /// The inverse of [`SpatialInertia::to_parameters`].
    pub fn from_parameters(p: &[f64]) -> Self {
        SpatialInertia {
            mass: p[0],
            h: Vector3::new(p[1], p[2], p[3]),
            i_o: Matrix3::new(p[4], p[5], p[7], p[5], p[6], p[8], p[7], p[8], p[9]),
        }
    }

    /// `I m = (I_o w + h x v, m v - h x w)`.
    #[inline]
    pub fn mul_motion(&self, m: &Motion) -> Force {
        Force { ang: self.i_o * m.ang + self.h.cross(&m.lin), lin: m.lin * self.mass - self.h.cross(&m.ang) }
    }

    /// Kinetic energy `v^T I v / 2` of the body moving with `v`.
    #[inline]
    pub fn kinetic_energy(&self, v: &Motion) -> f64 {
        0.5 * v.dot(&self.mul_motion(v))
    }

    /// `X^T I X`: this inertia (given in B coordinates) expressed in A coordinates, where `x = ^B X_A`.
    ///
    /// # Math
    ///
    /// ```text
    /// h_A = E^T h + m r
    /// I_A = E^T I_o E + 2 (r . h') 1 - h' r^T - r h'^T + m (|r|^2 1 - r r^T),   h' = E^T h
    ///     = E^T I_o E + 2 (r . g) 1 - g r^T - r g^T,                           g = h' + (m / 2) r
    /// ```
    ///
    /// (the second form, with `g r^T + r g^T = h' r^T + r h'^T + m r r^T` and
    /// `2 r . g = 2 r . h' + m |r|^2`: two multiply-adds an entry for the shift instead of five
    /// operations; it holds for any `m`, `h`, physical or not)
    #[inline(always)]
    pub fn transform_to_parent(&self, x: &Transform) -> SpatialInertia {
        let e = &x.rot;
        let r = &x.trans;
        let h_rot = e.tr_mul(&self.h);
        // E^T I_o E, symmetric: the upper triangle, then the shift, mirrored
        let ie = self.i_o * e;
        let g = h_rot + r * (0.5 * self.mass);
        let diag = 2.0 * r.dot(&g);
        let mut i_a = Matrix3::zeros();
        for a in 0..3 {
            for b in a..3 {
                let rotated = e[(0, a)] * ie[(0, b)] + e[(1, a)] * ie[(1, b)] + e[(2, a)] * ie[(2, b)];
                let shifted = rotated - g[a] * r[b] - r[a] * g[b];
                let v = if a == b { shifted + diag } else { shifted };
                i_a[(a, b)] = v;
                i_a[(b, a)] = v;
            }
        }
        SpatialInertia { mass: self.mass, h: h_rot + r * self.mass, i_o: i_a }
    }
}

impl std::ops::Add for SpatialInertia {
    type Output = SpatialInertia;
    fn add(self, o: SpatialInertia) -> SpatialInertia {
        SpatialInertia { mass: self.mass + o.mass, h: self.h + o.h, i_o: self.i_o + o.i_o }
    }
}

impl std::ops::AddAssign for SpatialInertia {
    fn add_assign(&mut self, o: SpatialInertia) {
        self.mass += o.mass;
        self.h += o.h;
        self.i_o += o.i_o;
    }
}

/// The inertia of an articulated body (Featherstone's `I^A`): a symmetric 6 x 6 matrix that,
/// unlike a rigid body's, needs all 21 numbers, stored as the blocks `[[A, B], [B^T, C]]` acting on a
/// motion `(w, v)` (frame origin, frame coordinates).
///
/// # Math
///
/// ```text
/// I m          = (A w + B v,  B^T w + C v)
/// rigid body:    A = I_o,  B = [h]x,  C = m 1
/// I - k U U^T:   A -= k U_n U_n^T,  B -= k U_n U_f^T,  C -= k U_f U_f^T     (U = (U_n, U_f), a force)
/// ```
///
/// # References
///
/// Featherstone 2008, *Rigid Body Dynamics Algorithms*, ch. 7.1-7.3.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ArticulatedInertia {
    /// `A`: moment per angular velocity (symmetric).
    pub ang: Matrix3<f64>,
    /// `B`: moment per linear velocity (its transpose is force per angular velocity).
    pub coupling: Matrix3<f64>,
    /// `C`: force per linear velocity (symmetric).
    pub lin: Matrix3<f64>,
}

impl Default for ArticulatedInertia {
    fn default() -> Self {
        ArticulatedInertia::ZERO
    }
}

impl From<SpatialInertia> for ArticulatedInertia {
    /// The rigid body as an articulated inertia: `A = I_o`, `B = [h]x`, `C = m 1`.
    #[inline]
    fn from(i: SpatialInertia) -> Self {
        ArticulatedInertia { ang: i.i_o, coupling: skew(&i.h), lin: Matrix3::from_diagonal_element(i.mass) }
    }
}

impl ArticulatedInertia {
    /// The zero inertia.
    pub const ZERO: ArticulatedInertia = ArticulatedInertia {
        ang: Matrix3::new(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
        coupling: Matrix3::new(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
        lin: Matrix3::new(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
    };

    /// `I m = (A w + B v, B^T w + C v)`.
    #[inline]
    pub fn mul_motion(&self, m: &Motion) -> Force {
        Force { ang: self.ang * m.ang + self.coupling * m.lin, lin: self.coupling.tr_mul(&m.ang) + self.lin * m.lin }
    }

    /// `I - k U U^T` for a force-like column `U` (the articulated inertia passed across a joint).
    /// `A` and `C` from their upper triangles, mirrored: exactly symmetric (each lower entry of a
    /// full `A - u (k u)^T` is its upper one but for rounding), as the lanes' ABA keeps them
    /// (spatial_real.rs's `S3`).
    #[inline]
    pub fn sub_outer(&self, u: &Force, k: f64) -> ArticulatedInertia {
        let ku = u.scale(k);
        // entry (a, b) from the upper one, (min, max)
        let upper = |m: &Matrix3<f64>, u: &Vector3<f64>, ku: &Vector3<f64>| {
            Matrix3::from_fn(|a, b| {
                let (i, j) = (a.min(b), a.max(b));
                m[(i, j)] - u[i] * ku[j]
            })
        };
        ArticulatedInertia { ang: upper(&self.ang, &u.ang, &ku.ang), coupling: self.coupling - u.ang * ku.lin.transpose(), lin: upper(&self.lin, &u.lin, &ku.lin) }
    }
}

impl std::ops::AddAssign for ArticulatedInertia {
    #[inline]
    fn add_assign(&mut self, o: ArticulatedInertia) {
        self.ang += o.ang;
        self.coupling += o.coupling;
        self.lin += o.lin;
    }
}

/// The 6 x 10 matrix `K(m)` with `I m = K(m) pi` for the standard parameters `pi` of
/// [`SpatialInertia::to_parameters`], stored as 10 force columns.
///
/// # Math
///
/// ```text
/// column m:        (0, v)
/// column h_k:      (e_k x v, -e_k x w)        (from h x v and -h x w)
/// columns of I_o:  (dI/dp w, 0)
/// ```
#[inline]
pub fn momentum_regressor(m: &Motion) -> [Force; 10] {
    let w = &m.ang;
    let v = &m.lin;
    let z = Vector3::zeros();
    let ex = Vector3::x();
    let ey = Vector3::y();
    let ez = Vector3::z();
    [
        Force::new(z, *v),
        Force::new(ex.cross(v), -ex.cross(w)),
        Force::new(ey.cross(v), -ey.cross(w)),
        Force::new(ez.cross(v), -ez.cross(w)),
        Force::new(Vector3::new(w.x, 0.0, 0.0), z),
        Force::new(Vector3::new(w.y, w.x, 0.0), z),
        Force::new(Vector3::new(0.0, w.y, 0.0), z),
        Force::new(Vector3::new(w.z, 0.0, w.x), z),
        Force::new(Vector3::new(0.0, w.z, w.y), z),
        Force::new(Vector3::new(0.0, 0.0, w.z), z),
    ]
}

/// Rotation matrix about a unit axis by angle `q` (Rodrigues): `R = 1 + sin q [a]x + (1 - cos q) [a]x^2`.
#[inline]
pub fn axis_angle(axis: &Vector3<f64>, q: f64) -> Matrix3<f64> {
    let (s, c) = q.sin_cos();
    let k = skew(axis);
    Matrix3::identity() + k * s + k * k * (1.0 - c)
}

/// The skew matrix `[a]x` with `[a]x b = a x b`.
#[inline]
pub fn skew(a: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -a.z, a.y, a.z, 0.0, -a.x, -a.y, a.x, 0.0)
}

/// Rotation from URDF roll-pitch-yaw: `R = Rz(yaw) Ry(pitch) Rx(roll)`.
pub fn rpy(roll: f64, pitch: f64, yaw: f64) -> Matrix3<f64> {
    let (sr, cr) = roll.sin_cos();
    let (sp, cp) = pitch.sin_cos();
    let (sy, cy) = yaw.sin_cos();
    Matrix3::new(
        cy * cp,
        cy * sp * sr - sy * cr,
        cy * sp * cr + sy * sr,
        sy * cp,
        sy * sp * sr + cy * cr,
        sy * sp * cr - cy * sr,
        -sp,
        cp * sr,
        cp * cr,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn m(a: [f64; 6]) -> Motion {
        Motion::new(Vector3::new(a[0], a[1], a[2]), Vector3::new(a[3], a[4], a[5]))
    }

    #[test]
    fn force_transform_is_dual_of_motion_transform() {
        let x = Transform::from_pose(rpy(0.3, -0.7, 1.1), Vector3::new(0.2, -0.5, 0.9));
        let mo = m([0.1, 0.2, -0.3, 0.4, -0.5, 0.6]);
        let f = Force::new(Vector3::new(-1.0, 0.5, 0.25), Vector3::new(2.0, -3.0, 0.5));
        // (X m) . (X^* f) = m . f  and  (X m) . f_B = m . (X^T f_B)
        let lhs = x.apply_motion(&mo).dot(&x.apply_force(&f));
        assert!((lhs - mo.dot(&f)).abs() < 1e-14);
        let lhs2 = x.apply_motion(&mo).dot(&f);
        assert!((lhs2 - mo.dot(&x.inv_apply_force(&f))).abs() < 1e-14);
        let back = x.inv_apply_motion(&x.apply_motion(&mo));
        assert!((back.ang - mo.ang).norm() < 1e-14 && (back.lin - mo.lin).norm() < 1e-14);
    }

    #[test]
    fn transformed_inertia_gives_same_energy_and_momentum() {
        let x = Transform::from_pose(rpy(0.4, 0.2, -0.9), Vector3::new(-0.3, 0.1, 0.7));
        let inertia = SpatialInertia::from_com(
            2.5,
            Vector3::new(0.1, -0.2, 0.05),
            Matrix3::new(0.3, 0.01, 0.02, 0.01, 0.2, -0.03, 0.02, -0.03, 0.25),
        );
        let parent = inertia.transform_to_parent(&x);
        let v_a = m([0.3, -0.1, 0.8, 1.0, 0.5, -0.2]);
        let v_b = x.apply_motion(&v_a);
        // momentum in A = X^T (I_B X v_A)
        let h_a = parent.mul_motion(&v_a);
        let h_a2 = x.inv_apply_force(&inertia.mul_motion(&v_b));
        assert!((h_a.ang - h_a2.ang).norm() < 1e-13 && (h_a.lin - h_a2.lin).norm() < 1e-13);
        assert!((parent.kinetic_energy(&v_a) - inertia.kinetic_energy(&v_b)).abs() < 1e-13);
    }

    #[test]
    fn momentum_regressor_reproduces_inertia_times_motion() {
        let inertia = SpatialInertia::from_com(
            1.7,
            Vector3::new(0.3, 0.1, -0.2),
            Matrix3::new(0.1, 0.02, 0.0, 0.02, 0.3, 0.01, 0.0, 0.01, 0.2),
        );
        let p = inertia.to_parameters();
        let mo = m([0.7, -0.4, 0.2, -1.0, 0.3, 0.9]);
        let k = momentum_regressor(&mo);
        let mut f = Force::ZERO;
        for (col, pj) in k.iter().zip(p.iter()) {
            f += Force::new(col.ang * *pj, col.lin * *pj);
        }
        let direct = inertia.mul_motion(&mo);
        assert!((f.ang - direct.ang).norm() < 1e-14 && (f.lin - direct.lin).norm() < 1e-14);
        assert_eq!(SpatialInertia::from_parameters(&p), inertia);
    }

    /// The 6 x 6 matrix of a motion-to-force map, column by column.
    fn matrix_of(map: impl Fn(&Motion) -> Force) -> nalgebra::Matrix6<f64> {
        let mut out = nalgebra::Matrix6::zeros();
        for j in 0..6 {
            let mut e = [0.0; 6];
            e[j] = 1.0;
            let f = map(&m(e));
            for k in 0..3 {
                out[(k, j)] = f.ang[k];
                out[(k + 3, j)] = f.lin[k];
            }
        }
        out
    }

    #[test]
    fn articulated_inertia_algebra_matches_six_by_six_matrices() {
        let rigid = SpatialInertia::from_com(
            1.9,
            Vector3::new(-0.1, 0.25, 0.15),
            Matrix3::new(0.2, 0.02, -0.01, 0.02, 0.15, 0.03, -0.01, 0.03, 0.3),
        );
        let art = ArticulatedInertia::from(rigid);
        // the rigid body's two representations agree
        assert_eq!(matrix_of(|v| art.mul_motion(v)), matrix_of(|v| rigid.mul_motion(v)));
        // I - k U U^T against the 6 x 6 product, and the sum of two
        let u = Force::new(Vector3::new(0.3, -0.2, 0.5), Vector3::new(-0.4, 0.1, 0.7));
        let k = 0.8;
        let reduced = art.sub_outer(&u, k);
        let u6 = nalgebra::Vector6::new(u.ang.x, u.ang.y, u.ang.z, u.lin.x, u.lin.y, u.lin.z);
        let expect = matrix_of(|v| art.mul_motion(v)) - u6 * u6.transpose() * k;
        let got = matrix_of(|v| reduced.mul_motion(v));
        assert!((got - expect).abs().max() < 1e-15);
        assert!((got - got.transpose()).abs().max() < 1e-15, "I - k U U^T stays symmetric");
        let mut sum = reduced;
        sum += art;
        assert!((matrix_of(|v| sum.mul_motion(v)) - expect - matrix_of(|v| art.mul_motion(v))).abs().max() < 1e-15);
    }

    #[test]
    fn compose_matches_sequential_application() {
        let a = Transform::from_pose(rpy(0.1, 0.2, 0.3), Vector3::new(1.0, 0.0, 0.5));
        let b = Transform::from_pose(rpy(-0.4, 0.6, 0.1), Vector3::new(0.0, 0.3, -0.2));
        let mo = m([0.2, 0.1, -0.5, 0.3, 0.3, 0.1]);
        let seq = b.apply_motion(&a.apply_motion(&mo));
        let comp = b.compose(&a).apply_motion(&mo);
        assert!((seq.ang - comp.ang).norm() < 1e-14 && (seq.lin - comp.lin).norm() < 1e-14);
        let id = a.compose(&a.inverse());
        assert!((id.rot - Matrix3::identity()).norm() < 1e-14 && id.trans.norm() < 1e-14);
    }
}
