//! The library's opaque handles (`tendon_device`, `tendon_emg_envelope`):
//! made by a constructor call, never freed (a tombstone stays behind, so a
//! stale handle is refused rather than a use after free), told from any
//! other pointer by their first field, a magic number.

use crate::error::{Failure, TENDON_E_ARGUMENT, boundary, fail, null_argument, tendon_result};
use crate::out_ptr::write_out;

/// A handle type: its magic number and how messages name it.
pub(crate) trait Handle {
    const MAGIC: u64;
    /// The argument's name in messages ("device").
    const ARGUMENT: &'static str;
    const TYPE_NAME: &'static str;
    fn magic(&self) -> u64;
}

/// `impl Handle` for a struct whose `magic` field holds `$magic`.
macro_rules! handle {
    ($type:ident, $magic:expr, $argument:literal) => {
        impl $crate::handle::Handle for $type {
            const MAGIC: u64 = $magic;
            const ARGUMENT: &'static str = $argument;
            const TYPE_NAME: &'static str = stringify!($type);
            fn magic(&self) -> u64 {
                self.magic
            }
        }
    };
}
pub(crate) use handle;

/// The handle behind `p`, refused when NULL or not a handle of this kind.
///
/// # Safety
/// `p` is NULL or a pointer the constructor of `H` wrote.
pub(crate) unsafe fn checked<'a, H: Handle>(function: &str, p: *const H) -> Result<&'a H, Failure> {
    // SAFETY: NULL is refused; any other pointer came from the constructor,
    // whose allocation is never freed.
    let Some(h) = (unsafe { p.as_ref() }) else {
        return Err(null_argument(function, H::ARGUMENT));
    };
    if h.magic() != H::MAGIC {
        return Err(fail(
            function,
            TENDON_E_ARGUMENT,
            format_args!("{} is not a {} handle", H::ARGUMENT, H::TYPE_NAME),
        ));
    }
    Ok(h)
}

/// A constructor call: `*out` = a new handle on what `make` made, NULL when
/// it fails.
///
/// # Safety
/// `out` is NULL or valid for writes of a pointer.
pub(crate) unsafe fn new_handle<H: Handle>(
    function: &str,
    out: *mut *mut H,
    make: impl FnOnce() -> Result<H, Failure>,
) -> tendon_result {
    boundary(function, || {
        // SAFETY: the caller's storage for a pointer, once not NULL.
        unsafe { write_out(function, "out", out, std::ptr::null_mut())? };
        let handle = Box::into_raw(Box::new(make()?));
        unsafe { out.write_unaligned(handle) };
        Ok(())
    })
}
