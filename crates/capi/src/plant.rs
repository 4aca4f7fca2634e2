//! `AdaptarmPlant`: a scenario's plant as forward dynamics, for test loops in C.
//!
//! # Block
//!
//! * Made from: a scenario: the true arm (its URDF or closed form, locked joints, true
//!   parameters) with the scenario's friction and disturbance, its initial state, and its
//!   sampling (period, duration, RK4 sub-steps).
//! * Call: `q'' = FD(q, q', tau + d(t) - F(q'))`, the derivative adaptarm's engine integrates.
//! * Not part of it: sensors (quantisation, noise, delay: a loop that must reproduce the engine
//!   measures `q` exactly) and a payload change (refused: `ADAPTARM_STATUS_UNSUPPORTED`).
//!
//! # Math
//!
//! `H(q) q'' + C(q, q') q' + G(q) = tau + d(t) - F(q')` solved for `q''` by the articulated-body
//! algorithm (or the closed form of the papers' arms), as `adaptarm_sim::ArmPlant::derivative`.
//! The engine's sampled mode holds `tau` over each period `[t_k, t_{k+1})` and integrates
//! `x = [q, q']` by RK4 with `substeps` equal steps `h = (t_{k+1} - t_k) / substeps`:
//! `k1 = f(x)`, `k2 = f(x + h/2 k1)`, `k3 = f(x + h/2 k2)`, `k4 = f(x + h k3)`,
//! `x += h/6 (k1 + 2 (k2 + k3) + k4)`; `t_k = k T` and the last time is the duration.
//!
//! # References
//!
//! Featherstone 2008, ch. 7 (articulated-body algorithm); Hairer, Norsett & Wanner 1993,
//! section II.1 (RK4).

use std::ffi::c_char;

use adaptarm_sim::registry::IntegratorKind;
use adaptarm_sim::{build_loop, Plant, Scenario};

use crate::args::{finite, input, output};
use crate::status::{guard, scenario_failure, AdaptarmStatus, Failure};

/// A scenario's plant (opaque): made by `adaptarm_plant_from_toml` or `adaptarm_plant_from_file`,
/// freed by `adaptarm_plant_free`.
#[derive(Debug)]
pub struct AdaptarmPlant {
    plant: Box<dyn Plant>,
    n: usize,
    x: Vec<f64>,
    dx: Vec<f64>,
    q0: Vec<f64>,
    qd0: Vec<f64>,
    period: f64,
    duration: f64,
    substeps: usize,
    poisoned: bool,
}

impl AdaptarmPlant {
    fn new(s: &Scenario) -> Result<Self, Failure> {
        if s.plant.payload.is_some() {
            return Err(Failure::new(
                AdaptarmStatus::Unsupported,
                "plant.payload: the C plant has no parameter switch during a run; allowed: a scenario without [plant.payload] (adaptarm's engine runs payload changes)",
            ));
        }
        if s.sampling.integrator == IntegratorKind::Dop853 {
            return Err(Failure::new(AdaptarmStatus::Unsupported, "sampling.integrator = \"dop853\": the C plant's sampling describes RK4 sub-steps; allowed: \"rk4\""));
        }
        let cl = build_loop(s).map_err(scenario_failure)?;
        let plant = cl.plant;
        let n = plant.nq();
        if plant.nv() != n || plant.nu() != n || plant.state_dim() != 2 * n {
            return Err(Failure::new(AdaptarmStatus::Unsupported, format!("a plant with {} positions, {} velocities and {} inputs; allowed: one arm (as many of each)", n, plant.nv(), plant.nu())));
        }
        let (mut q_d, mut qd_d, mut qdd_d) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        cl.trajectory.evaluate(0.0, &mut q_d, &mut qd_d, &mut qdd_d);
        Ok(AdaptarmPlant {
            n,
            x: vec![0.0; 2 * n],
            dx: vec![0.0; 2 * n],
            q0: cl.initial.q.clone().unwrap_or(q_d),
            qd0: cl.initial.qd.clone().unwrap_or(qd_d),
            period: s.sampling.period,
            duration: s.duration,
            substeps: s.sampling.substeps.unwrap_or(1),
            poisoned: false,
            plant,
        })
    }
}

/// # Safety
///
/// A non-NULL `p` must come from `adaptarm_plant_from_*`, not freed, with no other live reference.
unsafe fn handle<'a>(p: *mut AdaptarmPlant) -> Result<&'a mut AdaptarmPlant, Failure> {
    // SAFETY: as the caller promises
    let Some(h) = (unsafe { p.as_mut() }) else {
        return Err(Failure::invalid("plant is NULL; allowed: a plant made by adaptarm_plant_from_toml or adaptarm_plant_from_file"));
    };
    if h.poisoned {
        return Err(Failure::new(AdaptarmStatus::Internal, "this plant had an internal error earlier; allowed: adaptarm_plant_free, then make a new one"));
    }
    Ok(h)
}

/// # Safety
///
/// As [`handle`].
unsafe fn with(function: &'static str, p: *mut AdaptarmPlant, body: impl FnOnce(&mut AdaptarmPlant) -> Result<(), Failure>) -> AdaptarmStatus {
    guard(
        function,
        || {
            // SAFETY: as the caller promises; the body's borrow ended with its unwinding
            if let Some(h) = unsafe { p.as_mut() } {
                h.poisoned = true;
            }
        },
        // SAFETY: as the caller promises
        || body(unsafe { handle(p) }?),
    )
}

/// # Safety
///
/// `out` must be NULL or valid for a write of a pointer.
unsafe fn make(out: *mut *mut AdaptarmPlant, scenario: impl FnOnce() -> Result<Scenario, Failure>) -> Result<(), Failure> {
    if out.is_null() {
        return Err(Failure::invalid("out is NULL; allowed: the address of an AdaptarmPlant* to write the plant to"));
    }
    // SAFETY: non-NULL and valid for a write, as the caller promises
    unsafe { out.write(std::ptr::null_mut()) };
    let p = AdaptarmPlant::new(&scenario()?)?;
    // SAFETY: as above
    unsafe { out.write(Box::into_raw(Box::new(p))) };
    Ok(())
}

/// Makes the plant of the scenario in TOML `text`, into `*out` (NULL on failure); relative paths
/// resolve against `base_dir` (NULL: the current directory).
///
/// Errors: as `adaptarm_controller_from_toml`, and `ADAPTARM_STATUS_UNSUPPORTED` for a payload
/// change or the DOP853 integrator.
///
/// # Safety
///
/// `text` and a non-NULL `base_dir` must be NUL-terminated strings; `out` valid for a write.
#[no_mangle]
pub unsafe extern "C" fn adaptarm_plant_from_toml(text: *const c_char, base_dir: *const c_char, out: *mut *mut AdaptarmPlant) -> AdaptarmStatus {
    guard("adaptarm_plant_from_toml", || {}, || {
        // SAFETY: as the caller promises
        unsafe { make(out, || crate::scenario_from_text(text, base_dir)) }
    })
}

/// Makes the plant of the scenario file at `path`, into `*out` (NULL on failure).
///
/// Errors: as `adaptarm_plant_from_toml`, and `ADAPTARM_STATUS_IO`.
///
/// # Safety
///
/// `path` must be a NUL-terminated string; `out` valid for a write.
#[no_mangle]
pub unsafe extern "C" fn adaptarm_plant_from_file(path: *const c_char, out: *mut *mut AdaptarmPlant) -> AdaptarmStatus {
    guard("adaptarm_plant_from_file", || {}, || {
        // SAFETY: as the caller promises
        unsafe { make(out, || crate::scenario_from_file(path)) }
    })
}

/// Frees a plant (NULL: nothing to do).
///
/// # Safety
///
/// A non-NULL `plant` must come from `adaptarm_plant_from_*` and not have been freed.
#[no_mangle]
pub unsafe extern "C" fn adaptarm_plant_free(plant: *mut AdaptarmPlant) -> AdaptarmStatus {
    guard("adaptarm_plant_free", || {}, || {
        if !plant.is_null() {
            // SAFETY: made by Box::into_raw in `make`, not freed, as the caller promises
            drop(unsafe { Box::from_raw(plant) });
        }
        Ok(())
    })
}

/// The number of joints `n` into `*out`.
///
/// # Safety
///
/// `plant` as for every call; `out` valid for a write.
#[no_mangle]
pub unsafe extern "C" fn adaptarm_plant_dof(plant: *const AdaptarmPlant, out: *mut usize) -> AdaptarmStatus {
    // SAFETY: as the caller promises; nothing is written through `plant`
    unsafe { with("adaptarm_plant_dof", plant.cast_mut(), |h| crate::args::write("out", out, h.n)) }
}

/// The scenario's initial state into `q0` and `qd0` (n each): `initial.q` and `initial.qd`, by
/// default the desired motion at `t = 0`.
///
/// # Safety
///
/// `plant` as for every call; `q0` and `qd0` must point to `n` writable doubles.
#[no_mangle]
pub unsafe extern "C" fn adaptarm_plant_initial_state(plant: *const AdaptarmPlant, q0: *mut f64, qd0: *mut f64, n: usize) -> AdaptarmStatus {
    // SAFETY: as the caller promises; nothing is written through `plant`
    unsafe {
        with("adaptarm_plant_initial_state", plant.cast_mut(), |h| {
            output("q0", q0, n, h.n)?.copy_from_slice(&h.q0);
            output("qd0", qd0, n, h.n)?.copy_from_slice(&h.qd0);
            Ok(())
        })
    }
}

/// The scenario's sampling: the control period `T` (s), the duration (s) and the RK4 steps per
/// period (`sampling.substeps`, default 1); each output may be NULL when not wanted. The
/// engine's control times are `t_k = k T` for `k < K = max(1, ceil(duration / T - 1e-9))` and
/// `t_K = duration`.
///
/// # Safety
///
/// `plant` as for every call; each non-NULL output valid for a write.
#[no_mangle]
pub unsafe extern "C" fn adaptarm_plant_sampling(plant: *const AdaptarmPlant, period: *mut f64, duration: *mut f64, substeps: *mut usize) -> AdaptarmStatus {
    // SAFETY: as the caller promises; nothing is written through `plant`
    unsafe {
        with("adaptarm_plant_sampling", plant.cast_mut(), |h| {
            if !period.is_null() {
                period.write(h.period);
            }
            if !duration.is_null() {
                duration.write(h.duration);
            }
            if !substeps.is_null() {
                substeps.write(h.substeps);
            }
            Ok(())
        })
    }
}

/// The plant's acceleration `q''` (n) at time `t`, positions `q`, velocities `qd` and the applied
/// torque `tau` (n each): `H(q) q'' + C(q, q') q' + G(q) = tau + d(t) - F(q')` with the
/// scenario's disturbance `d` and friction `F`. Allocates nothing.
///
/// Errors: `ADAPTARM_STATUS_INVALID_ARGUMENT` (NULL, `n` not the number of joints),
/// `ADAPTARM_STATUS_NON_FINITE`, `ADAPTARM_STATUS_DYNAMICS` (e.g. a singular mass matrix).
///
/// # Safety
///
/// `plant` as for every call; `q`, `qd`, `tau` must point to `n` doubles and `qdd` to `n`
/// writable doubles (it may be one of the inputs).
#[no_mangle]
pub unsafe extern "C" fn adaptarm_plant_forward_dynamics(plant: *mut AdaptarmPlant, t: f64, q: *const f64, qd: *const f64, tau: *const f64, n: usize, qdd: *mut f64) -> AdaptarmStatus {
    // SAFETY: as the caller promises
    unsafe {
        with("adaptarm_plant_forward_dynamics", plant, |h| {
            let nn = h.n;
            let q = input("q", q, n, nn)?;
            let qd = input("qd", qd, n, nn)?;
            let tau = input("tau", tau, n, nn)?;
            finite("t", &[t])?;
            finite("q", q)?;
            finite("qd", qd)?;
            finite("tau", tau)?;
            h.x[..nn].copy_from_slice(q);
            h.x[nn..].copy_from_slice(qd);
            h.plant.derivative(t, &h.x, tau, &mut h.dx).map_err(|e| Failure::new(AdaptarmStatus::Dynamics, e.to_string()))?;
            // the inputs are no longer read: `qdd` may be any writable buffer, even one of them
            output("qdd", qdd, n, nn)?.copy_from_slice(&h.dx[nn..]);
            Ok(())
        })
    }
}
