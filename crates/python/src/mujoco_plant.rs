//! MuJoCo as the plant of adaptarm's engine: a [`Plant`] that integrates itself by calling a
//! Python `adaptarm.mujoco_plant.MujocoArm` (an `mujoco.MjModel` and `mujoco.MjData` of the
//! scenario's arm), for `plant.engine = "mujoco"`.
//!
//! The engine runs it like any plant that [`Plant::steps_itself`]: sampled mode only, one
//! [`Plant::step`] per control period with the controller's torque held. Everything that is not
//! the integration (sizes, joint names, the mass matrix and energy the monitors use, the true
//! parameters of the certificate, the switch time of a payload change, the disturbance) comes
//! from the scenario's own [`ArmPlant`], the true arm, so a MuJoCo run comes back as the same
//! [`adaptarm_sim::Run`] with metrics and a certificate computed with the true parameters.
//!
//! # Math
//!
//! ```text
//! adaptarm's coordinates q (its joint order; KCO89: absolute angles), MuJoCo's phi = A q:
//!   qfrc_applied[dof_i] = (A^-T (u + d(t_mid, q, q')))_i      held over each MuJoCo step
//!   q_i = (A^-1 phi)_i,  phi_j = qpos[qpos_adr_j],  q'_i = (A^-1 phi')_i,  phi'_j = qvel[dof_adr_j]
//! one control period [t0, t1]:  substeps mj_steps of h = (t1 - t0) / substeps (one Python call);
//!   with a disturbance, one call per MuJoCo step, d at the step's middle t_mid;
//!   a payload switch t_s inside (t0, t1): the MuJoCo step containing it is split at t_s
//!   (as adaptarm's RK4 splits its sub-step), the inertias switched between the two pieces.
//! ```
//!
//! # Threads and errors
//!
//! Runs execute with the GIL released; the run's thread keeps a Python thread state for the whole
//! run and each step attaches to the interpreter ([`Python::attach`]), writes the torque straight into `data.qfrc_applied`, calls
//! `MujocoArm.step(t0, t1, n)` and reads `data.qpos` and `data.qvel` (numpy views of MuJoCo's
//! buffers, held from the start): one Python call per control period. A Python exception in the
//! step (MuJoCo flagging a NaN or a huge acceleration, or anything else) becomes
//! [`StepError::Plant`], so the run stops with [`adaptarm_sim::SimError::PlantFailed`] and its
//! partial run; nothing panics.
//!
//! # References
//!
//! MuJoCo documentation, "Computation" (`mj_step`, `qfrc_applied`, the integrators) and the
//! Python bindings' `MjData` arrays (views of the C buffers).

use std::sync::Arc;

use adaptarm_sim::registry::PlantEngine;
use adaptarm_sim::{build_loop_with, run_scenario, run_scenario_with_progress, ArmPlant, Plant, Run as CoreRun, RunProgress, Scenario as CoreScenario, SimError, StepError};
use nalgebra::DMatrix;
use numpy::{PyArray1, PyArrayMethods, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::intern;
use pyo3::prelude::*;

use crate::sim::Scenario;

/// What a `MujocoArm` gives the Rust plant, read once with the GIL held.
pub(crate) struct MujocoHandles {
    obj: Py<PyAny>,
    qpos: Py<PyArray1<f64>>,
    qvel: Py<PyArray1<f64>>,
    qfrc: Py<PyArray1<f64>>,
    qpos_adr: Vec<usize>,
    dof_adr: Vec<usize>,
    q_from_mujoco: Option<DMatrix<f64>>,
    tau_to_mujoco: Option<DMatrix<f64>>,
    joint_names: Vec<String>,
    name: String,
}

fn square(a: Option<PyReadonlyArray2<'_, f64>>, n: usize, what: &str) -> PyResult<Option<DMatrix<f64>>> {
    let Some(a) = a else { return Ok(None) };
    let v = a.as_array();
    if v.shape() != [n, n] {
        return Err(PyValueError::new_err(format!("MujocoArm.{what} has shape {:?}; expected ({n}, {n})", v.shape())));
    }
    Ok(Some(DMatrix::from_fn(n, n, |i, j| v[(i, j)])))
}

fn view<'py>(data: &Bound<'py, PyAny>, name: &str, len: usize) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let a = data.getattr(name)?.cast_into::<PyArray1<f64>>().map_err(|e| PyValueError::new_err(format!("MjData.{name} is not a float64 vector: {e}")))?;
    if !a.is_c_contiguous() || a.len() != len {
        return Err(PyValueError::new_err(format!("MjData.{name} has {} entries (contiguous: {}); expected {len} contiguous", a.len(), a.is_c_contiguous())));
    }
    Ok(a)
}

impl MujocoHandles {
    /// Reads the views, addresses and coordinate maps of the Python `MujocoArm` `obj`.
    fn new(obj: &Bound<'_, PyAny>) -> PyResult<Self> {
        let joint_names: Vec<String> = obj.getattr("joint_names")?.extract()?;
        let n = joint_names.len();
        let qpos_adr: Vec<usize> = obj.getattr("qpos_address")?.extract()?;
        let dof_adr: Vec<usize> = obj.getattr("dof_address")?.extract()?;
        let model = obj.getattr("model")?;
        let (nq, nv): (usize, usize) = (model.getattr("nq")?.extract()?, model.getattr("nv")?.extract()?);
        if qpos_adr.len() != n || dof_adr.len() != n || qpos_adr.iter().any(|&a| a >= nq) || dof_adr.iter().any(|&a| a >= nv) || nv != n {
            return Err(PyValueError::new_err(format!("MujocoArm: addresses {qpos_adr:?} / {dof_adr:?} do not fit {n} joints in nq = {nq}, nv = {nv}")));
        }
        let data = obj.getattr("data")?;
        let q_from: Option<PyReadonlyArray2<'_, f64>> = obj.getattr("q_from_mujoco")?.extract()?;
        let tau_to: Option<PyReadonlyArray2<'_, f64>> = obj.getattr("tau_to_mujoco")?.extract()?;
        let integrator: String = obj.getattr("integrator")?.extract()?;
        Ok(MujocoHandles {
            qpos: view(&data, "qpos", nq)?.unbind(),
            qvel: view(&data, "qvel", nv)?.unbind(),
            qfrc: view(&data, "qfrc_applied", nv)?.unbind(),
            qpos_adr,
            dof_adr,
            q_from_mujoco: square(q_from, n, "q_from_mujoco")?,
            tau_to_mujoco: square(tau_to, n, "tau_to_mujoco")?,
            joint_names,
            name: format!("mujoco/{integrator}"),
            obj: obj.clone().unbind(),
        })
    }
}

/// The scenario's arm in MuJoCo as adaptarm's plant (see the module documentation).
pub struct MujocoPlant {
    arm: ArmPlant,
    handles: Option<MujocoHandles>,
    substeps: usize,
    segment: usize,
    /// A failure of `set_segment` (which cannot return one), reported by the next step.
    pending: Option<String>,
    tau: Vec<f64>,
    mapped: Vec<f64>,
    phi: Vec<f64>,
    phid: Vec<f64>,
    xq: Vec<f64>,
}

impl std::fmt::Debug for MujocoPlant {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("MujocoPlant").field("name", &self.name()).field("joints", &self.arm.dynamics.joint_names()).field("substeps", &self.substeps).finish_non_exhaustive()
    }
}

impl Drop for MujocoPlant {
    fn drop(&mut self) {
        // release the Python objects with the interpreter attached (runs end on threads that are not)
        if let Some(h) = self.handles.take() {
            Python::attach(move |_| drop(h));
        }
    }
}

fn plant_error(e: impl std::fmt::Display) -> StepError {
    StepError::Plant { message: e.to_string() }
}

impl MujocoPlant {
    /// The plant of `handles` for the true arm `arm`, `substeps` MuJoCo steps per control period.
    ///
    /// # Errors
    ///
    /// [`SimError::Shape`] when the MuJoCo arm's joints are not the arm's.
    fn new(handles: MujocoHandles, arm: ArmPlant, substeps: usize) -> Result<Self, SimError> {
        let names = arm.dynamics.joint_names().to_vec();
        if handles.joint_names != names {
            return Err(SimError::Shape { argument: "the MuJoCo arm's joints".into(), expected: format!("{names:?}"), actual: format!("{:?}", handles.joint_names) });
        }
        let n = names.len();
        Ok(MujocoPlant { arm, handles: Some(handles), substeps: substeps.max(1), segment: 0, pending: None, tau: vec![0.0; n], mapped: vec![0.0; n], phi: vec![0.0; n], phid: vec![0.0; n], xq: vec![0.0; 2 * n] })
    }

    fn h(&self) -> Result<&MujocoHandles, StepError> {
        self.handles.as_ref().ok_or_else(|| plant_error("the MuJoCo plant was released"))
    }

    /// Writes `A^-T tau` into `qfrc_applied`.
    fn write_torque(&mut self, py: Python<'_>) -> Result<(), StepError> {
        let h = self.handles.as_ref().ok_or_else(|| plant_error("the MuJoCo plant was released"))?;
        let src: &[f64] = match &h.tau_to_mujoco {
            None => &self.tau,
            Some(m) => {
                mat_vec(m, &self.tau, &mut self.mapped);
                &self.mapped
            }
        };
        let arr = h.qfrc.bind(py);
        let mut rw = arr.try_readwrite().map_err(plant_error)?;
        let out = rw.as_slice_mut().map_err(plant_error)?;
        for (&adr, &v) in h.dof_adr.iter().zip(src) {
            out[adr] = v;
        }
        Ok(())
    }

    /// Reads `(q, q')` from `qpos`, `qvel` into `x`.
    fn read_state(&mut self, py: Python<'_>, x: &mut [f64]) -> Result<(), StepError> {
        let h = self.handles.as_ref().ok_or_else(|| plant_error("the MuJoCo plant was released"))?;
        let n = self.phi.len();
        {
            let qpos = h.qpos.bind(py).try_readonly().map_err(plant_error)?;
            let qpos = qpos.as_slice().map_err(plant_error)?;
            let qvel = h.qvel.bind(py).try_readonly().map_err(plant_error)?;
            let qvel = qvel.as_slice().map_err(plant_error)?;
            for i in 0..n {
                self.phi[i] = qpos[h.qpos_adr[i]];
                self.phid[i] = qvel[h.dof_adr[i]];
            }
        }
        let (q, rest) = x.split_at_mut(n);
        match &h.q_from_mujoco {
            None => {
                q.copy_from_slice(&self.phi);
                rest[..n].copy_from_slice(&self.phid);
            }
            Some(m) => {
                mat_vec(m, &self.phi, q);
                mat_vec(m, &self.phid, &mut rest[..n]);
            }
        }
        Ok(())
    }

    /// `n` MuJoCo steps from `ta` to `tb` under the held torque `u` (plus the disturbance at each
    /// step's middle, one call per step, when there is one).
    fn advance(&mut self, py: Python<'_>, ta: f64, tb: f64, n: usize, u: &[f64], x: &mut [f64]) -> Result<(), StepError> {
        if n == 0 || tb <= ta {
            return Ok(());
        }
        let step = intern!(py, "step");
        match self.arm.disturbance.clone() {
            None => {
                self.tau.copy_from_slice(u);
                self.write_torque(py)?;
                self.h()?.obj.bind(py).call_method1(step, (ta, tb, n)).map_err(plant_error)?;
            }
            Some(d) => {
                let h = (tb - ta) / n as f64;
                let dof = self.phi.len();
                for j in 0..n {
                    let a = ta + j as f64 * h;
                    let b = if j + 1 == n { tb } else { ta + (j + 1) as f64 * h };
                    self.read_state(py, x)?;
                    self.xq.copy_from_slice(&x[..2 * dof]);
                    self.tau.copy_from_slice(u);
                    let (q, qd) = self.xq.split_at(dof);
                    d.add_torque(0.5 * (a + b), q, qd, &mut self.tau);
                    self.write_torque(py)?;
                    self.h()?.obj.bind(py).call_method1(step, (a, b, 1usize)).map_err(plant_error)?;
                }
            }
        }
        self.read_state(py, x)
    }

    fn set_python_segment(&mut self, py: Python<'_>, segment: usize) -> Result<(), StepError> {
        if segment != self.segment {
            self.h()?.obj.bind(py).call_method1(intern!(py, "set_segment"), (segment,)).map_err(plant_error)?;
            self.segment = segment;
        }
        Ok(())
    }
}

/// `out = m v`.
fn mat_vec(m: &DMatrix<f64>, v: &[f64], out: &mut [f64]) {
    for (i, o) in out.iter_mut().enumerate() {
        let mut s = 0.0;
        for (j, vj) in v.iter().enumerate() {
            s += m[(i, j)] * vj;
        }
        *o = s;
    }
}

impl Plant for MujocoPlant {
    fn name(&self) -> &str {
        self.handles.as_ref().map_or("mujoco", |h| h.name.as_str())
    }

    fn nq(&self) -> usize {
        self.arm.nq()
    }

    fn nv(&self) -> usize {
        self.arm.nv()
    }

    fn nu(&self) -> usize {
        self.arm.nu()
    }

    fn joint_names(&self) -> Vec<String> {
        self.arm.joint_names()
    }

    fn check(&self) -> Result<(), SimError> {
        self.arm.check()
    }

    /// `x0 = [q0, q'0]`, and MuJoCo's state set to it (`MujocoArm.reset`).
    fn initial_state(&mut self, q0: &[f64], qd0: &[f64], x0: &mut [f64]) -> Result<(), SimError> {
        self.arm.initial_state(q0, qd0, x0)?;
        self.segment = 0;
        let h = self.handles.as_ref().ok_or_else(|| SimError::BadOption { name: "plant.engine".into(), value: "\"mujoco\"".into(), allowed: "a MuJoCo plant that was not released".into() })?;
        Python::attach(|py| -> PyResult<()> {
            h.obj.bind(py).call_method1(intern!(py, "reset"), (PyArray1::from_slice(py, q0), PyArray1::from_slice(py, qd0)))?;
            Ok(())
        })
        .map_err(|e| SimError::BadOption { name: "initial.q".into(), value: format!("{q0:?}"), allowed: format!("a state MuJoCo accepts ({e})") })
    }

    fn derivative(&mut self, _t: f64, _x: &[f64], _u: &[f64], _dx: &mut [f64]) -> Result<(), StepError> {
        Err(plant_error("the MuJoCo plant integrates itself: the engine steps it (sampled mode) and never asks for its derivative"))
    }

    fn steps_itself(&self) -> bool {
        true
    }

    fn step(&mut self, t0: f64, t1: f64, u: &[f64], x: &mut [f64]) -> Result<(), StepError> {
        if let Some(message) = self.pending.take() {
            return Err(StepError::Plant { message });
        }
        let n = self.substeps;
        let h = (t1 - t0) / n as f64;
        let tiny = 1e-9 * (t1 - t0);
        let switch = self.arm.switch_times().into_iter().enumerate().find(|&(_, ts)| ts > t0 + tiny && ts < t1 - tiny);
        Python::attach(|py| match switch {
            None => self.advance(py, t0, t1, n, u, x),
            Some((k, ts)) => {
                // the MuJoCo step [ta, tb] that contains ts is split there
                let j = (((ts - t0) / h).floor() as usize).min(n - 1);
                let ta = t0 + j as f64 * h;
                let tb = if j + 1 == n { t1 } else { t0 + (j + 1) as f64 * h };
                self.advance(py, t0, ta, j, u, x)?;
                self.advance(py, ta, ts, 1, u, x)?;
                self.arm.set_segment(k + 1);
                self.set_python_segment(py, k + 1)?;
                self.advance(py, ts, tb, 1, u, x)?;
                self.advance(py, tb, t1, n - j - 1, u, x)
            }
        })
    }

    fn switch_times(&self) -> Vec<f64> {
        self.arm.switch_times()
    }

    fn set_segment(&mut self, segment: usize) {
        self.arm.set_segment(segment);
        if segment != self.segment {
            if let Err(e) = Python::attach(|py| self.set_python_segment(py, segment)) {
                self.pending = Some(e.to_string());
            }
        }
    }

    fn unmodelled_effects(&self) -> Vec<String> {
        self.arm.unmodelled_effects()
    }

    fn true_parameters(&self, segment: usize, p: usize) -> Option<Vec<f64>> {
        self.arm.true_parameters(segment, p)
    }

    fn energy(&mut self, x: &[f64]) -> Option<f64> {
        self.arm.energy(x)
    }

    fn mass_matrix(&mut self, x: &[f64], h: &mut DMatrix<f64>) -> Result<bool, StepError> {
        self.arm.mass_matrix(x, h)
    }
}

/// The Python `MujocoArm` of a scenario with `plant.engine = "mujoco"` (`None` for adaptarm's own
/// plant), made with the GIL held before the run (`adaptarm.mujoco_plant.MujocoArm.from_scenario`).
///
/// # Errors
///
/// The Python exception: `ImportError` without the `mujoco` package, `MujocoError` for a model
/// MuJoCo refuses, `ValueError` for an object that does not look like a `MujocoArm`.
pub(crate) fn prepare(py: Python<'_>, s: &CoreScenario) -> PyResult<Option<MujocoHandles>> {
    if s.plant.engine != PlantEngine::Mujoco {
        return Ok(None);
    }
    let cls = py.import("adaptarm.mujoco_plant")?.getattr("MujocoArm")?;
    let obj = cls.call_method1("from_scenario", (Scenario { inner: Arc::new(s.clone()) },))?;
    MujocoHandles::new(&obj).map(Some)
}

/// Runs scenario `s` (with its MuJoCo plant when `prepared` holds one), reporting into `progress`.
///
/// # Errors
///
/// As [`adaptarm_sim::run_scenario`]; a failed MuJoCo step stops the run with
/// [`SimError::PlantFailed`].
pub(crate) fn run(s: &CoreScenario, prepared: Option<MujocoHandles>, progress: Option<Arc<RunProgress>>) -> Result<CoreRun, SimError> {
    let Some(handles) = prepared else {
        return match progress {
            Some(p) => run_scenario_with_progress(s, p),
            None => run_scenario(s),
        };
    };
    let substeps = s.sampling.substeps.unwrap_or(1);
    let mut cl = build_loop_with(s, |_, arm| Ok(Box::new(MujocoPlant::new(handles, arm, substeps)?) as Box<dyn Plant>))?;
    cl.progress = progress;
    // attached once for the whole run, then detached: the thread keeps its Python thread state,
    // so each step's attach only takes the GIL (on a thread Python did not start, an attach
    // without one creates and destroys a thread state every time, tens of microseconds)
    Python::attach(|py| py.detach(|| cl.run()))
}
