//! The sampled Slotine-Li lane group: runs of a URDF arm (the Panda, a UR5, ...) under the
//! adaptive Slotine-Li controller, stepped in lock-step in SIMD lanes, one run per lane, inside
//! the batch of [`crate::run_batch_with`] (see [`crate::lanes`] for the lane engine, the
//! instruction-set dispatch and the hosting of runs by the engine).
//!
//! # Which runs share lanes
//!
//! A URDF arm (any joints fixed, any gravity) with no friction, disturbance or payload change in
//! the plant, adaptarm's own plant, the controller's model in standard or base parameters (any
//! `parameter_scale` or `model.parameters`: they only change `theta^(0)`), the Slotine-Li
//! controller, the gradient law with a diagonal `Gamma` and no robust modification, measured
//! velocity, no sensor model or torque limit, sampled mode (zero-order hold, forward Euler on the
//! estimates), RK4 with any number of substeps, a log kept in memory. Within a group the numbers
//! may differ: `Lambda`, `K_D`, `Gamma`, `theta^(0)`, the initial state `q(0)`, `q'(0)`, the
//! divergence bound. Runs form a group when they share the robot (the same `[robot]` section
//! and URDF file, hence the same plant and kinematics), the parameterisation, the time grid
//! (duration, period, substeps, decimation), the `[trajectory]` (evaluated once per control step
//! in `f64` and shared by the lanes) and the monitors setting. Every other run keeps the engine's
//! path.
//!
//! # The same run as alone
//!
//! The engine builds each group's first run (its later runs that differ from it in their numbers
//! alone are its siblings, `Hosted::Sibling`: a log, a start, an info and monitor gains of their
//! own, no engine), logs every row from the lanes' state and outputs
//! (`HostedRun::log_row_given`, with the plant's mass matrix computed per logged row by the
//! plant's own `f64` code), the last one at `t_end` from the lanes' own last sample, and
//! finishes it. The lanes replicate one control step of `Engine::run_from` in sampled mode:
//!
//! ```text
//! theta^_k = theta^_{k-1} + (t_k - t_{k-1}) theta^'_{k-1}          (not at k = 0)
//! e = q - q_d, e' = q' - q'_d, q''_r = q''_d - Lambda e', q'_r = q'_d - Lambda e, s = q' - q'_r
//! Phi theta^ and Phi^T s, Phi = Y(q, q', q'_r, q''_r), in O(n) without forming Phi
//!     (regressor_products_real.rs; base columns where the model is in base form)
//! tau_k = Phi theta^ - K_D s;   theta^'_k = -Gamma (Phi^T s)
//! m += (t_{k+1} - t_k) (s^T Phi (theta^ - theta), s^T s)            (monitors)
//! (q, q') over [t_k, t_{k+1}]: RK4 substeps of the ABA (aba_real.rs) with tau_k held
//! ```
//!
//! The engine forms `Phi` and takes the two products from it (the controller and the law are
//! separate blocks, KCO89's structure); the lanes take them straight from the tree, the same
//! sums in another order (2.2x less time than the regressor and its products on `f64`, 1.4-1.5x in
//! four AVX2 lanes, measured in the thirteenth session: crates/dynamics/benches/lanes.rs,
//! `lanes_panda_base_regressor_products`). The ABA takes the engine's operations in its order
//! but for two things: `sin`/`cos` of the joint angles ([`adaptarm_dynamics::real::sin_cos`],
//! within 1 ulp of the libm's), and the multiply-adds of the spatial algebra, fused in lanes
//! (`Real::mul_add`: one rounding instead of two; the AVX2 kernels are compiled with FMA; about
//! 15 % less time in the ABA, measured side by side in the twelfth session). So a lane run
//! agrees with [`crate::run_in_engine`]'s run to 1e-12 (relative to `max(1, |x|)`) in every
//! logged array, not bit for bit (crates/sim/tests/lanes_slotine_li.rs). A run that blows up (an
//! RK4 step it cannot integrate) stops as alone, at the same step with the same rows; once its
//! angles pass 1e12 rad their sines are functions of their last bits, and from there the two
//! explosions differ in value.
//!
//! A run whose step could fail or stop it (a non-finite input of the controller's regressor or of
//! the ABA, a singular inertia, a non-finite or diverging state or estimate) is handed back to the
//! engine at the start of that step with its state and its controller stack's state after the
//! step before (`ControllerStack::set_state`): the engine redoes the step and stops it (or
//! carries on) as alone, with its partial log. Its lane-mates go on.
//!
//! # Allocation
//!
//! A group allocates its lane buffers once; a control step allocates nothing (a logged row
//! writes into the run's preallocated log).
//!
//! # References
//!
//! Slotine & Li 1987 (the controller and law); Featherstone 2008, table 7.1 (the ABA); Kelly,
//! Carelli & Ortega 1989, eq. 3.2 (the structure); MuJoCo's `rollout` and Pinocchio's
//! `abaInParallel` (many runs of one model at once).

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

use adaptarm_control::GainMatrix;
use adaptarm_dynamics::{aba_real, base_column_map, slotine_li_products_real_with, BodyParameters, ProductColumns, Dynamics, Lanes, Model, Real, RealWorkspace};
use nalgebra::DMatrix;

use crate::closed_loop::{HostedRun, Integrator, Sibling, SiblingGains};
use crate::error::SimError;
use crate::lanes::{plain_loop, zero_gain, zero_per_joint, Hosted, Isa};
use crate::log::Run;
use crate::registry::{each, gain_matrix, scaled_gain, ControllerKind, ModeKind, Parameterisation, RobotKind};
use crate::robot::{build_robot_from, plant_arms, same_plant, BuiltRobot, PlantArms};
use crate::runner::{build_loop, build_loop_given, run_in_engine};
use crate::scenario::Scenario;

/// The numbers of one sampled Slotine-Li run that may differ within a lane group, from its
/// scenario and its built controller stack.
#[derive(Clone, Debug)]
struct SlotineLiNumbers {
    lambda: Vec<f64>,
    k_d: Vec<f64>,
    /// `diag(Gamma)`.
    gamma: Vec<f64>,
    /// The initial estimate `theta^(0)` (the stack's).
    theta0: Vec<f64>,
}

/// The group key of `s` when it is a run of the lane structure (see the module documentation),
/// else `None`. Cheap: nothing is built (the arms are built once per run when it is hosted), and
/// the key is the shared fields' bits ([`crate::exact_key`]), not their text.
pub(crate) fn slotine_li_key(s: &Scenario) -> Option<Vec<u8>> {
    let ok = s.robot.kind == RobotKind::Urdf
        && matches!(s.model.parameterisation, Parameterisation::Standard | Parameterisation::Base)
        && s.controller.kind == ControllerKind::SlotineLi
        // a diagonal Gamma (a full one stays full when scaled)
        && s.adaptation.gamma.as_ref().is_some_and(|g| !matches!(g, crate::toml_reader::GainSpec::Full(_)))
        && s.sampling.mode == ModeKind::Sampled
        && plain_loop(s);
    if !ok {
        return None;
    }
    let path = |p: &std::path::Path| p.as_os_str().as_encoded_bytes().to_vec();
    let shared = (
        s.urdf_path().as_deref().map(path),
        &s.robot,
        &s.model.parameterisation,
        path(&s.base_dir),
        &s.trajectory,
        (s.duration, s.sampling.period, s.sampling.substeps.unwrap_or(1), s.output.decimation, s.output.monitors),
    );
    // (room for a URDF arm's key, about 1 KB with its paths and a sinusoid's numbers)
    let mut key = Vec::with_capacity(2048);
    // a field whose Serialize fails (none of the derived ones can) keeps the run alone
    crate::exact_key::write_key(&shared, &mut key).ok()?;
    Some(key)
}

/// The numbers of the hosted run of `s` (gains as the registry builds them, `Gamma` scaled when
/// relative), or `None` when they do not fit the lanes (a full `Gamma`).
fn slotine_li_numbers(s: &Scenario, host: &HostedRun) -> Option<SlotineLiNumbers> {
    let stack = host.stack()?;
    numbers_of(s, stack.model().as_ref(), stack.theta0().to_vec())
}

/// The numbers of a run of `s` whose controller's model is `model` and initial estimate
/// `theta0` (what its stack is built with: `initial.theta_hat`, else the model's parameters).
fn numbers_of(s: &Scenario, model: &dyn Dynamics, theta0: Vec<f64>) -> Option<SlotineLiNumbers> {
    let (n, p) = (model.dof(), model.num_parameters());
    let c = &s.controller;
    let given = s.initial.theta_hat.as_ref().and_then(|t| t.resolve(p));
    let scale = if s.adaptation.gain_scale_relative() { crate::advice::relative_gain_scale(&model.parameters(), given.as_deref()) } else { vec![1.0; p] };
    let gamma = match gain_matrix("gamma", &scaled_gain(s.adaptation.gamma.as_ref()?, &scale), p).ok()? {
        GainMatrix::Diagonal(d) => d,
        GainMatrix::Full { .. } => return None,
    };
    Some(SlotineLiNumbers { lambda: each(&c.lambda, n, 0.0), k_d: each(&c.kd, n, 0.0), gamma, theta0 })
}

/// Whether the scenarios `a` and `b` differ at most in the numbers a sibling may have of its
/// own: the name, `controller.lambda`, `controller.kd`, `adaptation.gamma`,
/// `model.parameter_scale`, `model.parameters`, `initial.q`, `initial.qd`, `initial.theta_hat`
/// (each of the same shape: one number, or a list of the same length). Every other field is
/// compared as `Scenario`'s `==` does (the fields are named without `..`: a field added to
/// `Scenario` must be placed here); the four sections with numbers are compared as copies with
/// their numbers zeroed (a copy of the whole scenario per run was about 1 % of a batch of short
/// Panda runs).
fn same_but_numbers(a: &Scenario, b: &Scenario) -> bool {
    let Scenario { name: _, description, duration, seed, robot, plant, model, controller, adaptation, observer, sensor, actuator, trajectory, sampling, initial, output, base_dir } = a;
    let blank_controller = |c: &crate::scenario::ControllerSpec| {
        let mut c = c.clone();
        c.lambda = zero_per_joint(&c.lambda);
        c.kd = zero_per_joint(&c.kd);
        c
    };
    let blank_adaptation = |x: &crate::scenario::AdaptationSpec| {
        let mut x = x.clone();
        x.gamma = zero_gain(&x.gamma);
        x
    };
    let blank_model = |m: &crate::scenario::ModelSpec| {
        let mut m = m.clone();
        m.parameter_scale = 0.0;
        m.parameters = m.parameters.as_ref().map(|v| vec![0.0; v.len()]);
        m
    };
    let blank_initial = |x: &crate::scenario::InitialSpec| {
        let mut x = x.clone();
        x.q = zero_per_joint(&x.q);
        x.qd = zero_per_joint(&x.qd);
        x.theta_hat = zero_per_joint(&x.theta_hat);
        x
    };
    *duration == b.duration
        && *seed == b.seed
        && *sampling == b.sampling
        && *output == b.output
        && *robot == b.robot
        && *trajectory == b.trajectory
        && *plant == b.plant
        && *observer == b.observer
        && *sensor == b.sensor
        && *actuator == b.actuator
        && *base_dir == b.base_dir
        && *description == b.description
        && blank_controller(controller) == blank_controller(&b.controller)
        && blank_adaptation(adaptation) == blank_adaptation(&b.adaptation)
        && blank_model(model) == blank_model(&b.model)
        && blank_initial(initial) == blank_initial(&b.initial)
}

/// Whether a sibling's numbers are ones its controller and law accept wherever its template's
/// were (finite, gains positive) and its start is finite, so that it builds and starts wherever
/// its template did.
fn accepted(n: &SlotineLiNumbers, x0: &[f64]) -> bool {
    n.lambda.iter().chain(&n.k_d).chain(&n.gamma).all(|x| x.is_finite() && *x > 0.0) && n.theta0.iter().chain(x0).all(|x| x.is_finite())
}

/// A sibling of `template` for the run of `s` with the robot `robot` (see [`Hosted::Sibling`]):
/// its numbers, or `None` where it must be built as alone would (numbers the lanes or its
/// builders may refuse, a start of another shape).
fn sibling_of(s: &Scenario, template: &HostedRun, robot: &BuiltRobot) -> Option<(Sibling, SlotineLiNumbers)> {
    let model = robot.model.as_ref();
    let (n, p) = (model.dof(), model.num_parameters());
    let theta0 = s.initial.theta_hat.as_ref().map_or_else(|| Some(model.parameters()), |t| t.resolve(p))?;
    let numbers = numbers_of(s, model, theta0)?;
    // the start: q(0), q'(0) as given (the template has them given too: equal blanks), else
    // the template's (the trajectory's start, the same for both)
    let mut x0 = template.state().to_vec();
    for (given, at) in [(&s.initial.q, 0), (&s.initial.qd, n)] {
        if let Some(v) = given {
            x0[at..at + n].copy_from_slice(&v.resolve(n)?);
        }
    }
    if !accepted(&numbers, &x0) {
        return None;
    }
    let gains = || SiblingGains {
        gain_inverse: (0..p * p).map(|k| if k / p == k % p { 1.0 / numbers.gamma[k / p] } else { 0.0 }).collect(),
        strict: s.controller.kind.strict_passivity(&s.controller, n),
    };
    let mut sib = template.sibling(gains)?;
    sib.set_own(&s.name, &x0, model.base_parameters().map(Into::into), robot.identifiable.as_ref().map(Into::into));
    Some((sib, numbers))
}

/// Splits the keyed runs (any order) into lane groups of at most `w` runs sharing a key, each in
/// input order, and the groups into jobs of up to [`JOB_GROUPS`] groups of one key (one job
/// reuses its lane buffers from group to group: making them was about 2.5 % of a batch of short
/// Panda runs). A key's jobs shrink towards its last groups (guided sizes: a job takes at most a
/// `4 threads`-th of the groups still left), so that when the batch takes jobs largest first
/// ([`crate::lanes`]) a core finishing early waits at most one group for the others; the last
/// `4 threads` groups of a key or more (all of them, for a key with fewer) are jobs of one group.
pub(crate) fn slotine_li_jobs<K: Ord>(mut keyed: Vec<(K, usize)>, w: usize, threads: usize) -> Vec<Vec<Vec<usize>>> {
    keyed.sort();
    // the groups of each key, in order
    let mut by_key: Vec<Vec<Vec<usize>>> = Vec::new();
    let mut last: Option<K> = None;
    for (key, i) in keyed {
        if last.as_ref() != Some(&key) {
            by_key.push(Vec::new());
        }
        if let Some(groups) = by_key.last_mut() {
            if groups.last().is_none_or(|g| g.len() >= w) {
                groups.push(Vec::new());
            }
            if let Some(g) = groups.last_mut() {
                g.push(i);
            }
        }
        last = Some(key);
    }
    let share = 4 * threads.max(1);
    let mut jobs = Vec::new();
    for groups in by_key {
        let mut left = groups.len();
        let mut groups = groups.into_iter();
        while left > 0 {
            let size = (left / share).clamp(1, JOB_GROUPS);
            jobs.push(groups.by_ref().take(size).collect());
            left -= size;
        }
    }
    jobs
}

/// The most lane groups one job steps in turn (see [`slotine_li_jobs`]).
const JOB_GROUPS: usize = 8;

/// What a lane group shares: the arms (kinematics and the plant's bodies), the column map, the
/// sizes and the settings.
struct Shared<'a> {
    /// The controller model's kinematics (the regressor's tree).
    model: &'a Model,
    /// The plant (the ABA's tree and bodies).
    plant: &'a Model,
    /// The base-column map of the controller model, checked when the group was made (`None`
    /// where it was refused: then every lane's step fails and goes back to the engine).
    columns: Option<ProductColumns<'a>>,
    n: usize,
    p: usize,
    monitors: bool,
    /// The first value of `f64`'s `Iterator::sum` (the engine's dot products start there).
    sum_start: f64,
}

/// The reference `(q_d, q'_d, q''_d)` of one control step, the same in every lane.
struct Ref {
    q: Vec<f64>,
    qd: Vec<f64>,
    qdd: Vec<f64>,
}

/// The times of one control step: `dt = t_k - t_{k-1}` (the estimates' Euler step), the monitor
/// step `t_{k+1} - t_k` and the RK4 substep sizes.
struct StepTimes<'a> {
    first: bool,
    dt: f64,
    h_period: f64,
    substeps: &'a [f64],
}

/// The lane buffers of a group: numbers, state, the state before the last step, outputs and
/// scratch.
struct State<R: Real> {
    body: BodyParameters<R>,
    /// The plant's scratch (the ABA) and the controller model's (the regressor products).
    ws: RealWorkspace<R>,
    model_ws: RealWorkspace<R>,
    lambda: Vec<R>,
    k_d: Vec<R>,
    gamma: Vec<R>,
    theta_true: Vec<R>,
    bound: R,
    q: Vec<R>,
    qd: Vec<R>,
    m: [R; 2],
    theta: Vec<R>,
    dtheta: Vec<R>,
    tau: Vec<R>,
    // before the last step (the handback point and the logged row's state)
    q0: Vec<R>,
    qd0: Vec<R>,
    m0: [R; 2],
    theta0: Vec<R>,
    dtheta0: Vec<R>,
    tau0: Vec<R>,
    // outputs of the sample
    f1: Vec<R>,
    f2: Vec<R>,
    s: Vec<R>,
    // Y theta^ and Y^T s (the regressor products, without Y)
    y_theta: Vec<R>,
    y_t_s: Vec<R>,
    // RK4 stages: velocities v_j and accelerations a_j, the stage position
    v: [Vec<R>; 4],
    a: [Vec<R>; 4],
    q_stage: Vec<R>,
    /// What the buffers were sized for (see [`State::sizes_of`]).
    sizes: [usize; 4],
}

impl<R: Real> State<R> {
    /// The sizes the buffers of a group's state depend on: the plant's and the model's joints,
    /// the model's standard parameters, the controller's parameters.
    fn sizes_of(sh: &Shared) -> [usize; 4] {
        [sh.plant.dof(), sh.model.dof(), sh.model.num_parameters(), sh.p]
    }

    /// The buffers of `kept` (a group's before, on this thread) where they have the sizes `sh`
    /// needs, with the plant's bodies of `sh`, else new ones. Every other number of the state is
    /// set by the group's `load` or by the step before it is read.
    fn reuse(kept: Option<Self>, sh: &Shared) -> Self {
        match kept {
            Some(mut st) if st.sizes == Self::sizes_of(sh) => {
                st.body = BodyParameters::splat(sh.plant);
                st
            }
            _ => Self::new(sh),
        }
    }

    fn new(sh: &Shared) -> Self {
        let (n, p) = (sh.n, sh.p);
        let z = |k: usize| vec![R::zero(); k];
        State {
            sizes: Self::sizes_of(sh),
            body: BodyParameters::splat(sh.plant),
            ws: RealWorkspace::new(sh.plant),
            model_ws: RealWorkspace::new(sh.model),
            lambda: z(n),
            k_d: z(n),
            gamma: z(p),
            theta_true: z(p),
            bound: R::zero(),
            q: z(n),
            qd: z(n),
            m: [R::zero(); 2],
            theta: z(p),
            dtheta: z(p),
            tau: z(n),
            q0: z(n),
            qd0: z(n),
            m0: [R::zero(); 2],
            theta0: z(p),
            dtheta0: z(p),
            tau0: z(n),
            f1: z(n),
            f2: z(n),
            s: z(n),
            y_theta: z(n),
            y_t_s: z(p),
            v: [z(n), z(n), z(n), z(n)],
            a: [z(n), z(n), z(n), z(n)],
            q_stage: z(n),
        }
    }

    /// Lane `dst` becomes a copy of lane `src` (numbers and state).
    fn copy_lane(&mut self, dst: usize, src: usize) {
        for v in [&mut self.lambda, &mut self.k_d, &mut self.gamma, &mut self.theta_true, &mut self.q, &mut self.qd, &mut self.theta, &mut self.dtheta, &mut self.tau] {
            for x in v.iter_mut() {
                let a = x.lane(src);
                x.set_lane(dst, a);
            }
        }
        for x in self.m.iter_mut().chain(std::iter::once(&mut self.bound)) {
            let a = x.lane(src);
            x.set_lane(dst, a);
        }
    }
}

/// Adds to `chk` a number that is `0` where `x` is finite and NaN where it is not.
#[inline(always)]
fn check_finite<R: Real>(chk: &mut R, x: R) {
    *chk += x * R::zero();
}

/// The controller stack's sample at `t_k` in every lane (the first half of [`step`]): the state
/// and estimates before it kept in the `*0` buffers, then `theta^_k`, the sliding signals, the
/// regressor products, `tau_k` and `theta^'_k`; returns a number that is finite in the lanes
/// whose sample the engine's would pass.
#[inline(always)]
fn sample<R: StepKernel>(st: &mut State<R>, sh: &Shared, r: &Ref, times: &StepTimes) -> R {
    let (n, p) = (sh.n, sh.p);
    st.q0.copy_from_slice(&st.q);
    st.qd0.copy_from_slice(&st.qd);
    st.m0 = st.m;
    // the estimates, their rates and the torque before the step by swapping buffers, not copying
    // them (p of each: 43 for the Panda, a memmove of 5 % of its batch): the step writes every
    // element of the new `dtheta` and `tau`, and the new `theta` from the old one below
    std::mem::swap(&mut st.theta0, &mut st.theta);
    std::mem::swap(&mut st.dtheta0, &mut st.dtheta);
    std::mem::swap(&mut st.tau0, &mut st.tau);
    let mut chk = R::zero();
    // the stack's sample: z_k = z_{k-1} + (t_k - t_{k-1}) z'_{k-1}
    if times.first {
        st.theta.copy_from_slice(&st.theta0);
    } else {
        let dt = R::splat(times.dt);
        for j in 0..p {
            st.theta[j] = st.theta0[j] + dt * st.dtheta0[j];
        }
    }
    // Slotine-Li signals (sliding_signals)
    for i in 0..n {
        check_finite(&mut chk, st.q[i]);
        check_finite(&mut chk, st.qd[i]);
        let e = st.q[i] - R::splat(r.q[i]);
        let ed = st.qd[i] - R::splat(r.qd[i]);
        st.f1[i] = R::splat(r.qdd[i]) - st.lambda[i] * ed;
        st.f2[i] = R::splat(r.qd[i]) - st.lambda[i] * e;
        st.s[i] = st.qd[i] - st.f2[i];
        check_finite(&mut chk, st.f1[i]);
        check_finite(&mut chk, st.f2[i]);
    }
    // Phi theta^ and Phi^T s with Phi = Y(q, q', f2, f1), without forming Phi
    // (regressor_products_real.rs; the shapes were checked when the group was made)
    let refused = R::products_fn(sh.model, &mut st.model_ws, &st.q, &st.qd, &st.f2, &st.f1, sh.columns.as_ref(), &st.theta, &st.s, &mut st.y_theta, &mut st.y_t_s);
    if refused {
        chk = R::splat(f64::NAN);
    }
    // tau = Phi theta^ - K_D f3 (kco89_torque_sum)
    for i in 0..n {
        let tau = (-st.k_d[i]).mul_add(st.s[i], st.y_theta[i]);
        st.tau[i] = tau;
        check_finite(&mut chk, tau);
    }
    // the gradient law: theta^' = -Gamma Phi^T v
    for j in 0..p {
        st.dtheta[j] = -st.gamma[j] * st.y_t_s[j];
    }
    chk
}

/// The sample at the last time `t_end` alone (no step follows it): [`sample`], with the checks
/// of the estimates the engine makes after a step; the lanes whose sample and estimates are
/// finite. Called once per group, so compiled for the baseline (the regressor products in it
/// are the kernel's).
#[inline(never)]
fn last_sample<R: StepKernel>(st: &mut State<R>, sh: &Shared, r: &Ref, times: &StepTimes) -> R::Mask {
    let mut chk = sample(st, sh, r, times);
    for j in 0..sh.p {
        check_finite(&mut chk, st.theta[j]);
        check_finite(&mut chk, st.dtheta[j]);
    }
    chk.is_finite()
}

/// One control step of every lane (see the module documentation): [`sample`], then the monitor
/// integrals and the plant's RK4 substeps; the lanes that passed every check of the engine's
/// step and end finite and inside the bound.
#[inline(always)]
fn step<R: StepKernel>(st: &mut State<R>, sh: &Shared, r: &Ref, times: &StepTimes) -> R::Mask {
    let (n, p) = (sh.n, sh.p);
    let mut chk = sample(st, sh, r, times);
    if sh.monitors {
        // [v^T Phi theta~, ||v||^2] (Core::monitor_rates), then forward Euler over the period
        let mut supply = R::zero();
        for j in 0..p {
            supply += (st.theta[j] - st.theta_true[j]) * st.y_t_s[j];
        }
        let mut vv = R::splat(sh.sum_start);
        for i in 0..n {
            vv += st.s[i] * st.s[i];
        }
        let h = R::splat(times.h_period);
        st.m[0] += h * supply;
        st.m[1] += h * vv;
    }
    // the plant: RK4 substeps of (q, q') with tau held (Rk4::step on ArmPlant::derivative)
    let nan = R::splat(f64::NAN);
    for &h in times.substeps {
        let (h2, hr, h6, two) = (R::splat(0.5 * h), R::splat(h), R::splat(h / 6.0), R::splat(2.0));
        let State { body, ws, q, qd, tau, v, a, q_stage, .. } = st;
        v[0].copy_from_slice(qd);
        let sing = R::aba_fn(sh.plant, body, ws, q, qd, tau, &mut a[0]);
        chk += R::select(sing, nan, R::zero());
        for (j, scale) in [(1usize, h2), (2, h2), (3, hr)] {
            let (done, todo) = v.split_at_mut(j);
            for i in 0..n {
                q_stage[i] = q[i] + scale * done[j - 1][i];
                todo[0][i] = qd[i] + scale * a[j - 1][i];
                check_finite(&mut chk, q_stage[i]);
                check_finite(&mut chk, todo[0][i]);
            }
            let (_, acc) = a.split_at_mut(j);
            let sing = R::aba_fn(sh.plant, body, ws, q_stage, &todo[0], tau, &mut acc[0]);
            chk += R::select(sing, nan, R::zero());
        }
        for i in 0..n {
            q[i] += h6 * (v[0][i] + two * (v[1][i] + v[2][i]) + v[3][i]);
            qd[i] += h6 * (a[0][i] + two * (a[1][i] + a[2][i]) + a[3][i]);
        }
    }
    // the engine's state check: x and the stack's z, z' finite, max |q_i|, |q'_i| <= bound
    // (sqrt of a negative number is NaN)
    for i in 0..n {
        check_finite(&mut chk, (st.bound - st.q[i].abs()).sqrt());
        check_finite(&mut chk, (st.bound - st.qd[i].abs()).sqrt());
    }
    check_finite(&mut chk, st.m[0]);
    check_finite(&mut chk, st.m[1]);
    for j in 0..p {
        check_finite(&mut chk, st.theta[j]);
        check_finite(&mut chk, st.dtheta[j]);
    }
    chk.is_finite()
}

/// A lane width's step function (the dispatch target), and its ABA.
trait StepKernel: Real {
    fn step_fn(st: &mut State<Self>, sh: &Shared, r: &Ref, times: &StepTimes) -> Self::Mask;
    /// [`aba_real`] compiled once for the kernel's instruction set and called, not inlined at
    /// the step's two call sites (four ABAs per RK4 step): one copy of its code, the same
    /// operations (measured about 8 % less CPU time in the Panda bench). The lanes whose ABA
    /// failed (or all, for a shape error: the group was made with the model's shapes, so there
    /// is none).
    #[allow(clippy::too_many_arguments)]
    fn aba_fn(model: &Model, body: &BodyParameters<Self>, ws: &mut RealWorkspace<Self>, q: &[Self], qd: &[Self], tau: &[Self], qdd: &mut [Self]) -> Self::Mask;
    /// [`slotine_li_products_real_with`] (`Y theta` into `y_theta`, `Y^T s` into `y_t_s`), compiled and
    /// called as [`StepKernel::aba_fn`] (its shapes were checked when the group was made).
    #[allow(clippy::too_many_arguments)]
    fn products_fn(model: &Model, ws: &mut RealWorkspace<Self>, q: &[Self], qd: &[Self], qd_r: &[Self], qdd_r: &[Self], columns: Option<&ProductColumns>, theta: &[Self], s: &[Self], y_theta: &mut [Self], y_t_s: &mut [Self]) -> bool;
}

/// [`aba_real`], every lane failed for a shape error.
#[inline(always)]
fn aba_or_all<R: Real>(model: &Model, body: &BodyParameters<R>, ws: &mut RealWorkspace<R>, q: &[R], qd: &[R], tau: &[R], qdd: &mut [R]) -> R::Mask {
    aba_real(model, body, ws, q, qd, tau, qdd).unwrap_or_else(|_| R::mask_from_fn(|_| true))
}

/// [`slotine_li_products_real_with`] with the group's column map, checked when the group was
/// made (`None` where it was refused); whether it refused the shapes or the map (the group was
/// made with the model's shapes, so it does not: if it did, every lane's step fails and goes
/// back to the engine, never a step on stale products).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn products_into<R: Real>(model: &Model, ws: &mut RealWorkspace<R>, q: &[R], qd: &[R], qd_r: &[R], qdd_r: &[R], columns: Option<&ProductColumns>, theta: &[R], s: &[R], y_theta: &mut [R], y_t_s: &mut [R]) -> bool {
    // (a `match`, not a closure: a closure is compiled out of line, without the kernel's
    // `#[target_feature]`, its multiply-adds calls of the software `fma`)
    match columns {
        Some(c) => slotine_li_products_real_with(model, ws, q, qd, qd_r, qdd_r, c, theta, s, y_theta, y_t_s).is_err(),
        None => true,
    }
}

/// The kernels of one SIMD lane width `$lanes` for the instruction set `$feature`: the step, its
/// ABA and its regressor products compiled with it (the ABA and the products not inlined, see
/// [`StepKernel::aba_fn`]), and the [`StepKernel`] that calls them where the CPU has it (else the
/// same code compiled for the baseline: `run_batch_with` does not ask for a width the CPU lacks).
macro_rules! simd_kernels {
    ($lanes:ty, $feature:tt, $detected:expr, $step:ident, $aba:ident, $products:ident) => {
        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = $feature)]
        fn $step(st: &mut State<$lanes>, sh: &Shared, r: &Ref, times: &StepTimes) -> <$lanes as Real>::Mask {
            step(st, sh, r, times)
        }

        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = $feature)]
        #[inline(never)]
        fn $aba(model: &Model, body: &BodyParameters<$lanes>, ws: &mut RealWorkspace<$lanes>, q: &[$lanes], qd: &[$lanes], tau: &[$lanes], qdd: &mut [$lanes]) -> <$lanes as Real>::Mask {
            aba_or_all(model, body, ws, q, qd, tau, qdd)
        }

        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = $feature)]
        #[inline(never)]
        #[allow(clippy::too_many_arguments)]
        fn $products(model: &Model, ws: &mut RealWorkspace<$lanes>, q: &[$lanes], qd: &[$lanes], qd_r: &[$lanes], qdd_r: &[$lanes], columns: Option<&ProductColumns>, theta: &[$lanes], s: &[$lanes], y_theta: &mut [$lanes], y_t_s: &mut [$lanes]) -> bool {
            products_into(model, ws, q, qd, qd_r, qdd_r, columns, theta, s, y_theta, y_t_s)
        }

        impl StepKernel for $lanes {
            fn step_fn(st: &mut State<Self>, sh: &Shared, r: &Ref, times: &StepTimes) -> Self::Mask {
                #[cfg(target_arch = "x86_64")]
                {
                    if $detected {
                        // SAFETY: the CPU has the instruction set (checked just above)
                        return unsafe { $step(st, sh, r, times) };
                    }
                }
                step(st, sh, r, times)
            }

            #[inline(always)]
            fn aba_fn(model: &Model, body: &BodyParameters<Self>, ws: &mut RealWorkspace<Self>, q: &[Self], qd: &[Self], tau: &[Self], qdd: &mut [Self]) -> Self::Mask {
                #[cfg(target_arch = "x86_64")]
                {
                    // (one cached feature test per ABA, next to the ABA's microsecond)
                    if $detected {
                        // SAFETY: the CPU has the instruction set (checked just above)
                        return unsafe { $aba(model, body, ws, q, qd, tau, qdd) };
                    }
                }
                aba_or_all(model, body, ws, q, qd, tau, qdd)
            }

            #[inline(always)]
            fn products_fn(model: &Model, ws: &mut RealWorkspace<Self>, q: &[Self], qd: &[Self], qd_r: &[Self], qdd_r: &[Self], columns: Option<&ProductColumns>, theta: &[Self], s: &[Self], y_theta: &mut [Self], y_t_s: &mut [Self]) -> bool {
                #[cfg(target_arch = "x86_64")]
                {
                    if $detected {
                        // SAFETY: the CPU has the instruction set (checked just above)
                        return unsafe { $products(model, ws, q, qd, qd_r, qdd_r, columns, theta, s, y_theta, y_t_s) };
                    }
                }
                products_into(model, ws, q, qd, qd_r, qdd_r, columns, theta, s, y_theta, y_t_s)
            }
        }
    };
}

simd_kernels!(Lanes<8>, "avx512f", Isa::Avx512.available(), step_avx512, aba_avx512, products_avx512);
// with FMA: the spatial algebra's multiply-adds are fused in lanes (`Real::mul_add`)
simd_kernels!(Lanes<4>, "avx2,fma", Isa::Avx2.available(), step_avx2, aba_avx2, products_avx2);

#[inline(never)]
fn aba_scalar(model: &Model, body: &BodyParameters<f64>, ws: &mut RealWorkspace<f64>, q: &[f64], qd: &[f64], tau: &[f64], qdd: &mut [f64]) -> bool {
    aba_or_all(model, body, ws, q, qd, tau, qdd)
}

impl StepKernel for f64 {
    fn step_fn(st: &mut State<Self>, sh: &Shared, r: &Ref, times: &StepTimes) -> bool {
        step(st, sh, r, times)
    }

    #[inline(always)]
    fn aba_fn(model: &Model, body: &BodyParameters<Self>, ws: &mut RealWorkspace<Self>, q: &[Self], qd: &[Self], tau: &[Self], qdd: &mut [Self]) -> bool {
        aba_scalar(model, body, ws, q, qd, tau, qdd)
    }

    #[inline(always)]
    fn products_fn(model: &Model, ws: &mut RealWorkspace<Self>, q: &[Self], qd: &[Self], qd_r: &[Self], qdd_r: &[Self], columns: Option<&ProductColumns>, theta: &[Self], s: &[Self], y_theta: &mut [Self], y_t_s: &mut [Self]) -> bool {
        products_into(model, ws, q, qd, qd_r, qdd_r, columns, theta, s, y_theta, y_t_s)
    }
}

/// A run in a lane: its position in the batch, its engine (or, for a later run of its group that
/// differs from the first in its numbers alone, [`same_but_numbers`], a sibling: a log, a start,
/// an info and monitor gains of its own; building each run's engine, stack and plant was about
/// 5 % of a batch of short Panda runs; one that goes back to the engine has its engine built
/// then, with its rows) and numbers.
struct Member {
    index: usize,
    host: Hosted,
    numbers: SlotineLiNumbers,
}

/// The controller stack's saved state (`ControllerStack::state` layout: `z`, `z'`, `q_prev`,
/// `tau_prev`, `theta^`, `t_last`, `phase`) of lane `lane` after a step that ended at `t_last`,
/// from the estimates `theta`, their rates `dtheta` and the torque `tau` of that step.
fn stack_state<R: Real>(out: &mut [f64], theta: &[R], dtheta: &[R], tau: &[R], n: usize, lane: usize, t_last: f64) {
    let p = theta.len();
    let mut k = 0;
    for part in [theta, dtheta] {
        for x in part {
            out[k] = x.lane(lane);
            k += 1;
        }
    }
    // q_prev (never written with a measured velocity)
    for _ in 0..n {
        out[k] = 0.0;
        k += 1;
    }
    for x in tau.iter().chain(theta) {
        out[k] = x.lane(lane);
        k += 1;
    }
    debug_assert_eq!(k, 3 * p + 2 * n);
    out[k] = t_last;
    // phase: running
    out[k + 1] = 2.0;
}

/// Hands lane `lane`'s run back to the engine at step `k` with the plant state `x` and the
/// stack's state `state` after step `k - 1` (`None` at `k = 0`); a run whose stack refuses the
/// state runs again alone.
fn hand_back(s: &Scenario, host: Hosted, k: usize, x: &[f64], state: Option<&[f64]>, w: usize) -> Result<Run, SimError> {
    let mut host = match host {
        Hosted::Engine(h) => *h,
        // a sibling's engine, built now, with the sibling's rows (one that does not build or
        // start ran alone: that is its result)
        Hosted::Sibling(sib) => match self::host(s, None) {
            Ok(mut h) => {
                h.adopt(*sib);
                h
            }
            Err(result) => return result,
        },
    };
    if let Some(state) = state {
        if !host.set_stack_state(state) {
            return run_in_engine(s);
        }
    }
    host.resume(k, x, w)
}

/// Steps the members (at most `R::LANES`, of one group) in lanes to the end; each result with
/// its position in the batch.
fn run_group<R: StepKernel>(scenarios: &[&Scenario], plant_arm: &dyn Dynamics, members: Vec<Member>, kept: &mut Option<State<R>>, table: &mut RefTable) -> Vec<(usize, Result<Run, SimError>)> {
    let w = R::LANES;
    debug_assert!(!members.is_empty() && members.len() <= w);
    let alone = |members: Vec<Member>| members.into_iter().map(|m| (m.index, run_in_engine(&scenarios[m.index]))).collect::<Vec<_>>();
    // the group's first run has its engine (its siblings follow it)
    let Hosted::Engine(first) = &members[0].host else {
        return alone(members);
    };
    let settings = first.settings().clone();
    let k_end = first.periods();
    let monitors = first.monitors();
    let Some((trajectory, p, state_len, model_arm)) = first.stack().map(|s| (s.trajectory().clone(), s.num_parameters(), s.state_len(), s.model().clone())) else {
        return alone(members);
    };
    let (Some(model), Some(plant)) = (model_arm.kinematics(), plant_arm.kinematics()) else {
        return alone(members);
    };
    let independent = model_arm.base_parameters().map(|b| b.independent.clone());
    let map = model_arm.base_parameters().map(base_column_map);
    let sh = Shared { model, plant, columns: ProductColumns::new(model, map.as_deref()).ok(), n: plant.dof(), p, monitors, sum_start: std::iter::empty::<f64>().sum() };
    let (n, p) = (sh.n, sh.p);
    let substeps = match settings.integrator {
        Integrator::Rk4 { substeps } => substeps,
        Integrator::Dop853 { .. } => 1,
    };
    let dim = 2 * n + if sh.monitors { 2 } else { 0 };
    let mut st = State::<R>::reuse(kept.take(), &sh);
    // lane i from member i; lanes past the members repeat member 0 (their results are dropped)
    let load = |st: &mut State<R>, lane: usize, m: &Member| {
        let nb = &m.numbers;
        for i in 0..n {
            st.lambda[i].set_lane(lane, nb.lambda[i]);
            st.k_d[i].set_lane(lane, nb.k_d[i]);
        }
        let theta0 = &nb.theta0;
        for j in 0..p {
            st.gamma[j].set_lane(lane, nb.gamma[j]);
            st.theta_true[j].set_lane(lane, m.host.theta_true().map_or(0.0, |t| t[j]));
            st.theta[j].set_lane(lane, theta0.get(j).copied().unwrap_or(0.0));
            st.dtheta[j].set_lane(lane, 0.0);
        }
        st.bound.set_lane(lane, m.host.settings().divergence_bound);
        let x = m.host.state();
        for i in 0..n {
            st.q[i].set_lane(lane, x[i]);
            st.qd[i].set_lane(lane, x[n + i]);
            st.tau[i].set_lane(lane, 0.0);
        }
        for (c, mc) in st.m.iter_mut().enumerate() {
            mc.set_lane(lane, x.get(2 * n + c).copied().unwrap_or(0.0));
        }
    };
    // members whose sizes do not fit the group's run alone
    let mut out = Vec::with_capacity(members.len());
    let mut fitting = Vec::with_capacity(members.len());
    for m in members {
        // (a sibling has its template's structure: equal blanks)
        let engine_fits = match &m.host {
            Hosted::Engine(h) => {
                h.stack().is_some_and(|s| s.num_parameters() == p && s.dof() == n && s.state_len() == state_len && s.theta0().len() == p)
                    && h.monitors() == sh.monitors
                    && h.stack().is_some_and(|s| s.model().kinematics().is_some_and(|k| k.joints.len() == n) && s.model().base_parameters().map(|b| &b.independent) == independent.as_ref())
                    && h.periods() == k_end
            }
            Hosted::Sibling(_) => true,
        };
        let fits = engine_fits
            && m.host.state().len() == dim
            && m.numbers.lambda.len() == n
            && m.numbers.k_d.len() == n
            && m.numbers.gamma.len() == p
            && m.numbers.theta0.len() == p
            && m.host.theta_true().is_none_or(|t| t.len() == p);
        if fits {
            fitting.push(m);
        } else {
            out.push((m.index, run_in_engine(&scenarios[m.index])));
        }
    }
    if fitting.is_empty() {
        *kept = Some(st);
        return out;
    }
    for lane in 0..w {
        load(&mut st, lane, &fitting[lane.min(fitting.len() - 1)]);
    }
    let mut slots: Vec<Option<Member>> = fitting.into_iter().map(Some).collect();
    let time = |k: usize| if k >= k_end { settings.duration } else { k as f64 * settings.period };
    let mut r = Ref { q: vec![0.0; n], qd: vec![0.0; n], qdd: vec![0.0; n] };
    // the reference at every t_k, k = 0..=k_end, shared with the job's other groups (the same
    // trajectory and time grid: the group key has them), evaluated by the first
    let grid = (k_end, n, settings.period.to_bits(), settings.duration.to_bits());
    if table.grid != Some(grid) {
        table.rows.clear();
        // (one allocation: grown row by row, the table took fresh pages of memory several times)
        table.rows.reserve_exact(3 * n * (k_end + 1));
        for k in 0..=k_end {
            trajectory.evaluate(time(k), &mut r.q, &mut r.qd, &mut r.qdd);
            table.rows.extend(r.q.iter().chain(&r.qd).chain(&r.qdd));
        }
        table.grid = Some(grid);
    }
    let mut subs = vec![0.0; substeps];
    let mut row = vec![0.0; 8 * n + 2 * p];
    let mut x = vec![0.0; dim];
    let mut saved = vec![0.0; state_len];
    let mut h_mat = DMatrix::<f64>::zeros(n, n);
    let mut plant_ws = plant.workspace();
    let mut alive = slots.len();
    // k = k_end: the sample at t_end alone, its row logged and the run finished here (as the
    // engine's loop does after its last step)
    for k in 0..=k_end {
        let last = k == k_end;
        let (t0, t1) = (time(k), if last { time(k) } else { time(k + 1) });
        let reference = &table.rows[3 * n * k..3 * n * (k + 1)];
        r.q.copy_from_slice(&reference[..n]);
        r.qd.copy_from_slice(&reference[n..2 * n]);
        r.qdd.copy_from_slice(&reference[2 * n..]);
        let h = (t1 - t0) / substeps as f64;
        for (j, sub) in subs.iter_mut().enumerate() {
            let ta = t0 + j as f64 * h;
            let tb = if j + 1 == substeps { t1 } else { t0 + (j + 1) as f64 * h };
            *sub = tb - ta;
        }
        let times = StepTimes { first: k == 0, dt: if k == 0 { 0.0 } else { t0 - time(k - 1) }, h_period: t1 - t0, substeps: if last { &[] } else { &subs } };
        let ok = if last { last_sample(&mut st, &sh, &r, &times) } else { R::step_fn(&mut st, &sh, &r, &times) };
        let logged = last || k % settings.decimation == 0;
        if !logged && !R::any(R::mask_not(ok)) {
            continue;
        }
        for lane in 0..slots.len() {
            let Some(m) = slots[lane].as_mut() else { continue };
            for i in 0..n {
                x[i] = st.q0[i].lane(lane);
                x[n + i] = st.qd0[i].lane(lane);
            }
            if sh.monitors {
                x[2 * n] = st.m0[0].lane(lane);
                x[2 * n + 1] = st.m0[1].lane(lane);
            }
            let lane_ok = R::mask_lane(ok, lane);
            let log_ok = !logged || lane_ok && {
                // the stack's logged values at t_k: q_ref, qd_ref, qdd_ref, q_meas, qd_hat, tau,
                // tau_cmd, v, theta_hat, (no controller state), adaptation_state (theta^)
                let mut c = 0;
                for part in [&r.q, &r.qd, &r.qdd] {
                    row[c..c + n].copy_from_slice(part);
                    c += n;
                }
                row[c..c + 2 * n].copy_from_slice(&x[..2 * n]);
                c += 2 * n;
                for part in [&st.tau, &st.tau, &st.s] {
                    for v in part.iter() {
                        row[c] = v.lane(lane);
                        c += 1;
                    }
                }
                for _ in 0..2 {
                    for v in &st.theta {
                        row[c] = v.lane(lane);
                        c += 1;
                    }
                }
                // the plant's mass matrix at q_k for the monitors' storage (the plant's own code)
                let h_ok = !sh.monitors || plant.mass_matrix(&mut plant_ws, &x[..n], &mut h_mat).is_ok();
                h_ok && match &mut m.host {
                    Hosted::Engine(e) => e.log_row_given(t0, &x, &row, h_mat.as_slice()),
                    Hosted::Sibling(sib) => {
                        sib.log_row_given(t0, &x, &row, h_mat.as_slice());
                        true
                    }
                }
            };
            if last && lane_ok && log_ok {
                // every row logged, the last one too: the engine finishes the run
                let Some(m) = slots[lane].take() else { continue };
                out.push((m.index, Ok(m.host.complete(k_end, &x, w))));
                alive -= 1;
            } else if !lane_ok || !log_ok {
                // the engine redoes this step alone and ends the run as it would alone
                let Some(m) = slots[lane].take() else { continue };
                let state = (k > 0).then(|| {
                    stack_state(&mut saved, &st.theta0, &st.dtheta0, &st.tau0, n, lane, time(k - 1));
                    &saved[..]
                });
                out.push((m.index, hand_back(&scenarios[m.index], m.host, k, &x, state, w)));
                alive -= 1;
                // the lane now repeats a live lane's run, so it keeps computing ordinary numbers
                if let Some(src) = (0..slots.len()).find(|&j| slots[j].is_some()) {
                    st.copy_lane(lane, src);
                }
            }
        }
        if alive == 0 {
            break;
        }
    }
    *kept = Some(st);
    out
}

/// The engine's run of scenario `s` hosted for the sampled lanes, or its result when it cannot be
/// (it does not build, or does not start: then it ran alone, as [`run_in_engine`] would);
/// `robot` is `build_robot(s)` where the caller has it (else it is built here).
fn host(s: &Scenario, robot: Option<BuiltRobot>) -> Result<HostedRun, Result<Run, SimError>> {
    let cl = match robot {
        Some(robot) => build_loop_given(s, robot),
        None => build_loop(s),
    }
    .map_err(Err)?;
    cl.validate().map_err(Err)?;
    let sim = cl.into_simulation().map_err(Err)?;
    HostedRun::new_sampled(sim)
}

/// The plant's arms made in a batch ([`crate::robot::plant_arms`]), each with the position of
/// the run it was made for; shared by the batch's lane groups (which run in parallel), so a
/// robot section is read and built once per batch. A run whose arms cannot be made gets none
/// (its engine then builds it and reports why, as alone).
#[derive(Default)]
pub(crate) struct ArmsMemo(Mutex<Vec<(usize, PlantArms)>>);

impl ArmsMemo {
    /// The plant's arms of run `i`: those made for a run with the same plant
    /// ([`crate::robot::same_plant`]), else made now (and kept).
    fn get(&self, scenarios: &[&Scenario], i: usize) -> Option<PlantArms> {
        let s = &scenarios[i];
        // a poisoned lock only means another group panicked while holding it; the entries are whole
        let known = self.0.lock().unwrap_or_else(|p| p.into_inner()).iter().find(|(j, _)| same_plant(&scenarios[*j], s)).map(|(_, a)| a.clone());
        if known.is_some() {
            return known;
        }
        // made outside the lock (a URDF parse); two groups may make the same arms at once, and
        // either copy is the same
        let made = plant_arms(s).ok()?;
        self.0.lock().unwrap_or_else(|p| p.into_inner()).push((i, made.clone()));
        Some(made)
    }
}

/// Runs the lane groups of one job of [`slotine_li_jobs`] in turn with the instruction set
/// `isa` (the plant's arms from `arms`, one set of lane buffers for all of them); each result
/// with its position in the batch.
pub(crate) fn run_slotine_li_job(scenarios: &[&Scenario], groups: &[Vec<usize>], isa: Isa, arms: &ArmsMemo, siblings: &AtomicUsize) -> Vec<(usize, Result<Run, SimError>)> {
    if cfg!(debug_assertions) {
        // unoptimised, the step's inlined products and ABAs keep every temporary in its own
        // stack slot (megabytes for 8 lanes): an unoptimised build runs the groups on a thread
        // with room for them (an optimised build needs a few kilobytes)
        let spawned = std::thread::scope(|sc| {
            std::thread::Builder::new().stack_size(512 << 20).spawn_scoped(sc, || run_groups_of(scenarios, groups, isa, arms, siblings)).map(|h| h.join())
        });
        match spawned {
            Ok(Ok(out)) => return out,
            Ok(Err(panic)) => std::panic::resume_unwind(panic),
            Err(_) => {}
        }
    }
    run_groups_of(scenarios, groups, isa, arms, siblings)
}

/// The lane buffers a job keeps from group to group, one per lane width, and its reference.
#[derive(Default)]
struct Kept {
    avx512: Option<State<Lanes<8>>>,
    avx2: Option<State<Lanes<4>>>,
    scalar: Option<State<f64>>,
    table: RefTable,
}

/// The reference `(q_d, q'_d, q''_d)` at each control step `t_k` of a job's time grid, one row
/// per step (about 1.5 % of a batch of short Panda runs when each group evaluated it).
#[derive(Default)]
struct RefTable {
    /// The grid the rows are for: steps, joints, period and duration (bits).
    grid: Option<(usize, usize, u64, u64)>,
    rows: Vec<f64>,
}

fn run_groups_of(scenarios: &[&Scenario], groups: &[Vec<usize>], isa: Isa, arms: &ArmsMemo, siblings: &AtomicUsize) -> Vec<(usize, Result<Run, SimError>)> {
    let mut kept = Kept::default();
    // (sized for every run: a run's result is about 1.8 KB, and growing the list reallocated
    // and copied them)
    let mut out = Vec::with_capacity(groups.iter().map(Vec::len).sum());
    for list in groups {
        out.extend(run_group_of(scenarios, list, isa, arms, &mut kept, siblings));
    }
    out
}

fn run_group_of(scenarios: &[&Scenario], list: &[usize], isa: Isa, arms: &ArmsMemo, kept: &mut Kept, siblings: &AtomicUsize) -> Vec<(usize, Result<Run, SimError>)> {
    let mut out = Vec::with_capacity(list.len());
    // each member's robot from the plant's arms of the batch's first run with its robot section
    // (the URDF read and parsed, its joints locked once per batch, not once per run), with the
    // member's own model
    let robots: Vec<(usize, Option<BuiltRobot>)> = list.iter().map(|&i| (i, arms.get(scenarios, i).and_then(|a| build_robot_from(&scenarios[i], a).ok()))).collect();
    // the plant of the group (the same robot section and URDF file: the same tree and bodies)
    let Some(plant_arm) = robots.first().and_then(|(_, r)| r.as_ref()).map(|r| r.plant.clone()).filter(|p| p.kinematics().is_some()) else {
        return list.iter().map(|&i| (i, run_in_engine(&scenarios[i]))).collect();
    };
    let mut members: Vec<Member> = Vec::with_capacity(list.len());
    // the group's first engine (its position in the batch and among the members): a later run
    // whose scenario differs from its scenario in the numbers alone is its sibling
    let mut template: Option<(usize, usize)> = None;
    for (i, robot) in robots {
        let s = &scenarios[i];
        if let (Some((ti, t)), Some(robot)) = (template, &robot) {
            if let Hosted::Engine(h) = &members[t].host {
                if let Some((sib, numbers)) = same_but_numbers(s, &scenarios[ti]).then(|| sibling_of(s, h, robot)).flatten() {
                    members.push(Member { index: i, host: Hosted::Sibling(Box::new(sib)), numbers });
                    siblings.fetch_add(1, Ordering::Relaxed);
                    continue;
                }
            }
        }
        match host(s, robot) {
            Ok(host) => match slotine_li_numbers(&scenarios[i], &host) {
                Some(numbers) => {
                    if template.is_none() {
                        template = Some((i, members.len()));
                    }
                    members.push(Member { index: i, host: Hosted::Engine(Box::new(host)), numbers })
                }
                None => {
                    let x = host.state().to_vec();
                    out.push((i, host.resume(0, &x, 1)));
                }
            },
            Err(result) => out.push((i, result)),
        }
    }
    if !members.is_empty() {
        let plant = plant_arm.as_ref();
        out.extend(match isa {
            Isa::Avx512 => run_group::<Lanes<8>>(scenarios, plant, members, &mut kept.avx512, &mut kept.table),
            Isa::Avx2 => run_group::<Lanes<4>>(scenarios, plant, members, &mut kept.avx2, &mut kept.table),
            Isa::Scalar => members.into_iter().flat_map(|m| run_group::<f64>(scenarios, plant, vec![m], &mut kept.scalar, &mut kept.table)).collect(),
        });
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A sampled Slotine-Li scenario on the package's demo arm.
    fn keyed(offset: f64, lambda: f64) -> Scenario {
        let text = format!(
            "duration = 0.01\n[robot]\nkind = \"urdf\"\nurdf = \"demo_arm.urdf\"\n[model]\nparameterisation = \"base\"\n\
             [controller]\nkind = \"slotine_li\"\nlambda = {lambda:?}\nkd = 5\n[adaptation]\nkind = \"gradient\"\ngamma = 0.5\n\
             [trajectory]\nkind = \"sinusoid\"\noffset = {offset:?}\namplitude = 0.3\nfrequency = 0.5\n[sampling]\nmode = \"sampled\"\nperiod = 0.001\n"
        );
        Scenario::from_toml_str(&text, std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../../python/adaptarm/data"))).expect("a valid scenario")
    }

    /// Runs share a key when only their own numbers differ, and not when anything the group
    /// shares does, to the bit (0 and -0 too).
    /// Two runs are siblings when they differ in the numbers alone (of the same shape), and not
    /// when anything else differs.
    #[test]
    fn siblings_differ_in_their_numbers_alone() {
        let a = keyed(0.1, 4.0);
        let v = |pairs: &[(&str, toml::Value)]| a.with_values(pairs).expect("valid values");
        let list = |x: &[f64]| toml::Value::Array(x.iter().map(|v| toml::Value::Float(*v)).collect());
        let num = toml::Value::Float;
        let numbers = v(&[
            ("name", toml::Value::String("another".into())),
            ("controller.lambda", num(7.0)),
            ("controller.kd", num(3.0)),
            ("adaptation.gamma", num(0.2)),
            ("model.parameter_scale", num(1.4)),
        ]);
        assert!(same_but_numbers(&a, &a) && same_but_numbers(&numbers, &a) && same_but_numbers(&a, &numbers));
        let with_q = |q: f64| v(&[("initial.q", num(q))]);
        assert!(same_but_numbers(&with_q(0.2), &with_q(-0.3)), "initial.q given in both");
        for (what, other) in [
            ("initial.q given in one", with_q(0.2)),
            ("a per-joint list for one number", v(&[("controller.kd", list(&[5.0; 4]))])),
            ("the bound", v(&[("output.divergence_bound", num(7.0))])),
            ("the seed", v(&[("seed", toml::Value::Integer(3))])),
            ("the trajectory", keyed(0.2, 4.0)),
            ("the duration", v(&[("duration", num(0.02))])),
            ("the metrics", v(&[("output.metrics_after", num(0.005))])),
        ] {
            assert!(!same_but_numbers(&other, &a), "{what}");
        }
    }

    #[test]
    fn the_group_key_holds_what_a_group_shares_to_the_bit() {
        let key = |s: &Scenario| slotine_li_key(s).expect("the lane structure");
        let base = keyed(0.25, 10.0);
        assert_eq!(key(&base), key(&keyed(0.25, 10.0)));
        assert_eq!(key(&base), key(&keyed(0.25, 12.0)), "the gains are each run's own");
        assert_ne!(key(&base), key(&keyed(0.25f64.next_up(), 10.0)), "the trajectory is shared");
        assert_ne!(key(&keyed(0.0, 10.0)), key(&keyed(-0.0, 10.0)), "the trajectory's bits are shared");
        let mut moved = base.clone();
        moved.base_dir = moved.base_dir.join("elsewhere");
        assert_ne!(key(&base), key(&moved), "the URDF's path is shared");
        let mut longer = base.clone();
        longer.duration = 0.02;
        assert_ne!(key(&base), key(&longer), "the time grid is shared");
        let mut computed = base.clone();
        computed.sampling.mode = ModeKind::Continuous;
        assert!(slotine_li_key(&computed).is_none(), "a continuous run is not of the lane structure");
    }

    /// Every run in exactly one group of at most `w` runs of one key, in input order within it;
    /// each job up to [`JOB_GROUPS`] groups of one key, the sizes of a key's jobs never growing,
    /// and its last `4 threads` groups jobs of one group.
    #[test]
    fn groups_and_jobs_keep_keys_apart_and_every_run_once() {
        // key "a": the even runs below 14 and every run from 14 on (300); key "b": the odd runs
        // below 14 (7); given in reverse order
        let keyed: Vec<(String, usize)> = (0..307).rev().map(|i| (if i % 2 == 0 || i >= 14 { "a" } else { "b" }.to_string(), i)).collect();
        let key_of = |i: usize| if i % 2 == 0 || i >= 14 { "a" } else { "b" };
        for (w, threads) in [(4, 1), (4, 2), (8, 2), (1, 1)] {
            let jobs = slotine_li_jobs(keyed.clone(), w, threads);
            let mut seen = vec![0; 307];
            for job in &jobs {
                assert!(!job.is_empty() && job.len() <= JOB_GROUPS, "w {w}: {} groups in a job", job.len());
                let key = key_of(job[0][0]);
                for g in job {
                    assert!(!g.is_empty() && g.len() <= w, "w {w}: a group of {}", g.len());
                    assert!(g.windows(2).all(|p| p[0] < p[1]), "w {w}: input order in a group");
                    for &i in g {
                        assert_eq!(key_of(i), key, "w {w}: one key per job");
                        seen[i] += 1;
                    }
                }
            }
            assert!(seen.iter().all(|&c| c == 1), "w {w}: every run once");
            let a_jobs = jobs.iter().filter(|j| key_of(j[0][0]) == "a").count();
            let a_groups: usize = jobs.iter().filter(|j| key_of(j[0][0]) == "a").map(Vec::len).sum();
            // key "a" has 7 runs below 14 and 293 from 14 on: 300 in all
            assert_eq!(a_groups, 300usize.div_ceil(w));
            assert!(a_jobs >= (8 * threads).min(a_groups), "w {w}, {threads} threads: {a_jobs} jobs for {a_groups} groups");
            let a_sizes: Vec<usize> = jobs.iter().filter(|j| key_of(j[0][0]) == "a").map(Vec::len).collect();
            assert!(a_sizes.windows(2).all(|p| p[0] >= p[1]), "w {w}: sizes {a_sizes:?} grow");
            let singles = a_sizes.iter().rev().take_while(|&&n| n == 1).count();
            assert!(singles >= (4 * threads).min(a_groups), "w {w}, {threads} threads: the last {singles} jobs of one group, of {a_sizes:?}");
            if a_groups >= 16 * threads {
                assert!(jobs.iter().any(|j| j.len() > 1), "w {w}: jobs of several groups");
            }
        }
    }
}
