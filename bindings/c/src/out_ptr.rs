//! What a call hands back through the caller's pointers: a value, or a new
//! handle. NULL is refused before anything is done.

use crate::error::{Failure, boundary, null_argument, tendon_result};

/// Refuses a NULL `out`, naming it `name`.
pub(crate) fn check_out<T>(function: &str, name: &str, out: *mut T) -> Result<(), Failure> {
    if out.is_null() {
        return Err(null_argument(function, name));
    }
    Ok(())
}

/// `*out = value`, after checking that `out` is not NULL.
///
/// # Safety
/// `out` is NULL or valid for writes of a `T`.
pub(crate) unsafe fn write_out<T>(
    function: &str,
    name: &str,
    out: *mut T,
    value: T,
) -> Result<(), Failure> {
    check_out(function, name, out)?;
    // SAFETY: not NULL; the caller's storage for a T.
    unsafe { out.write_unaligned(value) };
    Ok(())
}

/// A `*_default` call: `*out` = `value()`.
///
/// # Safety
/// `out` is NULL or valid for writes of a `T`.
pub(crate) unsafe fn fill<T>(
    function: &str,
    out: *mut T,
    value: impl FnOnce() -> T,
) -> tendon_result {
    boundary(function, || unsafe {
        write_out(function, "out", out, value())
    })
}

/// A constructor call: `*out` = a new handle on what `make` made, NULL when
/// it fails. The handle is never freed (the tombstone its kind keeps).
///
/// # Safety
/// `out` is NULL or valid for writes of a pointer.
pub(crate) unsafe fn new_handle<T>(
    function: &str,
    out: *mut *mut T,
    make: impl FnOnce() -> Result<T, Failure>,
) -> tendon_result {
    boundary(function, || {
        // SAFETY: the caller's storage for a pointer, once not NULL.
        unsafe { write_out(function, "out", out, std::ptr::null_mut())? };
        let handle = Box::into_raw(Box::new(make()?));
        unsafe { out.write_unaligned(handle) };
        Ok(())
    })
}
