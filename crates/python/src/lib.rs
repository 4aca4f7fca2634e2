//! # adaptarm-python
//!
//! The Python bindings of adaptarm (module `adaptarm._core`): the one crate that knows Python.
//! It converts arguments, calls the core crates and maps their errors to Python exceptions; it
//! computes nothing itself.
//!
//! * [`robot`]: `Robot`, an arm model with its workspace.
//! * [`base`]: `BaseParameters`, a minimal parameter set.
//! * [`errors`]: the exception classes and the mapping from the core error enum.
//! * [`convert`]: numpy arrays in and out.
//! * [`sim`]: `Scenario`, `Run`, `simulate`, `simulate_batch`, `load_run` (the closed-loop simulator).
//! * [`cooperative`]: `CooperativePlant`, `za91_coop_plant` (several arms holding one object).
//! * [`controller`]: `Controller` (the controller stack for a loop of one's own), `Trajectory`,
//!   `kinds()` (the registry of kinds).
//! * [`mujoco_plant`]: MuJoCo as the engine's plant (`plant.engine = "mujoco"`), stepping a Python
//!   `adaptarm.mujoco_plant.MujocoArm`.

use std::sync::Arc;

use adaptarm_dynamics::closed_form::{Kco89Arm, Pt01Arm};
use pyo3::prelude::*;

pub mod base;
pub mod cooperative;
pub mod controller;
pub mod convert;
pub mod errors;
pub mod mujoco_plant;
pub mod robot;
pub mod sim;
mod allocator;

use robot::Robot;

/// The module's Rust allocations (runs' logs, reference tables, lane groups' buffers, the arrays
/// handed to numpy, which free through it too) go to mimalloc, not glibc's malloc. glibc gives a
/// freed run's memory (about 1 MB for a 2-s KCO89 run) back to the system and each thread's arena
/// grows again by `mprotect`, so every run started in fresh pages: in a batch of 2,000 short
/// Panda runs, page faults and `mprotect` were 16 % of the profile, and one KCO89 run took 172
/// page faults. mimalloc keeps its pages per thread. The local-dynamic TLS model is the one for a
/// library loaded with `dlopen`, as Python loads this module. Python's own allocations are not
/// affected.
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

/// The 2-link arm of Kelly, Carelli & Ortega 1989, section 4.4, in absolute joint angles, moving in
/// a horizontal plane: 4 parameters `theta = (0.15, 0.04, 0.03, 0.025)`, no gravity.
///
/// Returns
/// -------
/// Robot
#[pyfunction]
fn kco89_arm() -> Robot {
    Robot::new("kco89_arm", Arc::new(Kco89Arm::paper()))
}

/// The 2-link direct-drive arm of Pagilla & Tomizuka 2001, in relative joint angles, moving in a
/// horizontal plane: 3 parameters `p = (3.5, 0.3, 0.45)`, no gravity.
///
/// Returns
/// -------
/// Robot
#[pyfunction]
fn pt01_arm() -> Robot {
    Robot::new("pt01_arm", Arc::new(Pt01Arm::paper()))
}

/// mimalloc's options as the module runs with them, by name (mimalloc's names: ``purge_delay``
/// in milliseconds, set to 10,000 at import unless ``MIMALLOC_PURGE_DELAY`` is in the
/// environment; see the README's "Speed"). An option whose value mimalloc does not print as a
/// number is not in it.
///
/// Returns
/// -------
/// dict[str, int]
#[pyfunction]
fn allocator_options() -> std::collections::BTreeMap<String, i64> {
    allocator::options().into_iter().filter_map(|(k, v)| Some((k, v? as i64))).collect()
}

/// Rigid-body dynamics and regressors of robot arms for adaptive control (compiled core).
#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    allocator::tune();
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_function(wrap_pyfunction!(allocator_options, m)?)?;
    m.add_class::<Robot>()?;
    m.add_class::<base::BaseParameters>()?;
    m.add_class::<base::Identification>()?;
    m.add_function(wrap_pyfunction!(kco89_arm, m)?)?;
    m.add_function(wrap_pyfunction!(pt01_arm, m)?)?;
    errors::register(m)?;
    sim::register(m)?;
    controller::register(m)?;
    cooperative::register(m)?;
    Ok(())
}
