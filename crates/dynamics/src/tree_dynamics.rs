//! [`Dynamics`] for a kinematic tree ([`Model`]): argument checks, then the algorithm of each file
//! (`rnea.rs`, `crba.rs`, `coriolis.rs`, `aba.rs`, `forward_dynamics.rs`, `energy.rs`, `regressor.rs`).

use nalgebra::DMatrix;

use crate::coriolis::{polarised_pass, update_velocities};
use crate::dynamics::Dynamics;
use crate::error::{check_matrix, check_vector, DynamicsError};
use crate::model::Model;
use crate::rnea::{rnea_into, update_transforms, Terms};
use crate::workspace::Workspace;
use crate::{aba, coriolis, crba, energy, forward_dynamics, regressor};

impl Model {
    fn check_workspace(&self, ws: &Workspace) -> Result<(), DynamicsError> {
        if ws.len() != self.dof() {
            return Err(DynamicsError::Shape {
                argument: "workspace".into(),
                expected: format!("a workspace for {} bodies", self.dof()),
                actual: format!("a workspace for {} bodies", ws.len()),
            });
        }
        Ok(())
    }

    fn check_state(&self, ws: &Workspace, args: &[(&str, &[f64])]) -> Result<(), DynamicsError> {
        self.check_workspace(ws)?;
        for (name, x) in args {
            check_vector(name, x, self.dof())?;
        }
        Ok(())
    }

    /// `H(q) z + C(q, x) y + G(q)` without rotor inertia or friction: the rigid-body part of the
    /// Slotine-Li torque `Y(q, x, y, z) theta`, by one polarised Newton-Euler pass (see `coriolis.rs`).
    ///
    /// # Errors
    ///
    /// As every [`Dynamics`] method.
    pub fn slotine_li_torque(&self, ws: &mut Workspace, q: &[f64], qd: &[f64], qd_r: &[f64], qdd_r: &[f64], tau: &mut [f64]) -> Result<(), DynamicsError> {
        self.check_state(ws, &[("q", q), ("qd", qd), ("qd_r", qd_r), ("qdd_r", qdd_r)])?;
        check_output("tau", tau, self.dof())?;
        update_transforms(self, ws, q);
        update_velocities(self, ws, qd);
        polarised_pass(self, ws, qd, qd_r, Some(qdd_r), true, tau);
        Ok(())
    }

    /// Forward dynamics `q'' = H(q)^-1 (tau - C(q, q') q' - G(q) - F(q'))` by the inertia-matrix
    /// method (CRBA, RNEA and a Cholesky factorisation, forward_dynamics.rs) instead of the
    /// articulated-body algorithm that [`Dynamics::forward_dynamics`] uses: the same result to
    /// rounding, kept as an independent check and for callers that want `H` factorised.
    ///
    /// # Errors
    ///
    /// As [`Dynamics::forward_dynamics`]; a [`DynamicsError::SingularMassMatrix`] names the first
    /// Cholesky pivot (from the root) that is not positive.
    pub fn forward_dynamics_crba(&self, ws: &mut Workspace, q: &[f64], qd: &[f64], tau: &[f64], qdd: &mut [f64]) -> Result<(), DynamicsError> {
        self.check_state(ws, &[("q", q), ("qd", qd), ("tau", tau)])?;
        check_output("qdd", qdd, self.dof())?;
        forward_dynamics::forward_dynamics_into(self, ws, q, qd, tau, qdd)
    }
}

/// Checks an output slice's length (its contents may be anything).
fn check_output(name: &str, x: &[f64], n: usize) -> Result<(), DynamicsError> {
    if x.len() != n {
        return Err(DynamicsError::Shape { argument: name.into(), expected: format!("({n},)"), actual: format!("({},)", x.len()) });
    }
    Ok(())
}

impl Dynamics for Model {
    fn dof(&self) -> usize {
        self.joints.len()
    }

    fn joint_names(&self) -> &[String] {
        &self.joint_names
    }

    fn num_parameters(&self) -> usize {
        Model::num_parameters(self)
    }

    fn parameters(&self) -> Vec<f64> {
        Model::parameters(self)
    }

    fn parameter_names(&self) -> Vec<String> {
        Model::parameter_names(self)
    }

    fn effort_limits(&self) -> Option<Vec<f64>> {
        Some(self.joints.iter().map(|j| j.effort_limit).collect())
    }

    fn velocity_limits(&self) -> Option<Vec<f64>> {
        Some(self.joints.iter().map(|j| j.velocity_limit).collect())
    }

    fn workspace(&self) -> Workspace {
        Workspace::new(self.dof())
    }

    fn kinematics(&self) -> Option<&Model> {
        Some(self)
    }

    fn rnea(&self, ws: &mut Workspace, q: &[f64], qd: &[f64], qdd: &[f64], tau: &mut [f64]) -> Result<(), DynamicsError> {
        self.check_state(ws, &[("q", q), ("qd", qd), ("qdd", qdd)])?;
        check_output("tau", tau, self.dof())?;
        rnea_into(self, ws, q, qd, qdd, Terms { gravity: true, joint_extras: true }, tau);
        Ok(())
    }

    fn mass_matrix(&self, ws: &mut Workspace, q: &[f64], h: &mut DMatrix<f64>) -> Result<(), DynamicsError> {
        self.check_state(ws, &[("q", q)])?;
        check_matrix("H", h, self.dof(), self.dof())?;
        crba::mass_matrix_into(self, ws, q, h);
        Ok(())
    }

    fn coriolis_matrix(&self, ws: &mut Workspace, q: &[f64], qd: &[f64], c: &mut DMatrix<f64>) -> Result<(), DynamicsError> {
        self.check_state(ws, &[("q", q), ("qd", qd)])?;
        check_matrix("C", c, self.dof(), self.dof())?;
        coriolis::coriolis_matrix_into(self, ws, q, qd, c);
        Ok(())
    }

    fn gravity(&self, ws: &mut Workspace, q: &[f64], g: &mut [f64]) -> Result<(), DynamicsError> {
        self.check_state(ws, &[("q", q)])?;
        check_output("G", g, self.dof())?;
        let mut zero = std::mem::take(&mut ws.vec_c);
        zero.iter_mut().for_each(|v| *v = 0.0);
        rnea_into(self, ws, q, &zero, &zero, Terms { gravity: true, joint_extras: false }, g);
        ws.vec_c = zero;
        Ok(())
    }

    fn forward_dynamics(&self, ws: &mut Workspace, q: &[f64], qd: &[f64], tau: &[f64], qdd: &mut [f64]) -> Result<(), DynamicsError> {
        self.check_state(ws, &[("q", q), ("qd", qd), ("tau", tau)])?;
        check_output("qdd", qdd, self.dof())?;
        aba::aba_into(self, ws, q, qd, tau, qdd)
    }

    fn kinetic_energy(&self, ws: &mut Workspace, q: &[f64], qd: &[f64]) -> Result<f64, DynamicsError> {
        self.check_state(ws, &[("q", q), ("qd", qd)])?;
        Ok(energy::kinetic_energy(self, ws, q, qd))
    }

    fn potential_energy(&self, ws: &mut Workspace, q: &[f64]) -> Result<f64, DynamicsError> {
        self.check_state(ws, &[("q", q)])?;
        Ok(energy::potential_energy(self, ws, q))
    }

    fn regressor(&self, ws: &mut Workspace, q: &[f64], qd: &[f64], qd_r: &[f64], qdd_r: &[f64], y: &mut DMatrix<f64>) -> Result<(), DynamicsError> {
        self.check_state(ws, &[("q", q), ("qd", qd), ("qd_r", qd_r), ("qdd_r", qdd_r)])?;
        check_matrix("Y", y, self.dof(), Model::num_parameters(self))?;
        regressor::slotine_li_into(self, ws, q, qd, qd_r, qdd_r, y, None);
        Ok(())
    }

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
        self.check_state(ws, &[("q", q), ("qd", qd), ("qd_r", qd_r), ("qdd_r", qdd_r)])?;
        crate::base_parameters::check_column_map(column_map, Model::num_parameters(self), y)?;
        check_matrix("Y", y, self.dof(), y.ncols())?;
        y.as_mut_slice().fill(0.0);
        regressor::slotine_li_into(self, ws, q, qd, qd_r, qdd_r, y, Some(column_map));
        Ok(())
    }

    fn momentum_regressor(&self, ws: &mut Workspace, q: &[f64], qd: &[f64], y: &mut DMatrix<f64>) -> Result<(), DynamicsError> {
        self.check_state(ws, &[("q", q), ("qd", qd)])?;
        check_matrix("Y_p", y, self.dof(), Model::num_parameters(self))?;
        regressor::momentum_into(self, ws, q, qd, y);
        Ok(())
    }

    fn gravity_coriolis_transpose_regressor(&self, ws: &mut Workspace, q: &[f64], qd: &[f64], y: &mut DMatrix<f64>) -> Result<(), DynamicsError> {
        self.check_state(ws, &[("q", q), ("qd", qd)])?;
        check_matrix("Y_g", y, self.dof(), Model::num_parameters(self))?;
        regressor::gravity_coriolis_transpose_into(self, ws, q, qd, y);
        Ok(())
    }
}
