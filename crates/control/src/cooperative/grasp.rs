//! Grasp maps and the distribution of the object's wrench over the arms: `G_i`, the weighted
//! pseudo-inverse `G^+_W` of `G = [G_1 ... G_N]`, the projection onto its null space (internal
//! wrenches), and the squeeze.
//!
//! # Math
//!
//! `r_i = R_o p_i` (world) from the object frame's origin to grasp point `i`; `F_i = [f_i; n_i]`
//! the wrench arm `i` applies at its grasp point:
//!
//! ```text
//! G_i = [[1, 0], [S(r_i), 1]]          G_i F_i = [f_i; n_i + r_i x f_i]      (about the origin)
//! G_i^T nu = [v + w x r_i; w]          the grasp point's twist on the object
//! (G_i^T)' x = [x_w x (w x r_i); 0]    (r_i' = w x r_i)
//! W = blockdiag(W_i),  W_i^-1 = s_i diag(1, 1, 1, l^2, l^2, l^2)     (shares s_i > 0, moment scale l)
//! G^+_W = W^-1 G^T (G W^-1 G^T)^-1     minimises sum_i F_i^T W_i F_i subject to G F = w_d
//! P = 1 - G^+_W G                       G P = 0: P F is the internal part of F
//! squeeze:  f_sq,i = sigma u_i,  u_i = -r_i / |r_i|,   F_int^d = P [f_sq,i; 0]
//! ```
//!
//! A larger share `s_i` gives arm `i` more of the load; the moment scale `l` (m) weighs moments
//! against forces. For two arms holding a bar at its ends the squeeze `sigma > 0` pushes both
//! ends towards the middle (compression) and is already internal (`P f_sq = f_sq`).
//!
//! # References
//!
//! Murray, Li & Sastry 1994, ch. 5 (grasp maps, internal forces); Walker, Freeman & Marcus 1991,
//! "Analysis of motion and internal loading of objects grasped by multiple cooperating
//! manipulators" (the weighted pseudo-inverse and internal forces); Zribi & Ahmad 1991, eq. (4)
//! (`B_i`, here `G_i`).

use nalgebra::Vector3;

use crate::cooperative::linalg::{cholesky_in_place, cholesky_solve};
use crate::cooperative::pose::TaskSpace;
use crate::error::ControlError;

/// The grasp map's action for grasp vector `r` (world) in `space`: `G_i F` into `out`.
#[inline]
pub fn grasp_apply(space: TaskSpace, r: &Vector3<f64>, f: &[f64], out: &mut [f64]) {
    let (lin, ang) = space.split(f);
    space.join(&lin, &(ang + r.cross(&lin)), out);
}

/// `G_i^T x` into `out`: for a twist `x = nu`, the twist of the grasp point moving with the
/// object, `[v + w x r; w]` (the same formula transposes `G_i` on any task vector).
#[inline]
pub fn grasp_transpose_apply(space: TaskSpace, r: &Vector3<f64>, nu: &[f64], out: &mut [f64]) {
    let (v, w) = space.split(nu);
    space.join(&(v + w.cross(r)), &w, out);
}

/// `(G_i^T)' x` into `out` for the object's angular velocity `w`.
#[inline]
pub fn grasp_transpose_dot_apply(space: TaskSpace, r: &Vector3<f64>, w: &Vector3<f64>, x: &[f64], out: &mut [f64]) {
    let (_, xw) = space.split(x);
    space.join(&xw.cross(&w.cross(r)), &Vector3::zeros(), out);
}

/// The load distribution `G^+_W`, the projection onto internal wrenches `P` and the squeeze, for
/// `N` grasps (see the module documentation). Scratch is allocated at construction.
#[derive(Clone, Debug, PartialEq)]
pub struct LoadDistribution {
    space: TaskSpace,
    shares: Vec<f64>,
    moment_scale: f64,
    /// `G W^-1 G^T` and then its Cholesky factor (`m x m`).
    a: Vec<f64>,
    y: Vec<f64>,
    tmp: Vec<f64>,
    r: Vec<Vector3<f64>>,
}

impl LoadDistribution {
    /// The distribution for grasps with the load shares `shares` (one per arm, `> 0`) and the
    /// moment scale `moment_scale` (m, `> 0`).
    ///
    /// # Errors
    ///
    /// [`ControlError::BadOption`] for a share or scale that is not finite and `> 0`, or no arm.
    pub fn new(space: TaskSpace, shares: &[f64], moment_scale: f64) -> Result<Self, ControlError> {
        if shares.is_empty() {
            return Err(ControlError::Shape { argument: "load shares".into(), expected: "(N,) with N >= 1 arms".into(), actual: "(0,)".into() });
        }
        for (i, s) in shares.iter().enumerate() {
            if !(s.is_finite() && *s > 0.0) {
                return Err(ControlError::BadOption { name: format!("load_share[{i}]"), value: s.to_string(), allowed: "a finite number > 0".into() });
            }
        }
        if !(moment_scale.is_finite() && moment_scale > 0.0) {
            return Err(ControlError::BadOption { name: "moment_scale".into(), value: moment_scale.to_string(), allowed: "a finite length > 0 (m)".into() });
        }
        let m = space.dim();
        Ok(LoadDistribution { space, shares: shares.to_vec(), moment_scale, a: vec![0.0; m * m], y: vec![0.0; m], tmp: vec![0.0; m], r: vec![Vector3::zeros(); shares.len()] })
    }

    /// Number of grasps `N`.
    pub fn arms(&self) -> usize {
        self.shares.len()
    }

    /// The load shares.
    pub fn shares(&self) -> &[f64] {
        &self.shares
    }

    /// `W_i^-1 x` in place for grasp `i` (`x` one wrench, `m` long).
    #[inline]
    fn weigh(&self, i: usize, x: &mut [f64]) {
        let s = self.shares[i];
        let l2 = self.moment_scale * self.moment_scale;
        let m = self.space.dim();
        let lin = if m == 3 { 2 } else { 3 };
        for (k, xk) in x.iter_mut().enumerate() {
            *xk *= if k < lin { s } else { s * l2 };
        }
    }

    /// Sets the grasp vectors `r_i` (world, from the object frame's origin) and factorises
    /// `G W^-1 G^T`.
    ///
    /// # Errors
    ///
    /// [`ControlError::BadOption`] when `G W^-1 G^T` is singular (it is not for any grasp that
    /// holds moments).
    pub fn set_grasps(&mut self, r: &[Vector3<f64>]) -> Result<(), ControlError> {
        let m = self.space.dim();
        self.r.copy_from_slice(r);
        self.a.fill(0.0);
        let mut e = [0.0; 6];
        let mut col = [0.0; 6];
        let mut gcol = [0.0; 6];
        for i in 0..self.r.len() {
            // column k of G_i W_i^-1 G_i^T = G_i W_i^-1 (G_i^T e_k)
            for k in 0..m {
                e[..m].fill(0.0);
                e[k] = 1.0;
                grasp_transpose_apply(self.space, &self.r[i], &e[..m], &mut col[..m]);
                self.weigh(i, &mut col[..m]);
                grasp_apply(self.space, &self.r[i], &col[..m], &mut gcol[..m]);
                for row in 0..m {
                    self.a[row * m + k] += gcol[row];
                }
            }
        }
        if let Some(row) = cholesky_in_place(&mut self.a, m) {
            return Err(ControlError::BadOption { name: "grasps".into(), value: format!("G W^-1 G^T singular at row {row}"), allowed: "grasps that hold the object (G of full row rank)".into() });
        }
        Ok(())
    }

    /// `F = G^+_W w` (into `f`, `N m` long) for the object wrench `w` (`m`), at the grasps of the
    /// last [`LoadDistribution::set_grasps`].
    pub fn distribute(&mut self, w: &[f64], f: &mut [f64]) {
        let m = self.space.dim();
        self.y.copy_from_slice(&w[..m]);
        cholesky_solve(&self.a, m, &mut self.y);
        for i in 0..self.r.len() {
            let fi = &mut f[i * m..(i + 1) * m];
            grasp_transpose_apply(self.space, &self.r[i], &self.y, fi);
            self.weigh(i, fi);
        }
    }

    /// `G F` (into `out`, `m`): the wrench the grasps' wrenches `f` exert about the origin.
    pub fn resultant(&self, f: &[f64], out: &mut [f64]) {
        let m = self.space.dim();
        out[..m].fill(0.0);
        let mut g = [0.0; 6];
        for i in 0..self.r.len() {
            grasp_apply(self.space, &self.r[i], &f[i * m..(i + 1) * m], &mut g[..m]);
            for k in 0..m {
                out[k] += g[k];
            }
        }
    }

    /// `P f = f - G^+_W G f` in place: the internal part of the grasp wrenches `f`.
    pub fn project_internal(&mut self, f: &mut [f64]) {
        let m = self.space.dim();
        let mut w = [0.0; 6];
        self.resultant(f, &mut w[..m]);
        self.tmp.copy_from_slice(&w[..m]);
        cholesky_solve(&self.a, m, &mut self.tmp);
        let mut fi = [0.0; 6];
        for i in 0..self.r.len() {
            grasp_transpose_apply(self.space, &self.r[i], &self.tmp, &mut fi[..m]);
            self.weigh(i, &mut fi[..m]);
            for k in 0..m {
                f[i * m + k] -= fi[k];
            }
        }
    }

    /// The squeeze wrenches `P [sigma u_i; 0]` (into `f`, `N m`), `u_i` pointing from grasp `i`
    /// to the object frame's origin.
    pub fn squeeze(&mut self, sigma: f64, f: &mut [f64]) {
        let m = self.space.dim();
        f.fill(0.0);
        for i in 0..self.r.len() {
            let r = self.r[i];
            let norm = r.norm();
            if norm > 0.0 {
                let u = -r / norm * sigma;
                self.space.join(&u, &Vector3::zeros(), &mut f[i * m..(i + 1) * m]);
            }
        }
        self.project_internal(f);
    }

    /// The mean squeeze of grasp wrenches `f`: `sum_i u_i . f_i / N`.
    pub fn squeeze_of(&self, f: &[f64]) -> f64 {
        let m = self.space.dim();
        let mut s = 0.0;
        for i in 0..self.r.len() {
            let r = self.r[i];
            let norm = r.norm();
            if norm > 0.0 {
                let (lin, _) = self.space.split(&f[i * m..(i + 1) * m]);
                s += (-r / norm).dot(&lin);
            }
        }
        s / self.r.len() as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn distribution_reproduces_the_wrench_and_internal_wrenches_do_nothing() {
        for space in [TaskSpace::Planar, TaskSpace::Spatial] {
            let m = space.dim();
            let r = match space {
                TaskSpace::Planar => vec![Vector3::new(-0.2, 0.01, 0.0), Vector3::new(0.2, -0.02, 0.0)],
                TaskSpace::Spatial => vec![Vector3::new(-0.15, 0.02, 0.01), Vector3::new(0.15, -0.01, 0.03), Vector3::new(0.0, 0.1, -0.05)],
            };
            let n = r.len();
            let mut d = LoadDistribution::new(space, &vec![1.0; n].iter().enumerate().map(|(i, _)| 0.5 + i as f64).collect::<Vec<_>>(), 0.3).unwrap();
            d.set_grasps(&r).unwrap();
            let w: Vec<f64> = (0..m).map(|k| 1.0 + k as f64 * 0.7).collect();
            let mut f = vec![0.0; n * m];
            d.distribute(&w, &mut f);
            let mut back = vec![0.0; m];
            d.resultant(&f, &mut back);
            for k in 0..m {
                assert!((back[k] - w[k]).abs() < 1e-12, "{space:?} {k}: {} vs {}", back[k], w[k]);
            }
            // a distributed wrench has no internal part; a squeeze is internal
            let mut g = f.clone();
            d.project_internal(&mut g);
            assert!(g.iter().all(|x| x.abs() < 1e-12), "{g:?}");
            let mut sq = vec![0.0; n * m];
            d.squeeze(5.0, &mut sq);
            d.resultant(&sq, &mut back);
            assert!(back.iter().all(|x| x.abs() < 1e-12));
            // G^T maps a twist to grasp-point twists consistent with G: (G^T nu) . F = nu . (G F)
            let nu: Vec<f64> = (0..m).map(|k| 0.3 - 0.1 * k as f64).collect();
            let mut lhs = 0.0;
            let mut t = vec![0.0; m];
            for i in 0..n {
                grasp_transpose_apply(space, &r[i], &nu, &mut t);
                lhs += (0..m).map(|k| t[k] * f[i * m + k]).sum::<f64>();
            }
            d.resultant(&f, &mut back);
            let rhs: f64 = (0..m).map(|k| nu[k] * back[k]).sum();
            assert!((lhs - rhs).abs() < 1e-12);
        }
    }

    #[test]
    fn two_arms_at_the_ends_of_a_bar_share_the_weight_by_their_shares() {
        let r = [Vector3::new(-0.2, 0.0, 0.0), Vector3::new(0.2, 0.0, 0.0)];
        let w = [0.0, 10.0, 0.0];
        let mut f = [0.0; 6];
        let mut equal = LoadDistribution::new(TaskSpace::Planar, &[1.0, 1.0], 1.0).unwrap();
        equal.set_grasps(&r).unwrap();
        equal.distribute(&w, &mut f);
        assert!((f[1] - 5.0).abs() < 1e-12 && (f[4] - 5.0).abs() < 1e-12 && f[2].abs() < 1e-12);
        let mut tilted = LoadDistribution::new(TaskSpace::Planar, &[3.0, 1.0], 1.0).unwrap();
        tilted.set_grasps(&r).unwrap();
        tilted.distribute(&w, &mut f);
        assert!(f[1] > f[4], "{f:?}");
        let mut sq = [0.0; 6];
        equal.squeeze(4.0, &mut sq);
        // arm 0 at the left end pushes right (+x), arm 1 pushes left
        assert!((sq[0] - 4.0).abs() < 1e-12 && (sq[3] + 4.0).abs() < 1e-12);
        assert!((equal.squeeze_of(&sq) - 4.0).abs() < 1e-12);
        assert!(LoadDistribution::new(TaskSpace::Planar, &[1.0, 0.0], 1.0).is_err());
    }
}
