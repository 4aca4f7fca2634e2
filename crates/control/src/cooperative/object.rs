//! The carried object as a rigid body: its Newton-Euler equation at the object frame's origin in
//! world axes, a factorisation `M_o(R) nu' + C_o(R, nu) nu + g_o(R) = w` with `M_o' - 2 C_o`
//! skew-symmetric, and the Slotine-Li regressor `Y_o(R, nu, nu_r, nu_r') a_o` linear in the
//! object's inertial parameters.
//!
//! # Math
//!
//! Twist `nu = [v; w]` (velocity of the object frame's origin, angular velocity; world axes),
//! wrench `[f; n]` about the origin, parameters about the origin in object axes:
//! `a_o = [m, h_x, h_y, h_z, I_xx, I_xy, I_yy, I_xz, I_yz, I_zz]` (`h = m c`, `I` about the
//! origin; Pinocchio's `toDynamicParameters` order); in the plane `a_o = [m, h_x, h_y, I_zz]`.
//! With `h = R h_b`, `I = R I_b R^T`:
//!
//! ```text
//! M_o = [[m 1, -S(h)], [S(h), I]]
//! M_o' = [[0, -S(w x h)], [S(w x h), S(w) I - I S(w)]]
//! C_o(nu) = [[0,                              -(S(w x h) + S(w) S(h)) / 2],
//!            [(S(w x h) + S(h) S(w)) / 2,     (S(w) I - I S(w) + S(h x v - I w)) / 2]]
//! g_o = [-m g; -h x g]
//! ```
//!
//! `C_o(nu) nu = [w x (w x h); w x I w]` (the Coriolis and centrifugal wrench; the `v` terms cancel
//! by the Jacobi identity), and `C_o + C_o^T = M_o'`, so `x^T (M_o' - 2 C_o) x = 0` for every `x`:
//! the property the Slotine-Li design needs. `C_o` is `M_o'/2` plus the skew-symmetric matrix
//! that makes `C_o(nu) nu` right. The regressor's columns are the wrench of one unit parameter.
//! In the plane the rows `f_x, f_y, n_z` and columns `m, h_x, h_y, I_zz` are the spatial ones
//! restricted (the other parameters drop out of these rows when `w` is along z).
//!
//! # References
//!
//! Featherstone 2008, *Rigid Body Dynamics Algorithms*, sec. 2.13-2.15 (rigid-body inertia and
//! equation of motion); Slotine & Li 1987 (the regressor); Niemeyer & Slotine 1991, "Performance
//! in adaptive manipulator control" (a skew-symmetric factorisation for a rigid body); Zribi &
//! Ahmad 1991, eq. (4) (the object by Newton-Euler).

use nalgebra::{DMatrix, Matrix3, Vector3};

use crate::cooperative::pose::TaskSpace;
use crate::error::ControlError;

/// Parameter names, spatial.
const SPATIAL_NAMES: [&str; 10] = ["m", "mc_x", "mc_y", "mc_z", "I_xx", "I_xy", "I_yy", "I_xz", "I_yz", "I_zz"];
/// Which spatial parameters the plane keeps.
const PLANAR_COLUMNS: [usize; 4] = [0, 1, 2, 9];

/// The carried object's equation of motion in a planar or spatial task (see the module
/// documentation); the parameters are passed to each call.
#[derive(Clone, Debug, PartialEq)]
pub struct RigidObject {
    space: TaskSpace,
    gravity: Vector3<f64>,
}

/// A wrench as its linear and angular parts.
type Wrench = (Vector3<f64>, Vector3<f64>);

/// The inputs of one wrench evaluation: actual twist, reference twist and its derivative, as
/// three-vectors.
#[derive(Clone, Copy)]
struct Motion3 {
    v: Vector3<f64>,
    w: Vector3<f64>,
    v_r: Vector3<f64>,
    w_r: Vector3<f64>,
    a_r: Vector3<f64>,
    al_r: Vector3<f64>,
}

impl RigidObject {
    /// An object moving in `space` under `gravity` (world coordinates, m/s^2).
    pub fn new(space: TaskSpace, gravity: Vector3<f64>) -> Self {
        RigidObject { space, gravity }
    }

    /// The task space.
    pub fn space(&self) -> TaskSpace {
        self.space
    }

    /// Gravity (world).
    pub fn gravity(&self) -> &Vector3<f64> {
        &self.gravity
    }

    /// Number of parameters: 4 (plane) or 10.
    pub fn num_parameters(&self) -> usize {
        match self.space {
            TaskSpace::Planar => 4,
            TaskSpace::Spatial => 10,
        }
    }

    /// The parameters' names (`"m"`, `"mc_x"`, ..., `"I_zz"`).
    pub fn parameter_names(&self) -> Vec<String> {
        match self.space {
            TaskSpace::Planar => PLANAR_COLUMNS.iter().map(|&j| SPATIAL_NAMES[j].to_string()).collect(),
            TaskSpace::Spatial => SPATIAL_NAMES.iter().map(|s| s.to_string()).collect(),
        }
    }

    /// The parameters of a body of mass `mass` with its centre of mass at `com` (object frame)
    /// and rotational inertia `inertia_com` about it (object axes): `h = m c`,
    /// `I = I_c + m (|c|^2 1 - c c^T)` (parallel axes).
    ///
    /// # Errors
    ///
    /// [`ControlError::BadOption`] for a mass that is not finite and `> 0`, a non-finite centre
    /// of mass, or a rotational inertia that is not symmetric positive semidefinite with the
    /// triangle inequality.
    pub fn parameters_of(&self, mass: f64, com: &Vector3<f64>, inertia_com: &Matrix3<f64>) -> Result<Vec<f64>, ControlError> {
        if !(mass.is_finite() && mass > 0.0) {
            return Err(ControlError::BadOption { name: "object.mass".into(), value: mass.to_string(), allowed: "a finite mass > 0 (kg)".into() });
        }
        if !com.iter().all(|x| x.is_finite()) {
            return Err(ControlError::BadOption { name: "object.com".into(), value: format!("{:?}", com.as_slice()), allowed: "finite numbers (m)".into() });
        }
        adaptarm_dynamics::model::validate_rigid_body("object", mass, com, inertia_com).map_err(|e| ControlError::BadOption {
            name: "object.inertia".into(),
            value: format!("{:?}", inertia_com.as_slice()),
            allowed: format!("a physical rotational inertia about the centre of mass ({e})"),
        })?;
        let io = inertia_com + (Matrix3::identity() * com.norm_squared() - com * com.transpose()) * mass;
        let full = [mass, mass * com.x, mass * com.y, mass * com.z, io[(0, 0)], io[(0, 1)], io[(1, 1)], io[(0, 2)], io[(1, 2)], io[(2, 2)]];
        Ok(match self.space {
            TaskSpace::Planar => PLANAR_COLUMNS.iter().map(|&j| full[j]).collect(),
            TaskSpace::Spatial => full.to_vec(),
        })
    }

    /// `(m, h, I)` in world axes from the parameters and the object's rotation.
    #[inline]
    fn inertia_in_world(&self, rot: &Matrix3<f64>, theta: &[f64]) -> (f64, Vector3<f64>, Matrix3<f64>) {
        let full: [f64; 10] = match self.space {
            TaskSpace::Planar => [theta[0], theta[1], theta[2], 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, theta[3]],
            TaskSpace::Spatial => [theta[0], theta[1], theta[2], theta[3], theta[4], theta[5], theta[6], theta[7], theta[8], theta[9]],
        };
        let h_b = Vector3::new(full[1], full[2], full[3]);
        let i_b = Matrix3::new(full[4], full[5], full[7], full[5], full[6], full[8], full[7], full[8], full[9]);
        (full[0], rot * h_b, rot * i_b * rot.transpose())
    }

    /// `M_o nu_r' + C_o(nu) nu_r + gravity_on g_o` for world-axes `(m, h, I)` (linear in them).
    #[inline]
    fn wrench_of(&self, m: f64, h: &Vector3<f64>, i: &Matrix3<f64>, x: &Motion3, gravity_on: f64) -> Wrench {
        let g = self.gravity * gravity_on;
        let (v, w) = (&x.v, &x.w);
        let acc = x.a_r - g;
        let wxh = w.cross(h);
        let f = acc * m - h.cross(&x.al_r) - (wxh.cross(&x.w_r) + w.cross(&h.cross(&x.w_r))) * 0.5;
        let iw_r = i * x.w_r;
        let iw = i * w;
        let n = h.cross(&acc) + i * x.al_r + (wxh.cross(&x.v_r) + h.cross(&w.cross(&x.v_r))) * 0.5 + (w.cross(&iw_r) - i * w.cross(&x.w_r) + h.cross(v).cross(&x.w_r) - iw.cross(&x.w_r)) * 0.5;
        (f, n)
    }

    fn motion(&self, nu: &[f64], nu_r: &[f64], nu_r_dot: &[f64]) -> Motion3 {
        let (v, w) = self.space.split(nu);
        let (v_r, w_r) = self.space.split(nu_r);
        let (a_r, al_r) = self.space.split(nu_r_dot);
        Motion3 { v, w, v_r, w_r, a_r, al_r }
    }

    /// `M_o(R) nu_r' + C_o(R, nu) nu_r + g_o(R)` (task coordinates, into `out`, `m` long) for the
    /// parameters `theta`.
    pub fn wrench(&self, rot: &Matrix3<f64>, theta: &[f64], nu: &[f64], nu_r: &[f64], nu_r_dot: &[f64], out: &mut [f64]) {
        let (m, h, i) = self.inertia_in_world(rot, theta);
        let (f, n) = self.wrench_of(m, &h, &i, &self.motion(nu, nu_r, nu_r_dot), 1.0);
        self.space.join(&f, &n, out);
    }

    /// The bias wrench `C_o(R, nu) nu + g_o(R)` (into `out`, `m` long).
    pub fn bias(&self, rot: &Matrix3<f64>, theta: &[f64], nu: &[f64], out: &mut [f64]) {
        let zero = [0.0; 6];
        self.wrench(rot, theta, nu, nu, &zero[..nu.len()], out);
    }

    /// `M_o(R)` (`m x m`, row-major into `out`).
    pub fn mass_matrix(&self, rot: &Matrix3<f64>, theta: &[f64], out: &mut [f64]) {
        let md = self.space.dim();
        let (m, h, i) = self.inertia_in_world(rot, theta);
        let mut unit = [0.0; 6];
        let zero = [0.0; 6];
        let mut col = [0.0; 6];
        for k in 0..md {
            unit[..md].fill(0.0);
            unit[k] = 1.0;
            let (f, n) = self.wrench_of(m, &h, &i, &self.motion(&zero[..md], &zero[..md], &unit[..md]), 0.0);
            self.space.join(&f, &n, &mut col[..md]);
            for r in 0..md {
                out[r * md + k] = col[r];
            }
        }
    }

    /// The Slotine-Li regressor: `Y_o(R, nu, nu_r, nu_r') a_o = M_o nu_r' + C_o(nu) nu_r + g_o`
    /// (`m x p` into `out`).
    ///
    /// # Errors
    ///
    /// [`ControlError::Shape`] for an `out` that is not `m x p`.
    pub fn regressor(&self, rot: &Matrix3<f64>, nu: &[f64], nu_r: &[f64], nu_r_dot: &[f64], out: &mut DMatrix<f64>) -> Result<(), ControlError> {
        let (md, p) = (self.space.dim(), self.num_parameters());
        if out.nrows() != md || out.ncols() != p {
            return Err(ControlError::Shape { argument: "object regressor".into(), expected: format!("({md}, {p})"), actual: format!("({}, {})", out.nrows(), out.ncols()) });
        }
        let x = self.motion(nu, nu_r, nu_r_dot);
        let mut col = [0.0; 6];
        for j in 0..p {
            let full = match self.space {
                TaskSpace::Planar => PLANAR_COLUMNS[j],
                TaskSpace::Spatial => j,
            };
            let (f, n) = match full {
                0 => self.wrench_of(1.0, &Vector3::zeros(), &Matrix3::zeros(), &x, 1.0),
                1..=3 => self.wrench_of(0.0, &rot.column(full - 1).into_owned(), &Matrix3::zeros(), &x, 1.0),
                _ => {
                    // the symmetric basis element of I_xx, I_xy, I_yy, I_xz, I_yz, I_zz
                    let (a, b) = [(0, 0), (0, 1), (1, 1), (0, 2), (1, 2), (2, 2)][full - 4];
                    let mut e = Matrix3::zeros();
                    e[(a, b)] = 1.0;
                    e[(b, a)] = 1.0;
                    self.wrench_of(0.0, &Vector3::zeros(), &(rot * e * rot.transpose()), &x, 1.0)
                }
            };
            self.space.join(&f, &n, &mut col[..md]);
            out.column_mut(j).copy_from_slice(&col[..md]);
        }
        Ok(())
    }

    /// Kinetic energy `nu^T M_o nu / 2`.
    pub fn kinetic_energy(&self, rot: &Matrix3<f64>, theta: &[f64], nu: &[f64]) -> f64 {
        let (m, h, i) = self.inertia_in_world(rot, theta);
        let (v, w) = self.space.split(nu);
        0.5 * (m * v.norm_squared() + 2.0 * v.dot(&(-h.cross(&w))) + w.dot(&(i * w)))
    }

    /// Potential energy `-g . (m p + h)` (zero with the centre of mass at the world origin's
    /// height).
    pub fn potential_energy(&self, rot: &Matrix3<f64>, pos: &Vector3<f64>, theta: &[f64]) -> f64 {
        let (m, h, _) = self.inertia_in_world(rot, theta);
        -self.gravity.dot(&(pos * m + h))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cooperative::pose::exp_rotation;

    fn spatial_case() -> (RigidObject, Vec<f64>, Matrix3<f64>, [f64; 6]) {
        let obj = RigidObject::new(TaskSpace::Spatial, Vector3::new(0.0, 0.0, -9.81));
        let i_c = Matrix3::new(0.02, 0.001, -0.002, 0.001, 0.03, 0.0015, -0.002, 0.0015, 0.025);
        let theta = obj.parameters_of(1.7, &Vector3::new(0.05, -0.03, 0.08), &i_c).unwrap();
        let rot = exp_rotation(&Vector3::new(0.3, -0.7, 0.4));
        (obj, theta, rot, [0.3, -0.2, 0.5, 0.9, -0.4, 1.3])
    }

    #[test]
    fn the_regressor_times_the_parameters_is_the_wrench() {
        let (obj, theta, rot, nu) = spatial_case();
        let nu_r = [0.1, 0.7, -0.3, -0.2, 0.6, 0.1];
        let acc = [1.0, -2.0, 0.5, 3.0, 0.2, -1.0];
        let mut y = DMatrix::zeros(6, 10);
        obj.regressor(&rot, &nu, &nu_r, &acc, &mut y).unwrap();
        let mut w = [0.0; 6];
        obj.wrench(&rot, &theta, &nu, &nu_r, &acc, &mut w);
        let yt = &y * nalgebra::DVector::from_column_slice(&theta);
        for i in 0..6 {
            assert!((yt[i] - w[i]).abs() < 1e-13 * (1.0 + w[i].abs()), "{i}: {} vs {}", yt[i], w[i]);
        }
        // the matrix form: M_o nu_r' + C_o nu_r + g_o, with C_o(nu) nu the Newton-Euler bias
        let mut m = [0.0; 36];
        obj.mass_matrix(&rot, &theta, &mut m);
        let mut b = [0.0; 6];
        obj.bias(&rot, &theta, &nu, &mut b);
        // Newton-Euler directly about the origin: f = m (a + al x c + w x (w x c) - g), n = I al + w x I w + h x (a - g)
        let (mass, h, i) = obj.inertia_in_world(&rot, &theta);
        let c = h / mass;
        let (w3, g) = (Vector3::new(nu[3], nu[4], nu[5]), obj.gravity);
        let f = (w3.cross(&w3.cross(&c)) - g) * mass;
        let n = w3.cross(&(i * w3)) - h.cross(&g);
        for (k, want) in [f.x, f.y, f.z, n.x, n.y, n.z].iter().enumerate() {
            assert!((b[k] - want).abs() < 1e-13, "bias {k}: {} vs {want}", b[k]);
        }
        // symmetric mass matrix
        for r in 0..6 {
            for k in 0..6 {
                assert!((m[r * 6 + k] - m[k * 6 + r]).abs() < 1e-15);
            }
        }
    }

    #[test]
    fn m_dot_minus_two_c_is_skew_symmetric() {
        let (obj, theta, rot, nu) = spatial_case();
        // C_o(nu) x by linearity in nu_r: wrench(nu, x, 0) - g_o
        let c_times = |x: &[f64]| {
            let mut w = [0.0; 6];
            let mut g = [0.0; 6];
            obj.wrench(&rot, &theta, &nu, x, &[0.0; 6], &mut w);
            obj.wrench(&rot, &theta, &nu, &[0.0; 6], &[0.0; 6], &mut g);
            let mut out = [0.0; 6];
            for i in 0..6 {
                out[i] = w[i] - g[i];
            }
            out
        };
        // M_o' by central differences of M_o(R(t)), R' = S(w) R
        let h = 1e-6;
        let w3 = Vector3::new(nu[3], nu[4], nu[5]);
        let (mut mp, mut mm) = ([0.0; 36], [0.0; 36]);
        obj.mass_matrix(&(exp_rotation(&(w3 * h)) * rot), &theta, &mut mp);
        obj.mass_matrix(&(exp_rotation(&(w3 * -h)) * rot), &theta, &mut mm);
        for x in [[1.0, 0.0, 0.0, 0.0, 0.0, 0.0], [0.3, -0.5, 0.2, 0.7, 0.1, -0.4], [0.0, 0.0, 0.0, 0.2, 0.9, 0.3]] {
            let cx = c_times(&x);
            let mut xmdx = 0.0;
            for r in 0..6 {
                for k in 0..6 {
                    xmdx += x[r] * (mp[r * 6 + k] - mm[r * 6 + k]) / (2.0 * h) * x[k];
                }
            }
            let xcx: f64 = (0..6).map(|r| x[r] * cx[r]).sum();
            assert!((xmdx - 2.0 * xcx).abs() < 1e-7, "x^T (M' - 2C) x = {}", xmdx - 2.0 * xcx);
        }
    }

    #[test]
    fn the_plane_is_the_spatial_case_restricted() {
        let g = Vector3::new(0.0, -9.81, 0.0);
        let sp = RigidObject::new(TaskSpace::Spatial, g);
        let pl = RigidObject::new(TaskSpace::Planar, g);
        let i_c = Matrix3::new(0.001, 0.0, 0.0, 0.0, 0.02, 0.0, 0.0, 0.0, 0.02);
        let com = Vector3::new(0.03, -0.01, 0.0);
        let ts = sp.parameters_of(1.5, &com, &i_c).unwrap();
        let tp = pl.parameters_of(1.5, &com, &i_c).unwrap();
        assert_eq!(tp, vec![ts[0], ts[1], ts[2], ts[9]]);
        let rot = crate::cooperative::pose::rot_z(0.4);
        let (nu, nu_r, acc) = ([0.2, -0.1, 0.7], [0.1, 0.3, -0.2], [1.0, 0.5, -2.0]);
        let (mut wp, mut ws) = ([0.0; 3], [0.0; 6]);
        pl.wrench(&rot, &tp, &nu, &nu_r, &acc, &mut wp);
        let e = |x: &[f64; 3]| [x[0], x[1], 0.0, 0.0, 0.0, x[2]];
        sp.wrench(&rot, &ts, &e(&nu), &e(&nu_r), &e(&acc), &mut ws);
        for (a, b) in wp.iter().zip([ws[0], ws[1], ws[5]]) {
            assert!((a - b).abs() < 1e-14);
        }
        let mut y = DMatrix::zeros(3, 4);
        pl.regressor(&rot, &nu, &nu_r, &acc, &mut y).unwrap();
        let yt = &y * nalgebra::DVector::from_column_slice(&tp);
        for i in 0..3 {
            assert!((yt[i] - wp[i]).abs() < 1e-14);
        }
        assert!(matches!(pl.regressor(&rot, &nu, &nu_r, &acc, &mut DMatrix::zeros(3, 10)), Err(ControlError::Shape { .. })));
        assert!(pl.parameters_of(0.0, &com, &i_c).is_err());
    }
}
