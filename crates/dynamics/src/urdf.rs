//! Loading a [`crate::Model`] from a URDF robot description.
//!
//! Revolute and continuous joints become [`JointKind::Revolute`], prismatic joints
//! [`JointKind::Prismatic`]. Fixed joints do not become joints: the link behind a fixed joint is rigidly
//! part of the moving body it hangs from, so its inertia is moved into that body's frame and added to
//! it, through chains of fixed joints of any length. Links fixed (directly or through fixed joints) to
//! the root do not move and are dropped. `<mimic>` is ignored: a mimic joint is an independent joint.
//!
//! Bodies are numbered depth-first from the root, parents first. Among the joints leaving one link,
//! the traversal takes them in byte-wise order of their names: urdfdom keeps the joints in a map
//! sorted by name and Pinocchio's URDF parser walks its child lists, so this numbering is Pinocchio's
//! (`pinocchio.buildModelFromUrdf(path).names`), which keeps parameter vectors comparable with it.
//!
//! Every link and every joint also becomes a [`crate::frames::Frame`], in the same traversal order
//! (Pinocchio's frame order, without its `universe`): the root link's, then per joint its frame
//! and its child link's, on the moving body the link belongs to (a fixed joint's two at the child
//! link's pose in that body).
//!
//! # Math
//!
//! ```text
//! link inertia in link frame L:    c = xyz_i,  I_c = R_i I_urdf R_i^T,  R_i = rpy(inertial origin)
//! pose of a link L behind a fixed joint with origin (R_o, p_o), whose parent P sits at (R_P, p_P)
//! in the moving body B:            R_L = R_P R_o,  p_L = p_P + R_P p_o
//! body inertia:                    I_B = sum over links L rigidly in B of  X_L^T I_L X_L,  X_L = ^L X_B
//! joint placement (parent_from_joint) of a moving joint leaving P: (R_P R_o, p_P + R_P p_o)
//! ```
//!
//! # References
//!
//! URDF XML specification, <http://wiki.ros.org/urdf/XML> (`<link>`, `<joint>`, `<inertial>`);
//! Pinocchio, `src/parsers/urdf/model.cpp` (merging of fixed joints, traversal order);
//! Featherstone 2008, *Rigid Body Dynamics Algorithms*, sec. 2.13 (transforming inertias).

use std::collections::HashMap;
use std::path::Path;

use nalgebra::{Matrix3, Vector3};

use crate::error::DynamicsError;
use crate::frames::{Frame, FrameKind};
use crate::model::{validate_rigid_body_as, InertiaCheck, JointKind, Model};
use crate::spatial::{rpy, SpatialInertia, Transform};

/// The model described by the URDF text `text`: one joint per revolute, continuous or prismatic URDF
/// joint, fixed joints merged, bodies numbered parents first in Pinocchio's order.
///
/// `Model::name` is the robot's name and `Model::root_name` the root link's. Joint limits
/// (`limits`, `effort_limit`, `velocity_limit`) are copied from `<limit>`; continuous joints and
/// joints without `<limit>` have no position limits (`-inf, inf`), and a joint without `<limit>` has
/// infinite effort and velocity limits. (The parser cannot tell a missing `<limit>` from one whose
/// numbers are all zero; both are read as "no limit".) A link without `<inertial>` is massless. The
/// root link and the links fixed to it never move: their inertias are ignored, but checked like
/// every other link's (every number of the file is).
///
/// # Errors
///
/// * [`DynamicsError::MalformedUrdf`]: the text is not well-formed XML, a required element or
///   attribute is missing or unparsable (urdf-rs's message), a link or joint name is defined twice,
///   the robot has no link, or a `<limit>` has `upper < lower` or a negative effort or velocity.
/// * [`DynamicsError::UnknownLink`]: a joint's parent or child is not a link of the robot.
/// * [`DynamicsError::NotATree`]: a link is the child of two joints, or joints form a cycle.
/// * [`DynamicsError::SeveralRoots`]: more than one link is no joint's child.
/// * [`DynamicsError::UnsupportedJoint`]: a floating, planar or spherical joint.
/// * [`DynamicsError::BadAxis`]: a moving joint's axis is zero or not finite, or any joint's axis
///   is not finite.
/// * [`DynamicsError::NotFinite`]: NaN or infinity in an origin, mass or inertia of any link or
///   joint; NaN in any limit, a lower position limit of `+inf` or an upper one of `-inf` (other
///   infinite limits mean "none").
/// * [`DynamicsError::BadMass`], [`DynamicsError::BadInertia`]: a link's mass is negative, or its
///   inertia is not positive semidefinite or breaks the triangle inequality; for every link,
///   moving or not.
/// * [`DynamicsError::NoJoints`]: no revolute, continuous or prismatic joint.
///
/// Every error names the link or joint at fault. No input makes this function panic.
///
/// # References
///
/// URDF XML specification, <http://wiki.ros.org/urdf/XML>; Pinocchio, `src/parsers/urdf/model.cpp`.
pub fn model_from_urdf_str(text: &str) -> Result<Model, DynamicsError> {
    model_from_urdf_str_with(text, InertiaCheck::Physical)
}

/// As [`model_from_urdf_str`], with the links' inertias checked as `check` says (and the model's
/// [`Model::inertia_check`] set to it).
///
/// # Errors
///
/// As [`model_from_urdf_str`].
pub fn model_from_urdf_str_with(text: &str, check: InertiaCheck) -> Result<Model, DynamicsError> {
    let robot = urdf_rs::read_from_string(text).map_err(|e| DynamicsError::MalformedUrdf { reason: e.to_string() })?;
    model_from_robot(&robot, check)
}

/// The model described by the URDF file at `path` (see [`model_from_urdf_str`]).
///
/// # Errors
///
/// [`DynamicsError::Io`] naming the path when the file cannot be read; otherwise as
/// [`model_from_urdf_str`], with the path prefixed to the reason of a
/// [`DynamicsError::MalformedUrdf`].
///
/// # References
///
/// URDF XML specification, <http://wiki.ros.org/urdf/XML>.
pub fn model_from_urdf_file(path: impl AsRef<Path>) -> Result<Model, DynamicsError> {
    let path = path.as_ref();
    model_from_urdf_text(&read_urdf_file(path)?, path, InertiaCheck::Physical)
}

/// The text of the URDF file at `path`.
///
/// # Errors
///
/// [`DynamicsError::Io`] naming the path when the file cannot be read.
pub fn read_urdf_file(path: &Path) -> Result<String, DynamicsError> {
    std::fs::read_to_string(path).map_err(|e| DynamicsError::Io { path: path.display().to_string(), reason: e.to_string() })
}

/// As [`model_from_urdf_str_with`], for `text` read from `origin`, whose path is prefixed to the
/// reason of a [`DynamicsError::MalformedUrdf`].
///
/// # Errors
///
/// As [`model_from_urdf_str`].
pub fn model_from_urdf_text(text: &str, origin: &Path, check: InertiaCheck) -> Result<Model, DynamicsError> {
    model_from_urdf_str_with(text, check).map_err(|e| match e {
        DynamicsError::MalformedUrdf { reason } => DynamicsError::MalformedUrdf { reason: format!("{}: {reason}", origin.display()) },
        other => other,
    })
}

/// A pose `(rotation, origin)` of a frame in another frame.
type Pose = (Matrix3<f64>, Vector3<f64>);

/// A moving body collected during the traversal, before it is added to the model.
struct BodyRecord<'a> {
    joint: &'a str,
    link: &'a str,
    kind: JointKind,
    parent: Option<usize>,
    parent_from_joint: Pose,
    axis: Vector3<f64>,
    limits: (f64, f64),
    effort_limit: f64,
    velocity_limit: f64,
    inertia: SpatialInertia,
}

/// Builds the model from a parsed URDF: checks the graph, walks it, merges fixed joints, checks
/// every number of the file.
fn model_from_robot(robot: &urdf_rs::Robot, check: InertiaCheck) -> Result<Model, DynamicsError> {
    let links = &robot.links;
    let joints = &robot.joints;

    // Link and joint names are unique.
    let mut link_index: HashMap<&str, usize> = HashMap::with_capacity(links.len());
    for (i, link) in links.iter().enumerate() {
        if link_index.insert(link.name.as_str(), i).is_some() {
            return Err(DynamicsError::MalformedUrdf {
                reason: format!("link '{}' is defined more than once", link.name),
            });
        }
    }
    let mut joint_names: HashMap<&str, usize> = HashMap::with_capacity(joints.len());
    for (j, joint) in joints.iter().enumerate() {
        if joint_names.insert(joint.name.as_str(), j).is_some() {
            return Err(DynamicsError::MalformedUrdf {
                reason: format!("joint '{}' is defined more than once", joint.name),
            });
        }
    }
    if links.is_empty() {
        return Err(DynamicsError::MalformedUrdf { reason: "the robot has no <link>".into() });
    }

    // parent_joint[l]: the joint whose child is link l; children[l]: joints leaving link l.
    let mut parent_joint: Vec<Option<usize>> = vec![None; links.len()];
    let mut children: Vec<Vec<usize>> = vec![Vec::new(); links.len()];
    let mut ends: Vec<(usize, usize)> = Vec::with_capacity(joints.len());
    for (j, joint) in joints.iter().enumerate() {
        let find = |name: &str| {
            link_index
                .get(name)
                .copied()
                .ok_or_else(|| DynamicsError::UnknownLink { joint: joint.name.clone(), link: name.to_string() })
        };
        let parent = find(&joint.parent.link)?;
        let child = find(&joint.child.link)?;
        if let Some(other) = parent_joint.get(child).copied().flatten() {
            let other_name = joints.get(other).map_or("", |o| o.name.as_str());
            return Err(DynamicsError::NotATree {
                reason: format!(
                    "link '{}' is the child of both joint '{other_name}' and joint '{}'",
                    joint.child.link, joint.name
                ),
            });
        }
        if let Some(slot) = parent_joint.get_mut(child) {
            *slot = Some(j);
        }
        if let Some(list) = children.get_mut(parent) {
            list.push(j);
        }
        ends.push((parent, child));
    }

    // Exactly one root: the link that is no joint's child.
    let roots: Vec<usize> = (0..links.len()).filter(|l| parent_joint.get(*l).copied().flatten().is_none()).collect();
    let root = match roots.as_slice() {
        [r] => *r,
        [] => {
            let first = joints.first().map_or("", |j| j.name.as_str());
            return Err(DynamicsError::NotATree {
                reason: format!(
                    "every link is the child of a joint, so the joints form a cycle (for example through joint '{first}')"
                ),
            });
        }
        several => {
            let names: Vec<&str> = several.iter().filter_map(|l| links.get(*l)).map(|l| l.name.as_str()).collect();
            return Err(DynamicsError::SeveralRoots { roots: names.join(", ") });
        }
    };

    // Depth-first order from the root, siblings by joint name (urdfdom's and so Pinocchio's order).
    for list in &mut children {
        list.sort_by(|a, b| {
            let name = |j: &usize| joints.get(*j).map_or("", |x| x.name.as_str());
            name(a).cmp(name(b))
        });
    }
    let mut order: Vec<usize> = Vec::with_capacity(links.len());
    let mut visited = vec![false; links.len()];
    let mut stack = vec![root];
    while let Some(l) = stack.pop() {
        match visited.get_mut(l) {
            Some(v) if !*v => *v = true,
            _ => continue,
        }
        order.push(l);
        if let Some(list) = children.get(l) {
            stack.extend(list.iter().rev().filter_map(|j| ends.get(*j)).map(|(_, child)| *child));
        }
    }
    if let Some(l) = (0..links.len()).find(|l| !visited.get(*l).copied().unwrap_or(false)) {
        let link = links.get(l).map_or("", |x| x.name.as_str());
        let joint = parent_joint.get(l).copied().flatten().and_then(|j| joints.get(j)).map_or("", |j| j.name.as_str());
        return Err(DynamicsError::NotATree {
            reason: format!(
                "link '{link}' (child of joint '{joint}') is not reachable from the root: the joints form a cycle"
            ),
        });
    }

    // frame[l]: the moving body link l is rigidly part of (None: the fixed root) and l's pose in it.
    let mut frame: Vec<(Option<usize>, Pose)> = vec![(None, (Matrix3::identity(), Vector3::zeros())); links.len()];
    let mut bodies: Vec<BodyRecord> = Vec::new();
    // the joints in traversal order with their parent and child links, for the frames
    let mut visited: Vec<(&urdf_rs::Joint, usize, usize)> = Vec::with_capacity(joints.len());
    for &l in &order {
        let Some(link) = links.get(l) else { continue };
        if let Some(joint) = parent_joint.get(l).copied().flatten().and_then(|j| joints.get(j)) {
            let parent = link_index.get(joint.parent.link.as_str()).copied().unwrap_or(root);
            visited.push((joint, parent, l));
            let (body, (r_p, p_p)) =
                frame.get(parent).copied().unwrap_or((None, (Matrix3::identity(), Vector3::zeros())));
            let (r_o, p_o) = origin_pose(&joint.origin, "joint origin", &joint.name)?;
            let pose = (r_p * r_o, p_p + r_p * p_o);
            let kind = match joint.joint_type {
                urdf_rs::JointType::Fixed => None,
                urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous => Some(JointKind::Revolute),
                urdf_rs::JointType::Prismatic => Some(JointKind::Prismatic),
                urdf_rs::JointType::Floating => return Err(unsupported(&joint.name, "floating")),
                urdf_rs::JointType::Planar => return Err(unsupported(&joint.name, "planar")),
                urdf_rs::JointType::Spherical => return Err(unsupported(&joint.name, "spherical")),
            };
            let here = match kind {
                None => (body, pose),
                Some(kind) => {
                    let a = joint.axis.xyz.0;
                    let axis = Vector3::new(a[0], a[1], a[2]);
                    let norm = axis.norm();
                    if !norm.is_finite() || norm < 1e-12 {
                        return Err(DynamicsError::BadAxis { joint: joint.name.clone(), axis: a });
                    }
                    let continuous = joint.joint_type == urdf_rs::JointType::Continuous;
                    let (limits, effort_limit, velocity_limit) = joint_limits(&joint.limit, continuous, &joint.name)?;
                    bodies.push(BodyRecord {
                        joint: &joint.name,
                        link: &link.name,
                        kind,
                        parent: body,
                        parent_from_joint: pose,
                        axis,
                        limits,
                        effort_limit,
                        velocity_limit,
                        inertia: SpatialInertia::ZERO,
                    });
                    (Some(bodies.len() - 1), (Matrix3::identity(), Vector3::zeros()))
                }
            };
            if let Some(slot) = frame.get_mut(l) {
                *slot = here;
            }
        }
        // I_B += X_L^T I_L X_L for the body B that link L belongs to (links on the root are dropped).
        if let Some((Some(b), (r, p))) = frame.get(l).copied() {
            let inertia = link_inertia(link, check)?;
            if let Some(record) = bodies.get_mut(b) {
                record.inertia += inertia.transform_to_parent(&Transform::from_pose(r, p));
            }
        }
    }
    // the links and joints the walk did not check (the root, links fixed to it, fixed joints)
    check_every_link_and_joint(robot, check)?;
    if bodies.is_empty() {
        return Err(DynamicsError::NoJoints);
    }

    let root_name = links.get(root).map_or("", |r| r.name.as_str());
    let mut model = Model::new(&robot.name, root_name);
    model.inertia_check = check;
    // frames in traversal order (Pinocchio's): a moving joint's two come with its body; a fixed
    // joint and its child link sit where the link is, on the body it is merged into
    let mut link_frame = vec![0usize; links.len()];
    let mut records = bodies.iter();
    for &(joint, parent, l) in &visited {
        let first = model.frames.len();
        let parent_frame = Some(link_frame.get(parent).copied().unwrap_or(0));
        if joint.joint_type == urdf_rs::JointType::Fixed {
            let (body, (r, p)) = frame.get(l).copied().unwrap_or((None, (Matrix3::identity(), Vector3::zeros())));
            let placement = Transform::from_pose(r, p);
            let link = links.get(l).map_or("", |x| x.name.as_str());
            std::sync::Arc::make_mut(&mut model.frames).push(Frame { name: joint.name.clone(), kind: FrameKind::FixedJoint, body, parent_frame, placement });
            std::sync::Arc::make_mut(&mut model.frames).push(Frame { name: link.to_string(), kind: FrameKind::Link, body, parent_frame: Some(first), placement });
        } else if let Some(record) = records.next() {
            add_body(&mut model, record)?;
            if let Some(f) = std::sync::Arc::make_mut(&mut model.frames).get_mut(first) {
                f.parent_frame = parent_frame;
            }
        }
        if let Some(slot) = link_frame.get_mut(l) {
            *slot = first + 1;
        }
    }
    Ok(model)
}

/// Adds a collected body to the model, with its joint's limits.
fn add_body(model: &mut Model, record: &BodyRecord) -> Result<(), DynamicsError> {
    let i = model.add_joint(
        record.joint,
        record.link,
        record.kind,
        record.parent,
        record.parent_from_joint,
        record.axis,
        record.inertia,
    )?;
    if let Some(j) = model.joints.get_mut(i) {
        j.limits = record.limits;
        j.effort_limit = record.effort_limit;
        j.velocity_limit = record.velocity_limit;
    }
    Ok(())
}

/// Checks the numbers of every `<link>` and `<joint>` in document order, whether it moves or not
/// (the root link, links on fixed joints, joints the model drops; called after the walk, so a
/// moving body's error is reported as the walk finds it): each link's inertial as
/// [`validate_rigid_body_as`] says (mass finite and `>= 0`, origin and inertia finite, inertia
/// as `check` says), each joint's origin and axis finite, a moving joint's axis non-zero, no NaN
/// in a `<limit>`. The traversal checks the rest (limits' order and signs of moving joints).
///
/// # Errors
///
/// The first failure, naming its link or joint: [`DynamicsError::NotFinite`],
/// [`DynamicsError::BadMass`], [`DynamicsError::BadInertia`], [`DynamicsError::BadAxis`].
fn check_every_link_and_joint(robot: &urdf_rs::Robot, check: InertiaCheck) -> Result<(), DynamicsError> {
    for link in &robot.links {
        link_inertia(link, check)?;
    }
    for joint in &robot.joints {
        origin_pose(&joint.origin, "joint origin", &joint.name)?;
        let a = joint.axis.xyz.0;
        let moving = !matches!(joint.joint_type, urdf_rs::JointType::Fixed);
        if a.iter().any(|v| !v.is_finite()) || (moving && Vector3::new(a[0], a[1], a[2]).norm() < 1e-12) {
            return Err(DynamicsError::BadAxis { joint: joint.name.clone(), axis: a });
        }
        let l = &joint.limit;
        for (what, v) in [("lower position limit", l.lower), ("upper position limit", l.upper), ("effort limit", l.effort), ("velocity limit", l.velocity)] {
            if v.is_nan() {
                return Err(DynamicsError::NotFinite { what: what.into(), name: joint.name.clone(), value: v });
            }
        }
    }
    Ok(())
}

/// [`DynamicsError::UnsupportedJoint`] for `joint` of URDF type `kind`.
fn unsupported(joint: &str, kind: &str) -> DynamicsError {
    DynamicsError::UnsupportedJoint { joint: joint.to_string(), kind: kind.to_string() }
}

/// `(rpy(r, p, y), xyz)` of an `<origin>`, checked finite.
fn origin_pose(origin: &urdf_rs::Pose, what: &str, name: &str) -> Result<Pose, DynamicsError> {
    for v in origin.xyz.0.iter().chain(origin.rpy.0.iter()) {
        if !v.is_finite() {
            return Err(DynamicsError::NotFinite { what: what.to_string(), name: name.to_string(), value: *v });
        }
    }
    let [x, y, z] = origin.xyz.0;
    let [roll, pitch, yaw] = origin.rpy.0;
    Ok((rpy(roll, pitch, yaw), Vector3::new(x, y, z)))
}

/// A link's inertia about its frame origin: `c = xyz`, `I_c = R I_urdf R^T`, checked before conversion.
fn link_inertia(link: &urdf_rs::Link, check: InertiaCheck) -> Result<SpatialInertia, DynamicsError> {
    let inertial = &link.inertial;
    let (r, com) = origin_pose(&inertial.origin, "inertial origin", &link.name)?;
    let t = &inertial.inertia;
    let i_urdf = Matrix3::new(t.ixx, t.ixy, t.ixz, t.ixy, t.iyy, t.iyz, t.ixz, t.iyz, t.izz);
    for v in i_urdf.iter() {
        if !v.is_finite() {
            return Err(DynamicsError::NotFinite { what: "inertia".into(), name: link.name.clone(), value: *v });
        }
    }
    let rotated = r * i_urdf * r.transpose();
    let i_c = (rotated + rotated.transpose()) * 0.5;
    let mass = inertial.mass.value;
    validate_rigid_body_as(&link.name, mass, &com, &i_c, check)?;
    Ok(SpatialInertia::from_com(mass, com, i_c))
}

/// `((lower, upper), effort, velocity)` of a moving joint's `<limit>`.
fn joint_limits(
    limit: &urdf_rs::JointLimit,
    continuous: bool,
    joint: &str,
) -> Result<((f64, f64), f64, f64), DynamicsError> {
    let none = ((f64::NEG_INFINITY, f64::INFINITY), f64::INFINITY, f64::INFINITY);
    let absent = limit.lower == 0.0 && limit.upper == 0.0 && limit.effort == 0.0 && limit.velocity == 0.0;
    if absent {
        return Ok(none);
    }
    let not_finite =
        |what: &str, value: f64| DynamicsError::NotFinite { what: what.into(), name: joint.to_string(), value };
    let malformed = |reason: String| DynamicsError::MalformedUrdf { reason: format!("joint '{joint}': {reason}") };
    for (what, v) in [("effort limit", limit.effort), ("velocity limit", limit.velocity)] {
        if v.is_nan() {
            return Err(not_finite(what, v));
        }
        if v < 0.0 {
            return Err(malformed(format!("{what} {v} is negative; it must be >= 0")));
        }
    }
    if continuous {
        return Ok(((f64::NEG_INFINITY, f64::INFINITY), limit.effort, limit.velocity));
    }
    let (lower, upper) = (limit.lower, limit.upper);
    if lower.is_nan() || lower == f64::INFINITY {
        return Err(not_finite("lower position limit", lower));
    }
    if upper.is_nan() || upper == f64::NEG_INFINITY {
        return Err(not_finite("upper position limit", upper));
    }
    if upper < lower {
        return Err(malformed(format!("upper position limit {upper} is smaller than lower position limit {lower}")));
    }
    Ok(((lower, upper), limit.effort, limit.velocity))
}
