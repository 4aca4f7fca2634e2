//! How far a run has got, readable from another thread while it runs (for progress bars of long
//! runs), and a request to stop it (Ctrl-C): the engine writes the step count and reads the
//! request once per control step, two relaxed atomic operations, nothing more.

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

/// Control steps done and the run's total, shared between the running engine and an observer,
/// and the observer's request to stop.
#[derive(Debug, Default)]
pub struct RunProgress {
    done: AtomicUsize,
    total: AtomicUsize,
    cancel: AtomicBool,
}

impl RunProgress {
    /// A counter at zero of zero.
    pub fn new() -> Self {
        RunProgress::default()
    }

    /// Called by the engine: the run has `total` control steps.
    pub fn start(&self, total: usize) {
        self.total.store(total, Ordering::Relaxed);
        self.done.store(0, Ordering::Relaxed);
    }

    /// Called by the engine: `done` control steps are complete.
    #[inline]
    pub fn set(&self, done: usize) {
        self.done.store(done, Ordering::Relaxed);
    }

    /// Asks the run to stop: it ends after the control step under way with
    /// [`crate::SimError::Cancelled`], which carries every row logged until then.
    pub fn cancel(&self) {
        self.cancel.store(true, Ordering::Relaxed);
    }

    /// Whether [`RunProgress::cancel`] was called.
    #[inline]
    pub fn is_cancelled(&self) -> bool {
        self.cancel.load(Ordering::Relaxed)
    }

    /// `(done, total)` control steps; `(0, 0)` before the run starts.
    pub fn get(&self) -> (usize, usize) {
        (self.done.load(Ordering::Relaxed), self.total.load(Ordering::Relaxed))
    }

    /// The fraction done, in `[0, 1]` (0 before the run starts).
    pub fn fraction(&self) -> f64 {
        let (done, total) = self.get();
        if total == 0 {
            0.0
        } else {
            (done as f64 / total as f64).min(1.0)
        }
    }
}
