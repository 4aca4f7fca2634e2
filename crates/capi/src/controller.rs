//! `AdaptarmController`: the controller stack of a scenario, driven from C.
//!
//! # Block
//!
//! * Made from: a scenario (TOML text or file): its robot's model, `[controller]`,
//!   `[adaptation]`, `[observer]`, `[actuator]` limits, `[trajectory]` and `initial.theta_hat`.
//!   The plant, sensors and sampling of the scenario are not part of it (see `AdaptarmPlant`).
//! * Inputs per step: time `t_k`, measured positions `q_k` (n), and the measured velocity `q'_k`
//!   (n) when the velocity source is the measured one (`adaptarm_controller_needs_velocity`);
//!   otherwise `qd` may be NULL and is ignored.
//! * Output per step: `tau_k` (n), to hold until the next step.
//! * State: estimates, filters, observer, and the sampled controller's memory; saved into and
//!   restored from a caller's buffer of `adaptarm_controller_state_len` doubles, bit for bit.
//! * At the first step after a reset (or the first step ever, which resets from its own
//!   measurement) the states start as at sample 0 (`theta^ = theta^(0)`).
//!
//! # Math
//!
//! Each step is [`adaptarm_control::ControllerStack::step`]: `z_k = z_{k-1} + (t_k - t_{k-1})
//! z'_{k-1}`, the torque `tau_k = limits(Phi_k theta^_k - K_D f3_k)` (KCO89 eq. 3.2), then
//! `z'_k`. Irregular sampling is exact (the Euler step is the time since the previous step).
//!
//! # Errors
//!
//! Each function returns an `AdaptarmStatus` and sets `adaptarm_last_error()` on failure (see
//! status.rs). A failed step that was refused for its arguments (NULL, length, NaN, time,
//! missing velocity) leaves the controller as it was; a `ADAPTARM_STATUS_DYNAMICS` failure comes
//! after the states were advanced: reset or restore a state before stepping on.
//!
//! # References
//!
//! Kelly, Carelli & Ortega 1989, eq. 3.2; Franklin, Powell & Workman 1998, ch. 4 (zero-order
//! hold, forward Euler).

use std::ffi::{c_char, c_int};

use adaptarm_control::ControllerStack;
use adaptarm_sim::{build_stack, Scenario};

use crate::args::{finite, input, name_into, optional_input, output, write};
use crate::status::{guard, scenario_failure, AdaptarmStatus, Failure};

/// An adaptive controller (opaque): made by `adaptarm_controller_from_toml` or
/// `adaptarm_controller_from_file`, freed by `adaptarm_controller_free`.
#[derive(Debug)]
pub struct AdaptarmController {
    stack: ControllerStack,
    n: usize,
    p: usize,
    state_len: usize,
    parameter_names: Vec<String>,
    state_names: Vec<String>,
    joint_names: Vec<String>,
    q_d: Vec<f64>,
    qd_d: Vec<f64>,
    qdd_d: Vec<f64>,
    /// A panic was caught in a call on this handle: it refuses every call but free.
    poisoned: bool,
}

impl AdaptarmController {
    fn new(s: &Scenario) -> Result<Self, Failure> {
        let stack = build_stack(s).map_err(scenario_failure)?;
        let (n, p) = (stack.dof(), stack.num_parameters());
        Ok(AdaptarmController {
            n,
            p,
            state_len: stack.state_len(),
            parameter_names: stack.model().parameter_names(),
            state_names: stack.state_names(),
            joint_names: stack.model().joint_names().to_vec(),
            q_d: vec![0.0; n],
            qd_d: vec![0.0; n],
            qdd_d: vec![0.0; n],
            poisoned: false,
            stack,
        })
    }

    /// The stack inside (for Rust callers and tests).
    pub fn stack(&self) -> &ControllerStack {
        &self.stack
    }
}

/// The handle behind `c`, refusing NULL and a poisoned handle.
///
/// # Safety
///
/// A non-NULL `c` must come from `adaptarm_controller_from_*` and not have been freed, and no
/// other reference to it may be live.
unsafe fn handle<'a>(c: *mut AdaptarmController) -> Result<&'a mut AdaptarmController, Failure> {
    // SAFETY: as the caller promises
    let Some(h) = (unsafe { c.as_mut() }) else {
        return Err(Failure::invalid("controller is NULL; allowed: a controller made by adaptarm_controller_from_toml or adaptarm_controller_from_file"));
    };
    if h.poisoned {
        return Err(Failure::new(AdaptarmStatus::Internal, "this controller had an internal error earlier; allowed: adaptarm_controller_free, then make a new one"));
    }
    Ok(h)
}

/// Marks `c` unusable after a caught panic.
///
/// # Safety
///
/// As [`handle`].
unsafe fn poison(c: *mut AdaptarmController) {
    // SAFETY: as the caller promises; the body's borrow ended with its unwinding
    if let Some(h) = unsafe { c.as_mut() } {
        h.poisoned = true;
    }
}

/// Refuses `a` and `b` (each `n` doubles) when they overlap.
fn disjoint(a_name: &str, a: *const f64, b_name: &str, b: *const f64, n: usize) -> Result<(), Failure> {
    if a.is_null() || b.is_null() {
        return Ok(());
    }
    let (a0, b0) = (a as usize, b as usize);
    let bytes = n * std::mem::size_of::<f64>();
    if a0 < b0 + bytes && b0 < a0 + bytes {
        return Err(Failure::invalid(format!("{a_name} overlaps {b_name}; allowed: separate arrays")));
    }
    Ok(())
}

/// Makes the controller of the scenario in TOML `text`, into `*out` (NULL on failure).
///
/// Relative paths in the scenario (a URDF) resolve against `base_dir`, or the current directory
/// when `base_dir` is NULL.
///
/// Errors: `ADAPTARM_STATUS_INVALID_ARGUMENT` (`text` or `out` NULL, not UTF-8),
/// `ADAPTARM_STATUS_INVALID_SCENARIO` (not TOML, or mistakes: the message lists every one with its
/// field, what was given and what is allowed).
///
/// # Safety
///
/// `text` and a non-NULL `base_dir` must be NUL-terminated strings; `out` must be valid for a
/// write of a pointer.
#[no_mangle]
pub unsafe extern "C" fn adaptarm_controller_from_toml(text: *const c_char, base_dir: *const c_char, out: *mut *mut AdaptarmController) -> AdaptarmStatus {
    guard("adaptarm_controller_from_toml", || {}, || {
        // SAFETY: as the caller promises
        unsafe { make(out, || crate::scenario_from_text(text, base_dir)) }
    })
}

/// Makes the controller of the scenario file at `path`, into `*out` (NULL on failure). Relative
/// paths in the file resolve against its folder.
///
/// Errors: as `adaptarm_controller_from_toml`, and `ADAPTARM_STATUS_IO` for a file that cannot
/// be read.
///
/// # Safety
///
/// `path` must be a NUL-terminated string; `out` must be valid for a write of a pointer.
#[no_mangle]
pub unsafe extern "C" fn adaptarm_controller_from_file(path: *const c_char, out: *mut *mut AdaptarmController) -> AdaptarmStatus {
    guard("adaptarm_controller_from_file", || {}, || {
        // SAFETY: as the caller promises
        unsafe { make(out, || crate::scenario_from_file(path)) }
    })
}

/// # Safety
///
/// `out` must be NULL or valid for a write of a pointer; `scenario` must be safe to call.
unsafe fn make(out: *mut *mut AdaptarmController, scenario: impl FnOnce() -> Result<Scenario, Failure>) -> Result<(), Failure> {
    if out.is_null() {
        return Err(Failure::invalid("out is NULL; allowed: the address of an AdaptarmController* to write the controller to"));
    }
    // SAFETY: non-NULL and valid for a write, as the caller promises
    unsafe { out.write(std::ptr::null_mut()) };
    let c = AdaptarmController::new(&scenario()?)?;
    // SAFETY: as above
    unsafe { out.write(Box::into_raw(Box::new(c))) };
    Ok(())
}

/// Frees a controller (NULL: nothing to do). The pointer is invalid afterwards.
///
/// # Safety
///
/// A non-NULL `controller` must come from `adaptarm_controller_from_*` and not have been freed.
#[no_mangle]
pub unsafe extern "C" fn adaptarm_controller_free(controller: *mut AdaptarmController) -> AdaptarmStatus {
    guard("adaptarm_controller_free", || {}, || {
        if !controller.is_null() {
            // SAFETY: made by Box::into_raw in `make`, not freed, as the caller promises
            drop(unsafe { Box::from_raw(controller) });
        }
        Ok(())
    })
}

/// Runs `body` on the handle behind `c`, as the entry point `function`.
///
/// # Safety
///
/// As [`handle`].
unsafe fn with(function: &'static str, c: *mut AdaptarmController, body: impl FnOnce(&mut AdaptarmController) -> Result<(), Failure>) -> AdaptarmStatus {
    guard(
        function,
        // SAFETY: as the caller promises
        || unsafe { poison(c) },
        // SAFETY: as the caller promises
        || body(unsafe { handle(c) }?),
    )
}

/// The number of joints `n` (of `q`, `qd`, `tau`) into `*out`.
///
/// # Safety
///
/// `controller` as for every call; `out` valid for a write.
#[no_mangle]
pub unsafe extern "C" fn adaptarm_controller_dof(controller: *const AdaptarmController, out: *mut usize) -> AdaptarmStatus {
    // SAFETY: as the caller promises; nothing is written through `controller`
    unsafe { with("adaptarm_controller_dof", controller.cast_mut(), |h| write("out", out, h.n)) }
}

/// The number of estimated parameters `p` (of `theta_hat`) into `*out`.
///
/// # Safety
///
/// `controller` as for every call; `out` valid for a write.
#[no_mangle]
pub unsafe extern "C" fn adaptarm_controller_num_parameters(controller: *const AdaptarmController, out: *mut usize) -> AdaptarmStatus {
    // SAFETY: as the caller promises; nothing is written through `controller`
    unsafe { with("adaptarm_controller_num_parameters", controller.cast_mut(), |h| write("out", out, h.p)) }
}

/// The length of the saved state (`adaptarm_controller_state`) into `*out`.
///
/// # Safety
///
/// `controller` as for every call; `out` valid for a write.
#[no_mangle]
pub unsafe extern "C" fn adaptarm_controller_state_len(controller: *const AdaptarmController, out: *mut usize) -> AdaptarmStatus {
    // SAFETY: as the caller promises; nothing is written through `controller`
    unsafe { with("adaptarm_controller_state_len", controller.cast_mut(), |h| write("out", out, h.state_len)) }
}

/// Whether each step needs the measured velocity `qd` (1) or estimates it from positions (0:
/// an observer or finite differences), into `*out`.
///
/// # Safety
///
/// `controller` as for every call; `out` valid for a write.
#[no_mangle]
pub unsafe extern "C" fn adaptarm_controller_needs_velocity(controller: *const AdaptarmController, out: *mut c_int) -> AdaptarmStatus {
    // SAFETY: as the caller promises; nothing is written through `controller`
    unsafe { with("adaptarm_controller_needs_velocity", controller.cast_mut(), |h| write("out", out, c_int::from(h.stack.needs_measured_velocity()))) }
}

/// Resets the controller to time `t0` and the arm's state `q0` (n) and `qd0` (n, or NULL where
/// the velocity is not needed): estimates back to `theta^(0)`, filters and observer as at sample
/// 0, memory forgotten; the next step (at any time `>= t0`) is sample 0.
///
/// A controller never reset resets itself at its first step from that step's measurement.
///
/// Errors: `ADAPTARM_STATUS_INVALID_ARGUMENT` (NULL `q0`, `n` not the number of joints),
/// `ADAPTARM_STATUS_NON_FINITE`, `ADAPTARM_STATUS_MISSING_VELOCITY` (`qd0` NULL where needed).
///
/// # Safety
///
/// `controller` as for every call; `q0` and a non-NULL `qd0` must point to `n` doubles.
#[no_mangle]
pub unsafe extern "C" fn adaptarm_controller_reset(controller: *mut AdaptarmController, t0: f64, q0: *const f64, qd0: *const f64, n: usize) -> AdaptarmStatus {
    // SAFETY: as the caller promises
    unsafe {
        with("adaptarm_controller_reset", controller, |h| {
            let q0 = input("q0", q0, n, h.n)?;
            let qd0 = optional_input("qd0", qd0, n, h.n)?;
            Ok(h.stack.reset(t0, q0, qd0)?)
        })
    }
}

/// One sample at time `t`: the torque into `tau_out` (n), to hold until the next step, from the
/// measured `q` (n) and `qd` (n; NULL where the velocity source estimates it). Allocates nothing.
///
/// Errors: `ADAPTARM_STATUS_INVALID_ARGUMENT` (NULL `q` or `tau_out`, `n` not the number of
/// joints, `tau_out` overlapping `q` or `qd`), `ADAPTARM_STATUS_NON_FINITE` (`t`, `q`, `qd`),
/// `ADAPTARM_STATUS_TIME_NOT_INCREASING` (`t` not after the previous step's: reset to start
/// again), `ADAPTARM_STATUS_MISSING_VELOCITY`; these change nothing. `ADAPTARM_STATUS_DYNAMICS`
/// (the model cannot be evaluated at this state) comes after the states were advanced.
///
/// # Safety
///
/// `controller` as for every call; `q`, a non-NULL `qd` and `tau_out` must point to `n` doubles,
/// `tau_out` writable.
#[no_mangle]
pub unsafe extern "C" fn adaptarm_controller_step(controller: *mut AdaptarmController, t: f64, q: *const f64, qd: *const f64, n: usize, tau_out: *mut f64) -> AdaptarmStatus {
    // SAFETY: as the caller promises
    unsafe {
        with("adaptarm_controller_step", controller, |h| {
            let q_in = input("q", q, n, h.n)?;
            let qd_in = optional_input("qd", qd, n, h.n)?;
            disjoint("tau_out", tau_out, "q", q, n)?;
            disjoint("tau_out", tau_out, "qd", qd, n)?;
            let tau = output("tau_out", tau_out, n, h.n)?;
            Ok(h.stack.step(t, q_in, qd_in, tau)?)
        })
    }
}

/// `theta^` of the last step (or `theta^(0)` after a reset) into `out` (p doubles).
///
/// # Safety
///
/// `controller` as for every call; `out` must point to `p` writable doubles.
#[no_mangle]
pub unsafe extern "C" fn adaptarm_controller_theta_hat(controller: *const AdaptarmController, out: *mut f64, p: usize) -> AdaptarmStatus {
    // SAFETY: as the caller promises; nothing is written through `controller`
    unsafe {
        with("adaptarm_controller_theta_hat", controller.cast_mut(), |h| {
            output("out", out, p, h.p)?.copy_from_slice(h.stack.theta_hat());
            Ok(())
        })
    }
}

/// The whole state (estimates, filters, observer, the sampled controller's memory, the last
/// time) into `out` (`len` = `adaptarm_controller_state_len` doubles; entry names from
/// `adaptarm_controller_state_name`). `adaptarm_controller_set_state` resumes from it bit for
/// bit. Allocates nothing.
///
/// # Safety
///
/// `controller` as for every call; `out` must point to `len` writable doubles.
#[no_mangle]
pub unsafe extern "C" fn adaptarm_controller_state(controller: *const AdaptarmController, out: *mut f64, len: usize) -> AdaptarmStatus {
    // SAFETY: as the caller promises; nothing is written through `controller`
    unsafe {
        with("adaptarm_controller_state", controller.cast_mut(), |h| {
            let out = output("out", out, len, h.state_len)?;
            Ok(h.stack.state_into(out)?)
        })
    }
}

/// Restores a state saved by `adaptarm_controller_state` of a controller made from the same
/// scenario; the next step continues exactly where the saved one would have. Allocates nothing.
///
/// Errors: `ADAPTARM_STATUS_INVALID_ARGUMENT` (NULL, wrong length, not a saved state),
/// `ADAPTARM_STATUS_NON_FINITE`; the controller is unchanged then.
///
/// # Safety
///
/// `controller` as for every call; `state` must point to `len` doubles.
#[no_mangle]
pub unsafe extern "C" fn adaptarm_controller_set_state(controller: *mut AdaptarmController, state: *const f64, len: usize) -> AdaptarmStatus {
    // SAFETY: as the caller promises
    unsafe {
        with("adaptarm_controller_set_state", controller, |h| {
            let s = input("state", state, len, h.state_len)?;
            Ok(h.stack.set_state(s)?)
        })
    }
}

/// The desired motion at `t`: `q_d`, `q'_d`, `q''_d` (each n doubles; any may be NULL when not
/// wanted). A pure function of `t`; allocates nothing.
///
/// # Safety
///
/// `controller` as for every call; each non-NULL output must point to `n` writable doubles.
#[no_mangle]
pub unsafe extern "C" fn adaptarm_controller_reference(controller: *mut AdaptarmController, t: f64, q_d: *mut f64, qd_d: *mut f64, qdd_d: *mut f64, n: usize) -> AdaptarmStatus {
    // SAFETY: as the caller promises
    unsafe {
        with("adaptarm_controller_reference", controller, |h| {
            finite("t", &[t])?;
            if n != h.n {
                return Err(Failure::invalid(format!("n = {n}; expected {} (the number of joints)", h.n)));
            }
            h.stack.trajectory().evaluate(t, &mut h.q_d, &mut h.qd_d, &mut h.qdd_d);
            for (name, ptr, value) in [("q_d", q_d, &h.q_d), ("qd_d", qd_d, &h.qd_d), ("qdd_d", qdd_d, &h.qdd_d)] {
                if !ptr.is_null() {
                    output(name, ptr, n, h.n)?.copy_from_slice(value);
                }
            }
            Ok(())
        })
    }
}

/// Name `index` (0 to p - 1) of the estimated parameters (`theta_hat`'s entries) into `buf`
/// (`capacity` bytes, NUL-terminated), its length in bytes without the NUL into `*length` (if
/// not NULL). `buf` NULL with `capacity` 0 asks for the length only; a buffer too small is left
/// untouched and gives `ADAPTARM_STATUS_BUFFER_TOO_SMALL` (with `*length` set).
///
/// # Safety
///
/// `controller` as for every call; a non-NULL `buf` valid for `capacity` bytes; a non-NULL
/// `length` valid for a write.
#[no_mangle]
pub unsafe extern "C" fn adaptarm_controller_parameter_name(controller: *const AdaptarmController, index: usize, buf: *mut c_char, capacity: usize, length: *mut usize) -> AdaptarmStatus {
    // SAFETY: as the caller promises; nothing is written through `controller`
    unsafe { with("adaptarm_controller_parameter_name", controller.cast_mut(), |h| name_into("parameter name", &h.parameter_names, index, buf, capacity, length)) }
}

/// Name `index` (0 to `state_len` - 1) of the entries of the saved state (`"z[3]"`,
/// `"theta_hat[0]"`, `"t_last"`, ...), as `adaptarm_controller_parameter_name` writes names.
///
/// # Safety
///
/// As `adaptarm_controller_parameter_name`.
#[no_mangle]
pub unsafe extern "C" fn adaptarm_controller_state_name(controller: *const AdaptarmController, index: usize, buf: *mut c_char, capacity: usize, length: *mut usize) -> AdaptarmStatus {
    // SAFETY: as the caller promises; nothing is written through `controller`
    unsafe { with("adaptarm_controller_state_name", controller.cast_mut(), |h| name_into("state name", &h.state_names, index, buf, capacity, length)) }
}

/// Name `index` (0 to n - 1) of the joints (the order of `q`, `qd`, `tau`), as
/// `adaptarm_controller_parameter_name` writes names.
///
/// # Safety
///
/// As `adaptarm_controller_parameter_name`.
#[no_mangle]
pub unsafe extern "C" fn adaptarm_controller_joint_name(controller: *const AdaptarmController, index: usize, buf: *mut c_char, capacity: usize, length: *mut usize) -> AdaptarmStatus {
    // SAFETY: as the caller promises; nothing is written through `controller`
    unsafe { with("adaptarm_controller_joint_name", controller.cast_mut(), |h| name_into("joint name", &h.joint_names, index, buf, capacity, length)) }
}
