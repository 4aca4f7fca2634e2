//! Quintic rest-to-rest point-to-point motion: `q_d(t) = q0 + (q1 - q0) s(tau)`,
//! `s = 10 tau^3 - 15 tau^4 + 6 tau^5`, `tau = (t - t0) / (t1 - t0)`, holding `q0` before `t0` and
//! `q1` after `t1`; and the KCO89 reference motion.
//!
//! # Math
//!
//! ```text
//! s(0) = 0, s(1) = 1, s'(0) = s'(1) = s''(0) = s''(1) = 0
//! q'_d  = (q1 - q0) (30 tau^2 - 60 tau^3 + 30 tau^4) / T
//! q''_d = (q1 - q0) (60 tau - 180 tau^2 + 120 tau^3) / T^2,      T = t1 - t0
//! peak speed 15/8 |q1 - q0| / T at tau = 1/2;  peak acceleration 10 / sqrt(3) |q1 - q0| / T^2
//! ```
//!
//! Position, velocity and acceleration are continuous everywhere, the holds included.
//!
//! # References
//!
//! Biagiotti & Melchiorri 2008, section 2.1.7; Kelly, Carelli & Ortega 1989, section 4.4
//! (SPEC.md section 2 fixes the endpoints the paper's figure does not show).

use crate::checks::{self, Sign};
use crate::error::ControlError;
use crate::trajectory::Trajectory;
use adaptarm_dynamics::Real;

/// A quintic rest-to-rest move from `q0` at `t0` to `q1` at `t1`.
#[derive(Clone, Debug, PartialEq)]
pub struct Quintic {
    q0: Vec<f64>,
    q1: Vec<f64>,
    t0: f64,
    t1: f64,
    /// `1 / (t1 - t0)`, so that evaluation multiplies instead of divides.
    inv_duration: f64,
}

impl Quintic {
    /// The move from `q0` (held for `t <= t0`) to `q1` (held for `t >= t1`).
    ///
    /// # Errors
    ///
    /// [`ControlError::Shape`] if `q0` and `q1` differ in length or are empty;
    /// [`ControlError::BadOption`] naming `q0[i]`, `q1[i]` or `t0` for a non-finite value, or `t1`
    /// unless `t1 > t0`.
    pub fn new(q0: &[f64], q1: &[f64], t0: f64, t1: f64) -> Result<Self, ControlError> {
        let q0 = checks::vector("q0", q0, None, Sign::Finite)?;
        let q1 = checks::vector("q1", q1, Some(q0.len()), Sign::Finite)?;
        let t0 = checks::scalar("t0", t0, Sign::Finite)?;
        if !(t1 > t0 && t1.is_finite()) {
            return Err(ControlError::BadOption { name: "t1".into(), value: format!("{t1}"), allowed: format!("a finite time > t0 = {t0}") });
        }
        Ok(Quintic { q0, q1, t0, t1, inv_duration: 1.0 / (t1 - t0) })
    }

    /// The start and end times `(t0, t1)`.
    pub fn times(&self) -> (f64, f64) {
        (self.t0, self.t1)
    }
}

/// The KCO89 reference motion (SPEC.md section 2): joint 1 moves by a quintic from 0 to 1 rad over
/// `0 <= t <= 0.5` s and then holds; joint 2 stays at 1.745 rad.
pub fn kco89_reference() -> Quintic {
    Quintic::new(&[0.0, 1.745], &[1.0, 1.745], 0.0, 0.5).expect("the KCO89 reference is valid")
}

impl Trajectory for Quintic {
    fn dof(&self) -> usize {
        self.q0.len()
    }

    #[inline]
    fn evaluate(&self, t: f64, q_d: &mut [f64], qd_d: &mut [f64], qdd_d: &mut [f64]) {
        self.evaluate_real(t, q_d, qd_d, qdd_d);
    }
}

impl Quintic {
    /// [`Trajectory::evaluate`] at `R::LANES` times at once (one per lane of `t`): the same
    /// operations in the same order for every lane as for `f64` (whose `evaluate` is this), so
    /// each lane gets the bits of the `f64` call at its time (see `adaptarm_dynamics::real`).
    /// The lane engine fills its reference table with it four steps at a time.
    #[inline(always)]
    pub fn evaluate_real<R: Real>(&self, t: R, q_d: &mut [R], qd_d: &mut [R], qdd_d: &mut [R]) {
        let c = R::splat;
        let inv = c(self.inv_duration);
        let tau = ((t - c(self.t0)) * inv).clamp(R::zero(), R::one());
        let (t2, t3) = (tau * tau, tau * tau * tau);
        // s = 10 tau^3 - 15 tau^4 + 6 tau^5 and its time derivatives
        let s = t3 * (c(10.0) - c(15.0) * tau + c(6.0) * t2);
        let sd = c(30.0) * t2 * (c(1.0) - c(2.0) * tau + t2) * inv;
        let sdd = c(60.0) * tau * (c(1.0) - c(3.0) * tau + c(2.0) * t2) * (inv * inv);
        for i in 0..self.q0.len() {
            let dq = c(self.q1[i] - self.q0[i]);
            q_d[i] = c(self.q0[i]) + dq * s;
            qd_d[i] = dq * sd;
            qdd_d[i] = dq * sdd;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use adaptarm_dynamics::Lanes;

    /// Every lane of `evaluate_real` is the `f64` evaluation's bits at that lane's time: before,
    /// inside and after the move, at its ends, and for NaN.
    #[test]
    fn lanes_of_times_give_the_f64_bits() {
        let traj = Quintic::new(&[0.2, -1.0, 1.745], &[1.0, 0.5, 1.745], 0.1, 0.6).unwrap();
        let times = [-1.0, 0.0, 0.1, 0.1 + 1e-12, 0.23, 0.35, 0.6, 7.0, f64::NAN, -0.0, 0.599_999, 0.42];
        for chunk in times.chunks(4) {
            let t = Lanes::new([chunk[0], chunk[1], chunk[2], chunk[3]]);
            let (mut q, mut qd, mut qdd) = ([Lanes::new([0.0; 4]); 3], [Lanes::new([0.0; 4]); 3], [Lanes::new([0.0; 4]); 3]);
            traj.evaluate_real(t, &mut q, &mut qd, &mut qdd);
            for (lane, &tl) in chunk.iter().enumerate() {
                let (mut a, mut b, mut c) = ([0.0; 3], [0.0; 3], [0.0; 3]);
                traj.evaluate(tl, &mut a, &mut b, &mut c);
                for i in 0..3 {
                    for (got, want) in [(q[i].0[lane], a[i]), (qd[i].0[lane], b[i]), (qdd[i].0[lane], c[i])] {
                        assert!(got.to_bits() == want.to_bits() || (got.is_nan() && want.is_nan()), "t = {tl}, joint {i}: {got} against {want}");
                    }
                }
            }
        }
    }
}
