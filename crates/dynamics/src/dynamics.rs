//! The interface every arm model offers: a URDF tree ([`crate::Model`]) and the papers' closed-form
//! arms ([`crate::Kco89Arm`], [`crate::Pt01Arm`]) alike.
//!
//! Everything downstream (controllers, adaptation laws, observers, the simulator, the Python
//! package) talks to an arm only through this trait, so a controller written once runs on any arm.

use nalgebra::DMatrix;

use crate::error::DynamicsError;
use crate::model::Model;
use crate::workspace::Workspace;

/// Rigid-arm dynamics `H(q) q'' + C(q, q') q' + G(q) + F(q') = tau`, linear in a parameter vector
/// `theta`: `Y(q, q', q'_r, q''_r) theta = H(q) q''_r + C(q, q') q'_r + G(q) + F(q'_r)`.
///
/// `C` is always the Christoffel form (`x^T (H' - 2C) x = 0`). Every method checks the lengths and
/// finiteness of its arguments and the shapes of its outputs, writes into caller-owned outputs and a
/// caller-owned [`Workspace`] (made once by [`Dynamics::workspace`]) and allocates nothing.
///
/// # Errors
///
/// Every method returns [`DynamicsError::Shape`] for an argument or output of the wrong size and
/// [`DynamicsError::NonFiniteInput`] for NaN or infinity in an argument;
/// [`Dynamics::forward_dynamics`] also returns [`DynamicsError::SingularMassMatrix`].
pub trait Dynamics: Send + Sync + std::fmt::Debug {
    /// Number of joints `n`.
    fn dof(&self) -> usize;

    /// The joint names, in index order.
    fn joint_names(&self) -> &[String];

    /// Number of parameters `p` (length of `theta`).
    fn num_parameters(&self) -> usize;

    /// The true parameter vector `theta` (length `p`).
    fn parameters(&self) -> Vec<f64>;

    /// One name per parameter.
    fn parameter_names(&self) -> Vec<String>;

    /// [`Dynamics::parameter_names`], shared: an arm that keeps its names behind an `Arc` (a
    /// base-parameter arm) hands out that `Arc`, so every run of one robot carries one copy of
    /// them (the Panda's 43 base names, each a sum of standard names).
    fn shared_parameter_names(&self) -> std::sync::Arc<Vec<String>> {
        std::sync::Arc::new(self.parameter_names())
    }

    /// The joints' effort limits (N m or N) as the description gives them (`inf` where it gives
    /// none); `None` for an arm with no description of its actuators (the closed-form arms).
    fn effort_limits(&self) -> Option<Vec<f64>> {
        None
    }

    /// The joints' velocity limits (rad/s or m/s, `inf` where none is given); `None` as for
    /// [`Dynamics::effort_limits`].
    fn velocity_limits(&self) -> Option<Vec<f64>> {
        None
    }

    /// Scratch space for this arm's algorithms; make it once, reuse it for every call.
    fn workspace(&self) -> Workspace;

    /// The kinematic tree behind this arm, whose frames ([`crate::frames`]) give placements,
    /// Jacobians and bias accelerations with this arm's workspace; `None` (the default) for an
    /// arm without one (the closed-form arms). A [`Model`] is its own; a wrapper that keeps the
    /// kinematics (a base-parameter arm) passes its inner arm's on.
    fn kinematics(&self) -> Option<&Model> {
        None
    }

    /// Inverse dynamics `tau = H(q) q'' + C(q, q') q' + G(q) + F(q')`.
    fn rnea(&self, ws: &mut Workspace, q: &[f64], qd: &[f64], qdd: &[f64], tau: &mut [f64]) -> Result<(), DynamicsError>;

    /// The joint-space mass matrix `H(q)` (n x n, symmetric positive definite).
    fn mass_matrix(&self, ws: &mut Workspace, q: &[f64], h: &mut DMatrix<f64>) -> Result<(), DynamicsError>;

    /// The Christoffel Coriolis matrix `C(q, q')`, `C_ij = sum_k Gamma_ijk q'_k` (n x n).
    fn coriolis_matrix(&self, ws: &mut Workspace, q: &[f64], qd: &[f64], c: &mut DMatrix<f64>) -> Result<(), DynamicsError>;

    /// The gravity torque `G(q)`.
    fn gravity(&self, ws: &mut Workspace, q: &[f64], g: &mut [f64]) -> Result<(), DynamicsError>;

    /// Forward dynamics `q'' = H(q)^-1 (tau - C(q, q') q' - G(q) - F(q'))`.
    fn forward_dynamics(&self, ws: &mut Workspace, q: &[f64], qd: &[f64], tau: &[f64], qdd: &mut [f64]) -> Result<(), DynamicsError>;

    /// Kinetic energy `q'^T H(q) q' / 2` (rotor inertia included).
    fn kinetic_energy(&self, ws: &mut Workspace, q: &[f64], qd: &[f64]) -> Result<f64, DynamicsError>;

    /// Potential energy `U(q)` with `dU/dq = G(q)`, zero at the root's origin.
    fn potential_energy(&self, ws: &mut Workspace, q: &[f64]) -> Result<f64, DynamicsError>;

    /// The base-parameter set this arm's parameters are, for an arm re-parameterised by its base
    /// parameters ([`crate::base_parameters::BaseParameterArm`]): `parameters() = map theta_std`.
    /// `None` (the default) for an arm in its own parameters.
    fn base_parameters(&self) -> Option<&crate::base_parameters::BaseParameters> {
        None
    }

    /// The Slotine-Li regressor: `Y(q, q', q'_r, q''_r) theta = H(q) q''_r + C(q, q') q'_r + G(q) + F(q'_r)`
    /// (n x p). With `q'_r = q'`, `q''_r = q''` it is the inverse-dynamics regressor.
    #[allow(clippy::too_many_arguments)]
    fn regressor(
        &self,
        ws: &mut Workspace,
        q: &[f64],
        qd: &[f64],
        qd_r: &[f64],
        qdd_r: &[f64],
        y: &mut DMatrix<f64>,
    ) -> Result<(), DynamicsError>;

    /// Chosen columns of the Slotine-Li regressor: standard column `k` goes to column
    /// `column_map[k]` of `y`, or nowhere when that is [`crate::regressor::SKIP`] (`column_map` is
    /// `p` long; `y` is n x the number of kept columns). A base-parameter arm uses it to write its
    /// regressor without a full-size one.
    ///
    /// The default computes the full regressor into the workspace's full-size scratch (sized by
    /// the wrapper's `workspace()`) and copies the kept columns.
    #[allow(clippy::too_many_arguments)]
    fn regressor_columns(
        &self,
        ws: &mut Workspace,
        q: &[f64],
        qd: &[f64],
        qd_r: &[f64],
        qdd_r: &[f64],
        column_map: &[usize],
        y: &mut DMatrix<f64>,
    ) -> Result<(), DynamicsError> {
        let mut full = std::mem::replace(&mut ws.y_full, DMatrix::zeros(0, 0));
        if full.nrows() != self.dof() || full.ncols() != self.num_parameters() {
            full = DMatrix::zeros(self.dof(), self.num_parameters());
        }
        let result = self.regressor(ws, q, qd, qd_r, qdd_r, &mut full);
        if result.is_ok() {
            crate::base_parameters::copy_mapped_columns(&full, column_map, y)?;
        }
        ws.y_full = full;
        result
    }

    /// The momentum regressor: `Y_p(q, q') theta = H(q) q'` (n x p).
    fn momentum_regressor(&self, ws: &mut Workspace, q: &[f64], qd: &[f64], y: &mut DMatrix<f64>) -> Result<(), DynamicsError>;

    /// The regressor of the acceleration-free remainder of the dynamics:
    /// `Y_g(q, q') theta = G(q) - C(q, q')^T q' + F(q')`, so that
    /// `tau = d/dt (Y_p theta) + Y_g theta` (n x p).
    ///
    /// # Math
    ///
    /// `H' = C + C^T` gives `H q'' + C q' = d/dt(H q') - C^T q'`, and `C^T q' = dT/dq` with `T` the
    /// kinetic energy, so the filtered torque of composite adaptation needs no acceleration.
    fn gravity_coriolis_transpose_regressor(
        &self,
        ws: &mut Workspace,
        q: &[f64],
        qd: &[f64],
        y: &mut DMatrix<f64>,
    ) -> Result<(), DynamicsError>;
}
