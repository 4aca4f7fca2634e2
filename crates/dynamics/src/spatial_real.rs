//! Spatial (6-D) algebra and joint kinematics over a [`Real`] number type, for the scalar-generic
//! tree algorithms (aba_real.rs, regressor_real.rs): the same operations as spatial.rs and the
//! `Joint` methods of model.rs, in the same order, on `f64` or on SIMD lanes of independent runs.
//!
//! A model's constants (joint placements, axes, gravity) stay `f64` and are splatted into every
//! lane where they meet a variable, so the `f64` instance of each function computes the bits of
//! its spatial.rs / model.rs counterpart, and each lane of a [`crate::Lanes`] instance the `f64`
//! instance's result to within a rounding per multiply-add: the products' sums go through
//! [`crate::Real::mul_add`], rounded twice on `f64` and fused in lanes (the rules of
//! [`crate::real`]). [`V3`] and [`M3`] (this crate's own
//! small vector and matrix, so that they inline into a `#[target_feature]` kernel) sum their
//! products in the order nalgebra's `Vector3<f64>` and `Matrix3<f64>` do.
//!
//! # Math
//!
//! As spatial.rs (Featherstone's convention, motions `(w, v)`, forces `(n, f)`):
//!
//! ```text
//! X m      = (E w,  E (v - r x w))          X^-1 m = (E^T w,  E^T v + r x E^T w)
//! m1 x m2  = (w1 x w2,  w1 x v2 + v1 x w2)  m x* f = (w x n + v x f,  w x f)
//! I m      = (I_o w + h x v,  m v - h x w)
//! ```
//!
//! # References
//!
//! Featherstone 2008, *Rigid Body Dynamics Algorithms*, ch. 2; IEEE 754-2019, section 5.4.

use std::ops::{Add, AddAssign, Index, IndexMut, Neg, Sub};

use nalgebra::{Matrix3, Vector3};

use crate::error::DynamicsError;
use crate::model::{AxisKind, Joint, JointKind, Model};
use crate::real::Real;
use crate::regressor_real::Block;
use crate::spatial;

/// A 3-vector over `R`. Its own type rather than nalgebra's `Vector3<R>`: nalgebra's generic
/// products are not inlined into a `#[target_feature]` kernel, so on lanes they would run as
/// calls compiled for the baseline CPU. Each operation sums its products in nalgebra's order for
/// `Vector3<f64>` (`(a_0 b_0 + a_1 b_1) + a_2 b_2`), so the `f64` bits are those of spatial.rs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct V3<R: Real>(pub [R; 3]);

/// A 3 x 3 matrix over `R`, by rows (`m.0[i][j]` is row `i`, column `j`); as [`V3`], nalgebra's
/// order of products and sums for `Matrix3<f64>`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct M3<R: Real>(pub [[R; 3]; 3]);

impl<R: Real> V3<R> {
    /// `(x, y, z)`.
    #[inline(always)]
    pub fn new(x: R, y: R, z: R) -> Self {
        V3([x, y, z])
    }

    /// The zero vector.
    #[inline(always)]
    pub fn zeros() -> Self {
        V3([R::zero(); 3])
    }

    /// `self . o = (a_0 b_0 + a_1 b_1) + a_2 b_2`.
    #[inline(always)]
    pub fn dot(&self, o: &V3<R>) -> R {
        // (a0 b0 + a1 b1) + a2 b2, fused in lanes (Real::mul_add)
        self.0[2].mul_add(o.0[2], self.0[1].mul_add(o.0[1], self.0[0] * o.0[0]))
    }

    /// `self x o` (nalgebra's `cross`).
    #[inline(always)]
    pub fn cross(&self, o: &V3<R>) -> V3<R> {
        let (a, b) = (&self.0, &o.0);
        V3([a[1].mul_add(b[2], -(a[2] * b[1])), a[2].mul_add(b[0], -(a[0] * b[2])), a[0].mul_add(b[1], -(a[1] * b[0]))])
    }

    /// `self * k`, entry by entry.
    #[inline(always)]
    pub fn scale(&self, k: R) -> V3<R> {
        V3([self.0[0] * k, self.0[1] * k, self.0[2] * k])
    }

    /// `self * k + acc`, entry by entry (fused in lanes, [`Real::mul_add`]).
    #[inline(always)]
    pub fn mul_add_scalar(&self, k: R, acc: &V3<R>) -> V3<R> {
        V3([self.0[0].mul_add(k, acc.0[0]), self.0[1].mul_add(k, acc.0[1]), self.0[2].mul_add(k, acc.0[2])])
    }

    /// `acc + self . o`, as `((acc + a_0 b_0) + a_1 b_1) + a_2 b_2` (fused in lanes).
    #[inline(always)]
    pub fn dot_add(&self, o: &V3<R>, acc: R) -> R {
        self.0[2].mul_add(o.0[2], self.0[1].mul_add(o.0[1], self.0[0].mul_add(o.0[0], acc)))
    }

    /// `u v^T` (`u_i v_j`).
    #[inline(always)]
    pub fn outer(&self, v: &V3<R>) -> M3<R> {
        m3(|i, j| self.0[i] * v.0[j])
    }
}

impl<R: Real> Index<usize> for V3<R> {
    type Output = R;
    #[inline(always)]
    fn index(&self, i: usize) -> &R {
        &self.0[i]
    }
}

impl<R: Real> IndexMut<usize> for V3<R> {
    #[inline(always)]
    fn index_mut(&mut self, i: usize) -> &mut R {
        &mut self.0[i]
    }
}

impl<R: Real> Add for V3<R> {
    type Output = V3<R>;
    #[inline(always)]
    fn add(self, o: V3<R>) -> V3<R> {
        V3([self.0[0] + o.0[0], self.0[1] + o.0[1], self.0[2] + o.0[2]])
    }
}

impl<R: Real> Sub for V3<R> {
    type Output = V3<R>;
    #[inline(always)]
    fn sub(self, o: V3<R>) -> V3<R> {
        V3([self.0[0] - o.0[0], self.0[1] - o.0[1], self.0[2] - o.0[2]])
    }
}

impl<R: Real> Neg for V3<R> {
    type Output = V3<R>;
    #[inline(always)]
    fn neg(self) -> V3<R> {
        V3([-self.0[0], -self.0[1], -self.0[2]])
    }
}

impl<R: Real> AddAssign for V3<R> {
    #[inline(always)]
    fn add_assign(&mut self, o: V3<R>) {
        for i in 0..3 {
            self.0[i] += o.0[i];
        }
    }
}

impl<R: Real> M3<R> {
    /// The zero matrix.
    #[inline(always)]
    pub fn zeros() -> Self {
        M3([[R::zero(); 3]; 3])
    }

    /// The identity.
    #[inline(always)]
    pub fn identity() -> Self {
        let (o, z) = (R::one(), R::zero());
        M3([[o, z, z], [z, o, z], [z, z, o]])
    }

    /// `x 1`.
    #[inline(always)]
    pub fn from_diagonal_element(x: R) -> Self {
        let z = R::zero();
        M3([[x, z, z], [z, x, z], [z, z, x]])
    }

    /// Row `i`.
    #[inline(always)]
    pub fn row(&self, i: usize) -> V3<R> {
        V3(self.0[i])
    }

    /// `M v`: `(M_i0 v_0 + M_i1 v_1) + M_i2 v_2`.
    #[inline(always)]
    pub fn mul_v(&self, v: &V3<R>) -> V3<R> {
        v3(|i| self.0[i][2].mul_add(v.0[2], self.0[i][1].mul_add(v.0[1], self.0[i][0] * v.0[0])))
    }

    /// [`M3::mul_v`] with its closure passed as `#[inline(always)]` (as [`M3::tr_mul_inlined`]):
    /// for the regressor products' motion transforms, where LLVM left the plain one's closure
    /// out of line, with software `fma` calls (thirteenth session: the products ran 1.6x slower
    /// than the regressor they replace until this).
    #[inline(always)]
    pub fn mul_v_inlined(&self, v: &V3<R>) -> V3<R> {
        v3(#[inline(always)] |i| self.0[i][2].mul_add(v.0[2], self.0[i][1].mul_add(v.0[1], self.0[i][0] * v.0[0])))
    }

    /// `M^T v`: `(M_0i v_0 + M_1i v_1) + M_2i v_2`.
    #[inline(always)]
    pub fn tr_mul(&self, v: &V3<R>) -> V3<R> {
        v3(|i| self.0[2][i].mul_add(v.0[2], self.0[1][i].mul_add(v.0[1], self.0[0][i] * v.0[0])))
    }

    /// [`M3::tr_mul`] with its closure passed as `#[inline(always)]` (see [`v3`]): for the ABA's
    /// calls (`Transform::compose`, `SpatialInertia::transform_to_parent`), where LLVM left the
    /// plain one's closure out of line, with software `fma` calls. The regressor's many calls
    /// keep [`M3::tr_mul`]: forced inline there, it ran 1.4x slower (twelfth session).
    #[inline(always)]
    pub fn tr_mul_inlined(&self, v: &V3<R>) -> V3<R> {
        v3(#[inline(always)] |i| self.0[2][i].mul_add(v.0[2], self.0[1][i].mul_add(v.0[1], self.0[0][i] * v.0[0])))
    }

    /// `A B`: `(A_i0 B_0j + A_i1 B_1j) + A_i2 B_2j`.
    #[inline(always)]
    pub fn mul_m(&self, b: &M3<R>) -> M3<R> {
        let a = &self.0;
        let b = &b.0;
        m3(#[inline(always)] |i, j| a[i][2].mul_add(b[2][j], a[i][1].mul_add(b[1][j], a[i][0] * b[0][j])))
    }

    /// `M^T`.
    #[inline(always)]
    pub fn transpose(&self) -> M3<R> {
        m3(|i, j| self.0[j][i])
    }

    /// `A - B`.
    #[inline(always)]
    pub fn sub_m(&self, b: &M3<R>) -> M3<R> {
        m3(|i, j| self.0[i][j] - b.0[i][j])
    }

    /// `A - u v^T`: `A_ij - u_i v_j`, fused in lanes (as `-u_i v_j + A_ij`: the same bits as
    /// `A.sub_m(&u.outer(v))` on `f64`).
    #[inline(always)]
    pub fn sub_outer_m(&self, u: &V3<R>, v: &V3<R>) -> M3<R> {
        m3(#[inline(always)] |i, j| (-u.0[i]).mul_add(v.0[j], self.0[i][j]))
    }

    /// `A += B`.
    #[inline(always)]
    pub fn add_assign_m(&mut self, b: &M3<R>) {
        for i in 0..3 {
            for j in 0..3 {
                self.0[i][j] += b.0[i][j];
            }
        }
    }
}

/// `V3(f(0), f(1), f(2))`, written out (the standard library's array constructor from a
/// function is not always inlined into a `#[target_feature]` kernel). A closure that holds a
/// `Real::mul_add` is passed as `#[inline(always)]`: left out of line, LLVM compiles it without
/// the kernel's `#[target_feature]`, and its fused multiply-adds became calls of the software
/// `fma`, one per lane (found in the twelfth session's review of the disassembly). (Written as
/// separate `#[inline(always)]` functions instead, the regressor in lanes ran 1.4x slower.)
#[inline(always)]
fn v3<R: Real>(f: impl Fn(usize) -> R) -> V3<R> {
    V3([f(0), f(1), f(2)])
}

/// `M3` with entries `f(i, j)`, written out as [`v3`] (a closure with a `Real::mul_add` passed as
/// `#[inline(always)]`, as there).
#[inline(always)]
fn m3<R: Real>(f: impl Fn(usize, usize) -> R) -> M3<R> {
    M3([[f(0, 0), f(0, 1), f(0, 2)], [f(1, 0), f(1, 1), f(1, 2)], [f(2, 0), f(2, 1), f(2, 2)]])
}

/// `f` itself: a `let` of a closure passed as `#[inline(always)]` (an attribute on the closure
/// itself is only allowed in argument position).
#[inline(always)]
fn inlined<F>(f: F) -> F {
    f
}

/// A constant vector in every lane.
#[inline(always)]
pub fn splat3<R: Real>(v: &Vector3<f64>) -> V3<R> {
    V3([R::splat(v.x), R::splat(v.y), R::splat(v.z)])
}

/// A constant matrix in every lane.
#[inline(always)]
pub fn splat33<R: Real>(m: &Matrix3<f64>) -> M3<R> {
    m3(|i, j| R::splat(m[(i, j)]))
}

/// A spatial motion vector `(w, v)` over `R` (spatial.rs's `Motion`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Motion<R: Real> {
    /// Angular part `w`.
    pub ang: V3<R>,
    /// Linear part `v`.
    pub lin: V3<R>,
}

/// A spatial force vector `(n, f)` over `R` (spatial.rs's `Force`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Force<R: Real> {
    /// Moment `n` about the frame origin.
    pub ang: V3<R>,
    /// Linear force `f`.
    pub lin: V3<R>,
}

impl<R: Real> Motion<R> {
    /// The zero motion.
    #[inline(always)]
    pub fn zero() -> Self {
        Motion { ang: V3::zeros(), lin: V3::zeros() }
    }

    /// `(ang, lin)`.
    #[inline(always)]
    pub fn new(ang: V3<R>, lin: V3<R>) -> Self {
        Motion { ang, lin }
    }

    /// A constant motion in every lane.
    #[inline(always)]
    pub fn splat(m: &spatial::Motion) -> Self {
        Motion { ang: splat3(&m.ang), lin: splat3(&m.lin) }
    }

    /// `self x m = (w x w2, w x v2 + v x w2)`.
    #[inline(always)]
    pub fn cross_motion(&self, m: &Motion<R>) -> Motion<R> {
        Motion { ang: self.ang.cross(&m.ang), lin: self.ang.cross(&m.lin) + self.lin.cross(&m.ang) }
    }

    /// `self x* f = (w x n + v x f, w x f)`.
    #[inline(always)]
    pub fn cross_force(&self, f: &Force<R>) -> Force<R> {
        Force { ang: self.ang.cross(&f.ang) + self.lin.cross(&f.lin), lin: self.ang.cross(&f.lin) }
    }

    /// Power `w . n + v . f`.
    #[inline(always)]
    pub fn dot(&self, f: &Force<R>) -> R {
        self.ang.dot(&f.ang) + self.lin.dot(&f.lin)
    }

    /// `self * k`.
    #[inline(always)]
    pub fn scale(&self, k: R) -> Motion<R> {
        Motion { ang: self.ang.scale(k), lin: self.lin.scale(k) }
    }
}

impl<R: Real> std::ops::Add for Motion<R> {
    type Output = Motion<R>;
    #[inline(always)]
    fn add(self, o: Motion<R>) -> Motion<R> {
        Motion { ang: self.ang + o.ang, lin: self.lin + o.lin }
    }
}

impl<R: Real> std::ops::AddAssign for Motion<R> {
    #[inline(always)]
    fn add_assign(&mut self, o: Motion<R>) {
        self.ang += o.ang;
        self.lin += o.lin;
    }
}

impl<R: Real> Force<R> {
    /// The zero force.
    #[inline(always)]
    pub fn zero() -> Self {
        Force { ang: V3::zeros(), lin: V3::zeros() }
    }

    /// `self * k`.
    #[inline(always)]
    pub fn scale(&self, k: R) -> Force<R> {
        Force { ang: self.ang.scale(k), lin: self.lin.scale(k) }
    }
}

impl<R: Real> std::ops::Add for Force<R> {
    type Output = Force<R>;
    #[inline(always)]
    fn add(self, o: Force<R>) -> Force<R> {
        Force { ang: self.ang + o.ang, lin: self.lin + o.lin }
    }
}

impl<R: Real> std::ops::AddAssign for Force<R> {
    #[inline(always)]
    fn add_assign(&mut self, o: Force<R>) {
        self.ang += o.ang;
        self.lin += o.lin;
    }
}

/// A coordinate transform `^B X_A` over `R`: rotation `rot` (`E`) and `trans` (`r`, B's origin in
/// A coordinates), as spatial.rs's `Transform`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Transform<R: Real> {
    /// `E`: maps A coordinates to B coordinates.
    pub rot: M3<R>,
    /// `r`: B's origin in A coordinates.
    pub trans: V3<R>,
}

impl<R: Real> Transform<R> {
    /// The identity transform.
    #[inline(always)]
    pub fn identity() -> Self {
        Transform { rot: M3::identity(), trans: V3::zeros() }
    }

    /// `X m = (E w, E (v - r x w))`.
    #[inline(always)]
    pub fn apply_motion(&self, m: &Motion<R>) -> Motion<R> {
        Motion { ang: self.rot.mul_v(&m.ang), lin: self.rot.mul_v(&(m.lin - self.trans.cross(&m.ang))) }
    }

    /// `X^{-1} m = (E^T w, E^T v + r x E^T w)`.
    #[inline(always)]
    pub fn inv_apply_motion(&self, m: &Motion<R>) -> Motion<R> {
        let ang = self.rot.tr_mul(&m.ang);
        Motion { ang, lin: self.rot.tr_mul(&m.lin) + self.trans.cross(&ang) }
    }

    /// [`Transform::apply_motion`] by [`M3::mul_v_inlined`] (the same operations).
    #[inline(always)]
    pub fn apply_motion_inlined(&self, m: &Motion<R>) -> Motion<R> {
        Motion { ang: self.rot.mul_v_inlined(&m.ang), lin: self.rot.mul_v_inlined(&(m.lin - self.trans.cross(&m.ang))) }
    }

    /// `X^T f = (E^T n + r x E^T f, E^T f)`: a force in B coordinates in A coordinates (by
    /// [`M3::tr_mul_inlined`]).
    #[inline(always)]
    pub fn tr_apply_force(&self, f: &Force<R>) -> Force<R> {
        let lin = self.rot.tr_mul_inlined(&f.lin);
        Force { ang: self.rot.tr_mul_inlined(&f.ang) + self.trans.cross(&lin), lin }
    }

    /// `self * other`: with `self = ^C X_B`, `other = ^B X_A`, gives `^C X_A`.
    #[inline(always)]
    pub fn compose(&self, other: &Transform<R>) -> Transform<R> {
        Transform { rot: self.rot.mul_m(&other.rot), trans: other.trans + other.rot.tr_mul_inlined(&self.trans) }
    }
}

/// A rigid-body inertia over `R`: mass, first moment `h = m c`, rotational inertia `I_o` about the
/// frame origin (spatial.rs's `SpatialInertia`; per lane, so each run can have its own body).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpatialInertia<R: Real> {
    /// Mass `m`.
    pub mass: R,
    /// First moment `h = m c`.
    pub h: V3<R>,
    /// Rotational inertia about the frame origin.
    pub i_o: M3<R>,
}

impl<R: Real> SpatialInertia<R> {
    /// The same body in every lane.
    #[inline(always)]
    pub fn splat(i: &spatial::SpatialInertia) -> Self {
        SpatialInertia { mass: R::splat(i.mass), h: splat3(&i.h), i_o: splat33(&i.i_o) }
    }

    /// Sets lane `lane` to the body `i`.
    pub fn set_lane(&mut self, lane: usize, i: &spatial::SpatialInertia) {
        self.mass.set_lane(lane, i.mass);
        for k in 0..3 {
            self.h.0[k].set_lane(lane, i.h[k]);
        }
        for a in 0..3 {
            for b in 0..3 {
                self.i_o.0[a][b].set_lane(lane, i.i_o[(a, b)]);
            }
        }
    }

    /// `I m = (I_o w + h x v, m v - h x w)`.
    #[inline(always)]
    pub fn mul_motion(&self, m: &Motion<R>) -> Force<R> {
        Force { ang: self.i_o.mul_v(&m.ang) + self.h.cross(&m.lin), lin: m.lin.scale(self.mass) - self.h.cross(&m.ang) }
    }

    /// `X^T I X` with `x = ^B X_A` (spatial.rs's `SpatialInertia::transform_to_parent`, the same
    /// operations in the same order).
    ///
    /// # Math
    ///
    /// ```text
    /// h_A = E^T h + m r
    /// I_A = E^T I_o E + 2 (r . g) 1 - g r^T - r g^T,   h' = E^T h,  g = h' + (m / 2) r
    /// ```
    #[inline(always)]
    pub fn transform_to_parent(&self, x: &Transform<R>) -> SpatialInertia<R> {
        let e = &x.rot;
        let r = &x.trans;
        let h_rot = e.tr_mul_inlined(&self.h);
        // E^T I_o E, symmetric: the upper triangle, then the shift, mirrored
        let ie = self.i_o.mul_m(e);
        // g = h' + r (m / 2);  2 r . g   (nalgebra's `h + r * k` and `dot` orders; the shift's
        // products rounded, not fused, as before: fused, the lanes' ABA was further from the
        // f64 one's than 1e-12 on the Baxter)
        let g = h_rot + r.scale(R::splat(0.5) * self.mass);
        let diag = R::splat(2.0) * r.dot(&g);
        let mut i_a = M3::<R>::zeros();
        for a in 0..3 {
            for b in a..3 {
                let rotated = e.0[2][a].mul_add(ie.0[2][b], e.0[1][a].mul_add(ie.0[1][b], e.0[0][a] * ie.0[0][b]));
                let shifted = rotated - g[a] * r[b] - r[a] * g[b];
                let v = if a == b { shifted + diag } else { shifted };
                i_a.0[a][b] = v;
                i_a.0[b][a] = v;
            }
        }
        SpatialInertia { mass: self.mass, h: h_rot + r.scale(self.mass), i_o: i_a }
    }
}

/// A symmetric 3 x 3 matrix over `R` by its upper triangle, `[xx, xy, xz, yy, yz, zz]`: an
/// articulated inertia's `A` and `C`, 6 numbers each to load, reduce and add per body instead of
/// 9 (spatial.rs's `ArticulatedInertia` computes the same upper triangle and mirrors it).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct S3<R: Real>(pub [R; 6]);

impl<R: Real> S3<R> {
    /// The upper triangle of `m` (symmetric).
    #[inline(always)]
    pub fn from_upper(m: &M3<R>) -> Self {
        let m = &m.0;
        S3([m[0][0], m[0][1], m[0][2], m[1][1], m[1][2], m[2][2]])
    }

    /// `x 1`.
    #[inline(always)]
    pub fn from_diagonal_element(x: R) -> Self {
        let z = R::zero();
        S3([x, z, z, x, z, x])
    }

    /// `S v` in [`M3::mul_v`]'s order: `(S_i0 v_0 + S_i1 v_1) + S_i2 v_2`.
    #[inline(always)]
    pub fn mul_v(&self, v: &V3<R>) -> V3<R> {
        let [xx, xy, xz, yy, yz, zz] = self.0;
        let v = &v.0;
        V3([
            xz.mul_add(v[2], xy.mul_add(v[1], xx * v[0])),
            yz.mul_add(v[2], yy.mul_add(v[1], xy * v[0])),
            zz.mul_add(v[2], yz.mul_add(v[1], xz * v[0])),
        ])
    }

    /// `S - u v^T` on the upper triangle (`-u_i v_j + S_ij` for `i <= j`, fused in lanes; the
    /// lower triangle of a full `S - u v^T` is not kept: for an articulated inertia's
    /// `A - k u u^T` it is the upper one but for rounding).
    #[inline(always)]
    pub fn sub_outer_upper(&self, u: &V3<R>, v: &V3<R>) -> S3<R> {
        let (s, u, v) = (&self.0, &u.0, &v.0);
        S3([
            (-u[0]).mul_add(v[0], s[0]),
            (-u[0]).mul_add(v[1], s[1]),
            (-u[0]).mul_add(v[2], s[2]),
            (-u[1]).mul_add(v[1], s[3]),
            (-u[1]).mul_add(v[2], s[4]),
            (-u[2]).mul_add(v[2], s[5]),
        ])
    }

    /// `S += T`.
    #[inline(always)]
    pub fn add_assign_s(&mut self, t: &S3<R>) {
        for k in 0..6 {
            self.0[k] += t.0[k];
        }
    }
}

/// An articulated-body inertia `[[A, B], [B^T, C]]` over `R` (spatial.rs's `ArticulatedInertia`),
/// `A` and `C` by their upper triangles.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ArticulatedInertia<R: Real> {
    /// `A` (symmetric).
    pub ang: S3<R>,
    /// `B`.
    pub coupling: M3<R>,
    /// `C` (symmetric).
    pub lin: S3<R>,
}

impl<R: Real> ArticulatedInertia<R> {
    /// The zero inertia.
    #[inline(always)]
    pub fn zero() -> Self {
        let z = R::zero();
        ArticulatedInertia { ang: S3([z; 6]), coupling: M3::zeros(), lin: S3([z; 6]) }
    }

    /// The rigid body as an articulated inertia: `A = I_o`, `B = [h]x`, `C = m 1`.
    #[inline(always)]
    pub fn from_rigid(i: &SpatialInertia<R>) -> Self {
        let z = R::zero();
        let h = &i.h;
        let coupling = M3([[z, -h[2], h[1]], [h[2], z, -h[0]], [-h[1], h[0], z]]);
        ArticulatedInertia { ang: S3::from_upper(&i.i_o), coupling, lin: S3::from_diagonal_element(i.mass) }
    }

    /// `I m = (A w + B v, B^T w + C v)`.
    #[inline(always)]
    pub fn mul_motion(&self, m: &Motion<R>) -> Force<R> {
        Force { ang: self.ang.mul_v(&m.ang) + self.coupling.mul_v(&m.lin), lin: self.coupling.tr_mul(&m.ang) + self.lin.mul_v(&m.lin) }
    }

    /// `I - k U U^T` for a force-like column `U` (`A` and `C` on their upper triangles).
    #[inline(always)]
    pub fn sub_outer(&self, u: &Force<R>, k: R) -> ArticulatedInertia<R> {
        let ku = u.scale(k);
        ArticulatedInertia {
            ang: self.ang.sub_outer_upper(&u.ang, &ku.ang),
            coupling: self.coupling.sub_outer_m(&u.ang, &ku.lin),
            lin: self.lin.sub_outer_upper(&u.lin, &ku.lin),
        }
    }
}

impl<R: Real> std::ops::AddAssign for ArticulatedInertia<R> {
    #[inline(always)]
    fn add_assign(&mut self, o: ArticulatedInertia<R>) {
        self.ang.add_assign_s(&o.ang);
        self.coupling.add_assign_m(&o.coupling);
        self.lin.add_assign_s(&o.lin);
    }
}

/// `X_J(q) X_T`: joint `joint`'s transform from its parent at `q` (model.rs's `Joint::transform`,
/// the same operations in the same order; `X_T` and the axis are the model's `f64` constants).
#[inline(always)]
pub fn joint_transform<R: Real>(joint: &Joint, q: R) -> Transform<R> {
    let t = &joint.x_tree;
    match joint.kind {
        JointKind::Revolute => {
            let (s, c) = q.sin_cos();
            let e = &t.rot;
            // (the closures passed as `#[inline(always)]`: left out of line, LLVM compiled them
            // without the lane kernels' `#[target_feature]`, as SSE2 code called from the AVX2
            // ABA, about 3 % of a batch of short Panda runs; see `v3`)
            let el = inlined(#[inline(always)] |i: usize, j: usize| R::splat(e[(i, j)]));
            // row i of E times a, plus row k of E times b
            let comb = inlined(#[inline(always)] |i: usize, a: R, k: usize, b: R| [el(i, 0) * a + el(k, 0) * b, el(i, 1) * a + el(k, 1) * b, el(i, 2) * a + el(k, 2) * b]);
            let diff = inlined(#[inline(always)] |i: usize, a: R, k: usize, b: R| [el(i, 0) * a - el(k, 0) * b, el(i, 1) * a - el(k, 1) * b, el(i, 2) * a - el(k, 2) * b]);
            let plain = inlined(#[inline(always)] |i: usize| [el(i, 0), el(i, 1), el(i, 2)]);
            let rows = match joint.axis_kind {
                // Rot(x, q)^T = [[1, 0, 0], [0, c, s], [0, -s, c]]
                AxisKind::X => [plain(0), comb(1, c, 2, s), diff(2, c, 1, s)],
                // Rot(y, q)^T = [[c, 0, -s], [0, 1, 0], [s, 0, c]]
                AxisKind::Y => [diff(0, c, 2, s), plain(1), comb(0, s, 2, c)],
                // Rot(z, q)^T = [[c, s, 0], [-s, c, 0], [0, 0, 1]]
                AxisKind::Z => [comb(0, c, 1, s), diff(1, c, 0, s), plain(2)],
                AxisKind::General => {
                    // (1 + sin q [a]x + (1 - cos q) [a]x^2)^T E  (spatial::axis_angle)
                    let k = spatial::skew(&joint.axis);
                    let kk = k * k;
                    let one_c = R::one() - c;
                    let id = Matrix3::<f64>::identity();
                    let rod = m3::<R>(|i, j| R::splat(id[(i, j)]) + R::splat(k[(i, j)]) * s + R::splat(kk[(i, j)]) * one_c);
                    let rot = rod.transpose().mul_m(&splat33::<R>(e));
                    return Transform { rot, trans: splat3(&t.trans) };
                }
            };
            let rot = M3(rows);
            Transform { rot, trans: splat3(&t.trans) }
        }
        JointKind::Prismatic => {
            let rot = splat33::<R>(&t.rot);
            let trans = splat3::<R>(&t.trans) + rot.tr_mul(&splat3::<R>(&joint.axis).scale(q));
            Transform { rot, trans }
        }
    }
}

/// The joint's motion subspace `S` in body coordinates: `(a, 0)` revolute, `(0, a)` prismatic.
#[inline(always)]
pub fn motion_subspace<R: Real>(joint: &Joint) -> Motion<R> {
    Motion::splat(&joint.motion_subspace())
}

/// `m += S x`, touching only the entry a coordinate axis has (model.rs's `Joint::add_subspace`).
#[inline(always)]
pub fn add_subspace<R: Real>(joint: &Joint, m: &mut Motion<R>, x: R) {
    let part = match joint.kind {
        JointKind::Revolute => &mut m.ang,
        JointKind::Prismatic => &mut m.lin,
    };
    match joint.axis_kind {
        AxisKind::X => part[0] += x,
        AxisKind::Y => part[1] += x,
        AxisKind::Z => part[2] += x,
        AxisKind::General => *part += splat3::<R>(&joint.axis).scale(x),
    }
}

/// `S . f` for the joint's motion subspace `S` (body coordinates), written out for coordinate
/// axes as [`add_subspace`].
#[inline(always)]
pub fn subspace_dot<R: Real>(joint: &Joint, f: &Force<R>) -> R {
    let part = match joint.kind {
        JointKind::Revolute => &f.ang,
        JointKind::Prismatic => &f.lin,
    };
    match joint.axis_kind {
        AxisKind::X => part[0],
        AxisKind::Y => part[1],
        AxisKind::Z => part[2],
        AxisKind::General => splat3::<R>(&joint.axis).dot(part),
    }
}

/// `v x (S x)` written out for coordinate axes (model.rs's `Joint::cross_subspace`).
#[inline(always)]
pub fn cross_subspace<R: Real>(joint: &Joint, v: &Motion<R>, x: R) -> Motion<R> {
    match joint.kind {
        JointKind::Revolute => Motion::new(cross_axis(joint, &v.ang, x), cross_axis(joint, &v.lin, x)),
        JointKind::Prismatic => Motion::new(V3::zeros(), cross_axis(joint, &v.ang, x)),
    }
}

/// `w x (a x)` for the joint's axis `a`, written out for coordinate axes.
#[inline(always)]
fn cross_axis<R: Real>(joint: &Joint, w: &V3<R>, x: R) -> V3<R> {
    let z = R::zero();
    match joint.axis_kind {
        AxisKind::X => V3::new(z, w[2] * x, (-w[1]) * x),
        AxisKind::Y => V3::new((-w[2]) * x, z, w[0] * x),
        AxisKind::Z => V3::new(w[1] * x, (-w[0]) * x, z),
        AxisKind::General => w.cross(&splat3::<R>(&joint.axis).scale(x)),
    }
}

/// `a_root = (0, -g)`: gravity as a base acceleration.
#[inline(always)]
pub fn gravity_motion<R: Real>(model: &Model) -> Motion<R> {
    Motion::new(V3::zeros(), splat3(&-model.gravity))
}

/// The numbers of a tree's bodies and joints that a run may change, one set per lane: each body's
/// inertia and each joint's rotor inertia and friction. The kinematics (placements, axes, gravity)
/// are the [`Model`]'s and shared by all lanes.
#[derive(Clone, Debug)]
pub struct BodyParameters<R: Real> {
    /// Body inertias about the joint frame origins (the model's `Joint::inertia`).
    pub inertia: Vec<SpatialInertia<R>>,
    /// Rotor inertias `I_a`.
    pub rotor_inertia: Vec<R>,
    /// Viscous friction coefficients `F_v`.
    pub viscous: Vec<R>,
    /// Coulomb friction levels `F_c`.
    pub coulomb: Vec<R>,
}

impl<R: Real> BodyParameters<R> {
    /// The model's numbers in every lane.
    pub fn splat(model: &Model) -> Self {
        BodyParameters {
            inertia: model.joints.iter().map(|j| SpatialInertia::splat(&j.inertia)).collect(),
            rotor_inertia: model.rotor_inertia.iter().map(|&x| R::splat(x)).collect(),
            viscous: model.viscous.iter().map(|&x| R::splat(x)).collect(),
            coulomb: model.coulomb.iter().map(|&x| R::splat(x)).collect(),
        }
    }

    /// Sets lane `lane` to the numbers of `model`, an arm with the same joints (the same
    /// kinematics with other inertias or friction, e.g. from `Model::with_parameters`).
    ///
    /// # Errors
    ///
    /// [`DynamicsError::Shape`] if `model` has another number of joints.
    pub fn set_lane(&mut self, lane: usize, model: &Model) -> Result<(), DynamicsError> {
        if model.dof() != self.inertia.len() {
            return Err(DynamicsError::Shape {
                argument: "model".into(),
                expected: format!("an arm of {} joints", self.inertia.len()),
                actual: format!("{} joints", model.dof()),
            });
        }
        for (i, joint) in model.joints.iter().enumerate() {
            self.inertia[i].set_lane(lane, &joint.inertia);
            self.rotor_inertia[i].set_lane(lane, model.rotor_inertia[i]);
            self.viscous[i].set_lane(lane, model.viscous[i]);
            self.coulomb[i].set_lane(lane, model.coulomb[i]);
        }
        Ok(())
    }
}

/// Caller-owned scratch space of the scalar-generic algorithms for one tree (the `R` counterpart
/// of [`crate::Workspace`]); sized once, then reused: no algorithm allocates.
#[derive(Clone, Debug)]
pub struct RealWorkspace<R: Real> {
    pub(crate) x_up: Vec<Transform<R>>,
    pub(crate) x_world: Vec<Transform<R>>,
    pub(crate) v: Vec<Motion<R>>,
    pub(crate) w: Vec<Motion<R>>,
    pub(crate) a: Vec<Motion<R>>,
    pub(crate) f: Vec<Force<R>>,
    pub(crate) ia: Vec<ArticulatedInertia<R>>,
    pub(crate) u_aba: Vec<Force<R>>,
    pub(crate) d_inv: Vec<R>,
    pub(crate) proj: Vec<Motion<R>>,
    pub(crate) blocks: Vec<Block<R>>,
    /// The standard parameters and the regressor's `Y^T s` per standard column
    /// (regressor_products_real.rs).
    pub(crate) pi: Vec<R>,
    pub(crate) grad: Vec<R>,
}

impl<R: Real> RealWorkspace<R> {
    /// Buffers for `model`.
    pub fn new(model: &Model) -> Self {
        let n = model.dof();
        RealWorkspace {
            x_up: vec![Transform::identity(); n],
            x_world: vec![Transform::identity(); n],
            v: vec![Motion::zero(); n],
            w: vec![Motion::zero(); n],
            a: vec![Motion::zero(); n],
            f: vec![Force::zero(); n],
            ia: vec![ArticulatedInertia::zero(); n],
            u_aba: vec![Force::zero(); n],
            d_inv: vec![R::zero(); n],
            proj: vec![Motion::zero(); n],
            blocks: vec![Block::zero(); n],
            pi: vec![R::zero(); model.num_parameters()],
            grad: vec![R::zero(); model.num_parameters()],
        }
    }

    /// The number of bodies it is sized for.
    pub fn len(&self) -> usize {
        self.x_up.len()
    }

    /// Whether it is sized for no body.
    pub fn is_empty(&self) -> bool {
        self.x_up.is_empty()
    }
}

/// Checks that `x` has `n` entries.
#[inline(always)]
pub(crate) fn check_len<T>(argument: &str, x: &[T], n: usize) -> Result<(), DynamicsError> {
    if x.len() != n {
        return Err(DynamicsError::Shape { argument: argument.to_string(), expected: format!("({n},)"), actual: format!("({},)", x.len()) });
    }
    Ok(())
}
