//! `CooperativePlant`: the closed chain of several arms holding one rigid object (Zribi & Ahmad
//! 1991's system, `adaptarm_sim::cooperative`), for checks of its dynamics against other
//! software (Pinocchio's `constraintDynamics`) and for a loop of one's own: the consistent state
//! of given joints, and the accelerations and grasp wrenches at a state and torque.

use std::sync::Mutex;

use adaptarm_control::cooperative::{Pose, TaskSpace};
use adaptarm_sim::cooperative::{holding_configuration, za91_coop, PlantArm};
use std::path::{Path, PathBuf};

use adaptarm_sim::cooperative_scenario::{field_path, get_field};
use adaptarm_sim::{cooperative_registry, is_cooperative, CooperativePlantParts, CooperativeScenario as CoreCooperative, Plant, SimError, StepError};
use pyo3::types::{PyDict, PyMapping};
use nalgebra::Vector3;
use numpy::PyArray1;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;

use crate::convert::{array_out, vector, vector_out};
use crate::errors::{control_err, to_py_err};
use crate::sim::{sim_err, table_from_mapping, table_to_py, to_toml, toml_to_py, Run};

fn step_err(py: Python<'_>, e: StepError) -> PyErr {
    match e {
        StepError::Dynamics(d) => to_py_err(py, d),
        StepError::Control(c) => control_err(py, c),
        other => PyRuntimeError::new_err(other.to_string()),
    }
}

/// N arms rigidly holding one rigid object: a closed chain with the grasp wrenches as Lagrange
/// multipliers (Baumgarte-stabilised grasps). Made by :func:`za91_coop_plant` or
/// :func:`cooperative_plant`.
///
/// The state is ``x = [q (all arms), object pose, qd (all arms), object twist]``: the pose is
/// ``x, y, angle`` (planar) or position and quaternion ``w, x, y, z``; the twist ``[v; w]`` is the
/// velocity of the object frame's origin and the angular velocity, world axes. Wrenches are
/// ``[force; moment]`` (planar ``f_x, f_y, m_z``) that arm ``i`` applies to the object at its grasp
/// point, world axes.
#[pyclass(module = "adaptarm")]
pub struct CooperativePlant {
    inner: Mutex<adaptarm_sim::CooperativePlant>,
    arms: Vec<PlantArm>,
    seeds: Vec<Vec<f64>>,
    space: TaskSpace,
}

impl CooperativePlant {
    fn lock(&self) -> std::sync::MutexGuard<'_, adaptarm_sim::CooperativePlant> {
        self.inner.lock().unwrap_or_else(|p| p.into_inner())
    }
}

#[pymethods]
impl CooperativePlant {
    /// Number of joints of all arms.
    #[getter]
    fn dof(&self) -> usize {
        self.lock().nq()
    }

    /// Length of the state ``x``.
    #[getter]
    fn state_dim(&self) -> usize {
        self.lock().state_dim()
    }

    /// ``"planar"`` or ``"spatial"``.
    #[getter]
    fn space(&self) -> &'static str {
        self.space.name()
    }

    /// The joints' names, ``arm/joint``.
    #[getter]
    fn joint_names(&self) -> Vec<String> {
        self.lock().joint_names()
    }

    /// The object's true parameters (planar ``[m, mc_x, mc_y, I_zz]``, about the object frame).
    #[getter]
    fn object_parameters<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vector_out(py, self.lock().object().1.to_vec())
    }

    /// The joint positions and velocities that hold the object at ``pose`` moving at ``twist``
    /// (inverse kinematics of every grasp from the case's seeds).
    ///
    /// Parameters
    /// ----------
    /// pose : array_like
    ///     Planar ``(x, y, angle)``; spatial ``(x, y, z, q_w, q_x, q_y, q_z)``.
    /// twist : array_like
    ///     Planar ``(v_x, v_y, w_z)``; spatial ``(v, w)``, world axes.
    ///
    /// Returns
    /// -------
    /// (numpy.ndarray, numpy.ndarray)
    ///     ``q`` and ``qd``.
    fn holding_configuration<'py>(&self, py: Python<'py>, pose: &Bound<'py, PyAny>, twist: &Bound<'py, PyAny>) -> PyResult<(Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>)> {
        let m = self.space.dim();
        let pose = match self.space {
            TaskSpace::Planar => {
                let p = vector("pose", pose, 3)?;
                Pose::planar(p[0], p[1], p[2])
            }
            TaskSpace::Spatial => {
                let p = vector("pose", pose, 7)?;
                let norm = (p[3] * p[3] + p[4] * p[4] + p[5] * p[5] + p[6] * p[6]).sqrt();
                if !(norm > 0.0) {
                    return Err(PyValueError::new_err("pose: the quaternion (w, x, y, z) must not be zero"));
                }
                let qn = [p[3] / norm, p[4] / norm, p[5] / norm, p[6] / norm];
                Pose::new(adaptarm_control::cooperative::pose::rotation_from_quaternion(&qn), Vector3::new(p[0], p[1], p[2]))
            }
        };
        let nu = vector("twist", twist, m)?;
        let (q, qd) = holding_configuration(self.space, &self.arms, &pose, &nu, &self.seeds).map_err(|e| sim_err(py, e, None))?;
        Ok((vector_out(py, q), vector_out(py, qd)))
    }

    /// The state of joint positions ``q`` and velocities ``qd`` that hold the object (the object
    /// where arm 1's grasp puts it).
    fn consistent_state<'py>(&self, py: Python<'py>, q: &Bound<'py, PyAny>, qd: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let mut plant = self.lock();
        let n = plant.nq();
        let (q, qd) = (vector("q", q, n)?, vector("qd", qd, n)?);
        let mut x = vec![0.0; plant.state_dim()];
        plant.consistent_state(&q, &qd, &mut x).map_err(|e| sim_err(py, e, None))?;
        Ok(vector_out(py, x))
    }

    /// The closed chain's accelerations and grasp wrenches at state ``x`` under joint torques ``tau``.
    ///
    /// Returns
    /// -------
    /// (numpy.ndarray, numpy.ndarray, numpy.ndarray)
    ///     ``qdd`` (all joints), the object's ``nu'`` (``d/dt [v; w]``, world axes) and the grasp
    ///     wrenches, shape ``(arms, m)``: row ``i`` is arm ``i``'s wrench on the object (``m`` = 3,
    ///     ``(fx, fy, mz)``, in the plane; 6, ``(f, n)``, in space), as a run's ``grasp_wrench``
    ///     rows are.
    #[pyo3(signature = (x, tau, t = 0.0))]
    fn forward_dynamics<'py>(&self, py: Python<'py>, x: &Bound<'py, PyAny>, tau: &Bound<'py, PyAny>, t: f64) -> PyResult<(Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>, Bound<'py, PyAny>)> {
        let mut plant = self.lock();
        let (n, m, na) = (plant.nq(), plant.space().dim(), plant.arms());
        let x = vector("x", x, plant.state_dim())?;
        let tau = vector("tau", tau, n)?;
        let (mut qdd, mut nu_dot, mut f) = (vec![0.0; n], vec![0.0; m], vec![0.0; na * m]);
        plant.forward_dynamics(t, &x, &tau, &mut qdd, &mut nu_dot, &mut f).map_err(|e| step_err(py, e))?;
        Ok((vector_out(py, qdd), vector_out(py, nu_dot), array_out(py, &[na, m], f)?))
    }

    /// The largest grasp residual (m and rad) at state ``x``.
    fn grasp_residual(&self, x: &Bound<'_, PyAny>) -> PyResult<f64> {
        let mut plant = self.lock();
        let x = vector("x", x, plant.state_dim())?;
        Ok(plant.constraint_residual(&x).unwrap_or(f64::NAN))
    }

    /// The total energy (arms and object, J) at state ``x``.
    fn energy(&self, x: &Bound<'_, PyAny>) -> PyResult<f64> {
        let mut plant = self.lock();
        let x = vector("x", x, plant.state_dim())?;
        Ok(plant.energy(&x).unwrap_or(f64::NAN))
    }

    fn __repr__(&self) -> String {
        format!("CooperativePlant({} arms, {}, {} joints)", self.arms.len(), self.space.name(), self.lock().nq())
    }
}

/// The plant of the reference case ZA91-coop (SPEC.md section 3): two planar 3-link arms of
/// uniform rods in the vertical x-y plane (gravity -9.81 along y), bases at (0, 0) and (1.2, 0) m,
/// links 0.45, 0.40, 0.15 m, masses 2.0, 1.5, 0.5 kg (arm 2: 2.2, 1.3, 0.6 kg), holding the ends of
/// a 0.4 m, 1.5 kg bar with their tips (arm 1's last link along the bar, arm 2's against it).
///
/// Parameters
/// ----------
/// baumgarte : float
///     The grasps' Baumgarte rate ``alpha`` (1/s).
///
/// Returns
/// -------
/// CooperativePlant
#[pyfunction]
#[pyo3(signature = (baumgarte = 20.0))]
fn za91_coop_plant(py: Python<'_>, baumgarte: f64) -> PyResult<CooperativePlant> {
    let (arms, bar, _, seeds) = za91_coop().map_err(|e| sim_err(py, e, None))?;
    let plant = adaptarm_sim::CooperativePlant::new(CooperativePlantParts {
        space: TaskSpace::Planar,
        arms: arms.clone(),
        object_parameters: bar,
        gravity: Vector3::new(0.0, -9.81, 0.0),
        baumgarte,
        load_shares: vec![1.0; arms.len()],
        moment_scale: 0.2,
        disturbance: None,
    })
    .map_err(|e| sim_err(py, e, None))?;
    Ok(CooperativePlant { inner: Mutex::new(plant), arms, seeds, space: TaskSpace::Planar })
}

/// A cooperative scenario (several arms carrying one object: `[[arms]]`, `[object]`), read and
/// validated, every default filled in. `adaptarm.simulate` runs it; `with_values` changes fields
/// as ``adaptarm run FILE --set PATH=VALUE`` does, a field of an arm by the arm's name or index:
/// ``arms.arm1.kd``, ``arms.0.kd`` or ``arms[0].kd``.
///
/// Examples
/// --------
/// >>> from adaptarm.reproduce import zribi1991
/// >>> s = adaptarm.CooperativeScenario.from_file(zribi1991.SCENARIO_FILE)
/// >>> s.arm_names, s.get("arms.arm1.kd"), s.get("load.squeeze")
/// (['arm1', 'arm2'], 8.0, 5.0)
/// >>> s.with_values({"arms.arm2.kd": 12.0}).get("arms[1].kd")
/// 12.0
#[pyclass(module = "adaptarm", frozen)]
pub struct CooperativeScenario {
    pub(crate) inner: CoreCooperative,
}

#[pymethods]
impl CooperativeScenario {
    /// Reads and validates a cooperative scenario file.
    ///
    /// Parameters
    /// ----------
    /// path : str or os.PathLike
    ///
    /// Returns
    /// -------
    /// CooperativeScenario
    ///
    /// Raises
    /// ------
    /// ScenarioError
    ///     Every mistake, each with its field path.
    #[staticmethod]
    fn from_file(py: Python<'_>, path: PathBuf) -> PyResult<CooperativeScenario> {
        let inner = CoreCooperative::from_file(&path).map_err(|e| sim_err(py, e, None))?;
        Ok(CooperativeScenario { inner })
    }

    /// Reads and validates a cooperative scenario from TOML text.
    ///
    /// Parameters
    /// ----------
    /// text : str
    /// base_dir : str or os.PathLike, optional
    ///     The directory relative paths (URDFs) resolve against; default the current directory.
    ///
    /// Returns
    /// -------
    /// CooperativeScenario
    #[staticmethod]
    #[pyo3(signature = (text, *, base_dir = None))]
    fn from_toml(py: Python<'_>, text: &str, base_dir: Option<PathBuf>) -> PyResult<CooperativeScenario> {
        let dir = base_dir.unwrap_or_else(|| std::env::current_dir().unwrap_or_else(|_| PathBuf::from(".")));
        let inner = CoreCooperative::from_toml_str(text, &dir).map_err(|e| sim_err(py, e, None))?;
        Ok(CooperativeScenario { inner })
    }

    /// Reads and validates a cooperative scenario from a dict of the file's structure.
    ///
    /// Parameters
    /// ----------
    /// d : dict
    /// base_dir : str or os.PathLike, optional
    ///
    /// Returns
    /// -------
    /// CooperativeScenario
    #[staticmethod]
    #[pyo3(signature = (d, *, base_dir = None))]
    fn from_dict(py: Python<'_>, d: &Bound<'_, PyMapping>, base_dir: Option<PathBuf>) -> PyResult<CooperativeScenario> {
        let table = table_from_mapping(py, "", d)?;
        let dir = base_dir.unwrap_or_else(|| std::env::current_dir().unwrap_or_else(|_| PathBuf::from(".")));
        let text = toml::to_string(&table).unwrap_or_default();
        let inner = CoreCooperative::from_table(&table, &dir, &text).map_err(|e| sim_err(py, e, None))?;
        Ok(CooperativeScenario { inner })
    }

    /// A copy with fields changed, validated once at the end.
    ///
    /// Parameters
    /// ----------
    /// changes : dict
    ///     Dotted paths to new values (``{"load.squeeze": 10.0, "arms.arm1.kd": 12.0}``); an arm
    ///     by its name (``arms.arm1.kd``) or index (``arms.0.kd``, ``arms[0].kd``); ``None``
    ///     removes a field so that its default applies.
    ///
    /// Returns
    /// -------
    /// CooperativeScenario
    ///
    /// Raises
    /// ------
    /// ScenarioError
    ///     Every path that does not resolve (an arm that does not exist: the message names the
    ///     arms), or every mistake of the result (an unknown field: the message names the fields).
    fn with_values(&self, py: Python<'_>, changes: &Bound<'_, PyMapping>) -> PyResult<CooperativeScenario> {
        let mut list = Vec::new();
        for item in changes.items()?.iter() {
            let (k, v): (String, Bound<'_, PyAny>) = item.extract()?;
            let value = if v.is_none() { None } else { Some(to_toml(py, &k, &v)?) };
            list.push((k, value));
        }
        let inner = self.inner.with_values(&list).map_err(|e| sim_err(py, e, None))?;
        Ok(CooperativeScenario { inner })
    }

    /// The one spelling of a field path, as `with_values` and `get` read it: a field of an arm
    /// by the arm's name however it was given (``arms.0.kd``, ``arms[0].kd`` and
    /// ``arms.arm1.kd`` are all ``"arms.arm1.kd"``).
    ///
    /// Parameters
    /// ----------
    /// path : str
    ///
    /// Returns
    /// -------
    /// str
    ///
    /// Raises
    /// ------
    /// ScenarioError
    ///     An arm that does not exist (the message names the arms), or an empty part of the path.
    ///
    /// Examples
    /// --------
    /// >>> from adaptarm.reproduce import zribi1991
    /// >>> s = adaptarm.CooperativeScenario.from_file(zribi1991.SCENARIO_FILE)
    /// >>> s.field_path("arms[1].kd"), s.field_path("arms.0.gamma"), s.field_path("load.squeeze")
    /// ('arms.arm2.kd', 'arms.arm1.gamma', 'load.squeeze')
    fn field_path(&self, py: Python<'_>, path: &str) -> PyResult<String> {
        field_path(&self.inner.table, path).map_err(|m| sim_err(py, SimError::Invalid { mistakes: vec![m] }, None))
    }

    /// The value at a dotted path (arms by name or index), every default filled in, or `default`.
    ///
    /// Parameters
    /// ----------
    /// path : str
    /// default : object, optional
    ///
    /// Returns
    /// -------
    /// object
    #[pyo3(signature = (path, default = None))]
    fn get<'py>(&self, py: Python<'py>, path: &str, default: Option<Bound<'py, PyAny>>) -> PyResult<Bound<'py, PyAny>> {
        match get_field(&self.inner.table, path) {
            Some(v) => toml_to_py(py, v),
            None => Ok(default.unwrap_or_else(|| py.None().into_bound(py))),
        }
    }

    /// The scenario as nested dicts, every default filled in.
    ///
    /// Returns
    /// -------
    /// dict
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        table_to_py(py, &self.inner.table)
    }

    /// The scenario as TOML text, every default filled in (reads back to an equal scenario).
    ///
    /// Returns
    /// -------
    /// str
    fn to_toml(&self) -> String {
        toml::to_string(&self.inner.table).unwrap_or_default()
    }

    /// The scenario's name.
    #[getter]
    fn name(&self) -> String {
        self.inner.name.clone()
    }

    /// Its description.
    #[getter]
    fn description(&self) -> String {
        self.inner.description.clone()
    }

    /// Final time (s).
    #[getter]
    fn duration(&self) -> f64 {
        self.inner.duration
    }

    /// Seed of the sensors' noise.
    #[getter]
    fn seed(&self) -> u64 {
        self.inner.seed
    }

    /// The directory relative paths resolve against.
    #[getter]
    fn base_dir(&self) -> PathBuf {
        self.inner.base_dir.clone()
    }

    /// The arms' names, in order.
    #[getter]
    fn arm_names(&self) -> Vec<String> {
        self.inner.arm_names()
    }

    /// ``"planar"`` or ``"spatial"``.
    #[getter]
    fn space(&self) -> &'static str {
        self.inner.space.name()
    }

    fn __repr__(&self) -> String {
        format!("CooperativeScenario(name={:?}, arms={:?}, controller={:?}, duration={:?})", self.inner.name, self.inner.arm_names(), self.inner.controller, self.inner.duration)
    }
}

/// The registry's kinds of cooperative scenarios (``adaptarm.kinds.cooperative_registry()`` reads
/// it): for every field of a cooperative file that names a kind (``"arms.kind"``,
/// ``"controller.kind"``, ``"object.trajectory.kind"``, ...), its kinds with their summaries,
/// required and optional fields and defaults. The cooperative reader validates against these lists.
///
/// Returns
/// -------
/// dict
///
/// Examples
/// --------
/// >>> [k["name"] for k in adaptarm._core.cooperative_kinds()["object.trajectory.kind"]]
/// ['circle_tilt', 'hold', 'waypoints']
#[pyfunction]
fn cooperative_kinds(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    crate::controller::registry_dict(py, cooperative_registry())
}

/// A cooperative scenario from a Python object: a `CooperativeScenario`, a path to a file with
/// `[[arms]]` or such a mapping; `None` for anything else (a one-arm scenario).
fn scenario_of(py: Python<'_>, obj: &Bound<'_, PyAny>) -> PyResult<Option<CoreCooperative>> {
    if let Ok(s) = obj.cast::<CooperativeScenario>() {
        return Ok(Some(s.get().inner.clone()));
    }
    let Some((table, text, dir)) = cooperative_table(py, obj)? else { return Ok(None) };
    CoreCooperative::from_table(&table, &dir, &text).map(Some).map_err(|e| sim_err(py, e, None))
}

/// Runs `obj` with the cooperative engine when it is a cooperative scenario (a
/// `CooperativeScenario`, a path to a file, or a mapping, with `[[arms]]`); `None` for anything
/// else (a one-arm scenario).
pub(crate) fn simulate_cooperative(py: Python<'_>, obj: &Bound<'_, PyAny>) -> PyResult<Option<Run>> {
    let Some(scenario) = scenario_of(py, obj)? else { return Ok(None) };
    let text = scenario.text.clone();
    let result = py.detach(|| std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| scenario.run())));
    match result {
        Ok(Ok(run)) => Ok(Some(Run::from_core(run, Some(text)))),
        Ok(Err(e)) => Err(sim_err(py, e, Some(&text))),
        Err(p) => Err(crate::sim::internal_error("simulate (cooperative)", p)),
    }
}

/// The plant of a cooperative scenario (a path to a file with ``[[arms]]``, or such a dict): its
/// arms, object, disturbance and Baumgarte rate; the arms' postures seed
/// :meth:`CooperativePlant.holding_configuration`.
///
/// Returns
/// -------
/// CooperativePlant
///
/// Raises
/// ------
/// ScenarioError
///     A scenario with mistakes, or one without ``[[arms]]``.
#[pyfunction]
#[pyo3(signature = (scenario))]
fn cooperative_plant(py: Python<'_>, scenario: &Bound<'_, PyAny>) -> PyResult<CooperativePlant> {
    let s = scenario_of(py, scenario)?.ok_or_else(|| PyValueError::new_err("cooperative_plant takes a cooperative scenario: a CooperativeScenario, a path to a TOML file or a dict with [[arms]]"))?;
    let plant = s.plant().map_err(|e| sim_err(py, e, None))?;
    Ok(CooperativePlant { inner: Mutex::new(plant), arms: s.plant_arms_public(), seeds: s.arms.iter().map(|a| a.posture.clone()).collect(), space: s.space })
}

/// A cooperative scenario's table, text and folder from a path or a mapping; `None` when `obj` is
/// neither or has no `[[arms]]`.
fn cooperative_table(py: Python<'_>, obj: &Bound<'_, PyAny>) -> PyResult<Option<(toml::Table, String, PathBuf)>> {
    let (table, text, dir) = if let Ok(m) = obj.cast::<PyMapping>() {
        let table = table_from_mapping(py, "", m)?;
        let text = toml::to_string(&table).unwrap_or_default();
        (table, text, std::env::current_dir().unwrap_or_else(|_| PathBuf::from(".")))
    } else if let Ok(p) = obj.extract::<PathBuf>() {
        let Ok(text) = std::fs::read_to_string(&p) else { return Ok(None) };
        let Ok(table) = text.parse::<toml::Table>() else { return Ok(None) };
        (table, text, p.parent().map(Path::to_path_buf).unwrap_or_else(|| PathBuf::from(".")))
    } else {
        return Ok(None);
    };
    Ok(is_cooperative(&table).then_some((table, text, dir)))
}

/// Registers the class and the function.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<CooperativePlant>()?;
    m.add_class::<CooperativeScenario>()?;
    m.add_function(wrap_pyfunction!(cooperative_kinds, m)?)?;
    m.add_function(wrap_pyfunction!(za91_coop_plant, m)?)?;
    m.add_function(wrap_pyfunction!(cooperative_plant, m)?)?;
    Ok(())
}
