//! `adaptarm.Robot`: one arm model (a URDF tree or a closed-form arm) and its scratch workspace.

use std::path::PathBuf;
use std::sync::{Arc, Mutex};

use adaptarm_dynamics::{Dynamics, DynamicsError as CoreError, FrameKind, InertiaCheck, Model, Reference, Workspace};
use nalgebra::DMatrix;
use numpy::{AllowTypeChange, PyArray1, PyArray2, PyArrayLikeDyn, PyUntypedArrayMethods};
use pyo3::prelude::*;

use crate::base::BaseParameters;
use crate::convert::{array_out, matrix_out, rows, vector, vector_out, Rows};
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

    /// As [`Robot::call`] with the arm's kinematic tree, for the frame calls; a closed-form arm
    /// has none ([`CoreError::NoFrames`]).
    fn with_model<R>(&self, py: Python<'_>, f: impl FnOnce(&Model, &mut Workspace) -> Result<R, CoreError>) -> PyResult<R> {
        self.call(py, |d, ws| f(d.kinematics().ok_or_else(|| CoreError::NoFrames { arm: self.name.clone() })?, ws))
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
    /// q, qd, qdd : array_like, shape (dof,) or (N, dof)
    ///     Joint positions, velocities and accelerations: one state, or `N` states as rows (all
    ///     three the same shape).
    ///
    /// Returns
    /// -------
    /// numpy.ndarray
    ///     The joint torques, shape (dof,), or (N, dof) for `N` rows (computed in Rust with the
    ///     GIL released, over the cores for large `N`).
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
    /// >>> arm.rnea(np.zeros((5, 2)), np.zeros((5, 2)), np.ones((5, 2))).shape
    /// (5, 2)
    #[pyo3(signature = (q, qd, qdd))]
    fn rnea<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
        qdd: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let n = self.n();
        let q = rows("q", q, n, None)?;
        let (qd, qdd) = (rows("qd", qd, n, Some(&q))?, rows("qdd", qdd, n, Some(&q))?);
        let Some(m) = q.count else {
            let mut tau = vec![0.0; n];
            self.call(py, |d, ws| d.rnea(ws, &q.data, &qd.data, &qdd.data, &mut tau))?;
            return Ok(vector_out(py, tau).into_any());
        };
        let out = self.batch(py, m, n, (0, 0), |d, ws, _, k, tau| d.rnea(ws, q.row(k), qd.row(k), qdd.row(k), tau))?;
        array_out(py, &[m, n], out)
    }

    /// The joint-space mass matrix `H(q)` (composite rigid body algorithm), symmetric positive
    /// definite.
    ///
    /// Parameters
    /// ----------
    /// q : array_like, shape (dof,) or (N, dof)
    ///
    /// Returns
    /// -------
    /// numpy.ndarray
    ///     Shape (dof, dof), or (N, dof, dof) for `N` rows of `q`.
    #[pyo3(signature = (q))]
    fn mass_matrix<'py>(&self, py: Python<'py>, q: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
        let n = self.n();
        let q = rows("q", q, n, None)?;
        let Some(m) = q.count else {
            let mut h = DMatrix::zeros(n, n);
            self.call(py, |d, ws| d.mass_matrix(ws, &q.data, &mut h))?;
            return Ok(matrix_out(py, &h).into_any());
        };
        let out = self.batch(py, m, n * n, (n, n), |d, ws, h, k, out| {
            d.mass_matrix(ws, q.row(k), h)?;
            row_major_into(h, out);
            Ok(())
        })?;
        array_out(py, &[m, n, n], out)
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
    /// q, qd, tau : array_like, shape (dof,) or (N, dof)
    ///     One state and torque, or `N` of them as rows (all three the same shape).
    ///
    /// Returns
    /// -------
    /// numpy.ndarray
    ///     The joint accelerations, shape (dof,), or (N, dof) for `N` rows.
    ///
    /// Raises
    /// ------
    /// ShapeError, NonFiniteError
    /// DynamicsError
    ///     The mass matrix is not positive definite at `q` (for rows: at the first such row, named
    ///     in the exception's note and its `row` attribute).
    #[pyo3(signature = (q, qd, tau))]
    fn forward_dynamics<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
        tau: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let n = self.n();
        let q = rows("q", q, n, None)?;
        let (qd, tau) = (rows("qd", qd, n, Some(&q))?, rows("tau", tau, n, Some(&q))?);
        let Some(m) = q.count else {
            let mut qdd = vec![0.0; n];
            self.call(py, |d, ws| d.forward_dynamics(ws, &q.data, &qd.data, &tau.data, &mut qdd))?;
            return Ok(vector_out(py, qdd).into_any());
        };
        let out = self.batch(py, m, n, (0, 0), |d, ws, _, k, qdd| d.forward_dynamics(ws, q.row(k), qd.row(k), tau.row(k), qdd))?;
        array_out(py, &[m, n], out)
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
    /// q, qd : array_like, shape (dof,) or (N, dof)
    ///     Joint positions and velocities.
    /// qd_r, qdd_r : array_like, shape (dof,) or (N, dof)
    ///     Reference velocity and acceleration (the same shape as `q`).
    ///
    /// Returns
    /// -------
    /// numpy.ndarray
    ///     Shape (dof, p), or (N, dof, p) for `N` rows: `Y[k] @ theta` is row `k`'s torque.
    ///     For least squares over all rows, ``Y.reshape(N * dof, p)`` stacks them (rows in the
    ///     order of ``tau.reshape(N * dof)``).
    ///
    /// Examples
    /// --------
    /// >>> arm = adaptarm.robots.kco89_arm()
    /// >>> y = arm.regressor(q=[0, 1], qd=[1, 0], qd_r=[1, 0], qdd_r=[0, 1])
    /// >>> np.allclose(y @ arm.parameters(), arm.rnea([0, 1], [1, 0], [0, 1]))
    /// True
    /// >>> arm.regressor(*np.zeros((4, 3, 2))).shape
    /// (3, 2, 4)
    #[pyo3(signature = (q, qd, qd_r, qdd_r))]
    fn regressor<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
        qd_r: &Bound<'py, PyAny>,
        qdd_r: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let args = self.regressor_args(q, qd, qd_r, qdd_r)?;
        if args[0].count.is_none() {
            let y = self.regressor_matrix(py, &args)?;
            return Ok(matrix_out(py, &y).into_any());
        }
        self.regressor_rows(py, &args, None)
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
    /// The first regressor columns, in parameter order, that are independent of the columns
    /// before them (found numerically from regressors stacked at fixed random states): a property
    /// of the arm's kinematics, so the same arm gives the same set, names and map here, in
    /// `base_form()` and in the simulator (`Run.base_parameters`).
    ///
    /// Parameters
    /// ----------
    /// tol : float, optional
    ///     Relative rank tolerance: a column is dependent when the part of it the columns before it
    ///     do not explain is below `tol` times its norm.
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
    // tol: adaptarm_dynamics::base_parameters::DEFAULT_TOL, written out for the signature Python shows
    #[pyo3(signature = (*, tol = 1e-8))]
    fn base_parameters(&self, py: Python<'_>, tol: f64) -> PyResult<BaseParameters> {
        let bp = py
            .detach(|| adaptarm_dynamics::base_parameters::base_parameters(self.dynamics.as_ref(), tol))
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
    #[pyo3(signature = (*, tol = 1e-8))]
    fn base_form(&self, py: Python<'_>, tol: f64) -> PyResult<Robot> {
        let base = py
            .detach(|| adaptarm_dynamics::base_parameters::base_parameters(self.dynamics.as_ref(), tol))
            .map_err(|e| to_py_err(py, e))?;
        let arm = adaptarm_dynamics::base_parameters::BaseParameterArm::with_base(Arc::clone(&self.dynamics), base)
            .map_err(|e| to_py_err(py, e))?;
        Ok(Robot::new(&format!("{} (base parameters)", self.name), Arc::new(arm)))
    }

    /// The names of the robot's frames, by frame index: every URDF link (the root link, the
    /// moving bodies' links, links merged by fixed joints), every joint (moving, fixed, locked),
    /// and frames added with `add_frame`, in Pinocchio's order (frame ``k`` here is Pinocchio's
    /// frame ``k + 1``: Pinocchio has ``universe`` first). A link and a joint may share a name;
    /// `frame_id` with ``kind`` tells them apart. Empty for a closed-form arm, which has no frames.
    #[getter]
    fn frame_names(&self) -> Vec<String> {
        self.dynamics.kinematics().map_or_else(Vec::new, |m| m.frames().iter().map(|f| f.name.clone()).collect())
    }

    /// The index of a frame in `frame_names`.
    ///
    /// Parameters
    /// ----------
    /// name : str
    ///     The frame's name.
    /// kind : {"link", "joint", "fixed_joint", "operational"}, optional
    ///     Which kind of frame (Pinocchio's ``FrameType``: ``BODY``, ``JOINT``, ``FIXED_JOINT``,
    ///     ``OP_FRAME``); needed only when frames of several kinds share the name.
    ///
    /// Returns
    /// -------
    /// int
    ///
    /// Raises
    /// ------
    /// FrameError
    ///     No frame has this name (the message lists the closest names), frames of several kinds
    ///     share it and no ``kind`` was given, or the robot has no frames (a closed-form arm).
    /// OptionError
    ///     An unknown ``kind``.
    #[pyo3(signature = (name, *, kind = None))]
    fn frame_id(&self, py: Python<'_>, name: &str, kind: Option<&str>) -> PyResult<usize> {
        let kind = kind.map(|k| frame_kind_arg(py, k)).transpose()?;
        self.with_model(py, |m, _| match kind {
            Some(kind) => m.frame_id_of_kind(name, kind),
            None => m.frame_id(name),
        })
    }

    /// The world placement of a frame at `q`: the 4 x 4 homogeneous transform
    /// ``[[R, p], [0, 1]]`` with ``R`` mapping frame coordinates to world coordinates and ``p``
    /// the frame origin in world coordinates (Pinocchio's ``data.oMf[frame]``).
    ///
    /// Parameters
    /// ----------
    /// q : array_like, shape (dof,)
    /// frame : str or int
    ///     A frame name (see `frame_names`) or index.
    ///
    /// Returns
    /// -------
    /// numpy.ndarray
    ///     Shape (4, 4).
    ///
    /// Raises
    /// ------
    /// ShapeError, NonFiniteError
    /// FrameError
    ///     An unknown or ambiguous frame, or a closed-form arm.
    ///
    /// Examples
    /// --------
    /// >>> arm = adaptarm.robots.demo_arm()
    /// >>> arm.frame_placement(np.zeros(arm.dof), arm.frame_names[-1]).shape
    /// (4, 4)
    #[pyo3(signature = (q, frame))]
    fn frame_placement<'py>(&self, py: Python<'py>, q: &Bound<'py, PyAny>, frame: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let (q, frame) = (self.vec("q", q)?, FrameArg::extract(frame)?);
        let (r, p) = self.with_model(py, |m, ws| m.frame_placement(ws, &q, frame.resolve(m)?))?;
        let mut t = DMatrix::identity(4, 4);
        t.view_mut((0, 0), (3, 3)).copy_from(&r);
        t.view_mut((0, 3), (3, 1)).copy_from(&p);
        Ok(matrix_out(py, &t))
    }

    /// The frame Jacobian ``J(q)``, shape (6, dof), linear rows first as Pinocchio's
    /// ``getFrameJacobian``: ``J @ qd`` is the frame's velocity ``(v, w)``.
    ///
    /// ``reference`` says which velocity, as Pinocchio's ``ReferenceFrame``:
    ///
    /// * ``"world"`` (``WORLD``): world axes; ``v`` is the velocity of the body point that is at
    ///   the world origin (not of the frame origin): the spatial velocity in world coordinates.
    /// * ``"local_world_aligned"`` (``LOCAL_WORLD_ALIGNED``): world axes; ``v`` is the velocity
    ///   of the frame origin. For a planar arm in the world x-y plane, rows 0, 1, 5 are the
    ///   task-space Jacobian of ``(v_x, v_y, w_z)``.
    /// * ``"local"`` (``LOCAL``): the frame's own axes; ``v`` is the velocity of its origin.
    ///
    /// Parameters
    /// ----------
    /// q : array_like, shape (dof,)
    /// frame : str or int
    ///     A frame name (see `frame_names`) or index.
    /// reference : {"world", "local_world_aligned", "local"}, optional
    ///
    /// Returns
    /// -------
    /// numpy.ndarray
    ///     Shape (6, dof); the columns of joints that do not move the frame are zero.
    ///
    /// Raises
    /// ------
    /// ShapeError, NonFiniteError
    /// FrameError
    ///     An unknown or ambiguous frame, or a closed-form arm.
    /// OptionError
    ///     An unknown ``reference``.
    ///
    /// Examples
    /// --------
    /// >>> arm = adaptarm.robots.demo_arm()
    /// >>> arm.frame_jacobian(np.zeros(arm.dof), arm.frame_names[-1], "local_world_aligned").shape
    /// (6, 4)
    #[pyo3(signature = (q, frame, reference = "world"))]
    fn frame_jacobian<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        frame: &Bound<'py, PyAny>,
        reference: &str,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let (q, frame, reference) = (self.vec("q", q)?, FrameArg::extract(frame)?, reference_arg(py, reference)?);
        let mut j = DMatrix::zeros(6, self.n());
        self.with_model(py, |m, ws| m.frame_jacobian(ws, &q, frame.resolve(m)?, reference, &mut j))?;
        Ok(matrix_out(py, &j))
    }

    /// The frame's bias acceleration ``J'(q, qd) qd`` (6 values, linear first): its acceleration
    /// at ``qdd = 0``, so that the frame's acceleration is ``J @ qdd + bias`` with ``J`` from
    /// `frame_jacobian` in the same ``reference``. Pinocchio's ``getFrameClassicalAcceleration``
    /// after ``forwardKinematics(model, data, q, qd, 0 * qd)``:
    ///
    /// * ``"local_world_aligned"`` (the default): the classical acceleration of the frame origin
    ///   and the angular acceleration, world axes; exactly ``d/dt(J) @ qd``.
    /// * ``"local"``: the same in the frame's axes.
    /// * ``"world"``: the classical acceleration of the body point at the world origin (and the
    ///   angular acceleration), world axes; this is ``d/dt(J) @ qd + (w x v, 0)`` with ``(v, w)``
    ///   the ``"world"`` velocity, not ``d/dt(J) @ qd`` itself.
    ///
    /// Parameters
    /// ----------
    /// q, qd : array_like, shape (dof,)
    /// frame : str or int
    ///     A frame name (see `frame_names`) or index.
    /// reference : {"local_world_aligned", "local", "world"}, optional
    ///
    /// Returns
    /// -------
    /// numpy.ndarray
    ///     Shape (6,).
    ///
    /// Raises
    /// ------
    /// ShapeError, NonFiniteError
    /// FrameError
    ///     An unknown or ambiguous frame, or a closed-form arm.
    /// OptionError
    ///     An unknown ``reference``.
    #[pyo3(signature = (q, qd, frame, reference = "local_world_aligned"))]
    fn frame_bias_acceleration<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
        frame: &Bound<'py, PyAny>,
        reference: &str,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let (q, qd) = (self.vec("q", q)?, self.vec("qd", qd)?);
        let (frame, reference) = (FrameArg::extract(frame)?, reference_arg(py, reference)?);
        let mut bias = vec![0.0; 6];
        self.with_model(py, |m, ws| m.frame_bias_acceleration(ws, &q, &qd, frame.resolve(m)?, reference, &mut bias))?;
        Ok(vector_out(py, bias))
    }

    /// A copy of this robot with one more frame, rigidly attached where ``parent_frame`` is at
    /// the pose ``placement`` in ``parent_frame``'s coordinates (a grasp frame with an offset, a
    /// tool centre point). Its kind is ``"operational"`` and its index ``len(frame_names)``.
    /// The robot itself is unchanged (it is immutable).
    ///
    /// Parameters
    /// ----------
    /// name : str
    ///     A name no frame of the robot has.
    /// parent_frame : str or int
    ///     A frame name (see `frame_names`) or index.
    /// placement : array_like, shape (4, 4)
    ///     ``[[R, p], [0, 0, 0, 1]]``: ``R`` a rotation matrix (orthonormal, determinant 1),
    ///     ``p`` the new frame's origin, both in ``parent_frame``'s coordinates.
    ///
    /// Returns
    /// -------
    /// Robot
    ///
    /// Raises
    /// ------
    /// ShapeError, NonFiniteError
    /// FrameError
    ///     A name already used, an unknown parent frame, or a closed-form arm.
    /// OptionError
    ///     ``R`` is not a rotation or the last row is not ``[0, 0, 0, 1]``; or the robot is a
    ///     base-parameter form (add frames before `base_form`, which keeps them).
    ///
    /// Examples
    /// --------
    /// >>> arm = adaptarm.robots.demo_arm()
    /// >>> offset = np.eye(4); offset[2, 3] = 0.1
    /// >>> gripper = arm.add_frame("grasp", "tool", offset)
    /// >>> gripper.frame_names[-1]
    /// 'grasp'
    #[pyo3(signature = (name, parent_frame, placement))]
    fn add_frame(&self, py: Python<'_>, name: &str, parent_frame: &Bound<'_, PyAny>, placement: &Bound<'_, PyAny>) -> PyResult<Robot> {
        let parent = FrameArg::extract(parent_frame)?;
        let pose = pose_arg(py, placement)?;
        let Some(model) = self.dynamics.kinematics() else {
            return Err(to_py_err(py, CoreError::NoFrames { arm: self.name.clone() }));
        };
        // only a robot whose dynamics are its model can be rebuilt around a changed model
        if !std::ptr::addr_eq(model as *const Model, Arc::as_ptr(&self.dynamics)) {
            return Err(to_py_err(
                py,
                CoreError::BadOption {
                    name: "add_frame".into(),
                    value: format!("robot '{}'", self.name),
                    allowed: "a robot loaded from URDF; a base-parameter form keeps the frames of the robot it is made from, so add frames before base_form()".into(),
                },
            ));
        }
        let mut model = model.clone();
        parent.resolve(&model).and_then(|p| model.add_frame(name, p, pose)).map_err(|e| to_py_err(py, e))?;
        Ok(Robot::new(&self.name, Arc::new(model)))
    }

    fn __repr__(&self) -> String {
        format!("Robot(name={:?}, dof={}, num_parameters={})", self.name, self.n(), self.p())
    }
}

/// A frame argument from Python: a name or an index.
enum FrameArg {
    Name(String),
    Index(usize),
}

impl FrameArg {
    fn extract(x: &Bound<'_, PyAny>) -> PyResult<Self> {
        // by type first: a failed extraction builds an exception, which costs more than the call
        if x.is_instance_of::<pyo3::types::PyString>() {
            return Ok(FrameArg::Name(x.extract::<String>()?));
        }
        if x.is_instance_of::<pyo3::types::PyBool>() {
            return Err(pyo3::exceptions::PyTypeError::new_err("frame must be a frame name (str) or index (int), not a bool"));
        }
        match x.extract::<i64>() {
            Ok(k) => Ok(FrameArg::Index(usize::try_from(k).unwrap_or(usize::MAX))),
            Err(_) => Err(pyo3::exceptions::PyTypeError::new_err(format!(
                "frame must be a frame name (str) or index (int), not {}",
                x.get_type().name().map_or_else(|_| "that type".to_string(), |n| n.to_string())
            ))),
        }
    }

    /// The frame index in `m` (an index is checked by the call that takes it).
    fn resolve(&self, m: &Model) -> Result<usize, CoreError> {
        match self {
            FrameArg::Name(name) => m.frame_id(name),
            FrameArg::Index(k) if *k < m.frames().len() => Ok(*k),
            FrameArg::Index(k) => Err(CoreError::UnknownFrame {
                frame: if *k == usize::MAX { "a negative index".into() } else { format!("#{k}") },
                allowed: format!("frame indices are 0 to {}", m.frames().len().saturating_sub(1)),
            }),
        }
    }
}

/// The `reference` argument of the frame calls.
fn reference_arg(py: Python<'_>, name: &str) -> PyResult<Reference> {
    Reference::from_name(name).ok_or_else(|| {
        to_py_err(py, CoreError::BadOption { name: "reference".into(), value: format!("{name:?}"), allowed: "\"world\", \"local_world_aligned\" or \"local\"".into() })
    })
}

/// The `kind` argument of `frame_id`.
fn frame_kind_arg(py: Python<'_>, name: &str) -> PyResult<FrameKind> {
    FrameKind::from_name(name).ok_or_else(|| {
        to_py_err(py, CoreError::BadOption { name: "kind".into(), value: format!("{name:?}"), allowed: "\"link\", \"joint\", \"fixed_joint\" or \"operational\"".into() })
    })
}

/// A 4 x 4 homogeneous transform `[[R, p], [0, 0, 0, 1]]` as `(R, p)` (`R` is checked by
/// `Model::add_frame`).
fn pose_arg(py: Python<'_>, x: &Bound<'_, PyAny>) -> PyResult<(nalgebra::Matrix3<f64>, nalgebra::Vector3<f64>)> {
    let array = x.extract::<PyArrayLikeDyn<'_, f64, AllowTypeChange>>().map_err(|e| {
        pyo3::exceptions::PyTypeError::new_err(format!("placement must be array-like with float64 entries: {}", e.value(py)))
    })?;
    if array.shape() != [4, 4] {
        return Err(crate::errors::shape_error(py, "placement", "(4, 4)", &crate::convert::shape_string(array.shape())));
    }
    let a = array.as_array();
    let flat: Vec<f64> = a.iter().copied().collect();
    adaptarm_dynamics::error::check_finite("placement", &flat).map_err(|e| to_py_err(py, e))?;
    if a[[3, 0]] != 0.0 || a[[3, 1]] != 0.0 || a[[3, 2]] != 0.0 || a[[3, 3]] != 1.0 {
        let row = format!("[{}, {}, {}, {}]", a[[3, 0]], a[[3, 1]], a[[3, 2]], a[[3, 3]]);
        return Err(to_py_err(py, CoreError::BadOption { name: "last row of placement".into(), value: row, allowed: "[0, 0, 0, 1]".into() }));
    }
    let r = nalgebra::Matrix3::from_fn(|i, j| a[[i, j]]);
    Ok((r, nalgebra::Vector3::new(a[[0, 3]], a[[1, 3]], a[[2, 3]])))
}

// ---------------------------------------------------------------------------------------------
// Batches: (N, dof) arrays in, stacked results out, the loop in Rust with the GIL released.

/// Rows per task of a batch split over the cores: smaller batches run on one thread.
const ROWS_PER_TASK: usize = 64;

/// `out = m` in row-major order (`m` is column-major): `out` is written in order (it is the
/// large, memory-resident buffer), `m` read across its columns (it is small, in cache).
fn row_major_into(m: &DMatrix<f64>, out: &mut [f64]) {
    let (rows, cols) = m.shape();
    let data = m.as_slice();
    for (i, out_row) in out.chunks_exact_mut(cols.max(1)).take(rows).enumerate() {
        for (j, x) in out_row.iter_mut().enumerate() {
            *x = data[j * rows + i];
        }
    }
}

impl Robot {
    /// The four regressor arguments as rows of one shape (that of `q`).
    pub(crate) fn regressor_args(&self, q: &Bound<'_, PyAny>, qd: &Bound<'_, PyAny>, qd_r: &Bound<'_, PyAny>, qdd_r: &Bound<'_, PyAny>) -> PyResult<[Rows; 4]> {
        let n = self.n();
        let q = rows("q", q, n, None)?;
        let qd = rows("qd", qd, n, Some(&q))?;
        let qd_r = rows("qd_r", qd_r, n, Some(&q))?;
        let qdd_r = rows("qdd_r", qdd_r, n, Some(&q))?;
        Ok([q, qd, qd_r, qdd_r])
    }

    /// The Slotine-Li regressor of one state as a matrix (shared with `BaseParameters.regressor`).
    pub(crate) fn regressor_matrix(&self, py: Python<'_>, args: &[Rows; 4]) -> PyResult<DMatrix<f64>> {
        let [q, qd, qd_r, qdd_r] = args;
        let mut y = DMatrix::zeros(self.n(), self.p());
        self.call(py, |d, ws| d.regressor(ws, &q.data, &qd.data, &qd_r.data, &qdd_r.data, &mut y))?;
        Ok(y)
    }

    /// The Slotine-Li regressors of `N` rows, shape (N, dof, p), or of the standard columns
    /// `columns` only (in that order; ascending), shape (N, dof, len(columns)).
    pub(crate) fn regressor_rows<'py>(&self, py: Python<'py>, args: &[Rows; 4], columns: Option<&[usize]>) -> PyResult<Bound<'py, PyAny>> {
        let [q, qd, qd_r, qdd_r] = args;
        let (n, p) = (self.n(), self.p());
        let m = q.len();
        let column_map: Option<Vec<usize>> = columns.map(|cols| {
            let mut map = vec![adaptarm_dynamics::regressor::SKIP; p];
            for (b, &k) in cols.iter().enumerate() {
                map[k] = b;
            }
            map
        });
        let width = columns.map_or(p, <[usize]>::len);
        let out = self.batch(py, m, n * width, (n, width), |d, ws, y, k, out| {
            match &column_map {
                None => d.regressor(ws, q.row(k), qd.row(k), qd_r.row(k), qdd_r.row(k), y)?,
                Some(map) => d.regressor_columns(ws, q.row(k), qd.row(k), qd_r.row(k), qdd_r.row(k), map, y)?,
            }
            row_major_into(y, out);
            Ok(())
        })?;
        array_out(py, &[m, n, width], out)
    }

    /// Runs `f(dynamics, workspace, scratch, k, out_k)` for every row `k` of a batch of `m`,
    /// each writing its `width` entries `out_k` of the result, with the GIL released: on this
    /// thread for a small batch, else over the cores (rayon) in tasks of [`ROWS_PER_TASK`] rows,
    /// each task with its own workspace and `scratch` matrix (of shape `scratch`). Every row is
    /// computed the same way whichever thread runs it, so the result does not depend on the
    /// split.
    ///
    /// # Errors
    ///
    /// The error of the first row that fails, with that row as the exception's `row` attribute
    /// and in a note.
    fn batch<F>(&self, py: Python<'_>, m: usize, width: usize, scratch: (usize, usize), f: F) -> PyResult<Vec<f64>>
    where
        F: Fn(&dyn Dynamics, &mut Workspace, &mut DMatrix<f64>, usize, &mut [f64]) -> Result<(), CoreError> + Sync,
    {
        use rayon::prelude::*;
        let dynamics = self.dynamics.as_ref();
        let mut out = vec![0.0; m * width];
        let run_task = |(ws, y): &mut (Workspace, DMatrix<f64>), task: usize, chunk: &mut [f64]| -> Result<(), (usize, CoreError)> {
            for (i, row) in chunk.chunks_mut(width.max(1)).enumerate() {
                let k = task * ROWS_PER_TASK + i;
                f(dynamics, ws, y, k, row).map_err(|e| (k, e))?;
            }
            Ok(())
        };
        let init = || (dynamics.workspace(), DMatrix::zeros(scratch.0, scratch.1));
        let result: Result<(), (usize, CoreError)> = py.detach(|| {
            if width == 0 || m == 0 {
                return Ok(());
            }
            if m <= 2 * ROWS_PER_TASK {
                let mut state = init();
                return out.chunks_mut(width * ROWS_PER_TASK).enumerate().try_for_each(|(task, chunk)| run_task(&mut state, task, chunk));
            }
            let results: Vec<Result<(), (usize, CoreError)>> =
                out.par_chunks_mut(width * ROWS_PER_TASK).enumerate().map_init(init, |state, (task, chunk)| run_task(state, task, chunk)).collect();
            // the first failing row, whichever thread found it
            results.into_iter().find(Result::is_err).unwrap_or(Ok(()))
        });
        match result {
            Ok(()) => Ok(out),
            Err((k, e)) => {
                let err = to_py_err(py, e);
                let _ = err.value(py).setattr("row", k);
                let _ = err.add_note(py, format!("in row {k} of {m}"));
                Err(err)
            }
        }
    }
}
