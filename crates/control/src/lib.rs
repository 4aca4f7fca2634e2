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

pub mod error;
pub mod controller;
pub mod adaptation;
pub mod trajectory;

pub use adaptation::{AdaptationInputs, AdaptationLaw};
pub use controller::{kco89_torque, Controller, Measurement, Reference, Signals};
pub use error::ControlError;
pub use trajectory::Trajectory;
