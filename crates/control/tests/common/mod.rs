//! Arms, motions and integrators shared by the control tests.
#![allow(dead_code)]

use adaptarm_dynamics::base_parameters::SplitMix64;
use adaptarm_dynamics::spatial::{rpy, SpatialInertia};
use adaptarm_dynamics::{Dynamics, JointKind, Model};
use nalgebra::{DMatrix, Matrix3, Vector3};

/// A 3-joint spatial arm with gravity (revolute, revolute, prismatic), general inertias, and
/// optionally viscous and Coulomb friction.
pub fn arm3(friction: bool) -> Model {
    let mut m = Model::new("arm3", "base");
    let body = |mass: f64, c: [f64; 3], d: [f64; 3], r: (f64, f64, f64)| {
        let rot = rpy(r.0, r.1, r.2);
        // principal moments from a box keep the triangle inequality
        let dd = Vector3::new(d[1] + d[2], d[0] + d[2], d[0] + d[1]);
        SpatialInertia::from_com(mass, Vector3::new(c[0], c[1], c[2]), rot * Matrix3::from_diagonal(&dd) * rot.transpose())
    };
    let id = Matrix3::identity();
    m.add_joint("j0", "b0", JointKind::Revolute, None, (id, Vector3::zeros()), Vector3::z(), body(2.0, [0.1, 0.05, 0.2], [0.05, 0.04, 0.03], (0.1, 0.2, 0.3)))
        .unwrap();
    m.add_joint(
        "j1",
        "b1",
        JointKind::Revolute,
        Some(0),
        (rpy(0.4, -0.3, 0.2), Vector3::new(0.0, 0.1, 0.3)),
        Vector3::new(0.2, 1.0, 0.1),
        body(1.5, [0.3, -0.02, 0.05], [0.02, 0.06, 0.05], (-0.2, 0.5, 0.1)),
    )
    .unwrap();
    m.add_joint(
        "j2",
        "b2",
        JointKind::Prismatic,
        Some(1),
        (rpy(-0.1, 0.2, 0.6), Vector3::new(0.5, 0.0, 0.05)),
        Vector3::x(),
        body(0.8, [0.05, 0.03, -0.04], [0.01, 0.02, 0.015], (0.3, -0.4, 0.2)),
    )
    .unwrap();
    m.gravity = Vector3::new(0.3, -0.2, -9.81);
    if friction {
        m.set_friction(&[0.3, 0.2, 0.4], &[0.5, 0.3, 0.2]).unwrap();
    }
    m
}

/// A random vector in `[-s, s]^n`.
pub fn random_vec(rng: &mut SplitMix64, n: usize, s: f64) -> Vec<f64> {
    (0..n).map(|_| rng.uniform(-s, s)).collect()
}

/// `H(q)`.
pub fn mass_matrix(arm: &dyn Dynamics, q: &[f64]) -> DMatrix<f64> {
    let n = arm.dof();
    let mut ws = arm.workspace();
    let mut h = DMatrix::zeros(n, n);
    arm.mass_matrix(&mut ws, q, &mut h).unwrap();
    h
}

/// `H'(q, q') = dH/dq q'` by a central difference along `q'`.
pub fn mass_matrix_rate(arm: &dyn Dynamics, q: &[f64], qd: &[f64]) -> DMatrix<f64> {
    let step = 1e-6;
    let qp: Vec<f64> = q.iter().zip(qd).map(|(a, b)| a + step * b).collect();
    let qm: Vec<f64> = q.iter().zip(qd).map(|(a, b)| a - step * b).collect();
    (mass_matrix(arm, &qp) - mass_matrix(arm, &qm)) / (2.0 * step)
}

/// `C(q, q')`.
pub fn coriolis(arm: &dyn Dynamics, q: &[f64], qd: &[f64]) -> DMatrix<f64> {
    let n = arm.dof();
    let mut ws = arm.workspace();
    let mut c = DMatrix::zeros(n, n);
    arm.coriolis_matrix(&mut ws, q, qd, &mut c).unwrap();
    c
}

/// `x^T M y`.
pub fn quad(x: &[f64], m: &DMatrix<f64>, y: &[f64]) -> f64 {
    let mut acc = 0.0;
    for i in 0..x.len() {
        for j in 0..y.len() {
            acc += x[i] * m[(i, j)] * y[j];
        }
    }
    acc
}

/// `M x`.
pub fn mat_vec(m: &DMatrix<f64>, x: &[f64]) -> Vec<f64> {
    (0..m.nrows()).map(|i| (0..m.ncols()).map(|j| m[(i, j)] * x[j]).sum()).collect()
}

/// A right-hand side `f(t, x, dx)` of `x' = f(t, x)`.
pub type Rhs<'a> = dyn FnMut(f64, &[f64], &mut [f64]) + 'a;

/// One classical RK4 step of `x' = f(t, x)`.
pub fn rk4_step(f: &mut Rhs, t: f64, x: &mut [f64], h: f64) {
    let n = x.len();
    let (mut k1, mut k2, mut k3, mut k4, mut y) = (vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    f(t, x, &mut k1);
    for i in 0..n {
        y[i] = x[i] + 0.5 * h * k1[i];
    }
    f(t + 0.5 * h, &y, &mut k2);
    for i in 0..n {
        y[i] = x[i] + 0.5 * h * k2[i];
    }
    f(t + 0.5 * h, &y, &mut k3);
    for i in 0..n {
        y[i] = x[i] + h * k3[i];
    }
    f(t + h, &y, &mut k4);
    for i in 0..n {
        x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
    }
}

/// An analytic joint motion `q_i(t) = a_i t + b_i sin(w_i t + c_i)` with its two derivatives.
#[derive(Clone, Debug)]
pub struct Motion {
    pub a: Vec<f64>,
    pub b: Vec<f64>,
    pub w: Vec<f64>,
    pub c: Vec<f64>,
}

impl Motion {
    /// `(q, q', q'')` at `t`.
    pub fn at(&self, t: f64) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
        let n = self.a.len();
        let (mut q, mut qd, mut qdd) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        for i in 0..n {
            let (s, c) = (self.w[i] * t + self.c[i]).sin_cos();
            q[i] = self.a[i] * t + self.b[i] * s;
            qd[i] = self.a[i] + self.b[i] * self.w[i] * c;
            qdd[i] = -self.b[i] * self.w[i] * self.w[i] * s;
        }
        (q, qd, qdd)
    }
}
