//! `adaptarm.Controller`: the controller stack (`adaptarm_control::ControllerStack`) for a loop of
//! the user's own (a numpy integrator, MuJoCo, a robot's control callback); `adaptarm.Trajectory`:
//! a desired motion callable on its own; `adaptarm.kinds()`: the registry of kinds.

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::Arc;

use adaptarm_control::{ControllerStack, Trajectory as CoreTrajectory};
use adaptarm_sim::registry::{registry, KindCategory};
use adaptarm_sim::{build_stack, build_stack_for, StackSpec};
use numpy::{PyArray1, PyArray2, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyMapping};

use crate::convert::vector;
use crate::errors::control_err;
use crate::robot::Robot;
use crate::sim::{internal_error, sim_err, table_from_mapping, toml_to_py, Scenario};

/// Copies a float64 vector argument of length `out.len()` into `out`: a contiguous float64
/// numpy array directly, anything else through [`vector`] (which raises `ShapeError`,
/// `NonFiniteError` or `TypeError`). Finiteness of the fast path is the stack's to check.
fn read_into(argument: &str, x: &Bound<'_, PyAny>, out: &mut [f64]) -> PyResult<()> {
    if let Ok(a) = x.cast::<PyArray1<f64>>() {
        if let Ok(ro) = a.try_readonly() {
            if let Ok(s) = ro.as_slice() {
                if s.len() == out.len() {
                    out.copy_from_slice(s);
                    return Ok(());
                }
            }
        }
    }
    out.copy_from_slice(&vector(argument, x, out.len())?);
    Ok(())
}

/// A whole adaptive controller to call from your own loop: the controller's model of the arm, the
/// controller (KCO89 structure), the adaptation law with its robust modifications, the velocity
/// source (measured, finite differences or an observer), the trajectory and the torque limits,
/// with their state.
///
/// Each `step(t, q, qd)` is one sample of a sampled controller: the internal states advance by
/// forward Euler over the time since the previous step, the torque is computed and returned, to
/// be held until the next step (zero-order hold). This is exactly what adaptarm's own engine does
/// in its sampled mode, so a loop of your own reproduces `simulate` of the same scenario.
///
/// Make one from a scenario (``Controller.from_scenario(scenario)``) or directly for a `Robot`
/// (the controller's model; its parameters are the default initial estimates):
///
/// Parameters
/// ----------
/// robot : Robot
///     The controller's model of the arm (``robot.base_form()`` to adapt base parameters).
/// controller : dict
///     As a scenario's ``[controller]`` table, e.g. ``{"kind": "slotine_li", "lambda": 10, "kd": 5}``.
/// trajectory : dict
///     As a scenario's ``[trajectory]`` table.
/// adaptation : dict, optional
///     As ``[adaptation]`` (default: none, the estimates stay fixed).
/// observer : dict, optional
///     As ``[observer]`` (default: the measured velocity, given to every step).
/// limits : dict, optional
///     As ``[actuator]``: ``{"saturation": ..., "rate_limit": ...}``.
/// theta0 : array-like, optional
///     The initial estimates (default the robot's parameters).
///
/// Raises
/// ------
/// ScenarioError
///     Every mistake of the tables at once (fields named as in a scenario file).
///
/// Examples
/// --------
/// >>> import numpy as np, adaptarm
/// >>> arm = adaptarm.robots.kco89_arm()
/// >>> ctrl = adaptarm.Controller(arm, controller={"kind": "slotine_li", "lambda": 10.0, "kd": 2.0},
/// ...                            adaptation={"kind": "gradient", "gamma": 0.2},
/// ...                            trajectory={"kind": "kco89"}, theta0=np.zeros(4))
/// >>> tau = ctrl.step(0.0, np.array([0.0, 1.745]), np.zeros(2))
/// >>> tau.shape, ctrl.theta_hat.shape
/// ((2,), (4,))
#[pyclass(module = "adaptarm")]
pub struct Controller {
    stack: ControllerStack,
    q: Vec<f64>,
    qd: Vec<f64>,
    tau: Vec<f64>,
}

impl Controller {
    fn from_stack(stack: ControllerStack) -> Self {
        let n = stack.dof();
        Controller { stack, q: vec![0.0; n], qd: vec![0.0; n], tau: vec![0.0; n] }
    }

    fn out<'py>(py: Python<'py>, v: &[f64]) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, v)
    }
}

fn panicked(what: &str) -> impl FnOnce(Box<dyn std::any::Any + Send>) -> PyErr + '_ {
    move |p| internal_error(what, p)
}

#[pymethods]
impl Controller {
    #[new]
    #[pyo3(signature = (robot, *, controller, trajectory, adaptation = None, observer = None, limits = None, theta0 = None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        robot: &Robot,
        controller: &Bound<'_, PyMapping>,
        trajectory: &Bound<'_, PyMapping>,
        adaptation: Option<&Bound<'_, PyMapping>>,
        observer: Option<&Bound<'_, PyMapping>>,
        limits: Option<&Bound<'_, PyMapping>>,
        theta0: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let model = robot.dynamics.clone();
        let (n, p) = (model.dof(), model.num_parameters());
        let mut table = toml::Table::new();
        for (key, section) in [("controller", Some(controller)), ("trajectory", Some(trajectory)), ("adaptation", adaptation), ("observer", observer), ("actuator", limits)] {
            if let Some(m) = section {
                table.insert(key.into(), toml::Value::Table(table_from_mapping(py, key, m)?));
            }
        }
        if let Some(t) = theta0 {
            let v = vector("theta0", t, p)?;
            table.insert("theta_hat".into(), toml::Value::Array(v.into_iter().map(toml::Value::Float).collect()));
        }
        let built = catch_unwind(AssertUnwindSafe(|| StackSpec::from_table(&table, n, p).and_then(|spec| build_stack_for(&spec, &model)))).map_err(panicked("Controller"))?;
        built.map(Controller::from_stack).map_err(|e| sim_err(py, e, None))
    }

    /// The controller stack a scenario describes (its robot's model, controller, law, observer,
    /// trajectory, torque limits and ``initial.theta_hat``); the plant, sensors and sampling of the
    /// scenario are not part of it.
    ///
    /// Parameters
    /// ----------
    /// scenario : Scenario, dict or path
    ///
    /// Returns
    /// -------
    /// Controller
    ///
    /// Examples
    /// --------
    /// >>> ctrl = adaptarm.Controller.from_scenario(adaptarm.scenarios.load("pt01"))
    /// >>> ctrl.needs_velocity, ctrl.dof
    /// (False, 2)
    #[staticmethod]
    fn from_scenario(py: Python<'_>, scenario: &Bound<'_, PyAny>) -> PyResult<Self> {
        let s = Scenario::from_any(py, scenario)?;
        let built = catch_unwind(AssertUnwindSafe(|| build_stack(&s))).map_err(panicked("Controller.from_scenario"))?;
        built.map(Controller::from_stack).map_err(|e| sim_err(py, e, None))
    }

    /// One sample at time `t`: returns the torque (a new float64 array) to hold until the next
    /// step.
    ///
    /// Parameters
    /// ----------
    /// t : float
    ///     Time (s); each step's must be after the previous one's.
    /// q : array-like, shape (dof,)
    ///     Measured joint positions.
    /// qd : array-like, shape (dof,), optional
    ///     Measured joint velocities: required when the controller measures them
    ///     (``needs_velocity``), ignored otherwise.
    ///
    /// Returns
    /// -------
    /// numpy.ndarray, shape (dof,)
    ///
    /// Raises
    /// ------
    /// ShapeError, NonFiniteError
    ///     A wrong length, NaN or infinity in `q`, `qd` or `t`.
    /// ControllerError
    ///     A time not after the previous step's, or no `qd` where it is needed.
    #[pyo3(signature = (t, q, qd = None))]
    fn step<'py>(&mut self, py: Python<'py>, t: f64, q: &Bound<'py, PyAny>, qd: Option<&Bound<'py, PyAny>>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        read_into("q", q, &mut self.q)?;
        let qd = match qd {
            Some(v) if self.stack.needs_measured_velocity() => {
                read_into("qd", v, &mut self.qd)?;
                Some(&self.qd[..])
            }
            _ => None,
        };
        let (stack, q, tau) = (&mut self.stack, &self.q, &mut self.tau);
        catch_unwind(AssertUnwindSafe(|| stack.step(t, q, qd, tau))).map_err(panicked("Controller.step"))?.map_err(|e| control_err(py, e))?;
        Ok(Self::out(py, &self.tau))
    }

    /// Resets the controller to time `t0` and the arm's state: estimates back to `theta0`,
    /// filters and observer started from `q0` (and `qd0`), memory forgotten; the next step is the
    /// first sample.
    ///
    /// Parameters
    /// ----------
    /// t0 : float
    /// q0 : array-like, shape (dof,)
    /// qd0 : array-like, shape (dof,), optional
    ///     Required when the controller measures velocities.
    #[pyo3(signature = (t0, q0, qd0 = None))]
    fn reset(&mut self, py: Python<'_>, t0: f64, q0: &Bound<'_, PyAny>, qd0: Option<&Bound<'_, PyAny>>) -> PyResult<()> {
        read_into("q0", q0, &mut self.q)?;
        let qd0 = match qd0 {
            Some(v) => {
                read_into("qd0", v, &mut self.qd)?;
                Some(&self.qd[..])
            }
            None => None,
        };
        let (stack, q) = (&mut self.stack, &self.q);
        catch_unwind(AssertUnwindSafe(|| stack.reset(t0, q, qd0))).map_err(panicked("Controller.reset"))?.map_err(|e| control_err(py, e))
    }

    /// The estimates used in the last torque (``theta0`` before the first step).
    #[getter]
    fn theta_hat<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        Self::out(py, self.stack.theta_hat())
    }

    /// The whole state (estimates, filters, observer, the sampled controller's memory), to resume
    /// later with `set_state` bit for bit; its entries are named by `state_names`.
    #[getter]
    fn state<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        Self::out(py, &self.stack.state())
    }

    /// Restores a state read from `state` of a controller made the same way.
    ///
    /// Raises
    /// ------
    /// ShapeError, NonFiniteError, OptionError
    fn set_state(&mut self, py: Python<'_>, state: &Bound<'_, PyAny>) -> PyResult<()> {
        let v = vector("state", state, self.stack.state_len())?;
        self.stack.set_state(&v).map_err(|e| control_err(py, e))
    }

    /// The names of the entries of `state`.
    #[getter]
    fn state_names(&self) -> Vec<String> {
        self.stack.state_names()
    }

    /// The names of the estimated parameters (the model's).
    #[getter]
    fn parameter_names(&self) -> Vec<String> {
        self.stack.model().parameter_names()
    }

    /// The model's joint names.
    #[getter]
    fn joint_names(&self) -> Vec<String> {
        self.stack.model().joint_names().to_vec()
    }

    /// Number of joints.
    #[getter]
    fn dof(&self) -> usize {
        self.stack.dof()
    }

    /// Number of estimated parameters.
    #[getter]
    fn num_parameters(&self) -> usize {
        self.stack.num_parameters()
    }

    /// Whether `step` needs the measured velocity (the velocity source is the measurement).
    #[getter]
    fn needs_velocity(&self) -> bool {
        self.stack.needs_measured_velocity()
    }

    /// The last torque before the limits (``Phi theta^ - K_D f3``).
    #[getter]
    fn torque_command<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        Self::out(py, self.stack.torque_command())
    }

    /// The velocity the controller used in the last step (measured or estimated).
    #[getter]
    fn velocity_estimate<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        Self::out(py, self.stack.velocity_estimate())
    }

    /// The last signals of the KCO89 structure as a dict: ``f1``, ``f2``, ``f3``, ``v`` (the
    /// passivity output) and ``phi_theta_hat`` (``Phi theta^``).
    #[getter]
    fn signals<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let s = self.stack.signals();
        let d = PyDict::new(py);
        for (k, v) in [("f1", &s.f1), ("f2", &s.f2), ("f3", &s.f3), ("v", &s.v)] {
            d.set_item(k, Self::out(py, v))?;
        }
        let mut pt = vec![0.0; self.stack.dof()];
        self.stack.phi_theta_hat(&mut pt).map_err(|e| control_err(py, e))?;
        d.set_item("phi_theta_hat", Self::out(py, &pt))?;
        Ok(d)
    }

    /// The time of the last step (or reset); None before either.
    #[getter]
    fn last_time(&self) -> Option<f64> {
        self.stack.last_time()
    }

    /// The desired motion, callable on its own.
    #[getter]
    fn trajectory(&self) -> Trajectory {
        Trajectory { inner: self.stack.trajectory().clone() }
    }

    fn __repr__(&self) -> String {
        let s = &self.stack;
        format!(
            "Controller(controller=\"{}\", adaptation=\"{}\", velocity=\"{}\", dof={}, parameters={})",
            s.controller().name(),
            s.adaptation().map_or("none", |l| l.name()),
            s.velocity_source().name(),
            s.dof(),
            s.num_parameters()
        )
    }
}

/// A desired motion: ``traj(t)`` gives ``(q_d, qd_d, qdd_d)``.
///
/// `t` may be a float (three arrays of shape ``(dof,)``) or an array of times (three arrays of
/// shape ``(len(t), dof)``).
///
/// Examples
/// --------
/// >>> traj = adaptarm.scenarios.load("kco89").trajectory()
/// >>> q_d, qd_d, qdd_d = traj(0.25)
/// >>> [round(float(x), 3) for x in q_d]
/// [0.5, 1.745]
#[pyclass(module = "adaptarm", frozen)]
pub struct Trajectory {
    pub(crate) inner: Arc<dyn CoreTrajectory>,
}

#[pymethods]
impl Trajectory {
    /// Number of joints.
    #[getter]
    fn dof(&self) -> usize {
        self.inner.dof()
    }

    fn __call__<'py>(&self, py: Python<'py>, t: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
        let n = self.inner.dof();
        if let Ok(x) = t.extract::<f64>() {
            let (mut q, mut qd, mut qdd) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
            self.inner.evaluate(x, &mut q, &mut qd, &mut qdd);
            return Ok((PyArray1::from_vec(py, q), PyArray1::from_vec(py, qd), PyArray1::from_vec(py, qdd)).into_pyobject(py)?.into_any());
        }
        let array = t.extract::<numpy::PyArrayLike1<'py, f64, numpy::AllowTypeChange>>().map_err(|e| {
            pyo3::exceptions::PyTypeError::new_err(format!("t must be a float or a 1-D array of times: {}", e.value(py)))
        })?;
        let times: Vec<f64> = array.as_array().iter().copied().collect();
        let rows = times.len();
        let (mut q, mut qd, mut qdd) = (vec![0.0; rows * n], vec![0.0; rows * n], vec![0.0; rows * n]);
        for (k, &tk) in times.iter().enumerate() {
            self.inner.evaluate(tk, &mut q[k * n..(k + 1) * n], &mut qd[k * n..(k + 1) * n], &mut qdd[k * n..(k + 1) * n]);
        }
        let shape = |v: Vec<f64>| -> PyResult<Bound<'py, PyArray2<f64>>> { PyArray1::from_vec(py, v).reshape([rows, n]) };
        Ok((shape(q)?, shape(qd)?, shape(qdd)?).into_pyobject(py)?.into_any())
    }

    fn __repr__(&self) -> String {
        format!("Trajectory(dof={})", self.inner.dof())
    }
}

/// The registry of kinds (``adaptarm.kinds.registry()`` reads it): for every scenario field that names a kind (``"controller.kind"``,
/// ``"adaptation.kind"``, ...), its kinds with their summaries, required and optional fields, and
/// for controllers whether they adapt and the theory their certificate applies. Validation, the
/// engine and the command line all use this one registry.
///
/// Returns
/// -------
/// dict
///     Field name to a list of dicts (``name``, ``summary``, ``required``, ``optional``, and for
///     controllers ``adaptive``, ``theory``, ``gain_roles``).
///
/// Examples
/// --------
/// >>> [k["name"] for k in adaptarm._core.kinds()["adaptation.kind"]]
/// ['none', 'gradient', 'pi', 'composite']
#[pyfunction]
pub fn kinds(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    registry_dict(py, registry())
}

/// The categories of a registry as a dict of field to a list of kinds, each a dict of
/// ``name``, ``summary``, ``required``, ``optional``, ``defaults`` (field to the value validation
/// fills in) and for controllers ``adaptive``, ``theory`` and ``gain_roles``: the one form of
/// both registries (`kinds`, `cooperative_kinds`).
///
/// # Errors
///
/// An internal error for a default whose TOML text does not read (the registry's tests hold
/// every default to a value of its field).
pub(crate) fn registry_dict(py: Python<'_>, categories: Vec<KindCategory>) -> PyResult<Bound<'_, PyDict>> {
    let out = PyDict::new(py);
    for cat in categories {
        let list = pyo3::types::PyList::empty(py);
        for k in cat.kinds {
            let d = PyDict::new(py);
            d.set_item("name", k.name)?;
            d.set_item("summary", k.summary)?;
            d.set_item("required", k.required.to_vec())?;
            d.set_item("optional", k.optional.to_vec())?;
            let defaults = PyDict::new(py);
            for (field, text) in k.defaults {
                let value = format!("x = {text}")
                    .parse::<toml::Table>()
                    .ok()
                    .and_then(|t| t.get("x").cloned())
                    .ok_or_else(|| crate::errors::AdaptarmError::new_err(format!("internal error: the registry's default of {}.{field} ({text}) is not a TOML value", cat.field)))?;
                defaults.set_item(*field, toml_to_py(py, &value)?)?;
            }
            d.set_item("defaults", defaults)?;
            if let Some(a) = k.adaptive {
                d.set_item("adaptive", a)?;
            }
            if let Some(t) = k.theory {
                d.set_item("theory", t)?;
            }
            if let Some(roles) = &k.gain_roles {
                let r = PyDict::new(py);
                for (gain, role) in roles.iter() {
                    r.set_item(gain, role)?;
                }
                d.set_item("gain_roles", r)?;
            }
            list.append(d)?;
        }
        out.set_item(cat.field, list)?;
    }
    Ok(out)
}

/// Adds the classes and functions of this module to `m`.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Controller>()?;
    m.add_class::<Trajectory>()?;
    m.add_function(wrap_pyfunction!(kinds, m)?)?;
    Ok(())
}
