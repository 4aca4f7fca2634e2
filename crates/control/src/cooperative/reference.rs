//! Joint reference velocities consistent with a grasp twist, and their exact time derivative:
//! `J q'_r = w` by a (damped) pseudo-inverse, with a null-space term for redundant arms.
//!
//! # Math
//!
//! For the grasp Jacobian `J` (`m x n`, full row rank), its derivative `J'`, a desired grasp
//! twist `w` and its derivative `w'`, damping `lambda` and a posture pull `z = k (q_0 - q)`:
//!
//! ```text
//! M = J J^T + lambda^2 1,    J# = J^T M^-1,    N = 1 - J# J
//! q'_r  = J# w + N z
//! q''_r = d(J#) w + J# w' + N' z + N z',       z' = -k q'
//! d(J#) x = J'^T M^-1 x - J^T M^-1 (J' J^T + J J'^T) M^-1 x,    N' z = -(d(J#) J z + J# J' z)
//! ```
//!
//! so `q''_r` is the exact derivative of `q'_r` along the motion (what the Slotine-Li error
//! system needs: `s' = q'' - q''_r`). With `lambda = 0`, `J q'_r = w` exactly and `J N = 0`;
//! with `lambda > 0` the grasp twist is met up to `lambda^2 M^-1 w`, which the cooperative
//! certificate reports. For a square `J` (`n = m`) and `lambda = 0`, `J# = J^-1` and `N = 0`.
//!
//! # References
//!
//! Nakamura 1991, *Advanced Robotics: Redundancy and Optimization*, ch. 4 (pseudo-inverse and
//! null-space motion); Wampler 1986, "Manipulator inverse kinematic solutions based on vector
//! formulations and damped least-squares methods"; Golub & Pereyra 1973 (the derivative of a
//! pseudo-inverse).

use crate::cooperative::linalg::{cholesky_in_place, cholesky_solve, mat_t_vec, mat_vec};
use crate::error::ControlError;

/// The reference solver of one arm (see the module documentation), with its scratch.
#[derive(Clone, Debug, PartialEq)]
pub struct ReferenceSolver {
    m: usize,
    n: usize,
    damping2: f64,
    null_gain: f64,
    posture: Vec<f64>,
    l: Vec<f64>,
    ym: Vec<f64>,
    cm: Vec<f64>,
    tm: Vec<f64>,
    an: Vec<f64>,
    bn: Vec<f64>,
    z: Vec<f64>,
    zd: Vec<f64>,
    un: Vec<f64>,
}

impl ReferenceSolver {
    /// A solver for an arm of `n` joints and a task of `m` coordinates (`n >= m`), with damping
    /// `damping` (`>= 0`), and, for a redundant arm, the posture pull `null_gain` (1/s, `>= 0`)
    /// towards `posture` (`n`).
    ///
    /// # Errors
    ///
    /// [`ControlError::BadOption`] for fewer joints than task coordinates, a negative or
    /// non-finite damping or gain; [`ControlError::Shape`] for a posture of the wrong length.
    pub fn new(m: usize, n: usize, damping: f64, null_gain: f64, posture: &[f64]) -> Result<Self, ControlError> {
        if n < m {
            return Err(ControlError::BadOption {
                name: "arm joints".into(),
                value: format!("{n} joints for a task of {m} coordinates"),
                allowed: format!("at least {m} joints (an arm that can hold the grasp in every direction of the task)"),
            });
        }
        for (name, x) in [("damping", damping), ("null_space_gain", null_gain)] {
            if !(x.is_finite() && x >= 0.0) {
                return Err(ControlError::BadOption { name: name.into(), value: x.to_string(), allowed: "a finite number >= 0".into() });
            }
        }
        if posture.len() != n {
            return Err(ControlError::Shape { argument: "posture".into(), expected: format!("({n},)"), actual: format!("({},)", posture.len()) });
        }
        Ok(ReferenceSolver {
            m,
            n,
            damping2: damping * damping,
            null_gain: if n > m { null_gain } else { 0.0 },
            posture: posture.to_vec(),
            l: vec![0.0; m * m],
            ym: vec![0.0; m],
            cm: vec![0.0; m],
            tm: vec![0.0; m],
            an: vec![0.0; n],
            bn: vec![0.0; n],
            z: vec![0.0; n],
            zd: vec![0.0; n],
            un: vec![0.0; n],
        })
    }

    /// The posture the null-space term pulls towards.
    pub fn posture(&self) -> &[f64] {
        &self.posture
    }

    /// Sets the posture (`n` long; checked by the caller).
    pub fn set_posture(&mut self, posture: &[f64]) {
        self.posture.copy_from_slice(posture);
    }

    /// `M = J J^T + lambda^2 1` factorised.
    fn factor(&mut self, j: &[f64]) -> Result<(), ControlError> {
        let (m, n) = (self.m, self.n);
        for r in 0..m {
            for c in 0..=r {
                let mut s: f64 = (0..n).map(|k| j[r * n + k] * j[c * n + k]).sum();
                if r == c {
                    s += self.damping2;
                }
                self.l[r * m + c] = s;
                self.l[c * m + r] = s;
            }
        }
        if let Some(row) = cholesky_in_place(&mut self.l, m) {
            return Err(ControlError::BadOption {
                name: "grasp Jacobian".into(),
                value: format!("J J^T singular at row {row} (the arm is at a singular pose)"),
                allowed: "poses away from singularities, or cooperative.damping > 0".into(),
            });
        }
        Ok(())
    }

    /// `out = d(J#) x` (`n`), after [`ReferenceSolver::factor`].
    fn d_pinv(&mut self, j: &[f64], jd: &[f64], x: &[f64], out: &mut [f64]) {
        let (m, n) = (self.m, self.n);
        self.tm.copy_from_slice(&x[..m]);
        cholesky_solve(&self.l, m, &mut self.tm);
        mat_t_vec(jd, m, n, &self.tm, &mut self.an);
        mat_t_vec(j, m, n, &self.tm, &mut self.bn);
        mat_vec(jd, m, n, &self.bn, &mut self.cm);
        mat_vec(j, m, n, &self.an, &mut self.tm);
        for k in 0..m {
            self.cm[k] += self.tm[k];
        }
        cholesky_solve(&self.l, m, &mut self.cm);
        mat_t_vec(j, m, n, &self.cm, out);
        for k in 0..n {
            out[k] = self.an[k] - out[k];
        }
    }

    /// `out += J# x` (`n`), after [`ReferenceSolver::factor`].
    fn add_pinv(&mut self, j: &[f64], x: &[f64], sign: f64, out: &mut [f64]) {
        let (m, n) = (self.m, self.n);
        self.tm.copy_from_slice(&x[..m]);
        cholesky_solve(&self.l, m, &mut self.tm);
        for r in 0..m {
            let y = sign * self.tm[r];
            for k in 0..n {
                out[k] += j[r * n + k] * y;
            }
        }
    }

    /// `q'_r` and `q''_r` (each `n`) for the Jacobian `j` and its derivative `jd` (`m x n`,
    /// row-major) at `(q, q')`, the grasp twist `w` and its derivative `w_dot` (`m`):
    /// [`ReferenceSolver::solve_velocity`] then [`ReferenceSolver::solve_acceleration`].
    ///
    /// # Errors
    ///
    /// [`ControlError::BadOption`] when `J J^T + lambda^2 1` is singular.
    #[allow(clippy::too_many_arguments)]
    pub fn solve(&mut self, j: &[f64], jd: &[f64], q: &[f64], qd: &[f64], w: &[f64], w_dot: &[f64], qd_r: &mut [f64], qdd_r: &mut [f64]) -> Result<(), ControlError> {
        self.solve_velocity(j, q, w, qd_r)?;
        self.solve_acceleration(j, jd, qd, w, w_dot, qdd_r);
        Ok(())
    }

    /// `q'_r = J# w + N z` (`n`) at `q` for the Jacobian `j`; factorises `J J^T + lambda^2 1`
    /// for the [`ReferenceSolver::solve_acceleration`] that follows at the same `j` and `q`.
    ///
    /// # Errors
    ///
    /// [`ControlError::BadOption`] when `J J^T + lambda^2 1` is singular.
    pub fn solve_velocity(&mut self, j: &[f64], q: &[f64], w: &[f64], qd_r: &mut [f64]) -> Result<(), ControlError> {
        let (m, n) = (self.m, self.n);
        self.factor(j)?;
        qd_r.fill(0.0);
        self.add_pinv(j, w, 1.0, qd_r);
        if self.null_gain > 0.0 {
            // z = k (q_0 - q);  N z = z - J# (J z)
            for k in 0..n {
                self.z[k] = self.null_gain * (self.posture[k] - q[k]);
                qd_r[k] += self.z[k];
            }
            let mut jz = [0.0; 6];
            mat_vec(j, m, n, &self.z, &mut jz[..m]);
            self.add_pinv(j, &jz[..m], -1.0, qd_r);
        }
        Ok(())
    }

    /// `q''_r = d(J#) w + J# w' + N' z + N z'` (`n`) with `J'` = `jd` and the velocity `qd`,
    /// after [`ReferenceSolver::solve_velocity`] at the same `j`.
    pub fn solve_acceleration(&mut self, j: &[f64], jd: &[f64], qd: &[f64], w: &[f64], w_dot: &[f64], qdd_r: &mut [f64]) {
        let (m, n) = (self.m, self.n);
        let mut dw = std::mem::take(&mut self.un);
        self.d_pinv(j, jd, w, &mut dw);
        qdd_r.copy_from_slice(&dw);
        self.add_pinv(j, w_dot, 1.0, qdd_r);
        if self.null_gain > 0.0 {
            let mut jz = [0.0; 6];
            mat_vec(j, m, n, &self.z, &mut jz[..m]);
            // N' z = -(d(J#) (J z) + J# (J' z))
            self.d_pinv(j, jd, &jz[..m], &mut dw);
            for k in 0..n {
                qdd_r[k] -= dw[k];
            }
            let mut jdz = [0.0; 6];
            mat_vec(jd, m, n, &self.z, &mut jdz[..m]);
            self.add_pinv(j, &jdz[..m], -1.0, qdd_r);
            // N z' = z' - J# (J z'),  z' = -k q'
            for k in 0..n {
                self.zd[k] = -self.null_gain * qd[k];
                qdd_r[k] += self.zd[k];
            }
            let mut jzd = [0.0; 6];
            mat_vec(j, m, n, &self.zd, &mut jzd[..m]);
            self.add_pinv(j, &jzd[..m], -1.0, qdd_r);
        }
        self.un = dw;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A smooth `J(t)` (2 x 4) and `w(t)`, the motion `q(t)` arbitrary: q''_r must be d/dt q'_r.
    #[test]
    fn the_second_derivative_is_the_derivative_of_the_first() {
        let jac = |t: f64| -> Vec<f64> {
            vec![1.0 + 0.3 * t.sin(), 0.2 * t, -0.5, 0.4 * t.cos(), 0.1, 0.9 - 0.2 * t * t, 0.3 * (2.0 * t).sin(), 1.2]
        };
        let jac_dot = |t: f64| -> Vec<f64> { vec![0.3 * t.cos(), 0.2, 0.0, -0.4 * t.sin(), 0.0, -0.4 * t, 0.6 * (2.0 * t).cos(), 0.0] };
        let w = |t: f64| vec![0.5 * t.sin(), 1.0 - 0.3 * t];
        let wd = |t: f64| vec![0.5 * t.cos(), -0.3];
        let q = |t: f64| vec![0.1 * t, -0.2 * t * t, t.sin(), 0.3];
        let qd = |t: f64| vec![0.1, -0.4 * t, t.cos(), 0.0];
        for (damping, gain) in [(0.0, 0.0), (0.0, 2.0), (0.05, 1.5)] {
            let mut s = ReferenceSolver::new(2, 4, damping, gain, &[0.2, 0.1, -0.3, 0.5]).unwrap();
            let eval = |s: &mut ReferenceSolver, t: f64| {
                let (mut a, mut b) = (vec![0.0; 4], vec![0.0; 4]);
                s.solve(&jac(t), &jac_dot(t), &q(t), &qd(t), &w(t), &wd(t), &mut a, &mut b).unwrap();
                (a, b)
            };
            let (t, h) = (0.8, 1e-5);
            let (ap, _) = eval(&mut s, t + h);
            let (am, _) = eval(&mut s, t - h);
            let (a, b) = eval(&mut s, t);
            for k in 0..4 {
                let fd = (ap[k] - am[k]) / (2.0 * h);
                assert!((fd - b[k]).abs() < 1e-8, "damping {damping} gain {gain} joint {k}: {fd} vs {}", b[k]);
            }
            // J q'_r = w exactly without damping
            if damping == 0.0 {
                let j = jac(t);
                for r in 0..2 {
                    let jq: f64 = (0..4).map(|k| j[r * 4 + k] * a[k]).sum();
                    assert!((jq - w(t)[r]).abs() < 1e-13);
                }
            }
        }
        assert!(ReferenceSolver::new(3, 2, 0.0, 0.0, &[0.0; 2]).is_err());
        let mut s = ReferenceSolver::new(2, 2, 0.0, 0.0, &[0.0; 2]).unwrap();
        let (mut a, mut b) = ([0.0; 2], [0.0; 2]);
        assert!(s.solve(&[1.0, 2.0, 2.0, 4.0], &[0.0; 4], &[0.0; 2], &[0.0; 2], &[1.0, 0.0], &[0.0; 2], &mut a, &mut b).is_err());
    }
}
