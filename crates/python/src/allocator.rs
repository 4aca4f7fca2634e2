//! The module's allocator settings: mimalloc's purge delay, raised so that the memory a batch
//! frees is reused by the next batch instead of being given back to the system and faulted in
//! again.
//!
//! mimalloc gives freed pages back to the system (`madvise`) `purge_delay` milliseconds after
//! they are freed (1,000 by default, 10x that for whole arenas). A Python loop of batches frees
//! one batch's runs (its logs, a few MB per thousand short runs) when the next batch's results
//! replace them, about a batch later: with the default, a batch of 2,000 short Panda runs took
//! about 1,800 page faults (the kernel zeroing each page: 5-7 % of its profile), with 10 s about
//! 50 (thirteenth session, `perf stat -e page-faults`). Memory freed and not reused within 10 s
//! still goes back to the system. A `MIMALLOC_PURGE_DELAY` (or its old name `MIMALLOC_RESET_DELAY`)
//! in the environment is the user's choice and is kept.

use std::ffi::{c_char, c_long, c_void, CStr};

/// The purge delay set at import, in milliseconds.
pub(crate) const PURGE_DELAY_MS: c_long = 10_000;

extern "C" {
    // mimalloc's own listing of its options (mimalloc.h; the Rust bindings do not declare it)
    fn mi_options_print_out(out: libmimalloc_sys::mi_output_fun, arg: *mut c_void);
}

/// Appends mimalloc's message to the `String` behind `arg`.
unsafe extern "C" fn collect(msg: *const c_char, arg: *mut c_void) {
    if msg.is_null() || arg.is_null() {
        return;
    }
    // SAFETY: `arg` is the `&mut String` `options` passes, alive for the call; `msg` is a
    // NUL-terminated string from mimalloc's printer
    let text = unsafe { &mut *(arg as *mut String) };
    text.push_str(&unsafe { CStr::from_ptr(msg) }.to_string_lossy());
}

/// mimalloc's options in its order (an option's `mi_option_t` is its position here), each as
/// `(name, value)` as mimalloc prints them (`option 'name': value`); a value that does not read
/// as a number is `None`, so that the positions stay those of the options.
pub(crate) fn options() -> Vec<(String, Option<c_long>)> {
    let mut text = String::new();
    // SAFETY: `collect` only appends to `text`, which outlives the call
    unsafe { mi_options_print_out(Some(collect), &mut text as *mut String as *mut c_void) };
    text.lines()
        .filter_map(|line| {
            let (name, value) = line.strip_prefix("option '")?.split_once("': ")?;
            Some((name.to_string(), value.split_whitespace().next().and_then(|v| v.parse().ok())))
        })
        .collect()
}

/// Sets mimalloc's purge delay to [`PURGE_DELAY_MS`] unless the environment sets it; the option
/// is found by its name in mimalloc's own listing (not by a number that could change between
/// versions). Where the listing has no `purge_delay`, mimalloc's default stays, and
/// `_core.allocator_options()` shows it (the tests check it is 10,000).
pub(crate) fn tune() {
    if std::env::var_os("MIMALLOC_PURGE_DELAY").is_some() || std::env::var_os("MIMALLOC_RESET_DELAY").is_some() {
        return;
    }
    let Some(index) = options().iter().position(|(name, _)| name == "purge_delay") else {
        return;
    };
    let Ok(option) = libmimalloc_sys::mi_option_t::try_from(index) else {
        return;
    };
    // SAFETY: `option` is mimalloc's index of `purge_delay` (from its own listing)
    unsafe { libmimalloc_sys::mi_option_set(option, PURGE_DELAY_MS) };
}
