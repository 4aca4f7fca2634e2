//! The kinematic tree of a robot arm: joints, bodies and their inertias (immutable after building).
//!
//! Body `i` hangs from joint `i`; bodies are numbered so that a parent comes before its children
//! (`parent[i] < i`), which lets every recursion run as a plain forward or backward loop. The world
//! (root link, fixed) has no index. Fixed joints do not appear: their child links are merged into the
//! moving body they hang from, as Pinocchio does.
//!
//! # Parameters
//!
//! The standard parameter vector holds 10 numbers per body, in the order
//! `[m, m c_x, m c_y, m c_z, I_xx, I_xy, I_yy, I_xz, I_yz, I_zz]` (inertia about the body frame origin,
//! in body coordinates; Pinocchio's `toDynamicParameters`), followed by the enabled per-joint blocks:
//! rotor inertia `I_a` (torque `I_a q''`), viscous friction `F_v` (torque `F_v q'`) and Coulomb
//! friction `F_c` (torque `F_c sign(q')`), each `n` long, in that order.
//!
//! # Frames
//!
//! The model also holds named frames ([`crate::frames::Frame`], Pinocchio's `Frame`s), each
//! rigidly attached to a moving body or to the root: the root link's (frame 0, made by
//! [`Model::new`]), a joint frame and a link frame per moving joint (made by [`Model::add_joint`]),
//! the fixed joints and the links they merge (made by the URDF loader), and frames added with
//! [`Model::add_frame`]. [`Model::locked`] and [`Model::with_parameters`] keep them all.

use std::sync::Arc;

use nalgebra::{Matrix3, SymmetricEigen, Vector3};

use crate::error::DynamicsError;
use crate::frames::{Frame, FrameKind};
use crate::spatial::{axis_angle, Force, Motion, SpatialInertia, Transform};

/// The kind of a moving joint.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JointKind {
    /// Rotation about the axis (URDF `revolute` and `continuous`).
    Revolute,
    /// Translation along the axis (URDF `prismatic`).
    Prismatic,
}

/// How a joint axis lies in its frame; the coordinate axes get cheaper transforms.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum AxisKind {
    /// `(1, 0, 0)`.
    X,
    /// `(0, 1, 0)`.
    Y,
    /// `(0, 0, 1)`.
    Z,
    /// Any other unit axis.
    General,
}

/// A moving joint and the body that hangs from it.
#[derive(Clone, Debug, PartialEq)]
pub struct Joint {
    /// The joint's name (URDF joint name); shared by the model's copies (a copy with other
    /// parameters, [`Model::with_parameters`], copies numbers only).
    pub name: Arc<str>,
    /// The name of the body (URDF child link) it carries.
    pub body_name: Arc<str>,
    /// Revolute or prismatic.
    pub kind: JointKind,
    /// Index of the parent body, `None` for a joint on the fixed root.
    pub parent: Option<usize>,
    /// `^J X_parent`: from the parent body's frame to this joint's frame at `q = 0`.
    pub x_tree: Transform,
    /// Unit axis in the joint frame.
    pub axis: Vector3<f64>,
    /// Which coordinate axis `axis` is, if any.
    pub axis_kind: AxisKind,
    /// Inertia of the body (with merged fixed children) about the joint frame origin.
    pub inertia: SpatialInertia,
    /// Lower and upper position limits (`-inf, inf` where none).
    pub limits: (f64, f64),
    /// Effort limit (`inf` where none).
    pub effort_limit: f64,
    /// Velocity limit (`inf` where none).
    pub velocity_limit: f64,
}

impl Joint {
    /// `^i X_parent(i)` at joint position `q`: the tree transform followed by the joint motion.
    ///
    /// # Math
    ///
    /// ```text
    /// revolute:   E = Rot(a, q)^T E_T,   r = r_T
    /// prismatic:  E = E_T,               r = r_T + E_T^T a q
    /// ```
    #[inline(always)]
    pub fn transform(&self, q: f64) -> Transform {
        let t = &self.x_tree;
        match self.kind {
            JointKind::Revolute => {
                let (s, c) = q.sin_cos();
                let e = &t.rot;
                let rot = match self.axis_kind {
                    // Rot(x, q)^T = [[1, 0, 0], [0, c, s], [0, -s, c]]
                    AxisKind::X => Matrix3::from_rows(&[
                        e.row(0).into_owned(),
                        e.row(1) * c + e.row(2) * s,
                        e.row(2) * c - e.row(1) * s,
                    ]),
                    // Rot(y, q)^T = [[c, 0, -s], [0, 1, 0], [s, 0, c]]
                    AxisKind::Y => Matrix3::from_rows(&[
                        e.row(0) * c - e.row(2) * s,
                        e.row(1).into_owned(),
                        e.row(0) * s + e.row(2) * c,
                    ]),
                    // Rot(z, q)^T = [[c, s, 0], [-s, c, 0], [0, 0, 1]]
                    AxisKind::Z => Matrix3::from_rows(&[
                        e.row(0) * c + e.row(1) * s,
                        e.row(1) * c - e.row(0) * s,
                        e.row(2).into_owned(),
                    ]),
                    AxisKind::General => axis_angle(&self.axis, q).transpose() * e,
                };
                Transform { rot, trans: t.trans }
            }
            JointKind::Prismatic => Transform { rot: t.rot, trans: t.trans + t.rot.tr_mul(&(self.axis * q)) },
        }
    }

    /// The joint's motion subspace `S` in body coordinates: `(a, 0)` revolute, `(0, a)` prismatic.
    #[inline]
    pub fn motion_subspace(&self) -> Motion {
        match self.kind {
            JointKind::Revolute => Motion::new(self.axis, Vector3::zeros()),
            JointKind::Prismatic => Motion::new(Vector3::zeros(), self.axis),
        }
    }

    /// `S^T f`: the component of a body force along the joint.
    #[inline]
    pub fn project(&self, f: &Force) -> f64 {
        let part = match self.kind {
            JointKind::Revolute => &f.ang,
            JointKind::Prismatic => &f.lin,
        };
        match self.axis_kind {
            AxisKind::X => part.x,
            AxisKind::Y => part.y,
            AxisKind::Z => part.z,
            AxisKind::General => self.axis.dot(part),
        }
    }

    /// `m += S x`, touching only the entry a coordinate axis has (floating point cannot drop the
    /// additions of zeros on its own).
    #[inline(always)]
    pub fn add_subspace(&self, m: &mut Motion, x: f64) {
        let part = match self.kind {
            JointKind::Revolute => &mut m.ang,
            JointKind::Prismatic => &mut m.lin,
        };
        match self.axis_kind {
            AxisKind::X => part.x += x,
            AxisKind::Y => part.y += x,
            AxisKind::Z => part.z += x,
            AxisKind::General => *part += self.axis * x,
        }
    }

    /// `v x (S x)`, the velocity-product term of the recursions, written out for coordinate axes:
    /// for a revolute joint `(w x a x, u x a x)`, for a prismatic one `(0, w x a x)`.
    #[inline(always)]
    pub fn cross_subspace(&self, v: &Motion, x: f64) -> Motion {
        // w x (e_k x) for the coordinate axes, general otherwise
        let cross = |w: &Vector3<f64>| -> Vector3<f64> {
            match self.axis_kind {
                AxisKind::X => Vector3::new(0.0, w.z * x, -w.y * x),
                AxisKind::Y => Vector3::new(-w.z * x, 0.0, w.x * x),
                AxisKind::Z => Vector3::new(w.y * x, -w.x * x, 0.0),
                AxisKind::General => w.cross(&(self.axis * x)),
            }
        };
        match self.kind {
            JointKind::Revolute => Motion::new(cross(&v.ang), cross(&v.lin)),
            JointKind::Prismatic => Motion::new(Vector3::zeros(), cross(&v.ang)),
        }
    }
}

/// Which per-joint parameter blocks follow the 10 standard parameters per body.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct ExtraParameters {
    /// Rotor (armature) inertia `I_a q''`.
    pub rotor_inertia: bool,
    /// Viscous friction `F_v q'`.
    pub viscous: bool,
    /// Coulomb friction `F_c sign(q')`.
    pub coulomb: bool,
}

/// An immutable kinematic tree with inertias, gravity and per-joint rotor inertia and friction.
///
/// Build one with [`Model::new`] and [`Model::add_joint`], or load one with
/// [`crate::urdf::model_from_urdf_str`]. All algorithms take the model by shared reference and write
/// into a [`crate::Workspace`], so one model serves many threads.
#[derive(Clone, Debug, PartialEq)]
pub struct Model {
    /// A name for the model (URDF robot name).
    pub name: String,
    /// Name of the fixed root link.
    pub root_name: String,
    /// The joints, parents first.
    pub joints: Vec<Joint>,
    /// Gravity acceleration in world (root) coordinates.
    pub gravity: Vector3<f64>,
    /// Per-joint rotor inertia `I_a`.
    pub rotor_inertia: Vec<f64>,
    /// Per-joint viscous friction coefficient `F_v`.
    pub viscous: Vec<f64>,
    /// Per-joint Coulomb friction level `F_c`.
    pub coulomb: Vec<f64>,
    /// Which per-joint blocks are part of the parameter vector.
    pub extras: ExtraParameters,
    /// Joint names, in index order (kept for cheap borrowing; shared by the model's copies).
    pub joint_names: Arc<Vec<String>>,
    /// How [`Model::add_joint`] checks a body's inertia.
    pub inertia_check: InertiaCheck,
    /// For each body, the bodies from the root down to it (inclusive), root first (shared by the
    /// model's copies).
    pub(crate) ancestors: Arc<Vec<Vec<usize>>>,
    /// The named frames (see the module documentation), in the order they were added (shared by
    /// the model's copies; a change copies them first, `Arc::make_mut`).
    pub(crate) frames: Arc<Vec<Frame>>,
}

/// How strictly a body's inertia is checked when it joins a model ([`Model::add_joint`], the URDF
/// loader).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum InertiaCheck {
    /// A physical rigid body (the default): mass `>= 0`, inertia symmetric and positive
    /// semidefinite, principal moments obeying the triangle inequality
    /// `I_a <= I_b + I_c`.
    #[default]
    Physical,
    /// What the algorithms need to stay well defined: mass `>= 0`, inertia symmetric and positive
    /// semidefinite. Real URDFs often break the triangle inequality with rounded or guessed
    /// inertias (PR2, the Allegro hand, Romeo, HyQ in example-robot-data); Pinocchio loads them.
    Semidefinite,
}

impl InertiaCheck {
    /// `"physical"` or `"semidefinite"`.
    pub fn name(self) -> &'static str {
        match self {
            InertiaCheck::Physical => "physical",
            InertiaCheck::Semidefinite => "semidefinite",
        }
    }

    /// The check named `name` (as [`InertiaCheck::name`] gives).
    pub fn from_name(name: &str) -> Option<Self> {
        match name {
            "physical" => Some(InertiaCheck::Physical),
            "semidefinite" => Some(InertiaCheck::Semidefinite),
            _ => None,
        }
    }
}

/// Standard gravity, `9.81 m/s^2` down the world z axis.
pub const STANDARD_GRAVITY: Vector3<f64> = Vector3::new(0.0, 0.0, -9.81);

impl Model {
    /// An empty model rooted at the link `root_name`, with standard gravity.
    pub fn new(name: &str, root_name: &str) -> Self {
        Model {
            name: name.to_string(),
            root_name: root_name.to_string(),
            joints: Vec::new(),
            gravity: STANDARD_GRAVITY,
            rotor_inertia: Vec::new(),
            viscous: Vec::new(),
            coulomb: Vec::new(),
            extras: ExtraParameters::default(),
            joint_names: Arc::new(Vec::new()),
            inertia_check: InertiaCheck::Physical,
            ancestors: Arc::new(Vec::new()),
            frames: Arc::new(vec![Frame {
                name: root_name.to_string(),
                kind: FrameKind::Link,
                body: None,
                parent_frame: None,
                placement: Transform::IDENTITY,
            }]),
        }
    }

    /// Adds a moving joint and its body; returns the body index.
    ///
    /// `parent_from_joint` is the pose `(rotation, origin)` of the joint frame in the parent body's
    /// frame (URDF `<origin>`); `axis` need not be unit length. Two frames come with the body, both
    /// at its origin (URDF puts a joint's child link there): a [`FrameKind::Joint`] frame named
    /// `name` and a [`FrameKind::Link`] frame named `body_name`.
    ///
    /// # Errors
    ///
    /// [`DynamicsError::BadAxis`] for a zero or non-finite axis, [`DynamicsError::NotATree`] for an
    /// unknown parent, [`DynamicsError::BadMass`] / [`DynamicsError::BadInertia`] /
    /// [`DynamicsError::NotFinite`] for an invalid inertia.
    #[allow(clippy::too_many_arguments)]
    pub fn add_joint(
        &mut self,
        name: &str,
        body_name: &str,
        kind: JointKind,
        parent: Option<usize>,
        parent_from_joint: (Matrix3<f64>, Vector3<f64>),
        axis: Vector3<f64>,
        inertia: SpatialInertia,
    ) -> Result<usize, DynamicsError> {
        if let Some(p) = parent {
            if p >= self.joints.len() {
                return Err(DynamicsError::NotATree {
                    reason: format!("joint '{name}' names parent body {p}, but only {} bodies exist", self.joints.len()),
                });
            }
        }
        let norm = axis.norm();
        if !norm.is_finite() || norm < 1e-12 {
            return Err(DynamicsError::BadAxis { joint: name.to_string(), axis: [axis.x, axis.y, axis.z] });
        }
        let (rot, pos) = parent_from_joint;
        for (what, v) in rot.iter().chain(pos.iter()).map(|v| ("joint origin", *v)) {
            if !v.is_finite() {
                return Err(DynamicsError::NotFinite { what: what.to_string(), name: name.to_string(), value: v });
            }
        }
        validate_spatial_inertia(body_name, &inertia, self.inertia_check)?;
        let axis = axis / norm;
        let axis_kind = if axis == Vector3::x() {
            AxisKind::X
        } else if axis == Vector3::y() {
            AxisKind::Y
        } else if axis == Vector3::z() {
            AxisKind::Z
        } else {
            AxisKind::General
        };
        let index = self.joints.len();
        let mut anc = match parent {
            Some(p) => self.ancestors[p].clone(),
            None => Vec::new(),
        };
        anc.push(index);
        Arc::make_mut(&mut self.ancestors).push(anc);
        self.joints.push(Joint {
            name: name.into(),
            body_name: body_name.into(),
            kind,
            parent,
            x_tree: Transform::from_pose(rot, pos),
            axis,
            axis_kind,
            inertia,
            limits: (f64::NEG_INFINITY, f64::INFINITY),
            effort_limit: f64::INFINITY,
            velocity_limit: f64::INFINITY,
        });
        Arc::make_mut(&mut self.joint_names).push(name.to_string());
        // the joint's and the body's frames; the joint's hangs from the parent body's link frame
        let parent_link = match parent {
            None => 0,
            Some(p) => self.frames.iter().position(|f| f.kind == FrameKind::Link && f.body == Some(p)).unwrap_or(0),
        };
        let joint_frame = self.frames.len();
        for (frame_name, kind, parent_frame) in [(name, FrameKind::Joint, parent_link), (body_name, FrameKind::Link, joint_frame)] {
            Arc::make_mut(&mut self.frames).push(Frame {
                name: frame_name.to_string(),
                kind,
                body: Some(index),
                parent_frame: Some(parent_frame),
                placement: Transform::IDENTITY,
            });
        }
        self.rotor_inertia.push(0.0);
        self.viscous.push(0.0);
        self.coulomb.push(0.0);
        Ok(index)
    }

    /// Number of moving joints `n`.
    #[inline]
    pub fn dof(&self) -> usize {
        self.joints.len()
    }

    /// Number of parameters: `10 n` plus `n` per enabled extra block.
    pub fn num_parameters(&self) -> usize {
        let n = self.dof();
        let e = &self.extras;
        10 * n + n * (e.rotor_inertia as usize + e.viscous as usize + e.coulomb as usize)
    }

    /// The bodies' indices from the root to `i` (inclusive), root first.
    #[inline]
    pub fn ancestors_of(&self, i: usize) -> &[usize] {
        &self.ancestors[i]
    }

    /// Sets per-joint rotor inertia and enables its parameter block.
    ///
    /// # Errors
    ///
    /// [`DynamicsError::Shape`] for a wrong length, [`DynamicsError::BadOption`] for a negative or
    /// non-finite value.
    pub fn set_rotor_inertia(&mut self, values: &[f64]) -> Result<(), DynamicsError> {
        self.rotor_inertia = self.checked_extra("rotor_inertia", values)?;
        self.extras.rotor_inertia = true;
        Ok(())
    }

    /// Sets per-joint viscous and Coulomb friction and enables their parameter blocks.
    ///
    /// # Errors
    ///
    /// As [`Model::set_rotor_inertia`].
    pub fn set_friction(&mut self, viscous: &[f64], coulomb: &[f64]) -> Result<(), DynamicsError> {
        let v = self.checked_extra("viscous", viscous)?;
        let c = self.checked_extra("coulomb", coulomb)?;
        self.viscous = v;
        self.coulomb = c;
        self.extras.viscous = true;
        self.extras.coulomb = true;
        Ok(())
    }

    fn checked_extra(&self, name: &str, values: &[f64]) -> Result<Vec<f64>, DynamicsError> {
        crate::error::check_vector(name, values, self.dof())?;
        if let Some(v) = values.iter().find(|v| **v < 0.0) {
            return Err(DynamicsError::BadOption { name: name.to_string(), value: v.to_string(), allowed: ">= 0".into() });
        }
        Ok(values.to_vec())
    }

    /// The model's parameter vector (see the module documentation for the order).
    pub fn parameters(&self) -> Vec<f64> {
        let mut p = Vec::with_capacity(self.num_parameters());
        for j in &self.joints {
            p.extend_from_slice(&j.inertia.to_parameters());
        }
        if self.extras.rotor_inertia {
            p.extend_from_slice(&self.rotor_inertia);
        }
        if self.extras.viscous {
            p.extend_from_slice(&self.viscous);
        }
        if self.extras.coulomb {
            p.extend_from_slice(&self.coulomb);
        }
        p
    }

    /// Names of the parameters, as `"<body>.m"`, `"<body>.mcx"`, ..., `"<joint>.rotor_inertia"`.
    pub fn parameter_names(&self) -> Vec<String> {
        const SUFFIX: [&str; 10] = ["m", "mcx", "mcy", "mcz", "Ixx", "Ixy", "Iyy", "Ixz", "Iyz", "Izz"];
        let mut names = Vec::with_capacity(self.num_parameters());
        for j in &self.joints {
            names.extend(SUFFIX.iter().map(|s| format!("{}.{s}", j.body_name)));
        }
        for (on, what) in [
            (self.extras.rotor_inertia, "rotor_inertia"),
            (self.extras.viscous, "viscous"),
            (self.extras.coulomb, "coulomb"),
        ] {
            if on {
                names.extend(self.joint_names.iter().map(|n| format!("{n}.{what}")));
            }
        }
        names
    }

    /// A copy of the model whose inertias and per-joint extras are taken from a parameter vector
    /// in the order of [`Model::parameters`] (a model "with estimated parameters").
    ///
    /// # Errors
    ///
    /// [`DynamicsError::Shape`] for a wrong length; no physical-consistency check is made, since
    /// estimates need not be physical.
    pub fn with_parameters(&self, theta: &[f64]) -> Result<Model, DynamicsError> {
        crate::error::check_vector("theta", theta, self.num_parameters())?;
        let mut m = self.clone();
        let n = self.dof();
        for (i, j) in m.joints.iter_mut().enumerate() {
            j.inertia = SpatialInertia::from_parameters(&theta[10 * i..10 * i + 10]);
        }
        let mut k = 10 * n;
        if m.extras.rotor_inertia {
            m.rotor_inertia.copy_from_slice(&theta[k..k + n]);
            k += n;
        }
        if m.extras.viscous {
            m.viscous.copy_from_slice(&theta[k..k + n]);
            k += n;
        }
        if m.extras.coulomb {
            m.coulomb.copy_from_slice(&theta[k..k + n]);
        }
        Ok(m)
    }
}

impl Model {
    /// A reduced model with the named joints locked at the given positions: each locked joint's body
    /// is merged into its parent (as a fixed joint would be) and its children hang from that parent.
    /// This is how the Panda's finger joints are fixed (Pinocchio's `buildReducedModel`).
    ///
    /// Every frame is kept, in the same order (so frame indices stay valid): a frame of a merged
    /// body moves to the body it is merged into, with its placement there at the locked position,
    /// and a locked joint's frame becomes a [`FrameKind::FixedJoint`] frame, as Pinocchio's
    /// `buildReducedModel` makes it.
    ///
    /// # Errors
    ///
    /// [`DynamicsError::BadOption`] for a name that is no joint of the model or a non-finite
    /// position; [`DynamicsError::NoJoints`] if every joint is locked.
    pub fn locked(&self, joints: &[(&str, f64)]) -> Result<Model, DynamicsError> {
        for (name, value) in joints {
            if !self.joint_names.iter().any(|n| n == name) {
                return Err(DynamicsError::BadOption {
                    name: "locked joint".into(),
                    value: (*name).to_string(),
                    allowed: format!("a joint of the model: {}", self.joint_names.join(", ")),
                });
            }
            if !value.is_finite() {
                return Err(DynamicsError::BadOption { name: format!("position of locked joint '{name}'"), value: value.to_string(), allowed: "a finite number".into() });
            }
        }
        /// Where an old body went: kept as a new index, or merged into a new body (None: the root)
        /// with `^old X_new-frame`.
        enum Placed {
            Kept(usize),
            Merged(Option<usize>, Transform),
        }
        let mut out = Model::new(&self.name, &self.root_name);
        out.inertia_check = self.inertia_check;
        out.gravity = self.gravity;
        out.extras = self.extras;
        let mut placed: Vec<Placed> = Vec::with_capacity(self.dof());
        for (i, joint) in self.joints.iter().enumerate() {
            // the new parent and ^parent_old X_new_parent
            let (parent, x_old_parent) = match joint.parent {
                None => (None, Transform::IDENTITY),
                Some(p) => match &placed[p] {
                    Placed::Kept(k) => (Some(*k), Transform::IDENTITY),
                    Placed::Merged(k, x) => (*k, *x),
                },
            };
            let x_tree = joint.x_tree.compose(&x_old_parent);
            match joints.iter().find(|(name, _)| *name == &*joint.name) {
                Some((_, q_lock)) => {
                    let x_body = joint.transform(*q_lock).compose(&x_old_parent);
                    if let Some(k) = parent {
                        let merged = joint.inertia.transform_to_parent(&x_body);
                        out.joints[k].inertia += merged;
                    }
                    placed.push(Placed::Merged(parent, x_body));
                }
                None => {
                    let k = out.add_joint(&joint.name, &joint.body_name, joint.kind, parent, x_tree.pose(), joint.axis, joint.inertia)?;
                    let new = &mut out.joints[k];
                    new.limits = joint.limits;
                    new.effort_limit = joint.effort_limit;
                    new.velocity_limit = joint.velocity_limit;
                    out.rotor_inertia[k] = self.rotor_inertia[i];
                    out.viscous[k] = self.viscous[i];
                    out.coulomb[k] = self.coulomb[i];
                    placed.push(Placed::Kept(k));
                }
            }
        }
        if out.dof() == 0 {
            return Err(DynamicsError::NoJoints);
        }
        // frames: ^F X_new = ^F X_old ^old X_new for a merged body, the same placement on a kept one
        out.frames = Arc::new(
            self.frames
            .iter()
            .map(|frame| {
                let (body, placement) = match frame.body.map(|b| &placed[b]) {
                    None => (None, frame.placement),
                    Some(Placed::Kept(k)) => (Some(*k), frame.placement),
                    Some(Placed::Merged(k, x)) => (*k, frame.placement.compose(x)),
                };
                let merged = matches!(frame.body.map(|b| &placed[b]), Some(Placed::Merged(..)));
                let kind = if merged && frame.kind == FrameKind::Joint { FrameKind::FixedJoint } else { frame.kind };
                Frame { name: frame.name.clone(), kind, body, parent_frame: frame.parent_frame, placement }
            })
            .collect(),
        );
        Ok(out)
    }
}

/// Checks a rigid body's mass, centre of mass and inertia about the centre of mass: finite, mass
/// `>= 0`, inertia symmetric positive semidefinite with principal moments obeying the triangle
/// inequality `I_a + I_b >= I_c`.
///
/// # Errors
///
/// [`DynamicsError::NotFinite`], [`DynamicsError::BadMass`] or [`DynamicsError::BadInertia`] naming
/// `link`.
pub fn validate_rigid_body(link: &str, mass: f64, com: &Vector3<f64>, i_c: &Matrix3<f64>) -> Result<(), DynamicsError> {
    validate_rigid_body_as(link, mass, com, i_c, InertiaCheck::Physical)
}

/// As [`validate_rigid_body`], with the triangle inequality checked only for
/// [`InertiaCheck::Physical`].
///
/// # Errors
///
/// As [`validate_rigid_body`].
pub fn validate_rigid_body_as(link: &str, mass: f64, com: &Vector3<f64>, i_c: &Matrix3<f64>, check: InertiaCheck) -> Result<(), DynamicsError> {
    if !mass.is_finite() {
        return Err(DynamicsError::NotFinite { what: "mass".into(), name: link.to_string(), value: mass });
    }
    if mass < 0.0 {
        return Err(DynamicsError::BadMass { link: link.to_string(), mass });
    }
    for v in com.iter() {
        if !v.is_finite() {
            return Err(DynamicsError::NotFinite { what: "centre of mass".into(), name: link.to_string(), value: *v });
        }
    }
    for v in i_c.iter() {
        if !v.is_finite() {
            return Err(DynamicsError::NotFinite { what: "inertia".into(), name: link.to_string(), value: *v });
        }
    }
    let scale = i_c.abs().max().max(1e-300);
    if (i_c - i_c.transpose()).abs().max() > 1e-12 * scale {
        return Err(DynamicsError::BadInertia { link: link.to_string(), reason: "the inertia matrix is not symmetric".into() });
    }
    let eig = SymmetricEigen::new(*i_c).eigenvalues;
    let tol = 1e-9 * scale;
    let (a, b, c) = (eig[0], eig[1], eig[2]);
    if a < -tol || b < -tol || c < -tol {
        return Err(DynamicsError::BadInertia {
            link: link.to_string(),
            reason: format!("principal moments {a:.6e}, {b:.6e}, {c:.6e}: the inertia is not positive semidefinite"),
        });
    }
    if check == InertiaCheck::Physical && (a + b < c - tol || a + c < b - tol || b + c < a - tol) {
        return Err(DynamicsError::BadInertia {
            link: link.to_string(),
            reason: format!(
                "principal moments {a:.6e}, {b:.6e}, {c:.6e} break the triangle inequality (each must be <= the sum of the other two)"
            ),
        });
    }
    Ok(())
}

/// [`validate_rigid_body_as`] for an inertia given about the frame origin.
///
/// # Errors
///
/// As [`validate_rigid_body`].
pub fn validate_spatial_inertia(link: &str, inertia: &SpatialInertia, check: InertiaCheck) -> Result<(), DynamicsError> {
    let m = inertia.mass;
    let com = if m > 0.0 { inertia.h / m } else { Vector3::zeros() };
    if m == 0.0 && inertia.h.norm() > 0.0 {
        return Err(DynamicsError::BadMass { link: link.to_string(), mass: m });
    }
    let i_c = inertia.i_o - (Matrix3::identity() * com.norm_squared() - com * com.transpose()) * m;
    validate_rigid_body_as(link, m, &com, &i_c, check)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn triangle_inequality_is_enforced() {
        let bad = Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, 3.0));
        let e = validate_rigid_body("l", 1.0, &Vector3::zeros(), &bad).unwrap_err();
        assert!(matches!(e, DynamicsError::BadInertia { ref link, .. } if link == "l"), "{e}");
        assert!(e.to_string().contains("triangle"));
        let neg = Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, -0.5));
        let e = validate_rigid_body("l2", 1.0, &Vector3::zeros(), &neg).unwrap_err();
        assert!(e.to_string().contains("positive semidefinite"), "{e}");
        let e = validate_rigid_body("l3", -1.0, &Vector3::zeros(), &Matrix3::identity()).unwrap_err();
        assert!(matches!(e, DynamicsError::BadMass { .. }));
        validate_rigid_body("ok", 1.0, &Vector3::zeros(), &Matrix3::identity()).unwrap();
        // semidefinite: the triangle inequality is waived, positive semidefiniteness and mass are not
        validate_rigid_body_as("l", 1.0, &Vector3::zeros(), &bad, InertiaCheck::Semidefinite).unwrap();
        assert!(validate_rigid_body_as("l2", 1.0, &Vector3::zeros(), &neg, InertiaCheck::Semidefinite).is_err());
        assert!(validate_rigid_body_as("l3", -1.0, &Vector3::zeros(), &Matrix3::identity(), InertiaCheck::Semidefinite).is_err());
    }

    #[test]
    fn a_model_adds_and_locks_bodies_under_its_own_inertia_check() {
        let bad = SpatialInertia::from_com(1.0, Vector3::new(0.1, 0.0, 0.0), Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, 3.0)));
        let pose = (Matrix3::identity(), Vector3::new(0.0, 0.0, 0.5));
        let mut m = Model::new("t", "base");
        assert!(m.add_joint("j1", "b1", JointKind::Revolute, None, pose, Vector3::z(), bad).is_err());
        m.inertia_check = InertiaCheck::Semidefinite;
        m.add_joint("j1", "b1", JointKind::Revolute, None, pose, Vector3::z(), bad).unwrap();
        m.add_joint("j2", "b2", JointKind::Revolute, Some(0), pose, Vector3::y(), bad).unwrap();
        // locking j2 merges b2 into b1: the merged body is checked as the model says
        let locked = m.locked(&[("j2", 0.3)]).unwrap();
        assert_eq!((locked.dof(), locked.inertia_check), (1, InertiaCheck::Semidefinite));
        assert_eq!(InertiaCheck::from_name(InertiaCheck::Semidefinite.name()), Some(InertiaCheck::Semidefinite));
        assert_eq!(InertiaCheck::from_name("loose"), None);
    }

    /// A copy with other parameters shares the names, the tree and the frames (it copies numbers
    /// only), and a change to a copy's frames or joints leaves the original as it was.
    #[test]
    fn a_copy_with_other_parameters_shares_the_names_and_frames() {
        let body = SpatialInertia::from_com(1.0, Vector3::new(0.1, 0.0, 0.0), Matrix3::identity() * 0.01);
        let pose = (Matrix3::identity(), Vector3::new(0.0, 0.0, 0.5));
        let mut m = Model::new("t", "base");
        m.add_joint("j1", "b1", JointKind::Revolute, None, pose, Vector3::z(), body).unwrap();
        m.add_joint("j2", "b2", JointKind::Revolute, Some(0), pose, Vector3::y(), body).unwrap();
        let theta: Vec<f64> = m.parameters().iter().map(|x| 1.5 * x).collect();
        let mut c = m.with_parameters(&theta).unwrap();
        assert_eq!(c.parameters(), theta);
        assert!(Arc::ptr_eq(&m.joint_names, &c.joint_names) && Arc::ptr_eq(&m.ancestors, &c.ancestors) && Arc::ptr_eq(&m.frames, &c.frames));
        assert!(m.joints.iter().zip(&c.joints).all(|(a, b)| Arc::ptr_eq(&a.name, &b.name) && Arc::ptr_eq(&a.body_name, &b.body_name)));
        // a frame or a joint added to the copy is the copy's alone
        let frames = m.frames().len();
        c.add_frame("tool", frames - 1, pose).unwrap();
        c.add_joint("j3", "b3", JointKind::Prismatic, Some(1), pose, Vector3::x(), body).unwrap();
        assert_eq!((m.frames().len(), m.dof(), m.joint_names.len(), m.ancestors.len()), (frames, 2, 2, 2));
        assert_eq!((c.frames().len(), c.dof(), c.joint_names.len(), c.ancestors_of(2)), (frames + 3, 3, 3, &[0, 1, 2][..]));
        assert_eq!(&*c.joints[2].name, "j3");
    }

    #[test]
    fn zero_axis_and_unknown_parent_are_rejected() {
        let mut m = Model::new("t", "base");
        let pose = (Matrix3::identity(), Vector3::zeros());
        let e = m.add_joint("j", "b", JointKind::Revolute, None, pose, Vector3::zeros(), SpatialInertia::ZERO).unwrap_err();
        assert!(matches!(e, DynamicsError::BadAxis { ref joint, .. } if joint == "j"));
        let e = m.add_joint("j", "b", JointKind::Revolute, Some(3), pose, Vector3::z(), SpatialInertia::ZERO).unwrap_err();
        assert!(matches!(e, DynamicsError::NotATree { .. }));
    }
}
