//! Frames of a kinematic tree: their world placement, Jacobian and bias acceleration `J' q'`.
//!
//! A [`Frame`] is a named coordinate frame rigidly attached to one moving body (or to the fixed
//! root) at a constant placement in that body's frame, as Pinocchio's `Frame`s are. A model has
//! one per URDF link (the root link, each moving body's link, each link merged into its parent by
//! a fixed joint), one per joint (moving or fixed), and any added with [`Model::add_frame`] (a
//! grasp frame with an offset, say). They are listed by [`Model::frames`] in the order Pinocchio's
//! URDF parser makes them (without Pinocchio's frame 0, `universe`): frame `k` here is Pinocchio's
//! frame `k + 1` for a model loaded from URDF.
//!
//! # Names
//!
//! URDF keeps link names apart from each other and joint names apart from each other, but a link
//! and a joint may share a name. So a name identifies a frame together with its [`FrameKind`];
//! [`Model::frame_id`] finds a frame by name alone when exactly one frame carries it and returns
//! [`DynamicsError::AmbiguousFrame`] when frames of several kinds do (ask with
//! [`Model::frame_id_of_kind`], or use the index). Pinocchio 4 does the same (`getFrameId(name)`
//! raises "Several frames match the filter"; `getFrameId(name, type)` chooses). A frame added with
//! [`Model::add_frame`] must have a name no frame has (Pinocchio instead returns the existing
//! frame's index when name and type repeat, silently keeping the old placement).
//!
//! # Math
//!
//! Spatial vectors are written here linear part first, as Pinocchio writes Jacobians. For a frame
//! `F` on body `b` with world placement `(R, p)` (`R` maps frame coordinates to world coordinates,
//! `p` the frame origin in world coordinates), and for each joint `j` on the path from the root to
//! `b`, with world axis `a_j` and a point `r_j` on it (the joint frame's origin):
//!
//! ```text
//! ^0 S_j = (r_j x a_j, a_j)  revolute,   (a_j, 0)  prismatic      world column, world origin
//! WORLD:                J_j = ^0 S_j           velocity of the body point at the world origin
//! LOCAL_WORLD_ALIGNED:  J_j = (a_j x (p - r_j), a_j)  revolute,  (a_j, 0)  prismatic
//!                                              velocity of the frame origin, world axes
//! LOCAL:                J_j = diag(R^T, R^T) J_j^LWA                         frame axes
//! ```
//!
//! and `J_j = 0` for the joints that do not move `b`. With `(v_o, w) = sum_j ^0 S_j q'_j` the
//! body's spatial velocity (world coordinates, world origin) and its spatial acceleration at
//! `q'' = 0`, `a = (a_o, w')`, from the same loop (`^0 S_j' = v_parent(j) x ^0 S_j`, Featherstone's
//! `a_i = a_p + v_i x S_i q'_i` in world coordinates):
//!
//! ```text
//! a = sum_j v_before(j) x ^0 S_j q'_j,   v_before(j) = sum_{k before j on the path} ^0 S_k q'_k
//! frame origin:      v_p = v_o + w x p,   a'_p = a_o + w' x p      (shifting a spatial vector)
//! LOCAL_WORLD_ALIGNED bias:  (a'_p + w x v_p,  w')    = d/dt(J^LWA) q'
//! LOCAL bias:                diag(R^T, R^T) (LWA bias)
//! WORLD bias:                (a_o + w x v_o,  w')     (Pinocchio's WORLD classical acceleration:
//!                                                      that of the body point at the world origin)
//! ```
//!
//! The LOCAL_WORLD_ALIGNED bias is the one a task-space controller wants: the classical
//! acceleration of the frame origin and the angular acceleration, in world axes, are
//! `J^LWA q'' + bias`. The LOCAL bias is that same acceleration in the frame's axes. The WORLD
//! bias is what `getFrameClassicalAcceleration(..., WORLD)` returns; it is not `d/dt(J^WORLD) q'`,
//! which is the spatial acceleration `(a_o, w')` (the point at the world origin is a different
//! body point at each instant).
//!
//! # References
//!
//! Featherstone 2008, *Rigid Body Dynamics Algorithms*, sec. 2.7-2.11 (spatial velocity and
//! acceleration, classical acceleration `a'_p + w x v_p`), sec. 4.3 and 5.3 (`a_i = a_p + v_i x
//! S_i q'_i`); Pinocchio, `include/pinocchio/algorithm/frames.hpp` (`getFrameJacobian`,
//! `getFrameClassicalAcceleration`), `multibody/frame.hpp` (`FrameType`), `ReferenceFrame`
//! (`WORLD`, `LOCAL_WORLD_ALIGNED`, `LOCAL`).

use nalgebra::{DMatrix, Matrix3, Vector3};

use crate::error::{check_matrix, check_vector, DynamicsError};
use crate::model::{AxisKind, Joint, JointKind, Model};
use crate::spatial::{Motion, Transform};
use crate::workspace::Workspace;

/// What a frame stands for (Pinocchio's `FrameType`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum FrameKind {
    /// A URDF link (Pinocchio's `BODY`): the root link, a moving body's link, a link merged into
    /// its parent by a fixed joint.
    Link,
    /// A moving joint (`JOINT`), at its child link's origin (URDF puts them together).
    Joint,
    /// A fixed joint (`FIXED_JOINT`), or a moving joint locked by [`Model::locked`].
    FixedJoint,
    /// A frame added with [`Model::add_frame`] (`OP_FRAME`).
    Operational,
}

impl FrameKind {
    /// Every kind, in the order of their names' list in messages.
    pub const ALL: [FrameKind; 4] = [FrameKind::Link, FrameKind::Joint, FrameKind::FixedJoint, FrameKind::Operational];

    /// `"link"`, `"joint"`, `"fixed_joint"` or `"operational"`.
    pub fn name(self) -> &'static str {
        match self {
            FrameKind::Link => "link",
            FrameKind::Joint => "joint",
            FrameKind::FixedJoint => "fixed_joint",
            FrameKind::Operational => "operational",
        }
    }

    /// The kind named `name` (as [`FrameKind::name`] gives).
    pub fn from_name(name: &str) -> Option<Self> {
        FrameKind::ALL.into_iter().find(|k| k.name() == name)
    }
}

/// A named frame rigidly attached to a moving body (or the root) of a [`Model`].
#[derive(Clone, Debug, PartialEq)]
pub struct Frame {
    /// The frame's name (a URDF link or joint name, or the name given to [`Model::add_frame`]).
    pub name: String,
    /// What it stands for.
    pub kind: FrameKind,
    /// The moving body it is attached to; `None`: the fixed root.
    pub body: Option<usize>,
    /// The frame it was defined relative to (Pinocchio's `parentFrame`: a link's joint, a joint's
    /// parent link, an added frame's parent); `None` for the root link's frame.
    pub parent_frame: Option<usize>,
    /// `^F X_body`, the constant transform from body coordinates to frame coordinates
    /// ([`Transform::from_pose`] of the frame's pose in the body; see [`Frame::pose_in_body`]).
    pub placement: Transform,
}

impl Frame {
    /// The frame's pose in its body's frame: rotation (columns are the frame's axes in body
    /// coordinates) and origin.
    pub fn pose_in_body(&self) -> (Matrix3<f64>, Vector3<f64>) {
        self.placement.pose()
    }
}

/// In which coordinates, and about which point, a frame's Jacobian and bias acceleration are
/// given (Pinocchio's `ReferenceFrame`; see the module documentation for the equations).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Reference {
    /// World axes, the linear part being the velocity of the body point at the world origin
    /// (Pinocchio's `WORLD`: the spatial velocity in world coordinates).
    World,
    /// World axes, the linear part being the velocity of the frame origin (`LOCAL_WORLD_ALIGNED`).
    LocalWorldAligned,
    /// The frame's own axes, the linear part being the velocity of its origin (`LOCAL`).
    Local,
}

impl Reference {
    /// Every reference.
    pub const ALL: [Reference; 3] = [Reference::World, Reference::LocalWorldAligned, Reference::Local];

    /// `"world"`, `"local_world_aligned"` or `"local"`.
    pub fn name(self) -> &'static str {
        match self {
            Reference::World => "world",
            Reference::LocalWorldAligned => "local_world_aligned",
            Reference::Local => "local",
        }
    }

    /// The reference named `name` (as [`Reference::name`] gives).
    pub fn from_name(name: &str) -> Option<Self> {
        Reference::ALL.into_iter().find(|r| r.name() == name)
    }
}

/// A frame's world placement: `world_from_frame = (R, p)`, `R` mapping frame coordinates to world
/// coordinates and `p` the frame origin in world coordinates.
pub type Placement = (Matrix3<f64>, Vector3<f64>);

impl Model {
    /// The model's frames, by index (see the module documentation of [`crate::frames`]).
    pub fn frames(&self) -> &[Frame] {
        &self.frames
    }

    /// The index of the frame named `name`.
    ///
    /// # Errors
    ///
    /// [`DynamicsError::UnknownFrame`] listing the closest names when no frame has this name;
    /// [`DynamicsError::AmbiguousFrame`] when frames of several kinds do (a link and a joint of
    /// the same name: use [`Model::frame_id_of_kind`]).
    pub fn frame_id(&self, name: &str) -> Result<usize, DynamicsError> {
        let mut found = None;
        for (i, f) in self.frames.iter().enumerate() {
            if f.name == name {
                if found.is_some() {
                    return Err(self.ambiguous(name));
                }
                found = Some(i);
            }
        }
        found.ok_or_else(|| self.unknown_name(name))
    }

    /// The index of the frame of kind `kind` named `name`.
    ///
    /// # Errors
    ///
    /// [`DynamicsError::UnknownFrame`] when no frame of that kind has this name (the message
    /// lists the closest names, with their kinds).
    pub fn frame_id_of_kind(&self, name: &str, kind: FrameKind) -> Result<usize, DynamicsError> {
        self.frames.iter().position(|f| f.name == name && f.kind == kind).ok_or_else(|| {
            let mut e = self.unknown_name(name);
            if let DynamicsError::UnknownFrame { frame, .. } = &mut e {
                *frame = format!("'{name}' of kind {}", kind.name());
            }
            e
        })
    }

    /// Adds a frame named `name`, rigidly attached where frame `parent_frame` is, at the pose
    /// `parent_from_frame = (rotation, origin)` in `parent_frame`'s coordinates; returns its index.
    /// Its kind is [`FrameKind::Operational`]; it moves with `parent_frame`'s body.
    ///
    /// # Math
    ///
    /// `^F X_body = ^F X_parent ^parent X_body`.
    ///
    /// # Errors
    ///
    /// [`DynamicsError::UnknownFrame`] for a `parent_frame` out of range;
    /// [`DynamicsError::DuplicateFrame`] for a name some frame already has (or an empty one);
    /// [`DynamicsError::NonFiniteInput`] for NaN or infinity in the pose;
    /// [`DynamicsError::BadOption`] for a rotation that is not orthonormal with determinant 1
    /// (to `1e-9`).
    pub fn add_frame(&mut self, name: &str, parent_frame: usize, parent_from_frame: Placement) -> Result<usize, DynamicsError> {
        let parent = self.frames.get(parent_frame).ok_or_else(|| self.unknown_index(parent_frame))?;
        if name.is_empty() || self.frames.iter().any(|f| f.name == name) {
            return Err(DynamicsError::DuplicateFrame { frame: name.to_string() });
        }
        let (rot, origin) = parent_from_frame;
        crate::error::check_finite("rotation of the added frame", rot.as_slice())?;
        crate::error::check_finite("origin of the added frame", origin.as_slice())?;
        let off = (rot.transpose() * rot - Matrix3::identity()).abs().max();
        let det = rot.determinant();
        if off > 1e-9 || (det - 1.0).abs() > 1e-9 {
            return Err(DynamicsError::BadOption {
                name: format!("rotation of frame '{name}'"),
                value: format!("a matrix with |R^T R - 1| = {off:.1e} and det R = {det}"),
                allowed: "a rotation matrix: orthonormal with determinant 1 (to 1e-9)".into(),
            });
        }
        let frame = Frame {
            name: name.to_string(),
            kind: FrameKind::Operational,
            body: parent.body,
            parent_frame: Some(parent_frame),
            placement: Transform::from_pose(rot, origin).compose(&parent.placement),
        };
        std::sync::Arc::make_mut(&mut self.frames).push(frame);
        Ok(self.frames.len() - 1)
    }

    /// The world placement `world_from_frame = (R, p)` of frame `frame` at `q`.
    ///
    /// # Errors
    ///
    /// [`DynamicsError::Shape`] for a `q` or workspace of the wrong size,
    /// [`DynamicsError::NonFiniteInput`] for NaN or infinity in `q`,
    /// [`DynamicsError::UnknownFrame`] for a frame index out of range.
    pub fn frame_placement(&self, ws: &mut Workspace, q: &[f64], frame: usize) -> Result<Placement, DynamicsError> {
        self.check_frame_call(ws, q, None, frame)?;
        chain_placements(self, ws, q, &self.frames[frame]);
        Ok(frame_in_world(ws, &self.frames[frame]).pose())
    }

    /// The frame Jacobian `J(q)` (6 x n, linear rows first): `J q'` is the frame's velocity in the
    /// coordinates `reference` says (Pinocchio's `getFrameJacobian` after
    /// `computeJointJacobians`). For a planar arm moving in the world x-y plane the task-space rows
    /// are rows 0, 1 and 5 (`v_x, v_y, w_z`) of the world-aligned Jacobian.
    ///
    /// # Math
    ///
    /// See the module documentation: one pass from the root to the frame's body for the
    /// placements, one for the columns; the columns of joints that do not move the frame are zero.
    ///
    /// # Errors
    ///
    /// As [`Model::frame_placement`], and [`DynamicsError::Shape`] for a `jacobian` that is not
    /// 6 x n.
    pub fn frame_jacobian(
        &self,
        ws: &mut Workspace,
        q: &[f64],
        frame: usize,
        reference: Reference,
        jacobian: &mut DMatrix<f64>,
    ) -> Result<(), DynamicsError> {
        self.check_frame_call(ws, q, None, frame)?;
        check_matrix("jacobian", jacobian, 6, self.dof())?;
        chain_placements(self, ws, q, &self.frames[frame]);
        columns(self, ws, &self.frames[frame], reference, None, Some(jacobian));
        Ok(())
    }

    /// The frame's bias acceleration `J'(q, q') q'` (6 values, linear first): the frame's
    /// acceleration at `q'' = 0`, so that its acceleration is `J q'' + J' q'`, in the coordinates
    /// `reference` says (Pinocchio's `getFrameClassicalAcceleration` after
    /// `forwardKinematics(q, q', 0)`).
    ///
    /// With [`Reference::LocalWorldAligned`] it is the classical acceleration of the frame origin
    /// and the angular acceleration in world axes, exactly `d/dt(J^LWA) q'`; with
    /// [`Reference::Local`] the same in the frame's axes; with [`Reference::World`] the classical
    /// acceleration of the body point at the world origin (see the module documentation).
    ///
    /// # Errors
    ///
    /// As [`Model::frame_placement`], with `qd` checked as `q`, and [`DynamicsError::Shape`] for
    /// a `bias` not 6 long.
    pub fn frame_bias_acceleration(
        &self,
        ws: &mut Workspace,
        q: &[f64],
        qd: &[f64],
        frame: usize,
        reference: Reference,
        bias: &mut [f64],
    ) -> Result<(), DynamicsError> {
        self.check_frame_call(ws, q, Some(qd), frame)?;
        check_six(bias)?;
        chain_placements(self, ws, q, &self.frames[frame]);
        columns(self, ws, &self.frames[frame], reference, Some((qd, bias)), None);
        Ok(())
    }

    /// Placement, Jacobian and bias acceleration of one frame from one pass over its chain: what
    /// a task-space controller needs per control step ([`Model::frame_placement`],
    /// [`Model::frame_jacobian`] and [`Model::frame_bias_acceleration`] in one call, with the same
    /// results).
    ///
    /// # Errors
    ///
    /// As [`Model::frame_jacobian`] and [`Model::frame_bias_acceleration`].
    #[allow(clippy::too_many_arguments)]
    pub fn frame_kinematics(
        &self,
        ws: &mut Workspace,
        q: &[f64],
        qd: &[f64],
        frame: usize,
        reference: Reference,
        jacobian: &mut DMatrix<f64>,
        bias: &mut [f64],
    ) -> Result<Placement, DynamicsError> {
        self.check_frame_call(ws, q, Some(qd), frame)?;
        check_matrix("jacobian", jacobian, 6, self.dof())?;
        check_six(bias)?;
        chain_placements(self, ws, q, &self.frames[frame]);
        columns(self, ws, &self.frames[frame], reference, Some((qd, bias)), Some(jacobian));
        Ok(frame_in_world(ws, &self.frames[frame]).pose())
    }

    fn check_frame_call(&self, ws: &Workspace, q: &[f64], qd: Option<&[f64]>, frame: usize) -> Result<(), DynamicsError> {
        if ws.len() != self.dof() {
            return Err(DynamicsError::Shape {
                argument: "workspace".into(),
                expected: format!("a workspace for {} bodies", self.dof()),
                actual: format!("a workspace for {} bodies", ws.len()),
            });
        }
        check_vector("q", q, self.dof())?;
        if let Some(qd) = qd {
            check_vector("qd", qd, self.dof())?;
        }
        if frame >= self.frames.len() {
            return Err(self.unknown_index(frame));
        }
        Ok(())
    }

    #[cold]
    fn unknown_index(&self, frame: usize) -> DynamicsError {
        DynamicsError::UnknownFrame {
            frame: format!("#{frame}"),
            allowed: format!("frame indices are 0 to {}", self.frames.len().saturating_sub(1)),
        }
    }

    #[cold]
    fn unknown_name(&self, name: &str) -> DynamicsError {
        // the five closest names by edit distance (ties in frame order)
        let mut scored: Vec<(usize, usize)> = self.frames.iter().enumerate().map(|(i, f)| (edit_distance(name, &f.name), i)).collect();
        scored.sort();
        let close: Vec<String> = scored.iter().take(5).map(|&(_, i)| format!("'{}' ({})", self.frames[i].name, self.frames[i].kind.name())).collect();
        DynamicsError::UnknownFrame {
            frame: format!("'{name}'"),
            allowed: format!("the closest of its {} frames: {}", self.frames.len(), close.join(", ")),
        }
    }

    #[cold]
    fn ambiguous(&self, name: &str) -> DynamicsError {
        let kinds: Vec<&str> = self.frames.iter().filter(|f| f.name == name).map(|f| f.kind.name()).collect();
        DynamicsError::AmbiguousFrame { frame: name.to_string(), kinds: kinds.join(", ") }
    }
}

fn check_six(bias: &[f64]) -> Result<(), DynamicsError> {
    if bias.len() != 6 {
        return Err(DynamicsError::Shape { argument: "bias".into(), expected: "(6,)".into(), actual: format!("({},)", bias.len()) });
    }
    Ok(())
}

/// Levenshtein distance of two strings (characters), for suggesting frame names.
fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut diag = row[0];
        row[0] = i + 1;
        for (j, cb) in b.iter().enumerate() {
            let up = row[j + 1];
            row[j + 1] = (diag + usize::from(ca != *cb)).min(up + 1).min(row[j] + 1);
            diag = up;
        }
    }
    row[b.len()]
}

/// `^i X_0` for the frame's body and its ancestors, into `ws.x_world`.
#[inline]
fn chain_placements(model: &Model, ws: &mut Workspace, q: &[f64], frame: &Frame) {
    let Some(b) = frame.body else { return };
    // ^j X_0 = X_J(q_j) X_T,j ^parent X_0, root first
    for &j in model.ancestors_of(b) {
        let joint = &model.joints[j];
        let x = joint.transform(q[j]);
        ws.x_world[j] = match joint.parent {
            Some(p) => x.compose(&ws.x_world[p]),
            None => x,
        };
    }
}

/// `^F X_0 = ^F X_b ^b X_0` (after [`chain_placements`]).
#[inline]
fn frame_in_world(ws: &Workspace, frame: &Frame) -> Transform {
    match frame.body {
        Some(b) => frame.placement.compose(&ws.x_world[b]),
        None => frame.placement,
    }
}

/// The joint axis in world coordinates, `E^T a` for `E = ^j E_0`.
#[inline(always)]
fn world_axis(joint: &Joint, e: &Matrix3<f64>) -> Vector3<f64> {
    match joint.axis_kind {
        AxisKind::X => Vector3::new(e[(0, 0)], e[(0, 1)], e[(0, 2)]),
        AxisKind::Y => Vector3::new(e[(1, 0)], e[(1, 1)], e[(1, 2)]),
        AxisKind::Z => Vector3::new(e[(2, 0)], e[(2, 1)], e[(2, 2)]),
        AxisKind::General => e.tr_mul(&joint.axis),
    }
}

/// Writes `[lin; ang]` into a 6-slot column.
#[inline(always)]
fn put(out: &mut [f64], lin: &Vector3<f64>, ang: &Vector3<f64>) {
    out[0] = lin.x;
    out[1] = lin.y;
    out[2] = lin.z;
    out[3] = ang.x;
    out[4] = ang.y;
    out[5] = ang.z;
}

/// The Jacobian columns and/or the bias acceleration of `frame` in `reference`, after
/// [`chain_placements`].
fn columns(
    model: &Model,
    ws: &Workspace,
    frame: &Frame,
    reference: Reference,
    mut bias: Option<(&[f64], &mut [f64])>,
    mut jacobian: Option<&mut DMatrix<f64>>,
) {
    if let Some(j) = jacobian.as_deref_mut() {
        j.as_mut_slice().fill(0.0);
    }
    let Some(b) = frame.body else {
        if let Some((_, out)) = bias {
            out.fill(0.0);
        }
        return;
    };
    // E_F (world to frame axes) and p (frame origin, world coordinates); WORLD needs neither
    let x_frame = if reference == Reference::World { Transform::IDENTITY } else { frame_in_world(ws, frame) };
    let (e_frame, p) = (&x_frame.rot, &x_frame.trans);
    // body velocity (v_o, w) and acceleration at q'' = 0 (a_o, w'): world coordinates, world origin
    let mut v = Motion::ZERO;
    let mut a = Motion::ZERO;
    for &j in model.ancestors_of(b) {
        let joint = &model.joints[j];
        let x = &ws.x_world[j];
        // a_j: world axis; r_j = the joint frame's origin (on the axis), world coordinates
        let axis = world_axis(joint, &x.rot);
        let r = &x.trans;
        // ^0 S_j = (w, v_o) in Featherstone's order
        let s = match joint.kind {
            JointKind::Revolute => Motion::new(axis, r.cross(&axis)),
            JointKind::Prismatic => Motion::new(Vector3::zeros(), axis),
        };
        if let Some(jac) = jacobian.as_deref_mut() {
            let col = &mut jac.as_mut_slice()[6 * j..6 * j + 6];
            match reference {
                Reference::World => put(col, &s.lin, &s.ang),
                Reference::LocalWorldAligned | Reference::Local => {
                    // linear: velocity of the frame origin, v_o + w x p
                    let lin = match joint.kind {
                        JointKind::Revolute => axis.cross(&(p - r)),
                        JointKind::Prismatic => axis,
                    };
                    if reference == Reference::Local {
                        put(col, &(e_frame * lin), &(e_frame * s.ang));
                    } else {
                        put(col, &lin, &s.ang);
                    }
                }
            }
        }
        if let Some((qd, _)) = bias.as_ref() {
            // a += v_before(j) x S_j q'_j;  v += S_j q'_j
            let sq = s.scale(qd[j]);
            a += v.cross_motion(&sq);
            v += sq;
        }
    }
    if let Some((_, out)) = bias.as_mut() {
        let (w, wd) = (&v.ang, &a.ang);
        match reference {
            // (a_o + w x v_o, w')
            Reference::World => put(out, &(a.lin + w.cross(&v.lin)), wd),
            Reference::LocalWorldAligned | Reference::Local => {
                // v_p = v_o + w x p, a'_p = a_o + w' x p, classical: a'_p + w x v_p
                let v_p = v.lin + w.cross(p);
                let lin = a.lin + wd.cross(p) + w.cross(&v_p);
                if reference == Reference::Local {
                    put(out, &(e_frame * lin), &(e_frame * wd));
                } else {
                    put(out, &lin, wd);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn edit_distance_counts_insertions_deletions_and_substitutions() {
        assert_eq!(edit_distance("panda_hand", "panda_hand"), 0);
        assert_eq!(edit_distance("panda_hnd", "panda_hand"), 1);
        assert_eq!(edit_distance("", "abc"), 3);
        assert_eq!(edit_distance("kitten", "sitting"), 3);
    }

    #[test]
    fn kinds_and_references_round_trip_their_names() {
        for k in FrameKind::ALL {
            assert_eq!(FrameKind::from_name(k.name()), Some(k));
        }
        for r in Reference::ALL {
            assert_eq!(Reference::from_name(r.name()), Some(r));
        }
        assert_eq!(Reference::from_name("WORLD"), None);
    }
}
