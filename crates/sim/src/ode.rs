//! The interface the integrators work on: a first-order system `x' = f(t, x)` on a flat state
//! vector.

use crate::error::StepError;

/// A first-order ordinary differential equation `x' = f(t, x)`, `x` in `R^dim`.
///
/// `derivative` may keep scratch space in `self` (hence `&mut self`) but must not allocate.
pub trait OdeSystem {
    /// Length of the state vector.
    fn dim(&self) -> usize;

    /// `dx = f(t, x)`.
    ///
    /// # Errors
    ///
    /// A [`StepError`] when `f` cannot be evaluated (a non-finite input, a singular mass matrix).
    fn derivative(&mut self, t: f64, x: &[f64], dx: &mut [f64]) -> Result<(), StepError>;
}

/// An [`OdeSystem`] from a closure `f(t, x, dx)`, for tests and small problems.
pub struct FnSystem<F: FnMut(f64, &[f64], &mut [f64])> {
    /// Length of the state.
    pub dim: usize,
    /// The right-hand side.
    pub f: F,
    /// Number of evaluations made so far.
    pub evaluations: u64,
}

impl<F: FnMut(f64, &[f64], &mut [f64])> FnSystem<F> {
    /// The system `x' = f(t, x)` of dimension `dim`.
    pub fn new(dim: usize, f: F) -> Self {
        FnSystem { dim, f, evaluations: 0 }
    }
}

impl<F: FnMut(f64, &[f64], &mut [f64])> OdeSystem for FnSystem<F> {
    fn dim(&self) -> usize {
        self.dim
    }

    fn derivative(&mut self, t: f64, x: &[f64], dx: &mut [f64]) -> Result<(), StepError> {
        self.evaluations += 1;
        (self.f)(t, x, dx);
        Ok(())
    }
}
