//! The cooperative plant: `N` arms rigidly grasping one rigid object, a closed kinematic chain
//! integrated with the grasp wrenches as Lagrange multipliers (Zribi & Ahmad 1991's system; the
//! project's formulation in SPEC.md section 3).
//!
//! # Math
//!
//! State `x = [q_1 .. q_N, pose_o, q'_1 .. q'_N, nu]`: every arm's joints, the object's pose
//! (planar `x, y, angle`; spatial position and unit quaternion `w, x, y, z`), the joint velocities
//! and the object's twist `nu = [v; w]` (world axes, about the object frame's origin). `F_i` is the
//! wrench arm `i` applies to the object at its grasp point (world axes), `G_i` its grasp map,
//! `J_i` the grasp frame's Jacobian (local-world-aligned):
//!
//! ```text
//! arm i:    H_i q_i'' + b_i(q_i, q_i') = tau_i + d_i(t, q, q') - J_i^T F_i        (b_i = C_i q_i' + G_i)
//! object:   M_o nu' + b_o(R_o, nu) = sum_i G_i F_i                               (object.rs)
//! grasp:    J_i q_i'' - G_i^T nu' = gamma_i
//! gamma_i = -J_i' q_i' + (G_i^T)' nu - 2 alpha e_i' - alpha^2 e_i               (Baumgarte)
//! e_i     = [p_gi - p_o - R_o p_i;  log(R_gi (R_o R_i)^T)],   e_i' = J_i q_i' - G_i^T nu
//! ```
//!
//! Eliminating the accelerations (`a_i = H_i^-1 (tau_i + d_i - b_i)`, `X_i = H_i^-1 J_i^T`) gives
//! the Delassus system of the grasp wrenches, symmetric positive definite for grasps that hold the
//! object:
//!
//! ```text
//! (J_i X_i) F_i + G_i^T M_o^-1 sum_j G_j F_j = J_i a_i + G_i^T M_o^-1 b_o - gamma_i
//! q_i'' = a_i - X_i F_i,    nu' = M_o^-1 (sum_j G_j F_j - b_o)
//! ```
//!
//! solved by Cholesky factorisations of every `H_i`, of `M_o` and of the `N m x N m` Delassus
//! matrix (a plant may invert inertias; the controller does not).
//!
//! **Why Baumgarte and not projection.** The acceleration-level constraint alone lets the grasp
//! residual drift with the integration error. Projection after each step would need the engine to
//! call back into the plant between steps and would make the state a non-smooth function of time
//! for the integrators (RK4's and DOP853's error estimates assume a smooth right-hand side).
//! Baumgarte's correction keeps `x' = f(t, x, u)` a smooth function, vanishes identically on the
//! constraint manifold (`e_i = 0`, `e_i' = 0`: so consistent states have exactly the
//! accelerations and wrenches of the ideal closed chain, which the Pinocchio comparison checks)
//! and makes the residual obey `e'' + 2 alpha e' + alpha^2 e = 0` (critically damped) driven
//! only by the integrator's local error: with RK4 at 1 ms it stays near `1e-12`, far below
//! `1e-9` (tests/cooperative_plant.rs). `alpha` defaults to 20 1/s: well inside RK4's stability
//! region at the periods the scenarios use (`alpha T << 2.8`) and fast against the motion.
//!
//! Energy: `E = sum_i (T_i + U_i) + T_o + U_o`; with zero torque, no disturbance and no friction
//! it is constant (the grasp wrenches do no net work on a consistent motion).
//!
//! # References
//!
//! Zribi & Ahmad 1991 (the system); Baumgarte 1972, "Stabilization of constraints and integrals
//! of motion in dynamical systems" (CMAME 1); Featherstone 2008, ch. 8 (closed loops by Lagrange
//! multipliers); Carpentier, Budhiraja & Mansard 2021, "Proximal and sparse resolution of
//! constrained dynamic equations" (RSS; Pinocchio's `constraintDynamics`, which the tests compare
//! with).

use std::sync::Arc;

use adaptarm_control::cooperative::grasp::{grasp_apply, grasp_transpose_apply, grasp_transpose_dot_apply};
use adaptarm_control::cooperative::linalg::{cholesky_in_place, cholesky_solve, cholesky_solve_columns, mat_vec};
use adaptarm_control::cooperative::pose::{quaternion_derivative, rotation_from_quaternion, rot_z};
use adaptarm_control::cooperative::{ArmKinematics, LoadDistribution, Pose, RigidObject, TaskSpace};
use adaptarm_dynamics::spatial::SpatialInertia;
use adaptarm_dynamics::{Dynamics, JointKind, Model, Workspace};
use nalgebra::{DMatrix, Matrix3, Vector3};

use crate::disturbance::Disturbance;
use crate::sensor::SensorChain;
use crate::error::{SimError, StepError};
use crate::plant::Plant;

/// One arm of the cooperative plant.
#[derive(Clone, Debug)]
pub struct PlantArm {
    /// Its name (joint names are prefixed `name/`).
    pub name: String,
    /// The arm's true model (its gravity is replaced by the world's gravity in base axes).
    pub model: Arc<Model>,
    /// The grasp frame's index in `model`.
    pub frame: usize,
    /// The arm's base placement in the world.
    pub base: Pose,
    /// The grasp frame's pose in the object frame.
    pub grasp: Pose,
}

/// Everything a [`CooperativePlant`] is made of.
#[derive(Clone, Debug)]
pub struct CooperativePlantParts {
    /// Planar (the x-y plane, rotations about z) or spatial.
    pub space: TaskSpace,
    /// The arms.
    pub arms: Vec<PlantArm>,
    /// The object's true parameters (`object.rs`: `[m, mc_x, mc_y, I_zz]` planar, ten spatial).
    pub object_parameters: Vec<f64>,
    /// Gravity in the world (m/s^2).
    pub gravity: Vector3<f64>,
    /// Baumgarte's `alpha` (1/s, >= 0; 0 switches the stabilisation off).
    pub baumgarte: f64,
    /// The load shares and moment scale of the projection that defines the logged internal
    /// wrench (the controller's, so that the logged internal wrench is the one it regulates).
    pub load_shares: Vec<f64>,
    /// The moment scale of that projection (m).
    pub moment_scale: f64,
    /// A torque disturbance on all joints (concatenated, arm after arm).
    pub disturbance: Option<Arc<dyn Disturbance>>,
}

/// One arm's run-time part.
#[derive(Debug)]
struct Arm {
    name: String,
    model: Arc<Model>,
    n: usize,
    qo: usize,
    ws: Workspace,
    kin: ArmKinematics,
    grasp: Pose,
    h: DMatrix<f64>,
    hl: Vec<f64>,
    b: Vec<f64>,
    a: Vec<f64>,
    /// `X = H^-1 J^T` (column-major by task row: row `k` of `J` solved, `n` each).
    x: Vec<f64>,
    zeros: Vec<f64>,
    /// The arm's total mass (for the potential energy about the world origin).
    mass: f64,
}

/// The cooperative plant (see the module documentation).
#[derive(Debug)]
pub struct CooperativePlant {
    space: TaskSpace,
    m: usize,
    n: usize,
    np: usize,
    arms: Vec<Arm>,
    object: RigidObject,
    theta_o: Vec<f64>,
    alpha: f64,
    disturbance: Option<Arc<dyn Disturbance>>,
    distribution: LoadDistribution,
    // scratch and the outputs of the last solve
    tau: Vec<f64>,
    mo: Vec<f64>,
    bo: Vec<f64>,
    g: Vec<f64>,
    y: Vec<f64>,
    d: Vec<f64>,
    rhs: Vec<f64>,
    r: Vec<Vector3<f64>>,
    /// The grasp wrenches `F` (`N m`).
    f: Vec<f64>,
    qdd: Vec<f64>,
    nu_dot: Vec<f64>,
    residuals: Vec<f64>,
    internal: Vec<f64>,
    logged_input: Vec<f64>,
    /// The force/torque sensors of the grasps ([`CooperativePlant::with_wrench_sensor`]), their
    /// last reading, whether the controller takes the readings, and whether one was taken.
    wrench_sensor: SensorChain,
    f_meas: Vec<f64>,
    controller_reads: bool,
    has_reading: bool,
}

fn bad(name: &str, value: String, allowed: &str) -> SimError {
    SimError::BadOption { name: name.into(), value, allowed: allowed.into() }
}

fn ctl(e: adaptarm_control::ControlError) -> StepError {
    StepError::from(e)
}

impl CooperativePlant {
    /// Checks the parts and allocates the scratch space.
    ///
    /// # Errors
    ///
    /// [`SimError::BadOption`] for no arm, a grasp frame out of range, object parameters of the
    /// wrong length or without a positive mass, a negative or non-finite `alpha`, load shares
    /// that are not `> 0`; [`SimError::Shape`] for a disturbance of another size.
    pub fn new(parts: CooperativePlantParts) -> Result<Self, SimError> {
        let CooperativePlantParts { space, arms: arm_parts, object_parameters, gravity, baumgarte, load_shares, moment_scale, disturbance } = parts;
        if arm_parts.is_empty() {
            return Err(bad("arms", "none".into(), "at least one arm"));
        }
        let m = space.dim();
        let object = RigidObject::new(space, gravity);
        let p_o = object.num_parameters();
        if object_parameters.len() != p_o {
            return Err(SimError::Shape { argument: "object parameters".into(), expected: format!("({p_o},)"), actual: format!("({},)", object_parameters.len()) });
        }
        if !(object_parameters[0].is_finite() && object_parameters[0] > 0.0) || object_parameters.iter().any(|v| !v.is_finite()) {
            return Err(bad("object parameters", format!("{object_parameters:?}"), "finite parameters with a mass > 0"));
        }
        if !(baumgarte.is_finite() && baumgarte >= 0.0) {
            return Err(bad("baumgarte", baumgarte.to_string(), "a finite rate >= 0 (1/s)"));
        }
        let distribution = LoadDistribution::new(space, &load_shares, moment_scale).map_err(|e| bad("load distribution", e.to_string(), "shares > 0, one per arm, and a moment scale > 0"))?;
        if load_shares.len() != arm_parts.len() {
            return Err(SimError::Shape { argument: "load shares".into(), expected: format!("({},)", arm_parts.len()), actual: format!("({},)", load_shares.len()) });
        }
        let mut arms = Vec::with_capacity(arm_parts.len());
        let mut qo = 0;
        for a in arm_parts {
            let mut model = (*a.model).clone();
            model.gravity = a.base.rot.transpose() * gravity;
            let model = Arc::new(model);
            let kin = ArmKinematics::new(model.clone(), a.frame, a.base, space).map_err(|e| bad(&format!("{} grasp frame", a.name), e.to_string(), "a frame of the arm"))?;
            let n = model.dof();
            arms.push(Arm {
                name: a.name,
                n,
                qo,
                ws: Dynamics::workspace(model.as_ref()),
                kin,
                grasp: a.grasp,
                h: DMatrix::zeros(n, n),
                hl: vec![0.0; n * n],
                b: vec![0.0; n],
                a: vec![0.0; n],
                x: vec![0.0; n * m],
                zeros: vec![0.0; n],
                mass: model.joints.iter().map(|j| j.inertia.mass).sum(),
                model,
            });
            qo += n;
        }
        let n = qo;
        let na = arms.len();
        if let Some(d) = &disturbance {
            if d.dof() != n {
                return Err(SimError::Shape { argument: "disturbance".into(), expected: format!("({n},) (every arm's joints)"), actual: format!("({},)", d.dof()) });
            }
        }
        Ok(CooperativePlant {
            space,
            m,
            n,
            np: space.pose_len(),
            arms,
            object,
            theta_o: object_parameters,
            alpha: baumgarte,
            disturbance,
            distribution,
            tau: vec![0.0; n],
            mo: vec![0.0; m * m],
            bo: vec![0.0; m],
            g: vec![0.0; na * m * m],
            y: vec![0.0; na * m * m],
            d: vec![0.0; na * m * na * m],
            rhs: vec![0.0; na * m],
            r: vec![Vector3::zeros(); na],
            f: vec![0.0; na * m],
            qdd: vec![0.0; n],
            nu_dot: vec![0.0; m],
            residuals: vec![0.0; na],
            internal: vec![0.0; na * m],
            logged_input: vec![0.0; n],
            wrench_sensor: SensorChain::none(),
            f_meas: vec![0.0; na * m],
            controller_reads: false,
            has_reading: false,
        })
    }

    /// The plant with force/torque sensors at the grasps: `sensor` turns the exact wrenches `F`
    /// (arm after arm) into the measured ones, which the controller's internal-force loop takes
    /// ([`Plant::extra_measurement`]) and the log keeps as `contact_wrench_measured` (the exact
    /// ones stay `contact_wrench`). `seed` seeds its noise; `controller_reads` says whether the
    /// controller reads the sensors every sample (an internal-force loop): the log then shows
    /// the controller's last reading, else the sensors are read at each logged instant.
    pub fn with_wrench_sensor(mut self, mut sensor: SensorChain, seed: u64, controller_reads: bool) -> Self {
        sensor.reset(seed);
        self.wrench_sensor = sensor;
        self.controller_reads = controller_reads;
        self.has_reading = false;
        self
    }

    /// The task space.
    pub fn space(&self) -> TaskSpace {
        self.space
    }

    /// Number of arms.
    pub fn arms(&self) -> usize {
        self.arms.len()
    }

    /// The object's equation of motion and its true parameters.
    pub fn object(&self) -> (&RigidObject, &[f64]) {
        (&self.object, &self.theta_o)
    }

    /// Offsets in the state: object pose, joint velocities, object twist.
    pub fn layout(&self) -> (usize, usize, usize) {
        let (n, np) = (self.n, self.np);
        (n, n + np, 2 * n + np)
    }

    /// The object's pose in state `x` (the quaternion normalised).
    pub fn object_pose(&self, x: &[f64]) -> Pose {
        let p = &x[self.n..self.n + self.np];
        match self.space {
            TaskSpace::Planar => Pose::planar(p[0], p[1], p[2]),
            TaskSpace::Spatial => {
                let norm = (p[3] * p[3] + p[4] * p[4] + p[5] * p[5] + p[6] * p[6]).sqrt();
                let qn = [p[3] / norm, p[4] / norm, p[5] / norm, p[6] / norm];
                Pose::new(rotation_from_quaternion(&qn), Vector3::new(p[0], p[1], p[2]))
            }
        }
    }

    /// The consistent state of joint positions `q0` and velocities `qd0` of every arm: the object
    /// where arm 1's grasp puts it, moving with arm 1's grasp frame.
    ///
    /// # Errors
    ///
    /// [`SimError::Shape`] for wrong lengths; [`SimError::BadOption`] when the arms do not hold
    /// the object consistently (another grasp off by more than `1e-6` m/rad, or a grasp velocity
    /// off by more than `1e-6`).
    pub fn consistent_state(&mut self, q0: &[f64], qd0: &[f64], x0: &mut [f64]) -> Result<(), SimError> {
        let (n, np, m) = (self.n, self.np, self.m);
        if q0.len() != n || qd0.len() != n || x0.len() != 2 * n + np + m {
            return Err(SimError::Shape { argument: "initial state".into(), expected: format!("({n},) and ({n},)"), actual: format!("({},) and ({},)", q0.len(), qd0.len()) });
        }
        let space = self.space;
        let a0 = &mut self.arms[0];
        a0.kin.update(&q0[..a0.n], &qd0[..a0.n]).map_err(|e| bad("initial q", e.to_string(), "a configuration the arm model accepts"))?;
        let rot = a0.kin.placement.rot * a0.grasp.rot.transpose();
        let r0 = rot * a0.grasp.pos;
        let pose = Pose::new(rot, a0.kin.placement.pos - r0);
        let (v_g, w) = space.split(&a0.kin.twist);
        let mut nu = [0.0; 6];
        space.join(&(v_g - w.cross(&r0)), &w, &mut nu[..m]);
        x0[..n].copy_from_slice(q0);
        pose.write(space, &mut x0[n..n + np]);
        x0[n + np..2 * n + np].copy_from_slice(qd0);
        x0[2 * n + np..].copy_from_slice(&nu[..m]);
        // every grasp consistent?
        let mut e = [0.0; 6];
        let mut g = [0.0; 6];
        for a in &mut self.arms {
            a.kin.update(&q0[a.qo..a.qo + a.n], &qd0[a.qo..a.qo + a.n]).map_err(|e| bad("initial q", e.to_string(), "a configuration the arm model accepts"))?;
            a.kin.pose_error(&pose.compose(&a.grasp), &mut e[..m]);
            let pe = e[..m].iter().map(|x| x * x).sum::<f64>().sqrt();
            grasp_transpose_apply(space, &(pose.rot * a.grasp.pos), &nu[..m], &mut g[..m]);
            let ve = (0..m).map(|k| (a.kin.twist[k] - g[k]).powi(2)).sum::<f64>().sqrt();
            if pe > 1e-6 || ve > 1e-6 {
                return Err(bad(
                    &format!("initial state of {}", a.name),
                    format!("its grasp off the object by {pe:.3e} (pose) and {ve:.3e} (velocity)"),
                    "joint positions and velocities that hold the object (from the inverse kinematics of the grasps)",
                ));
            }
        }
        Ok(())
    }

    /// Solves the closed chain at `(t, x)` for the input `u`: joint accelerations (into `qdd`,
    /// `n`), the object's acceleration `nu'` (into `nu_dot`, `m`) and the grasp wrenches `F`
    /// (into `f`, `N m`, world axes, at the grasp points); see the module documentation.
    ///
    /// # Errors
    ///
    /// The dynamics' errors; [`StepError::NonFinite`] when a mass matrix or the Delassus matrix is
    /// not positive definite (a singular grasp).
    pub fn forward_dynamics(&mut self, t: f64, x: &[f64], u: &[f64], qdd: &mut [f64], nu_dot: &mut [f64], f: &mut [f64]) -> Result<(), StepError> {
        self.solve(t, x, u)?;
        qdd.copy_from_slice(&self.qdd);
        nu_dot.copy_from_slice(&self.nu_dot);
        f.copy_from_slice(&self.f);
        Ok(())
    }

    /// The grasp wrenches of the last solve (`N m`).
    pub fn wrenches(&self) -> &[f64] {
        &self.f
    }

    fn solve(&mut self, t: f64, x: &[f64], u: &[f64]) -> Result<(), StepError> {
        let (n, np, m, space) = (self.n, self.np, self.m, self.space);
        let na = self.arms.len();
        let nm = na * m;
        let q = &x[..n];
        let qd = &x[n + np..2 * n + np];
        let nu = &x[2 * n + np..2 * n + np + m];
        let pose = self.object_pose(x);
        let (_, w) = space.split(nu);
        self.tau.copy_from_slice(u);
        if let Some(d) = &self.disturbance {
            d.add_torque(t, q, qd, &mut self.tau);
        }
        self.d.fill(0.0);
        let alpha = self.alpha;
        let mut e = [0.0; 6];
        let mut gt = [0.0; 6];
        let mut gtd = [0.0; 6];
        for (i, a) in self.arms.iter_mut().enumerate() {
            let (qi, qdi) = (&q[a.qo..a.qo + a.n], &qd[a.qo..a.qo + a.n]);
            let nn = a.n;
            a.model.mass_matrix(&mut a.ws, qi, &mut a.h)?;
            a.model.rnea(&mut a.ws, qi, qdi, &a.zeros, &mut a.b)?;
            for r in 0..nn {
                for c in 0..nn {
                    a.hl[r * nn + c] = a.h[(r, c)];
                }
            }
            if cholesky_in_place(&mut a.hl, nn).is_some() {
                return Err(StepError::NonFinite { what: "an arm's mass matrix (not positive definite)" });
            }
            for k in 0..nn {
                a.a[k] = self.tau[a.qo + k] - a.b[k];
            }
            cholesky_solve(&a.hl, nn, &mut a.a);
            a.kin.update(qi, qdi).map_err(ctl)?;
            let j = &a.kin.jacobian;
            // X = H^-1 J^T, the m columns solved together
            a.x[..m * nn].copy_from_slice(&j[..m * nn]);
            cholesky_solve_columns(&a.hl, nn, &mut a.x, m);
            // D_ii = J X
            for r in 0..m {
                for c in 0..m {
                    let v: f64 = (0..nn).map(|k| j[r * nn + k] * a.x[c * nn + k]).sum();
                    self.d[(i * m + r) * nm + i * m + c] += v;
                }
            }
            // the right-hand side without the object's part: J a - gamma
            let ri = pose.rot * a.grasp.pos;
            self.r[i] = ri;
            a.kin.pose_error(&pose.compose(&a.grasp), &mut e[..m]);
            self.residuals[i] = e[..m].iter().map(|v| v * v).sum::<f64>().sqrt();
            grasp_transpose_apply(space, &ri, nu, &mut gt[..m]);
            grasp_transpose_dot_apply(space, &ri, &w, nu, &mut gtd[..m]);
            let mut ja = [0.0; 6];
            mat_vec(j, m, nn, &a.a, &mut ja[..m]);
            for k in 0..m {
                let e_dot = a.kin.twist[k] - gt[k];
                let gamma = -a.kin.bias[k] + gtd[k] - 2.0 * alpha * e_dot - alpha * alpha * e[k];
                self.rhs[i * m + k] = ja[k] - gamma;
            }
        }
        // the object: M_o, b_o, G_j and Y = M_o^-1 G
        self.object.mass_matrix(&pose.rot, &self.theta_o, &mut self.mo);
        self.object.bias(&pose.rot, &self.theta_o, nu, &mut self.bo);
        if cholesky_in_place(&mut self.mo, m).is_some() {
            return Err(StepError::NonFinite { what: "the object's mass matrix (not positive definite)" });
        }
        let mut unit = [0.0; 6];
        let mut col = [0.0; 6];
        for jdx in 0..na {
            for c in 0..m {
                unit[..m].fill(0.0);
                unit[c] = 1.0;
                grasp_apply(space, &self.r[jdx], &unit[..m], &mut col[..m]);
                // G stored column by column: g[(j m + c) m + row]
                let base = (jdx * m + c) * m;
                self.g[base..base + m].copy_from_slice(&col[..m]);
                self.y[base..base + m].copy_from_slice(&col[..m]);
            }
        }
        cholesky_solve_columns(&self.mo, m, &mut self.y, nm);
        // D += G^T Y: entry (i r, j c) = G_i[:, r] . Y_j[:, c]
        for ir in 0..nm {
            for jc in 0..nm {
                let gi = &self.g[ir * m..(ir + 1) * m];
                let yj = &self.y[jc * m..(jc + 1) * m];
                self.d[ir * nm + jc] += gi.iter().zip(yj).map(|(p, q)| p * q).sum::<f64>();
            }
        }
        // rhs += G^T M_o^-1 b_o
        let mut eo = [0.0; 6];
        eo[..m].copy_from_slice(&self.bo);
        cholesky_solve(&self.mo, m, &mut eo[..m]);
        for ir in 0..nm {
            let gi = &self.g[ir * m..(ir + 1) * m];
            self.rhs[ir] += gi.iter().zip(&eo[..m]).map(|(p, q)| p * q).sum::<f64>();
        }
        if cholesky_in_place(&mut self.d, nm).is_some() {
            return Err(StepError::NonFinite { what: "the grasps' Delassus matrix (not positive definite: a singular grasp)" });
        }
        self.f.copy_from_slice(&self.rhs);
        cholesky_solve(&self.d, nm, &mut self.f);
        // accelerations
        for (i, a) in self.arms.iter().enumerate() {
            let nn = a.n;
            for k in 0..nn {
                let xf: f64 = (0..m).map(|c| a.x[c * nn + k] * self.f[i * m + c]).sum();
                self.qdd[a.qo + k] = a.a[k] - xf;
            }
        }
        let mut wo = [0.0; 6];
        for jc in 0..nm {
            let gj = &self.g[jc * m..(jc + 1) * m];
            for k in 0..m {
                wo[k] += gj[k] * self.f[jc];
            }
        }
        for k in 0..m {
            wo[k] -= self.bo[k];
        }
        cholesky_solve(&self.mo, m, &mut wo[..m]);
        self.nu_dot.copy_from_slice(&wo[..m]);
        Ok(())
    }

    fn energy_of(&mut self, x: &[f64]) -> Result<f64, StepError> {
        let (n, np, m) = (self.n, self.np, self.m);
        let q = &x[..n];
        let qd = &x[n + np..2 * n + np];
        let nu = &x[2 * n + np..2 * n + np + m];
        let mut e = 0.0;
        for a in &mut self.arms {
            let (qi, qdi) = (&q[a.qo..a.qo + a.n], &qd[a.qo..a.qo + a.n]);
            e += a.model.kinetic_energy(&mut a.ws, qi, qdi)? + a.model.potential_energy(&mut a.ws, qi)?;
            // the potential about the world origin: the base's offset adds -g . (m_arm t_b)
            e -= self.object.gravity().dot(&(a.kin.base().pos * a.mass));
        }
        let pose = self.object_pose(x);
        e += self.object.kinetic_energy(&pose.rot, &self.theta_o, nu) + self.object.potential_energy(&pose.rot, &pose.pos, &self.theta_o);
        Ok(e)
    }
}

impl Plant for CooperativePlant {
    fn name(&self) -> &str {
        "cooperative"
    }

    fn nq(&self) -> usize {
        self.n
    }

    fn nv(&self) -> usize {
        self.n
    }

    fn nu(&self) -> usize {
        self.n
    }

    fn state_dim(&self) -> usize {
        2 * self.n + self.np + self.m
    }

    /// `arm_name/joint_name`.
    fn joint_names(&self) -> Vec<String> {
        self.arms.iter().flat_map(|a| a.model.joint_names().iter().map(move |j| format!("{}/{j}", a.name))).collect()
    }

    fn check(&self) -> Result<(), SimError> {
        Ok(())
    }

    /// The object where arm 1's grasp puts it ([`CooperativePlant::consistent_state`]).
    fn initial_state(&mut self, q0: &[f64], qd0: &[f64], x0: &mut [f64]) -> Result<(), SimError> {
        self.consistent_state(q0, qd0, x0)
    }

    fn positions<'a>(&self, x: &'a [f64]) -> &'a [f64] {
        &x[..self.n]
    }

    fn velocities<'a>(&self, x: &'a [f64]) -> &'a [f64] {
        &x[self.n + self.np..2 * self.n + self.np]
    }

    fn derivative(&mut self, t: f64, x: &[f64], u: &[f64], dx: &mut [f64]) -> Result<(), StepError> {
        self.solve(t, x, u)?;
        let (n, np, m) = (self.n, self.np, self.m);
        dx[..n].copy_from_slice(&x[n + np..2 * n + np]);
        let nu = &x[2 * n + np..2 * n + np + m];
        match self.space {
            TaskSpace::Planar => dx[n..n + 3].copy_from_slice(nu),
            TaskSpace::Spatial => {
                dx[n..n + 3].copy_from_slice(&nu[..3]);
                let w = Vector3::new(nu[3], nu[4], nu[5]);
                quaternion_derivative(&x[n + 3..n + 7], &w, &mut dx[n + 3..n + 7]);
            }
        }
        dx[n + np..2 * n + np].copy_from_slice(&self.qdd);
        dx[2 * n + np..].copy_from_slice(&self.nu_dot);
        Ok(())
    }

    fn unmodelled_effects(&self) -> Vec<String> {
        if self.disturbance.is_some() {
            vec!["a torque disturbance".into()]
        } else {
            Vec::new()
        }
    }

    /// `object_pose`, `object_twist`, `contact_wrench` (`F_i`, arm after arm), `internal_wrench`
    /// (`P F`), `squeeze` (the mean squeeze of `F`, N), `grasp_residual` (`|e_i|` per grasp) and
    /// `energy`, at the input of [`Plant::set_logged_input`], and `contact_wrench_measured` (the
    /// grasps' force/torque sensors' reading, [`CooperativePlant::with_wrench_sensor`]).
    fn log_signals(&self) -> Vec<(String, usize)> {
        let (m, na) = (self.m, self.arms.len());
        vec![
            ("object_pose".into(), self.np),
            ("object_twist".into(), m),
            ("contact_wrench".into(), na * m),
            ("internal_wrench".into(), na * m),
            ("squeeze".into(), 1),
            ("grasp_residual".into(), na),
            ("energy".into(), 1),
            ("contact_wrench_measured".into(), na * m),
        ]
    }

    /// The grasp wrenches `F` (`N m`, world axes), measured.
    fn extra_measurement_dim(&self) -> usize {
        self.arms.len() * self.m
    }

    fn extra_measurement(&mut self, t: f64, x: &[f64], u: &[f64], out: &mut [f64]) {
        match self.solve(t, x, u) {
            Ok(()) => {
                out.copy_from_slice(&self.f);
                self.wrench_sensor.measure(out);
            }
            Err(_) => out.fill(f64::NAN),
        }
        self.f_meas.copy_from_slice(out);
        self.has_reading = true;
    }

    fn set_logged_input(&mut self, u: &[f64]) {
        if u.len() == self.logged_input.len() {
            self.logged_input.copy_from_slice(u);
        }
    }

    fn log(&mut self, t: f64, x: &[f64], out: &mut [f64]) {
        let (n, np, m, na) = (self.n, self.np, self.m, self.arms.len());
        let u = std::mem::take(&mut self.logged_input);
        let ok = self.solve(t, x, &u).is_ok();
        self.logged_input = u;
        let mut k = 0;
        let pose = self.object_pose(x);
        pose.write(self.space, &mut out[k..k + np]);
        k += np;
        out[k..k + m].copy_from_slice(&x[2 * n + np..2 * n + np + m]);
        k += m;
        if ok {
            out[k..k + na * m].copy_from_slice(&self.f);
            self.internal.copy_from_slice(&self.f);
            let _ = self.distribution.set_grasps(&self.r);
            self.distribution.project_internal(&mut self.internal);
            out[k + na * m..k + 2 * na * m].copy_from_slice(&self.internal);
            out[k + 2 * na * m] = self.distribution.squeeze_of(&self.f);
            out[k + 2 * na * m + 1..k + 2 * na * m + 1 + na].copy_from_slice(&self.residuals);
        } else {
            out[k..k + 2 * na * m + 1 + na].fill(f64::NAN);
        }
        k += 2 * na * m + 1 + na;
        // the sensors' reading: the controller's last one, or one taken now
        if !(self.controller_reads && self.has_reading) {
            if ok {
                self.f_meas.copy_from_slice(&self.f);
                self.wrench_sensor.measure(&mut self.f_meas);
            } else {
                self.f_meas.fill(f64::NAN);
            }
            self.has_reading = true;
        }
        out[k + 1..k + 1 + na * m].copy_from_slice(&self.f_meas);
        out[k] = self.energy_of(x).unwrap_or(f64::NAN);
    }

    fn energy(&mut self, x: &[f64]) -> Option<f64> {
        self.energy_of(x).ok()
    }

    fn constraint_residual(&mut self, x: &[f64]) -> Option<f64> {
        let m = self.m;
        let pose = self.object_pose(x);
        let mut e = [0.0; 6];
        let mut worst: f64 = 0.0;
        for a in &mut self.arms {
            a.kin.set_configuration(&x[a.qo..a.qo + a.n]).ok()?;
            a.kin.pose_error(&pose.compose(&a.grasp), &mut e[..m]);
            worst = worst.max(e[..m].iter().map(|v| v * v).sum::<f64>().sqrt());
        }
        Some(worst)
    }
}

/// A planar serial arm of uniform rods in the x-y plane: revolute joints about z, link `i` of
/// length `lengths[i]` and mass `masses[i]` along its x axis (centre of mass at its middle,
/// `I_zz = I_yy = m l^2 / 12`), and a frame `"tip"` at the end of the last link, x along it
/// (ZA91-coop's arms). Gravity `gravity` (base axes).
///
/// # Errors
///
/// [`SimError::BadOption`] for different lengths, a length or mass that is not `> 0`.
pub fn planar_rod_arm(name: &str, lengths: &[f64], masses: &[f64], gravity: Vector3<f64>) -> Result<Model, SimError> {
    if lengths.len() != masses.len() || lengths.is_empty() {
        return Err(SimError::Shape { argument: format!("{name} masses"), expected: format!("({},)", lengths.len()), actual: format!("({},)", masses.len()) });
    }
    for (what, v) in [("lengths", lengths), ("masses", masses)] {
        if let Some(x) = v.iter().find(|x| !(x.is_finite() && **x > 0.0)) {
            return Err(bad(&format!("{name} link {what}"), x.to_string(), "finite numbers > 0"));
        }
    }
    let mut model = Model::new(name, "base");
    model.gravity = gravity;
    let mut parent = None;
    let mut offset = 0.0;
    for (i, (&l, &mass)) in lengths.iter().zip(masses).enumerate() {
        let ic = Matrix3::from_diagonal(&Vector3::new(1e-9 * mass * l * l, mass * l * l / 12.0, mass * l * l / 12.0));
        let inertia = SpatialInertia::from_com(mass, Vector3::new(l / 2.0, 0.0, 0.0), ic);
        let b = model
            .add_joint(&format!("joint{}", i + 1), &format!("link{}", i + 1), JointKind::Revolute, parent, (rot_z(0.0), Vector3::new(offset, 0.0, 0.0)), Vector3::z(), inertia)
            .map_err(|e| bad(&format!("{name} link {}", i + 1), e.to_string(), "a valid rod"))?;
        parent = Some(b);
        offset = l;
    }
    let last = model.frame_id(&format!("link{}", lengths.len())).map_err(|e| bad(name, e.to_string(), "a chain"))?;
    model.add_frame("tip", last, (rot_z(0.0), Vector3::new(offset, 0.0, 0.0))).map_err(|e| bad(name, e.to_string(), "a tip frame"))?;
    Ok(model)
}

/// The reference case ZA91-coop's plant arms (SPEC.md section 3, the project's definition; the
/// paper gives no numbers): two planar 3-link arms of uniform rods in the vertical x-y plane
/// (gravity `-9.81` along y), bases at `(0, 0)` and `(1.2, 0)` m, links `0.45, 0.40, 0.15` m,
/// masses `2.0, 1.5, 0.5` kg (arm 2: `2.2, 1.3, 0.6`), holding the ends of a 0.4 m bar with
/// their tips (arm 1's last link along the bar, arm 2's against it). Returns the arms, the
/// bar's parameters `[m, mc_x, mc_y, I_zz] = [1.5, 0, 0, 0.02]` (a uniform rod about its centre),
/// the bar's start pose `(0.6, 0.45, 0)` and, per arm, the elbow-out joint configuration seed of
/// the inverse kinematics.
///
/// # Errors
///
/// None in practice (the arms are valid); the builder's errors otherwise.
pub fn za91_coop() -> Result<(Vec<PlantArm>, Vec<f64>, Pose, Vec<Vec<f64>>), SimError> {
    let g = Vector3::new(0.0, -9.81, 0.0);
    let lengths = [0.45, 0.40, 0.15];
    let arm1 = planar_rod_arm("arm1", &lengths, &[2.0, 1.5, 0.5], g)?;
    let arm2 = planar_rod_arm("arm2", &lengths, &[2.2, 1.3, 0.6], g)?;
    let tip1 = arm1.frame_id("tip").map_err(|e| bad("arm1", e.to_string(), "a tip frame"))?;
    let tip2 = arm2.frame_id("tip").map_err(|e| bad("arm2", e.to_string(), "a tip frame"))?;
    let arms = vec![
        PlantArm { name: "arm1".into(), model: Arc::new(arm1), frame: tip1, base: Pose::planar(0.0, 0.0, 0.0), grasp: Pose::planar(-0.2, 0.0, 0.0) },
        PlantArm { name: "arm2".into(), model: Arc::new(arm2), frame: tip2, base: Pose::planar(1.2, 0.0, 0.0), grasp: Pose::planar(0.2, 0.0, std::f64::consts::PI) },
    ];
    let bar = vec![1.5, 0.0, 0.0, 1.5 * 0.4 * 0.4 / 12.0];
    Ok((arms, bar, Pose::planar(0.6, 0.45, 0.0), vec![vec![1.9, -1.84, -0.06], vec![1.23, 1.84, 0.06]]))
}

/// The joint configuration (all arms) that holds the object at `pose`, by each arm's inverse
/// kinematics from `seeds`, and the joint velocities that move it at the twist `nu` (the
/// consistent `J_i q_i' = G_i^T nu`, by a least-squares solve: exact for non-redundant arms,
/// the minimum-norm velocity for redundant ones).
///
/// # Errors
///
/// [`SimError::BadOption`] naming the arm whose grasp is out of reach (residual above `1e-9`)
/// or singular.
pub fn holding_configuration(space: TaskSpace, arms: &[PlantArm], pose: &Pose, nu: &[f64], seeds: &[Vec<f64>]) -> Result<(Vec<f64>, Vec<f64>), SimError> {
    let m = space.dim();
    let mut q = Vec::new();
    let mut qd = Vec::new();
    for (a, seed) in arms.iter().zip(seeds) {
        let mut kin = ArmKinematics::new(a.model.clone(), a.frame, a.base, space).map_err(|e| bad(&format!("{} grasp frame", a.name), e.to_string(), "a frame of the arm"))?;
        let target = pose.compose(&a.grasp);
        let (qi, residual) = kin.inverse_kinematics(&target, seed).map_err(|e| bad(&a.name, e.to_string(), "a seed of the arm's size"))?;
        if residual > 1e-9 {
            return Err(bad(&format!("{} grasp", a.name), format!("out of reach (inverse kinematics' residual {residual:.3e})"), "a grasp pose the arm reaches"));
        }
        let n = qi.len();
        kin.set_configuration(&qi).map_err(|e| bad(&a.name, e.to_string(), "a valid configuration"))?;
        let mut w = vec![0.0; m];
        grasp_transpose_apply(space, &(pose.rot * a.grasp.pos), nu, &mut w);
        let j = DMatrix::from_row_slice(m, n, &kin.jacobian);
        let sol = j.clone().svd(true, true).solve(&nalgebra::DVector::from_vec(w), 1e-12).map_err(|e| bad(&a.name, e.to_string(), "a non-singular grasp"))?;
        q.extend_from_slice(&qi);
        qd.extend(sol.iter());
    }
    Ok((q, qd))
}
