//! Desired motions of the carried object: its pose `(R_d(t), p_d(t))`, twist `nu_d` and twist
//! derivative `nu_d'` (world axes, the velocity of the object frame's origin), all exact.
//!
//! * [`HoldPose`]: stay at the start pose (the non-exciting motion of a robustness test).
//! * [`CircleTilt`]: the origin runs a circle through the start point while the object tilts
//!   sinusoidally about an axis, both phases `phi(t)` starting smoothly (ZA91-coop).
//! * [`PoseWaypoints`]: rest-to-rest quintic moves through poses at given times, each turning
//!   about the fixed axis of the rotation between its end poses (lift and turn).
//!
//! # Math
//!
//! ```text
//! smooth start:  phi' = omega s(t / T_r),  s(x) = 10 x^3 - 15 x^4 + 6 x^5 (x < 1), 1 after
//!                phi = omega T_r (5 x^4/2 - 3 x^5 + x^6) (x < 1), omega (t - T_r/2) after
//! circle:        p_d = c + r (cos(a0 + phi) e1 + sin(a0 + phi) e2),  c = p0 - r (cos a0 e1 + sin a0 e2)
//! tilt:          R_d = exp(S(k) A sin phi) R0,   w_d = k A cos(phi) phi'
//! quintic move:  x(t) = x_a + (x_b - x_a) s5(tau),  R(t) = exp(S(phi_ab) s5(tau)) R_a,
//!                phi_ab = log(R_b R_a^T),  s5(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5
//! ```
//!
//! # References
//!
//! SPEC.md section 3 (ZA91-coop's motion); Biagiotti & Melchiorri 2008, *Trajectory Planning for
//! Automatic Machines and Robots*, ch. 2 (quintic polynomials); Murray, Li & Sastry 1994, ch. 2.

use nalgebra::{Matrix3, Vector3};

use crate::cooperative::pose::{exp_rotation, log_rotation, Pose, TaskSpace};
use crate::error::ControlError;

/// A desired object motion, evaluated at any time without allocation.
pub trait ObjectTrajectory: Send + Sync + std::fmt::Debug {
    /// The pose at `t = 0`.
    fn start(&self) -> Pose;

    /// Pose, twist and twist derivative at `t` (twists as six-vectors `[v; w]`, world axes).
    fn evaluate(&self, t: f64) -> (Pose, [f64; 6], [f64; 6]);

    /// The task coordinates of [`ObjectTrajectory::evaluate`]: pose, `nu_d` and `nu_d'` (`m`).
    fn evaluate_task(&self, space: TaskSpace, t: f64, nu_d: &mut [f64], acc_d: &mut [f64]) -> Pose {
        let (pose, nu, acc) = self.evaluate(t);
        space.select(&nu, nu_d);
        space.select(&acc, acc_d);
        pose
    }
}

/// `(s, s', s'')` of the quintic rest-to-rest profile on `tau = (t - t0) / d`, clamped.
#[inline]
fn quintic(t: f64, t0: f64, d: f64) -> (f64, f64, f64) {
    let x = ((t - t0) / d).clamp(0.0, 1.0);
    if x <= 0.0 || x >= 1.0 {
        return (x, 0.0, 0.0);
    }
    let (x2, x3) = (x * x, x * x * x);
    (x3 * (10.0 - 15.0 * x + 6.0 * x2), 30.0 * x2 * (1.0 - x) * (1.0 - x) / d, 60.0 * x * (1.0 - x) * (1.0 - 2.0 * x) / (d * d))
}

/// The object stays where it starts.
#[derive(Clone, Debug, PartialEq)]
pub struct HoldPose {
    pose: Pose,
}

impl HoldPose {
    /// Holding `pose`.
    pub fn new(pose: Pose) -> Self {
        HoldPose { pose }
    }
}

impl ObjectTrajectory for HoldPose {
    fn start(&self) -> Pose {
        self.pose
    }

    fn evaluate(&self, _t: f64) -> (Pose, [f64; 6], [f64; 6]) {
        (self.pose, [0.0; 6], [0.0; 6])
    }
}

/// A circle of the origin through its start point and a sinusoidal tilt, on one smoothly
/// started phase (see the module documentation).
#[derive(Clone, Debug, PartialEq)]
pub struct CircleTilt {
    start: Pose,
    center: Vector3<f64>,
    e1: Vector3<f64>,
    e2: Vector3<f64>,
    radius: f64,
    start_angle: f64,
    omega: f64,
    ramp: f64,
    tilt: f64,
    tilt_axis: Vector3<f64>,
}

impl CircleTilt {
    /// The motion from `start`: a circle of `radius` in the plane normal to `normal` (world), the
    /// start point at polar angle `start_angle` about the circle's centre (`-pi/2`: the centre
    /// above the start for a normal along z and gravity along -y), one revolution per `period`
    /// after a smooth start of `ramp` seconds, and a tilt `tilt sin(phi)` about `tilt_axis`.
    ///
    /// # Errors
    ///
    /// [`ControlError::BadOption`] for a radius or tilt that is negative or not finite, a period
    /// that is not `> 0`, a negative ramp or a zero axis.
    #[allow(clippy::too_many_arguments)]
    pub fn new(start: Pose, normal: Vector3<f64>, radius: f64, start_angle: f64, period: f64, ramp: f64, tilt: f64, tilt_axis: Vector3<f64>) -> Result<Self, ControlError> {
        let bad = |name: &str, v: f64, allowed: &str| ControlError::BadOption { name: name.into(), value: v.to_string(), allowed: allowed.into() };
        if !(radius.is_finite() && radius >= 0.0) {
            return Err(bad("radius", radius, "a finite radius >= 0 (m)"));
        }
        if !(period.is_finite() && period > 0.0) {
            return Err(bad("period", period, "a finite period > 0 (s)"));
        }
        if !(ramp.is_finite() && ramp >= 0.0) {
            return Err(bad("ramp", ramp, "a finite time >= 0 (s)"));
        }
        if !tilt.is_finite() || !start_angle.is_finite() {
            return Err(bad("tilt", tilt, "finite numbers"));
        }
        let (nn, kn) = (normal.norm(), tilt_axis.norm());
        if !(nn > 0.0 && nn.is_finite()) || !(kn > 0.0 && kn.is_finite()) {
            return Err(bad("axis", nn.min(kn), "a non-zero finite axis"));
        }
        let n = normal / nn;
        // e1, e2: an orthonormal pair in the plane; e1 is world x projected when possible
        let seed = if n.x.abs() < 0.9 { Vector3::x() } else { Vector3::y() };
        let e1 = (seed - n * n.dot(&seed)).normalize();
        let e2 = n.cross(&e1);
        let center = start.pos - (e1 * start_angle.cos() + e2 * start_angle.sin()) * radius;
        Ok(CircleTilt { start, center, e1, e2, radius, start_angle, omega: 2.0 * std::f64::consts::PI / period, ramp, tilt, tilt_axis: tilt_axis / kn })
    }

    /// `(phi, phi', phi'')`.
    #[inline]
    fn phase(&self, t: f64) -> (f64, f64, f64) {
        let (w, tr) = (self.omega, self.ramp);
        if t <= 0.0 {
            return (0.0, 0.0, 0.0);
        }
        if tr <= 0.0 || t >= tr {
            return (w * (t - 0.5 * tr), w, 0.0);
        }
        let x = t / tr;
        let (x2, x3) = (x * x, x * x * x);
        let s = x3 * (10.0 - 15.0 * x + 6.0 * x2);
        let ds = 30.0 * x2 * (1.0 - x) * (1.0 - x) / tr;
        let phi = w * tr * x2 * x2 * (2.5 - 3.0 * x + x2);
        (phi, w * s, w * ds)
    }
}

impl ObjectTrajectory for CircleTilt {
    fn start(&self) -> Pose {
        self.start
    }

    fn evaluate(&self, t: f64) -> (Pose, [f64; 6], [f64; 6]) {
        let (phi, dphi, ddphi) = self.phase(t);
        let a = self.start_angle + phi;
        let (s, c) = a.sin_cos();
        let r = self.radius;
        let radial = self.e1 * c + self.e2 * s;
        let tangent = self.e2 * c - self.e1 * s;
        let p = self.center + radial * r;
        let v = tangent * (r * dphi);
        let acc = tangent * (r * ddphi) - radial * (r * dphi * dphi);
        let (sp, cp) = phi.sin_cos();
        let angle = self.tilt * sp;
        let rate = self.tilt * cp * dphi;
        let rate_dot = self.tilt * (cp * ddphi - sp * dphi * dphi);
        let rot = exp_rotation(&(self.tilt_axis * angle)) * self.start.rot;
        let w = self.tilt_axis * rate;
        let wd = self.tilt_axis * rate_dot;
        (Pose::new(rot, p), [v.x, v.y, v.z, w.x, w.y, w.z], [acc.x, acc.y, acc.z, wd.x, wd.y, wd.z])
    }
}

/// Rest-to-rest quintic moves through poses (see the module documentation).
#[derive(Clone, Debug, PartialEq)]
pub struct PoseWaypoints {
    start_time: f64,
    times: Vec<f64>,
    poses: Vec<Pose>,
    /// `log(R_b R_a^T)` of each segment.
    turns: Vec<Vector3<f64>>,
}

impl PoseWaypoints {
    /// From `start` at `start_time`, to `poses[k]` at `times[k]` (increasing, after
    /// `start_time`), at rest at every waypoint.
    ///
    /// # Errors
    ///
    /// [`ControlError::Shape`] for lengths that differ or no waypoint;
    /// [`ControlError::BadOption`] for times that do not increase.
    pub fn new(start: Pose, start_time: f64, times: &[f64], poses: &[Pose]) -> Result<Self, ControlError> {
        if times.is_empty() || times.len() != poses.len() {
            return Err(ControlError::Shape { argument: "waypoints".into(), expected: format!("one pose per time ({} times)", times.len()), actual: format!("{} poses", poses.len()) });
        }
        let mut prev = start_time;
        for (k, &t) in times.iter().enumerate() {
            if !(t.is_finite() && t > prev) {
                return Err(ControlError::BadOption { name: format!("times[{k}]"), value: t.to_string(), allowed: format!("a time > {prev} (increasing, after the start)") });
            }
            prev = t;
        }
        let mut all = vec![start];
        all.extend_from_slice(poses);
        let turns = (0..poses.len()).map(|k| log_rotation(&(all[k + 1].rot * all[k].rot.transpose()))).collect();
        let mut ts = vec![start_time];
        ts.extend_from_slice(times);
        Ok(PoseWaypoints { start_time, times: ts, poses: all, turns })
    }
}

impl ObjectTrajectory for PoseWaypoints {
    fn start(&self) -> Pose {
        self.poses[0]
    }

    fn evaluate(&self, t: f64) -> (Pose, [f64; 6], [f64; 6]) {
        let last = self.times.len() - 1;
        if t <= self.start_time {
            return (self.poses[0], [0.0; 6], [0.0; 6]);
        }
        if t >= self.times[last] {
            return (self.poses[last], [0.0; 6], [0.0; 6]);
        }
        let k = (0..last).find(|&k| t < self.times[k + 1]).unwrap_or(last - 1);
        let (a, b) = (&self.poses[k], &self.poses[k + 1]);
        let (s, ds, dds) = quintic(t, self.times[k], self.times[k + 1] - self.times[k]);
        let d = b.pos - a.pos;
        let turn = self.turns[k];
        let rot: Matrix3<f64> = exp_rotation(&(turn * s)) * a.rot;
        let p = a.pos + d * s;
        let (v, acc) = (d * ds, d * dds);
        let (w, wd) = (turn * ds, turn * dds);
        (Pose::new(rot, p), [v.x, v.y, v.z, w.x, w.y, w.z], [acc.x, acc.y, acc.z, wd.x, wd.y, wd.z])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cooperative::pose::rot_z;

    fn check_derivatives(tr: &dyn ObjectTrajectory, times: &[f64]) {
        let h = 1e-6;
        for &t in times {
            let (pa, _, _) = tr.evaluate(t - h);
            let (pb, _, _) = tr.evaluate(t + h);
            let (_, na, _) = tr.evaluate(t - h);
            let (_, nb, _) = tr.evaluate(t + h);
            let (_, nu, acc) = tr.evaluate(t);
            let v = (pb.pos - pa.pos) / (2.0 * h);
            let w = log_rotation(&(pb.rot * pa.rot.transpose())) / (2.0 * h);
            for i in 0..3 {
                assert!((v[i] - nu[i]).abs() < 1e-7, "t {t}: v[{i}] {} vs {}", v[i], nu[i]);
                assert!((w[i] - nu[3 + i]).abs() < 1e-7, "t {t}: w[{i}] {} vs {}", w[i], nu[3 + i]);
            }
            for i in 0..6 {
                let d = (nb[i] - na[i]) / (2.0 * h);
                assert!((d - acc[i]).abs() < 1e-6, "t {t}: acc[{i}] {d} vs {}", acc[i]);
            }
        }
    }

    #[test]
    fn the_circle_starts_at_rest_through_its_start_point_and_its_derivatives_are_exact() {
        let start = Pose::planar(0.6, 0.45, 0.0);
        let c = CircleTilt::new(start, Vector3::z(), 0.06, -std::f64::consts::FRAC_PI_2, 4.0, 1.0, 0.15, Vector3::z()).unwrap();
        let (p0, nu0, acc0) = c.evaluate(0.0);
        assert!((p0.pos - start.pos).norm() < 1e-15 && nu0.iter().chain(&acc0).all(|x| x.abs() < 1e-15));
        // the centre is 0.06 m above the start
        let (top, _, _) = c.evaluate(0.5 + 2.0);
        assert!((top.pos - Vector3::new(0.6, 0.57, 0.0)).norm() < 1e-12, "{:?}", top.pos);
        check_derivatives(&c, &[0.3, 0.99, 1.0, 1.7, 5.3]);
    }

    #[test]
    fn waypoints_pass_through_their_poses_at_rest() {
        let start = Pose::new(Matrix3::identity(), Vector3::new(0.5, 0.0, 0.3));
        let lifted = Pose::new(Matrix3::identity(), Vector3::new(0.5, 0.0, 0.45));
        let turned = Pose::new(rot_z(0.6), Vector3::new(0.5, 0.05, 0.45));
        let w = PoseWaypoints::new(start, 0.5, &[2.0, 4.0], &[lifted, turned]).unwrap();
        let (p, nu, _) = w.evaluate(2.0);
        assert!((p.pos - lifted.pos).norm() < 1e-15 && nu.iter().all(|x| x.abs() < 1e-15));
        let (p, _, _) = w.evaluate(9.0);
        assert!((p.rot - turned.rot).norm() < 1e-14);
        check_derivatives(&w, &[0.7, 1.3, 2.5, 3.9]);
        assert!(PoseWaypoints::new(start, 0.5, &[2.0, 1.0], &[lifted, turned]).is_err());
        assert!(PoseWaypoints::new(start, 0.5, &[2.0], &[lifted, turned]).is_err());
    }
}
