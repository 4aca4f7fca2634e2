//! Kinetic and potential energy of a kinematic tree.
//!
//! # Math
//!
//! ```text
//! T = sum_i v_i^T I_i v_i / 2 + sum_j I_a,j q'_j^2 / 2 = q'^T H(q) q' / 2
//! U = -g . sum_i m_i p_c,i = -g . sum_i (m_i r_i + E_i^T h_i)      (p_c,i: world centre of mass)
//! ```
//! so that `dU/dq = G(q)`.
//!
//! # References
//!
//! Featherstone 2008, *Rigid Body Dynamics Algorithms*, ch. 2.13 and 5.

use nalgebra::Vector3;

use crate::coriolis::update_velocities;
use crate::model::Model;
use crate::rnea::{update_transforms, update_world_transforms};
use crate::workspace::Workspace;

/// `T(q, q')` (no argument checks).
pub(crate) fn kinetic_energy(model: &Model, ws: &mut Workspace, q: &[f64], qd: &[f64]) -> f64 {
    update_transforms(model, ws, q);
    update_velocities(model, ws, qd);
    let mut t = 0.0;
    for (i, joint) in model.joints.iter().enumerate() {
        // T += v_i^T I_i v_i / 2 + I_a q'^2 / 2
        t += joint.inertia.kinetic_energy(&ws.v[i]) + 0.5 * model.rotor_inertia[i] * qd[i] * qd[i];
    }
    t
}

/// `U(q)` (no argument checks).
pub(crate) fn potential_energy(model: &Model, ws: &mut Workspace, q: &[f64]) -> f64 {
    update_transforms(model, ws, q);
    update_world_transforms(model, ws);
    let mut first_moment = Vector3::zeros();
    for (i, joint) in model.joints.iter().enumerate() {
        let x = &ws.x_world[i];
        // m p_c = m r + E^T h  (world coordinates)
        first_moment += x.trans * joint.inertia.mass + x.rot.tr_mul(&joint.inertia.h);
    }
    -model.gravity.dot(&first_moment)
}
