//! The cooperative adaptive controller of several arms carrying one rigid object: the project's
//! reconstruction of Zribi & Ahmad 1991, Theorem 1 (the paper's control law is not legible),
//! with its switching sigma-modification of Theorem 2 and every robust modification of the
//! registry through the arms' and the object's [`AdaptationLaw`]s.
//!
//! # Block
//!
//! * Inputs per step: time; every arm's measured joint positions and velocities (concatenated,
//!   arm after arm); in sampled use with an internal-force loop, the measured grasp wrenches
//!   ([`LoopController::set_extra_measurement`]).
//! * Output: every arm's joint torques (concatenated).
//! * State: `z = [x_law,1 .. x_law,N, x_law,o, q_plan (reference = "joint"), D]`: the arms' and the
//!   object's adaptation-law states, the planned joint motion of the joint-reference variant, and
//!   the dissipation integral `D = int sum_i s_i^T K_i s_i + s_o^T K_o s_o dt` (for the
//!   certificate). Sampled use advances it by forward Euler over the time since the previous step
//!   (zero-order hold on the torque), as the single-arm stack does.
//! * At `t = 0`: the estimates start at `a_i^(0)`, `a_o^(0)`; the joint plan starts at the inverse
//!   kinematics of the desired grasp poses from the measured configuration; `D(0) = 0`.
//!
//! # Math (the project's formulation; SPEC.md section 3)
//!
//! ```text
//! object:    pose from arm 1's grasp frame, nu = [v; w] from its twist (rigid grasp)
//!            e_o, nu_r, nu_r' (pose.rs),   s_o = nu - nu_r
//! wrench:    W_d = Y_o(R, nu, nu_r, nu_r') a_o^ - K_o s_o
//!            F_d = G^+_W W_d + F_int^d           (load shares; squeeze in the null space of G)
//! consistent references (reference = "consistent"):
//!            J_i q'_ir = G_i^T nu_r               (damped pseudo-inverse + null space, reference.rs)
//!            q''_ir = d/dt q'_ir exactly          (with (G_i^T)' nu_r and J_i')
//! joint references (reference = "joint", the paper's):
//!            q_id' = J#(q_id) (G_i^T(R_d) nu_d - K_c e_g(q_id)) + N z    (planned by closed-loop IK)
//!            q'_ir = q_id' - Lambda_i (q_i - q_id),  q''_ir = q_id'' - Lambda_i (q'_i - q_id')
//! arms:      s_i = q'_i - q'_ir
//!            tau_i = Y_i(q_i, q'_i, q'_ir, q''_ir) a_i^ - K_i s_i + J_i^T F_id
//!                    [+ J_i^T (P (K_F e_F + x_I))_i,  e_F = F_int^d - P F_measured,
//!                     x_I' = K_FI e_F                 internal-force loop, sampled]
//! laws:      a_i^' = -Gamma_i Y_i^T s_i,  a_o^' = -Gamma_o Y_o^T s_o   (+ robust modifications)
//! ```
//!
//! With `V = sum_i s_i^T H_i s_i / 2 + s_o^T M_o s_o / 2 + sum_i a~_i^T Gamma_i^-1 a~_i / 2 +
//! a~_o^T Gamma_o^-1 a~_o / 2` and the rigid grasp `J_i q'_i = G_i^T nu`,
//!
//! ```text
//! V' = -sum_i s_i^T K_i s_i - s_o^T K_o s_o + sum_i (G_i^T nu_r - J_i q'_ir)^T (F_id - F_i)
//! ```
//!
//! The last term vanishes for consistent references (`J_i s_i = G_i^T s_o`: the internal wrench
//! does no work on a consistent motion); the joint variant leaves it, and the certificate reports
//! its integral. The internal-force loop adds `s_i^T J_i^T (P x)_i = s_o^T G P x = 0` on
//! consistent references, so `V'` is unchanged. No joint acceleration is measured and no inertia
//! matrix is inverted; the consistent variant solves with `J_i` (an `m x m` Cholesky per arm),
//! the joint variant only in its planner.
//!
//! # References
//!
//! Zribi & Ahmad 1991, "Robust adaptive control of multiple robots in cooperative motion using
//! sigma modification" (ICRA), Theorems 1 and 2; Slotine & Li 1987 (the sliding variables and
//! regressors); Walker, Freeman & Marcus 1991 (load distribution and internal forces); Siciliano
//! & Khatib (eds.) 2016, *Springer Handbook of Robotics*, ch. 39 "Cooperative manipulation".

use std::sync::Arc;

use adaptarm_dynamics::{Dynamics, Workspace};
use nalgebra::{DMatrix, Vector3};

use crate::adaptation::{AdaptationInputs, AdaptationLaw};
use crate::cooperative::grasp::{grasp_transpose_apply, grasp_transpose_dot_apply, LoadDistribution};
use crate::cooperative::kinematics::ArmKinematics;
use crate::cooperative::linalg::{mat_t_vec, mat_vec};
use crate::cooperative::object::RigidObject;
use crate::cooperative::object_trajectory::ObjectTrajectory;
use crate::cooperative::pose::{Pose, TaskSpace, TrackingError};
use crate::cooperative::reference::ReferenceSolver;
use crate::error::ControlError;
use crate::loop_controller::{ControllerInfo, LoopController};

/// How the arms' reference velocities are made.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ReferenceVariant {
    /// `J_i q'_ir = G_i^T nu_r` (the project's: `V'` exactly `-sum s^T K s - s_o^T K_o s_o`).
    Consistent,
    /// The paper's: joint references from inverse kinematics of the desired grasp poses,
    /// planned by closed-loop inverse kinematics with gain `clik_gain` (1/s).
    Joint {
        /// The planner's gain `K_c` on its own grasp-pose error.
        clik_gain: f64,
    },
}

impl ReferenceVariant {
    /// `"consistent"` or `"joint"`.
    pub fn name(&self) -> &'static str {
        match self {
            ReferenceVariant::Consistent => "consistent",
            ReferenceVariant::Joint { .. } => "joint",
        }
    }
}

/// One arm of the cooperative controller.
#[derive(Debug)]
pub struct CooperativeArm {
    /// Its name (joint and parameter names are prefixed `name/`).
    pub name: String,
    /// The controller's model of the arm (its Slotine-Li regressor; its parameters are the
    /// default `a_i^(0)`).
    pub model: Arc<dyn Dynamics>,
    /// Its grasp frame and base placement.
    pub kinematics: ArmKinematics,
    /// The grasp frame's pose in the object frame.
    pub grasp: Pose,
    /// `K_i` (diagonal, `n`).
    pub kd: Vec<f64>,
    /// `Lambda_i` (diagonal, `n`; the joint variant).
    pub lambda: Vec<f64>,
    /// The arm's adaptation law (`None`: fixed `a_i^`).
    pub law: Option<Box<dyn AdaptationLaw>>,
    /// `a_i^(0)`; default the model's parameters.
    pub theta0: Option<Vec<f64>>,
    /// The posture a redundant arm's null space pulls to, and the inverse kinematics' seed.
    pub posture: Vec<f64>,
    /// The null-space gain (1/s).
    pub null_space_gain: f64,
}

/// The object side of the cooperative controller.
#[derive(Debug)]
pub struct CooperativeObject {
    /// The object's equation of motion (its regressor).
    pub model: RigidObject,
    /// `a_o^(0)`.
    pub theta0: Vec<f64>,
    /// The object's adaptation law (`None`: fixed `a_o^`).
    pub law: Option<Box<dyn AdaptationLaw>>,
    /// `Lambda_o` (diagonal, `m`).
    pub lambda: Vec<f64>,
    /// `K_o` (diagonal, `m`).
    pub kd: Vec<f64>,
}

/// Everything a [`CooperativeController`] is made of.
#[derive(Debug)]
pub struct CooperativeParts {
    /// Planar or spatial.
    pub space: TaskSpace,
    /// The arms, in order (arm 1 gives the object's measured pose).
    pub arms: Vec<CooperativeArm>,
    /// The object.
    pub object: CooperativeObject,
    /// The desired object motion.
    pub trajectory: Arc<dyn ObjectTrajectory>,
    /// Consistent or joint references.
    pub reference: ReferenceVariant,
    /// The load shares `s_i` of `G^+_W` (one per arm).
    pub load_shares: Vec<f64>,
    /// The moment scale `l` of `G^+_W` (m).
    pub moment_scale: f64,
    /// The squeeze `sigma` (N, > 0 compresses).
    pub squeeze: f64,
    /// The internal-force loop's proportional gain `K_F` (0: none; sampled use only).
    pub internal_force_gain: f64,
    /// The internal-force loop's integral gain `K_FI` (1/s; 0: none; sampled use only). The
    /// proportional loop alone leaves an offset (the arms' parameter errors load the grasps;
    /// with the measurement one sample old, `K_F < 1` divides it only by `1 + K_F`); the integral
    /// removes it.
    pub internal_force_integral_gain: f64,
    /// The pseudo-inverse's damping `lambda` (0: exact).
    pub damping: f64,
}

/// One arm's run-time part.
#[derive(Debug)]
struct Arm {
    name: String,
    n: usize,
    p: usize,
    /// Offsets of its joints in `q` and of its parameters in `theta^`.
    qo: usize,
    po: usize,
    /// Offset and length of its law state in `z`.
    zo: usize,
    nz: usize,
    model: Arc<dyn Dynamics>,
    ws: Workspace,
    kin: ArmKinematics,
    plan_kin: ArmKinematics,
    grasp: Pose,
    kd: Vec<f64>,
    lambda: Vec<f64>,
    law: Option<Box<dyn AdaptationLaw>>,
    theta0: Vec<f64>,
    solver: ReferenceSolver,
    phi: DMatrix<f64>,
    theta_hat: Vec<f64>,
    plan_track: TrackingError,
    qd_plan: Vec<f64>,
    qdd_plan: Vec<f64>,
    w: Vec<f64>,
    w_dot: Vec<f64>,
    jt: Vec<f64>,
}

/// The cooperative adaptive controller (see the module documentation).
#[derive(Debug)]
pub struct CooperativeController {
    space: TaskSpace,
    m: usize,
    n: usize,
    arms: Vec<Arm>,
    object: RigidObject,
    object_law: Option<Box<dyn AdaptationLaw>>,
    object_theta0: Vec<f64>,
    object_lambda: Vec<f64>,
    object_kd: Vec<f64>,
    /// Offset and length of the object law's state; offset of the plan; offset of `D`.
    zo_object: usize,
    nz_object: usize,
    zo_plan: usize,
    zo_dissipation: usize,
    nz: usize,
    trajectory: Arc<dyn ObjectTrajectory>,
    reference: ReferenceVariant,
    distribution: LoadDistribution,
    squeeze: f64,
    internal_force_gain: f64,
    internal_force_integral_gain: f64,
    /// `x_I`, the internal-force loop's integral (`N m`), and the error at the last sample.
    force_integral: Vec<f64>,
    force_error: Vec<f64>,
    damping: f64,
    /// The configuration holding the desired start pose, and its consistent velocity.
    q_start: Vec<f64>,
    qd_start: Vec<f64>,
    // sampled state
    z: Vec<f64>,
    dz: Vec<f64>,
    t_last: f64,
    started: bool,
    // outputs and scratch of the last evaluation
    pose: Pose,
    pose_d: Pose,
    nu: Vec<f64>,
    nu_d: Vec<f64>,
    acc_d: Vec<f64>,
    track: TrackingError,
    s_o: Vec<f64>,
    phi_o: DMatrix<f64>,
    theta_o: Vec<f64>,
    w_d: Vec<f64>,
    r: Vec<Vector3<f64>>,
    f_d: Vec<f64>,
    f_int_d: Vec<f64>,
    f_meas: Vec<f64>,
    has_measurement: bool,
    /// The joint positions and velocities of the last evaluation (the sensors' outputs), logged.
    q_meas: Vec<f64>,
    qd_meas: Vec<f64>,
    df: Vec<f64>,
    s: Vec<f64>,
    qd_r: Vec<f64>,
    qdd_r: Vec<f64>,
    mismatch: Vec<f64>,
    tau: Vec<f64>,
    dissipation_rate: f64,
    empty: DMatrix<f64>,
    dz_eval: Vec<f64>,
}

fn bad(name: &str, value: String, allowed: &str) -> ControlError {
    ControlError::BadOption { name: name.into(), value, allowed: allowed.into() }
}

fn gains(name: &str, v: &[f64], len: usize) -> Result<(), ControlError> {
    if v.len() != len {
        return Err(ControlError::Shape { argument: name.into(), expected: format!("({len},)"), actual: format!("({},)", v.len()) });
    }
    if let Some((i, x)) = v.iter().enumerate().find(|(_, x)| !(x.is_finite() && **x > 0.0)) {
        return Err(bad(&format!("{name}[{i}]"), x.to_string(), "a finite number > 0"));
    }
    Ok(())
}

impl CooperativeController {
    /// Checks the parts against each other, solves the inverse kinematics of the desired start
    /// pose and allocates everything the controller will need.
    ///
    /// # Errors
    ///
    /// [`ControlError::Shape`] for parts of different sizes (gains, laws, shares, a grasp frame
    /// in another task space); [`ControlError::BadOption`] for gains that are not `> 0`, a law
    /// that needs the arm's torque (composite adaptation: in a closed chain the contact wrench
    /// enters it), a desired start pose an arm cannot reach (the inverse kinematics' residual
    /// above `1e-9`), or grasps that do not hold the object.
    pub fn new(parts: CooperativeParts) -> Result<Self, ControlError> {
        let CooperativeParts { space, arms: arm_parts, object, trajectory, reference, load_shares, moment_scale, squeeze, internal_force_gain, internal_force_integral_gain, damping } = parts;
        let m = space.dim();
        let na = arm_parts.len();
        if na == 0 {
            return Err(ControlError::Shape { argument: "arms".into(), expected: "at least one arm".into(), actual: "none".into() });
        }
        if load_shares.len() != na {
            return Err(ControlError::Shape { argument: "load shares".into(), expected: format!("({na},)"), actual: format!("({},)", load_shares.len()) });
        }
        if !(squeeze.is_finite()) {
            return Err(bad("squeeze", squeeze.to_string(), "a finite force (N)"));
        }
        if !(internal_force_gain.is_finite() && internal_force_gain >= 0.0) {
            return Err(bad("internal_force_gain", internal_force_gain.to_string(), "a finite number >= 0"));
        }
        if !(internal_force_integral_gain.is_finite() && internal_force_integral_gain >= 0.0) {
            return Err(bad("internal_force_integral_gain", internal_force_integral_gain.to_string(), "a finite rate >= 0 (1/s)"));
        }
        if let ReferenceVariant::Joint { clik_gain } = reference {
            if !(clik_gain.is_finite() && clik_gain > 0.0) {
                return Err(bad("clik_gain", clik_gain.to_string(), "a finite gain > 0 (1/s)"));
            }
        }
        if object.model.space() != space {
            return Err(bad("object", object.model.space().name().into(), &format!("an object in the {} task space", space.name())));
        }
        gains("object.lambda", &object.lambda, m)?;
        gains("object.kd", &object.kd, m)?;
        let p_o = object.model.num_parameters();
        if object.theta0.len() != p_o {
            return Err(ControlError::Shape { argument: "object theta0".into(), expected: format!("({p_o},)"), actual: format!("({},)", object.theta0.len()) });
        }
        let check_law = |name: &str, law: &Option<Box<dyn AdaptationLaw>>, p: usize| -> Result<(), ControlError> {
            if let Some(l) = law {
                if l.num_parameters() != p {
                    return Err(ControlError::Shape { argument: format!("{name} adaptation law parameters"), expected: format!("({p},)"), actual: format!("({},)", l.num_parameters()) });
                }
                if l.needs_filter_inputs() {
                    return Err(bad(
                        &format!("{name} adaptation"),
                        format!("\"{}\"", l.name()),
                        "a law that needs no filtered torque (gradient, pi): composite adaptation's prediction error uses the arm's torque, which in a closed chain also carries the contact wrench",
                    ));
                }
            }
            Ok(())
        };
        check_law("object", &object.law, p_o)?;
        let (mut qo, mut po, mut zo) = (0, 0, 0);
        let mut arms = Vec::with_capacity(na);
        for a in arm_parts {
            let n = a.model.dof();
            let p = a.model.num_parameters();
            if a.kinematics.dof() != n {
                return Err(ControlError::Shape { argument: format!("{} kinematics joints", a.name), expected: format!("({n},)"), actual: format!("({},)", a.kinematics.dof()) });
            }
            if a.kinematics.space() != space {
                return Err(bad(&format!("{} task space", a.name), a.kinematics.space().name().into(), &format!("the {} task space of the other arms and the object", space.name())));
            }
            gains(&format!("{}.kd", a.name), &a.kd, n)?;
            if matches!(reference, ReferenceVariant::Joint { .. }) {
                gains(&format!("{}.lambda", a.name), &a.lambda, n)?;
            }
            check_law(&a.name, &a.law, p)?;
            let theta0 = match a.theta0 {
                Some(t) => {
                    if t.len() != p {
                        return Err(ControlError::Shape { argument: format!("{} theta0", a.name), expected: format!("({p},)"), actual: format!("({},)", t.len()) });
                    }
                    t
                }
                None => a.model.parameters(),
            };
            let solver = ReferenceSolver::new(m, n, damping, a.null_space_gain, &a.posture)?;
            let nz = a.law.as_ref().map_or(0, |l| l.state_dim());
            let ws = a.model.workspace();
            arms.push(Arm {
                name: a.name,
                n,
                p,
                qo,
                po,
                zo,
                nz,
                ws,
                plan_kin: a.kinematics.clone(),
                kin: a.kinematics,
                grasp: a.grasp,
                kd: a.kd,
                lambda: a.lambda,
                law: a.law,
                theta0,
                solver,
                phi: DMatrix::zeros(n, p),
                theta_hat: vec![0.0; p],
                plan_track: TrackingError::new(m),
                qd_plan: vec![0.0; n],
                qdd_plan: vec![0.0; n],
                w: vec![0.0; m],
                w_dot: vec![0.0; m],
                jt: vec![0.0; n],
                model: a.model,
            });
            qo += n;
            po += p;
            zo += nz;
        }
        let n_total = qo;
        let zo_object = zo;
        let nz_object = object.law.as_ref().map_or(0, |l| l.state_dim());
        let zo_plan = zo_object + nz_object;
        let n_plan = if matches!(reference, ReferenceVariant::Joint { .. }) { n_total } else { 0 };
        let zo_dissipation = zo_plan + n_plan;
        let nz = zo_dissipation + 1;
        let mut ctrl = CooperativeController {
            space,
            m,
            n: n_total,
            object_law: object.law,
            object_theta0: object.theta0,
            object_lambda: object.lambda,
            object_kd: object.kd,
            object: object.model,
            zo_object,
            nz_object,
            zo_plan,
            zo_dissipation,
            nz,
            trajectory,
            reference,
            distribution: LoadDistribution::new(space, &load_shares, moment_scale)?,
            squeeze,
            internal_force_gain,
            internal_force_integral_gain,
            force_integral: vec![0.0; na * m],
            force_error: vec![0.0; na * m],
            damping,
            q_start: vec![0.0; n_total],
            qd_start: vec![0.0; n_total],
            z: vec![0.0; nz],
            dz: vec![0.0; nz],
            t_last: 0.0,
            started: false,
            pose: Pose::IDENTITY,
            pose_d: Pose::IDENTITY,
            nu: vec![0.0; m],
            nu_d: vec![0.0; m],
            acc_d: vec![0.0; m],
            track: TrackingError::new(m),
            s_o: vec![0.0; m],
            phi_o: DMatrix::zeros(m, p_o),
            theta_o: vec![0.0; p_o],
            w_d: vec![0.0; m],
            r: vec![Vector3::zeros(); na],
            f_d: vec![0.0; na * m],
            f_int_d: vec![0.0; na * m],
            f_meas: vec![0.0; na * m],
            has_measurement: false,
            q_meas: vec![0.0; n_total],
            qd_meas: vec![0.0; n_total],
            df: vec![0.0; na * m],
            s: vec![0.0; n_total],
            qd_r: vec![0.0; n_total],
            qdd_r: vec![0.0; n_total],
            mismatch: vec![0.0; na * m],
            tau: vec![0.0; n_total],
            dissipation_rate: 0.0,
            empty: DMatrix::zeros(0, 0),
            dz_eval: vec![0.0; nz],
            arms,
        };
        // the configuration that holds the desired start pose, by inverse kinematics from the
        // postures, and its consistent velocity
        let (start, nu6, _) = ctrl.trajectory.evaluate(0.0);
        let mut nu0 = vec![0.0; m];
        space.select(&nu6, &mut nu0);
        let mut g = vec![0.0; m];
        for a in &mut ctrl.arms {
            let target = start.compose(&a.grasp);
            let seed = a.solver.posture().to_vec();
            let (q, residual) = a.kin.inverse_kinematics(&target, &seed)?;
            if residual > 1e-9 {
                return Err(bad(
                    &format!("{} grasp", a.name),
                    format!("the grasp of the object's desired start pose, out of reach (inverse kinematics' closest residual {residual:.3e})"),
                    "a grasp pose the arm reaches (move the base, the object or the grasp, or give a posture near a solution)",
                ));
            }
            ctrl.q_start[a.qo..a.qo + a.n].copy_from_slice(&q);
            grasp_transpose_apply(space, &(start.rot * a.grasp.pos), &nu0, &mut g);
            let mut qd = vec![0.0; a.n];
            a.solver.solve_velocity(&a.kin.jacobian, &q, &g, &mut qd)?;
            ctrl.qd_start[a.qo..a.qo + a.n].copy_from_slice(&qd);
        }
        Ok(ctrl)
    }

    /// The task space.
    pub fn space(&self) -> TaskSpace {
        self.space
    }

    /// Number of arms.
    pub fn arms(&self) -> usize {
        self.arms.len()
    }

    /// The reference variant.
    pub fn reference(&self) -> ReferenceVariant {
        self.reference
    }

    /// The arms' names.
    pub fn arm_names(&self) -> Vec<String> {
        self.arms.iter().map(|a| a.name.clone()).collect()
    }

    /// The configuration (all arms) that holds the desired start pose.
    pub fn start_configuration(&self) -> &[f64] {
        &self.q_start
    }

    /// `theta^` (arms, then the object) of the last evaluation.
    pub fn theta_hat_into(&self, out: &mut [f64]) {
        for a in &self.arms {
            out[a.po..a.po + a.p].copy_from_slice(&a.theta_hat);
        }
        let po: usize = self.arms.iter().map(|a| a.p).sum();
        out[po..po + self.theta_o.len()].copy_from_slice(&self.theta_o);
    }

    /// The sliding variables `s_i` (all arms) and `s_o` of the last evaluation.
    pub fn sliding(&self) -> (&[f64], &[f64]) {
        (&self.s, &self.s_o)
    }

    /// The desired grasp wrenches `F_d` (`N m`) of the last evaluation.
    pub fn desired_wrenches(&self) -> &[f64] {
        &self.f_d
    }

    /// Lengths of the parts of `z`: arm laws, object law, plan, dissipation.
    pub fn state_layout(&self) -> (usize, usize, usize, usize) {
        (self.zo_object, self.nz_object, self.zo_dissipation - self.zo_plan, 1)
    }

    /// The initial state `z(0)`: laws at `a^(0)`, the joint plan at the inverse kinematics of
    /// the desired grasp poses at `t0` from `q0`, `D = 0`.
    fn initial_state(&mut self, t0: f64, q0: &[f64], z0: &mut [f64]) -> Result<(), ControlError> {
        z0.fill(0.0);
        for a in &self.arms {
            if let Some(law) = &a.law {
                law.initial_state(&a.theta0, &mut z0[a.zo..a.zo + a.nz]);
            }
        }
        if let Some(law) = &self.object_law {
            law.initial_state(&self.object_theta0, &mut z0[self.zo_object..self.zo_object + self.nz_object]);
        }
        if matches!(self.reference, ReferenceVariant::Joint { .. }) {
            let (pose_d, _, _) = self.trajectory.evaluate(t0);
            for a in &mut self.arms {
                let target = pose_d.compose(&a.grasp);
                let (q, residual) = a.plan_kin.inverse_kinematics(&target, &q0[a.qo..a.qo + a.n])?;
                if residual > 1e-9 {
                    return Err(bad(&format!("{} grasp", a.name), format!("a desired grasp out of reach at t = {t0} (residual {residual:.3e})"), "a reachable desired motion"));
                }
                z0[self.zo_plan + a.qo..self.zo_plan + a.qo + a.n].copy_from_slice(&q);
            }
        }
        Ok(())
    }

    /// Every output and `z'` (into `dz`) at `(t, q, q', z)` (see the module documentation).
    fn evaluate(&mut self, t: f64, q: &[f64], qd: &[f64], z: &[f64], dz: &mut [f64]) -> Result<(), ControlError> {
        if q.len() == self.q_meas.len() && qd.len() == self.qd_meas.len() {
            self.q_meas.copy_from_slice(q);
            self.qd_meas.copy_from_slice(qd);
        }
        let space = self.space;
        let m = self.m;
        // desired object motion
        self.pose_d = self.trajectory.evaluate_task(space, t, &mut self.nu_d, &mut self.acc_d);
        // every grasp frame
        for a in &mut self.arms {
            a.kin.update(&q[a.qo..a.qo + a.n], &qd[a.qo..a.qo + a.n])?;
        }
        // the object's pose and twist from arm 1's grasp frame
        let a0 = &self.arms[0];
        let rot = a0.kin.placement.rot * a0.grasp.rot.transpose();
        let r0 = rot * a0.grasp.pos;
        self.pose = Pose::new(rot, a0.kin.placement.pos - r0);
        let (v_g, w) = space.split(&a0.kin.twist);
        space.join(&(v_g - w.cross(&r0)), &w, &mut self.nu);
        // tracking error, s_o, the required object wrench W_d = Y_o a_o^ - K_o s_o
        self.track.evaluate(space, &self.pose, &self.nu, &self.pose_d, &self.nu_d, &self.acc_d, &self.object_lambda);
        for k in 0..m {
            self.s_o[k] = self.nu[k] - self.track.nu_r[k];
        }
        self.object.regressor(&self.pose.rot, &self.nu, &self.track.nu_r, &self.track.nu_r_dot, &mut self.phi_o)?;
        let zo = &z[self.zo_object..self.zo_object + self.nz_object];
        match &self.object_law {
            Some(law) => {
                let inputs = AdaptationInputs { t, phi: &self.phi_o, v: &self.s_o, y_p: &self.empty, y_g: &self.empty, tau: &[] };
                law.theta_hat(zo, &inputs, &mut self.theta_o);
            }
            None => self.theta_o.copy_from_slice(&self.object_theta0),
        }
        let p_o = self.theta_o.len();
        let phi_o = self.phi_o.as_slice();
        for k in 0..m {
            let y: f64 = (0..p_o).map(|j| phi_o[j * m + k] * self.theta_o[j]).sum();
            self.w_d[k] = y - self.object_kd[k] * self.s_o[k];
        }
        // load distribution and squeeze
        for (i, a) in self.arms.iter().enumerate() {
            self.r[i] = self.pose.rot * a.grasp.pos;
        }
        self.distribution.set_grasps(&self.r)?;
        self.distribution.distribute(&self.w_d, &mut self.f_d);
        self.distribution.squeeze(self.squeeze, &mut self.f_int_d);
        for (f, fi) in self.f_d.iter_mut().zip(&self.f_int_d) {
            *f += fi;
        }
        // the internal-force loop: e_F = F_int^d - P F_measured, P (K_F e_F + x_I)
        let force_loop = self.has_force_loop() && self.has_measurement;
        if force_loop {
            self.force_error.copy_from_slice(&self.f_meas);
            self.distribution.project_internal(&mut self.force_error);
            for (e, fi) in self.force_error.iter_mut().zip(&self.f_int_d) {
                *e = fi - *e;
            }
            for ((d, e), xi) in self.df.iter_mut().zip(&self.force_error).zip(&self.force_integral) {
                *d = self.internal_force_gain * e + xi;
            }
            self.distribution.project_internal(&mut self.df);
        }
        // arms
        let w_obj = space.split(&self.nu).1;
        let (pose_d, nu_d, acc_d) = (self.pose_d, &self.nu_d, &self.acc_d);
        let w_d_obj = space.split(nu_d).1;
        let mut dissipation = 0.0;
        for (i, a) in self.arms.iter_mut().enumerate() {
            let (qo, n) = (a.qo, a.n);
            let (qi, qdi) = (&q[qo..qo + n], &qd[qo..qo + n]);
            let (qd_r, qdd_r) = (&mut self.qd_r[qo..qo + n], &mut self.qdd_r[qo..qo + n]);
            // G_i^T nu_r and its derivative along the motion
            grasp_transpose_apply(space, &self.r[i], &self.track.nu_r, &mut a.w);
            grasp_transpose_apply(space, &self.r[i], &self.track.nu_r_dot, &mut a.w_dot);
            let mut extra = [0.0; 6];
            grasp_transpose_dot_apply(space, &self.r[i], &w_obj, &self.track.nu_r, &mut extra[..m]);
            for k in 0..m {
                a.w_dot[k] += extra[k];
            }
            match self.reference {
                ReferenceVariant::Consistent => {
                    a.solver.solve(&a.kin.jacobian, &a.kin.jacobian_dot, qi, qdi, &a.w, &a.w_dot, qd_r, qdd_r)?;
                }
                ReferenceVariant::Joint { clik_gain } => {
                    let q_plan = &z[self.zo_plan + qo..self.zo_plan + qo + n];
                    // the desired grasp pose and twist
                    let target = pose_d.compose(&a.grasp);
                    let r_d = pose_d.rot * a.grasp.pos;
                    let (mut g_d, mut g_dd, mut gx) = ([0.0; 6], [0.0; 6], [0.0; 6]);
                    grasp_transpose_apply(space, &r_d, nu_d, &mut g_d[..m]);
                    grasp_transpose_apply(space, &r_d, acc_d, &mut g_dd[..m]);
                    grasp_transpose_dot_apply(space, &r_d, &w_d_obj, nu_d, &mut gx[..m]);
                    for k in 0..m {
                        g_dd[k] += gx[k];
                    }
                    let clik = [clik_gain; 6];
                    // the planner's velocity from its own pose error (position level) ...
                    a.plan_kin.set_configuration(q_plan)?;
                    let zero = [0.0; 6];
                    a.plan_track.evaluate(space, &a.plan_kin.placement, &zero[..m], &target, &g_d[..m], &g_dd[..m], &clik[..m]);
                    let w_p: [f64; 6] = {
                        let mut x = [0.0; 6];
                        x[..m].copy_from_slice(&a.plan_track.nu_r);
                        x
                    };
                    a.solver.solve_velocity(&a.plan_kin.jacobian, q_plan, &w_p[..m], &mut a.qd_plan)?;
                    // ... and its acceleration along the planned motion
                    a.plan_kin.set_velocity(&a.qd_plan);
                    a.plan_track.evaluate(space, &a.plan_kin.placement, &a.plan_kin.twist, &target, &g_d[..m], &g_dd[..m], &clik[..m]);
                    a.solver.solve_acceleration(&a.plan_kin.jacobian, &a.plan_kin.jacobian_dot, &a.qd_plan, &w_p[..m], &a.plan_track.nu_r_dot, &mut a.qdd_plan);
                    for k in 0..n {
                        qd_r[k] = a.qd_plan[k] - a.lambda[k] * (qi[k] - q_plan[k]);
                        qdd_r[k] = a.qdd_plan[k] - a.lambda[k] * (qdi[k] - a.qd_plan[k]);
                    }
                    dz[self.zo_plan + qo..self.zo_plan + qo + n].copy_from_slice(&a.qd_plan);
                }
            }
            // G_i^T nu_r - J_i q'_ir (zero for exact consistent references)
            let mis = &mut self.mismatch[i * m..(i + 1) * m];
            mat_vec(&a.kin.jacobian, m, n, qd_r, mis);
            for k in 0..m {
                mis[k] = a.w[k] - mis[k];
            }
            let s = &mut self.s[qo..qo + n];
            for k in 0..n {
                s[k] = qdi[k] - qd_r[k];
            }
            a.model.regressor(&mut a.ws, qi, qdi, qd_r, qdd_r, &mut a.phi)?;
            let za = &z[a.zo..a.zo + a.nz];
            match &a.law {
                Some(law) => {
                    let inputs = AdaptationInputs { t, phi: &a.phi, v: s, y_p: &self.empty, y_g: &self.empty, tau: &[] };
                    law.theta_hat(za, &inputs, &mut a.theta_hat);
                }
                None => a.theta_hat.copy_from_slice(&a.theta0),
            }
            // tau_i = Y_i a_i^ - K_i s_i + J_i^T (F_id [+ force loop])
            let tau = &mut self.tau[qo..qo + n];
            let phi = a.phi.as_slice();
            for k in 0..n {
                let y: f64 = (0..a.p).map(|j| phi[j * n + k] * a.theta_hat[j]).sum();
                tau[k] = y - a.kd[k] * s[k];
            }
            let mut fi = [0.0; 6];
            fi[..m].copy_from_slice(&self.f_d[i * m..(i + 1) * m]);
            if force_loop {
                for k in 0..m {
                    fi[k] += self.df[i * m + k];
                }
            }
            mat_t_vec(&a.kin.jacobian, m, n, &fi[..m], &mut a.jt);
            for k in 0..n {
                tau[k] += a.jt[k];
            }
            dissipation += (0..n).map(|k| a.kd[k] * s[k] * s[k]).sum::<f64>();
            // the arm's law
            if let Some(law) = &mut a.law {
                let inputs = AdaptationInputs { t, phi: &a.phi, v: s, y_p: &self.empty, y_g: &self.empty, tau: &[] };
                law.state_derivative(za, &inputs, &mut dz[a.zo..a.zo + a.nz]);
            }
        }
        dissipation += (0..m).map(|k| self.object_kd[k] * self.s_o[k] * self.s_o[k]).sum::<f64>();
        if let Some(law) = &mut self.object_law {
            let inputs = AdaptationInputs { t, phi: &self.phi_o, v: &self.s_o, y_p: &self.empty, y_g: &self.empty, tau: &[] };
            law.state_derivative(zo, &inputs, &mut dz[self.zo_object..self.zo_object + self.nz_object]);
        }
        self.dissipation_rate = dissipation;
        dz[self.zo_dissipation] = dissipation;
        Ok(())
    }

    fn check_input(&self, argument: &str, x: &[f64]) -> Result<(), ControlError> {
        if x.len() != self.n {
            return Err(ControlError::Shape { argument: argument.into(), expected: format!("({},)", self.n), actual: format!("({},)", x.len()) });
        }
        if let Some(index) = x.iter().position(|v| !v.is_finite()) {
            return Err(ControlError::NonFinite { argument: argument.into(), index, value: x[index] });
        }
        Ok(())
    }

    fn check_z(&self, argument: &str, z: &[f64]) -> Result<(), ControlError> {
        if z.len() != self.nz {
            return Err(ControlError::Shape { argument: argument.into(), expected: format!("({},)", self.nz), actual: format!("({},)", z.len()) });
        }
        Ok(())
    }

    /// Whether the internal-force loop is on (either gain > 0).
    fn has_force_loop(&self) -> bool {
        self.internal_force_gain > 0.0 || self.internal_force_integral_gain > 0.0
    }

    fn continuous_allowed(&self) -> Result<(), ControlError> {
        if self.has_force_loop() {
            return Err(bad(
                "internal_force_gain",
                format!("{} (integral {})", self.internal_force_gain, self.internal_force_integral_gain),
                "0 in continuous time: the internal-force loop feeds back the measured contact wrench, which depends on the torque itself (an algebraic loop); run it sampled",
            ));
        }
        Ok(())
    }
}


impl LoopController for CooperativeController {
    fn info(&self) -> ControllerInfo {
        let mut laws: Vec<String> = self.arms.iter().map(|a| a.law.as_ref().map_or("none".to_string(), |l| l.name().to_string())).collect();
        laws.push(self.object_law.as_ref().map_or("none".to_string(), |l| l.name().to_string()));
        let first = laws[0].clone();
        let adaptation = if laws.iter().all(|l| *l == first) { first } else { laws.join(", ") };
        ControllerInfo { controller: "za91".into(), adaptation, velocity_source: "measured".into(), parameter_names: std::sync::Arc::new(self.parameter_names()) }
    }

    fn dof(&self) -> usize {
        self.n
    }

    fn nu(&self) -> usize {
        self.n
    }

    fn num_parameters(&self) -> usize {
        self.arms.iter().map(|a| a.p).sum::<usize>() + self.theta_o.len()
    }

    fn needs_measured_velocity(&self) -> bool {
        true
    }

    /// One sample: `z_k = z_{k-1} + (t_k - t_{k-1}) z'_{k-1}` (not at the first), then every
    /// output and `z'_k` at `(t_k, q_k, q'_k, z_k)`.
    fn advance(&mut self, t: f64, q: &[f64], qd: Option<&[f64]>) -> Result<(), ControlError> {
        if !t.is_finite() {
            return Err(ControlError::NonFinite { argument: "t".into(), index: 0, value: t });
        }
        self.check_input("q", q)?;
        let qd = qd.ok_or(ControlError::MissingVelocity)?;
        self.check_input("qd", qd)?;
        let mut z = std::mem::take(&mut self.z);
        let mut dz = std::mem::take(&mut self.dz);
        let result = (|| {
            if !self.started {
                self.initial_state(t, q, &mut z)?;
                dz.fill(0.0);
            } else {
                if t <= self.t_last {
                    return Err(ControlError::TimeNotIncreasing { t, previous: self.t_last });
                }
                let dt = t - self.t_last;
                for (zi, di) in z.iter_mut().zip(dz.iter()) {
                    *zi += dt * di;
                }
                // x_I by forward Euler on the last sample's force error
                let ki = self.internal_force_integral_gain;
                if ki > 0.0 {
                    for (xi, e) in self.force_integral.iter_mut().zip(&self.force_error) {
                        *xi += dt * ki * e;
                    }
                }
            }
            self.evaluate(t, q, qd, &z, &mut dz)
        })();
        self.z = z;
        self.dz = dz;
        if result.is_ok() {
            self.t_last = t;
            self.started = true;
        }
        result
    }

    fn torque(&self) -> &[f64] {
        &self.tau
    }

    /// The configuration holding the desired start pose (inverse kinematics from the postures)
    /// and its consistent velocity, whatever `t` (the engine asks at `t = 0`); no acceleration.
    fn desired_joint_motion(&self, _t: f64, q_d: &mut [f64], qd_d: &mut [f64], qdd_d: &mut [f64]) {
        q_d.copy_from_slice(&self.q_start);
        qd_d.copy_from_slice(&self.qd_start);
        qdd_d.fill(0.0);
    }

    fn continuous_state_dim(&self) -> usize {
        self.nz
    }

    fn continuous_initial_state(&mut self, t0: f64, q0: &[f64], qd0: &[f64], z0: &mut [f64]) -> Result<(), ControlError> {
        self.continuous_allowed()?;
        self.check_input("q0", q0)?;
        self.check_input("qd0", qd0)?;
        self.check_z("z0", z0)?;
        self.initial_state(t0, q0, z0)?;
        let mut dz = std::mem::take(&mut self.dz_eval);
        let r = self.evaluate(t0, q0, qd0, z0, &mut dz);
        self.dz_eval = dz;
        r
    }

    fn continuous_outputs(&mut self, t: f64, q: &[f64], qd: &[f64], z: &[f64]) -> Result<(), ControlError> {
        self.check_input("q", q)?;
        self.check_input("qd", qd)?;
        self.check_z("z", z)?;
        let mut dz = std::mem::take(&mut self.dz_eval);
        let r = self.evaluate(t, q, qd, z, &mut dz);
        self.dz_eval = dz;
        r
    }

    fn continuous_derivative(&mut self, _t: f64, _q: &[f64], z: &[f64], dz: &mut [f64]) -> Result<(), ControlError> {
        self.check_z("z", z)?;
        self.check_z("dz", dz)?;
        dz.copy_from_slice(&self.dz_eval);
        Ok(())
    }

    fn is_finite(&self) -> bool {
        self.z.iter().chain(&self.dz).all(|v| v.is_finite())
    }

    /// `tau`, `theta_hat` (arms, then the object), `object_pose_ref`, `object_twist_ref`,
    /// `object_pose_error` (`e_o`), `s_object`, `s_arms`, `qd_ref` and `qdd_ref` (`q'_ir`,
    /// `q''_ir`), `wrench_desired` (`F_d`, N m), `internal_wrench_desired` (`F_int^d`),
    /// `object_wrench_desired` (`W_d`), `reference_mismatch` (`G_i^T nu_r - J_i q'_ir`, N m),
    /// `dissipation` (`D`), `q_meas` and `qd_meas` (the sensors' outputs the controller took), `q_plan` (joint variant) and `adaptation_state`.
    fn log_signals(&self) -> Vec<(String, usize)> {
        let (n, m, na) = (self.n, self.m, self.arms.len());
        let mut out: Vec<(String, usize)> = vec![
            ("tau".into(), n),
            ("theta_hat".into(), self.num_parameters()),
            ("object_pose_ref".into(), self.space.pose_len()),
            ("object_twist_ref".into(), m),
            ("object_pose_error".into(), m),
            ("s_object".into(), m),
            ("s_arms".into(), n),
            ("qd_ref".into(), n),
            ("qdd_ref".into(), n),
            ("wrench_desired".into(), na * m),
            ("internal_wrench_desired".into(), na * m),
            ("object_wrench_desired".into(), m),
            ("reference_mismatch".into(), na * m),
            ("dissipation".into(), 1),
            ("q_meas".into(), n),
            ("qd_meas".into(), n),
        ];
        if matches!(self.reference, ReferenceVariant::Joint { .. }) {
            out.push(("q_plan".into(), n));
        }
        out.push(("adaptation_state".into(), self.zo_plan));
        out
    }

    fn log(&self, z: Option<&[f64]>, out: &mut [f64]) {
        let z = z.unwrap_or(&self.z);
        let mut k = 0;
        let mut put = |part: &[f64], out: &mut [f64]| {
            out[k..k + part.len()].copy_from_slice(part);
            k += part.len();
        };
        put(&self.tau, out);
        for a in &self.arms {
            put(&a.theta_hat, out);
        }
        put(&self.theta_o, out);
        let mut pose = [0.0; 7];
        self.pose_d.write(self.space, &mut pose);
        put(&pose[..self.space.pose_len()], out);
        put(&self.nu_d, out);
        put(&self.track.e, out);
        put(&self.s_o, out);
        put(&self.s, out);
        put(&self.qd_r, out);
        put(&self.qdd_r, out);
        put(&self.f_d, out);
        put(&self.f_int_d, out);
        put(&self.w_d, out);
        put(&self.mismatch, out);
        put(&z[self.zo_dissipation..self.zo_dissipation + 1], out);
        put(&self.q_meas, out);
        put(&self.qd_meas, out);
        if matches!(self.reference, ReferenceVariant::Joint { .. }) {
            put(&z[self.zo_plan..self.zo_dissipation], out);
        }
        put(&z[..self.zo_plan], out);
    }

    fn theory_gaps(&self) -> Vec<String> {
        let mut gaps = Vec::new();
        if self.damping > 0.0 {
            gaps.push(format!(
                "a damped pseudo-inverse (damping = {}): the references meet G_i^T nu_r only up to lambda^2 (J J^T + lambda^2)^-1 G_i^T nu_r, whose work the certificate reports",
                self.damping
            ));
        }
        gaps
    }

    fn extra_measurement_dim(&self) -> usize {
        if self.has_force_loop() {
            self.arms.len() * self.m
        } else {
            0
        }
    }

    fn set_extra_measurement(&mut self, y: &[f64]) {
        if y.len() == self.f_meas.len() {
            self.f_meas.copy_from_slice(y);
            self.has_measurement = true;
        }
    }
}

impl CooperativeController {
    /// The estimated parameters' names: `arm/<name>` per arm, then `object/<name>`.
    pub fn parameter_names(&self) -> Vec<String> {
        let mut names = Vec::new();
        for a in &self.arms {
            names.extend(a.model.parameter_names().into_iter().map(|p| format!("{}/{p}", a.name)));
        }
        names.extend(self.object.parameter_names().into_iter().map(|p| format!("object/{p}")));
        names
    }

    /// The joints' names of the arms' models, prefixed `arm/`.
    pub fn joint_names(&self) -> Vec<String> {
        self.arms.iter().flat_map(|a| a.model.joint_names().iter().map(move |j| format!("{}/{j}", a.name))).collect()
    }
}

/// Zero torque on every joint (the controller kind `"none"`, for checks of the plant alone).
#[derive(Clone, Debug)]
pub struct ZeroTorque {
    tau: Vec<f64>,
    q0: Vec<f64>,
}

impl ZeroTorque {
    /// Zero torque on `n` joints; `q0` is the configuration reported as the desired start.
    pub fn new(q0: Vec<f64>) -> Self {
        ZeroTorque { tau: vec![0.0; q0.len()], q0 }
    }
}

impl LoopController for ZeroTorque {
    fn info(&self) -> ControllerInfo {
        ControllerInfo { controller: "none".into(), adaptation: "none".into(), velocity_source: "measured".into(), parameter_names: std::sync::Arc::default() }
    }

    fn dof(&self) -> usize {
        self.tau.len()
    }

    fn nu(&self) -> usize {
        self.tau.len()
    }

    fn num_parameters(&self) -> usize {
        0
    }

    fn needs_measured_velocity(&self) -> bool {
        false
    }

    fn advance(&mut self, _t: f64, _q: &[f64], _qd: Option<&[f64]>) -> Result<(), ControlError> {
        Ok(())
    }

    fn torque(&self) -> &[f64] {
        &self.tau
    }

    fn desired_joint_motion(&self, _t: f64, q_d: &mut [f64], qd_d: &mut [f64], qdd_d: &mut [f64]) {
        q_d.copy_from_slice(&self.q0);
        qd_d.fill(0.0);
        qdd_d.fill(0.0);
    }

    fn continuous_state_dim(&self) -> usize {
        0
    }

    fn continuous_initial_state(&mut self, _t0: f64, _q0: &[f64], _qd0: &[f64], _z0: &mut [f64]) -> Result<(), ControlError> {
        Ok(())
    }

    fn continuous_outputs(&mut self, _t: f64, _q: &[f64], _qd: &[f64], _z: &[f64]) -> Result<(), ControlError> {
        Ok(())
    }

    fn continuous_derivative(&mut self, _t: f64, _q: &[f64], _z: &[f64], _dz: &mut [f64]) -> Result<(), ControlError> {
        Ok(())
    }

    fn is_finite(&self) -> bool {
        true
    }

    fn log_signals(&self) -> Vec<(String, usize)> {
        vec![("tau".into(), self.tau.len())]
    }

    fn log(&self, _z: Option<&[f64]>, out: &mut [f64]) {
        out[..self.tau.len()].copy_from_slice(&self.tau);
    }

    fn theory_gaps(&self) -> Vec<String> {
        vec!["no controller (zero torque)".into()]
    }
}
