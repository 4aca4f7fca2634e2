//! `adaptarm.BaseParameters`: a minimal identifiable parameter set of one arm.

use adaptarm_dynamics::base_parameters::BaseParameters as CoreBase;
use nalgebra::DMatrix;
use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;

use crate::convert::{matrix_out, vector, vector_out};
use crate::errors::shape_error;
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
        BaseParameters { independent: bp.independent, map: bp.map, values: bp.values, names: bp.names, num_parameters }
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
    /// q, qd, qd_r, qdd_r : array_like, shape (dof,)
    ///
    /// Returns
    /// -------
    /// numpy.ndarray
    ///     Shape (dof, r).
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
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        self.check_robot(py, &robot)?;
        let y = robot.regressor_matrix(py, q, qd, qd_r, qdd_r)?;
        let yb = y.select_columns(self.independent.iter());
        Ok(matrix_out(py, &yb))
    }

    fn __len__(&self) -> usize {
        self.independent.len()
    }

    fn __repr__(&self) -> String {
        format!("BaseParameters(count={}, num_parameters={})", self.independent.len(), self.num_parameters)
    }
}
