//! Tracking metrics of a run, per joint: RMS and peak position error (overall and after a given
//! time), settling time within a band, RMS and peak torque, velocity-estimation error, and the
//! final parameter error where the true parameters are known. A cooperative run (several arms
//! carrying one object) has its own set ([`CooperativeMetrics`]): the object's pose error, the
//! internal wrench against its set point, the grasp residual, the torques per arm, the arms' and
//! the object's parameter errors and estimate norms, and the energy drift of a zero-torque run.
//!
//! # Math
//!
//! ```text
//! e = q - q_d,   rms(x) = sqrt( (1 / (t_N - t_0)) int x^2 dt )      (trapezoidal rule on the logged rows)
//! peak(x) = max |x|,   settling time t_s = min { t_k : |e(t_j)| <= band for all logged t_j >= t_k }
//! band = the given one, or (the default) a fraction (2 %) of the motion's size
//!        max( max_i (max_t q_d,i - min_t q_d,i), max_i |e_i(0)| )
//! parameter error = |theta^(T) - theta(T)|  (Euclidean; and per parameter)
//! ```
//!
//! Cooperative runs (the object's pose `p, R` from the plant, `p_d, R_d` desired):
//!
//! ```text
//! position error     |p - p_d|                 (planar: x, y)
//! orientation error  |log(R R_d^T)|            (planar: the angle difference wrapped to [-pi, pi])
//! internal wrench    F_int - F_int^d           force rows and moment rows apart (N, N m), all arms
//! arm torque         |tau_i|                   (Euclidean over arm i's joints; its peak: max_j |tau_ij|)
//! parameter error    |a^_l(T) - a_l| / |a_l|   per law l (each arm's, the object's)
//! energy drift       max_t |E(t) - E(0)|       (zero torque only)
//! ```

use adaptarm_control::cooperative::pose::rotation_from_quaternion;
use adaptarm_control::cooperative::{Pose, TaskSpace};
use serde::Serialize;

use crate::error::SimError;
use crate::log::{Run, Series};

/// The settling band on `|e_i|`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum SettlingBand {
    /// A band in the joints' units (rad or m).
    Absolute(f64),
    /// A fraction of the motion's size: the largest range of a desired joint motion over the
    /// run, or the largest initial error where that is larger.
    Relative(f64),
}

impl SettlingBand {
    /// The band in the joints' units for a motion of `size`.
    pub fn resolve(self, size: f64) -> f64 {
        match self {
            SettlingBand::Absolute(b) => b,
            // a motion of size 0 (holding still from rest) settles at once; take 1 unit then
            SettlingBand::Relative(f) => f * if size > 0.0 { size } else { 1.0 },
        }
    }
}

/// Options of [`compute_metrics`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct MetricsOptions {
    /// The "after" metrics use the rows with `t >= after` (s).
    pub after: f64,
    /// Settling band on `|e_i|`.
    pub band: SettlingBand,
}

impl Default for MetricsOptions {
    /// `after = 0.5 s`, a band of 2 % of the motion's size.
    fn default() -> Self {
        MetricsOptions { after: 0.5, band: SettlingBand::Relative(0.02) }
    }
}

/// Metrics of one run; every vector has one entry per joint.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Metrics {
    /// The options used.
    pub options: MetricsOptions,
    /// RMS of `e_i` over the run.
    pub rms_error: Vec<f64>,
    /// Peak of `|e_i|` over the run.
    pub peak_error: Vec<f64>,
    /// RMS of `e_i` over `t >= after` (NaN when no row is that late).
    pub rms_error_after: Vec<f64>,
    /// Peak of `|e_i|` over `t >= after`.
    pub peak_error_after: Vec<f64>,
    /// RMS of the velocity error `e'_i = q'_i - q'_d,i`.
    pub rms_velocity_error: Vec<f64>,
    /// Settling time of joint `i` within the band (`None`: outside it at the last row).
    pub settling_time: Vec<Option<f64>>,
    /// The settling band used, in the joints' units.
    pub settling_band: f64,
    /// The motion's size the band was taken relative to (rad or m).
    pub motion_size: f64,
    /// RMS of the applied torque.
    pub torque_rms: Vec<f64>,
    /// Peak of the applied torque.
    pub torque_peak: Vec<f64>,
    /// RMS of the velocity-estimation error `qd_hat - qd` over `t >= after`.
    pub velocity_estimation_rms_after: Vec<f64>,
    /// Peak of `|qd_hat - qd|` over `t >= after`.
    pub velocity_estimation_peak_after: Vec<f64>,
    /// `|theta^(T) - theta(T)|`, where the true parameters are known.
    pub parameter_error: Option<f64>,
    /// `|theta^_j(T) - theta_j(T)|` per parameter, where known.
    pub parameter_error_each: Option<Vec<f64>>,
    /// `parameter_error / |theta(T)|`, where known and `theta != 0`.
    pub parameter_error_relative: Option<f64>,
    /// The parameter error in the identifiable (base) parameters, `|B (theta^(T) - theta(T))|`
    /// with `B` the arm's base map (`RunInfo::identifiable`) for an estimate in standard
    /// parameters, `parameter_error` itself for one in base parameters (`RunInfo::base_parameters`)
    /// or of a closed-form arm (a minimal set); where the true parameters are known. Unlike
    /// `parameter_error`, no combination that no motion can identify enters it.
    pub parameter_error_base: Option<f64>,
    /// `parameter_error_base / |B theta(T)|`, where known and not zero.
    pub parameter_error_base_relative: Option<f64>,
}

fn need<'a>(run: &'a Run, name: &str) -> Result<&'a Series, SimError> {
    run.log.get(name).ok_or_else(|| SimError::BadOption { name: "log".into(), value: format!("a log without '{name}'"), allowed: "a closed-loop run's log".into() })
}

/// RMS over rows `from..` of `x` by the trapezoidal rule in `t` (the sample RMS for one row;
/// `x` has a value per row of `t`).
fn rms(t: &[f64], from: usize, x: &[f64]) -> f64 {
    let rows = t.len().min(x.len());
    if from >= rows {
        return f64::NAN;
    }
    let (ts, xs) = (&t[from..rows], &x[from..rows]);
    if xs.len() == 1 {
        return xs[0].abs();
    }
    // the trapezoids in four independent partial sums: one running sum would wait for each
    // addition in turn (over slices, without a bound check per value)
    let trapezoid = |j: usize| {
        let (a, b) = (xs[j], xs[j + 1]);
        0.5 * (a * a + b * b) * (ts[j + 1] - ts[j])
    };
    let terms = xs.len() - 1;
    let (mut s0, mut s1, mut s2, mut s3) = (0.0, 0.0, 0.0, 0.0);
    let whole = terms / 4 * 4;
    for j in (0..whole).step_by(4) {
        s0 += trapezoid(j);
        s1 += trapezoid(j + 1);
        s2 += trapezoid(j + 2);
        s3 += trapezoid(j + 3);
    }
    for j in whole..terms {
        s0 += trapezoid(j);
    }
    let acc = (s0 + s1) + (s2 + s3);
    let span = ts[terms] - ts[0];
    if span > 0.0 {
        (acc / span).sqrt()
    } else {
        xs[0].abs()
    }
}

/// [`rms`] of `x(k)` for the rows `k` of `t`.
fn rms_of(t: &[f64], from: usize, x: impl Fn(usize) -> f64) -> f64 {
    let values: Vec<f64> = (0..t.len()).map(x).collect();
    rms(t, from, &values)
}

/// The largest `|x_k|` over rows `from..` of `x`.
fn peak(from: usize, x: &[f64]) -> f64 {
    let Some(xs) = x.get(from..).filter(|xs| !xs.is_empty()) else { return f64::NAN };
    // four independent running maxima (`f64::max` skips NaN, so the order does not matter)
    let (mut m0, mut m1, mut m2, mut m3) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    let (blocks, rest) = xs.as_chunks::<4>();
    for b in blocks {
        m0 = m0.max(b[0].abs());
        m1 = m1.max(b[1].abs());
        m2 = m2.max(b[2].abs());
        m3 = m3.max(b[3].abs());
    }
    for v in rest {
        m0 = m0.max(v.abs());
    }
    m0.max(m1).max(m2.max(m3))
}

/// [`peak`] of `x(k)` over rows `from..rows`.
fn peak_of(rows: usize, from: usize, x: impl Fn(usize) -> f64) -> f64 {
    let values: Vec<f64> = (0..rows).map(x).collect();
    peak(from, &values)
}

/// Column `i` of the `n`-wide array `a` minus that of `b` (or `a`'s alone), one value per row,
/// into `out` (one entry per row).
fn fill_column(out: &mut [f64], a: &[f64], b: Option<&[f64]>, n: usize, i: usize) {
    match b {
        Some(b) => out.iter_mut().zip(a.chunks_exact(n).zip(b.chunks_exact(n))).for_each(|(o, (ra, rb))| *o = ra[i] - rb[i]),
        None => out.iter_mut().zip(a.chunks_exact(n)).for_each(|(o, ra)| *o = ra[i]),
    }
}

/// The metrics of `run` (a closed-loop run's log with `t`, `q`, `q_ref`, `qd`, `qd_ref`, `tau`,
/// `qd_hat`, `theta_hat`).
///
/// # Errors
///
/// [`SimError::BadOption`] when the log lacks one of those arrays.
pub fn compute_metrics(run: &Run, options: MetricsOptions) -> Result<Metrics, SimError> {
    let t = need(run, "t")?.data.as_slice();
    let (q, q_ref, qd, qd_ref, tau, qd_hat, theta_hat) = (
        need(run, "q")?,
        need(run, "q_ref")?,
        need(run, "qd")?,
        need(run, "qd_ref")?,
        need(run, "tau")?,
        need(run, "qd_hat")?,
        need(run, "theta_hat")?,
    );
    let n = q.width;
    let rows = t.len();
    let from = t.iter().position(|&tk| tk >= options.after).unwrap_or(rows);
    // each joint's error, velocity error, torque and velocity estimation error as a column of
    // its own (one value per row), then the sums and maxima over those columns; the 4 n
    // columns in one buffer (a run's metrics were some thirty small lists, most of the time it
    // took for a short run)
    let blocks = [(q, Some(q_ref)), (qd, Some(qd_ref)), (tau, None), (qd_hat, Some(qd))];
    // a column has the rows both its arrays have
    let len = |a: &Series, b: Option<&Series>| (a.data.len() / n.max(1)).min(b.map_or(usize::MAX, |b| b.data.len() / n.max(1)));
    let lens = blocks.map(|(a, b)| len(a, b));
    let stride = lens.iter().copied().max().unwrap_or(0);
    let mut buffer = vec![0.0; 4 * n * stride];
    for (block, (a, b)) in blocks.into_iter().enumerate() {
        for i in 0..n {
            let start = (block * n + i) * stride;
            fill_column(&mut buffer[start..start + lens[block]], &a.data, b.map(|b| b.data.as_slice()), n, i);
        }
    }
    let col = |block: usize, i: usize| {
        let start = (block * n + i) * stride;
        &buffer[start..start + lens[block]]
    };
    let each = |block: usize, f: &dyn Fn(&[f64]) -> f64| -> Vec<f64> { (0..n).map(|i| f(col(block, i))).collect() };
    let (e, ed, tq, vh) = (0, 1, 2, 3);
    let mut m = Metrics {
        options,
        rms_error: each(e, &|c| rms(t, 0, c)),
        peak_error: each(e, &|c| peak(0, c)),
        rms_error_after: each(e, &|c| rms(t, from, c)),
        peak_error_after: each(e, &|c| peak(from, c)),
        rms_velocity_error: each(ed, &|c| rms(t, 0, c)),
        settling_time: Vec::with_capacity(n),
        settling_band: 0.0,
        motion_size: 0.0,
        torque_rms: each(tq, &|c| rms(t, 0, c)),
        torque_peak: each(tq, &|c| peak(0, c)),
        velocity_estimation_rms_after: each(vh, &|c| rms(t, from, c)),
        velocity_estimation_peak_after: each(vh, &|c| peak(from, c)),
        parameter_error: None,
        parameter_error_each: None,
        parameter_error_relative: None,
        parameter_error_base: None,
        parameter_error_base_relative: None,
    };
    // the motion's size: the largest range of a desired joint motion, or the largest initial error
    let mut size = 0.0f64;
    for i in 0..n {
        let (lo, hi) = (0..rows).fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), k| (lo.min(q_ref.data[k * n + i]), hi.max(q_ref.data[k * n + i])));
        if rows > 0 {
            size = size.max(hi - lo).max(col(e, i)[0].abs());
        }
    }
    let band = options.band.resolve(size);
    m.settling_band = band;
    m.motion_size = size;
    for ei in (0..n).map(|i| col(e, i)) {
        // the last row outside the band decides
        let settled = match ei.iter().rposition(|v| v.abs().is_nan() || v.abs() > band) {
            None => t.first().copied(),
            Some(k) if k + 1 < rows => Some(t[k + 1]),
            Some(_) => None,
        };
        m.settling_time.push(settled);
    }
    if let (Some(theta), Some(last)) = (run.info.theta_true_final.as_ref(), theta_hat.last()) {
        if theta.len() == last.len() {
            let each: Vec<f64> = last.iter().zip(theta).map(|(a, b)| (a - b).abs()).collect();
            let norm = each.iter().map(|x| x * x).sum::<f64>().sqrt();
            let scale = theta.iter().map(|x| x * x).sum::<f64>().sqrt();
            m.parameter_error = Some(norm);
            m.parameter_error_relative = (scale > 0.0).then(|| norm / scale);
            m.parameter_error_each = Some(each);
            match run.info.identifiable.as_ref() {
                Some(base) if base.map.iter().all(|row| row.len() == theta.len()) => {
                    // B (theta^ - theta) and B theta, one base row at a time
                    let (mut err2, mut scale2) = (0.0, 0.0);
                    for row in base.map.iter() {
                        let (mut e, mut b) = (0.0, 0.0);
                        for ((w, a), x) in row.iter().zip(last.iter()).zip(theta) {
                            e += w * (a - x);
                            b += w * x;
                        }
                        err2 += e * e;
                        scale2 += b * b;
                    }
                    m.parameter_error_base = Some(err2.sqrt());
                    m.parameter_error_base_relative = (scale2 > 0.0).then(|| err2.sqrt() / scale2.sqrt());
                }
                Some(_) => {}
                // already in base parameters, or a closed-form arm's minimal set
                None => {
                    m.parameter_error_base = m.parameter_error;
                    m.parameter_error_base_relative = m.parameter_error_relative;
                }
            }
        }
    }
    Ok(m)
}

/// Metrics of a cooperative run (several arms carrying one object; see the module
/// documentation). The "after" metrics use the rows with `t >= after`; the others the whole run.
/// The tracking and internal-wrench metrics are `None` for a run without a controller's
/// reference (`controller.kind = "none"`).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CooperativeMetrics {
    /// The "after" metrics start here (s).
    pub after: f64,
    /// The arms' names (the prefixes of the joint names), in order.
    pub arms: Vec<String>,
    /// `|p - p_d|` at the last row (m).
    pub object_position_error_final: Option<f64>,
    /// RMS of `|p - p_d|` over the run (m).
    pub object_position_error_rms: Option<f64>,
    /// Largest `|p - p_d|` over `t >= after` (m).
    pub object_position_error_max_after: Option<f64>,
    /// `|log(R R_d^T)|` at the last row (rad).
    pub object_orientation_error_final: Option<f64>,
    /// RMS of `|log(R R_d^T)|` over the run (rad).
    pub object_orientation_error_rms: Option<f64>,
    /// Largest `|log(R R_d^T)|` over `t >= after` (rad).
    pub object_orientation_error_max_after: Option<f64>,
    /// RMS of the norm of the internal wrench's force rows minus their set point, all arms (N).
    pub internal_force_error_rms: Option<f64>,
    /// Largest such norm over `t >= after` (N).
    pub internal_force_error_max_after: Option<f64>,
    /// RMS of the norm of the internal wrench's moment rows minus their set point (N m).
    pub internal_moment_error_rms: Option<f64>,
    /// Largest such norm over `t >= after` (N m).
    pub internal_moment_error_max_after: Option<f64>,
    /// The largest grasp residual over the run and the grasps (m and rad).
    pub grasp_residual_max: f64,
    /// RMS of each joint's torque (N m), joint order.
    pub torque_rms: Vec<f64>,
    /// Peak of each joint's `|tau|` (N m).
    pub torque_peak: Vec<f64>,
    /// RMS of `|tau_i|` (Euclidean over the arm's joints) per arm (N m).
    pub arm_torque_rms: Vec<f64>,
    /// Largest `|tau_ij|` over the run and the arm's joints, per arm (N m).
    pub arm_torque_peak: Vec<f64>,
    /// `|theta^(T) - theta|` over all estimates, where the true parameters are known.
    pub parameter_error: Option<f64>,
    /// `parameter_error / |theta|`.
    pub parameter_error_relative: Option<f64>,
    /// `|a^_i(T) - a_i|` per arm.
    pub arm_parameter_error: Option<Vec<f64>>,
    /// `|a^_i(T) - a_i| / |a_i|` per arm.
    pub arm_parameter_error_relative: Option<Vec<f64>>,
    /// `|a^_o(T) - a_o|`.
    pub object_parameter_error: Option<f64>,
    /// `|a^_o(T) - a_o| / |a_o|`.
    pub object_parameter_error_relative: Option<f64>,
    /// `max_t |a^_l(t)|` per law: each arm's, then the object's (empty without estimates).
    pub estimate_norm_max: Vec<f64>,
    /// `max_t |E(t) - E(0)|` of a zero-torque run (J; `None` with a controller).
    pub energy_drift: Option<f64>,
    /// `energy_drift / max_t |E(t)|`.
    pub energy_drift_relative: Option<f64>,
}

/// The prefix before the first `/` of each name, and the ranges of consecutive names with the
/// same prefix.
fn groups(names: &[String]) -> Vec<(String, std::ops::Range<usize>)> {
    let mut out: Vec<(String, std::ops::Range<usize>)> = Vec::new();
    for (k, name) in names.iter().enumerate() {
        let prefix = name.split('/').next().unwrap_or("").to_string();
        match out.last_mut() {
            Some((p, r)) if *p == prefix => r.end = k + 1,
            _ => out.push((prefix, k..k + 1)),
        }
    }
    out
}

/// The position and orientation errors of the object at row `k` (`pose` and `pose_d` rows).
fn pose_errors(space: TaskSpace, p: &[f64], pd: &[f64]) -> (f64, f64) {
    match space {
        TaskSpace::Planar => {
            let pos = ((p[0] - pd[0]).powi(2) + (p[1] - pd[1]).powi(2)).sqrt();
            let r = Pose::planar(0.0, 0.0, p[2]).rot * Pose::planar(0.0, 0.0, pd[2]).rot.transpose();
            (pos, r[(1, 0)].atan2(r[(0, 0)]).abs())
        }
        TaskSpace::Spatial => {
            let pos = (0..3).map(|j| (p[j] - pd[j]).powi(2)).sum::<f64>().sqrt();
            let r = rotation_from_quaternion(&p[3..7]) * rotation_from_quaternion(&pd[3..7]).transpose();
            (pos, adaptarm_control::cooperative::pose::log_rotation(&r).norm())
        }
    }
}

/// The metrics of a cooperative run (see [`CooperativeMetrics`]): its log (`t`, `tau`,
/// `object_pose`, `grasp_residual`; with a controller `object_pose_ref`, `internal_wrench`,
/// `internal_wrench_desired`, `theta_hat`; `energy`) and info (joint and parameter names
/// `arm/...` and `object/...`, the true parameters). The arms, the task space and the laws
/// follow from the names and the arrays' widths.
///
/// # Errors
///
/// [`SimError::BadOption`] when the log lacks `t`, `tau`, `object_pose` or `grasp_residual`, or
/// the object's pose is neither planar (3) nor spatial (7) wide.
pub fn compute_cooperative_metrics(run: &Run, after: f64) -> Result<CooperativeMetrics, SimError> {
    let t = need(run, "t")?.data.as_slice();
    let (tau, pose, residual) = (need(run, "tau")?, need(run, "object_pose")?, need(run, "grasp_residual")?);
    let space = match pose.width {
        3 => TaskSpace::Planar,
        7 => TaskSpace::Spatial,
        w => return Err(SimError::BadOption { name: "object_pose".into(), value: format!("{w} values per row"), allowed: "3 (planar x, y, angle) or 7 (x, y, z, quaternion)".into() }),
    };
    let rows = t.len();
    let from = t.iter().position(|&tk| tk >= after).unwrap_or(rows);
    let arms = groups(&run.info.joint_names);
    let n = tau.width;
    let tq = |i: usize| move |k: usize| tau.data[k * n + i];
    let arm_norm = |r: std::ops::Range<usize>| move |k: usize| r.clone().map(|j| tau.data[k * n + j].powi(2)).sum::<f64>().sqrt();
    let mut m = CooperativeMetrics {
        after,
        arms: arms.iter().map(|(a, _)| a.clone()).collect(),
        object_position_error_final: None,
        object_position_error_rms: None,
        object_position_error_max_after: None,
        object_orientation_error_final: None,
        object_orientation_error_rms: None,
        object_orientation_error_max_after: None,
        internal_force_error_rms: None,
        internal_force_error_max_after: None,
        internal_moment_error_rms: None,
        internal_moment_error_max_after: None,
        grasp_residual_max: peak(0, &residual.data),
        torque_rms: (0..n).map(|i| rms_of(t, 0, tq(i))).collect(),
        torque_peak: (0..n).map(|i| peak_of(rows, 0, tq(i))).collect(),
        arm_torque_rms: arms.iter().map(|(_, r)| rms_of(t, 0, arm_norm(r.clone()))).collect(),
        arm_torque_peak: arms.iter().map(|(_, r)| r.clone().map(|i| peak_of(rows, 0, tq(i))).fold(0.0, f64::max)).collect(),
        parameter_error: None,
        parameter_error_relative: None,
        arm_parameter_error: None,
        arm_parameter_error_relative: None,
        object_parameter_error: None,
        object_parameter_error_relative: None,
        estimate_norm_max: Vec::new(),
        energy_drift: None,
        energy_drift_relative: None,
    };
    if let Some(pose_d) = run.log.get("object_pose_ref") {
        if pose_d.width == pose.width && rows > 0 {
            let errors: Vec<(f64, f64)> = (0..rows).map(|k| pose_errors(space, pose.row(k), pose_d.row(k))).collect();
            m.object_position_error_final = Some(errors[rows - 1].0);
            m.object_position_error_rms = Some(rms_of(t, 0, |k| errors[k].0));
            m.object_position_error_max_after = Some(peak_of(rows, from, |k| errors[k].0));
            m.object_orientation_error_final = Some(errors[rows - 1].1);
            m.object_orientation_error_rms = Some(rms_of(t, 0, |k| errors[k].1));
            m.object_orientation_error_max_after = Some(peak_of(rows, from, |k| errors[k].1));
        }
    }
    if let (Some(fi), Some(fd)) = (run.log.get("internal_wrench"), run.log.get("internal_wrench_desired")) {
        let dim = space.dim();
        if fi.width == fd.width && fi.width % dim == 0 && rows > 0 {
            let lin = if space == TaskSpace::Planar { 2 } else { 3 };
            let part = |force: bool| {
                move |k: usize| {
                    let (a, b) = (fi.row(k), fd.row(k));
                    (0..fi.width).filter(|j| (j % dim < lin) == force).map(|j| (a[j] - b[j]).powi(2)).sum::<f64>().sqrt()
                }
            };
            m.internal_force_error_rms = Some(rms_of(t, 0, part(true)));
            m.internal_force_error_max_after = Some(peak_of(rows, from, part(true)));
            m.internal_moment_error_rms = Some(rms_of(t, 0, part(false)));
            m.internal_moment_error_max_after = Some(peak_of(rows, from, part(false)));
        }
    }
    if let Some(theta_hat) = run.log.get("theta_hat") {
        let laws = groups(&run.info.parameter_names);
        if laws.last().map(|(r, _)| r.as_str()) == Some("object") && theta_hat.width == run.info.parameter_names.len() {
            m.estimate_norm_max = laws.iter().map(|(_, r)| (0..theta_hat.rows()).map(|k| r.clone().map(|j| theta_hat.row(k)[j].powi(2)).sum::<f64>().sqrt()).fold(0.0, f64::max)).collect();
            if let (Some(theta), Some(last)) = (run.info.theta_true_final.as_ref(), theta_hat.last()) {
                if theta.len() == last.len() {
                    let err = |r: std::ops::Range<usize>| r.clone().map(|j| (last[j] - theta[j]).powi(2)).sum::<f64>().sqrt();
                    let size = |r: std::ops::Range<usize>| r.clone().map(|j| theta[j].powi(2)).sum::<f64>().sqrt();
                    let rel = |e: f64, s: f64| if s > 0.0 { e / s } else { f64::NAN };
                    let all = 0..theta.len();
                    m.parameter_error = Some(err(all.clone()));
                    m.parameter_error_relative = Some(rel(err(all.clone()), size(all)));
                    let (object, arm_laws) = laws.split_last().expect("the object's law is there");
                    m.arm_parameter_error = Some(arm_laws.iter().map(|(_, r)| err(r.clone())).collect());
                    m.arm_parameter_error_relative = Some(arm_laws.iter().map(|(_, r)| rel(err(r.clone()), size(r.clone()))).collect());
                    m.object_parameter_error = Some(err(object.1.clone()));
                    m.object_parameter_error_relative = Some(rel(err(object.1.clone()), size(object.1.clone())));
                }
            }
        }
    }
    if run.info.controller == "none" {
        if let Some(e) = run.log.get("energy") {
            if let Some(&e0) = e.data.first() {
                let drift = peak_of(e.data.len(), 0, |k| e.data[k] - e0);
                let scale = peak_of(e.data.len(), 0, |k| e.data[k]);
                m.energy_drift = Some(drift);
                m.energy_drift_relative = (scale > 0.0).then(|| drift / scale);
            }
        }
    }
    Ok(m)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The trapezoidal RMS and the peak summed one row at a time, the plain way.
    fn plain(t: &[f64], x: &[f64], from: usize) -> (f64, f64) {
        let mut acc = 0.0;
        for k in from..t.len() - 1 {
            acc += 0.5 * (x[k] * x[k] + x[k + 1] * x[k + 1]) * (t[k + 1] - t[k]);
        }
        let peak = x[from..].iter().fold(0.0f64, |m, v| m.max(v.abs()));
        ((acc / (t[t.len() - 1] - t[from])).sqrt(), peak)
    }

    #[test]
    fn split_sums_agree_with_the_plain_sums_for_every_remainder() {
        for rows in [2usize, 3, 4, 5, 6, 7, 8, 9, 2001] {
            let t: Vec<f64> = (0..rows).map(|k| k as f64 * 1e-3 + if k % 3 == 0 { 1e-4 } else { 0.0 }).collect();
            let x: Vec<f64> = (0..rows).map(|k| (0.37 * k as f64).sin() * (1.0 + k as f64) - 0.5).collect();
            for from in [0, 1, rows / 2] {
                if from + 1 >= rows {
                    continue;
                }
                let (r, p) = plain(&t, &x, from);
                assert!((rms(&t, from, &x) - r).abs() <= 1e-13 * r, "rms, {rows} rows from {from}");
                assert_eq!(peak(from, &x), p, "peak, {rows} rows from {from}");
                // the closure forms are the slice forms of the values
                assert_eq!(rms_of(&t, from, |k| x[k]).to_bits(), rms(&t, from, &x).to_bits());
                assert_eq!(peak_of(rows, from, |k| x[k]), p);
            }
        }
        // a constant: exactly its value; one row: its magnitude; beyond the end: NaN
        assert!((rms(&[0.0, 0.5, 2.0], 0, &[-3.0; 3]) - 3.0).abs() < 1e-15);
        assert_eq!(rms(&[0.0, 1.0], 1, &[-2.0; 2]), 2.0);
        assert!(rms(&[0.0, 1.0], 2, &[1.0; 2]).is_nan() && peak(2, &[1.0; 2]).is_nan());
        // a NaN is skipped by the peak wherever it is
        assert_eq!(peak(0, &[1.0, f64::NAN, -3.0, 2.0, 0.5]), 3.0);
    }
}
