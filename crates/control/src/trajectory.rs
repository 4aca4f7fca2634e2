//! Desired joint trajectories `q_d(t), q'_d(t), q''_d(t)`.

/// A desired motion, evaluated at any time without allocation.
pub trait Trajectory: Send + Sync + std::fmt::Debug {
    /// Number of joints.
    fn dof(&self) -> usize;

    /// `q_d(t)`, `q'_d(t)`, `q''_d(t)` into the three slices (each `dof` long).
    fn evaluate(&self, t: f64, q_d: &mut [f64], qd_d: &mut [f64], qdd_d: &mut [f64]);
}
