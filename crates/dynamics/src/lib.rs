//! # adaptarm-dynamics
//!
//! Rigid-body dynamics of robot arms for adaptive control: any kinematic tree loaded from URDF, and
//! the closed-form arms of the papers, behind one interface ([`Dynamics`]).
//!
//! * [`real`]: the number type of the scalar-generic algorithms (`f64`, or SIMD lanes of runs).
//! * [`spatial`]: 6-D motion/force algebra.
//! * [`model`]: the immutable kinematic tree and its parameter vector; [`urdf`]: loading one.
//! * [`frames`]: named frames of a tree, their placements, Jacobians and bias accelerations.
//! * [`rnea`], [`crba`], [`coriolis`], [`aba`], [`forward_dynamics`], [`energy`]: the algorithms, one
//!   file each.
//! * [`regressor`]: the Slotine-Li regressor and the pieces composite adaptation needs.
//! * [`base_parameters`]: a numerical minimal parameter set and its regressor.
//! * [`identification`]: least-squares base parameters from measured motion and torque.
//! * [`closed_form`]: the KCO89 and PT01 two-link arms.
//! * [`spatial_real`], [`aba_real`], [`regressor_real`]: the ABA and the Slotine-Li regressor (full
//!   or base form) written over [`Real`], for runs in SIMD lanes; the `f64` instance gives the bits
//!   of [`aba`] and [`regressor`].
//!
//! Every algorithm takes the model by shared reference and writes into a caller-owned
//! [`Workspace`]; none allocates after set-up.

// Index loops read like the equations they implement.
#![allow(clippy::needless_range_loop)]

pub mod error;
pub mod real;
pub mod spatial;
pub mod model;
pub mod frames;
pub mod workspace;
pub mod dynamics;
pub mod urdf;
pub mod rnea;
pub mod crba;
pub mod coriolis;
pub mod aba;
pub mod forward_dynamics;
pub mod energy;
pub mod regressor;
mod tree_dynamics;
pub mod closed_form;
pub mod base_parameters;
pub mod identification;
pub mod spatial_real;
pub mod aba_real;
pub mod regressor_real;
pub mod regressor_products_real;

pub use dynamics::Dynamics;
pub use error::DynamicsError;
pub use frames::{Frame, FrameKind, Reference};
pub use model::{ExtraParameters, InertiaCheck, Joint, JointKind, Model};
pub use workspace::Workspace;
pub use real::{LaneMask, LaneWidth, Lanes, Real, Width};
pub use aba_real::aba_real;
pub use regressor_real::{base_column_map, project_real, slotine_li_real};
pub use regressor_products_real::{slotine_li_products_real, slotine_li_products_real_with, ProductColumns};
pub use spatial_real::{BodyParameters, RealWorkspace};
pub use closed_form::{Kco89Arm, Pt01Arm};
