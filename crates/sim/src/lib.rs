//! # adaptarm-sim
//!
//! Closed-loop simulation of adaptive robot-arm control: the plant (any [`adaptarm_dynamics::Dynamics`]
//! with unmodelled friction, a payload change, a bounded disturbance), a controller of the KCO89
//! structure with its adaptation law ([`adaptarm_control`]), run in continuous time or as a
//! sampled-data loop with sensors and actuators; logs of named arrays, metrics, passivity and
//! Lyapunov certificates, scenario files, batches over all cores, and a portable run file.
//!
//! * [`ode`], [`rk4`], [`dop853`]: integrators on a flat state vector.
//! * [`plant`] (the [`Plant`] interface and the one-arm [`ArmPlant`]), [`disturbance`],
//!   [`sensor`]: what is outside the controller. The controller itself, with its model, law,
//!   velocity source, trajectory and torque limits, is [`adaptarm_control::ControllerStack`].
//! * [`closed_loop`]: the engine ([`ClosedLoop::run`]).
//! * [`log`], [`metrics`], [`passivity`], [`lyapunov`], [`cooperative_lyapunov`]: what a run
//!   returns; [`progress`]: how far a running one has got.
//! * [`scenario`], [`runner`]: scenario files, one call per scenario, batches.
//! * [`npz`]: saving a run.
//! * [`robot`], [`robot_cache`], [`toml_reader`]: building a scenario's arms (URDF robots reused
//!   across runs); reading TOML with every mistake collected.

// index loops read as the equations they implement (`x[i] += h/6 (k1[i] + 2 k2[i] + ...)`)
#![allow(clippy::needless_range_loop)]
#![warn(missing_docs)]

pub mod advice;
pub mod error;
pub mod ode;
pub mod rk4;
pub mod dop853;
pub mod disturbance;
pub mod plant;
pub mod cooperative;
pub mod cooperative_scenario;
pub mod cooperative_lyapunov;
pub mod sensor;
pub mod log;
pub mod metrics;
pub mod lyapunov;
pub mod passivity;
pub mod closed_loop;
pub mod progress;
pub mod toml_reader;
pub mod registry;
pub mod scenario;
pub mod robot;
pub mod robot_cache;
pub mod runner;
pub mod lanes;
pub mod exact_key;
mod lanes_slotine_li;
pub mod npz;

pub use closed_loop::{ClosedLoop, InitialState, Integrator, Mode, Settings, Simulation};
pub use dop853::{Dop853, Tolerances};
pub use advice::Warning;
pub use error::{Mistake, SimError, StepError};
pub use log::{Channel, LogLayout, Run, RunInfo, RunLog, RunStatus, Series};
pub use metrics::{compute_cooperative_metrics, compute_metrics, CooperativeMetrics, Metrics, MetricsOptions, SettlingBand};
pub use ode::{FnSystem, OdeSystem};
pub use passivity::{certify, Certificate, Inequality, MonitorConfig, StrictPassivity};
pub use plant::{ArmPlant, Friction, PayloadChange, Plant};
pub use cooperative::{CooperativePlant, CooperativePlantParts, PlantArm};
pub use cooperative_scenario::{is_cooperative, CooperativeScenario};
pub use cooperative_lyapunov::{CooperativeLyapunov, CooperativeLyapunovParts, LawTerm};
pub use adaptarm_control::{ControllerStack, LoopController, StackParts, TorqueLimits, VelocitySource};
pub use progress::RunProgress;
pub use rk4::Rk4;
pub use lanes::{run_batch_map, run_batch_with, BatchOptions, BatchReport, Isa};
pub use runner::{build_loop, build_loop_with, build_stack, build_stack_for, run_batch, stack_parts, run_many, run_in_engine, run_scenario, run_scenario_and_save, run_scenario_with_progress, sweep};
pub use registry::{cooperative_registry, registry, Kind, KindCategory, KindEntry};
pub use scenario::{load_scenario, Scenario, StackSpec};
pub use npz::{read_npz, save_run};
