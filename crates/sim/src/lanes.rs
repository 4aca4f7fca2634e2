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
//! initial state, logs every row from the state at that row and the lane code's outputs there,
//! and finishes the run (metrics, certificate) — see `closed_loop::HostedRun`. A group builds
//! one engine for the runs whose scenarios differ from its first in the gains alone: those are
//! its siblings (`closed_loop::Sibling`), which log into a log of its layout and
//! finish with its info, and get an engine of their own only if they are handed back. The lanes
//! only integrate the state from one period to the next: the engine's quantities (the KCO89
//! signals, the regressor, the torque, the closed-form arm's forward dynamics, the filter and
//! law derivatives, the monitor rates, RK4's stages) in the kernel's own arithmetic, each
//! product-and-sum one fused multiply-add and the regressor's structural zeros left out (about
//! 60 % of the engine's operations). Every operation is correctly rounded and the same for every
//! width, so each lane's state is bit for bit the state of the same run alone in the lane code
//! on `f64` (what [`crate::run_scenario`] runs for this structure; see the bit-identity rules of
//! [`adaptarm_dynamics::real`]), and so is every logged array. Against the engine
//! ([`crate::run_in_engine`]) the operations differ (the fused ones, and `sin`/`cos` of the
//! arm's angle, which are lanes/sin_cos_fused.rs's: [`adaptarm_dynamics::real::sin_cos`]'s
//! reduction and polynomials in fused multiply-adds at a step's start, vectorised, within 1 ulp
//! of the libm's the engine calls, and the angle sum from it at the step's later stages, within
//! 2 ulps), so the two agree to 1e-12 (relative to `max(1, |x|)`) in every
//! logged array of a run that does not diverge, not bit for bit.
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

use std::borrow::Borrow;
use std::collections::BTreeMap;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, OnceLock};

use adaptarm_control::{kco89_reference, GainMatrix, Quintic, Trajectory};
use adaptarm_dynamics::{Lanes, Real};
use rayon::prelude::*;

use crate::closed_loop::{HostedRun, Integrator, Sibling, SiblingGains};
use crate::error::SimError;
use crate::log::Run;
use crate::progress::RunProgress;
use crate::registry::{each, gain_matrix, kco89_lambda, scaled_gain, ControllerKind, IntegratorKind, LawKind, LeakageKind, ModeKind, Parameterisation, PlantEngine, RobotKind, TrajectoryKind, VelocityKind};
use crate::robot::build_robot;
use crate::runner::{build_loop, run_in_engine};
use crate::scenario::Scenario;
use crate::toml_reader::{GainSpec, PerJoint};

mod sin_cos_fused;
use sin_cos_fused::{sin_cos_fused, sin_cos_near};

/// The vector instruction set a lane group runs with.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Isa {
    /// 8 lanes of AVX-512F.
    Avx512,
    /// 4 lanes of AVX2 (with FMA).
    Avx2,
    /// 1 lane: the lane code on plain `f64` (any CPU).
    Scalar,
}

impl Isa {
    /// The best this CPU has (run-time detection).
    pub fn detect() -> Isa {
        #[cfg(target_arch = "x86_64")]
        {
            if Isa::Avx512.available() {
                return Isa::Avx512;
            }
            if Isa::Avx2.available() {
                return Isa::Avx2;
            }
        }
        Isa::Scalar
    }

    /// Whether this CPU can run it (a cached test: the kernels ask once per call).
    #[inline]
    pub fn available(self) -> bool {
        match self {
            Isa::Scalar => true,
            #[cfg(target_arch = "x86_64")]
            Isa::Avx512 => std::is_x86_feature_detected!("avx512f"),
            #[cfg(target_arch = "x86_64")]
            // (the AVX2 kernels use FMA too: every CPU with AVX2 has it, a VM may hide it)
            Isa::Avx2 => std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma"),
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
    /// Lane runs that shared their group's engine (its siblings, see
    /// [`crate::closed_loop::Sibling`]) instead of building one each: runs whose scenarios
    /// differ from the group's first in the gains `controller.kv`, `controller.kp`,
    /// `controller.lambda` and a scalar or diagonal `adaptation.gamma` alone.
    pub siblings: usize,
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
///
/// A run of more than [`TABLE_STEPS`] RK4 steps gets its table in pieces of that many steps as it
/// goes (each group its own, built when it reaches them): the memory of a table stays bounded
/// (2.4 MB) however long the run, and a long run starts at once.
struct ReferenceTable {
    /// The first period it holds.
    first: usize,
    /// `[r(t), r(t + h/2), r(t + h)]` of RK4 step `(k - first) * substeps + j` (period `k`,
    /// sub-step `j`).
    steps: Vec<[Ref; 3]>,
}

/// The most RK4 steps in one [`ReferenceTable`] (144 bytes each).
const TABLE_STEPS: usize = 1 << 14;

impl ReferenceTable {
    /// The table of periods `first..end` of `substeps` RK4 steps each, period `k` from `time(k)`
    /// to `time(k + 1)` (as [`run_group`] steps them). (A step's start that is the last step's
    /// end is evaluated again at the table's first step: the same time, so the same bits.)
    fn new(sh: &Shared, first: usize, end: usize, time: impl Fn(usize) -> f64) -> Self {
        let m = sh.substeps;
        // the steps' starts and sizes a block at a time, then the reference at their middles and
        // ends four steps at a time (`Quintic::evaluate_real` on lanes of times: each lane the
        // bits of the f64 call), and each start from the last end where the times have the same
        // bits (the blocks on the stack: a run's buffers of its own size would be fresh pages
        // every run)
        const BLOCK: usize = 64;
        let mut steps = Vec::with_capacity((end - first) * m);
        let mut cache = RefCache::empty();
        let mut times = (first..end).flat_map(|k| (0..m).map(move |j| (k, j))).map(|(k, j)| substep(time(k), time(k + 1), m, j));
        let mut grid = [(0.0, 0.0); BLOCK];
        let mut ends = [[([0.0; 2], [0.0; 2], [0.0; 2]); 2]; BLOCK];
        loop {
            let mut len = 0;
            for (g, t) in grid.iter_mut().zip(&mut times) {
                *g = t;
                len += 1;
            }
            if len == 0 {
                break;
            }
            references_at(sh, &grid[..len], &mut ends[..len]);
            for (&(ta, hs), &[r2, r1]) in grid[..len].iter().zip(&ends[..len]) {
                let r0 = cache.at(sh, ta);
                cache = RefCache { t: ta + hs, r: r1 };
                steps.push([r0, r2, r1]);
            }
        }
        ReferenceTable { first, steps }
    }

    /// Whether it holds period `k`'s entries.
    fn holds(&self, k: usize, substeps: usize) -> bool {
        k >= self.first && (k - self.first + 1) * substeps <= self.steps.len()
    }

    /// The entries of period `k` (one it holds).
    #[inline(always)]
    fn period(&self, k: usize, substeps: usize) -> &[[Ref; 3]] {
        let i = k - self.first;
        &self.steps[i * substeps..(i + 1) * substeps]
    }
}

/// `[r(ta + hs/2), r(ta + hs)]` of every step `(ta, hs)` of `grid` into `out`: four steps at a
/// time in AVX2 where the CPU has it, else one at a time; the same operations either way, so the
/// same bits as [`reference`] at those times.
fn references_at(sh: &Shared, grid: &[(f64, f64)], out: &mut [[Ref; 2]]) {
    #[cfg(target_arch = "x86_64")]
    {
        if std::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU has AVX2 (checked just above)
            return unsafe { references_at_avx2(sh, grid, out) };
        }
    }
    references_at_lanes::<f64>(sh, grid, out)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn references_at_avx2(sh: &Shared, grid: &[(f64, f64)], out: &mut [[Ref; 2]]) {
    references_at_lanes::<Lanes<4>>(sh, grid, out)
}

/// [`references_at`] `R::LANES` steps at a time (the last ones one at a time).
#[inline(always)]
fn references_at_lanes<R: Real>(sh: &Shared, grid: &[(f64, f64)], out: &mut [[Ref; 2]]) {
    let n = R::LANES;
    let whole = grid.len() / n * n;
    for (g, o) in grid[..whole].chunks_exact(n).zip(out[..whole].chunks_exact_mut(n)) {
        let (mut mid, mut end) = (R::zero(), R::zero());
        for (i, &(ta, hs)) in g.iter().enumerate() {
            mid.set_lane(i, ta + 0.5 * hs);
            end.set_lane(i, ta + hs);
        }
        for (t, which) in [(mid, 0), (end, 1)] {
            let (mut q, mut qd, mut qdd) = ([R::zero(); 2], [R::zero(); 2], [R::zero(); 2]);
            sh.trajectory.evaluate_real(t, &mut q, &mut qd, &mut qdd);
            for (i, oi) in o.iter_mut().enumerate() {
                oi[which] = ([q[0].lane(i), q[1].lane(i)], [qd[0].lane(i), qd[1].lane(i)], [qdd[0].lane(i), qdd[1].lane(i)]);
            }
        }
    }
    for (&(ta, hs), oi) in grid[whole..].iter().zip(&mut out[whole..]) {
        *oi = [reference(sh, ta + 0.5 * hs), reference(sh, ta + hs)];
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

/// `self * a + b` with one rounding (IEEE 754 `fusedMultiplyAdd`), lane by lane: correctly
/// rounded, so the same bits for `f64` and in every lane. For [`Lanes`] it is the vector
/// instruction itself (`_mm512_fmadd_pd`, `_mm256_fmadd_pd`), not a loop over the lanes: with
/// a loop, the workspace's thin LTO let LLVM's SLP vectoriser split the kernel's lanes into
/// 128- and 256-bit pieces (measured 2x slower than the kernel without fused operations).
trait Fused: Real {
    /// Only inside the lane kernel of its instruction set (see [`LaneKernel`]): for `Lanes<8>`
    /// the CPU must have AVX-512F, for `Lanes<4>` AVX2 and FMA.
    fn fma(self, a: Self, b: Self) -> Self;

    /// `(sin x, cos x)` from `(sin r, cos r)` for `x = k pi/2 + r`, where the low two bits of
    /// `y`'s representation are `k mod 4` (see lanes/sin_cos_fused.rs); bit operations and
    /// selects, exact, so the same bits for every width. Only inside the lane kernel of its
    /// instruction set, as [`Fused::fma`].
    fn quadrant(y: Self, s: Self, c: Self) -> (Self, Self);
}

impl Fused for f64 {
    #[inline(always)]
    fn fma(self, a: f64, b: f64) -> f64 {
        // one instruction where compiled with the `fma` feature, else the libm's exact fma
        f64::mul_add(self, a, b)
    }
    #[inline(always)]
    fn quadrant(y: f64, s: f64, c: f64) -> (f64, f64) {
        sin_cos_fused::quadrant_f64(y, s, c)
    }
}

#[cfg(target_arch = "x86_64")]
impl Fused for Lanes<8> {
    #[inline(always)]
    fn fma(self, a: Self, b: Self) -> Self {
        use std::arch::x86_64::{__m512d, _mm512_fmadd_pd};
        // SAFETY: [f64; 8] and __m512d have the same size and every bit pattern is valid for
        // both; the instruction runs only where the CPU has AVX-512F (LaneKernel dispatches
        // Lanes<8> to period_avx512 only then, and never calls the kernel otherwise)
        unsafe {
            let v = |l: Self| std::mem::transmute::<[f64; 8], __m512d>(l.0);
            Lanes::new(std::mem::transmute::<__m512d, [f64; 8]>(_mm512_fmadd_pd(v(self), v(a), v(b))))
        }
    }
    #[inline(always)]
    fn quadrant(y: Self, s: Self, c: Self) -> (Self, Self) {
        // SAFETY: as for `fma` (the kernel of Lanes<8> runs only where the CPU has AVX-512F)
        unsafe { sin_cos_fused::quadrant_avx512(y, s, c) }
    }
}

#[cfg(target_arch = "x86_64")]
impl Fused for Lanes<4> {
    #[inline(always)]
    fn fma(self, a: Self, b: Self) -> Self {
        use std::arch::x86_64::{__m256d, _mm256_fmadd_pd};
        // SAFETY: as for Lanes<8>, with AVX2 and FMA (period_avx2 only)
        unsafe {
            let v = |l: Self| std::mem::transmute::<[f64; 4], __m256d>(l.0);
            Lanes::new(std::mem::transmute::<__m256d, [f64; 4]>(_mm256_fmadd_pd(v(self), v(a), v(b))))
        }
    }
    #[inline(always)]
    fn quadrant(y: Self, s: Self, c: Self) -> (Self, Self) {
        // SAFETY: as for `fma` (the kernel of Lanes<4> runs only where the CPU has AVX2)
        unsafe { sin_cos_fused::quadrant_avx2(y, s, c) }
    }
}

#[cfg(not(target_arch = "x86_64"))]
impl<const N: usize> Fused for Lanes<N>
where
    adaptarm_dynamics::Width<N>: adaptarm_dynamics::LaneWidth,
{
    #[inline(always)]
    fn fma(self, a: Self, b: Self) -> Self {
        Lanes::new(std::array::from_fn(|i| f64::mul_add(self.0[i], a.0[i], b.0[i])))
    }
    #[inline(always)]
    fn quadrant(y: Self, s: Self, c: Self) -> (Self, Self) {
        sin_cos_fused::quadrant_lanes(y, s, c)
    }
}

/// The per-lane numbers the kernel uses, derived once per period from [`Params`].
#[derive(Clone, Copy)]
struct Derived<R: Real> {
    neg_k_v: [R; 2],
    neg_k_p: [R; 2],
    /// `K_v - lambda` (the filter's `-(lambda - K_v)`).
    k_v_minus_lambda: [R; 2],
    neg_lambda: R,
    neg_gamma: [R; 4],
    /// `theta_1 theta_2`, the constant part of `det H`.
    t1t2: R,
}

impl<R: Real> Derived<R> {
    #[inline(always)]
    fn of(p: &Params<R>) -> Self {
        Derived {
            neg_k_v: [-p.k_v[0], -p.k_v[1]],
            neg_k_p: [-p.k_p[0], -p.k_p[1]],
            k_v_minus_lambda: [p.k_v[0] - p.lambda, p.k_v[1] - p.lambda],
            neg_lambda: -p.lambda,
            neg_gamma: [-p.gamma[0], -p.gamma[1], -p.gamma[2], -p.gamma[3]],
            t1t2: p.theta[0] * p.theta[1],
        }
    }
}

/// The loop's right-hand side at `(t, x)` for every lane: the KCO89 signals, the regressor,
/// the torque, the closed-form arm's forward dynamics, the filter and law derivatives and the
/// monitor rates, each product-and-sum one fused multiply-add ([`Fused::fma`]) and the
/// regressor's structural zeros left out: about 60 % of the engine's operations for the same
/// quantities (a lane batch is bound by the throughput of its operations, one run by their
/// chain). `chk` grows where `det H < 0` would make the engine's arm fail; every other failure
/// of the engine's checks (a non-finite input of the controller or the arm) carries a NaN or an
/// infinity into the state at the end of the period (the operations here are additions,
/// multiplications and the divisions by `det H`, finite where the state is), which the
/// period's state check catches.
///
/// # Math
///
/// ```text
/// e = q - q_d,  e' = q' - q'_d,  v = w + e',  f1 = q''_d - K_v e' - K_p e,  f2 = q' - v = q'_d - w
/// Y = [ f1_1  0     c f1_2 - s q'_2 f2_2   s f1_2 + c q'_2 f2_2 ]      (s, c of q_2 - q_1)
///     [ 0     f1_2  c f1_1 + s q'_1 f2_1   s f1_1 - c q'_1 f2_1 ]
/// tau = Y theta^,  H = [t1, m12; m12, t2],  m12 = t3 c + t4 s,  d = t4 c - t3 s
/// q'' = H^-1 (tau - C q'),  C q' = (d q'_2^2, -d q'_1^2)                      (Cramer's rule)
/// w' = -lambda w + (K_v - lambda) e' + K_p e,  theta^' = -Gamma Y^T v
/// m' = (v^T Y (theta^ - theta), v^T v)                                        (the monitors)
/// ```
///
/// Kelly, Carelli & Ortega 1989, eqs. 4.1-4.4 and 4.17 (the case of section 4.4).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn derivative<R: Fused>(p: &Params<R>, g: &Derived<R>, sh: &Shared, r: &Ref, x: &[R; DIM], (s, c): (R, R), dx: &mut [R; DIM], chk: &mut R, row: &mut RowOut<R>) {
    let (q_ref, qd_ref, qdd_ref) = (r.0, r.1, r.2);
    let q = [x[0], x[1]];
    let qd = [x[2], x[3]];
    let w = [x[4], x[5]];
    let th = [x[6], x[7], x[8], x[9]];
    let sig = |i: usize| {
        let e = q[i] - R::splat(q_ref[i]);
        let ed = qd[i] - R::splat(qd_ref[i]);
        let f1 = g.neg_k_p[i].fma(e, g.neg_k_v[i].fma(ed, R::splat(qdd_ref[i])));
        (e, ed, w[i] + ed, f1, R::splat(qd_ref[i]) - w[i])
    };
    let (e0, ed0, v0, f10, f20) = sig(0);
    let (e1, ed1, v1, f11, f21) = sig(1);
    let (e, ed, v, f1, f2) = ([e0, e1], [ed0, ed1], [v0, v1], [f10, f11], [f20, f21]);
    // the regressor's third and fourth columns (the first two are f1 on the diagonal), with
    // (s, c) the sine and cosine of q_2 - q_1
    let u = [qd[0] * f2[0], qd[1] * f2[1]];
    let y2 = [c.fma(f1[1], -(s * u[1])), c.fma(f1[0], s * u[0])];
    let y3 = [s.fma(f1[1], c * u[1]), s.fma(f1[0], -(c * u[0]))];
    // tau = Y theta^ (K_D = 0)
    let tau = [y3[0].fma(th[3], y2[0].fma(th[2], f1[0] * th[0])), y3[1].fma(th[3], y2[1].fma(th[2], f1[1] * th[1]))];
    // the arm
    let [t1, t2, t3, t4] = p.theta;
    let m12 = t3.fma(c, t4 * s);
    let d = t4.fma(c, -(t3 * s));
    let rhs = [(-(d * qd[1])).fma(qd[1], tau[0]), (d * qd[0]).fma(qd[0], tau[1])];
    let det = (-m12).fma(m12, g.t1t2);
    // |det| - det: 0 for finite det >= 0, positive for det < 0, NaN for NaN or +inf (theta1 > 0
    // is checked when the run joins a group; det = 0 makes q'' infinite or NaN, which the state
    // check catches)
    *chk += det.abs() - det;
    *row = RowOut { tau, v, m12 };
    dx[0] = qd[0];
    dx[1] = qd[1];
    dx[2] = t2.fma(rhs[0], -(m12 * rhs[1])) / det;
    dx[3] = t1.fma(rhs[1], -(m12 * rhs[0])) / det;
    dx[4] = g.neg_lambda.fma(w[0], g.k_v_minus_lambda[0].fma(ed[0], p.k_p[0] * e[0]));
    dx[5] = g.neg_lambda.fma(w[1], g.k_v_minus_lambda[1].fma(ed[1], p.k_p[1] * e[1]));
    // Y^T v
    let yv = [f1[0] * v[0], f1[1] * v[1], y2[0].fma(v[0], y2[1] * v[1]), y3[0].fma(v[0], y3[1] * v[1])];
    dx[6] = g.neg_gamma[0] * yv[0];
    dx[7] = g.neg_gamma[1] * yv[1];
    dx[8] = g.neg_gamma[2] * yv[2];
    dx[9] = g.neg_gamma[3] * yv[3];
    if sh.monitors {
        let dt = |j: usize| th[j] - p.theta_true[j];
        dx[10] = dt(3).fma(yv[3], dt(2).fma(yv[2], dt(1).fma(yv[1], dt(0) * yv[0])));
        dx[11] = v[0].fma(v[0], v[1] * v[1]);
    }
}

/// One RK4 step of size `h` (`Rk4::step`'s stages and weights, each update one fused
/// multiply-add); `chk` as in [`derivative`].
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn rk4_step<R: Fused>(p: &Params<R>, g: &Derived<R>, sh: &Shared, h: f64, x: &mut [R; DIM], chk: &mut R, row: &mut RowOut<R>, refs: &[Ref; 3]) {
    let mut scratch = RowOut::zero();
    let (mut k1, mut k2, mut k3, mut k4, mut tmp) = ([R::zero(); DIM], [R::zero(); DIM], [R::zero(); DIM], [R::zero(); DIM], [R::zero(); DIM]);
    let h2 = 0.5 * h;
    // the reference at t, t + h/2 (both middle stages) and t + h, from the table
    let [r0, r2, r1] = refs;
    // sin and cos of the arm's angle: in full at the step's start, and at each later stage from
    // those by the angle sum (the stages' angles differ by a few milliradians)
    let angle = |y: &[R; DIM]| y[1] - y[0];
    let a1 = angle(x);
    let sc1 = sin_cos_fused(a1);
    derivative(p, g, sh, r0, x, sc1, &mut k1, chk, row);
    let (h2r, hr) = (R::splat(h2), R::splat(h));
    each_state!(i => { tmp[i] = h2r.fma(k1[i], x[i]); });
    derivative(p, g, sh, r2, &tmp, sin_cos_near(a1, sc1, angle(&tmp)), &mut k2, chk, &mut scratch);
    each_state!(i => { tmp[i] = h2r.fma(k2[i], x[i]); });
    derivative(p, g, sh, r2, &tmp, sin_cos_near(a1, sc1, angle(&tmp)), &mut k3, chk, &mut scratch);
    each_state!(i => { tmp[i] = hr.fma(k3[i], x[i]); });
    // the weights' sum of the first three stages before the fourth, `2 (k2 + k3) + k1` (the
    // same operations as after it), so that k1, k2 and k3 end here: fewer values live across
    // the last stage
    let two = R::splat(2.0);
    each_state!(i => { k1[i] = two.fma(k2[i] + k3[i], k1[i]); });
    derivative(p, g, sh, r1, &tmp, sin_cos_near(a1, sc1, angle(&tmp)), &mut k4, chk, &mut scratch);
    let h6 = R::splat(h / 6.0);
    // (without monitors m stays 0: its derivative is never written)
    each_state!(i => { x[i] = h6.fma(k1[i] + k4[i], x[i]); });
}

/// One control period from `t0` to `t1` (the engine's `advance` with RK4 sub-steps), from the
/// state `x_start` to `x_end` (two buffers, so that the caller keeps the state at the period's
/// start for its row and a hand-back without copying it: a copy of the 12 vectors per period
/// was a call to `memcpy`, 6 % of a batch); the lanes that passed every check and end finite and
/// inside the bound.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn period<R: Fused>(p: &Params<R>, sh: &Shared, t0: f64, t1: f64, x_start: &[R; DIM], x_end: &mut [R; DIM], row: &mut RowOut<R>, refs: &[[Ref; 3]]) -> R::Mask {
    let mut x = *x_start;
    let x = &mut x;
    let mut scratch = RowOut::zero();
    let g = Derived::of(p);
    let m = sh.substeps;
    let mut chk = R::zero();
    for j in 0..m {
        let (_, h) = substep(t0, t1, m, j);
        rk4_step(p, &g, sh, h, x, &mut chk, if j == 0 { &mut *row } else { &mut scratch }, &refs[j]);
    }
    // the engine's state check: every entry finite (their sum is finite only then, or infinite
    // where finite entries near f64::MAX overflow it: such a lane goes to the engine, which
    // redoes the step as alone would), max |q_i|, |q'_i| <= bound (NaN compares false and is
    // caught by the first), and chk = 0 (no stage with det H < 0; NaN is not 0)
    let sum = ((x[0] + x[1]) + (x[2] + x[3])) + ((x[4] + x[5]) + (x[6] + x[7])) + ((x[8] + x[9]) + (x[10] + x[11]));
    let outside = R::mask_or(R::mask_or(x[0].abs().gt(p.bound), x[1].abs().gt(p.bound)), R::mask_or(x[2].abs().gt(p.bound), x[3].abs().gt(p.bound)));
    each_state!(i => { x_end[i] = x[i]; });
    R::mask_and(R::mask_and(sum.is_finite(), chk.eq_mask(R::zero())), R::mask_not(outside))
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
#[allow(clippy::too_many_arguments)]
fn period_avx512(p: &Params<Lanes<8>>, sh: &Shared, t0: f64, t1: f64, x_start: &[Lanes<8>; DIM], x_end: &mut [Lanes<8>; DIM], row: &mut RowOut<Lanes<8>>, refs: &[[Ref; 3]]) -> <Lanes<8> as Real>::Mask {
    period(p, sh, t0, t1, x_start, x_end, row, refs)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
#[allow(clippy::too_many_arguments)]
fn period_avx2(p: &Params<Lanes<4>>, sh: &Shared, t0: f64, t1: f64, x_start: &[Lanes<4>; DIM], x_end: &mut [Lanes<4>; DIM], row: &mut RowOut<Lanes<4>>, refs: &[[Ref; 3]]) -> <Lanes<4> as Real>::Mask {
    period(p, sh, t0, t1, x_start, x_end, row, refs)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "fma")]
#[allow(clippy::too_many_arguments)]
fn period_fma(p: &Params<f64>, sh: &Shared, t0: f64, t1: f64, x_start: &[f64; DIM], x_end: &mut [f64; DIM], row: &mut RowOut<f64>, refs: &[[Ref; 3]]) -> bool {
    period(p, sh, t0, t1, x_start, x_end, row, refs)
}

/// The outputs at `(t, x)` (reference `r`) and the derivative there: the first stage of a
/// period ([`derivative`]), for a run's last row.
#[inline(always)]
fn outputs<R: Fused>(p: &Params<R>, sh: &Shared, r: &Ref, x: &[R; DIM], dx: &mut [R; DIM], chk: &mut R, row: &mut RowOut<R>) {
    derivative(p, &Derived::of(p), sh, r, x, sin_cos_fused(x[1] - x[0]), dx, chk, row);
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
fn outputs_avx512(p: &Params<Lanes<8>>, sh: &Shared, r: &Ref, x: &[Lanes<8>; DIM], dx: &mut [Lanes<8>; DIM], chk: &mut Lanes<8>, row: &mut RowOut<Lanes<8>>) {
    outputs(p, sh, r, x, dx, chk, row)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn outputs_avx2(p: &Params<Lanes<4>>, sh: &Shared, r: &Ref, x: &[Lanes<4>; DIM], dx: &mut [Lanes<4>; DIM], chk: &mut Lanes<4>, row: &mut RowOut<Lanes<4>>) {
    outputs(p, sh, r, x, dx, chk, row)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "fma")]
fn outputs_fma(p: &Params<f64>, sh: &Shared, r: &Ref, x: &[f64; DIM], dx: &mut [f64; DIM], chk: &mut f64, row: &mut RowOut<f64>) {
    outputs(p, sh, r, x, dx, chk, row)
}

/// A lane width's kernels (the dispatch targets): a period, and the outputs at a step.
trait LaneKernel: Fused {
    #[allow(clippy::too_many_arguments)]
    fn period_fn(p: &Params<Self>, sh: &Shared, t0: f64, t1: f64, x_start: &[Self; DIM], x_end: &mut [Self; DIM], row: &mut RowOut<Self>, refs: &[[Ref; 3]]) -> Self::Mask;
    /// [`outputs`] with the instructions of [`LaneKernel::period_fn`] (the same bits); without
    /// them, `chk` is set to 1 in every lane (the runs go to the engine, as after a failed period).
    fn outputs_fn(p: &Params<Self>, sh: &Shared, r: &Ref, x: &[Self; DIM], dx: &mut [Self; DIM], chk: &mut Self, row: &mut RowOut<Self>);
}

impl LaneKernel for Lanes<8> {
    #[allow(clippy::too_many_arguments)]
    fn period_fn(p: &Params<Self>, sh: &Shared, t0: f64, t1: f64, x_start: &[Self; DIM], x_end: &mut [Self; DIM], row: &mut RowOut<Self>, refs: &[[Ref; 3]]) -> Self::Mask {
        #[cfg(target_arch = "x86_64")]
        {
            if Isa::Avx512.available() {
                // SAFETY: the CPU has AVX-512F (checked just above)
                return unsafe { period_avx512(p, sh, t0, t1, x_start, x_end, row, refs) };
            }
        }
        // without the instruction set (run_batch_with never asks for it then): every lane
        // fails the period, so every run goes on in the engine
        *x_end = *x_start;
        <Lanes<8> as Real>::mask_from_fn(|_| false)
    }

    fn outputs_fn(p: &Params<Self>, sh: &Shared, r: &Ref, x: &[Self; DIM], dx: &mut [Self; DIM], chk: &mut Self, row: &mut RowOut<Self>) {
        #[cfg(target_arch = "x86_64")]
        {
            if Isa::Avx512.available() {
                // SAFETY: the CPU has AVX-512F (checked just above)
                return unsafe { outputs_avx512(p, sh, r, x, dx, chk, row) };
            }
        }
        *chk = Self::splat(1.0);
    }
}

impl LaneKernel for Lanes<4> {
    #[allow(clippy::too_many_arguments)]
    fn period_fn(p: &Params<Self>, sh: &Shared, t0: f64, t1: f64, x_start: &[Self; DIM], x_end: &mut [Self; DIM], row: &mut RowOut<Self>, refs: &[[Ref; 3]]) -> Self::Mask {
        #[cfg(target_arch = "x86_64")]
        {
            if Isa::Avx2.available() {
                // SAFETY: the CPU has AVX2 and FMA (checked just above)
                return unsafe { period_avx2(p, sh, t0, t1, x_start, x_end, row, refs) };
            }
        }
        // as for Lanes<8>
        *x_end = *x_start;
        <Lanes<4> as Real>::mask_from_fn(|_| false)
    }

    fn outputs_fn(p: &Params<Self>, sh: &Shared, r: &Ref, x: &[Self; DIM], dx: &mut [Self; DIM], chk: &mut Self, row: &mut RowOut<Self>) {
        #[cfg(target_arch = "x86_64")]
        {
            if Isa::Avx2.available() {
                // SAFETY: the CPU has AVX2 and FMA (checked just above)
                return unsafe { outputs_avx2(p, sh, r, x, dx, chk, row) };
            }
        }
        *chk = Self::splat(1.0);
    }
}

impl LaneKernel for f64 {
    #[allow(clippy::too_many_arguments)]
    fn period_fn(p: &Params<Self>, sh: &Shared, t0: f64, t1: f64, x_start: &[Self; DIM], x_end: &mut [Self; DIM], row: &mut RowOut<Self>, refs: &[[Ref; 3]]) -> bool {
        #[cfg(target_arch = "x86_64")]
        {
            if std::is_x86_feature_detected!("fma") {
                // SAFETY: the CPU has FMA (checked just above)
                return unsafe { period_fma(p, sh, t0, t1, x_start, x_end, row, refs) };
            }
        }
        // without the instruction, f64::mul_add is the libm's exact fma: the same bits, slower
        period(p, sh, t0, t1, x_start, x_end, row, refs)
    }

    fn outputs_fn(p: &Params<Self>, sh: &Shared, r: &Ref, x: &[Self; DIM], dx: &mut [Self; DIM], chk: &mut Self, row: &mut RowOut<Self>) {
        #[cfg(target_arch = "x86_64")]
        {
            if std::is_x86_feature_detected!("fma") {
                // SAFETY: the CPU has FMA (checked just above)
                return unsafe { outputs_fma(p, sh, r, x, dx, chk, row) };
            }
        }
        outputs(p, sh, r, x, dx, chk, row)
    }
}

/// A run in a lane: its position in the batch, its scenario, its numbers, and its engine or,
/// for a sibling of its group's first run, none yet.
struct Member<'a> {
    index: usize,
    scenario: &'a Scenario,
    run: Hosted,
    numbers: Kco89Numbers,
}

/// A lane run: hosted by an engine of its own, or a [`Sibling`] of its group's first run (each
/// boxed: a group's slots move them around, and both are large). Shared by the KCO89 groups and
/// the sampled Slotine-Li ones ([`crate::lanes_slotine_li`]), which log and hand back each in
/// their own way.
pub(crate) enum Hosted {
    Engine(Box<HostedRun>),
    Sibling(Box<Sibling>),
}

impl Hosted {
    /// The run's settings (a sibling's are its template's).
    pub(crate) fn settings(&self) -> &crate::closed_loop::Settings {
        match self {
            Hosted::Engine(h) => h.settings(),
            Hosted::Sibling(s) => s.settings(),
        }
    }

    /// The integrated state at the start.
    pub(crate) fn state(&self) -> &[f64] {
        match self {
            Hosted::Engine(h) => h.state(),
            Hosted::Sibling(s) => s.state(),
        }
    }

    /// The true parameters the monitors compare `theta^` with.
    pub(crate) fn theta_true(&self) -> Option<&[f64]> {
        match self {
            Hosted::Engine(h) => h.theta_true(),
            Hosted::Sibling(s) => s.theta_true(),
        }
    }

    /// Finishes the run at its last step `k_end` with the state `x` there, every row logged
    /// (see [`HostedRun::complete`]).
    pub(crate) fn complete(self, k_end: usize, x: &[f64], lanes: usize) -> Run {
        match self {
            Hosted::Engine(h) => (*h).complete(k_end, x, lanes),
            Hosted::Sibling(s) => (*s).complete(k_end, lanes),
        }
    }
}

impl Member<'_> {
    fn progress(&self) -> Option<&Arc<RunProgress>> {
        match &self.run {
            Hosted::Engine(h) => h.progress(),
            Hosted::Sibling(_) => None,
        }
    }

    /// Logs the row of time `t` from the state `x`, the controller's logged values `c` and the
    /// plant's mass matrix `h` (see [`HostedRun::log_row_given`]); `false` when the engine cannot
    /// evaluate its own outputs there (then resume at this step).
    fn log_row(&mut self, t: f64, x: &[f64], c: &[f64], h: &[f64]) -> bool {
        match &mut self.run {
            Hosted::Engine(host) => host.log_row_given(t, x, c, h) || host.log_row(t, x),
            Hosted::Sibling(s) => {
                s.log_row_given(t, x, c, h);
                true
            }
        }
    }

    /// Hands the run to an engine at step `k` with the state `x` there (see
    /// [`HostedRun::resume`]); a sibling gets an engine of its own, built from its scenario,
    /// which adopts its rows.
    fn resume(self, k: usize, x: &[f64], lanes: usize) -> Result<Run, SimError> {
        match self.run {
            Hosted::Engine(h) => (*h).resume(k, x, lanes),
            Hosted::Sibling(s) => match host(self.scenario, None) {
                Ok(mut h) => {
                    h.adopt(*s);
                    h.resume(k, x, lanes)
                }
                Err(result) => result,
            },
        }
    }
}

/// `s` with the numbers a sibling may have of its own (`controller.kv`, `controller.kp`,
/// `controller.lambda`, `adaptation.gamma`) set to zeros of the same shape: two scenarios with
/// equal blanks differ in those numbers alone.
fn blank_numbers(s: &Scenario) -> Scenario {
    let mut b = s.clone();
    b.controller.kv = zero_per_joint(&s.controller.kv);
    b.controller.kp = zero_per_joint(&s.controller.kp);
    b.controller.lambda = zero_per_joint(&s.controller.lambda);
    b.adaptation.gamma = zero_gain(&s.adaptation.gamma);
    b
}

/// A per-joint value as zeros of the same shape (one number, or a list of the same length): what
/// a sibling's own numbers are compared as ([`blank_numbers`],
/// `lanes_slotine_li::same_but_numbers`).
pub(crate) fn zero_per_joint(p: &Option<PerJoint>) -> Option<PerJoint> {
    p.as_ref().map(|p| match p {
        PerJoint::One(_) => PerJoint::One(0.0),
        PerJoint::Each(v) => PerJoint::Each(vec![0.0; v.len()]),
    })
}

/// A gain as zeros of the same shape (scalar, diagonal or full), as [`zero_per_joint`].
pub(crate) fn zero_gain(g: &Option<GainSpec>) -> Option<GainSpec> {
    g.as_ref().map(|g| match g {
        GainSpec::Scalar(_) => GainSpec::Scalar(0.0),
        GainSpec::Diagonal(d) => GainSpec::Diagonal(vec![0.0; d.len()]),
        GainSpec::Full(m) => GainSpec::Full(m.iter().map(|r| vec![0.0; r.len()]).collect()),
    })
}

/// A sibling's own gains for its monitors, as `build_loop` makes them: `Gamma^-1` of a scalar or
/// diagonal `Gamma` (`1 / gamma_i` on the diagonal) and the KCO89 filter pole.
fn sibling_gains(n: &Kco89Numbers) -> SiblingGains {
    let mut gain_inverse = vec![0.0; 16];
    for (i, g) in n.gamma.iter().enumerate() {
        gain_inverse[i * 4 + i] = 1.0 / g;
    }
    SiblingGains { gain_inverse, strict: crate::passivity::StrictPassivity::FilterPole { lambda: n.lambda } }
}

/// Whether the numbers are ones every controller and law of the structure accepts (finite and
/// positive), so that a sibling with them builds wherever its template did.
fn accepted(n: &Kco89Numbers) -> bool {
    n.k_v.iter().chain(&n.k_p).chain(&n.gamma).chain([&n.lambda]).all(|x| x.is_finite() && *x > 0.0)
}

/// Steps the members (at most `R::LANES`, sharing a [`GroupKey`]) in lanes to the end; each
/// result with its position in the batch.
fn run_group<R: LaneKernel>(members: Vec<Member>, table: &OnceLock<ReferenceTable>) -> Vec<(usize, Result<Run, SimError>)> {
    let w = R::LANES;
    debug_assert!(!members.is_empty() && members.len() <= w);
    let settings = members[0].run.settings().clone();
    let monitors = match &members[0].run {
        Hosted::Engine(h) => h.monitors(),
        Hosted::Sibling(_) => false,
    };
    let dim = if monitors { DIM } else { DIM - 2 };
    let substeps = match settings.integrator {
        Integrator::Rk4 { substeps } => substeps,
        Integrator::Dop853 { .. } => 1,
    };
    let sh = Shared { trajectory: kco89_reference(), substeps, monitors };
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
            p.theta_true[j].set_lane(lane, m.run.theta_true().map_or(0.0, |t| t[j]));
        }
        for i in 0..2 {
            p.k_v[i].set_lane(lane, n.k_v[i]);
            p.k_p[i].set_lane(lane, n.k_p[i]);
        }
        p.lambda.set_lane(lane, n.lambda);
        p.bound.set_lane(lane, m.run.settings().divergence_bound);
        for (i, xi) in m.run.state().iter().enumerate() {
            x[i].set_lane(lane, *xi);
        }
    };
    for lane in 0..w {
        load(&mut p, &mut x, lane, &members[lane.min(members.len() - 1)]);
    }
    let mut slots: Vec<Option<Member>> = members.into_iter().map(Some).collect();
    let mut out = Vec::with_capacity(slots.len());
    let k_end = HostedRun::periods_of(&settings);
    let time = |k: usize| if k >= k_end { settings.duration } else { k as f64 * settings.period };
    let lane_state = |x: &[R; DIM], lane: usize| -> [f64; DIM] { std::array::from_fn(|i| x[i].lane(lane)) };
    // (every group of a batch with this time grid shares the table of a run of up to
    // TABLE_STEPS steps; a longer run's group builds its own in pieces as it goes)
    let shared = (k_end * substeps <= TABLE_STEPS).then(|| table.get_or_init(|| ReferenceTable::new(&sh, 0, k_end, time)));
    let piece = (TABLE_STEPS / substeps).max(1);
    let mut own: Option<ReferenceTable> = None;
    // the runs with a progress reporter (a single run with a progress bar): each control step
    // reported and a cancel request checked before it, as in the engine's loop
    let watched: Vec<(usize, Arc<RunProgress>)> = slots.iter().enumerate().filter_map(|(lane, m)| Some((lane, m.as_ref()?.progress()?.clone()))).collect();
    for (_, pr) in &watched {
        pr.start(k_end);
    }
    // the state of every lane at the current period's start (`states[cur]`) and the one the
    // period makes (`states[1 - cur]`): the period reads one and writes the other, and they swap
    // roles, so the state at a period's start stays for its row and a hand-back without a copy;
    // and the lane code's outputs there
    let (mut states, mut cur, mut row) = ([x, x], 0, RowOut::zero());
    for k in 0..k_end {
        for (lane, pr) in &watched {
            if slots[*lane].is_none() {
                continue;
            }
            pr.set(k);
            if pr.is_cancelled() {
                // the engine stops it at this step as it would alone
                let xi = lane_state(&states[cur], *lane);
                out.extend(hand_back(&mut slots, &mut p, &mut states[cur], *lane, k, &xi[..dim], w));
            }
        }
        if slots.iter().all(Option::is_none) {
            break;
        }
        let t0 = time(k);
        let table = match shared {
            Some(t) => t,
            None => {
                if !own.as_ref().is_some_and(|t| t.holds(k, substeps)) {
                    own = None;
                }
                &*own.get_or_insert_with(|| ReferenceTable::new(&sh, k, (k + piece).min(k_end), time))
            }
        };
        let refs = table.period(k, substeps);
        // the reference at t_k for the row (the first step's at its start)
        let r_row = refs[0][0];
        let [a, b] = &mut states;
        let (start, end) = if cur == 0 { (&*a, b) } else { (&*b, a) };
        let ok = R::period_fn(&p, &sh, t0, time(k + 1), start, end, &mut row, refs);
        cur = 1 - cur;
        let logged = k % settings.decimation == 0;
        if !logged && !R::any(R::mask_not(ok)) {
            // nothing to log and every lane goes on: no per-lane work this period
            continue;
        }
        for lane in 0..slots.len() {
            let Some(m) = slots[lane].as_mut() else { continue };
            let xi = lane_state(&states[1 - cur], lane);
            let log_ok = !logged || R::mask_lane(ok, lane) && log_lane_row(m, t0, &xi[..dim], &row, &r_row, &p, lane);
            if !R::mask_lane(ok, lane) || !log_ok {
                // the engine redoes this step alone and ends the run as it would alone
                out.extend(hand_back(&mut slots, &mut p, &mut states[cur], lane, k, &xi[..dim], w));
            }
        }
        if slots.iter().all(Option::is_none) {
            break;
        }
    }
    let x = &mut states[cur];
    // the last step: its row from the outputs at (t_end, x_end) in the lane code, as every row
    // before it, and the run finished without the engine's loop (a lane whose outputs there
    // fail a check, or whose run is cancelled there, goes to the engine, which does that step as
    // alone)
    for (lane, pr) in &watched {
        if slots[*lane].is_some() {
            pr.set(k_end);
            if pr.is_cancelled() {
                let xi = lane_state(x, *lane);
                out.extend(hand_back(&mut slots, &mut p, x, *lane, k_end, &xi[..dim], w));
            }
        }
    }
    if slots.iter().any(Option::is_some) {
        let t_end = time(k_end);
        let r_end = reference(&sh, t_end);
        let (mut dx, mut chk, mut row) = ([R::zero(); DIM], R::zero(), RowOut::zero());
        R::outputs_fn(&p, &sh, &r_end, x, &mut dx, &mut chk, &mut row);
        for (lane, slot) in slots.into_iter().enumerate() {
            let Some(mut m) = slot else { continue };
            let xi = lane_state(x, lane);
            let finite = row.tau.iter().chain(&row.v).chain([&row.m12]).chain(&dx).all(|v| v.lane(lane).is_finite());
            if chk.lane(lane) == 0.0 && finite && log_lane_row(&mut m, t_end, &xi[..dim], &row, &r_end, &p, lane) {
                out.push((m.index, Ok(m.run.complete(k_end, &xi[..dim], w))));
            } else {
                out.push((m.index, m.resume(k_end, &xi[..dim], w)));
            }
        }
    }
    out
}

/// Logs the row of time `t` of the run in `lane` from its state `xi` at `t` and the lane code's
/// outputs there (`row`, the reference `r`); `false` when the engine cannot evaluate its own
/// outputs there (then hand the run back at this step).
#[allow(clippy::too_many_arguments)]
fn log_lane_row<R: Real>(m: &mut Member, t: f64, xi: &[f64], row: &RowOut<R>, r: &Ref, p: &Params<R>, lane: usize) -> bool {
    // the stack's logged values at (t_k, x_k): q_ref, qd_ref, qdd_ref, q_meas, qd_hat, tau,
    // tau_cmd, v, theta_hat, controller_state (w), adaptation_state (theta^)
    let (tau, v) = ([row.tau[0].lane(lane), row.tau[1].lane(lane)], [row.v[0].lane(lane), row.v[1].lane(lane)]);
    // (written out: a loop over the parts copied each with a call to memcpy)
    let c = [
        r.0[0], r.0[1], r.1[0], r.1[1], r.2[0], r.2[1], xi[0], xi[1], xi[2], xi[3], tau[0], tau[1], tau[0], tau[1], v[0], v[1], xi[6], xi[7], xi[8], xi[9], xi[4], xi[5], xi[6], xi[7],
        xi[8], xi[9],
    ];
    let m12 = row.m12.lane(lane);
    let h = [p.theta[0].lane(lane), m12, m12, p.theta[1].lane(lane)];
    m.log_row(t, xi, &c, &h)
}

/// Hands the run in `lane` back to the engine at step `k`, with its state `xi` at that step's
/// start (the engine redoes the step alone, or stops the run there, as it would alone): its
/// result with its position in the batch, `None` when the lane holds no run. The freed lane then
/// repeats a live lane's run (numbers and state), so that it keeps computing ordinary numbers.
fn hand_back<R: Real>(slots: &mut [Option<Member>], p: &mut Params<R>, x: &mut [R; DIM], lane: usize, k: usize, xi: &[f64], w: usize) -> Option<(usize, Result<Run, SimError>)> {
    let m = slots[lane].take()?;
    let result = (m.index, m.resume(k, xi, w));
    let Some(src) = (0..slots.len()).find(|&j| slots[j].is_some()) else { return Some(result) };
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
    for xj in x.iter_mut() {
        let v = xj.lane(src);
        xj.set_lane(lane, v);
    }
    Some(result)
}

/// The engine's run of scenario `s` hosted for the lanes, or its result when it cannot be (it
/// does not build, or does not start: then it ran alone, as [`run_in_engine`] would).
fn host(s: &Scenario, progress: Option<Arc<RunProgress>>) -> Result<HostedRun, Result<Run, SimError>> {
    let mut cl = build_loop(s).map_err(Err)?;
    cl.progress = progress;
    cl.validate().map_err(Err)?;
    let sim = cl.into_simulation().map_err(Err)?;
    HostedRun::new(sim)
}

/// Scenario `s` alone in the lane code on `f64` when it has the lane structure (bit for bit each
/// lane of a batch with it; the engine's run to 1e-12), else `None`; with `progress`, each
/// control step is reported into it and a cancel request stops the run as the engine does.
pub(crate) fn run_alone(s: &Scenario, progress: Option<Arc<RunProgress>>) -> Option<Result<Run, SimError>> {
    let numbers = kco89_numbers(s).filter(|n| n.theta[0] > 0.0)?;
    Some(match host(s, progress) {
        Ok(host) => run_group::<f64>(vec![Member { index: 0, scenario: s, run: Hosted::Engine(Box::new(host)), numbers }], &OnceLock::new()).pop().map_or_else(|| run_in_engine(s), |(_, r)| r),
        Err(result) => result,
    })
}

/// A unit of a batch's work: a lane group or one run alone.
enum Job {
    /// A KCO89 lane group and its time grid.
    Group(GroupKey, Vec<(usize, Kco89Numbers)>),
    /// Sampled Slotine-Li lane groups of one key, stepped in turn ([`crate::lanes_slotine_li`]).
    SlotineLi(Vec<Vec<usize>>),
    Alone(usize),
}

impl Job {
    /// The positions in the batch of the job's runs.
    fn runs(&self) -> Vec<usize> {
        match self {
            Job::Group(_, list) => list.iter().map(|(i, _)| *i).collect(),
            Job::SlotineLi(groups) => groups.iter().flatten().copied().collect(),
            Job::Alone(i) => vec![*i],
        }
    }
}

/// Run `i` of a batch alone in the engine, a panic in it (a bug) caught as its
/// [`SimError::Internal`].
fn run_alone_caught(s: &Scenario, i: usize) -> Result<Run, SimError> {
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        #[cfg(test)]
        test_panic(s, "alone");
        run_in_engine(s)
    }))
    .unwrap_or_else(|p| Err(SimError::Internal { what: format!("run {i} of the batch"), message: crate::error::panic_message(p.as_ref()).unwrap_or_else(|| "unknown panic".into()) }))
}

/// Test only: panics where a run's name asks for it (`"panic in lanes"`, `"panic alone"`), so
/// that the tests can check what a bug's panic costs a batch.
#[cfg(test)]
fn test_panic(s: &Scenario, place: &str) {
    if s.name.contains(&format!("panic {place}")) {
        panic!("a test panic {place}");
    }
}

/// The order a batch's threads take its jobs in: largest first, so that the last jobs to start
/// are the smallest and a core finishing early waits little for the others. Runs alone come
/// first (their cost is not known before they run); lane jobs follow by runs times control
/// steps, descending, ties in the order made.
fn job_order(jobs: &[Job], scenarios: &[&Scenario]) -> Vec<usize> {
    let steps = |i: usize| scenarios[i].duration / scenarios[i].sampling.period;
    let cost = |job: &Job| -> f64 {
        match job {
            Job::Alone(_) => f64::INFINITY,
            Job::Group(_, list) => list.iter().map(|(i, _)| steps(*i)).sum(),
            Job::SlotineLi(groups) => groups.iter().flatten().map(|&i| steps(i)).sum(),
        }
    };
    let mut order: Vec<(f64, usize)> = jobs.iter().enumerate().map(|(j, job)| (cost(job), j)).collect();
    order.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
    order.into_iter().map(|(_, j)| j).collect()
}

/// Runs every scenario, in lanes where runs share a structure (see the module documentation)
/// and alone otherwise, over all cores; results in input order, each the same as
/// [`crate::run_scenario`] gives (bit for bit in every logged array; within 1e-12 of
/// [`crate::run_in_engine`]'s, see the module documentation), and a report of what shared lanes. A result is `None` only for a run skipped after [`BatchOptions::cancel`] was set.
pub fn run_batch_with(scenarios: &[Scenario], opts: &BatchOptions) -> (Vec<Option<Result<Run, SimError>>>, BatchReport) {
    run_batch_map(scenarios, opts, |_, r| r)
}

/// [`run_batch_with`], each result passed through `f` (with its position in the batch) on the
/// thread that made it, as soon as its job ends: what a caller makes of each run (Python's
/// `simulate_batch`, its runs' Python-side form) is made over the batch's cores, and only the
/// made values are put in input order (a batch's `Run`s, about 1.8 KB each, were moved into
/// order on one thread while the other cores waited).
///
/// The scenarios may be owned or shared (`Arc<Scenario>`: Python's batch, whose runs keep their
/// scenario without a copy).
pub fn run_batch_map<S: Borrow<Scenario> + Sync, T: Send>(scenarios: &[S], opts: &BatchOptions, f: impl Fn(usize, Result<Run, SimError>) -> T + Sync) -> (Vec<Option<T>>, BatchReport) {
    let refs: Vec<&Scenario> = scenarios.iter().map(Borrow::borrow).collect();
    run_batch_refs(&refs, opts, f)
}

/// [`run_batch_map`] of the scenarios `scenarios` refer to.
fn run_batch_refs<T: Send>(scenarios: &[&Scenario], opts: &BatchOptions, f: impl Fn(usize, Result<Run, SimError>) -> T + Sync) -> (Vec<Option<T>>, BatchReport) {
    let isa = match opts.isa {
        Some(i) if i.available() => i,
        Some(_) => Isa::Scalar,
        None => Isa::detect(),
    };
    let w = isa.width();
    // which structure each run has, over all cores (it builds each KCO89 run's arm: on one
    // thread, this pass was a serial part of a batch of short runs)
    enum Class {
        Kco89(GroupKey, Kco89Numbers),
        SlotineLi(Vec<u8>),
        Alone,
    }
    let classify = |s: &&Scenario| {
        if opts.no_lanes {
            return Class::Alone;
        }
        if let Some(n) = kco89_numbers(s) {
            let key = GroupKey {
                duration: s.duration.to_bits(),
                period: s.sampling.period.to_bits(),
                substeps: s.sampling.substeps.unwrap_or(1),
                decimation: s.output.decimation,
                monitors: s.output.monitors,
            };
            return Class::Kco89(key, n);
        }
        // the sampled Slotine-Li structure on a URDF arm, else alone
        crate::lanes_slotine_li::slotine_li_key(s).map_or(Class::Alone, Class::SlotineLi)
    };
    // (a batch of one stays on the calling thread: handing it to the pool and back was about a
    // tenth of one KCO89 run's 0.5 ms, and more when the pool's threads slept)
    let classes: Vec<Class> = if scenarios.len() < 2 { scenarios.iter().map(classify).collect() } else { scenarios.par_iter().map(classify).collect() };
    // group the lane runs by what they share, in input order within a group
    let mut keyed: Vec<(GroupKey, usize, Kco89Numbers)> = Vec::new();
    let mut jobs: Vec<Job> = Vec::new();
    let mut slotine_li = Vec::new();
    for (i, class) in classes.into_iter().enumerate() {
        match class {
            Class::Kco89(key, n) => keyed.push((key, i, n)),
            Class::SlotineLi(key) => slotine_li.push((key, i)),
            Class::Alone => jobs.push(Job::Alone(i)),
        }
    }
    let slotine_li_runs = slotine_li.len();
    let mut slotine_li_groups = 0;
    for groups in crate::lanes_slotine_li::slotine_li_jobs(slotine_li, w, rayon::current_num_threads()) {
        slotine_li_groups += groups.len();
        jobs.push(Job::SlotineLi(groups));
    }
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
    // the jobs largest first, taken from one queue by every thread in turn
    let order = job_order(&jobs, scenarios);
    let next = AtomicUsize::new(0);
    let siblings = AtomicUsize::new(0);
    let arms = crate::lanes_slotine_li::ArmsMemo::default();
    let run_job = |job: &Job| -> Vec<(usize, Result<Run, SimError>)> {
        #[cfg(test)]
        for i in job.runs() {
            test_panic(&scenarios[i], "in lanes");
        }
        let out = match job {
            Job::Alone(i) => vec![(*i, run_alone_caught(&scenarios[*i], *i))],
            Job::SlotineLi(groups) => crate::lanes_slotine_li::run_slotine_li_job(scenarios, groups, isa, &arms, &siblings),
            Job::Group(key, list) => {
                let table = &tables[&key.grid()];
                let mut out = Vec::new();
                let mut members: Vec<Member> = Vec::with_capacity(list.len());
                // the group's first engine, and its scenario without the numbers: a later run
                // whose scenario differs from it in those numbers alone is its sibling
                let mut template: Option<(Scenario, usize)> = None;
                for (i, n) in list {
                    let s = &scenarios[*i];
                    if let Some((blank, t)) = &template {
                        let sibling = match &members[*t].run {
                            Hosted::Engine(h) if n.theta[0] > 0.0 && accepted(n) && matches!(s.adaptation.gamma, Some(GainSpec::Scalar(_) | GainSpec::Diagonal(_))) => {
                                h.sibling(|| sibling_gains(n)).filter(|_| blank_numbers(s) == *blank)
                            }
                            _ => None,
                        };
                        if let Some(sib) = sibling {
                            members.push(Member { index: *i, scenario: s, run: Hosted::Sibling(Box::new(sib)), numbers: *n });
                            continue;
                        }
                    }
                    match host(s, None) {
                        // the lane code checks det H > 0 per step and theta1 > 0 here
                        Ok(host) if n.theta[0] > 0.0 && members.first().is_none_or(|m: &Member| matches!(&m.run, Hosted::Engine(h) if h.monitors() == host.monitors())) => {
                            if template.is_none() {
                                template = Some((blank_numbers(s), members.len()));
                            }
                            members.push(Member { index: *i, scenario: s, run: Hosted::Engine(Box::new(host)), numbers: *n })
                        }
                        Ok(host) => {
                            let x = host.state().to_vec();
                            out.push((*i, host.resume(0, &x, 1)));
                        }
                        Err(result) => out.push((*i, result)),
                    }
                }
                siblings.fetch_add(members.iter().filter(|m| matches!(m.run, Hosted::Sibling(_))).count(), Ordering::Relaxed);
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
    };
    // each thread keeps its jobs' results as they come (one list of runs per job: gathering them
    // into one growing list per thread reallocated megabytes of fresh memory a batch)
    let worker = |_| {
        let mut mine = Vec::new();
        while let Some(&j) = order.get(next.fetch_add(1, Ordering::Relaxed)) {
            if cancelled() {
                break;
            }
            // a panic (a bug) in a job costs none of the batch's other results: the job's runs
            // run again alone, each with its own catch, so that only a run whose own code
            // panics gets an error (SimError::Internal)
            let out = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| run_job(&jobs[j]))).unwrap_or_else(|_| {
                let out: Vec<_> = jobs[j].runs().into_iter().map(|i| (i, run_alone_caught(&scenarios[i], i))).collect();
                finished(out.len());
                out
            });
            mine.push(out.into_iter().map(|(i, r)| (i, f(i, r))).collect::<Vec<_>>());
        }
        mine
    };
    // (one job runs on the calling thread, as a batch of one is classified there)
    let results: Vec<Vec<Vec<(usize, T)>>> = if jobs.len() < 2 { vec![worker(0)] } else { (0..rayon::current_num_threads().max(1)).into_par_iter().map(worker).collect() };
    let mut ordered: Vec<Option<T>> = (0..scenarios.len()).map(|_| None).collect();
    for (i, r) in results.into_iter().flatten().flatten() {
        ordered[i] = Some(r);
    }
    (ordered, BatchReport { runs: scenarios.len(), lane_runs, groups, siblings: siblings.into_inner(), isa })
}

#[cfg(test)]
mod tests {
    use super::*;

    const XS: [f64; 8] = [0.1, -1.7, 0.0, -0.0, 1e300, f64::NAN, f64::INFINITY, 3.0];
    const YS: [f64; 8] = [10.0, 0.4, -0.0, 3.0, 1e10, 1.0, 0.0, -2.5];
    const ZS: [f64; 8] = [-1.0, 0.68, 0.0, -0.0, -1e308, 2.0, 1.0, 7.5];

    /// Lane `i` of `got` has the bits of `f64::mul_add(XS[i], YS[i], ZS[i])` (NaN as NaN).
    fn fused_bits(got: &[f64]) {
        for (i, g) in got.iter().enumerate() {
            let want = XS[i].mul_add(YS[i], ZS[i]);
            assert!(g.to_bits() == want.to_bits() || g.is_nan() && want.is_nan(), "lane {i}: {g:e} against {want:e}");
        }
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f")]
    fn fma8() -> Lanes<8> {
        Fused::fma(Lanes::new(XS), Lanes::new(YS), Lanes::new(ZS))
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    fn fma4() -> Lanes<4> {
        let four = |a: [f64; 8]| Lanes::new([a[0], a[1], a[2], a[3]]);
        Fused::fma(four(XS), four(YS), four(ZS))
    }

    #[test]
    fn the_fused_multiply_add_rounds_once_and_gives_the_scalar_bits_in_every_lane() {
        // 0.1 * 10 - 1 is 2^-54 with one rounding, 0 when the product is rounded first
        assert_eq!(Fused::fma(0.1, 10.0, -1.0), 2f64.powi(-54));
        fused_bits(&std::array::from_fn::<f64, 8, _>(|i| Fused::fma(XS[i], YS[i], ZS[i])));
        #[cfg(target_arch = "x86_64")]
        {
            if std::is_x86_feature_detected!("avx512f") {
                // SAFETY: the CPU has AVX-512F
                fused_bits(&unsafe { fma8() }.0);
            }
            if std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma") {
                // SAFETY: the CPU has AVX2 and FMA
                fused_bits(&unsafe { fma4() }.0);
            }
        }
    }

    /// `run_batch_map` hands each result to `f` with its own position, once, and returns the
    /// made values in input order: the same runs `run_batch_with` gives.
    #[test]
    fn a_mapped_batch_makes_each_result_once_in_input_order() {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenarios/kco89.toml");
        let base = crate::load_scenario(std::path::Path::new(path)).expect("the KCO89 scenario");
        // runs of several durations (groups of their own) and one of another mode among them
        let scenarios: Vec<Scenario> = (0..7)
            .map(|i| {
                let mut s = base.clone();
                s.duration = 0.2 + 0.05 * i as f64;
                if i == 3 {
                    s.sampling.mode = crate::registry::ModeKind::Continuous;
                }
                s
            })
            .collect();
        let calls = AtomicUsize::new(0);
        let (made, report) = run_batch_map(&scenarios, &BatchOptions::default(), |i, r| {
            calls.fetch_add(1, Ordering::Relaxed);
            (i, r.map(|run| run.log.get("t").map(|t| t.data.len())))
        });
        let (plain, _) = run_batch_with(&scenarios, &BatchOptions::default());
        assert_eq!(calls.load(Ordering::Relaxed), scenarios.len());
        assert_eq!(report.runs, scenarios.len());
        for (i, (m, p)) in made.iter().zip(&plain).enumerate() {
            let (at, rows) = m.as_ref().expect("every run made");
            assert_eq!(*at, i, "made with its own position");
            let want = p.as_ref().expect("every run").as_ref().map(|run| run.log.get("t").map(|t| t.data.len()));
            assert_eq!(rows.as_ref().ok(), want.as_ref().ok(), "run {i}: the same run");
        }
    }

    /// A batch of one job runs on the calling thread (no hand-off to the pool and back), and
    /// gives the run `run_scenario` gives, bit for bit.
    #[test]
    fn a_batch_of_one_runs_on_the_calling_thread() {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenarios/kco89.toml");
        let mut s = crate::load_scenario(std::path::Path::new(path)).expect("the KCO89 scenario");
        s.duration = 0.3;
        let caller = std::thread::current().id();
        let (made, report) = run_batch_map(std::slice::from_ref(&s), &BatchOptions::default(), |_, r| (std::thread::current().id(), r));
        let (thread, run) = made.into_iter().next().flatten().expect("the run");
        assert_eq!(thread, caller, "made on the calling thread");
        assert_eq!(report.lane_runs, 1);
        let (run, alone) = (run.expect("completes"), crate::run_scenario(&s).expect("completes"));
        let bits = |r: &Run| r.log.series.iter().flat_map(|x| x.data.iter().map(|v| v.to_bits())).collect::<Vec<_>>();
        assert_eq!(bits(&run), bits(&alone));
    }

    /// A panic (a bug) in a lane job costs no result: the job's runs run again alone and give
    /// the runs alone's bits; a run whose own code panics alone gets `SimError::Internal`, and
    /// the batch's other runs (its lane-mates too) keep their results.
    #[test]
    fn a_panic_in_a_batch_costs_only_the_run_it_happens_in() {
        let kco89 = concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenarios/kco89.toml");
        let base = crate::load_scenario(std::path::Path::new(kco89)).expect("the KCO89 scenario");
        let data = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../../python/adaptarm/data"));
        // sampled Slotine-Li runs of the demo arm (the URDF lanes)
        let urdf = |lambda: f64| {
            let text = format!(
                "duration = 0.01\n[robot]\nkind = \"urdf\"\nurdf = \"demo_arm.urdf\"\n[model]\nparameterisation = \"base\"\n[controller]\nkind = \"slotine_li\"\nlambda = {lambda:?}\nkd = 5\n\
                 [adaptation]\nkind = \"gradient\"\ngamma = 0.5\n[trajectory]\nkind = \"sinusoid\"\noffset = 0.1\namplitude = 0.3\nfrequency = 0.5\n\
                 [sampling]\nmode = \"sampled\"\nperiod = 0.001\n"
            );
            Scenario::from_toml_str(&text, data).expect("a valid scenario")
        };
        let mut scenarios: Vec<Scenario> = (0..6).map(|i| urdf(4.0 + i as f64)).collect();
        scenarios.extend((0..6).map(|i| {
            let mut s = base.clone();
            s.duration = 0.2 + 0.01 * (i % 2) as f64;
            s
        }));
        // a panic in the lane job of runs 1 and 7, and in run 8's own code alone too
        let opts = BatchOptions::default();
        let (plain, report) = run_batch_with(&scenarios, &opts);
        assert!(report.lane_runs >= 10, "the runs share lanes: {report:?}");
        scenarios[1].name = "panic in lanes".into();
        scenarios[7].name = "panic in lanes".into();
        scenarios[8].name = "panic in lanes, panic alone".into();
        let (caught, _) = run_batch_with(&scenarios, &opts);
        for (i, (c, p)) in caught.iter().zip(&plain).enumerate() {
            let c = c.as_ref().expect("every run has a result");
            if i == 8 {
                match c {
                    Err(SimError::Internal { what, message }) => assert!(what.contains("run 8") && message.contains("a test panic alone"), "{what}: {message}"),
                    other => panic!("run 8: expected the internal error, got {:?}", other.as_ref().map(|_| "a run")),
                }
                continue;
            }
            let c = c.as_ref().unwrap_or_else(|e| panic!("run {i}: {e}"));
            let p = p.as_ref().and_then(|p| p.as_ref().ok()).expect("the plain batch's run");
            let last = |r: &Run| r.log.get("q").map(|q| q.data.iter().map(|x| x.to_bits()).collect::<Vec<_>>());
            // the runs of a caught job ran alone: the engine's bits (else the lanes', as before)
            let alone = run_in_engine(&scenarios[i]).expect("the run alone");
            assert!(last(c) == last(&alone) || last(c) == last(p), "run {i}: neither the run alone's nor the batch's values");
            if c.info.lanes == 1 {
                assert_eq!(last(c), last(&alone), "run {i}: run again alone");
            }
        }
        // the jobs of runs 1 and 7 ran again alone
        for i in [1, 7] {
            assert_eq!(caught[i].as_ref().and_then(|r| r.as_ref().ok()).map(|r| r.info.lanes), Some(1), "run {i}");
        }
    }

    /// Runs alone first, then lane jobs by runs times control steps, largest first, ties in
    /// the order made.
    #[test]
    fn jobs_are_taken_largest_first() {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenarios/kco89.toml");
        let base = crate::load_scenario(std::path::Path::new(path)).expect("the KCO89 scenario");
        let with = |duration: f64| {
            let mut s = base.clone();
            s.duration = duration;
            s
        };
        // scenarios 0-3 of 1 s, 4 of 2 s, 5 of 0.5 s
        let scenarios: Vec<Scenario> = [1.0, 1.0, 1.0, 1.0, 2.0, 0.5].into_iter().map(with).collect();
        let n = kco89_numbers(&scenarios[0]).expect("KCO89 numbers");
        let key = GroupKey { duration: 1f64.to_bits(), period: base.sampling.period.to_bits(), substeps: 1, decimation: 1, monitors: false };
        let jobs = vec![
            Job::SlotineLi(vec![vec![5]]),         // 0.5 s of runs
            Job::Group(key, vec![(0, n), (1, n)]), // 2 s
            Job::SlotineLi(vec![vec![2, 3], vec![4]]), // 4 s
            Job::Alone(5),
            Job::SlotineLi(vec![vec![4]]), // 2 s, after the group made before it
        ];
        assert_eq!(job_order(&jobs, &scenarios.iter().collect::<Vec<_>>()), vec![3, 2, 1, 4, 0]);
    }

    #[test]
    fn the_reference_table_holds_what_each_step_evaluates() {
        // a grid whose sub-step ends do not all have the next start's bits (0.1 / 3)
        let sh = Shared { trajectory: kco89_reference(), substeps: 3, monitors: false };
        let (periods, period, duration) = (40, 0.1, 3.95);
        let time = |k: usize| if k >= periods { duration } else { k as f64 * period };
        let table = ReferenceTable::new(&sh, 0, periods, time);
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
        // a table in pieces (a long run's) holds the whole table's entries, each piece only its own
        for (first, end) in [(0, 7), (7, 13), (13, 40)] {
            let piece = ReferenceTable::new(&sh, first, end, time);
            for k in 0..periods {
                assert_eq!(piece.holds(k, 3), (first..end).contains(&k), "piece {first}..{end}, period {k}");
            }
            for k in first..end {
                for (a, b) in piece.period(k, 3).iter().flatten().zip(table.period(k, 3).iter().flatten()) {
                    assert_eq!(bits(a), bits(b), "piece {first}..{end}, period {k}");
                }
            }
        }
    }

    /// A run longer than one table's steps (its reference in pieces) is the run alone bit for bit
    /// in a lane group, and the engine's run to 1e-12.
    #[test]
    fn a_run_longer_than_a_table_is_stepped_in_pieces_bit_for_bit() {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenarios/kco89.toml");
        let base = crate::load_scenario(path).expect("kco89.toml");
        // 20 s at 1 kHz: 20,000 steps, more than TABLE_STEPS
        let long = base.with_values(&[("duration", toml::Value::Float(20.0)), ("output.decimation", toml::Value::Integer(50))]).expect("valid");
        // the scenario's RK4 steps (its periods times its sub-steps), not a literal
        let steps = (long.duration / long.sampling.period).round() as usize * long.sampling.substeps.unwrap_or(1);
        assert!(steps > TABLE_STEPS, "{steps} steps");
        let (out, report) = run_batch_with(&[long.clone(), long.clone()], &BatchOptions { isa: Some(Isa::Scalar), ..BatchOptions::default() });
        assert_eq!(report.lane_runs, 2);
        let alone = crate::run_scenario(&long).expect("completes");
        for r in out {
            let r = r.expect("ran").expect("completes");
            assert_eq!(r.log.len(), 401);
            for (a, b) in r.log.series.iter().zip(&alone.log.series) {
                assert!(a.data.iter().zip(&b.data).all(|(x, y)| x.to_bits() == y.to_bits()), "{}", a.name);
            }
        }
        // and the engine's run to 1e-12 (the pieces hold the engine's reference)
        let engine = crate::run_in_engine(&long).expect("completes");
        for (a, b) in alone.log.series.iter().zip(&engine.log.series) {
            let worst = a.data.iter().zip(&b.data).map(|(x, y)| (x - y).abs() / y.abs().max(1.0)).fold(0.0, f64::max);
            assert!(worst < 1e-12, "{}: {worst:e}", a.name);
        }
    }
}
