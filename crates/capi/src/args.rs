//! Checked conversions of C arguments: pointers with their lengths into slices, C strings into
//! text and paths, names into caller buffers. Each names the argument it refuses.

use std::ffi::{c_char, CStr};
use std::path::PathBuf;

use crate::status::{AdaptarmStatus, Failure};

/// `ptr[0..len]` as a slice, after checking that `ptr` is not NULL and `len` is `expected`.
///
/// # Safety
///
/// A non-NULL `ptr` must point to `len` readable `f64`s that stay valid and unchanged for `'a`.
pub(crate) unsafe fn input<'a>(argument: &str, ptr: *const f64, len: usize, expected: usize) -> Result<&'a [f64], Failure> {
    if ptr.is_null() {
        return Err(Failure::invalid(format!("{argument} is NULL; allowed: a pointer to {expected} doubles")));
    }
    check_length(argument, len, expected)?;
    // SAFETY: non-NULL, and the caller promises `len` (== expected, a size of a built model) doubles
    Ok(unsafe { std::slice::from_raw_parts(ptr, len) })
}

/// An optional input: NULL gives `None`.
///
/// # Safety
///
/// As [`input`].
pub(crate) unsafe fn optional_input<'a>(argument: &str, ptr: *const f64, len: usize, expected: usize) -> Result<Option<&'a [f64]>, Failure> {
    if ptr.is_null() {
        return Ok(None);
    }
    // SAFETY: as the caller promises
    unsafe { input(argument, ptr, len, expected) }.map(Some)
}

/// `ptr[0..len]` as a mutable slice, after the checks of [`input`].
///
/// # Safety
///
/// A non-NULL `ptr` must point to `len` writable `f64`s, not aliased by another argument, valid
/// for `'a`.
pub(crate) unsafe fn output<'a>(argument: &str, ptr: *mut f64, len: usize, expected: usize) -> Result<&'a mut [f64], Failure> {
    if ptr.is_null() {
        return Err(Failure::invalid(format!("{argument} is NULL; allowed: a pointer to {expected} writable doubles")));
    }
    check_length(argument, len, expected)?;
    // SAFETY: non-NULL, and the caller promises `len` writable doubles
    Ok(unsafe { std::slice::from_raw_parts_mut(ptr, len) })
}

fn check_length(argument: &str, len: usize, expected: usize) -> Result<(), Failure> {
    if len != expected {
        return Err(Failure::invalid(format!("{argument} has length {len}; expected {expected}")));
    }
    Ok(())
}

/// The first entry of `x` that is not finite, as a failure naming `argument`.
pub(crate) fn finite(argument: &str, x: &[f64]) -> Result<(), Failure> {
    match x.iter().position(|v| !v.is_finite()) {
        Some(i) => Err(Failure::new(AdaptarmStatus::NonFinite, format!("{argument}[{i}] = {}; allowed: finite numbers", x[i]))),
        None => Ok(()),
    }
}

/// `*out = value` for an out-pointer that must not be NULL.
///
/// # Safety
///
/// A non-NULL `out` must be valid for a write of `T`.
pub(crate) unsafe fn write<T>(argument: &str, out: *mut T, value: T) -> Result<(), Failure> {
    if out.is_null() {
        return Err(Failure::invalid(format!("{argument} is NULL; allowed: a pointer to write the result to")));
    }
    // SAFETY: non-NULL and valid, as the caller promises
    unsafe { out.write(value) };
    Ok(())
}

/// A NUL-terminated C string as UTF-8 text.
///
/// # Safety
///
/// A non-NULL `s` must point to a NUL-terminated string valid for `'a`.
pub(crate) unsafe fn text<'a>(argument: &str, s: *const c_char) -> Result<&'a str, Failure> {
    if s.is_null() {
        return Err(Failure::invalid(format!("{argument} is NULL; allowed: a NUL-terminated UTF-8 string")));
    }
    // SAFETY: non-NULL and NUL-terminated, as the caller promises
    let c = unsafe { CStr::from_ptr(s) };
    c.to_str().map_err(|e| Failure::invalid(format!("{argument} is not UTF-8 ({e}); allowed: a NUL-terminated UTF-8 string")))
}

/// A NUL-terminated C string as a path (any bytes on Unix).
///
/// # Safety
///
/// As [`text`].
pub(crate) unsafe fn path(argument: &str, s: *const c_char) -> Result<PathBuf, Failure> {
    if s.is_null() {
        return Err(Failure::invalid(format!("{argument} is NULL; allowed: a NUL-terminated path")));
    }
    // SAFETY: non-NULL and NUL-terminated, as the caller promises
    let c = unsafe { CStr::from_ptr(s) };
    #[cfg(unix)]
    {
        use std::os::unix::ffi::OsStrExt;
        Ok(PathBuf::from(std::ffi::OsStr::from_bytes(c.to_bytes())))
    }
    #[cfg(not(unix))]
    {
        c.to_str().map(PathBuf::from).map_err(|e| Failure::invalid(format!("{argument} is not UTF-8 ({e}); allowed: a NUL-terminated UTF-8 path")))
    }
}

/// Writes name `index` of `names` (what they are: `what`) into `buf` (`capacity` bytes, with a
/// terminating NUL) and its length in bytes without the NUL into `*length` (if not NULL).
///
/// `buf == NULL` with `capacity == 0` asks for the length only. A buffer too small for the name
/// and its NUL is left untouched and gives [`AdaptarmStatus::BufferTooSmall`].
///
/// # Safety
///
/// A non-NULL `buf` must be valid for `capacity` bytes of writes; a non-NULL `length` for one
/// `size_t`.
pub(crate) unsafe fn name_into(what: &str, names: &[String], index: usize, buf: *mut c_char, capacity: usize, length: *mut usize) -> Result<(), Failure> {
    let Some(name) = names.get(index) else {
        return Err(Failure::invalid(format!("index {index} is out of range for the {} {what}s; allowed: 0 to {}", names.len(), names.len().saturating_sub(1))));
    };
    let bytes = name.as_bytes();
    if !length.is_null() {
        // SAFETY: non-NULL and valid, as the caller promises
        unsafe { length.write(bytes.len()) };
    }
    if buf.is_null() {
        if capacity == 0 {
            return Ok(());
        }
        return Err(Failure::invalid(format!("buf is NULL with capacity {capacity}; allowed: a buffer, or NULL with capacity 0 to ask for the length")));
    }
    if capacity < bytes.len() + 1 {
        return Err(Failure::new(AdaptarmStatus::BufferTooSmall, format!("{what} {index} ({name:?}) needs {} bytes with its NUL; the buffer has {capacity}", bytes.len() + 1)));
    }
    // SAFETY: `buf` holds `capacity >= len + 1` bytes, as the caller promises
    unsafe {
        std::ptr::copy_nonoverlapping(bytes.as_ptr(), buf.cast::<u8>(), bytes.len());
        buf.add(bytes.len()).write(0);
    }
    Ok(())
}
