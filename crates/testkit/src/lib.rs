//! # adaptarm-testkit
//!
//! Helpers the crates' tests and benchmarks share (a dev-dependency only, never published):
//!
//! * [`CountingAllocator`] and [`count_allocations`]: how many heap allocations a piece of code
//!   makes, for the tests that hold the hot paths to none after set-up. A test binary installs
//!   the allocator with
//!   `#[global_allocator] static GLOBAL: CountingAllocator = CountingAllocator;`.
//! * [`example_robot_data_dir`], [`panda_urdf`]: where the robots of `example-robot-data` (PyPI)
//!   are, for the tests against real robot descriptions and the benchmarks.
//! * [`sin_cos`]: the 1-ulp check of the vectorisable `sin_cos` implementations, and
//!   [`ulps`](sin_cos::ulps).

pub mod sin_cos;

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::path::PathBuf;

/// The system allocator, counting the allocations (and reallocations) of each thread while that
/// thread is inside [`count_allocations`].
pub struct CountingAllocator;

thread_local! {
    // per thread, so that the harness's other threads, and tests counting at the same time, do
    // not see each other's allocations; `const` cells have no destructor to run at thread exit
    static COUNTING: Cell<bool> = const { Cell::new(false) };
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

fn bump() {
    // `try_with`: an allocation while the thread's locals are being torn down is not counted
    if COUNTING.try_with(Cell::get).unwrap_or(false) {
        let _ = ALLOCATIONS.try_with(|a| a.set(a.get() + 1));
    }
}

// SAFETY: every call is passed to `System` unchanged; the counting touches only thread-local cells.
unsafe impl GlobalAlloc for CountingAllocator {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        bump();
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        bump();
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

/// Runs `f` and returns how many allocations it made on this thread, and its result. Counts only
/// where the test binary's global allocator is a [`CountingAllocator`] (else always 0: check
/// that a `Vec` counts, as the tests do).
pub fn count_allocations<T>(f: impl FnOnce() -> T) -> (usize, T) {
    let before = ALLOCATIONS.with(Cell::get);
    let was = COUNTING.with(|c| c.replace(true));
    let out = f();
    COUNTING.with(|c| c.set(was));
    (ALLOCATIONS.with(Cell::get) - before, out)
}

/// The `robots` folder of example-robot-data: `ADAPTARM_ROBOTS_DIR` when set, else the copy the
/// PyPI package installs under `<site-packages>/cmeel.prefix` of `python3`. `None` where neither
/// exists.
pub fn example_robot_data_dir() -> Option<PathBuf> {
    if let Some(dir) = std::env::var_os("ADAPTARM_ROBOTS_DIR") {
        return Some(PathBuf::from(dir));
    }
    let out = std::process::Command::new("python3")
        .args(["-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"])
        .output()
        .ok()?;
    let site = PathBuf::from(String::from_utf8_lossy(&out.stdout).trim());
    let dir = site.join("cmeel.prefix").join("share").join("example-robot-data").join("robots");
    dir.is_dir().then_some(dir)
}

/// The Franka Panda's URDF: `ADAPTARM_PANDA_URDF` when set, else example-robot-data's.
pub fn panda_urdf() -> Option<PathBuf> {
    if let Some(p) = std::env::var_os("ADAPTARM_PANDA_URDF") {
        return Some(PathBuf::from(p));
    }
    let p = example_robot_data_dir()?.join("panda_description").join("urdf").join("panda.urdf");
    p.exists().then_some(p)
}
