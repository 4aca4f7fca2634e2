//! # adaptarm-control
//!
//! Controllers under the one structure of Kelly, Carelli & Ortega 1989 (eq. 3.2),
//!
//! ```text
//! tau = H^(q) f1 + C^(q, q') f2 + G^(q) - K_D f3 = Phi(q, q', f1, f2) theta^ - K_D f3,
//! Phi(q, q', f1, f2) = Y(q, q', q'_r = f2, q''_r = f1)          (the Slotine-Li regressor)
//! ```
//!
//! and parameter update laws designed apart from them: any [`AdaptationLaw`] works with any
//! adaptive [`Controller`], because the two meet only through `Phi` and the passivity output `v`.
//!
//! Every block is a continuous-time system: it declares its state, state derivative and output;
//! the simulator decides whether it is integrated with the plant or executed every `T` seconds with
//! a zero-order hold.

//!
//! * Controllers ([`Controller`]): [`SlotineLi`], [`SadeghHorowitz`], [`Kco89Controller`],
//!   [`ComputedTorque`], [`PdGravity`], [`PassivityBased`], and the position-only
//!   [`Pt01Controller`] (desired compensation); a user's own is any `impl Controller`.
//! * Velocity observers ([`Observer`]): [`DirtyDerivative`], [`Pt01Observer`] (one-step finite
//!   differences are a property of the sampled loop, in the simulator).
//! * Adaptation laws ([`AdaptationLaw`]): [`Gradient`], [`ProportionalIntegral`], [`Composite`],
//!   each with the [`Robust`] modifications (sigma, switching sigma, e-modification, projection,
//!   dead zone); gains are [`GainMatrix`] (diagonal or full SPD).
//! * Trajectories ([`Trajectory`]): [`Quintic`] (and [`kco89_reference`]), [`ViaPoints`],
//!   [`Sinusoid`], [`Table`], [`PlanarCircle`] (an end-point circle of a planar two-link arm by
//!   inverse kinematics, PT01's experiment).
//! * Cooperative control of several arms carrying one object ([`cooperative`]: Zribi & Ahmad
//!   1991): [`CooperativeController`], a [`LoopController`] like the one-arm [`ControllerStack`].

#![warn(missing_docs)]
// index loops read as the equations they implement (`f1[i] = qdd_d[i] - lambda[i] e'[i]`)
#![allow(clippy::needless_range_loop)]

pub mod error;
pub mod controller;
pub mod adaptation;
pub mod trajectory;

mod checks;
mod spline;
pub mod gain_matrix;

pub mod slotine_li;
pub mod passivity_based;
pub mod sadegh_horowitz;
pub mod kco89;
pub mod computed_torque;
pub mod pd_gravity;
pub mod pt01;

pub mod observer;
pub mod dirty_derivative;
pub mod pt01_observer;

pub mod gradient;
pub mod proportional_integral;
pub mod composite;
pub mod robust;

pub mod loop_controller;
pub mod cooperative;
pub mod stack;
pub mod torque_limits;
pub mod velocity_source;

pub mod quintic;
pub mod via_points;
pub mod sinusoid;
pub mod table;
pub mod circle;

pub use adaptation::{check_adaptation_inputs, AdaptationInputs, AdaptationLaw};
pub use controller::{kco89_regressor, kco89_torque, kco89_torque_sum, regressor_point, Controller, Measurement, Reference, Signals};
pub use error::ControlError;
pub use trajectory::Trajectory;

pub use gain_matrix::GainMatrix;

pub use computed_torque::ComputedTorque;
pub use kco89::{FilterStart, Kco89Controller};
pub use passivity_based::PassivityBased;
pub use pd_gravity::PdGravity;
pub use pt01::Pt01Controller;
pub use observer::{Observer, ObserverInputs};
pub use dirty_derivative::DirtyDerivative;
pub use pt01_observer::Pt01Observer;
pub use sadegh_horowitz::SadeghHorowitz;
pub use slotine_li::SlotineLi;

pub use composite::Composite;
pub use gradient::Gradient;
pub use proportional_integral::ProportionalIntegral;
pub use robust::{Leakage, Robust};
pub use loop_controller::{ControllerInfo, LoopController};
pub use cooperative::{CooperativeController, CooperativeParts};
pub use stack::{ControllerStack, StackParts};
pub use torque_limits::TorqueLimits;
pub use velocity_source::VelocitySource;

pub use quintic::{kco89_reference, Quintic};
pub use sinusoid::Sinusoid;
pub use table::Table;
pub use circle::{Elbow, PlanarCircle};
pub use via_points::ViaPoints;
