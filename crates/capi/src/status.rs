//! Status codes, the thread-local last error message, and the guard every entry point runs in.
//!
//! Every `adaptarm_*` function that can fail returns an [`AdaptarmStatus`]; on anything but
//! `ADAPTARM_STATUS_OK` it first writes a message into this thread's last-error buffer
//! ([`adaptarm_last_error`]). A success leaves the buffer alone (as `errno`), so a successful
//! call, `step` above all, touches no heap. Every body runs inside [`std::panic::catch_unwind`]:
//! a panic becomes `ADAPTARM_STATUS_INTERNAL` with its message, never an unwind into C (which
//! would abort the process).

use std::cell::RefCell;
use std::ffi::{c_char, c_int};
use std::panic::{catch_unwind, AssertUnwindSafe};

use adaptarm_control::ControlError;
use adaptarm_sim::SimError;

/// What an `adaptarm_*` call did: `ADAPTARM_STATUS_OK` (0) or why it refused.
///
/// On anything but OK, `adaptarm_last_error()` has the message (what was wrong and what is
/// allowed) and the call changed nothing it was given, except where a function says otherwise.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum AdaptarmStatus {
    /// Success.
    Ok = 0,
    /// A NULL pointer where one is not allowed, an array of the wrong length, an index out of
    /// range, text that is not UTF-8, a state that is not a saved state of this controller.
    InvalidArgument = 1,
    /// NaN or infinity in an input (the message names the argument and the entry).
    NonFinite = 2,
    /// A step at a time that is not after the previous step's (or before the reset's).
    TimeNotIncreasing = 3,
    /// A step without `qd` where the controller's velocity source is the measured velocity.
    MissingVelocity = 4,
    /// A scenario that is not valid TOML or has mistakes (the message lists every one), or whose
    /// blocks refuse their gains.
    InvalidScenario = 5,
    /// A scenario file that cannot be read.
    Io = 6,
    /// The dynamics failed (e.g. a mass matrix that is not positive definite at this state).
    Dynamics = 7,
    /// A name longer than the buffer given (the length needed is returned all the same).
    BufferTooSmall = 8,
    /// A scenario with something the C interface does not offer (the message says what).
    Unsupported = 9,
    /// An internal error: a panic was caught (a bug; please report it). The handle it happened
    /// on refuses every call but free from then on.
    Internal = 10,
}

impl AdaptarmStatus {
    /// The code's name as in the header (`"ADAPTARM_STATUS_OK"`, ...).
    pub fn name(self) -> &'static str {
        let c = self.c_name();
        &c[..c.len() - 1]
    }

    /// [`AdaptarmStatus::name`] with a terminating NUL.
    fn c_name(self) -> &'static str {
        match self {
            AdaptarmStatus::Ok => "ADAPTARM_STATUS_OK\0",
            AdaptarmStatus::InvalidArgument => "ADAPTARM_STATUS_INVALID_ARGUMENT\0",
            AdaptarmStatus::NonFinite => "ADAPTARM_STATUS_NON_FINITE\0",
            AdaptarmStatus::TimeNotIncreasing => "ADAPTARM_STATUS_TIME_NOT_INCREASING\0",
            AdaptarmStatus::MissingVelocity => "ADAPTARM_STATUS_MISSING_VELOCITY\0",
            AdaptarmStatus::InvalidScenario => "ADAPTARM_STATUS_INVALID_SCENARIO\0",
            AdaptarmStatus::Io => "ADAPTARM_STATUS_IO\0",
            AdaptarmStatus::Dynamics => "ADAPTARM_STATUS_DYNAMICS\0",
            AdaptarmStatus::BufferTooSmall => "ADAPTARM_STATUS_BUFFER_TOO_SMALL\0",
            AdaptarmStatus::Unsupported => "ADAPTARM_STATUS_UNSUPPORTED\0",
            AdaptarmStatus::Internal => "ADAPTARM_STATUS_INTERNAL\0",
        }
    }

    const ALL: [AdaptarmStatus; 11] = [
        AdaptarmStatus::Ok,
        AdaptarmStatus::InvalidArgument,
        AdaptarmStatus::NonFinite,
        AdaptarmStatus::TimeNotIncreasing,
        AdaptarmStatus::MissingVelocity,
        AdaptarmStatus::InvalidScenario,
        AdaptarmStatus::Io,
        AdaptarmStatus::Dynamics,
        AdaptarmStatus::BufferTooSmall,
        AdaptarmStatus::Unsupported,
        AdaptarmStatus::Internal,
    ];
}

/// A refused call: its status and the message for [`adaptarm_last_error`].
#[derive(Debug)]
pub(crate) struct Failure {
    pub status: AdaptarmStatus,
    pub message: String,
}

impl Failure {
    pub fn new(status: AdaptarmStatus, message: impl Into<String>) -> Self {
        Failure { status, message: message.into() }
    }

    pub fn invalid(message: impl Into<String>) -> Self {
        Failure::new(AdaptarmStatus::InvalidArgument, message)
    }
}

impl From<ControlError> for Failure {
    fn from(e: ControlError) -> Self {
        let status = match &e {
            ControlError::Shape { .. } | ControlError::BadOption { .. } => AdaptarmStatus::InvalidArgument,
            ControlError::NonFinite { .. } => AdaptarmStatus::NonFinite,
            ControlError::TimeNotIncreasing { .. } => AdaptarmStatus::TimeNotIncreasing,
            ControlError::MissingVelocity => AdaptarmStatus::MissingVelocity,
            ControlError::Dynamics(_) => AdaptarmStatus::Dynamics,
        };
        Failure::new(status, e.to_string())
    }
}

/// A [`SimError`] from making a handle out of a scenario.
pub(crate) fn scenario_failure(e: SimError) -> Failure {
    let status = match &e {
        SimError::Io { .. } => AdaptarmStatus::Io,
        SimError::Invalid { .. } | SimError::Parse { .. } | SimError::Shape { .. } | SimError::BadOption { .. } | SimError::Control(_) | SimError::Dynamics(_) => AdaptarmStatus::InvalidScenario,
        _ => AdaptarmStatus::Internal,
    };
    Failure::new(status, e.to_string())
}

thread_local! {
    /// The last failure's message on this thread, NUL-terminated (empty: none yet).
    static LAST_ERROR: RefCell<Vec<u8>> = const { RefCell::new(Vec::new()) };
}

fn set_last_error(function: &str, message: &str) {
    let _ = LAST_ERROR.try_with(|cell| {
        if let Ok(mut buf) = cell.try_borrow_mut() {
            buf.clear();
            buf.extend(function.bytes().chain(": ".bytes()).chain(message.bytes()).filter(|&b| b != 0));
            buf.push(0);
        }
    });
}

fn panic_message(payload: &(dyn std::any::Any + Send)) -> String {
    adaptarm_sim::error::panic_message(payload).unwrap_or_else(|| "(a panic with no message)".to_string())
}

/// Runs the body of the entry point `function`: `Ok` gives `ADAPTARM_STATUS_OK`; a [`Failure`]
/// its status and message; a panic `ADAPTARM_STATUS_INTERNAL` and `on_panic()` (which marks the
/// handle it happened on unusable). No allocation on success.
pub(crate) fn guard(function: &'static str, on_panic: impl FnOnce(), body: impl FnOnce() -> Result<(), Failure>) -> AdaptarmStatus {
    match catch_unwind(AssertUnwindSafe(body)) {
        Ok(Ok(())) => AdaptarmStatus::Ok,
        Ok(Err(f)) => {
            set_last_error(function, &f.message);
            f.status
        }
        Err(payload) => {
            // the payload's own drop may panic too: keep that inside as well
            let message = catch_unwind(AssertUnwindSafe(|| panic_message(payload.as_ref()))).unwrap_or_default();
            let _ = catch_unwind(AssertUnwindSafe(move || drop(payload)));
            let _ = catch_unwind(AssertUnwindSafe(on_panic));
            set_last_error(function, &format!("internal error (a panic was caught; please report it): {message}; the handle refuses every call but free from now on"));
            AdaptarmStatus::Internal
        }
    }
}

/// The message of the last call that failed on this thread (`"function: what was wrong; allowed:
/// ..."`), NUL-terminated; `""` if none has.
///
/// The pointer stays valid until the next call that fails on this thread (a successful call
/// leaves the message alone). Never NULL; do not free it.
#[no_mangle]
pub extern "C" fn adaptarm_last_error() -> *const c_char {
    static EMPTY: [u8; 1] = [0];
    LAST_ERROR
        .try_with(|cell| match cell.try_borrow() {
            Ok(buf) if !buf.is_empty() => buf.as_ptr().cast::<c_char>(),
            _ => EMPTY.as_ptr().cast::<c_char>(),
        })
        .unwrap_or(EMPTY.as_ptr().cast::<c_char>())
}

/// The length in bytes of `adaptarm_last_error()` (without the terminating NUL).
#[no_mangle]
pub extern "C" fn adaptarm_last_error_length() -> usize {
    LAST_ERROR.try_with(|cell| cell.try_borrow().map(|b| b.len().saturating_sub(1)).unwrap_or(0)).unwrap_or(0)
}

/// The name of a status code as in this header (`"ADAPTARM_STATUS_OK"`, ...), or
/// `"ADAPTARM_STATUS_UNKNOWN"` for a number that is not one. Never NULL; static.
#[no_mangle]
pub extern "C" fn adaptarm_status_name(status: c_int) -> *const c_char {
    let name = AdaptarmStatus::ALL.iter().find(|s| **s as c_int == status).map_or("ADAPTARM_STATUS_UNKNOWN\0", |s| s.c_name());
    name.as_ptr().cast::<c_char>()
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::ffi::CStr;

    fn last() -> String {
        // SAFETY: adaptarm_last_error never returns NULL and its text is NUL-terminated
        unsafe { CStr::from_ptr(adaptarm_last_error()) }.to_string_lossy().into_owned()
    }

    #[test]
    fn a_panic_becomes_an_internal_error_with_its_message() {
        let mut marked = false;
        let s = guard("adaptarm_test", || marked = true, || panic!("boom {}", 7));
        assert_eq!(s, AdaptarmStatus::Internal);
        assert!(marked);
        let m = last();
        assert!(m.starts_with("adaptarm_test: internal error") && m.contains("boom 7"), "{m}");
        assert_eq!(adaptarm_last_error_length(), m.len());
    }

    #[test]
    fn a_success_leaves_the_last_error_alone() {
        assert_eq!(guard("adaptarm_a", || {}, || Err(Failure::invalid("q is NULL"))), AdaptarmStatus::InvalidArgument);
        assert_eq!(guard("adaptarm_b", || {}, || Ok(())), AdaptarmStatus::Ok);
        assert_eq!(last(), "adaptarm_a: q is NULL");
    }

    #[test]
    fn every_status_has_its_header_name() {
        for s in AdaptarmStatus::ALL {
            // SAFETY: static NUL-terminated strings
            let n = unsafe { CStr::from_ptr(adaptarm_status_name(s as c_int)) };
            assert_eq!(n.to_str().unwrap(), s.name());
        }
        // SAFETY: as above
        assert_eq!(unsafe { CStr::from_ptr(adaptarm_status_name(99)) }.to_str().unwrap(), "ADAPTARM_STATUS_UNKNOWN");
    }
}
