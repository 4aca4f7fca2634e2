//! Several arms carrying one rigid object (Zribi & Ahmad 1991): the object's dynamics and
//! regressor, grasp maps and load distribution, grasp-frame kinematics with `J'`, consistent
//! joint references, desired object motions, and the cooperative adaptive controller.
//!
//! * [`pose`]: task spaces (planar, spatial), rotations, the object's tracking error.
//! * [`object`]: the object's Newton-Euler equation and regressor [`RigidObject`].
//! * [`grasp`]: grasp maps `G_i`, [`LoadDistribution`] (`G^+_W`, internal wrenches, squeeze).
//! * [`kinematics`]: [`ArmKinematics`], an arm's grasp frame in the world with `J`, `J'`, and
//!   inverse kinematics.
//! * [`reference`]: [`ReferenceSolver`], `J q'_r = w` by a damped pseudo-inverse with a null
//!   space, and the exact `q''_r`.
//! * [`object_trajectory`]: [`ObjectTrajectory`] ([`HoldPose`], [`CircleTilt`], [`PoseWaypoints`]).
//! * [`controller`]: [`CooperativeController`] (and [`ZeroTorque`]), a
//!   [`crate::LoopController`].
//! * [`linalg`]: the small allocation-free Cholesky routines they share with the plant.

pub mod controller;
pub mod grasp;
pub mod kinematics;
pub mod linalg;
pub mod object;
pub mod object_trajectory;
pub mod pose;
pub mod reference;

pub use controller::{CooperativeArm, CooperativeController, CooperativeObject, CooperativeParts, ReferenceVariant, ZeroTorque};
pub use grasp::LoadDistribution;
pub use kinematics::ArmKinematics;
pub use object::RigidObject;
pub use object_trajectory::{CircleTilt, HoldPose, ObjectTrajectory, PoseWaypoints};
pub use pose::{Pose, TaskSpace, TrackingError};
pub use reference::ReferenceSolver;
