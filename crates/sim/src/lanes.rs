//! The lane engine: runs of one structure stepped in lock-step in SIMD lanes, one run per lane.
//!
//! A batch of runs that differ only in their numbers (gains, initial estimates, parameter
//! errors, the arm's true parameters, the stop bound) does the same operations in the same order
//! in every run, so `W` of them can share one core's vector registers: every arithmetic
//! operation of the loop acts on `W` runs at once ([`adaptarm_dynamics::Lanes`]). Which width is
//! chosen at run time: 8 lanes with AVX-512, 4 with AVX2, else 1 (the same code on `f64`), so a
//! portable build uses what the CPU has.
//!
//! # Which runs share lanes
//!
//! Today the KCO89 case: the closed-form KCO89 arm (any true parameters, no friction,
//! disturbance or payload), the KCO89 controller (any `K_v`, `K_p`, `lambda`, either filter
//! start), the gradient law with a diagonal `Gamma` and no robust modification, the KCO89
//! reference, measured velocity, no sensor model or torque limit, adaptarm's own plant, a log kept in
//! memory (not streamed), continuous time, RK4 (any
//! period and substeps), monitors on or off, any initial state and `theta^(0)`. Runs of a batch
//! with the same time grid (duration, period, substeps, decimation) and monitors setting form a
//! lane group. Every other run takes the engine's ordinary path, in the same batch.
//!
//! # The same run as alone
//!
//! The engine itself builds each run (its state, its log layout, its info) and computes its
//! initial state, logs every row from the state at that row (with its own outputs at that
//! point) and finishes the run (metrics, certificate) — see `closed_loop::HostedRun`. The lanes
//! only integrate the state from one period to the next, with the engine's operations in the
//! engine's order (the closed-form arm, the KCO89 signals, the regressor, the torque sum, the
//! forward dynamics, the filter and law derivatives, the monitor rates, RK4's stages), so each
//! lane's state is bit for bit the state of the same run alone in the lane code on `f64` (what
//! [`crate::run_scenario`] runs for this structure; see the bit-identity rules of
//! [`adaptarm_dynamics::real`]), and so is every logged array. One function differs from the
//! engine's: `sin`/`cos` of the arm's angle are [`adaptarm_dynamics::real::sin_cos`] (vectorised,
//! within 1 ulp of the libm's the engine calls), so a lane run and [`crate::run_in_engine`]'s run
//! agree to 1e-12 (relative to `max(1, |x|)`) in every logged array, not bit for bit.
//!
//! A run whose step could fail or stop it (a non-finite or diverging state, a non-finite input
//! of the arm or the controller, a singular inertia) is handed back to the engine at the start
//! of that step with its bit-identical state: the engine redoes the step with its own code and
//! stops it (or carries on) exactly as alone, with its partial log. Its lane-mates continue.
//!
//! # References
//!
//! Kelly, Carelli & Ortega 1989, section 4.4 (the case); IEEE 754-2019, section 5.4; MuJoCo's
//! `rollout` (many runs of one model); Intel's intrinsics guide for AVX-512F/AVX2.

use std::collections::BTreeMap;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::OnceLock;

use adaptarm_control::{kco89_reference, GainMatrix, Quintic, Trajectory};
use adaptarm_dynamics::{Lanes, Real};
use rayon::prelude::*;

use crate::closed_loop::{HostedRun, Integrator};
use crate::error::SimError;
use crate::log::Run;
use crate::registry::{each, gain_matrix, kco89_lambda, scaled_gain, ControllerKind, IntegratorKind, LawKind, LeakageKind, ModeKind, Parameterisation, PlantEngine, RobotKind, TrajectoryKind, VelocityKind};
use crate::robot::build_robot;
use crate::runner::{build_loop, run_in_engine};
use crate::scenario::Scenario;

/// The vector instruction set a lane group runs with.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Isa {
    /// 8 lanes of AVX-512F.
    Avx512,
    /// 4 lanes of AVX2.
    Avx2,
    /// 1 lane: the lane code on plain `f64` (any CPU).
    Scalar,
}

impl Isa {
    /// The best this CPU has (run-time detection).
    pub fn detect() -> Isa {
        #[cfg(target_arch = "x86_64")]
        {
            if std::is_x86_feature_detected!("avx512f") {
                return Isa::Avx512;
            }
            if std::is_x86_feature_detected!("avx2") {
                return Isa::Avx2;
            }
        }
        Isa::Scalar
    }

    /// Whether this CPU can run it.
    pub fn available(self) -> bool {
        match self {
            Isa::Scalar => true,
            #[cfg(target_arch = "x86_64")]
            Isa::Avx512 => std::is_x86_feature_detected!("avx512f"),
            #[cfg(target_arch = "x86_64")]
            Isa::Avx2 => std::is_x86_feature_detected!("avx2"),
            #[cfg(not(target_arch = "x86_64"))]
            _ => false,
        }
    }

    /// Runs per lane group.
    pub fn width(self) -> usize {
        match self {
            Isa::Avx512 => 8,
            Isa::Avx2 => 4,
            Isa::Scalar => 1,
        }
    }

    /// `"avx512f"`, `"avx2"` or `"scalar"`.
    pub fn name(self) -> &'static str {
        match self {
            Isa::Avx512 => "avx512f",
            Isa::Avx2 => "avx2",
            Isa::Scalar => "scalar",
        }
    }
}

/// What a batch did: how many runs shared lanes and with which instruction set.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct BatchReport {
    /// Runs in the batch.
    pub runs: usize,
    /// Runs stepped in lanes (the rest took the engine's ordinary path).
    pub lane_runs: usize,
    /// Lane groups formed.
    pub groups: usize,
    /// The instruction set of the lane groups.
    pub isa: Isa,
}

/// How a batch runs.
#[derive(Clone, Copy, Debug, Default)]
pub struct BatchOptions<'a> {
    /// The instruction set of the lanes (default [`Isa::detect`]); `Some(Isa::Scalar)` still
    /// uses the lane code, one run at a time.
    pub isa: Option<Isa>,
    /// Put no run in lanes (every run on the engine's ordinary path).
    pub no_lanes: bool,
    /// Counts the finished runs (another thread may read it).
    pub done: Option<&'a AtomicUsize>,
    /// When set (by another thread), jobs not yet started are skipped (their result is `None`).
    pub cancel: Option<&'a AtomicBool>,
}

/// The numbers of one KCO89 run that may differ within a lane group.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Kco89Numbers {
    /// The plant's true parameters.
    theta: [f64; 4],
    k_v: [f64; 2],
    k_p: [f64; 2],
    lambda: f64,
    /// `diag(Gamma)`.
    gamma: [f64; 4],
}

/// What the runs of a lane group share: the time grid and whether the monitors are integrated.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
struct GroupKey {
    duration: u64,
    period: u64,
    substeps: usize,
    decimation: usize,
    monitors: bool,
}

impl GroupKey {
    /// What the reference table depends on: duration, period and sub-steps (not the
    /// decimation or the monitors).
    fn grid(&self) -> (u64, u64, usize) {
        (self.duration, self.period, self.substeps)
    }
}

/// Whether the loop of `s` is one every lane structure can host, whatever its arm, controller,
/// trajectory and mode: a plant without friction, payload change or disturbance, the gradient
/// law with no robust modification, measured velocity, no sensor model or actuator limit, RK4,
/// adaptarm's own plant (an outside engine steps itself) and a log kept in memory (a streamed
/// log is the engine's to write).
pub(crate) fn plain_loop(s: &Scenario) -> bool {
    s.plant.viscous.is_none()
        && s.plant.coulomb.is_none()
        && s.plant.payload.is_none()
        && s.plant.disturbance.is_none()
        && s.adaptation.kind == LawKind::Gradient
        && s.adaptation.robust.as_ref().is_none_or(|r| r.leakage == LeakageKind::None && r.lower.is_none() && r.upper.is_none() && r.dead_zone.is_none())
        && s.observer.kind == VelocityKind::Measured
        && s.sensor.quantisation.is_none()
        && s.sensor.noise_std.is_none()
        && s.sensor.velocity_noise_std.is_none()
        && s.sensor.delay == 0
        && s.actuator.saturation.is_none()
        && s.actuator.rate_limit.is_none()
        && s.sampling.integrator == IntegratorKind::Rk4
        && s.plant.engine == PlantEngine::Adaptarm
        && !s.output.stream
}

/// The numbers of `s` when it is a KCO89 run of the lane structure (see the module
/// documentation), else `None`.
fn kco89_numbers(s: &Scenario) -> Option<Kco89Numbers> {
    let ok = s.robot.kind == RobotKind::Kco89
        && s.model.parameterisation == Parameterisation::Standard
        && s.controller.kind == ControllerKind::Kco89
        && s.trajectory.kind == TrajectoryKind::Kco89
        && s.sampling.mode == ModeKind::Continuous
        && plain_loop(s);
    if !ok {
        return None;
    }
    let robot = build_robot(s).ok()?;
    let theta: [f64; 4] = robot.plant.parameters().try_into().ok()?;
    let c = &s.controller;
    let k_v: [f64; 2] = each(&c.kv, 2, 0.0).try_into().ok()?;
    let k_p: [f64; 2] = each(&c.kp, 2, 0.0).try_into().ok()?;
    // the gain as the registry builds it (scaled when relative)
    let theta0 = s.initial.theta_hat.as_ref().and_then(|t| t.resolve(4));
    let scale = if s.adaptation.gain_scale_relative() { crate::advice::relative_gain_scale(&robot.model.parameters(), theta0.as_deref()) } else { vec![1.0; 4] };
    let gamma = match gain_matrix("gamma", &scaled_gain(s.adaptation.gamma.as_ref()?, &scale), 4).ok()? {
        GainMatrix::Diagonal(d) => d.try_into().ok()?,
        GainMatrix::Full { .. } => return None,
    };
    Some(Kco89Numbers { theta, k_v, k_p, lambda: kco89_lambda(c), gamma })
}

/// The per-lane numbers of a lane group.
#[derive(Clone, Copy, Debug)]
struct Params<R: Real> {
    theta: [R; 4],
    k_v: [R; 2],
    k_p: [R; 2],
    lambda: R,
    gamma: [R; 4],
    /// The true parameters the monitors compare `theta^` with.
    theta_true: [R; 4],
    /// The stop bound on `|q_i|`, `|q'_i|`.
    bound: R,
}

/// What a lane group shares at run time.
struct Shared {
    trajectory: Quintic,
    substeps: usize,
    monitors: bool,
    /// The first value of `f64`'s `Iterator::sum` (the engine's dot products start there).
    sum_start: f64,
}

/// The length of the lane state `x = [q, q', w, theta^, m]`.
const DIM: usize = 12;

/// `$body` for `$i = 0, 1, ..., 11`, written out: a loop over the state would be vectorised by
/// LLVM across the state entries (with gathers), not across the lanes inside each entry.
macro_rules! each_state {
    ($i:ident => $body:block) => {{
        { let $i = 0; $body }
        { let $i = 1; $body }
        { let $i = 2; $body }
        { let $i = 3; $body }
        { let $i = 4; $body }
        { let $i = 5; $body }
        { let $i = 6; $body }
        { let $i = 7; $body }
        { let $i = 8; $body }
        { let $i = 9; $body }
        { let $i = 10; $body }
        { let $i = 11; $body }
    }};
}

/// What a logged row needs from the first stage of a period besides the state: the torque,
/// `v` and the off-diagonal entry of the plant's `H`.
#[derive(Clone, Copy, Debug)]
struct RowOut<R: Real> {
    tau: [R; 2],
    v: [R; 2],
    m12: R,
}

impl<R: Real> RowOut<R> {
    fn zero() -> Self {
        RowOut { tau: [R::zero(); 2], v: [R::zero(); 2], m12: R::zero() }
    }
}

/// `(q_d, q'_d, q''_d)` at one time: the reference is the same in every lane.
type Ref = ([f64; 2], [f64; 2], [f64; 2]);

/// The last reference evaluated (at the end of the last RK4 step), for the next step's start.
#[derive(Clone, Copy, Debug)]
struct RefCache {
    t: f64,
    r: Ref,
}

impl RefCache {
    /// Nothing yet (NaN equals no time).
    fn empty() -> Self {
        RefCache { t: f64::NAN, r: ([0.0; 2], [0.0; 2], [0.0; 2]) }
    }

    /// The reference at `t`: the cached one when `t` has its time's bits (the reference is a
    /// function of `t` alone), else evaluated.
    #[inline(always)]
    fn at(&self, sh: &Shared, t: f64) -> Ref {
        if self.t.to_bits() == t.to_bits() {
            self.r
        } else {
            reference(sh, t)
        }
    }
}

/// The reference at `t` (`Quintic::evaluate`, what the stack evaluates).
#[inline(always)]
fn reference(sh: &Shared, t: f64) -> Ref {
    let mut r: Ref = ([0.0; 2], [0.0; 2], [0.0; 2]);
    sh.trajectory.evaluate(t, &mut r.0, &mut r.1, &mut r.2);
    r
}

/// The reference at the three times of every RK4 step of a run's grid (`t`, `t + h/2`,
/// `t + h`), in the order the kernel steps: a function of the time grid alone, so one table
/// serves every lane group of a batch with that grid (the reference is the same in every
/// run of the structure), instead of two `Quintic` evaluations per step in every group.
/// Each entry is what the kernel evaluated itself before: the same times, computed with the
/// same operations, and at a step's start the last step's end when the times have the same
/// bits.
struct ReferenceTable {
    /// `[r(t), r(t + h/2), r(t + h)]` of RK4 step `k * substeps + j` (period `k`, sub-step `j`).
    steps: Vec<[Ref; 3]>,
}

impl ReferenceTable {
    /// The table of `periods` periods of `substeps` RK4 steps each, period `k` from `time(k)`
    /// to `time(k + 1)` (as [`run_group`] steps them).
    fn new(sh: &Shared, periods: usize, time: impl Fn(usize) -> f64) -> Self {
        let m = sh.substeps;
        let mut steps = Vec::with_capacity(periods * m);
        let mut cache = RefCache::empty();
        for k in 0..periods {
            let (t0, t1) = (time(k), time(k + 1));
            for j in 0..m {
                // the times of `period` and `rk4_step`
                let (ta, hs) = substep(t0, t1, m, j);
                let r0 = cache.at(sh, ta);
                let (r2, r1) = (reference(sh, ta + 0.5 * hs), reference(sh, ta + hs));
                cache = RefCache { t: ta + hs, r: r1 };
                steps.push([r0, r2, r1]);
            }
        }
        ReferenceTable { steps }
    }

    /// The entries of period `k`.
    #[inline(always)]
    fn period(&self, k: usize, substeps: usize) -> &[[Ref; 3]] {
        &self.steps[k * substeps..(k + 1) * substeps]
    }
}

/// The start and size of RK4 sub-step `j` of `m` in the period from `t0` to `t1` (the engine's
/// `advance`: equal steps, the last ending exactly at `t1`).
#[inline(always)]
fn substep(t0: f64, t1: f64, m: usize, j: usize) -> (f64, f64) {
    let h = (t1 - t0) / m as f64;
    let ta = t0 + j as f64 * h;
    let tb = if j + 1 == m { t1 } else { t0 + (j + 1) as f64 * h };
    (ta, tb - ta)
}

/// `0` where all four are finite, NaN where one is not (`x * 0` is `0` for finite `x`, NaN
/// otherwise): the lanes' checks as arithmetic, one mask at the end of a period instead of one
/// per check, and a tree of depth 3, so that the checks of a stage add one operation, not a
/// chain of them, to the dependency chain of the period's `chk`.
#[inline(always)]
fn finite4<R: Real>(a: R, b: R, c: R, d: R) -> R {
    let z = R::zero();
    (a * z + b * z) + (c * z + d * z)
}

/// `0` where `x >= 0` is finite (or `-0`), infinite where `x < 0`, NaN where `x` is NaN or `+inf`
/// (so those fail the check, as `sqrt(x)` made them fail before): `|x| - x` is `0` or at
/// least twice the smallest subnormal (`9.9e-324`), which three products by `1e308` overflow.
/// The check of `det H > 0` in multiplications rather than as `sqrt(det)` (NaN for `det < 0`):
/// the square root and the stage's two divisions share one divider, which in 8 lanes is the
/// slowest unit a stage uses.
#[inline(always)]
fn negative<R: Real>(x: R) -> R {
    let big = R::splat(1e308);
    ((x.abs() - x) * big) * big * big
}

/// The loop's right-hand side at `(t, x)` for every lane, with the engine's operations in its
/// order (`ControllerStack::continuous_outputs`, `ArmPlant::derivative` of the closed-form arm,
/// `continuous_derivative`, the monitor rates). `chk` turns NaN in the lanes where one of the
/// engine's checks would fail (a non-finite input of the controller or the arm, an inertia
/// that is not positive definite).
#[inline(always)]
fn derivative<R: Real>(p: &Params<R>, sh: &Shared, r: &Ref, x: &[R; DIM], dx: &mut [R; DIM], chk: &mut R, row: &mut RowOut<R>) {
    let (q_ref, qd_ref, qdd_ref) = (r.0, r.1, r.2);
    let q = [x[0], x[1]];
    let qd = [x[2], x[3]];
    let w = [x[4], x[5]];
    let th = [x[6], x[7], x[8], x[9]];
    let input_check = finite4(q[0], q[1], qd[0], qd[1]);
    // KCO89 signals: v = w + e', f1 = q''_d - K_v e' - K_p e, f2 = q' - v (f3 = 0)
    let mut e = [R::zero(); 2];
    let mut ed = [R::zero(); 2];
    let mut v = [R::zero(); 2];
    let mut f1 = [R::zero(); 2];
    let mut f2 = [R::zero(); 2];
    for i in 0..2 {
        e[i] = q[i] - R::splat(q_ref[i]);
        ed[i] = qd[i] - R::splat(qd_ref[i]);
        v[i] = w[i] + ed[i];
        f1[i] = R::splat(qdd_ref[i]) - p.k_v[i] * ed[i] - p.k_p[i] * e[i];
        f2[i] = qd[i] - v[i];
    }
    // Phi = Y(q, q', f2, f1), column-major 2 x 4 (Kco89Arm::regressor_rows)
    let (s, c) = (q[1] - q[0]).sin_cos();
    let zero = R::zero();
    let phi = [
        f1[0],
        zero,
        zero,
        f1[1],
        c * f1[1] - s * qd[1] * f2[1],
        c * f1[0] + s * qd[0] * f2[0],
        s * f1[1] + c * qd[1] * f2[1],
        s * f1[0] - c * qd[0] * f2[0],
    ];
    // tau = Phi theta^ - K_D f3 (kco89_torque_sum; K_D = 0, f3 = 0)
    let kd_f3 = -R::zero() * R::zero();
    let mut tau = [kd_f3; 2];
    for i in 0..2 {
        for j in 0..4 {
            tau[i] += phi[j * 2 + i] * th[j];
        }
    }
    // the arm: H q'' = tau - C q' (closed form, Cramer's rule)
    let [t1, t2, t3, t4] = p.theta;
    let m12 = t3 * c + t4 * s;
    let d = -t3 * s + t4 * c;
    let cqd = [d * qd[1] * qd[1], -d * qd[0] * qd[0]];
    let rhs = [tau[0] - cqd[0], tau[1] - cqd[1]];
    let det = t1 * t2 - m12 * m12;
    // det > 0 (theta1 > 0 is checked when the run joins a group): `negative(det)` is infinite
    // for det < 0, and at det = 0 the divisions below make q'' infinite or NaN, which the state
    // check at the end of the period catches (every later stage and the state carry it); one
    // tree for every check of this stage, added to `chk` once
    *chk += finite4(input_check, finite4(f1[0], f1[1], f2[0], f2[1]), finite4(tau[0], tau[1], negative(det), R::zero()), R::zero());
    *row = RowOut { tau, v, m12 };
    dx[0] = qd[0];
    dx[1] = qd[1];
    dx[2] = (t2 * rhs[0] - m12 * rhs[1]) / det;
    dx[3] = (t1 * rhs[1] - m12 * rhs[0]) / det;
    // w' = -lambda w - (lambda - K_v) e' + K_p e
    for i in 0..2 {
        dx[4 + i] = -p.lambda * w[i] - (p.lambda - p.k_v[i]) * ed[i] + p.k_p[i] * e[i];
    }
    // theta^' = -Gamma Phi^T v (diagonal Gamma)
    let sum0 = R::splat(sh.sum_start);
    for j in 0..4 {
        let dot = sum0 + phi[j * 2] * v[0] + phi[j * 2 + 1] * v[1];
        dx[6 + j] = -p.gamma[j] * dot;
    }
    if sh.monitors {
        // m' = (v^T Phi (theta^ - theta), v^T v)
        let mut supply = R::zero();
        for j in 0..4 {
            let col_v = R::zero() + phi[j * 2] * v[0] + phi[j * 2 + 1] * v[1];
            supply += (th[j] - p.theta_true[j]) * col_v;
        }
        dx[10] = supply;
        dx[11] = sum0 + v[0] * v[0] + v[1] * v[1];
    }
}

/// One RK4 step of size `h` from `t` (`Rk4::step`); `chk` as in [`derivative`].
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn rk4_step<R: Real>(p: &Params<R>, sh: &Shared, h: f64, x: &mut [R; DIM], chk: &mut R, row: &mut RowOut<R>, refs: &[Ref; 3]) {
    let mut scratch = RowOut::zero();
    let (mut k1, mut k2, mut k3, mut k4, mut tmp) = ([R::zero(); DIM], [R::zero(); DIM], [R::zero(); DIM], [R::zero(); DIM], [R::zero(); DIM]);
    let h2 = 0.5 * h;
    // the reference at t, t + h/2 (both middle stages) and t + h, from the table
    let [r0, r2, r1] = refs;
    derivative(p, sh, r0, x, &mut k1, chk, row);
    let (h2r, hr) = (R::splat(h2), R::splat(h));
    each_state!(i => { tmp[i] = x[i] + h2r * k1[i]; });
    derivative(p, sh, r2, &tmp, &mut k2, chk, &mut scratch);
    each_state!(i => { tmp[i] = x[i] + h2r * k2[i]; });
    derivative(p, sh, r2, &tmp, &mut k3, chk, &mut scratch);
    each_state!(i => { tmp[i] = x[i] + hr * k3[i]; });
    derivative(p, sh, r1, &tmp, &mut k4, chk, &mut scratch);
    let h6 = R::splat(h / 6.0);
    let two = R::splat(2.0);
    // (without monitors m stays 0: its derivative is never written)
    each_state!(i => { x[i] += h6 * (k1[i] + two * (k2[i] + k3[i]) + k4[i]); });
}

/// One control period from `t0` to `t1` (the engine's `advance` with RK4 sub-steps); the lanes
/// that passed every check and end finite and inside the bound.
#[inline(always)]
fn period<R: Real>(p: &Params<R>, sh: &Shared, t0: f64, t1: f64, x: &mut [R; DIM], row: &mut RowOut<R>, refs: &[[Ref; 3]]) -> R::Mask {
    let mut scratch = RowOut::zero();
    let m = sh.substeps;
    let mut chk = R::zero();
    for j in 0..m {
        let (_, h) = substep(t0, t1, m, j);
        rk4_step(p, sh, h, x, &mut chk, if j == 0 { &mut *row } else { &mut scratch }, &refs[j]);
    }
    // the engine's state check: every entry finite (a tree), max |q_i|, |q'_i| <= bound (NaN
    // compares false and is caught by the first)
    let finite = finite4(finite4(x[0], x[1], x[2], x[3]), finite4(x[4], x[5], x[6], x[7]), finite4(x[8], x[9], x[10], x[11]), chk);
    let outside = R::mask_or(R::mask_or(x[0].abs().gt(p.bound), x[1].abs().gt(p.bound)), R::mask_or(x[2].abs().gt(p.bound), x[3].abs().gt(p.bound)));
    R::mask_and(finite.is_finite(), R::mask_not(outside))
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
fn period_avx512(p: &Params<Lanes<8>>, sh: &Shared, t0: f64, t1: f64, x: &mut [Lanes<8>; DIM], row: &mut RowOut<Lanes<8>>, refs: &[[Ref; 3]]) -> <Lanes<8> as Real>::Mask {
    period(p, sh, t0, t1, x, row, refs)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn period_avx2(p: &Params<Lanes<4>>, sh: &Shared, t0: f64, t1: f64, x: &mut [Lanes<4>; DIM], row: &mut RowOut<Lanes<4>>, refs: &[[Ref; 3]]) -> <Lanes<4> as Real>::Mask {
    period(p, sh, t0, t1, x, row, refs)
}

fn period_scalar(p: &Params<f64>, sh: &Shared, t0: f64, t1: f64, x: &mut [f64; DIM], row: &mut RowOut<f64>, refs: &[[Ref; 3]]) -> bool {
    period(p, sh, t0, t1, x, row, refs)
}

/// A lane width's period function (the dispatch target).
trait LaneKernel: Real {
    fn period_fn(p: &Params<Self>, sh: &Shared, t0: f64, t1: f64, x: &mut [Self; DIM], row: &mut RowOut<Self>, refs: &[[Ref; 3]]) -> Self::Mask;
}

impl LaneKernel for Lanes<8> {
    fn period_fn(p: &Params<Self>, sh: &Shared, t0: f64, t1: f64, x: &mut [Self; DIM], row: &mut RowOut<Self>, refs: &[[Ref; 3]]) -> Self::Mask {
        #[cfg(target_arch = "x86_64")]
        {
            if std::is_x86_feature_detected!("avx512f") {
                // SAFETY: the CPU has AVX-512F (checked just above)
                return unsafe { period_avx512(p, sh, t0, t1, x, row, refs) };
            }
        }
        period(p, sh, t0, t1, x, row, refs)
    }
}

impl LaneKernel for Lanes<4> {
    fn period_fn(p: &Params<Self>, sh: &Shared, t0: f64, t1: f64, x: &mut [Self; DIM], row: &mut RowOut<Self>, refs: &[[Ref; 3]]) -> Self::Mask {
        #[cfg(target_arch = "x86_64")]
        {
            if std::is_x86_feature_detected!("avx2") {
                // SAFETY: the CPU has AVX2 (checked just above)
                return unsafe { period_avx2(p, sh, t0, t1, x, row, refs) };
            }
        }
        period(p, sh, t0, t1, x, row, refs)
    }
}

impl LaneKernel for f64 {
    fn period_fn(p: &Params<Self>, sh: &Shared, t0: f64, t1: f64, x: &mut [Self; DIM], row: &mut RowOut<Self>, refs: &[[Ref; 3]]) -> bool {
        period_scalar(p, sh, t0, t1, x, row, refs)
    }
}

/// A run in a lane: its position in the batch and its engine.
struct Member {
    index: usize,
    host: HostedRun,
    numbers: Kco89Numbers,
}

/// Steps the members (at most `R::LANES`, sharing a [`GroupKey`]) in lanes to the end; each
/// result with its position in the batch.
fn run_group<R: LaneKernel>(members: Vec<Member>, table: &OnceLock<ReferenceTable>) -> Vec<(usize, Result<Run, SimError>)> {
    let w = R::LANES;
    debug_assert!(!members.is_empty() && members.len() <= w);
    let settings = members[0].host.settings().clone();
    let monitors = members[0].host.monitors();
    let dim = if monitors { DIM } else { DIM - 2 };
    let substeps = match settings.integrator {
        Integrator::Rk4 { substeps } => substeps,
        Integrator::Dop853 { .. } => 1,
    };
    let sh = Shared { trajectory: kco89_reference(), substeps, monitors, sum_start: std::iter::empty::<f64>().sum() };
    let mut p = Params::<R> {
        theta: [R::zero(); 4],
        k_v: [R::zero(); 2],
        k_p: [R::zero(); 2],
        lambda: R::zero(),
        gamma: [R::zero(); 4],
        theta_true: [R::zero(); 4],
        bound: R::zero(),
    };
    let mut x = [R::zero(); DIM];
    // lane i from member i; lanes past the members repeat member 0 (their results are dropped)
    let load = |p: &mut Params<R>, x: &mut [R; DIM], lane: usize, m: &Member| {
        let n = &m.numbers;
        for j in 0..4 {
            p.theta[j].set_lane(lane, n.theta[j]);
            p.gamma[j].set_lane(lane, n.gamma[j]);
            p.theta_true[j].set_lane(lane, m.host.theta_true().map_or(0.0, |t| t[j]));
        }
        for i in 0..2 {
            p.k_v[i].set_lane(lane, n.k_v[i]);
            p.k_p[i].set_lane(lane, n.k_p[i]);
        }
        p.lambda.set_lane(lane, n.lambda);
        p.bound.set_lane(lane, m.host.settings().divergence_bound);
        for (i, xi) in m.host.state().iter().enumerate() {
            x[i].set_lane(lane, *xi);
        }
    };
    for lane in 0..w {
        load(&mut p, &mut x, lane, &members[lane.min(members.len() - 1)]);
    }
    let mut slots: Vec<Option<Member>> = members.into_iter().map(Some).collect();
    let mut out = Vec::with_capacity(slots.len());
    let k_end = slots[0].as_ref().map_or(0, |m| m.host.periods());
    let time = |k: usize| if k >= k_end { settings.duration } else { k as f64 * settings.period };
    let lane_state = |x: &[R; DIM], lane: usize| -> [f64; DIM] { std::array::from_fn(|i| x[i].lane(lane)) };
    let mut alive = slots.len();
    // (every group of a batch with this time grid shares the table)
    let table = table.get_or_init(|| ReferenceTable::new(&sh, k_end, time));
    for k in 0..k_end {
        let t0 = time(k);
        let prev = x;
        let mut row = RowOut::zero();
        let refs = table.period(k, substeps);
        // the reference at t_k for the row (the first step's at its start)
        let r_row = refs[0][0];
        let ok = R::period_fn(&p, &sh, t0, time(k + 1), &mut x, &mut row, refs);
        let logged = k % settings.decimation == 0;
        if !logged && !R::any(R::mask_not(ok)) {
            // nothing to log and every lane goes on: no per-lane work this period
            continue;
        }
        let r = r_row;
        for lane in 0..slots.len() {
            let Some(m) = slots[lane].as_mut() else { continue };
            let xi = lane_state(&prev, lane);
            let log_ok = !logged || R::mask_lane(ok, lane) && {
                // the stack's logged values at (t_k, x_k): q_ref, qd_ref, qdd_ref, q_meas, qd_hat,
                // tau, tau_cmd, v, theta_hat, controller_state (w), adaptation_state (theta^)
                let (tau, v) = ([row.tau[0].lane(lane), row.tau[1].lane(lane)], [row.v[0].lane(lane), row.v[1].lane(lane)]);
                // (written out: a loop over the parts copied each with a call to memcpy)
                let c = [
                    r.0[0], r.0[1], r.1[0], r.1[1], r.2[0], r.2[1], xi[0], xi[1], xi[2], xi[3], tau[0], tau[1], tau[0], tau[1], v[0], v[1], xi[6], xi[7], xi[8], xi[9], xi[4], xi[5],
                    xi[6], xi[7], xi[8], xi[9],
                ];
                let m12 = row.m12.lane(lane);
                let h = [p.theta[0].lane(lane), m12, m12, p.theta[1].lane(lane)];
                m.host.log_row_given(t0, &xi[..dim], &c, &h) || m.host.log_row(t0, &xi[..dim])
            };
            if !R::mask_lane(ok, lane) || !log_ok {
                // the engine redoes this step alone and ends the run as it would alone
                let Some(m) = slots[lane].take() else { continue };
                out.push((m.index, m.host.resume(k, &xi[..dim], w)));
                alive -= 1;
                // the lane now repeats a live lane's run, so it keeps computing ordinary numbers
                if let Some(src) = (0..slots.len()).find(|&j| slots[j].is_some()) {
                    for j in 0..4 {
                        let (a, b, c) = (p.theta[j].lane(src), p.gamma[j].lane(src), p.theta_true[j].lane(src));
                        p.theta[j].set_lane(lane, a);
                        p.gamma[j].set_lane(lane, b);
                        p.theta_true[j].set_lane(lane, c);
                    }
                    for i in 0..2 {
                        let (a, b) = (p.k_v[i].lane(src), p.k_p[i].lane(src));
                        p.k_v[i].set_lane(lane, a);
                        p.k_p[i].set_lane(lane, b);
                    }
                    let (l, bd) = (p.lambda.lane(src), p.bound.lane(src));
                    p.lambda.set_lane(lane, l);
                    p.bound.set_lane(lane, bd);
                    for i in 0..DIM {
                        let v = x[i].lane(src);
                        x[i].set_lane(lane, v);
                    }
                }
            }
        }
        if alive == 0 {
            break;
        }
    }
    for (lane, slot) in slots.into_iter().enumerate() {
        if let Some(m) = slot {
            let xi = lane_state(&x, lane);
            out.push((m.index, m.host.resume(k_end, &xi[..dim], w)));
        }
    }
    out
}

/// The engine's run of scenario `s` hosted for the lanes, or its result when it cannot be (it
/// does not build, or does not start: then it ran alone, as [`run_in_engine`] would).
fn host(s: &Scenario) -> Result<HostedRun, Result<Run, SimError>> {
    let cl = build_loop(s).map_err(Err)?;
    cl.validate().map_err(Err)?;
    let sim = cl.into_simulation().map_err(Err)?;
    HostedRun::new(sim)
}

/// Scenario `s` alone in the lane code on `f64` when it has the lane structure (bit for bit each
/// lane of a batch with it; the engine's run to 1e-12), else `None`.
pub(crate) fn run_alone(s: &Scenario) -> Option<Result<Run, SimError>> {
    let numbers = kco89_numbers(s).filter(|n| n.theta[0] > 0.0)?;
    Some(match host(s) {
        Ok(host) => run_group::<f64>(vec![Member { index: 0, host, numbers }], &OnceLock::new()).pop().map_or_else(|| run_in_engine(s), |(_, r)| r),
        Err(result) => result,
    })
}

/// A unit of a batch's work: a lane group or one run alone.
enum Job {
    /// A KCO89 lane group and its time grid.
    Group(GroupKey, Vec<(usize, Kco89Numbers)>),
    /// A sampled Slotine-Li lane group ([`crate::lanes_slotine_li`]).
    SlotineLi(Vec<usize>),
    Alone(usize),
}

/// Runs every scenario, in lanes where runs share a structure (see the module documentation)
/// and alone otherwise, over all cores; results in input order, each the same as
/// [`crate::run_scenario`] gives (bit for bit in every logged array; within 1e-12 of
/// [`crate::run_in_engine`]'s, see the module documentation), and a report of what shared lanes. A result is `None` only for a run skipped after [`BatchOptions::cancel`] was set.
pub fn run_batch_with(scenarios: &[Scenario], opts: &BatchOptions) -> (Vec<Option<Result<Run, SimError>>>, BatchReport) {
    let isa = match opts.isa {
        Some(i) if i.available() => i,
        Some(_) => Isa::Scalar,
        None => Isa::detect(),
    };
    let w = isa.width();
    // group the lane runs by what they share, in input order within a group
    let mut keyed: Vec<(GroupKey, usize, Kco89Numbers)> = Vec::new();
    let mut jobs: Vec<Job> = Vec::new();
    let mut slotine_li = Vec::new();
    for (i, s) in scenarios.iter().enumerate() {
        match (!opts.no_lanes).then(|| kco89_numbers(s)).flatten() {
            Some(n) => {
                let key = GroupKey {
                    duration: s.duration.to_bits(),
                    period: s.sampling.period.to_bits(),
                    substeps: s.sampling.substeps.unwrap_or(1),
                    decimation: s.output.decimation,
                    monitors: s.output.monitors,
                };
                keyed.push((key, i, n));
            }
            // the sampled Slotine-Li structure on a URDF arm, else alone
            None => match (!opts.no_lanes).then(|| crate::lanes_slotine_li::slotine_li_key(s)).flatten() {
                Some(key) => slotine_li.push((key, i)),
                None => jobs.push(Job::Alone(i)),
            },
        }
    }
    let slotine_li_runs = slotine_li.len();
    for group in crate::lanes_slotine_li::slotine_li_groups(slotine_li, w) {
        jobs.push(Job::SlotineLi(group));
    }
    let slotine_li_groups = jobs.iter().filter(|j| matches!(j, Job::SlotineLi(_))).count();
    keyed.sort_by(|a, b| a.0.cmp(&b.0).then(a.1.cmp(&b.1)));
    let lane_runs = keyed.len() + slotine_li_runs;
    let mut groups = slotine_li_groups;
    let mut start = 0;
    while start < keyed.len() {
        let mut end = start;
        while end < keyed.len() && end - start < w && keyed[end].0 == keyed[start].0 {
            end += 1;
        }
        jobs.push(Job::Group(keyed[start].0, keyed[start..end].iter().map(|(_, i, n)| (*i, *n)).collect()));
        groups += 1;
        start = end;
    }
    // one reference table per time grid, built by the first of its groups to run
    let tables: BTreeMap<(u64, u64, usize), OnceLock<ReferenceTable>> = keyed.iter().map(|(key, ..)| (key.grid(), OnceLock::new())).collect();
    let cancelled = || opts.cancel.is_some_and(|c| c.load(Ordering::Relaxed));
    let finished = |count: usize| {
        if let Some(d) = opts.done {
            d.fetch_add(count, Ordering::Relaxed);
        }
    };
    let results: Vec<Vec<(usize, Result<Run, SimError>)>> = jobs
        .par_iter()
        .map(|job| {
            if cancelled() {
                return Vec::new();
            }
            let out = match job {
                Job::Alone(i) => vec![(*i, run_in_engine(&scenarios[*i]))],
                Job::SlotineLi(list) => crate::lanes_slotine_li::run_slotine_li_group(scenarios, list, isa),
                Job::Group(key, list) => {
                    let table = &tables[&key.grid()];
                    let mut out = Vec::new();
                    let mut members = Vec::with_capacity(list.len());
                    for (i, n) in list {
                        match host(&scenarios[*i]) {
                            // the lane code checks det H > 0 per step and theta1 > 0 here
                            Ok(host) if n.theta[0] > 0.0 && members.first().is_none_or(|m: &Member| m.host.monitors() == host.monitors()) => {
                                members.push(Member { index: *i, host, numbers: *n })
                            }
                            Ok(host) => {
                                let x = host.state().to_vec();
                                out.push((*i, host.resume(0, &x, 1)));
                            }
                            Err(result) => out.push((*i, result)),
                        }
                    }
                    if !members.is_empty() {
                        out.extend(match isa {
                            Isa::Avx512 => run_group::<Lanes<8>>(members, table),
                            Isa::Avx2 => run_group::<Lanes<4>>(members, table),
                            Isa::Scalar => {
                                members.into_iter().flat_map(|m| run_group::<f64>(vec![m], table)).collect()
                            }
                        });
                    }
                    out
                }
            };
            finished(out.len());
            out
        })
        .collect();
    let mut ordered: Vec<Option<Result<Run, SimError>>> = (0..scenarios.len()).map(|_| None).collect();
    for (i, r) in results.into_iter().flatten() {
        ordered[i] = Some(r);
    }
    (ordered, BatchReport { runs: scenarios.len(), lane_runs, groups, isa })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn negative_is_zero_for_non_negative_and_infinite_for_negative_values() {
        for x in [0.0, -0.0, 1e-320, 0.5, 1e300, f64::MAX] {
            assert_eq!(negative(x), 0.0, "{x:e}");
        }
        // as sqrt(det) was, infinite det fails the check too (the lane goes to the engine)
        assert!(negative(f64::INFINITY).is_nan());
        for x in [-5e-324, -1e-310, -1e-300, -0.5, -1e300, f64::NEG_INFINITY] {
            assert_eq!(negative(x), f64::INFINITY, "{x:e}");
        }
        assert!(negative(f64::NAN).is_nan());
        // lane by lane the same
        let l = Lanes::<4>([0.0, -5e-324, 2.0, f64::NAN]);
        let n = negative(l);
        assert_eq!((n.0[0], n.0[1], n.0[2]), (0.0, f64::INFINITY, 0.0));
        assert!(n.0[3].is_nan());
    }

    #[test]
    fn the_reference_table_holds_what_each_step_evaluates() {
        // a grid whose sub-step ends do not all have the next start's bits (0.1 / 3)
        let sh = Shared { trajectory: kco89_reference(), substeps: 3, monitors: false, sum_start: 0.0 };
        let (periods, period, duration) = (40, 0.1, 3.95);
        let time = |k: usize| if k >= periods { duration } else { k as f64 * period };
        let table = ReferenceTable::new(&sh, periods, time);
        assert_eq!(table.steps.len(), periods * 3);
        let bits = |r: &Ref| [r.0, r.1, r.2].concat().iter().map(|v| v.to_bits()).collect::<Vec<_>>();
        for k in 0..periods {
            let (t0, t1) = (time(k), time(k + 1));
            let h = (t1 - t0) / 3.0;
            for (j, entry) in table.period(k, 3).iter().enumerate() {
                let ta = t0 + j as f64 * h;
                let tb = if j == 2 { t1 } else { t0 + (j + 1) as f64 * h };
                let hs = tb - ta;
                for (r, t) in entry.iter().zip([ta, ta + 0.5 * hs, ta + hs]) {
                    assert_eq!(bits(r), bits(&reference(&sh, t)), "period {k}, sub-step {j}, t = {t}");
                }
            }
        }
    }
}
