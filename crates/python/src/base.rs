//! `adaptarm.BaseParameters`: a minimal identifiable parameter set of one arm.

use std::sync::Arc;
use adaptarm_dynamics::base_parameters::BaseParameters as CoreBase;
use adaptarm_dynamics::identification::Identification as CoreIdentification;
use nalgebra::DMatrix;
use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;

use crate::convert::{matrix_out, rows, vector, vector_out};
use crate::errors::{shape_error, to_py_err};
use crate::robot::Robot;

/// A minimal (base) parameter set: `theta_base = map @ theta`, with
/// `regressor(robot, q, qd, qd_r, qdd_r) @ theta_base == robot.regressor(q, qd, qd_r, qdd_r) @ theta`
/// for every parameter vector `theta` and every state.
///
/// Attributes
/// ----------
/// count : int
///     Number of base parameters `r`.
/// independent : list of int
///     Indices into the standard parameter vector whose regressor columns are kept.
/// map : numpy.ndarray
///     Shape (r, p): from standard to base parameters.
/// values : numpy.ndarray
///     Shape (r,): `map @ robot.parameters()`.
/// names : list of str
///     Each base parameter as a readable linear combination of standard parameter names.
///
/// Examples
/// --------
/// >>> arm = adaptarm.robots.pt01_arm()
/// >>> bp = arm.base_parameters()
/// >>> bp.count
/// 3
/// >>> y = bp.regressor(arm, q=[0, 1], qd=[1, 0], qd_r=[1, 0], qdd_r=[0, 1])
/// >>> y.shape
/// (2, 3)
#[pyclass(module = "adaptarm", frozen)]
pub struct BaseParameters {
    independent: Vec<usize>,
    map: DMatrix<f64>,
    values: Vec<f64>,
    names: Vec<String>,
    num_parameters: usize,
}

impl BaseParameters {
    /// Wraps the core result for an arm with `num_parameters` standard parameters.
    pub fn new(bp: CoreBase, num_parameters: usize) -> Self {
        BaseParameters { independent: Arc::unwrap_or_clone(bp.independent), map: Arc::unwrap_or_clone(bp.map), values: bp.values, names: Arc::unwrap_or_clone(bp.names), num_parameters }
    }

    /// The core set back (for the core's algorithms).
    fn core(&self) -> CoreBase {
        CoreBase { independent: Arc::new(self.independent.clone()), map: Arc::new(self.map.clone()), values: self.values.clone(), names: Arc::new(self.names.clone()) }
    }

    fn check_robot(&self, py: Python<'_>, robot: &Robot) -> PyResult<()> {
        let p = robot.dynamics.num_parameters();
        if p != self.num_parameters {
            return Err(shape_error(
                py,
                "robot parameters",
                &format!("({},)", self.num_parameters),
                &format!("({p},)"),
            ));
        }
        Ok(())
    }
}

#[pymethods]
impl BaseParameters {
    /// Number of base parameters `r`.
    #[getter]
    fn count(&self) -> usize {
        self.independent.len()
    }

    /// Indices into the standard parameter vector whose regressor columns are kept.
    #[getter]
    fn independent(&self) -> Vec<usize> {
        self.independent.clone()
    }

    /// The map from standard to base parameters, shape (r, p).
    #[getter]
    fn map<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        matrix_out(py, &self.map)
    }

    /// The base parameters of the true parameter vector, `map @ robot.parameters()`, shape (r,).
    #[getter]
    fn values<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vector_out(py, self.values.clone())
    }

    /// Each base parameter as a readable linear combination of standard parameter names.
    #[getter]
    fn names(&self) -> Vec<String> {
        self.names.clone()
    }

    /// The base parameters of any standard parameter vector (an estimate, say): `map @ theta`.
    ///
    /// Parameters
    /// ----------
    /// theta : array_like, shape (p,)
    ///
    /// Returns
    /// -------
    /// numpy.ndarray
    ///     Shape (r,).
    #[pyo3(signature = (theta))]
    fn project<'py>(&self, py: Python<'py>, theta: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let theta = vector("theta", theta, self.num_parameters)?;
        let b = &self.map * nalgebra::DVector::from_vec(theta);
        Ok(vector_out(py, b.as_slice().to_vec()))
    }

    /// The Slotine-Li regressor in base form: the columns `independent` of
    /// `robot.regressor(q, qd, qd_r, qdd_r)`, so that `Y_base @ values == Y @ robot.parameters()`.
    ///
    /// Parameters
    /// ----------
    /// robot : Robot
    ///     The arm these base parameters were computed for.
    /// q, qd, qd_r, qdd_r : array_like, shape (dof,) or (N, dof)
    ///     One state, or `N` states as rows (all four the same shape).
    ///
    /// Returns
    /// -------
    /// numpy.ndarray
    ///     Shape (dof, r), or (N, dof, r) for `N` rows (``.reshape(N * dof, r)`` stacks them for
    ///     least squares; see `identify`).
    ///
    /// Raises
    /// ------
    /// ShapeError
    ///     Wrong argument shapes, or a robot with a different number of parameters.
    #[pyo3(signature = (robot, q, qd, qd_r, qdd_r))]
    fn regressor<'py>(
        &self,
        py: Python<'py>,
        robot: PyRef<'py, Robot>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
        qd_r: &Bound<'py, PyAny>,
        qdd_r: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        self.check_robot(py, &robot)?;
        let args = robot.regressor_args(q, qd, qd_r, qdd_r)?;
        if args[0].count.is_none() {
            let y = robot.regressor_matrix(py, &args)?;
            let yb = y.select_columns(self.independent.iter());
            return Ok(matrix_out(py, &yb).into_any());
        }
        robot.regressor_rows(py, &args, Some(&self.independent))
    }

    /// Least-squares base parameters from measured motion and torque: stacks the base
    /// inverse-dynamics regressors ``Y_b(q_k, qd_k, qd_k, qdd_k)`` of the `N` rows into `W`
    /// (`N dof` x `r`) and solves ``W theta_b = tau`` (stacked the same way).
    ///
    /// ``std`` are the estimates' standard deviations ``sqrt(sigma^2 [(W^T W)^-1]_ii)`` with
    /// ``sigma^2 = |tau - W theta_b|^2 / (N dof - r)`` (independent torque errors of one variance);
    /// ``condition_number`` is ``s_max / s_min`` of `W`: far above 1e3 says the motion does not
    /// excite some combination (its deviation is large; infinite when none at all).
    ///
    /// Parameters
    /// ----------
    /// robot : Robot
    ///     The arm these base parameters were computed for.
    /// q, qd, qdd, tau : array_like, shape (N, dof)
    ///     Positions, velocities, accelerations and torques, one row per sample.
    ///
    /// Returns
    /// -------
    /// Identification
    ///     ``values`` (r,), ``std`` (r,), ``covariance`` (r, r), ``condition_number``,
    ///     ``residual_std``, ``rows`` (``N dof``) and ``names``.
    ///
    /// Raises
    /// ------
    /// ShapeError
    ///     Wrong shapes, a robot with a different number of parameters, or ``N dof <= r``.
    /// NonFiniteError
    ///
    /// Examples
    /// --------
    /// >>> arm = adaptarm.robots.pt01_arm()
    /// >>> bp = arm.base_parameters()
    /// >>> rng = np.random.default_rng(0)
    /// >>> q, qd, qdd = rng.uniform(-2, 2, (3, 50, 2))
    /// >>> fit = bp.identify(arm, q, qd, qdd, arm.rnea(q, qd, qdd))
    /// >>> bool(np.allclose(fit.values, bp.values))
    /// True
    #[pyo3(signature = (robot, q, qd, qdd, tau))]
    fn identify(
        &self,
        py: Python<'_>,
        robot: PyRef<'_, Robot>,
        q: &Bound<'_, PyAny>,
        qd: &Bound<'_, PyAny>,
        qdd: &Bound<'_, PyAny>,
        tau: &Bound<'_, PyAny>,
    ) -> PyResult<Identification> {
        self.check_robot(py, &robot)?;
        let n = robot.dynamics.dof();
        let q = rows("q", q, n, None)?;
        let (qd, qdd, tau) = (rows("qd", qd, n, Some(&q))?, rows("qdd", qdd, n, Some(&q))?, rows("tau", tau, n, Some(&q))?);
        let base = self.core();
        let dynamics = robot.dynamics.as_ref();
        let fit = py
            .detach(|| adaptarm_dynamics::identification::identify(dynamics, &base, &q.data, &qd.data, &qdd.data, &tau.data))
            .map_err(|e| to_py_err(py, e))?;
        Ok(Identification { fit, names: self.names.clone() })
    }

    fn __len__(&self) -> usize {
        self.independent.len()
    }

    fn __repr__(&self) -> String {
        format!("BaseParameters(count={}, num_parameters={})", self.independent.len(), self.num_parameters)
    }
}

/// Least-squares base parameters and how well the data determine them (`BaseParameters.identify`).
///
/// Attributes
/// ----------
/// values : numpy.ndarray
///     Shape (r,): the estimate of each base parameter.
/// std : numpy.ndarray
///     Shape (r,): its standard deviation (infinite where the data do not determine it).
/// covariance : numpy.ndarray
///     Shape (r, r): ``sigma^2 (W^T W)^-1``.
/// condition_number : float
///     ``s_max / s_min`` of the stacked regressor `W`.
/// residual_std : float
///     ``sigma``, the standard deviation of the torque residuals.
/// rows : int
///     Rows of `W` (``N dof``).
/// names : list of str
///     The base parameters' names.
#[pyclass(module = "adaptarm", frozen)]
pub struct Identification {
    fit: CoreIdentification,
    names: Vec<String>,
}

#[pymethods]
impl Identification {
    /// The estimate of each base parameter, shape (r,).
    #[getter]
    fn values<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vector_out(py, self.fit.values.clone())
    }

    /// The standard deviation of each estimate, shape (r,).
    #[getter]
    fn std<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vector_out(py, self.fit.std.clone())
    }

    /// The covariance of the estimate, shape (r, r).
    #[getter]
    fn covariance<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        matrix_out(py, &self.fit.covariance)
    }

    /// `s_max / s_min` of the stacked regressor.
    #[getter]
    fn condition_number(&self) -> f64 {
        self.fit.condition_number
    }

    /// The standard deviation of the torque residuals.
    #[getter]
    fn residual_std(&self) -> f64 {
        self.fit.residual_std
    }

    /// Rows of the stacked regressor (`N dof`).
    #[getter]
    fn rows(&self) -> usize {
        self.fit.rows
    }

    /// The base parameters' names.
    #[getter]
    fn names(&self) -> Vec<String> {
        self.names.clone()
    }

    fn __repr__(&self) -> String {
        format!(
            "Identification(count={}, rows={}, condition_number={:.3e}, residual_std={:.3e})",
            self.fit.values.len(),
            self.fit.rows,
            self.fit.condition_number,
            self.fit.residual_std
        )
    }
}
