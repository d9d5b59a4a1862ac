//! What a call hands back through the caller's pointers. NULL is refused
//! before anything is written.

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

/// A `*_default` call: `*out` = the C struct of `R::default()`.
///
/// # Safety
/// `out` is NULL or valid for writes of a `C`.
pub(crate) unsafe fn fill_default<R: Default, C: From<R>>(
    function: &str,
    out: *mut C,
) -> tendon_result {
    boundary(function, || unsafe {
        write_out(function, "out", out, C::from(R::default()))
    })
}
