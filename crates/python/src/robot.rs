//! `adaptarm.Robot`: one arm model (a URDF tree or a closed-form arm) and its scratch workspace.

use std::path::PathBuf;
use std::sync::{Arc, Mutex};

use adaptarm_dynamics::{Dynamics, DynamicsError as CoreError, InertiaCheck, Workspace};
use nalgebra::DMatrix;
use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;

use crate::base::BaseParameters;
use crate::convert::{matrix_out, vector, vector_out};
use crate::errors::to_py_err;

/// The `inertia_check` argument of the URDF loaders.
fn inertia_check_arg(py: Python<'_>, name: &str) -> PyResult<InertiaCheck> {
    InertiaCheck::from_name(name).ok_or_else(|| {
        to_py_err(py, CoreError::BadOption { name: "inertia_check".into(), value: format!("{name:?}"), allowed: "\"physical\" or \"semidefinite\"".into() })
    })
}

/// A rigid robot arm: dynamics `H(q) qdd + C(q, qd) qd + G(q) = tau`, linear in its parameters.
///
/// Make one with `Robot.from_urdf(path)`, `Robot.from_urdf_string(text)`,
/// `adaptarm.robots.kco89_arm()` or `adaptarm.robots.pt01_arm()`. Every method takes float64
/// array-likes of length `dof` and returns new numpy arrays; a wrong shape raises `ShapeError`, NaN
/// or infinity raises `NonFiniteError` (both are `ValueError`).
///
/// Examples
/// --------
/// >>> import numpy as np, adaptarm
/// >>> arm = adaptarm.robots.pt01_arm()
/// >>> arm.dof, len(arm.parameters())
/// (2, 3)
/// >>> tau = arm.rnea(np.zeros(2), np.zeros(2), np.ones(2))
#[pyclass(module = "adaptarm", frozen)]
pub struct Robot {
    pub(crate) dynamics: Arc<dyn Dynamics>,
    workspace: Mutex<Workspace>,
    name: String,
}

impl Robot {
    /// Wraps an arm model with a fresh workspace.
    pub fn new(name: &str, dynamics: Arc<dyn Dynamics>) -> Self {
        let workspace = Mutex::new(dynamics.workspace());
        Robot { dynamics, workspace, name: name.to_string() }
    }

    /// Runs `f` with the model and the (locked) workspace and maps its error to Python.
    pub(crate) fn call<R>(
        &self,
        py: Python<'_>,
        f: impl FnOnce(&dyn Dynamics, &mut Workspace) -> Result<R, CoreError>,
    ) -> PyResult<R> {
        // A poisoned lock only means an earlier call panicked half-way; the workspace holds
        // scratch values only, so it is safe to go on using it.
        let mut ws = self.workspace.lock().unwrap_or_else(|p| p.into_inner());
        f(self.dynamics.as_ref(), &mut ws).map_err(|e| to_py_err(py, e))
    }

    fn vec(&self, argument: &str, x: &Bound<'_, PyAny>) -> PyResult<Vec<f64>> {
        vector(argument, x, self.dynamics.dof())
    }

    fn n(&self) -> usize {
        self.dynamics.dof()
    }

    fn p(&self) -> usize {
        self.dynamics.num_parameters()
    }
}

#[pymethods]
impl Robot {
    /// Loads an arm from a URDF file.
    ///
    /// Revolute, continuous and prismatic joints move; fixed joints are merged into their parent
    /// body; mimic joints are treated as independent joints; geometry is ignored.
    ///
    /// Parameters
    /// ----------
    /// path : str or os.PathLike
    ///     The URDF file.
    /// inertia_check : {"physical", "semidefinite"}, optional
    ///     ``"physical"`` (the default) rejects link inertias that no rigid body has: not positive
    ///     semidefinite, or principal moments breaking the triangle inequality.
    ///     ``"semidefinite"`` accepts the latter, as many real URDFs need (PR2, Allegro hand,
    ///     Romeo); the dynamics stay well defined.
    ///
    /// Returns
    /// -------
    /// Robot
    ///
    /// Raises
    /// ------
    /// UrdfError
    ///     The file cannot be read or parsed, or has an unsupported joint type.
    /// TreeError
    ///     The joints do not form one tree (a subclass of UrdfError).
    /// ModelError
    ///     A zero axis, negative mass or invalid inertia; names the joint or link (a subclass of
    ///     UrdfError).
    ///
    /// Examples
    /// --------
    /// >>> arm = adaptarm.Robot.from_urdf("panda.urdf")  # doctest: +SKIP
    #[staticmethod]
    #[pyo3(signature = (path, *, inertia_check = "physical"))]
    fn from_urdf(py: Python<'_>, path: PathBuf, inertia_check: &str) -> PyResult<Self> {
        let check = inertia_check_arg(py, inertia_check)?;
        let text = adaptarm_dynamics::urdf::read_urdf_file(&path).map_err(|e| to_py_err(py, e))?;
        let model = adaptarm_dynamics::urdf::model_from_urdf_text(&text, &path, check).map_err(|e| to_py_err(py, e))?;
        let name = model.name.clone();
        Ok(Robot::new(&name, Arc::new(model)))
    }

    /// Loads an arm from URDF text (see `Robot.from_urdf`).
    ///
    /// Parameters
    /// ----------
    /// text : str
    ///     The URDF document.
    /// inertia_check : {"physical", "semidefinite"}, optional
    ///     As for `Robot.from_urdf`.
    ///
    /// Returns
    /// -------
    /// Robot
    ///
    /// Raises
    /// ------
    /// UrdfError, TreeError, ModelError
    ///     As `Robot.from_urdf`.
    #[staticmethod]
    #[pyo3(signature = (text, *, inertia_check = "physical"))]
    fn from_urdf_string(py: Python<'_>, text: &str, inertia_check: &str) -> PyResult<Self> {
        let check = inertia_check_arg(py, inertia_check)?;
        let model = adaptarm_dynamics::urdf::model_from_urdf_str_with(text, check).map_err(|e| to_py_err(py, e))?;
        let name = model.name.clone();
        Ok(Robot::new(&name, Arc::new(model)))
    }

    /// The robot's name (URDF robot name, or the closed-form arm's name).
    #[getter]
    fn name(&self) -> String {
        self.name.clone()
    }

    /// Number of joints `n`.
    #[getter]
    fn dof(&self) -> usize {
        self.n()
    }

    /// The joint names, in index order.
    #[getter]
    fn joint_names(&self) -> Vec<String> {
        self.dynamics.joint_names().to_vec()
    }

    /// Number of parameters `p` (length of `parameters()`).
    #[getter]
    fn num_parameters(&self) -> usize {
        self.p()
    }

    /// One name per parameter, e.g. `"link1.m"`, `"link1.mcx"`, ... for a URDF arm.
    #[getter]
    fn parameter_names(&self) -> Vec<String> {
        self.dynamics.parameter_names()
    }

    /// The true parameter vector `theta`, shape (p,).
    ///
    /// For a URDF arm: 10 per moving body,
    /// `[m, m c_x, m c_y, m c_z, I_xx, I_xy, I_yy, I_xz, I_yz, I_zz]` (inertia about the joint
    /// frame origin, in that frame; Pinocchio's `toDynamicParameters`), then any per-joint rotor
    /// inertia and friction blocks.
    ///
    /// Returns
    /// -------
    /// numpy.ndarray
    ///     Shape (p,).
    fn parameters<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vector_out(py, self.dynamics.parameters())
    }

    /// Inverse dynamics: `tau = H(q) qdd + C(q, qd) qd + G(q) + F(qd)` (recursive Newton-Euler).
    ///
    /// Parameters
    /// ----------
    /// q, qd, qdd : array_like, shape (dof,)
    ///     Joint positions, velocities and accelerations.
    ///
    /// Returns
    /// -------
    /// numpy.ndarray
    ///     The joint torques, shape (dof,).
    ///
    /// Raises
    /// ------
    /// ShapeError, NonFiniteError
    ///
    /// Examples
    /// --------
    /// >>> arm = adaptarm.robots.kco89_arm()
    /// >>> arm.rnea(q=[0.0, 1.0], qd=[0.0, 0.0], qdd=[1.0, 0.0]).shape
    /// (2,)
    #[pyo3(signature = (q, qd, qdd))]
    fn rnea<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
        qdd: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let (q, qd, qdd) = (self.vec("q", q)?, self.vec("qd", qd)?, self.vec("qdd", qdd)?);
        let mut tau = vec![0.0; self.n()];
        self.call(py, |d, ws| d.rnea(ws, &q, &qd, &qdd, &mut tau))?;
        Ok(vector_out(py, tau))
    }

    /// The joint-space mass matrix `H(q)` (composite rigid body algorithm), symmetric positive
    /// definite.
    ///
    /// Parameters
    /// ----------
    /// q : array_like, shape (dof,)
    ///
    /// Returns
    /// -------
    /// numpy.ndarray
    ///     Shape (dof, dof).
    #[pyo3(signature = (q))]
    fn mass_matrix<'py>(&self, py: Python<'py>, q: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let q = self.vec("q", q)?;
        let mut h = DMatrix::zeros(self.n(), self.n());
        self.call(py, |d, ws| d.mass_matrix(ws, &q, &mut h))?;
        Ok(matrix_out(py, &h))
    }

    /// The Christoffel Coriolis matrix `C(q, qd)`, `C_ij = sum_k Gamma_ijk qd_k`, so that
    /// `x^T (dH/dt - 2 C) x = 0` for every `x`.
    ///
    /// Parameters
    /// ----------
    /// q, qd : array_like, shape (dof,)
    ///
    /// Returns
    /// -------
    /// numpy.ndarray
    ///     Shape (dof, dof).
    #[pyo3(signature = (q, qd))]
    fn coriolis_matrix<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let (q, qd) = (self.vec("q", q)?, self.vec("qd", qd)?);
        let mut c = DMatrix::zeros(self.n(), self.n());
        self.call(py, |d, ws| d.coriolis_matrix(ws, &q, &qd, &mut c))?;
        Ok(matrix_out(py, &c))
    }

    /// The gravity torque `G(q)`.
    ///
    /// Parameters
    /// ----------
    /// q : array_like, shape (dof,)
    ///
    /// Returns
    /// -------
    /// numpy.ndarray
    ///     Shape (dof,).
    #[pyo3(signature = (q))]
    fn gravity<'py>(&self, py: Python<'py>, q: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let q = self.vec("q", q)?;
        let mut g = vec![0.0; self.n()];
        self.call(py, |d, ws| d.gravity(ws, &q, &mut g))?;
        Ok(vector_out(py, g))
    }

    /// Forward dynamics: `qdd = H(q)^-1 (tau - C(q, qd) qd - G(q) - F(qd))`.
    ///
    /// Parameters
    /// ----------
    /// q, qd, tau : array_like, shape (dof,)
    ///
    /// Returns
    /// -------
    /// numpy.ndarray
    ///     The joint accelerations, shape (dof,).
    ///
    /// Raises
    /// ------
    /// ShapeError, NonFiniteError
    /// DynamicsError
    ///     The mass matrix is not positive definite at `q`.
    #[pyo3(signature = (q, qd, tau))]
    fn forward_dynamics<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
        tau: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let (q, qd, tau) = (self.vec("q", q)?, self.vec("qd", qd)?, self.vec("tau", tau)?);
        let mut qdd = vec![0.0; self.n()];
        self.call(py, |d, ws| d.forward_dynamics(ws, &q, &qd, &tau, &mut qdd))?;
        Ok(vector_out(py, qdd))
    }

    /// Kinetic energy `qd^T H(q) qd / 2`.
    ///
    /// Parameters
    /// ----------
    /// q, qd : array_like, shape (dof,)
    ///
    /// Returns
    /// -------
    /// float
    #[pyo3(signature = (q, qd))]
    fn kinetic_energy(&self, py: Python<'_>, q: &Bound<'_, PyAny>, qd: &Bound<'_, PyAny>) -> PyResult<f64> {
        let (q, qd) = (self.vec("q", q)?, self.vec("qd", qd)?);
        self.call(py, |d, ws| d.kinetic_energy(ws, &q, &qd))
    }

    /// Potential energy `U(q)` of gravity, with `dU/dq = G(q)` and `U = 0` when every centre of
    /// mass is at the height of the root's origin.
    ///
    /// Parameters
    /// ----------
    /// q : array_like, shape (dof,)
    ///
    /// Returns
    /// -------
    /// float
    #[pyo3(signature = (q))]
    fn potential_energy(&self, py: Python<'_>, q: &Bound<'_, PyAny>) -> PyResult<f64> {
        let q = self.vec("q", q)?;
        self.call(py, |d, ws| d.potential_energy(ws, &q))
    }

    /// The Slotine-Li regressor: `Y(q, qd, qd_r, qdd_r) @ theta = H(q) qdd_r + C(q, qd) qd_r + G(q)`
    /// (plus friction at `qd_r` where the arm has friction parameters).
    ///
    /// With `qd_r = qd` and `qdd_r = qdd` it is the inverse-dynamics regressor
    /// (`Y @ parameters() == rnea(q, qd, qdd)`).
    ///
    /// Parameters
    /// ----------
    /// q, qd : array_like, shape (dof,)
    ///     Joint positions and velocities.
    /// qd_r, qdd_r : array_like, shape (dof,)
    ///     Reference velocity and acceleration.
    ///
    /// Returns
    /// -------
    /// numpy.ndarray
    ///     Shape (dof, p).
    ///
    /// Examples
    /// --------
    /// >>> arm = adaptarm.robots.kco89_arm()
    /// >>> y = arm.regressor(q=[0, 1], qd=[1, 0], qd_r=[1, 0], qdd_r=[0, 1])
    /// >>> np.allclose(y @ arm.parameters(), arm.rnea([0, 1], [1, 0], [0, 1]))
    /// True
    #[pyo3(signature = (q, qd, qd_r, qdd_r))]
    fn regressor<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
        qd_r: &Bound<'py, PyAny>,
        qdd_r: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let y = self.regressor_matrix(py, q, qd, qd_r, qdd_r)?;
        Ok(matrix_out(py, &y))
    }

    /// The momentum regressor: `Y_p(q, qd) @ theta = H(q) qd`.
    ///
    /// Parameters
    /// ----------
    /// q, qd : array_like, shape (dof,)
    ///
    /// Returns
    /// -------
    /// numpy.ndarray
    ///     Shape (dof, p).
    #[pyo3(signature = (q, qd))]
    fn momentum_regressor<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let (q, qd) = (self.vec("q", q)?, self.vec("qd", qd)?);
        let mut y = DMatrix::zeros(self.n(), self.p());
        self.call(py, |d, ws| d.momentum_regressor(ws, &q, &qd, &mut y))?;
        Ok(matrix_out(py, &y))
    }

    /// The regressor of the acceleration-free remainder of the dynamics:
    /// `Y_g(q, qd) @ theta = G(q) - C(q, qd)^T qd` (plus friction), so that
    /// `tau = d/dt (Y_p theta) + Y_g theta`.
    ///
    /// Parameters
    /// ----------
    /// q, qd : array_like, shape (dof,)
    ///
    /// Returns
    /// -------
    /// numpy.ndarray
    ///     Shape (dof, p).
    #[pyo3(signature = (q, qd))]
    fn gravity_coriolis_transpose_regressor<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let (q, qd) = (self.vec("q", q)?, self.vec("qd", qd)?);
        let mut y = DMatrix::zeros(self.n(), self.p());
        self.call(py, |d, ws| d.gravity_coriolis_transpose_regressor(ws, &q, &qd, &mut y))?;
        Ok(matrix_out(py, &y))
    }

    /// A minimal (base) parameter set: the identifiable linear combinations of `parameters()`.
    ///
    /// Found numerically, by QR with column pivoting of regressors stacked at random states.
    ///
    /// Parameters
    /// ----------
    /// tol : float, optional
    ///     Relative rank tolerance.
    /// seed : int, optional
    ///     Seed of the random states (the same seed gives the same result).
    ///
    /// Returns
    /// -------
    /// BaseParameters
    ///
    /// Raises
    /// ------
    /// OptionError
    ///     `tol` out of range.
    ///
    /// Examples
    /// --------
    /// >>> adaptarm.robots.kco89_arm().base_parameters().count
    /// 4
    #[pyo3(signature = (*, tol = 1e-8, seed = 0))]
    fn base_parameters(&self, py: Python<'_>, tol: f64, seed: u64) -> PyResult<BaseParameters> {
        let bp = adaptarm_dynamics::base_parameters::base_parameters(self.dynamics.as_ref(), tol, seed)
            .map_err(|e| to_py_err(py, e))?;
        Ok(BaseParameters::new(bp, self.p()))
    }

    /// The same arm parameterised by its base parameters: identical dynamics, but `parameters()`
    /// are the base values and every regressor has `r = base_parameters().count` columns.
    ///
    /// This is the form adaptation runs on for a URDF arm (only identifiable combinations are
    /// estimated).
    ///
    /// Parameters
    /// ----------
    /// tol : float, optional
    ///     Relative rank tolerance (as `base_parameters`).
    /// seed : int, optional
    ///     Seed of the random states (as `base_parameters`).
    ///
    /// Returns
    /// -------
    /// Robot
    ///
    /// Examples
    /// --------
    /// >>> arm = adaptarm.robots.demo_arm()
    /// >>> base = arm.base_form()
    /// >>> base.num_parameters == arm.base_parameters().count
    /// True
    #[pyo3(signature = (*, tol = 1e-8, seed = 0))]
    fn base_form(&self, py: Python<'_>, tol: f64, seed: u64) -> PyResult<Robot> {
        let base = adaptarm_dynamics::base_parameters::base_parameters(self.dynamics.as_ref(), tol, seed)
            .map_err(|e| to_py_err(py, e))?;
        let arm = adaptarm_dynamics::base_parameters::BaseParameterArm::with_base(Arc::clone(&self.dynamics), base)
            .map_err(|e| to_py_err(py, e))?;
        Ok(Robot::new(&format!("{} (base parameters)", self.name), Arc::new(arm)))
    }

    fn __repr__(&self) -> String {
        format!("Robot(name={:?}, dof={}, num_parameters={})", self.name, self.n(), self.p())
    }
}

impl Robot {
    /// The Slotine-Li regressor as a matrix (shared with `BaseParameters.regressor`).
    pub(crate) fn regressor_matrix(
        &self,
        py: Python<'_>,
        q: &Bound<'_, PyAny>,
        qd: &Bound<'_, PyAny>,
        qd_r: &Bound<'_, PyAny>,
        qdd_r: &Bound<'_, PyAny>,
    ) -> PyResult<DMatrix<f64>> {
        let (q, qd) = (self.vec("q", q)?, self.vec("qd", qd)?);
        let (qd_r, qdd_r) = (self.vec("qd_r", qd_r)?, self.vec("qdd_r", qdd_r)?);
        let mut y = DMatrix::zeros(self.n(), self.p());
        self.call(py, |d, ws| d.regressor(ws, &q, &qd, &qd_r, &qdd_r, &mut y))?;
        Ok(y)
    }
}
