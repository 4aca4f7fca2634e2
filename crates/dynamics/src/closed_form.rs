//! The papers' two-link arms in closed form, behind the same [`Dynamics`] interface as a URDF tree:
//! the KCO89 arm in absolute angles with 4 parameters and the PT01 direct-drive arm with 3.
//!
//! Both move in a horizontal plane (`G = 0`); their parameter vectors are already minimal (base)
//! sets, so a controller adapts all of them.
//!
//! # References
//!
//! Kelly, Carelli & Ortega 1989, section 4.4 and eq. 4.17 (after Slotine & Li 1987);
//! Pagilla & Tomizuka 2001, section 5 (after Kao 1990); SPEC.md sections 2 and 4.

use std::cell::Cell;

use nalgebra::{DMatrix, Matrix2, Vector2};

use crate::dynamics::Dynamics;
use crate::error::{check_matrix, check_vector, DynamicsError};
use crate::workspace::Workspace;

/// A planar two-link arm given by closed-form `H`, `C` and regressor rows.
trait TwoLinkClosedForm: Send + Sync + std::fmt::Debug {
    fn theta(&self) -> &[f64];
    fn names(&self) -> &[String];
    fn param_names(&self) -> Vec<String>;
    /// `H(q)`.
    fn h(&self, q: &[f64]) -> Matrix2<f64>;
    /// `C(q, q')` (Christoffel).
    fn c(&self, q: &[f64], qd: &[f64]) -> Matrix2<f64>;
    /// `H(q)` and `C(q, q') q'` together, the trigonometry evaluated once (the hot path of
    /// forward dynamics).
    fn h_and_coriolis(&self, q: &[f64], qd: &[f64]) -> (Matrix2<f64>, Vector2<f64>);
    /// Row `r` of the regressor of `H z + C(q, x) y` into `out`.
    fn regressor_rows(&self, q: &[f64], x: &[f64], y: &[f64], z: &[f64], out: &mut DMatrix<f64>);
    /// Rows of the regressor of `-C(q, q')^T q'` (`G = 0`).
    fn coriolis_transpose_rows(&self, q: &[f64], qd: &[f64], out: &mut DMatrix<f64>);
}

thread_local! {
    /// The last angle whose sine and cosine were taken on this thread, and both.
    static LAST_TRIG: Cell<(u64, f64, f64)> = const { Cell::new((u64::MAX, 0.0, 0.0)) };
}

/// `x.sin_cos()`, remembered for the last angle on this thread: in a closed loop the plant and the
/// controller's model of the same arm evaluate the same angle one after the other, and the
/// trigonometry is the largest single cost of these arms. A pure function's memo: the result is
/// bit for bit that of `sin_cos`.
#[inline]
fn sin_cos_memo(x: f64) -> (f64, f64) {
    let bits = x.to_bits();
    LAST_TRIG.with(|last| {
        let (b, s, c) = last.get();
        if b == bits {
            (s, c)
        } else {
            let (s, c) = x.sin_cos();
            last.set((bits, s, c));
            (s, c)
        }
    })
}

fn check2(args: &[(&str, &[f64])]) -> Result<(), DynamicsError> {
    for (name, x) in args {
        check_vector(name, x, 2)?;
    }
    Ok(())
}

fn check_out(name: &str, x: &[f64]) -> Result<(), DynamicsError> {
    if x.len() != 2 {
        return Err(DynamicsError::Shape { argument: name.into(), expected: "(2,)".into(), actual: format!("({},)", x.len()) });
    }
    Ok(())
}

fn copy2(m: &Matrix2<f64>, out: &mut DMatrix<f64>) {
    for r in 0..2 {
        for c in 0..2 {
            out[(r, c)] = m[(r, c)];
        }
    }
}

impl<T: TwoLinkClosedForm> Dynamics for T {
    fn dof(&self) -> usize {
        2
    }

    fn joint_names(&self) -> &[String] {
        self.names()
    }

    fn num_parameters(&self) -> usize {
        self.theta().len()
    }

    fn parameters(&self) -> Vec<f64> {
        self.theta().to_vec()
    }

    fn parameter_names(&self) -> Vec<String> {
        self.param_names()
    }

    fn workspace(&self) -> Workspace {
        Workspace::new(2)
    }

    fn rnea(&self, _ws: &mut Workspace, q: &[f64], qd: &[f64], qdd: &[f64], tau: &mut [f64]) -> Result<(), DynamicsError> {
        check2(&[("q", q), ("qd", qd), ("qdd", qdd)])?;
        check_out("tau", tau)?;
        let (h, cqd) = self.h_and_coriolis(q, qd);
        let t = h * Vector2::new(qdd[0], qdd[1]) + cqd;
        tau.copy_from_slice(t.as_slice());
        Ok(())
    }

    fn mass_matrix(&self, _ws: &mut Workspace, q: &[f64], h: &mut DMatrix<f64>) -> Result<(), DynamicsError> {
        check2(&[("q", q)])?;
        check_matrix("H", h, 2, 2)?;
        copy2(&self.h(q), h);
        Ok(())
    }

    fn coriolis_matrix(&self, _ws: &mut Workspace, q: &[f64], qd: &[f64], c: &mut DMatrix<f64>) -> Result<(), DynamicsError> {
        check2(&[("q", q), ("qd", qd)])?;
        check_matrix("C", c, 2, 2)?;
        copy2(&self.c(q, qd), c);
        Ok(())
    }

    fn gravity(&self, _ws: &mut Workspace, q: &[f64], g: &mut [f64]) -> Result<(), DynamicsError> {
        check2(&[("q", q)])?;
        check_out("G", g)?;
        g.fill(0.0);
        Ok(())
    }

    fn forward_dynamics(&self, _ws: &mut Workspace, q: &[f64], qd: &[f64], tau: &[f64], qdd: &mut [f64]) -> Result<(), DynamicsError> {
        check2(&[("q", q), ("qd", qd), ("tau", tau)])?;
        check_out("qdd", qdd)?;
        let (h, cqd) = self.h_and_coriolis(q, qd);
        let rhs = Vector2::new(tau[0], tau[1]) - cqd;
        let det = h[(0, 0)] * h[(1, 1)] - h[(0, 1)] * h[(1, 0)];
        if !(det > 0.0 && h[(0, 0)] > 0.0) {
            return Err(DynamicsError::SingularMassMatrix { pivot: if h[(0, 0)] > 0.0 { 1 } else { 0 }, value: det });
        }
        qdd[0] = (h[(1, 1)] * rhs[0] - h[(0, 1)] * rhs[1]) / det;
        qdd[1] = (h[(0, 0)] * rhs[1] - h[(1, 0)] * rhs[0]) / det;
        Ok(())
    }

    fn kinetic_energy(&self, _ws: &mut Workspace, q: &[f64], qd: &[f64]) -> Result<f64, DynamicsError> {
        check2(&[("q", q), ("qd", qd)])?;
        let v = Vector2::new(qd[0], qd[1]);
        Ok(0.5 * v.dot(&(self.h(q) * v)))
    }

    fn potential_energy(&self, _ws: &mut Workspace, q: &[f64]) -> Result<f64, DynamicsError> {
        check2(&[("q", q)])?;
        Ok(0.0)
    }

    fn regressor(&self, _ws: &mut Workspace, q: &[f64], qd: &[f64], qd_r: &[f64], qdd_r: &[f64], y: &mut DMatrix<f64>) -> Result<(), DynamicsError> {
        check2(&[("q", q), ("qd", qd), ("qd_r", qd_r), ("qdd_r", qdd_r)])?;
        check_matrix("Y", y, 2, self.theta().len())?;
        self.regressor_rows(q, qd, qd_r, qdd_r, y);
        Ok(())
    }

    fn momentum_regressor(&self, _ws: &mut Workspace, q: &[f64], qd: &[f64], y: &mut DMatrix<f64>) -> Result<(), DynamicsError> {
        check2(&[("q", q), ("qd", qd)])?;
        check_matrix("Y_p", y, 2, self.theta().len())?;
        // H q' is the regressor with z = q' and no velocity product
        self.regressor_rows(q, &[0.0, 0.0], &[0.0, 0.0], qd, y);
        Ok(())
    }

    fn gravity_coriolis_transpose_regressor(&self, _ws: &mut Workspace, q: &[f64], qd: &[f64], y: &mut DMatrix<f64>) -> Result<(), DynamicsError> {
        check2(&[("q", q), ("qd", qd)])?;
        check_matrix("Y_g", y, 2, self.theta().len())?;
        self.coriolis_transpose_rows(q, qd, y);
        Ok(())
    }
}

/// The Slotine-Li two-link arm of KCO89's simulation, in absolute joint angles, moving in a
/// horizontal plane:
/// `theta1 q1'' + (theta3 c21 + theta4 s21) q2'' - theta3 s21 q2'^2 + theta4 c21 q2'^2 = tau1`,
/// `(theta3 c21 + theta4 s21) q1'' + theta2 q2'' + theta3 s21 q1'^2 - theta4 c21 q1'^2 = tau2`.
///
/// # Math
///
/// ```text
/// c21 = cos(q2 - q1),  s21 = sin(q2 - q1),  D = -theta3 s21 + theta4 c21
/// H = [[theta1, theta3 c21 + theta4 s21], [theta3 c21 + theta4 s21, theta2]]
/// C = [[0, D q2'], [-D q1', 0]]                                  (Christoffel)
/// Y rows (f1 = q''_r, f2 = q'_r), eq. 4.17:
///   [f11, 0, c21 f12 - s21 q2' f22, s21 f12 + c21 q2' f22]
///   [0, f12, c21 f11 + s21 q1' f21, s21 f11 - c21 q1' f21]
/// ```
///
/// # References
///
/// Kelly, Carelli & Ortega 1989, section 4.4, eq. 4.17; Slotine & Li 1987.
#[derive(Clone, Debug, PartialEq)]
pub struct Kco89Arm {
    /// `(theta1, theta2, theta3, theta4)`.
    pub theta: [f64; 4],
    names: Vec<String>,
}

impl Kco89Arm {
    /// The arm with parameters `theta`.
    pub fn new(theta: [f64; 4]) -> Self {
        Kco89Arm { theta, names: vec!["q1_absolute".into(), "q2_absolute".into()] }
    }

    /// The paper's arm, `theta = (0.15, 0.04, 0.03, 0.025)`.
    pub fn paper() -> Self {
        Kco89Arm::new([0.15, 0.04, 0.03, 0.025])
    }
}

impl TwoLinkClosedForm for Kco89Arm {
    fn theta(&self) -> &[f64] {
        &self.theta
    }
    fn names(&self) -> &[String] {
        &self.names
    }
    fn param_names(&self) -> Vec<String> {
        (1..=4).map(|k| format!("theta{k}")).collect()
    }
    fn h(&self, q: &[f64]) -> Matrix2<f64> {
        let [t1, t2, t3, t4] = self.theta;
        let (s, c) = sin_cos_memo(q[1] - q[0]);
        let m12 = t3 * c + t4 * s;
        Matrix2::new(t1, m12, m12, t2)
    }
    fn c(&self, q: &[f64], qd: &[f64]) -> Matrix2<f64> {
        let [_, _, t3, t4] = self.theta;
        let (s, c) = sin_cos_memo(q[1] - q[0]);
        let d = -t3 * s + t4 * c;
        Matrix2::new(0.0, d * qd[1], -d * qd[0], 0.0)
    }
    fn h_and_coriolis(&self, q: &[f64], qd: &[f64]) -> (Matrix2<f64>, Vector2<f64>) {
        let [t1, t2, t3, t4] = self.theta;
        let (s, c) = sin_cos_memo(q[1] - q[0]);
        let m12 = t3 * c + t4 * s;
        // C q' = (D q2'^2, -D q1'^2)
        let d = -t3 * s + t4 * c;
        (Matrix2::new(t1, m12, m12, t2), Vector2::new(d * qd[1] * qd[1], -d * qd[0] * qd[0]))
    }
    fn regressor_rows(&self, q: &[f64], x: &[f64], y: &[f64], z: &[f64], out: &mut DMatrix<f64>) {
        let (s, c) = sin_cos_memo(q[1] - q[0]);
        let row0 = [z[0], 0.0, c * z[1] - s * x[1] * y[1], s * z[1] + c * x[1] * y[1]];
        let row1 = [0.0, z[1], c * z[0] + s * x[0] * y[0], s * z[0] - c * x[0] * y[0]];
        for k in 0..4 {
            out[(0, k)] = row0[k];
            out[(1, k)] = row1[k];
        }
    }
    fn coriolis_transpose_rows(&self, q: &[f64], qd: &[f64], out: &mut DMatrix<f64>) {
        // -C^T q' = (D q1' q2', -D q1' q2')
        let (s, c) = sin_cos_memo(q[1] - q[0]);
        let p = qd[0] * qd[1];
        let row0 = [0.0, 0.0, -s * p, c * p];
        for k in 0..4 {
            out[(0, k)] = row0[k];
            out[(1, k)] = -row0[k];
        }
    }
}

/// The direct-drive two-link arm of PT01's experiment, relative angles, horizontal plane.
///
/// # Math
///
/// ```text
/// H = [[p1 + 2 p3 c2, p2 + p3 c2], [p2 + p3 c2, p2]]
/// C = [[-p3 q2' s2, -p3 (q1' + q2') s2], [p3 q1' s2, 0]]             (Christoffel)
/// Y rows of H z + C(q, x) y:
///   [z1, z2, c2 (2 z1 + z2) - s2 (x2 y1 + (x1 + x2) y2)]
///   [0, z1 + z2, c2 z1 + s2 x1 y1]
/// ```
///
/// # References
///
/// Pagilla & Tomizuka 2001, section 5; SPEC.md section 4 (the parameter values are the project's).
#[derive(Clone, Debug, PartialEq)]
pub struct Pt01Arm {
    /// `(p1, p2, p3)`.
    pub p: [f64; 3],
    /// Link lengths (for the end-point circle of the reference case).
    pub link_lengths: [f64; 2],
    names: Vec<String>,
}

impl Pt01Arm {
    /// The arm with parameters `p` and link lengths `l`.
    pub fn new(p: [f64; 3], link_lengths: [f64; 2]) -> Self {
        Pt01Arm { p, link_lengths, names: vec!["joint1".into(), "joint2".into()] }
    }

    /// The project's PT01 arm, `p = (3.5, 0.3, 0.45)`, links 0.5 m and 0.5 m.
    pub fn paper() -> Self {
        Pt01Arm::new([3.5, 0.3, 0.45], [0.5, 0.5])
    }
}

impl TwoLinkClosedForm for Pt01Arm {
    fn theta(&self) -> &[f64] {
        &self.p
    }
    fn names(&self) -> &[String] {
        &self.names
    }
    fn param_names(&self) -> Vec<String> {
        (1..=3).map(|k| format!("p{k}")).collect()
    }
    fn h(&self, q: &[f64]) -> Matrix2<f64> {
        let [p1, p2, p3] = self.p;
        let c2 = q[1].cos();
        Matrix2::new(p1 + 2.0 * p3 * c2, p2 + p3 * c2, p2 + p3 * c2, p2)
    }
    fn c(&self, q: &[f64], qd: &[f64]) -> Matrix2<f64> {
        let p3 = self.p[2];
        let s2 = q[1].sin();
        Matrix2::new(-p3 * qd[1] * s2, -p3 * (qd[0] + qd[1]) * s2, p3 * qd[0] * s2, 0.0)
    }
    fn h_and_coriolis(&self, q: &[f64], qd: &[f64]) -> (Matrix2<f64>, Vector2<f64>) {
        let [p1, p2, p3] = self.p;
        let (s2, c2) = sin_cos_memo(q[1]);
        let m12 = p2 + p3 * c2;
        // C q' = (-p3 s2 (2 q1' q2' + q2'^2), p3 s2 q1'^2)
        let cqd = Vector2::new(-p3 * s2 * (2.0 * qd[0] * qd[1] + qd[1] * qd[1]), p3 * s2 * qd[0] * qd[0]);
        (Matrix2::new(p1 + 2.0 * p3 * c2, m12, m12, p2), cqd)
    }
    fn regressor_rows(&self, q: &[f64], x: &[f64], y: &[f64], z: &[f64], out: &mut DMatrix<f64>) {
        let (s2, c2) = sin_cos_memo(q[1]);
        let row0 = [z[0], z[1], c2 * (2.0 * z[0] + z[1]) - s2 * (x[1] * y[0] + (x[0] + x[1]) * y[1])];
        let row1 = [0.0, z[0] + z[1], c2 * z[0] + s2 * x[0] * y[0]];
        for k in 0..3 {
            out[(0, k)] = row0[k];
            out[(1, k)] = row1[k];
        }
    }
    fn coriolis_transpose_rows(&self, q: &[f64], qd: &[f64], out: &mut DMatrix<f64>) {
        // -C^T q' = (0, p3 s2 (q1'^2 + q1' q2'))
        let s2 = q[1].sin();
        for k in 0..3 {
            out[(0, k)] = 0.0;
            out[(1, k)] = 0.0;
        }
        out[(1, 2)] = s2 * (qd[0] * qd[0] + qd[0] * qd[1]);
    }
}
