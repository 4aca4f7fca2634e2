//! `adaptarm.Scenario`, `adaptarm.Run`, `simulate`, `simulate_batch`, `load_run`: the closed-loop
//! simulator of `adaptarm-sim` seen from Python.
//!
//! Python never steps the loop: `simulate` hands one scenario to the Rust engine with the GIL
//! released, `simulate_batch` hands a list to it and runs them over all cores
//! (`adaptarm_sim::run_batch_with`: rayon, and SIMD lanes for runs of one structure) while the calling thread only reports progress and watches
//! for Ctrl-C. Every call into the core is wrapped in `catch_unwind`, so a bug in the core
//! surfaces as an `AdaptarmError`, never as a panic across the boundary.
//!
//! | Python | Rust |
//! |---|---|
//! | `Scenario` | [`adaptarm_sim::Scenario`] (validated scenario) |
//! | `Run` | the arrays, info, metrics and certificate of an [`adaptarm_sim::Run`] |
//! | `ScenarioError(AdaptarmError)` | [`SimError::Invalid`], [`SimError::Parse`]; `.mistakes` |
//! | `SimulationError(AdaptarmError)` | the variants that stop a run early; `.run` keeps it |
//! | `Mistake` | [`adaptarm_sim::Mistake`] |

use std::collections::HashMap;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::mpsc;
use std::sync::{Arc, Mutex, OnceLock};
use std::time::Duration;

use adaptarm_dynamics::DynamicsError as CoreError;
use adaptarm_sim::registry::Kind;
use adaptarm_sim::log::Series;
use adaptarm_sim::npz::{npy_bytes, npy_f64, read_npz, zip_stored};
use adaptarm_sim::{run_batch_map, run_many, BatchOptions, Mistake as CoreMistake, Run as CoreRun, RunProgress, Scenario as CoreScenario, SimError};
use numpy::ndarray::{Array2, ArrayD, IxDyn};
use numpy::{IntoPyArray, PyArray1};
use pyo3::create_exception;
use pyo3::exceptions::{PyKeyError, PyOSError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyMapping, PyString, PyTuple};
use serde_json::Value as Json;

use crate::errors::{to_py_err, AdaptarmError};
use crate::mujoco_plant;
use crate::robot::Robot;

create_exception!(
    adaptarm,
    ScenarioError,
    AdaptarmError,
    "A scenario with mistakes. Its message lists every mistake (field path, what was given, what is allowed); attribute mistakes: list of Mistake."
);
create_exception!(
    adaptarm,
    SimulationError,
    AdaptarmError,
    "A run that stopped early (divergence, NaN, a failed dynamics call, a failed MuJoCo step). Attributes: run (the partial Run with everything logged so far), t (s), kind ('diverged', 'non_finite', 'dynamics_failed', 'controller_failed', 'step_size_too_small', 'plant_failed', 'cancelled'), index (position in a batch, or None)."
);

/// The scenario files that ship inside the package, compiled in from the repository's
/// `scenarios/` folder (so the installed package never goes out of step with it).
const BUILTIN_SCENARIOS: [(&str, &str); 3] = [
    ("kco89", include_str!("../../../scenarios/kco89.toml")),
    ("pt01", include_str!("../../../scenarios/pt01.toml")),
    ("pt01_passivity", include_str!("../../../scenarios/pt01_passivity.toml")),
];

// ---------------------------------------------------------------------------------------------
// errors

/// An `AdaptarmError` for a panic caught in the core (a bug; it never crosses the boundary).
pub(crate) fn internal_error(what: &str, payload: Box<dyn std::any::Any + Send>) -> PyErr {
    AdaptarmError::new_err(internal_error_text(what, payload))
}

/// The message of [`internal_error`].
fn internal_error_text(what: &str, payload: Box<dyn std::any::Any + Send>) -> String {
    let text = adaptarm_sim::error::panic_message(payload.as_ref()).unwrap_or_else(|| "unknown panic".into());
    format!("internal error in {what} (please report it): {text}")
}

fn mistakes_list<'py>(py: Python<'py>, mistakes: &[CoreMistake]) -> PyResult<Bound<'py, PyList>> {
    let items: Vec<Mistake> = mistakes.iter().map(Mistake::from_core).collect();
    PyList::new(py, items)
}

/// A `ScenarioError` holding `mistakes`, with `message`.
fn scenario_error(py: Python<'_>, message: String, mistakes: &[CoreMistake]) -> PyErr {
    let err = ScenarioError::new_err(message);
    if let Ok(list) = mistakes_list(py, mistakes) {
        let _ = err.value(py).setattr("mistakes", list);
    }
    err
}

pub(crate) fn one_mistake(py: Python<'_>, path: &str, given: String, allowed: &str) -> PyErr {
    let m = CoreMistake { path: path.into(), given, allowed: allowed.into() };
    let msg = format!("the scenario has 1 mistake:\n  - {m}");
    scenario_error(py, msg, &[m])
}

/// The Python exception for a [`SimError`]; a stopped run's partial run goes into `.run`
/// (with the scenario text it came from, so that it can be saved with it).
pub fn sim_err(py: Python<'_>, e: SimError, scenario_toml: Option<&str>) -> PyErr {
    let msg = e.to_string();
    match e {
        SimError::Invalid { mistakes } => scenario_error(py, msg, &mistakes),
        SimError::Parse { path, reason } => {
            let m = CoreMistake { path: String::new(), given: reason, allowed: "a valid TOML document".into() };
            let err = scenario_error(py, msg, &[m]);
            let _ = err.value(py).setattr("source", path);
            err
        }
        SimError::Io { .. } => PyOSError::new_err(msg),
        SimError::OutOfMemory { .. } => pyo3::exceptions::PyMemoryError::new_err(msg),
        SimError::Shape { argument, expected, actual } => to_py_err(py, CoreError::Shape { argument, expected, actual }),
        SimError::BadOption { name, value, allowed } => to_py_err(py, CoreError::BadOption { name, value, allowed }),
        SimError::Dynamics(d) => to_py_err(py, d),
        SimError::Control(c) => crate::errors::control_err(py, c),
        SimError::NonFinite { t, run, .. } => stopped(py, msg, "non_finite", t, *run, scenario_toml),
        SimError::Diverged { t, run, .. } => stopped(py, msg, "diverged", t, *run, scenario_toml),
        SimError::DynamicsFailed { t, run, .. } => stopped(py, msg, "dynamics_failed", t, *run, scenario_toml),
        SimError::ControllerFailed { t, run, .. } => stopped(py, msg, "controller_failed", t, *run, scenario_toml),
        SimError::StepSizeTooSmall { t, run, .. } => stopped(py, msg, "step_size_too_small", t, *run, scenario_toml),
        SimError::PlantFailed { t, run, .. } => stopped(py, msg, "plant_failed", t, *run, scenario_toml),
        SimError::Cancelled { t, run } => stopped(py, msg, "cancelled", t, *run, scenario_toml),
        SimError::StreamFailed { t, run, .. } => stopped(py, msg, "stream_failed", t, *run, scenario_toml),
        SimError::Internal { .. } => AdaptarmError::new_err(msg),
    }
}

fn stopped(py: Python<'_>, msg: String, kind: &str, t: f64, run: CoreRun, scenario_toml: Option<&str>) -> PyErr {
    let err = SimulationError::new_err(msg);
    let value = err.value(py);
    let _ = value.setattr("kind", kind);
    let _ = value.setattr("t", t);
    let _ = value.setattr("index", py.None());
    if let Ok(r) = Bound::new(py, Run::from_core(run, scenario_toml.map(str::to_string))) {
        let _ = value.setattr("run", r);
    }
    err
}

// ---------------------------------------------------------------------------------------------
// Python values <-> TOML values <-> JSON values

/// How deeply lists and dicts may nest in a scenario (a guard against self-containing lists).
const MAX_DEPTH: usize = 16;

/// A Python value as a TOML value; `None` inside a mapping means "leave the key out".
pub(crate) fn to_toml(py: Python<'_>, path: &str, obj: &Bound<'_, PyAny>) -> PyResult<toml::Value> {
    let depth = path.matches(['.', '[']).count();
    if depth > MAX_DEPTH {
        return Err(one_mistake(py, path, "a value nested too deeply".into(), &format!("at most {MAX_DEPTH} levels of lists and tables")));
    }
    let unsupported = |given: String| one_mistake(py, path, given, "a TOML value: bool, int, float, str, a list of them or a dict with str keys");
    if obj.is_instance_of::<PyBool>() {
        return Ok(toml::Value::Boolean(obj.extract::<bool>()?));
    }
    if obj.is_instance_of::<PyInt>() {
        return match obj.extract::<i64>() {
            Ok(i) => Ok(toml::Value::Integer(i)),
            Err(_) => Err(one_mistake(py, path, obj.repr().map(|r| r.to_string()).unwrap_or_default(), "an integer that fits in 64 bits")),
        };
    }
    if obj.is_instance_of::<PyFloat>() {
        return Ok(toml::Value::Float(obj.extract::<f64>()?));
    }
    if let Ok(s) = obj.cast::<PyString>() {
        return Ok(toml::Value::String(s.to_str()?.to_string()));
    }
    if let Ok(m) = obj.cast::<PyMapping>() {
        return Ok(toml::Value::Table(table_from_mapping(py, path, m)?));
    }
    if obj.is_instance_of::<PyList>() || obj.is_instance_of::<PyTuple>() {
        let mut out = Vec::new();
        for (k, item) in obj.try_iter()?.enumerate() {
            let item = item?;
            if item.is_none() {
                return Err(unsupported(format!("None at {path}[{k}]")));
            }
            out.push(to_toml(py, &format!("{path}[{k}]"), &item)?);
        }
        return Ok(toml::Value::Array(out));
    }
    // numpy arrays and scalars (np.int64, np.bool_, float32, ...) become Python values first
    if obj.hasattr("tolist")? {
        let plain = obj.call_method0("tolist")?;
        if !plain.is(obj) {
            return to_toml(py, path, &plain);
        }
    }
    if obj.hasattr("__index__")? {
        if let Ok(i) = obj.extract::<i64>() {
            return Ok(toml::Value::Integer(i));
        }
    }
    if obj.hasattr("__float__")? {
        if let Ok(x) = obj.extract::<f64>() {
            return Ok(toml::Value::Float(x));
        }
    }
    Err(unsupported(obj.repr().map(|r| r.to_string()).unwrap_or_else(|_| "an object".into())))
}

pub(crate) fn table_from_mapping(py: Python<'_>, path: &str, m: &Bound<'_, PyMapping>) -> PyResult<toml::Table> {
    let mut table = toml::Table::new();
    for item in m.items()?.iter() {
        let (k, v): (Bound<'_, PyAny>, Bound<'_, PyAny>) = item.extract()?;
        let key = match k.cast::<PyString>() {
            Ok(s) => s.to_str()?.to_string(),
            Err(_) => return Err(one_mistake(py, path, format!("the key {}", k.repr()?), "str keys")),
        };
        if v.is_none() {
            continue;
        }
        let sub = if path.is_empty() { key.clone() } else { format!("{path}.{key}") };
        table.insert(key, to_toml(py, &sub, &v)?);
    }
    Ok(table)
}

pub(crate) fn toml_to_py<'py>(py: Python<'py>, v: &toml::Value) -> PyResult<Bound<'py, PyAny>> {
    Ok(match v {
        toml::Value::String(s) => PyString::new(py, s).into_any(),
        toml::Value::Integer(i) => i.into_pyobject(py)?.into_any(),
        toml::Value::Float(x) => PyFloat::new(py, *x).into_any(),
        toml::Value::Boolean(b) => PyBool::new(py, *b).to_owned().into_any(),
        toml::Value::Datetime(d) => PyString::new(py, &d.to_string()).into_any(),
        toml::Value::Array(a) => {
            let items = a.iter().map(|x| toml_to_py(py, x)).collect::<PyResult<Vec<_>>>()?;
            PyList::new(py, items)?.into_any()
        }
        toml::Value::Table(t) => table_to_py(py, t)?.into_any(),
    })
}

pub(crate) fn table_to_py<'py>(py: Python<'py>, t: &toml::Table) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (k, v) in t {
        d.set_item(k, toml_to_py(py, v)?)?;
    }
    Ok(d)
}

fn json_to_py<'py>(py: Python<'py>, v: &Json) -> PyResult<Bound<'py, PyAny>> {
    Ok(match v {
        Json::Null => py.None().into_bound(py),
        Json::Bool(b) => PyBool::new(py, *b).to_owned().into_any(),
        Json::Number(n) => match (n.as_i64(), n.as_u64()) {
            (Some(i), _) => i.into_pyobject(py)?.into_any(),
            (None, Some(u)) => u.into_pyobject(py)?.into_any(),
            _ => PyFloat::new(py, n.as_f64().unwrap_or(f64::NAN)).into_any(),
        },
        Json::String(s) => PyString::new(py, s).into_any(),
        Json::Array(a) => {
            let items = a.iter().map(|x| json_to_py(py, x)).collect::<PyResult<Vec<_>>>()?;
            PyList::new(py, items)?.into_any()
        }
        Json::Object(o) => {
            let d = PyDict::new(py);
            for (k, x) in o {
                d.set_item(k, json_to_py(py, x)?)?;
            }
            d.into_any()
        }
    })
}

/// Sets (or, for `None`, removes) the dotted `path` in `table`.
fn set_path(py: Python<'_>, table: &mut toml::Table, path: &str, value: &Bound<'_, PyAny>) -> PyResult<()> {
    let parts: Vec<&str> = path.split('.').collect();
    if parts.iter().any(|p| p.is_empty()) {
        return Err(one_mistake(py, path, format!("the path \"{path}\""), "a dotted path of field names, e.g. \"controller.kp\""));
    }
    let mut cur = table;
    for (i, part) in parts.iter().enumerate() {
        if i + 1 == parts.len() {
            if value.is_none() {
                cur.remove(*part);
            } else {
                cur.insert(part.to_string(), to_toml(py, path, value)?);
            }
            break;
        }
        if value.is_none() && !cur.contains_key(*part) {
            break;
        }
        let entry = cur.entry(part.to_string()).or_insert_with(|| toml::Value::Table(toml::Table::new()));
        match entry {
            toml::Value::Table(t) => cur = t,
            other => {
                let given = other.to_string();
                return Err(one_mistake(py, &parts[..=i].join("."), given, &format!("a table, to set '{path}'")));
            }
        }
    }
    Ok(())
}

/// The directory relative paths resolve against: `base_dir`, or the current directory.
fn base_dir(base_dir: Option<PathBuf>) -> PathBuf {
    base_dir.unwrap_or_else(|| std::env::current_dir().unwrap_or_else(|_| PathBuf::from(".")))
}

/// Runs `f`, turning a panic into an `AdaptarmError`.
fn guarded<T>(what: &str, f: impl FnOnce() -> T) -> PyResult<T> {
    catch_unwind(AssertUnwindSafe(f)).map_err(|p| internal_error(what, p))
}

// ---------------------------------------------------------------------------------------------
// Advice

/// One piece of advice about a scenario (`Scenario.warnings()`): the field, what is likely wrong
/// with the numbers, and the change that would fix it.
///
/// Attributes
/// ----------
/// path : str
///     The dotted path of the field, e.g. ``"controller.kd"``.
/// message : str
///     What is likely unstable, with the joint and the numbers.
/// fix : str
///     The change that would fix it.
#[pyclass(module = "adaptarm", frozen, eq)]
#[derive(Clone, PartialEq)]
pub struct Advice {
    path: String,
    message: String,
    fix: String,
}

#[pymethods]
impl Advice {
    /// The dotted path of the field.
    #[getter]
    fn path(&self) -> String {
        self.path.clone()
    }

    /// What is likely wrong, with the numbers.
    #[getter]
    fn message(&self) -> String {
        self.message.clone()
    }

    /// The change that would fix it.
    #[getter]
    fn fix(&self) -> String {
        self.fix.clone()
    }

    fn __repr__(&self) -> String {
        format!("Advice(path={}, message={}, fix={})", quoted(&self.path), quoted(&self.message), quoted(&self.fix))
    }

    fn __str__(&self) -> String {
        format!("{}: {}; fix: {}", self.path, self.message, self.fix)
    }
}

// ---------------------------------------------------------------------------------------------
// Mistake

/// One mistake in a scenario: the field at fault, what was given and what is allowed.
///
/// Attributes
/// ----------
/// path : str
///     The dotted path of the field, e.g. ``"controller.kv"`` or ``"sampling.period"`` (empty for a
///     file that is not TOML at all).
/// given : str
///     What the scenario gave (``"nothing"`` for a missing field).
/// allowed : str
///     What is allowed there.
///
/// Examples
/// --------
/// >>> try:
/// ...     adaptarm.Scenario.from_dict({"duration": -1.0})
/// ... except adaptarm.ScenarioError as err:
/// ...     print(err.mistakes[0])
/// duration: given -1.0; allowed: a finite number > 0
#[pyclass(module = "adaptarm", frozen, eq)]
#[derive(Clone, PartialEq)]
pub struct Mistake {
    path: String,
    given: String,
    allowed: String,
}

impl Mistake {
    fn from_core(m: &CoreMistake) -> Self {
        Mistake { path: m.path.clone(), given: m.given.clone(), allowed: m.allowed.clone() }
    }
}

#[pymethods]
impl Mistake {
    /// The dotted path of the field (empty for text that is not TOML).
    #[getter]
    fn path(&self) -> String {
        self.path.clone()
    }

    /// What the scenario gave (``"nothing"`` for a missing field).
    #[getter]
    fn given(&self) -> String {
        self.given.clone()
    }

    /// What is allowed there.
    #[getter]
    fn allowed(&self) -> String {
        self.allowed.clone()
    }

    fn __repr__(&self) -> String {
        format!("Mistake(path={}, given={}, allowed={})", quoted(&self.path), quoted(&self.given), quoted(&self.allowed))
    }

    fn __str__(&self) -> String {
        format!("{}: given {}; allowed: {}", self.path, self.given, self.allowed)
    }
}

// ---------------------------------------------------------------------------------------------
// Scenario

/// A validated simulation scenario: robot, plant effects, the controller's model, controller,
/// adaptation law, observer, sensors, actuators, trajectory, sampling, initial state, outputs.
///
/// Read one with `adaptarm.load_scenario(path)`, `Scenario.from_toml(text)` or
/// `Scenario.from_dict(d)`; the format is the scenario file's (see ``scenarios/kco89.toml``).
/// Every constructor validates the whole scenario and raises one `ScenarioError` listing every
/// mistake. A Scenario is immutable: `with_values` returns a changed copy.
///
/// Examples
/// --------
/// >>> s = adaptarm.scenarios.load("kco89")
/// >>> s.name, s.duration, s.get("controller.kind")
/// ('kco89', 2.0, 'kco89')
/// >>> s2 = s.with_values({"controller.lambda": 20.0, "duration": 1.0})
/// >>> s2.get("controller.lambda"), s.get("controller.lambda")
/// (20.0, 30.0)
#[pyclass(module = "adaptarm", frozen, eq)]
#[derive(Clone, PartialEq)]
pub struct Scenario {
    /// Shared: a batch's runs keep their scenario by a reference count, neither copied for
    /// the batch nor each freed with its run (for a batch of short Panda runs from Python, each
    /// scenario's copy was about seventy allocations made on the batch's threads and freed
    /// one by one when its run was dropped).
    pub(crate) inner: Arc<CoreScenario>,
}

impl Scenario {
    fn table(&self) -> PyResult<toml::Table> {
        guarded("Scenario.to_table", || self.inner.to_table())
    }

    /// A Scenario from a Python object: a Scenario, a mapping (as `from_dict`) or a path.
    pub(crate) fn from_any(py: Python<'_>, obj: &Bound<'_, PyAny>) -> PyResult<Arc<CoreScenario>> {
        if let Ok(s) = obj.cast::<Scenario>() {
            return Ok(s.get().inner.clone());
        }
        if let Ok(m) = obj.cast::<PyMapping>() {
            return Scenario::from_dict(py, m, None).map(|s| s.inner);
        }
        if let Ok(p) = obj.extract::<PathBuf>() {
            return load_scenario(py, p).map(|s| s.inner);
        }
        Err(pyo3::exceptions::PyTypeError::new_err(format!(
            "a scenario must be an adaptarm.Scenario, a dict or a path to a scenario file, not {}",
            obj.get_type().name()?
        )))
    }
}

#[pymethods]
impl Scenario {
    /// Reads and validates a scenario from TOML text.
    ///
    /// Parameters
    /// ----------
    /// text : str
    ///     The scenario file's contents.
    /// base_dir : str or os.PathLike, optional
    ///     The directory relative paths (a URDF) resolve against; default the current directory.
    ///
    /// Returns
    /// -------
    /// Scenario
    ///
    /// Raises
    /// ------
    /// ScenarioError
    ///     Text that is not TOML, or a scenario with mistakes (all of them listed).
    ///
    /// Examples
    /// --------
    /// >>> text = adaptarm.scenarios.text("kco89")
    /// >>> adaptarm.Scenario.from_toml(text).get("adaptation.gamma")
    /// 0.2
    #[staticmethod]
    #[pyo3(signature = (text, *, base_dir = None))]
    fn from_toml(py: Python<'_>, text: &str, base_dir: Option<PathBuf>) -> PyResult<Scenario> {
        let dir = self::base_dir(base_dir);
        let inner = guarded("Scenario.from_toml", || CoreScenario::from_toml_str(text, &dir))?.map_err(|e| sim_err(py, e, None))?;
        Ok(Scenario { inner: Arc::new(inner) })
    }

    /// Reads and validates a scenario from a dict of the same structure as the file (sections as
    /// nested dicts; numbers, strings, booleans, lists, numpy arrays). ``None`` values are left out.
    ///
    /// Parameters
    /// ----------
    /// d : dict
    /// base_dir : str or os.PathLike, optional
    ///     The directory relative paths resolve against; default the current directory.
    ///
    /// Returns
    /// -------
    /// Scenario
    ///
    /// Raises
    /// ------
    /// ScenarioError
    ///     Every mistake, each with its field path.
    ///
    /// Examples
    /// --------
    /// >>> d = adaptarm.scenarios.load("kco89").to_dict()
    /// >>> d["controller"]["kind"] = "slotine_li"
    /// >>> try:
    /// ...     adaptarm.Scenario.from_dict(d)
    /// ... except adaptarm.ScenarioError as err:
    /// ...     sorted(m.path for m in err.mistakes)
    /// ['controller.filter_start', 'controller.kd', 'controller.kp', 'controller.kv']
    #[staticmethod]
    #[pyo3(signature = (d, *, base_dir = None))]
    fn from_dict(py: Python<'_>, d: &Bound<'_, PyMapping>, base_dir: Option<PathBuf>) -> PyResult<Scenario> {
        let table = table_from_mapping(py, "", d)?;
        let dir = self::base_dir(base_dir);
        let inner = guarded("Scenario.from_dict", || CoreScenario::from_table(&table, &dir))?.map_err(|e| sim_err(py, e, None))?;
        Ok(Scenario { inner: Arc::new(inner) })
    }

    /// The scenario as nested dicts (the file's structure, every default filled in);
    /// `Scenario.from_dict(s.to_dict(), base_dir=s.base_dir) == s`.
    ///
    /// Returns
    /// -------
    /// dict
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        table_to_py(py, &self.table()?)
    }

    /// The scenario as TOML text that `Scenario.from_toml` reads back to an equal scenario.
    ///
    /// Returns
    /// -------
    /// str
    fn to_toml(&self) -> PyResult<String> {
        guarded("Scenario.to_toml", || self.inner.to_toml_string())
    }

    /// A copy with fields changed, validated once at the end.
    ///
    /// Parameters
    /// ----------
    /// changes : dict
    ///     Dotted field paths to new values, e.g. ``{"controller.kp": [100, 200], "duration": 1.0}``;
    ///     a value of ``None`` removes the field (so that its default applies). Fields that only
    ///     make sense together (a new controller kind and its gains) change together.
    ///
    /// Returns
    /// -------
    /// Scenario
    ///
    /// Raises
    /// ------
    /// ScenarioError
    ///     When the result has mistakes.
    ///
    /// Examples
    /// --------
    /// >>> s = adaptarm.scenarios.load("kco89")
    /// >>> s.with_values({"controller.kind": "slotine_li", "controller.kv": None, "controller.kp": None,
    /// ...                "controller.filter_start": None, "controller.kd": [3.0, 1.2],
    /// ...                "controller.lambda": [10.0, 15.0]}).get("controller")
    /// {'kd': [3.0, 1.2], 'kind': 'slotine_li', 'lambda': [10.0, 15.0]}
    #[pyo3(signature = (changes))]
    fn with_values(&self, py: Python<'_>, changes: &Bound<'_, PyMapping>) -> PyResult<Scenario> {
        let mut table = self.table()?;
        for item in changes.items()?.iter() {
            let (k, v): (String, Bound<'_, PyAny>) = item.extract()?;
            set_path(py, &mut table, &k, &v)?;
        }
        let dir = self.inner.base_dir.clone();
        let inner = guarded("Scenario.with_values", || CoreScenario::from_edited_table(table, &dir))?.map_err(|e| sim_err(py, e, None))?;
        Ok(Scenario { inner: Arc::new(inner) })
    }

    /// Copies with the field at `path` set to each of `values` (a sweep over one gain).
    ///
    /// Parameters
    /// ----------
    /// path : str
    ///     A dotted field path, e.g. ``"adaptation.gamma"``.
    /// values : sequence
    ///
    /// Returns
    /// -------
    /// list of Scenario
    ///
    /// Examples
    /// --------
    /// >>> s = adaptarm.scenarios.load("kco89")
    /// >>> [x.get("adaptation.gamma") for x in s.sweep("adaptation.gamma", [0.1, 0.2, 0.4])]
    /// [0.1, 0.2, 0.4]
    #[pyo3(signature = (path, values))]
    fn sweep(&self, py: Python<'_>, path: &str, values: &Bound<'_, PyAny>) -> PyResult<Vec<Scenario>> {
        let mut out = Vec::new();
        for v in values.try_iter()? {
            let changes = PyDict::new(py);
            changes.set_item(path, v?)?;
            out.push(self.with_values(py, changes.cast::<PyMapping>()?)?);
        }
        Ok(out)
    }

    /// The value at a dotted field path (as in `to_dict`), or `default` when it is not set.
    ///
    /// Parameters
    /// ----------
    /// path : str
    ///     E.g. ``"controller.kind"``, ``"sampling.period"``.
    /// default : object, optional
    ///
    /// Returns
    /// -------
    /// object
    #[pyo3(signature = (path, default = None))]
    fn get<'py>(&self, py: Python<'py>, path: &str, default: Option<Bound<'py, PyAny>>) -> PyResult<Bound<'py, PyAny>> {
        let table = self.table()?;
        let mut cur: Option<&toml::Value> = None;
        let mut tab = Some(&table);
        for part in path.split('.') {
            cur = tab.and_then(|t| t.get(part));
            tab = match cur {
                Some(toml::Value::Table(t)) => Some(t),
                _ => None,
            };
            if cur.is_none() {
                break;
            }
        }
        match cur {
            Some(v) => toml_to_py(py, v),
            None => Ok(default.unwrap_or_else(|| py.None().into_bound(py))),
        }
    }

    /// The simulated arm (the plant: true parameters, locked joints fixed) as a `Robot`.
    ///
    /// Returns
    /// -------
    /// Robot
    ///
    /// Examples
    /// --------
    /// >>> adaptarm.scenarios.load("kco89").robot().parameters()
    /// array([0.15 , 0.04 , 0.03 , 0.025])
    fn robot(&self, py: Python<'_>) -> PyResult<Robot> {
        let built = guarded("Scenario.robot", || adaptarm_sim::robot::build_robot(&self.inner))?
            .map_err(|m| sim_err(py, SimError::Invalid { mistakes: m }, None))?;
        Ok(Robot::new(self.inner.robot.kind.name(), built.plant))
    }

    /// Advice before a run: where the gains, the period and the arm's inertia make the loop
    /// likely unstable (a damping past a light joint's limit, a sampled loop whose linearisation
    /// grows, one adaptation gain over parameters of very different sizes), each with the field,
    /// the numbers and the change that would fix it. Estimates, not proofs: no advice does not
    /// prove stability. ``adaptarm run`` prints them before it runs.
    ///
    /// Returns
    /// -------
    /// list of Advice
    ///
    /// Examples
    /// --------
    /// >>> adaptarm.scenarios.load("kco89").warnings()
    /// []
    fn warnings(&self, py: Python<'_>) -> PyResult<Vec<Advice>> {
        let out = guarded("Scenario.warnings", || adaptarm_sim::advice::scenario_warnings(&self.inner))?;
        out.map(|w| w.into_iter().map(|w| Advice { path: w.path, message: w.message, fix: w.fix }).collect()).map_err(|e| sim_err(py, e, None))
    }

    /// The scenario's desired motion, callable: ``traj(t)`` gives ``(q_d, qd_d, qdd_d)``.
    ///
    /// Returns
    /// -------
    /// Trajectory
    ///
    /// Examples
    /// --------
    /// >>> q_d, qd_d, qdd_d = adaptarm.scenarios.load("kco89").trajectory()(0.0)
    /// >>> q_d.tolist()
    /// [0.0, 1.745]
    fn trajectory(&self, py: Python<'_>) -> PyResult<crate::controller::Trajectory> {
        let built = guarded("Scenario.trajectory", || {
            adaptarm_sim::robot::build_robot(&self.inner).map_err(|m| SimError::Invalid { mistakes: m }).and_then(|b| self.inner.trajectory.kind.build(&self.inner.trajectory, b.plant.dof()))
        })?;
        built.map(|inner| crate::controller::Trajectory { inner }).map_err(|e| sim_err(py, e, None))
    }

    /// The controller's model of the arm (its parameterisation and parameters) as a `Robot`.
    ///
    /// Returns
    /// -------
    /// Robot
    fn model(&self, py: Python<'_>) -> PyResult<Robot> {
        let built = guarded("Scenario.model", || adaptarm_sim::robot::build_robot(&self.inner))?
            .map_err(|m| sim_err(py, SimError::Invalid { mistakes: m }, None))?;
        Ok(Robot::new(&format!("{} (model)", self.inner.robot.kind), built.model))
    }

    /// The scenario's name (may be empty).
    #[getter]
    fn name(&self) -> String {
        self.inner.name.clone()
    }

    /// The scenario's free-text description.
    #[getter]
    fn description(&self) -> String {
        self.inner.description.clone()
    }

    /// Final time (s).
    #[getter]
    fn duration(&self) -> f64 {
        self.inner.duration
    }

    /// Seed of the run's randomness (sensor noise).
    #[getter]
    fn seed(&self) -> u64 {
        self.inner.seed
    }

    /// The directory relative paths resolve against.
    #[getter]
    fn base_dir(&self) -> PathBuf {
        self.inner.base_dir.clone()
    }

    fn __repr__(&self) -> String {
        let s = &self.inner;
        format!(
            "Scenario(name={}, robot={}, controller={}, adaptation={}, duration={:?})",
            quoted(&s.name),
            quoted(s.robot.kind.name()),
            quoted(s.controller.kind.name()),
            quoted(s.adaptation.kind.name()),
            s.duration
        )
    }
}

// ---------------------------------------------------------------------------------------------
// Run

/// A run's info, metrics and certificate as the engine made them (see [`Run`]'s `parts`).
struct MetaParts {
    info: adaptarm_sim::log::RunInfo,
    metrics: Option<adaptarm_sim::metrics::Metrics>,
    cooperative_metrics: Option<adaptarm_sim::metrics::CooperativeMetrics>,
    certificate: Option<adaptarm_sim::passivity::Certificate>,
}

impl MetaParts {
    /// The metadata as saved with a run (`metadata.npy`).
    fn to_json(&self) -> Json {
        let to = |x: serde_json::Result<Json>| x.unwrap_or(Json::Null);
        serde_json::json!({
            "format": "adaptarm-run",
            "version": 1,
            "info": to(serde_json::to_value(&self.info)),
            // a cooperative run has its own metrics in the place of the single-arm ones
            "metrics": match &self.cooperative_metrics {
                Some(m) => to(serde_json::to_value(m)),
                None => to(serde_json::to_value(&self.metrics)),
            },
            "certificate": to(serde_json::to_value(&self.certificate)),
        })
    }
}

/// A closed-loop run: named arrays with time along the first axis, facts, metrics and the
/// passivity/Lyapunov certificate.
///
/// Arrays (read-only numpy float64; ``N`` logged instants, ``n`` joints, ``p`` parameters):
/// ``t`` (N,); ``q``, ``qd`` (the plant's state), ``q_ref``, ``qd_ref``, ``qdd_ref`` (the desired
/// motion), ``q_meas``, ``qd_hat`` (what the controller saw), ``tau`` (applied), ``tau_cmd``
/// (commanded), ``v`` (the passivity output) (N, n); ``theta_hat`` (N, p); ``controller_state``,
/// ``adaptation_state``, ``observer_state`` (N, .); monitors (N,), where the true parameters are
/// known: ``h2_supply`` = <Phi theta~, v>_T, ``h1_supply`` = <-v, Phi theta~>_T, ``v_norm2`` =
/// ||v||^2_T, ``storage`` = v^T H v / 2, ``h_min_eig``, and ``lyapunov`` (where the adaptation gain
/// is known). ``run[name]`` gives any array by name, ``run.names`` lists them.
///
/// A cooperative run (several arms carrying an object) has ``q``, ``qd``, ``tau`` over all arms,
/// ``theta_hat`` (arm and object parameters), ``object_pose``, ``object_pose_ref``,
/// ``object_twist``, ``grasp_residual``, ``energy``, ``s_arms``, ``s_object``, ``dissipation``,
/// ``lyapunov``, and the wrenches ``contact_wrench``, ``internal_wrench``, ``wrench_desired``,
/// ``internal_wrench_desired`` and ``reference_mismatch`` of shape (N, arms, 3 or 6)
/// (``info["array_shapes"]``; saved and loaded with that shape).
///
/// Examples
/// --------
/// >>> run = adaptarm.simulate(adaptarm.scenarios.load("kco89"))
/// >>> run.status, run.t.shape, run.q.shape, run.theta_hat.shape
/// ('completed', (2001,), (2001, 2), (2001, 4))
/// >>> bool(max(run.metrics["peak_error_after"]) < 1e-2)
/// True
/// >>> run.certificate["h2_output_strictly_passive"]["held"]
/// True
#[pyclass(module = "adaptarm", frozen)]
pub struct Run {
    series: Vec<Series>,
    /// The run's info, metrics and certificate as JSON, `info.base_parameters` aside when
    /// `base_parameters` holds it: made from `parts` on first use, or as read from a file.
    meta: OnceLock<Json>,
    /// The run's info, metrics and certificate as the engine made them, until `meta` is made
    /// from them: turning them into JSON trees for every run of a batch (each run a few hundred
    /// allocations, and fresh memory for each) took about a tenth of a 10,000-run KCO89 batch
    /// seen from Python, for runs of which a sweep reads a few numbers.
    parts: Option<Box<MetaParts>>,
    /// A run's base-parameter set (for the Panda a 43 x 70 map), made into JSON only when asked
    /// for (`info`, `base_parameters`, saving): as JSON it is about 100 KB of values per run, and
    /// making it for every run of a batch of short Panda runs took a quarter of the batch.
    base_parameters: Option<adaptarm_sim::log::RunBaseParameters>,
    base_parameters_json: OnceLock<Json>,
    /// The scenario's TOML text: given, or made from `scenario` on first use (a batch's runs
    /// keep their scenario and make the text only when it is asked for or saved: for 10,000 short
    /// runs the texts were about a twentieth of the batch); `Err` holds a failure to make it.
    scenario_toml: OnceLock<Result<Option<String>, String>>,
    scenario: Option<Arc<CoreScenario>>,
    cache: Mutex<HashMap<String, Py<PyAny>>>,
}

impl Run {
    pub(crate) fn from_core(mut run: CoreRun, scenario_toml: Option<String>) -> Self {
        let base_parameters = run.info.base_parameters.take();
        let parts = MetaParts { info: run.info, metrics: run.metrics, cooperative_metrics: run.cooperative_metrics, certificate: run.certificate };
        Run {
            series: run.log.series,
            meta: OnceLock::new(),
            parts: Some(Box::new(parts)),
            base_parameters,
            base_parameters_json: OnceLock::new(),
            scenario_toml: OnceLock::from(Ok(scenario_toml)),
            scenario: None,
            cache: Mutex::new(HashMap::new()),
        }
    }

    /// Keeps `scenario` as the run's, its TOML text made only when asked for (a batch's run, made
    /// by [`Run::from_core`] on the batch's threads, sharing its scenario after the batch).
    fn keep_scenario(&mut self, scenario: Arc<CoreScenario>) {
        self.scenario_toml = OnceLock::new();
        self.scenario = Some(scenario);
    }

    /// The scenario's TOML text (made on the first call for a run that keeps its scenario).
    fn scenario_text(&self) -> PyResult<Option<&str>> {
        let text = self.scenario_toml.get_or_init(|| match &self.scenario {
            // (the message kept, not the PyErr: its text would carry the type's name twice)
            Some(s) => catch_unwind(AssertUnwindSafe(|| Some(s.to_toml_string()))).map_err(|p| internal_error_text("Run.scenario_toml", p)),
            None => Ok(None),
        });
        match text {
            Ok(t) => Ok(t.as_deref()),
            Err(e) => Err(AdaptarmError::new_err(e.clone())),
        }
    }

    /// A run read from a file: its metadata as saved.
    fn from_saved(series: Vec<Series>, meta: Json, scenario_toml: Option<String>) -> Self {
        Run {
            series,
            meta: OnceLock::from(meta),
            parts: None,
            base_parameters: None,
            base_parameters_json: OnceLock::new(),
            scenario_toml: OnceLock::from(Ok(scenario_toml)),
            scenario: None,
            cache: Mutex::new(HashMap::new()),
        }
    }

    /// The run's metadata without `info.base_parameters` where `base_parameters` holds it
    /// (made on the first call).
    fn meta(&self) -> &Json {
        self.meta.get_or_init(|| self.parts.as_deref().map_or(Json::Null, MetaParts::to_json))
    }

    /// `info.base_parameters` as JSON (made on the first call).
    fn base_parameters_json(&self) -> &Json {
        match &self.base_parameters {
            Some(b) => self.base_parameters_json.get_or_init(|| serde_json::to_value(b).unwrap_or(Json::Null)),
            None => self.meta().get("info").and_then(|i| i.get("base_parameters")).unwrap_or(&Json::Null),
        }
    }

    /// The whole metadata, `info.base_parameters` included: what is saved.
    fn full_meta(&self) -> std::borrow::Cow<'_, Json> {
        if self.base_parameters.is_none() {
            return std::borrow::Cow::Borrowed(self.meta());
        }
        let mut meta = self.meta().clone();
        if let Some(info) = meta.get_mut("info").and_then(|i| i.as_object_mut()) {
            info.insert("base_parameters".into(), self.base_parameters_json().clone());
        }
        std::borrow::Cow::Owned(meta)
    }

    /// The shape of one row of array `s` (`info["array_shapes"]`: a cooperative run's wrenches,
    /// `(arms, 3 or 6)`), where it holds `width` values; `None` for a flat row.
    fn row_shape(&self, s: &Series) -> Option<Vec<usize>> {
        let shape: Vec<usize> = self.info_field("array_shapes").get(&s.name)?.as_array()?.iter().map(|x| x.as_u64().map(|k| k as usize)).collect::<Option<_>>()?;
        (!s.scalar && shape.iter().product::<usize>() == s.width).then_some(shape)
    }

    /// The shape `s` is handed out and saved with: `(N,)`, `(N, width)` or `(N, arms, m)`.
    fn shape_of(&self, s: &Series) -> Vec<usize> {
        match self.row_shape(s) {
            Some(row) => std::iter::once(s.rows()).chain(row).collect(),
            None => s.shape(),
        }
    }

    fn array<'py>(&self, py: Python<'py>, name: &str) -> PyResult<Option<Bound<'py, PyAny>>> {
        // the lock is never held while Python runs (another thread could then wait for it
        // holding the GIL)
        if let Some(a) = self.cache.lock().unwrap_or_else(|p| p.into_inner()).get(name) {
            return Ok(Some(a.bind(py).clone()));
        }
        let Some(s) = self.series.iter().find(|s| s.name == name) else {
            return Ok(None);
        };
        let a = if s.scalar {
            PyArray1::from_vec(py, s.data.clone()).into_any()
        } else if let Some(row) = self.row_shape(s) {
            let shape: Vec<usize> = std::iter::once(s.rows()).chain(row).collect();
            let arr = ArrayD::from_shape_vec(IxDyn(&shape), s.data.clone()).map_err(|e| AdaptarmError::new_err(format!("internal error: array '{name}': {e}")))?;
            arr.into_pyarray(py).into_any()
        } else {
            let rows = s.rows();
            let arr = Array2::from_shape_vec((rows, s.width), s.data.clone()).map_err(|e| AdaptarmError::new_err(format!("internal error: array '{name}': {e}")))?;
            arr.into_pyarray(py).into_any()
        };
        // read-only: the array is cached, so every access sees the run as it was logged
        a.call_method1("setflags", (false,))?;
        let mut cache = self.cache.lock().unwrap_or_else(|p| p.into_inner());
        let kept = cache.entry(name.to_string()).or_insert_with(|| a.unbind());
        Ok(Some(kept.bind(py).clone()))
    }

    fn required<'py>(&self, py: Python<'py>, name: &str) -> PyResult<Bound<'py, PyAny>> {
        self.array(py, name)?.ok_or_else(|| PyKeyError::new_err(format!("this run has no array '{name}' (it has {})", self.names().join(", "))))
    }

    fn info_field(&self, key: &str) -> &Json {
        if key == "base_parameters" {
            return self.base_parameters_json();
        }
        self.meta().get("info").and_then(|i| i.get(key)).unwrap_or(&Json::Null)
    }

    fn names(&self) -> Vec<String> {
        self.series.iter().map(|s| s.name.clone()).collect()
    }

    fn npz_bytes(&self) -> PyResult<Vec<u8>> {
        let mut entries: Vec<(String, Vec<u8>)> = self.series.iter().map(|s| (format!("{}.npy", s.name), npy_f64(&self.shape_of(s), &s.data))).collect();
        entries.push(("metadata.npy".into(), npy_bytes(self.full_meta().to_string().as_bytes())));
        if let Some(text) = self.scenario_text()? {
            entries.push(("scenario.npy".into(), npy_bytes(text.as_bytes())));
        }
        zip_stored(&entries).map_err(|e| PyValueError::new_err(e.to_string()))
    }
}

#[pymethods]
impl Run {
    /// Time (s), shape (N,).
    #[getter]
    fn t<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.required(py, "t")
    }

    /// The plant's joint positions, shape (N, n).
    #[getter]
    fn q<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.required(py, "q")
    }

    /// The plant's joint velocities, shape (N, n).
    #[getter]
    fn qd<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.required(py, "qd")
    }

    /// Desired positions `q_d`, shape (N, n).
    #[getter]
    fn q_ref<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.required(py, "q_ref")
    }

    /// Desired velocities `q'_d`, shape (N, n).
    #[getter]
    fn qd_ref<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.required(py, "qd_ref")
    }

    /// Desired accelerations `q''_d`, shape (N, n).
    #[getter]
    fn qdd_ref<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.required(py, "qdd_ref")
    }

    /// Positions the controller saw (after sensor models), shape (N, n).
    #[getter]
    fn q_meas<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.required(py, "q_meas")
    }

    /// Velocities the controller used (measured, finite difference or observer), shape (N, n).
    #[getter]
    fn qd_hat<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.required(py, "qd_hat")
    }

    /// Torque applied to the arm (after actuator models), shape (N, n).
    #[getter]
    fn tau<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.required(py, "tau")
    }

    /// Torque commanded by the controller, shape (N, n).
    #[getter]
    fn tau_cmd<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.required(py, "tau_cmd")
    }

    /// The passivity output `v` driving the adaptation law, shape (N, n).
    #[getter]
    fn v<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.required(py, "v")
    }

    /// Parameter estimates used in the torque, shape (N, p).
    #[getter]
    fn theta_hat<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.required(py, "theta_hat")
    }

    /// The controller's own state (e.g. the KCO89 filter `w`), shape (N, nc).
    #[getter]
    fn controller_state<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.required(py, "controller_state")
    }

    /// The adaptation law's state, shape (N, na).
    #[getter]
    fn adaptation_state<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.required(py, "adaptation_state")
    }

    /// The observer's state, shape (N, no), or None when the velocity is not observed.
    #[getter]
    fn observer_state<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyAny>>> {
        self.array(py, "observer_state")
    }

    /// `<Phi theta~, v>_T` along the run, shape (N,), or None without monitors.
    #[getter]
    fn h2_supply<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyAny>>> {
        self.array(py, "h2_supply")
    }

    /// `<-v, Phi theta~>_T` along the run, shape (N,), or None without monitors.
    #[getter]
    fn h1_supply<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyAny>>> {
        self.array(py, "h1_supply")
    }

    /// `||v||^2_T` along the run, shape (N,), or None without monitors.
    #[getter]
    fn v_norm2<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyAny>>> {
        self.array(py, "v_norm2")
    }

    /// The storage `v^T H(q) v / 2`, shape (N,), or None without monitors.
    #[getter]
    fn storage<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyAny>>> {
        self.array(py, "storage")
    }

    /// The smallest eigenvalue of the plant's `H(q(t))`, shape (N,), or None without monitors.
    #[getter]
    fn h_min_eig<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyAny>>> {
        self.array(py, "h_min_eig")
    }

    /// The Lyapunov function `V = v^T H v / 2 + theta~^T Gamma^-1 theta~ / 2`, shape (N,), or None
    /// when it is not known for this run. A cooperative run's is `V = sum_i s_i^T H_i s_i / 2 +
    /// s_o^T M_o s_o / 2 + sum a~^T Gamma^-1 a~ / 2` with the true arm and object inertias and
    /// parameters (Zribi & Ahmad 1991; None without a controller).
    #[getter]
    fn lyapunov<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyAny>>> {
        self.array(py, "lyapunov")
    }

    /// The names of the logged arrays, in order (``t`` first).
    #[getter]
    #[pyo3(name = "names")]
    fn py_names(&self) -> Vec<String> {
        self.names()
    }

    /// All arrays by name.
    ///
    /// Returns
    /// -------
    /// dict of str to numpy.ndarray
    fn arrays<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for name in self.names() {
            d.set_item(&name, self.required(py, &name)?)?;
        }
        Ok(d)
    }

    fn __getitem__<'py>(&self, py: Python<'py>, name: &str) -> PyResult<Bound<'py, PyAny>> {
        self.required(py, name)
    }

    fn __contains__(&self, name: &str) -> bool {
        self.series.iter().any(|s| s.name == name)
    }

    /// Number of logged instants N.
    fn __len__(&self) -> usize {
        self.series.first().map_or(0, |s| s.rows())
    }

    /// Tracking metrics: per joint (lists) ``rms_error``, ``peak_error``, ``rms_error_after``,
    /// ``peak_error_after`` (from ``options["after"]`` s on), ``rms_velocity_error``,
    /// ``settling_time`` (s, None when not settled), ``torque_rms``, ``torque_peak``,
    /// ``velocity_estimation_rms_after``, ``velocity_estimation_peak_after``; and
    /// ``parameter_error`` (``|theta^(T) - theta(T)|``), ``parameter_error_each``,
    /// ``parameter_error_relative`` where the true parameters are known, and the same in the
    /// identifiable (base) parameters, ``parameter_error_base`` (``|B (theta^(T) - theta(T))|``
    /// for an estimate in a URDF arm's standard parameters, ``B`` its base map in
    /// ``info["identifiable"]``; otherwise equal to ``parameter_error``) and
    /// ``parameter_error_base_relative``. None if not computed.
    ///
    /// A cooperative run (several arms carrying an object) has these instead (``after`` s: from
    /// ``output.metrics_after``): ``object_position_error_final``, ``_rms``, ``_max_after`` (m)
    /// and ``object_orientation_error_final``, ``_rms``, ``_max_after`` (rad) of the plant's
    /// object pose against the desired one; ``internal_force_error_rms``, ``_max_after`` (N) and
    /// ``internal_moment_error_rms``, ``_max_after`` (N m) of the internal wrench against its set
    /// point; ``grasp_residual_max``; ``torque_rms``, ``torque_peak`` per joint and
    /// ``arm_torque_rms``, ``arm_torque_peak`` per arm (``arms`` names them);
    /// ``parameter_error`` and ``parameter_error_relative`` over all estimates,
    /// ``arm_parameter_error``, ``arm_parameter_error_relative`` per arm,
    /// ``object_parameter_error``, ``object_parameter_error_relative``; ``estimate_norm_max``
    /// per law (the arms', then the object's); ``energy_drift``, ``energy_drift_relative`` of a
    /// zero-torque run (``controller.kind = "none"``).
    #[getter]
    fn metrics<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        json_to_py(py, self.meta().get("metrics").unwrap_or(&Json::Null))
    }

    /// The passivity and Lyapunov certificate, or None without monitors: ``beta1``, ``beta2``,
    /// ``alpha``, ``mu2``; the inequalities ``h1_passive``, ``h2_output_strictly_passive``,
    /// ``v_l2_bound``, ``lyapunov_nonincreasing`` (each a dict with ``statement``, ``applicable``,
    /// ``held``, ``worst_margin``, ``worst_at``, ``tolerance``, or None); ``text``: all of it as
    /// sentences. A cooperative run's certificate has ``lyapunov_balance`` (``V + D - X = V(0)``,
    /// ``D`` the dissipation integral, ``X`` the joint variant's extra term; ``E(t) = E(0)``
    /// without a controller), ``lyapunov_nonincreasing``, ``extra_term_integral`` (``X(T)``),
    /// ``beta1`` and ``beta2`` the parameter and kinetic parts of ``V(0)``, ``alpha`` the smallest
    /// eigenvalue of the arms' and the object's inertias, ``mu2`` the smallest gain ``K``, and
    /// ``assumptions_not_met``.
    #[getter]
    fn certificate<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        json_to_py(py, self.meta().get("certificate").unwrap_or(&Json::Null))
    }

    /// Facts about the run: name, joint and parameter names, true parameters, mode, period,
    /// substeps, integrator, controller, adaptation, velocity source, seed, status, step counts.
    #[getter]
    fn info<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        json_to_py(py, self.full_meta().get("info").unwrap_or(&Json::Null))
    }

    /// ``"completed"``, or ``"stopped"`` for a run that stopped early (see `stop_reason`).
    #[getter]
    fn status(&self) -> &'static str {
        match self.info_field("status") {
            Json::String(s) if s == "Completed" => "completed",
            Json::Null => "unknown",
            _ => "stopped",
        }
    }

    /// Why the run stopped early (``"diverged"``, ``"non-finite state"``, ...), or None.
    #[getter]
    fn stop_reason(&self) -> Option<String> {
        self.info_field("status").get("Stopped").and_then(|s| s.get("reason")).and_then(|r| r.as_str()).map(str::to_string)
    }

    /// When the run stopped early (s), or None.
    #[getter]
    fn stop_time(&self) -> Option<f64> {
        self.info_field("status").get("Stopped").and_then(|s| s.get("t")).and_then(|r| r.as_f64())
    }

    /// The scenario's name.
    #[getter]
    fn name(&self) -> String {
        self.info_field("name").as_str().unwrap_or_default().to_string()
    }

    /// Joint names.
    #[getter]
    fn joint_names(&self) -> Vec<String> {
        strings(self.info_field("joint_names"))
    }

    /// Parameter names of the controller's parameterisation.
    #[getter]
    fn parameter_names(&self) -> Vec<String> {
        strings(self.info_field("parameter_names"))
    }

    /// The base-parameter set the controller's model is parameterised by (``theta_hat`` and
    /// ``theta_true`` are base parameters with these `names`, made from the standard ones by
    /// `map`), or None for a model in standard parameters. It is the set
    /// ``scenario.robot().base_parameters()`` gives (the same columns, names and map); its
    /// `values` are the controller model's (the default ``theta_hat[0]``). Saved with the run.
    #[getter]
    fn base_parameters(&self) -> Option<crate::base::BaseParameters> {
        let b = self.info_field("base_parameters");
        let independent: Vec<usize> = b.get("independent")?.as_array()?.iter().map(|x| x.as_u64().map(|k| k as usize)).collect::<Option<_>>()?;
        let rows: Vec<Vec<f64>> = b.get("map")?.as_array()?.iter().map(|r| r.as_array().map(|r| r.iter().map(|x| x.as_f64().unwrap_or(f64::NAN)).collect())).collect::<Option<_>>()?;
        let p = rows.first().map_or(0, Vec::len);
        if rows.len() != independent.len() || rows.iter().any(|r| r.len() != p) {
            return None;
        }
        let map = nalgebra::DMatrix::from_fn(rows.len(), p, |i, j| rows[i][j]);
        let values = b.get("values")?.as_array()?.iter().map(|x| x.as_f64().unwrap_or(f64::NAN)).collect();
        let names = strings(b.get("names")?);
        Some(crate::base::BaseParameters::new(adaptarm_dynamics::base_parameters::BaseParameters { independent: Arc::new(independent), map: Arc::new(map), values, names: Arc::new(names) }, p))
    }

    /// True parameters at the start in the controller's parameterisation, or None.
    #[getter]
    fn theta_true<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<f64>>> {
        self.info_field("theta_true").as_array().map(|a| PyArray1::from_vec(py, a.iter().map(|x| x.as_f64().unwrap_or(f64::NAN)).collect()))
    }

    /// The scenario the run came from, as TOML text (None if unknown).
    #[getter]
    fn scenario_toml(&self) -> PyResult<Option<String>> {
        Ok(self.scenario_text()?.map(str::to_string))
    }

    /// Saves the run as NumPy ``.npz`` (one ``.npy`` per array, ``metadata`` with info, metrics and
    /// certificate as JSON bytes, ``scenario`` with the scenario's TOML text); read it back with
    /// `adaptarm.load_run` or ``numpy.load``. Parent directories are created.
    ///
    /// Parameters
    /// ----------
    /// path : str or os.PathLike
    #[pyo3(signature = (path))]
    fn save(&self, py: Python<'_>, path: PathBuf) -> PyResult<()> {
        let bytes = self.npz_bytes()?;
        py.detach(|| -> std::io::Result<()> {
            if let Some(dir) = path.parent() {
                if !dir.as_os_str().is_empty() {
                    std::fs::create_dir_all(dir)?;
                }
            }
            std::fs::write(&path, &bytes)
        })
        .map_err(PyErr::from)
    }

    fn __repr__(&self) -> String {
        let field = |k: &str| self.info_field(k).as_str().unwrap_or("?").to_string();
        format!(
            "Run(name={}, status={}, rows={}, controller={}, adaptation={})",
            quoted(&self.name()),
            quoted(self.status()),
            self.__len__(),
            quoted(&field("controller")),
            quoted(&field("adaptation"))
        )
    }
}

/// `s` as a Python string literal in single quotes.
fn quoted(s: &str) -> String {
    format!("'{}'", s.replace('\\', "\\\\").replace('\'', "\\'"))
}

fn strings(v: &Json) -> Vec<String> {
    v.as_array().map(|a| a.iter().filter_map(|x| x.as_str().map(str::to_string)).collect()).unwrap_or_default()
}

// ---------------------------------------------------------------------------------------------
// functions

/// Reads and validates the scenario file at `path` (TOML); relative paths inside it resolve
/// against its directory.
///
/// Parameters
/// ----------
/// path : str or os.PathLike
///
/// Returns
/// -------
/// Scenario
///
/// Raises
/// ------
/// OSError
///     The file cannot be read (FileNotFoundError, ...).
/// ScenarioError
///     Not TOML, or a scenario with mistakes (every one listed, with its field path).
///
/// Examples
/// --------
/// >>> s = adaptarm.load_scenario("scenarios/kco89.toml")  # doctest: +SKIP
#[pyfunction]
#[pyo3(signature = (path))]
pub fn load_scenario(py: Python<'_>, path: PathBuf) -> PyResult<Scenario> {
    let text = std::fs::read_to_string(&path).map_err(PyErr::from)?;
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let dir = std::path::absolute(&dir).unwrap_or(dir);
    let inner = guarded("load_scenario", || CoreScenario::from_toml_str(&text, &dir))?.map_err(|e| {
        let e = match e {
            SimError::Parse { reason, .. } => SimError::Parse { path: path.display().to_string(), reason },
            other => other,
        };
        sim_err(py, e, None)
    })?;
    Ok(Scenario { inner: Arc::new(inner) })
}

/// The text of a scenario file that ships with the package (see `builtin_scenarios`).
///
/// Parameters
/// ----------
/// name : str
///     E.g. ``"kco89"``.
///
/// Returns
/// -------
/// str
///
/// Raises
/// ------
/// KeyError
///     An unknown name.
#[pyfunction]
#[pyo3(signature = (name))]
pub fn builtin_scenario_text(name: &str) -> PyResult<String> {
    BUILTIN_SCENARIOS
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, t)| t.to_string())
        .ok_or_else(|| PyKeyError::new_err(format!("no built-in scenario '{name}'; there are: {}", builtin_scenarios().join(", "))))
}

/// The names of the scenario files that ship with the package.
///
/// Returns
/// -------
/// list of str
///
/// Examples
/// --------
/// >>> adaptarm._core.builtin_scenarios()
/// ['kco89', 'pt01', 'pt01_passivity']
#[pyfunction]
pub fn builtin_scenarios() -> Vec<String> {
    BUILTIN_SCENARIOS.iter().map(|(n, _)| n.to_string()).collect()
}

/// Runs one scenario to its end in the Rust engine, with the GIL released, and returns the run.
///
/// Nothing is written to disk (`Run.save` does that).
///
/// Parameters
/// ----------
/// scenario : Scenario, dict or path
/// progress : callable, optional
///     Called as ``progress(fraction)`` (control steps done over the run's total, 0 to 1) from the
///     calling thread about ten times a second while the run goes on, and once with ``1.0`` when it
///     has completed.
///
/// Ctrl-C, or an exception raised by ``progress``, stops the run at its next control step and is
/// raised with ``err.run``, the run logged up to then (an exception from the final ``1.0``
/// report carries the completed run). This holds for every run with a
/// ``progress`` callback, every run of more than 20,000 control steps (shorter ones take a few
/// milliseconds to a few tenths of a second and are not worth a watcher thread) and every run
/// with ``plant.engine = "mujoco"`` (MuJoCo's plant is built here, as an
/// ``adaptarm.mujoco_plant.MujocoArm``, and stepped from the engine; a failed MuJoCo step raises
/// ``SimulationError`` of kind ``"plant_failed"`` with the partial run).
///
/// Returns
/// -------
/// Run
///
/// Raises
/// ------
/// SimulationError
///     The run diverged, produced NaN or the dynamics failed; ``err.run`` holds everything logged
///     up to then, ``err.t`` the time.
/// KeyboardInterrupt
///     Ctrl-C during a watched run (see above); ``err.run`` holds everything logged up to then.
/// ScenarioError, OptionError
///     A scenario that cannot be built.
///
/// Examples
/// --------
/// >>> run = adaptarm.simulate(adaptarm.scenarios.load("kco89"))
/// >>> round(float(run.theta_hat[-1, 0]), 2)
/// 0.15
/// >>> seen = []
/// >>> run = adaptarm.simulate(adaptarm.scenarios.load("kco89"), progress=seen.append)
/// >>> seen[-1]
/// 1.0
#[pyfunction]
#[pyo3(signature = (scenario, *, progress = None))]
pub fn simulate(py: Python<'_>, scenario: &Bound<'_, PyAny>, progress: Option<Py<PyAny>>) -> PyResult<Run> {
    // several arms carrying an object ([[arms]]): the cooperative engine
    if let Some(run) = crate::cooperative::simulate_cooperative(py, scenario)? {
        return Ok(run);
    }
    let s = Scenario::from_any(py, scenario)?;
    let text = guarded("simulate", || s.to_toml_string())?;
    let mut prepared = Some(mujoco_plant::prepare(py, &s)?);
    // a MuJoCo run calls Python every step: on this (main) thread Ctrl-C would surface inside a
    // step as a plant failure; on a watched worker thread it cancels the run like any other
    let outside = matches!(prepared, Some(Some(_)));
    let watched = outside || progress.is_some() || s.duration / s.sampling.period > WATCHED_STEPS;
    let result = if watched {
        // the run goes on a worker thread; this (main) thread, the one Python delivers signals
        // to, wakes on the result at once or every 100 ms to check for Ctrl-C and to report
        let counter = Arc::new(RunProgress::new());
        let mut failed: Option<PyErr> = None;
        let out = py.detach(|| {
            let (tx, rx) = mpsc::channel();
            std::thread::scope(|scope| {
                {
                    let (s, counter, plant) = (&s, counter.clone(), prepared.take().flatten());
                    scope.spawn(move || {
                        let _ = tx.send(catch_unwind(AssertUnwindSafe(|| mujoco_plant::run(s, plant, Some(counter)))));
                    });
                }
                let mut reported = -1.0;
                loop {
                    match rx.recv_timeout(Duration::from_millis(100)) {
                        Ok(out) => return out,
                        Err(mpsc::RecvTimeoutError::Disconnected) => {
                            return Err(Box::new("the run thread ended without a result") as Box<dyn std::any::Any + Send>)
                        }
                        Err(mpsc::RecvTimeoutError::Timeout) => {
                            if failed.is_some() {
                                continue;
                            }
                            let f = counter.fraction();
                            let r = Python::attach(|py| -> PyResult<()> {
                                py.check_signals()?;
                                if let Some(cb) = &progress {
                                    if f != reported {
                                        cb.call1(py, (f,))?;
                                    }
                                }
                                Ok(())
                            });
                            reported = f;
                            if let Err(e) = r {
                                // stop the run at its next step; its partial run goes with `e`
                                counter.cancel();
                                failed = Some(e);
                            }
                        }
                    }
                }
            })
        });
        if failed.is_none() && matches!(out, Ok(Ok(_))) {
            if let Some(cb) = &progress {
                // the final report: an exception from it goes out with the completed run
                if let Err(e) = cb.call1(py, (1.0,)) {
                    failed = Some(e);
                }
            }
        }
        if let Some(e) = failed {
            // the run as it ended: cut short by the cancel, or, when it ended before the cancel
            // reached it (or before the final report raised), completed or stopped on its own
            let run: Option<Bound<'_, PyAny>> = match out {
                Ok(Ok(run)) => Bound::new(py, Run::from_core(run, Some(text))).ok().map(Bound::into_any),
                Ok(Err(err)) => sim_err(py, err, Some(&text)).value(py).getattr("run").ok(),
                Err(_) => None,
            };
            if let Some(r) = run {
                let _ = e.value(py).setattr("run", r);
            }
            return Err(e);
        }
        out
    } else {
        let plant = prepared.take().flatten();
        py.detach(|| catch_unwind(AssertUnwindSafe(|| mujoco_plant::run(&s, plant, None))))
    };
    match result {
        Ok(Ok(run)) => Ok(Run::from_core(run, Some(text))),
        Ok(Err(e)) => Err(sim_err(py, e, Some(&text))),
        Err(p) => Err(internal_error("simulate", p)),
    }
}

/// Runs longer than this many control steps are run on a watched worker thread (Ctrl-C stops
/// them) even without a progress callback.
const WATCHED_STEPS: f64 = 20_000.0;

type Outcome = Option<std::thread::Result<Result<CoreRun, SimError>>>;

/// A batch's run in the form a [`Run`] holds it, made on the batch's threads.
type Made = Option<std::thread::Result<Result<Run, SimError>>>;

/// Runs many scenarios over all cores in the Rust engine (rayon), with the GIL released; results
/// in input order, each the same run `simulate` gives (bit for bit). Runs of one structure (the
/// KCO89 case with different numbers: gains, estimates, true parameters, initial states) are
/// stepped together in SIMD lanes (AVX-512 or AVX2, chosen at run time); ``run.info["lanes"]``
/// is the width of the lane group a run was stepped in (1: alone).
///
/// Parameters
/// ----------
/// scenarios : iterable of Scenario (or dicts or paths)
/// progress : callable, optional
///     Called as ``progress(done, total)`` from the calling thread about ten times a second while
///     the batch runs, and once at the end with ``done == total``.
/// errors : {"raise", "return"}, optional
///     ``"raise"`` (default): the first failed run (in input order) raises its `SimulationError`
///     (with ``index``); ``"return"``: failed runs appear in the list as their exception objects.
///
/// Returns
/// -------
/// list of Run
///
/// Raises
/// ------
/// SimulationError, ScenarioError
/// AdaptarmError
///     For a run whose own code panicked (a bug in adaptarm, "internal error ... please report
///     it"); as for a failed run, ``errors="return"`` puts it in the list instead, and the batch's
///     other runs keep their results (the runs that shared a lane job with it run again alone).
/// KeyboardInterrupt
///     On Ctrl-C: runs not yet started are skipped, runs under way stop. The exception's ``runs``
///     holds what was done, in input order as for ``errors="return"``: a `Run` for each completed
///     run, a `SimulationError` (kind ``"cancelled"``, with the partial run) for each stopped one,
///     and ``None`` for each never started. An exception raised by ``progress`` carries the same
///     ``runs``.
///
/// Examples
/// --------
/// >>> s = adaptarm.scenarios.load("kco89")
/// >>> runs = adaptarm.simulate_batch(s.sweep("adaptation.gamma", [0.1, 0.2]))
/// >>> [r.status for r in runs]
/// ['completed', 'completed']
#[pyfunction]
#[pyo3(signature = (scenarios, *, progress = None, errors = "raise"))]
pub fn simulate_batch(py: Python<'_>, scenarios: &Bound<'_, PyAny>, progress: Option<Py<PyAny>>, errors: &str) -> PyResult<Vec<Py<PyAny>>> {
    if errors != "raise" && errors != "return" {
        return Err(to_py_err(py, CoreError::BadOption { name: "errors".into(), value: format!("{errors:?}"), allowed: "\"raise\" or \"return\"".into() }));
    }
    // the scenarios read in order with the interpreter's lock held (dicts and paths read here);
    // a Scenario's is shared, not copied (the copies, made over the batch's cores, and their
    // frees when the runs were dropped were about a twentieth of a batch of short Panda runs)
    let mut list: Vec<Arc<CoreScenario>> = Vec::with_capacity(scenarios.len().unwrap_or(0));
    for item in scenarios.try_iter()? {
        list.push(Scenario::from_any(py, &item?)?);
    }
    // MuJoCo plants are made here, with the GIL held; each run takes its own
    let plants: Vec<Mutex<Option<mujoco_plant::MujocoHandles>>> = list.iter().map(|s| mujoco_plant::prepare(py, s).map(Mutex::new)).collect::<PyResult<_>>()?;
    let total = list.len();
    let done = AtomicUsize::new(0);
    let cancel = AtomicBool::new(false);
    let (tx, rx) = mpsc::channel::<Vec<Made>>();
    let mut interrupted: Option<PyErr> = None;
    let mut reported = usize::MAX;
    let outcomes: Vec<Made> = py.detach(|| {
        let rx = rx;
        // the batch as a task of rayon's pool, this thread polling for Ctrl-C and progress until
        // it ends: a worker takes the task and shares the batch's work with the others (a thread
        // of its own per batch sat waiting, and each new one started with fresh memory)
        rayon::in_place_scope(|scope| {
            let (list, plants) = (&list, &plants);
            let (done, cancel) = (&done, &cancel);
            scope.spawn(move |_| {
                // each run's Python-side form (its arrays moved, its scenario kept) made here,
                // over the batch's cores, not one after another under the GIL (for a batch of
                // short runs that was about half its time)
                use rayon::prelude::*;
                // (its scenario's `Arc` is given to it after the batch, `outcome_object`)
                let make = |o: Outcome| -> Made {
                    match o {
                        Some(Ok(Ok(run))) => Some(catch_unwind(AssertUnwindSafe(|| Ok(Run::from_core(run, None))))),
                        Some(Ok(Err(e))) => Some(Ok(Err(e))),
                        Some(Err(p)) => Some(Err(p)),
                        None => None,
                    }
                };
                let outside = plants.iter().any(|p| p.lock().map_or(false, |p| p.is_some()));
                let made: Vec<Made> = if outside {
                    // a batch with a MuJoCo plant: every run on its own (an outside plant steps
                    // itself, so it cannot share lanes)
                    let out: Vec<Outcome> = run_many(total, |i| {
                        if cancel.load(Ordering::Relaxed) {
                            return None;
                        }
                        let plant = plants[i].lock().ok().and_then(|mut p| p.take());
                        let r = catch_unwind(AssertUnwindSafe(|| mujoco_plant::run(&list[i], plant, None)));
                        done.fetch_add(1, Ordering::Relaxed);
                        Some(r)
                    });
                    out.into_par_iter().map(make).collect()
                } else {
                    // runs of one structure share SIMD lanes (RunInfo.lanes says which did); each
                    // result made into its Python-side form by the thread that ran it
                    let opts = BatchOptions { done: Some(done), cancel: Some(cancel), ..BatchOptions::default() };
                    match catch_unwind(AssertUnwindSafe(|| run_batch_map(list, &opts, |_, r| make(Some(Ok(r)))))) {
                        Ok((made, _)) => made.into_iter().map(Option::flatten).collect(),
                        Err(p) => {
                            let mut v: Vec<Made> = (0..total).map(|_| None).collect();
                            if let Some(first) = v.first_mut() {
                                *first = Some(Err(p));
                            }
                            v
                        }
                    }
                };
                let _ = tx.send(made);
            });
            loop {
                match rx.recv_timeout(Duration::from_millis(100)) {
                    Ok(out) => return out,
                    Err(mpsc::RecvTimeoutError::Disconnected) => return Vec::new(),
                    Err(mpsc::RecvTimeoutError::Timeout) => {
                        if interrupted.is_some() {
                            continue;
                        }
                        let d = done.load(Ordering::Relaxed);
                        let r = Python::attach(|py| -> PyResult<()> {
                            py.check_signals()?;
                            if let Some(cb) = &progress {
                                if d != reported {
                                    cb.call1(py, (d, total))?;
                                }
                            }
                            Ok(())
                        });
                        reported = d;
                        if let Err(e) = r {
                            cancel.store(true, Ordering::Relaxed);
                            interrupted = Some(e);
                        }
                    }
                }
            }
        })
    });
    if interrupted.is_none() && outcomes.len() == total && reported != total {
        if let Some(cb) = &progress {
            // the final report: an exception from it goes out with every run, as below
            if let Err(e) = cb.call1(py, (total, total)) {
                interrupted = Some(e);
            }
        }
    }
    if let Some(e) = interrupted {
        // Ctrl-C or a raising callback: every run that finished (or stopped) goes with the
        // exception, so nothing already computed is lost
        let _ = e.value(py).setattr("runs", as_returned(py, outcomes, list));
        return Err(e);
    }
    if outcomes.len() != total {
        return Err(AdaptarmError::new_err("internal error in simulate_batch: the batch thread ended without results"));
    }
    let mut out = Vec::with_capacity(total);
    for (i, (o, s)) in outcomes.into_iter().zip(list).enumerate() {
        match outcome_object(py, i, o, s)? {
            Some((err, true)) if errors == "raise" => return Err(PyErr::from_value(err.into_bound(py))),
            Some((obj, _)) => out.push(obj),
            None => return Err(AdaptarmError::new_err("internal error in simulate_batch: a run was skipped")),
        }
    }
    Ok(out)
}

/// Run `i` of a batch as `simulate_batch` hands it out: its `Run` (keeping `scenario`, shared),
/// or its `SimulationError` (with `index` and the partial run; `true` beside it), or `None` for a
/// run never started; a panic (or a failed conversion) as the error.
fn outcome_object(py: Python<'_>, i: usize, o: Made, scenario: Arc<CoreScenario>) -> PyResult<Option<(Py<PyAny>, bool)>> {
    match o {
        Some(Ok(Ok(mut run))) => {
            run.keep_scenario(scenario);
            Ok(Some((Bound::new(py, run)?.into_any().unbind(), false)))
        }
        Some(Ok(Err(e))) => {
            // (a scenario that cannot be written as TOML, which cannot happen for a validated
            // one, leaves the error without its text rather than the batch without its results)
            let text = guarded("simulate_batch", || scenario.to_toml_string()).ok();
            let err = sim_err(py, e, text.as_deref());
            let _ = err.value(py).setattr("index", i);
            Ok(Some((err.value(py).clone().into_any().unbind(), true)))
        }
        Some(Err(p)) => Err(internal_error("simulate_batch", p)),
        None => Ok(None),
    }
}

/// A batch's outcomes as `simulate_batch(errors="return")` lists them, for the exception that
/// stopped the batch: a `Run` for each completed run, its `SimulationError` (with `index` and the
/// partial run) for each that stopped (a run cancelled mid-way stops as "cancelled"), and `None`
/// for each that never started.
fn as_returned(py: Python<'_>, outcomes: Vec<Made>, scenarios: Vec<Arc<CoreScenario>>) -> Vec<Option<Py<PyAny>>> {
    outcomes
        .into_iter()
        .zip(scenarios)
        .enumerate()
        .map(|(i, (o, s))| match outcome_object(py, i, o, s) {
            Ok(x) => x.map(|(obj, _)| obj),
            // a panicked run: its error in its place
            Err(e) => Some(e.value(py).clone().into_any().unbind()),
        })
        .collect()
}

/// Reads a run saved by `Run.save` (or `adaptarm run`).
///
/// Parameters
/// ----------
/// path : str or os.PathLike
///
/// Returns
/// -------
/// Run
///
/// Raises
/// ------
/// OSError
///     The file cannot be read.
/// ValueError
///     Not a run file written by adaptarm.
#[pyfunction]
#[pyo3(signature = (path))]
pub fn load_run(py: Python<'_>, path: PathBuf) -> PyResult<Run> {
    let bytes = std::fs::read(&path).map_err(PyErr::from)?;
    let what = path.display().to_string();
    let arrays = py.detach(|| guarded("load_run", || read_npz(&bytes)))?.map_err(|e| PyValueError::new_err(format!("'{what}': {e}")))?;
    let mut series = Vec::new();
    let mut meta = None;
    let mut scenario = None;
    let mut row_shapes = Vec::new();
    for a in arrays {
        match a.name.as_str() {
            "metadata" => meta = Some(serde_json::from_slice::<Json>(&a.data).map_err(|e| PyValueError::new_err(format!("'{what}': metadata is not JSON: {e}")))?),
            "scenario" => scenario = Some(String::from_utf8_lossy(&a.data).to_string()),
            _ => {
                if a.descr != "<f8" || a.shape.is_empty() || a.shape.len() > 3 {
                    return Err(PyValueError::new_err(format!("'{what}': array '{}' is {} with shape {:?}; expected float64 of 1, 2 or 3 dimensions", a.name, a.descr, a.shape)));
                }
                let data = a.to_f64();
                let (scalar, width) = if a.shape.len() == 1 { (true, 1) } else { (false, a.shape[1..].iter().product()) };
                if data.len() != a.shape.iter().product::<usize>() {
                    return Err(PyValueError::new_err(format!("'{what}': array '{}' is truncated", a.name)));
                }
                if a.shape.len() == 3 {
                    row_shapes.push((a.name.clone(), a.shape[1..].to_vec()));
                }
                series.push(Series { name: a.name, width, scalar, data });
            }
        }
    }
    let mut meta = meta.ok_or_else(|| PyValueError::new_err(format!("'{what}' has no metadata; not a run written by adaptarm")))?;
    if meta.get("format").and_then(|f| f.as_str()) != Some("adaptarm-run") {
        return Err(PyValueError::new_err(format!("'{what}': metadata format is not 'adaptarm-run'")));
    }
    // the file's own row shapes (a 3-D array) are the run's, whatever the metadata says
    if !row_shapes.is_empty() {
        if let Some(info) = meta.get_mut("info").and_then(|i| i.as_object_mut()) {
            let shapes = info.entry("array_shapes").or_insert_with(|| Json::Object(Default::default()));
            if let Some(map) = shapes.as_object_mut() {
                for (name, shape) in row_shapes {
                    map.insert(name, serde_json::json!(shape));
                }
            }
        }
    }
    Ok(Run::from_saved(series, meta, scenario))
}

/// Adds the simulator's classes, functions and exceptions to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add_class::<Scenario>()?;
    m.add_class::<Run>()?;
    m.add_class::<Mistake>()?;
    m.add_class::<Advice>()?;
    m.add("ScenarioError", py.get_type::<ScenarioError>())?;
    m.add("SimulationError", py.get_type::<SimulationError>())?;
    m.add_function(wrap_pyfunction!(load_scenario, m)?)?;
    m.add_function(wrap_pyfunction!(builtin_scenario_text, m)?)?;
    m.add_function(wrap_pyfunction!(builtin_scenarios, m)?)?;
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    m.add_function(wrap_pyfunction!(simulate_batch, m)?)?;
    m.add_function(wrap_pyfunction!(load_run, m)?)?;
    Ok(())
}
