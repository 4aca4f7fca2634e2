//! A circle run by the end point of a planar two-link arm (relative joint angles), with smooth
//! angular progress: speed up over one ramp, cycles at constant speed, slow down to rest over a
//! second ramp. Joint-space desired motion from inverse kinematics with analytic derivatives.
//!
//! This is PT01's experiment trajectory (SPEC.md section 4, reference case PT01-exp):
//! [`PlanarCircle::pt01`], 14 rounds of the circle of centre `(0.6, 0.2)` m and radius `0.15` m,
//! the first over 2 s speeding up, 12 of 1 s each, the last over 2 s slowing down (16 s).
//!
//! # Math
//!
//! Progress `s(t)` in cycles, cruise rate `w = 1 / T_c` cycles/s, ramp time `T_r`, `N` cruise
//! cycles, `g(u) = 10 u^3 - 15 u^4 + 6 u^5` (the quintic smoothstep, `g(0) = 0`, `g(1) = 1`,
//! `g'` and `g''` zero at both ends), `G(u) = int_0^u g = 5/2 u^4 - 3 u^5 + u^6`, `G(1) = 1/2`:
//!
//! ```text
//! speed-up    0 <= t <= T_r,           u = t / T_r:           s = w T_r G(u),             s' = w g(u)
//! cruise      T_r <= t <= t2 = T_r + N T_c:                    s = w T_r / 2 + w (t - T_r), s' = w
//! slow-down   t2 <= t <= t2 + T_r,     u = (t - t2) / T_r:    s = s(t2) + w T_r (1/2 - G(1 - u)),
//!                                                              s' = w g(1 - u)
//! rest        outside: s held at 0 before, at s_end = w (T_r + N T_c) after; s' = s'' = 0
//! ```
//!
//! so each ramp covers `w T_r / 2` cycles (one cycle for PT01's `T_r = 2 s`, `T_c = 1 s`), and
//! `s`, `s'`, `s''`, `s'''` are continuous (the desired jerk is continuous, as in PT01's Fig. 2).
//! The end point and its derivatives, with `phi = phi_0 + 2 pi s`:
//!
//! ```text
//! p   = c + r (cos phi, sin phi)
//! p'  = r phi' (-sin phi, cos phi)
//! p'' = r phi'' (-sin phi, cos phi) - r phi'^2 (cos phi, sin phi)
//! ```
//!
//! Inverse kinematics (relative angles, `x = l1 c1 + l2 c12`, `y = l1 s1 + l2 s12`):
//!
//! ```text
//! cos q2 = (|p|^2 - l1^2 - l2^2) / (2 l1 l2),   q2 = sigma acos(cos q2)   (sigma = +1 "elbow down", -1 "up")
//! q1 = atan2(y, x) - atan2(l2 s2, l1 + l2 c2)
//! J = [[-l1 s1 - l2 s12, -l2 s12], [l1 c1 + l2 c12, l2 c12]],   det J = l1 l2 s2
//! q'  = J^-1 p'
//! q'' = J^-1 (p'' - J' q'),   J' q' = -(l1 c1 q1'^2 + l2 c12 (q1' + q2')^2, l1 s1 q1'^2 + l2 s12 (q1' + q2')^2)
//! ```
//!
//! The circle must lie strictly inside the annulus the arm reaches, `|l1 - l2| < |c| - r` and
//! `|c| + r < l1 + l2` (so `s2 != 0`: no singularity on the way), and must not enclose the base
//! (so `q1` stays continuous: the polar angle is taken relative to the centre's).
//!
//! **Elbow branch.** `sigma = +1` (`q2 > 0`, the default, "elbow down" for a circle above the
//! x-axis: the elbow lies on the clockwise side of the line from the base to the end point) is the
//! project's choice for PT01-exp; PT01 does not say which branch its arm used. The dynamics of the
//! PT01 arm depend on `cos q2` in `H` and on `sin q2` in `C`, so the two branches differ in the
//! sign of the Coriolis terms.
//!
//! # References
//!
//! Pagilla & Tomizuka 2001, section 5.1 (the 14-cycle circle); Spong, Hutchinson & Vidyasagar
//! 2006, section 3.3 (inverse kinematics of the planar elbow arm); Biagiotti & Melchiorri 2008,
//! section 2.1 (polynomial smoothstep profiles).

use std::f64::consts::{PI, TAU};

use crate::checks::{self, Sign};
use crate::error::ControlError;
use crate::trajectory::Trajectory;

/// Which inverse-kinematics branch a [`PlanarCircle`] follows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Elbow {
    /// `q2 > 0`.
    Down,
    /// `q2 < 0`.
    Up,
}

/// The end point of a planar two-link arm running a circle (see the module documentation).
#[derive(Clone, Debug, PartialEq)]
pub struct PlanarCircle {
    link_lengths: [f64; 2],
    center: [f64; 2],
    radius: f64,
    start_angle: f64,
    ramp: f64,
    cruise_cycles: f64,
    cycle_period: f64,
    elbow: Elbow,
}

/// `g(u) = 10 u^3 - 15 u^4 + 6 u^5`, with `g'` and `G = int g`.
#[inline]
fn smoothstep(u: f64) -> (f64, f64, f64) {
    let u2 = u * u;
    let u3 = u2 * u;
    let g = u3 * (10.0 - 15.0 * u + 6.0 * u2);
    let dg = 30.0 * u2 * (1.0 - 2.0 * u + u2);
    let big_g = u2 * u2 * (2.5 - 3.0 * u + u2);
    (g, dg, big_g)
}

impl PlanarCircle {
    /// The circle of `center` (m) and `radius` (m) run by the end point of an arm with links
    /// `link_lengths` (m), starting at polar angle `start_angle` (rad, about the centre,
    /// counter-clockwise), with a speed-up and a slow-down of `ramp` seconds each and
    /// `cruise_cycles` cycles of `cycle_period` seconds between them, on the `elbow` branch.
    ///
    /// # Errors
    ///
    /// [`ControlError::BadOption`] naming the option: non-finite numbers, lengths, radius, ramp or
    /// period not > 0, negative cycles, or a circle outside the reachable annulus or around the
    /// base.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        link_lengths: [f64; 2],
        center: [f64; 2],
        radius: f64,
        start_angle: f64,
        ramp: f64,
        cruise_cycles: f64,
        cycle_period: f64,
        elbow: Elbow,
    ) -> Result<Self, ControlError> {
        checks::vector("link_lengths", &link_lengths, Some(2), Sign::Positive)?;
        checks::vector("center", &center, Some(2), Sign::Finite)?;
        checks::scalar("radius", radius, Sign::Positive)?;
        checks::scalar("start_angle", start_angle, Sign::Finite)?;
        checks::scalar("ramp", ramp, Sign::Positive)?;
        checks::scalar("cruise_cycles", cruise_cycles, Sign::NonNegative)?;
        checks::scalar("cycle_period", cycle_period, Sign::Positive)?;
        let [l1, l2] = link_lengths;
        let dist = center[0].hypot(center[1]);
        if dist - radius <= (l1 - l2).abs() || dist + radius >= l1 + l2 {
            return Err(ControlError::BadOption {
                name: "radius".into(),
                value: format!("{radius} (end point between {:.6} and {:.6} m from the base)", dist - radius, dist + radius),
                allowed: format!("a circle strictly inside the reachable annulus {} < |p| < {} m, not around the base", (l1 - l2).abs(), l1 + l2),
            });
        }
        Ok(PlanarCircle { link_lengths, center, radius, start_angle, ramp, cruise_cycles, cycle_period, elbow })
    }

    /// PT01-exp (SPEC.md section 4): links 0.5 m and 0.5 m, centre `(0.6, 0.2)` m, radius
    /// 0.15 m, start at polar angle 0 (the point `(0.75, 0.2)`), ramps of 2 s, 12 cycles of 1 s,
    /// elbow down (`q2 > 0`); 14 cycles in 16 s.
    pub fn pt01() -> Self {
        PlanarCircle::new([0.5, 0.5], [0.6, 0.2], 0.15, 0.0, 2.0, 12.0, 1.0, Elbow::Down).expect("the PT01 circle is reachable")
    }

    /// Total duration of the motion, `2 T_r + N T_c` (s).
    pub fn duration(&self) -> f64 {
        2.0 * self.ramp + self.cruise_cycles * self.cycle_period
    }

    /// Total number of cycles, `(T_r + N T_c) / T_c`.
    pub fn cycles(&self) -> f64 {
        (self.ramp + self.cruise_cycles * self.cycle_period) / self.cycle_period
    }

    /// Progress along the circle in cycles and its first two time derivatives, `(s, s', s'')`.
    pub fn progress(&self, t: f64) -> (f64, f64, f64) {
        let w = 1.0 / self.cycle_period;
        let tr = self.ramp;
        let t2 = tr + self.cruise_cycles * self.cycle_period;
        if t <= 0.0 {
            (0.0, 0.0, 0.0)
        } else if t < tr {
            // speed-up: s = w T_r G(u), s' = w g(u), s'' = w g'(u) / T_r
            let (g, dg, big_g) = smoothstep(t / tr);
            (w * tr * big_g, w * g, w * dg / tr)
        } else if t <= t2 {
            // cruise at w cycles/s
            (w * tr / 2.0 + w * (t - tr), w, 0.0)
        } else if t < t2 + tr {
            // slow-down: s = s(t2) + w T_r (1/2 - G(1 - u)), s' = w g(1 - u), s'' = -w g'(1 - u) / T_r
            let (g, dg, big_g) = smoothstep(1.0 - (t - t2) / tr);
            (w * tr / 2.0 + w * (t2 - tr) + w * tr * (0.5 - big_g), w * g, -w * dg / tr)
        } else {
            (w * t2, 0.0, 0.0)
        }
    }

    /// The end point, its velocity and acceleration at `t` (m, m/s, m/s^2).
    pub fn end_point(&self, t: f64) -> ([f64; 2], [f64; 2], [f64; 2]) {
        let (s, sd, sdd) = self.progress(t);
        let phi = self.start_angle + TAU * s;
        let (phid, phidd) = (TAU * sd, TAU * sdd);
        let (sp, cp) = phi.sin_cos();
        let r = self.radius;
        let p = [self.center[0] + r * cp, self.center[1] + r * sp];
        let pd = [-r * phid * sp, r * phid * cp];
        let pdd = [-r * phidd * sp - r * phid * phid * cp, r * phidd * cp - r * phid * phid * sp];
        (p, pd, pdd)
    }

    /// The end point of the arm at joint angles `q` (forward kinematics, relative angles).
    pub fn forward_kinematics(&self, q: &[f64]) -> [f64; 2] {
        let [l1, l2] = self.link_lengths;
        let q12 = q[0] + q[1];
        [l1 * q[0].cos() + l2 * q12.cos(), l1 * q[0].sin() + l2 * q12.sin()]
    }
}

impl Trajectory for PlanarCircle {
    fn dof(&self) -> usize {
        2
    }

    fn evaluate(&self, t: f64, q_d: &mut [f64], qd_d: &mut [f64], qdd_d: &mut [f64]) {
        let [l1, l2] = self.link_lengths;
        let (p, pd, pdd) = self.end_point(t);
        // cos q2 = (|p|^2 - l1^2 - l2^2) / (2 l1 l2), q2 on the chosen branch
        let c2 = ((p[0] * p[0] + p[1] * p[1] - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)).clamp(-1.0, 1.0);
        let sigma = if self.elbow == Elbow::Down { 1.0 } else { -1.0 };
        let q2 = sigma * c2.acos();
        let s2 = q2.sin();
        // q1 = atan2(y, x) - atan2(l2 s2, l1 + l2 c2), the polar angle continuous about the centre's
        let base = self.center[1].atan2(self.center[0]);
        let mut rel = p[1].atan2(p[0]) - base;
        rel -= TAU * ((rel + PI) / TAU).floor();
        let q1 = base + rel - (l2 * s2).atan2(l1 + l2 * c2);
        let (s1, c1) = q1.sin_cos();
        let (s12, c12) = (q1 + q2).sin_cos();
        // q' = J^-1 p',  J^-1 = [[l2 c12, l2 s12], [-l1 c1 - l2 c12, -l1 s1 - l2 s12]] / (l1 l2 s2)
        let det = l1 * l2 * s2;
        let inv = [[l2 * c12 / det, l2 * s12 / det], [(-l1 * c1 - l2 * c12) / det, (-l1 * s1 - l2 * s12) / det]];
        let qd1 = inv[0][0] * pd[0] + inv[0][1] * pd[1];
        let qd2 = inv[1][0] * pd[0] + inv[1][1] * pd[1];
        // q'' = J^-1 (p'' - J' q'),  J' q' = -(l1 c1 q1'^2 + l2 c12 w12^2, l1 s1 q1'^2 + l2 s12 w12^2)
        let w12 = qd1 + qd2;
        let b = [pdd[0] + l1 * c1 * qd1 * qd1 + l2 * c12 * w12 * w12, pdd[1] + l1 * s1 * qd1 * qd1 + l2 * s12 * w12 * w12];
        q_d[0] = q1;
        q_d[1] = q2;
        qd_d[0] = qd1;
        qd_d[1] = qd2;
        qdd_d[0] = inv[0][0] * b[0] + inv[0][1] * b[1];
        qdd_d[1] = inv[1][0] * b[0] + inv[1][1] * b[1];
    }
}
