//! Caller-owned scratch space for the algorithms (Pinocchio's `Data`): sized once for a model, then
//! reused, so that no algorithm allocates after set-up and a batch of runs needs no locks.

use nalgebra::DMatrix;

use crate::spatial::{ArticulatedInertia, Force, Motion, SpatialInertia, Transform};

/// Per-body and per-joint buffers for one arm. Make it with [`crate::Dynamics::workspace`]; its
/// contents after a call are an implementation detail.
#[derive(Clone, Debug)]
pub struct Workspace {
    /// `^i X_parent(i)` at the current `q`.
    pub(crate) x_up: Vec<Transform>,
    /// `^i X_0`: from world (root) coordinates to body `i` coordinates.
    pub(crate) x_world: Vec<Transform>,
    /// Body velocities `v_i` (body coordinates; world coordinates in the ABA).
    pub(crate) v: Vec<Motion>,
    /// Body reference velocities `J_i q'_r` (body coordinates).
    pub(crate) w: Vec<Motion>,
    /// Body (reference) accelerations (in the ABA: `c_i`, then `a_i`, world coordinates).
    pub(crate) a: Vec<Motion>,
    /// Body forces.
    pub(crate) f: Vec<Force>,
    /// Composite inertias.
    pub(crate) ic: Vec<SpatialInertia>,
    /// Time derivatives of (composite) inertias, world coordinates (Coriolis matrix).
    pub(crate) dic: Vec<SpatialInertia>,
    /// Articulated-body inertias `I^A_i` (ABA, world coordinates).
    pub(crate) ia: Vec<ArticulatedInertia>,
    /// `U_i = I^A_i S_i` (ABA, world coordinates).
    pub(crate) u_aba: Vec<Force>,
    /// Regressor blocks `A_i` (6 x 10), world coordinates.
    pub(crate) blocks: Vec<crate::regressor::Block>,
    /// Joint projection vectors in world coordinates (`S_j`, or `v_j x S_j`).
    pub(crate) proj: Vec<Motion>,
    /// An n x n scratch matrix (mass matrix, its factor).
    pub(crate) mat: DMatrix<f64>,
    /// Scratch vectors of length n.
    pub(crate) vec_a: Vec<f64>,
    pub(crate) vec_b: Vec<f64>,
    pub(crate) vec_c: Vec<f64>,
    /// A full-size regressor, for wrappers that reduce it (base parameters).
    pub(crate) y_full: DMatrix<f64>,
}

impl Workspace {
    /// Buffers for an arm with `n` bodies (joints).
    pub fn new(n: usize) -> Self {
        Workspace {
            x_up: vec![Transform::IDENTITY; n],
            x_world: vec![Transform::IDENTITY; n],
            v: vec![Motion::ZERO; n],
            w: vec![Motion::ZERO; n],
            a: vec![Motion::ZERO; n],
            f: vec![Force::ZERO; n],
            ic: vec![SpatialInertia::ZERO; n],
            dic: vec![SpatialInertia::ZERO; n],
            ia: vec![ArticulatedInertia::ZERO; n],
            u_aba: vec![Force::ZERO; n],
            blocks: vec![crate::regressor::Block::default(); n],
            proj: vec![Motion::ZERO; n],
            mat: DMatrix::zeros(n, n),
            vec_a: vec![0.0; n],
            vec_b: vec![0.0; n],
            vec_c: vec![0.0; n],
            y_full: DMatrix::zeros(0, 0),
        }
    }

    /// The number of bodies this workspace is sized for.
    pub fn len(&self) -> usize {
        self.x_up.len()
    }

    /// Whether it is sized for no body at all.
    pub fn is_empty(&self) -> bool {
        self.x_up.is_empty()
    }
}
