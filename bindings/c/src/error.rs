//! Result codes, this thread's last error message, and the panic boundary
//! every exported function runs inside.

use std::cell::UnsafeCell;
use std::ffi::c_char;
use std::fmt::Write;
use std::panic::{AssertUnwindSafe, catch_unwind};

/// What a call did. Every call of the library returns one.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[allow(non_camel_case_types, clippy::upper_case_acronyms)]
pub enum tendon_result {
    /// Done.
    TENDON_OK = 0,
    /// An argument is NULL, not a handle of this kind, or a value is out of
    /// its range (the message names it).
    TENDON_E_ARGUMENT = 1,
    /// iceoryx2 failed (opening the services, publishing).
    TENDON_E_IPC = 2,
    /// The link is used from a thread other than the one that opened it.
    TENDON_E_WRONG_THREAD = 3,
    /// No answer within the timeout, or no decision tick to wait for.
    TENDON_E_TIMEOUT = 4,
    /// Nothing to take (no event). Not a failure: tendon_last_error() is
    /// left as it was.
    TENDON_E_EMPTY = 5,
    /// A struct of another size or version than this library's.
    TENDON_E_VERSION = 6,
    /// The handle was closed (or freed) before.
    TENDON_E_CLOSED = 7,
    /// The handle is in use by another thread at this very moment.
    TENDON_E_BUSY = 8,
    /// An internal error was caught at the border (a bug of the library);
    /// the handle should be closed.
    TENDON_E_PANIC = 9,
}

pub use tendon_result::*;

/// Room for one message, NUL included; a longer one is cut.
const MESSAGE_BYTES: usize = 512;

struct Message {
    bytes: [u8; MESSAGE_BYTES],
    len: usize,
}

impl Write for Message {
    fn write_str(&mut self, s: &str) -> std::fmt::Result {
        let room = MESSAGE_BYTES - 1 - self.len;
        let n = s.len().min(room);
        self.bytes[self.len..self.len + n].copy_from_slice(&s.as_bytes()[..n]);
        self.len += n;
        Ok(())
    }
}

thread_local! {
    // Fixed storage, written in place: a failing call in a loop allocates nothing.
    static LAST_ERROR: UnsafeCell<Message> = const {
        UnsafeCell::new(Message { bytes: [0; MESSAGE_BYTES], len: 0 })
    };
}

/// A failed call's code and message.
#[derive(Debug, Clone, Copy)]
pub struct Failure {
    pub code: tendon_result,
}

/// Records `message` (prefixed with the function's name) as this thread's
/// last error and returns `code`.
pub fn fail(function: &str, code: tendon_result, message: std::fmt::Arguments) -> Failure {
    LAST_ERROR.with(|cell| {
        // SAFETY: the message lives in this thread's storage and no reference
        // to it outlives this closure (C reads it through the raw pointer of
        // `tendon_last_error`, between calls, on the same thread).
        #[allow(unsafe_code)]
        let m = unsafe { &mut *cell.get() };
        m.len = 0;
        let _ = write!(m, "{function}: {message}");
        m.bytes[m.len] = 0;
    });
    Failure { code }
}

/// A NULL pointer argument: TENDON_E_ARGUMENT, naming it.
pub fn null_argument(function: &str, name: &str) -> Failure {
    fail(function, TENDON_E_ARGUMENT, format_args!("{name} is NULL"))
}

/// Runs an exported function's body: a panic inside becomes
/// `TENDON_E_PANIC` with a message, never an unwind into C. (The library is
/// built with `panic = "unwind"`, see Cargo.toml's `ffi` profile; under
/// `panic = "abort"` a panic would end the process instead.)
pub fn boundary(function: &str, body: impl FnOnce() -> Result<(), Failure>) -> tendon_result {
    match catch_unwind(AssertUnwindSafe(body)) {
        Ok(Ok(())) => TENDON_OK,
        Ok(Err(f)) => f.code,
        Err(payload) => {
            let what = payload
                .downcast_ref::<&str>()
                .copied()
                .or_else(|| payload.downcast_ref::<String>().map(String::as_str))
                .unwrap_or("a panic");
            fail(
                function,
                TENDON_E_PANIC,
                format_args!(
                    "internal error caught at the library's border ({what}); close the handle"
                ),
            )
            .code
        }
    }
}

/// The message of this thread's last failed call ("" before any), valid
/// until the next failed call on this thread. Never NULL.
#[unsafe(no_mangle)]
pub extern "C" fn tendon_last_error() -> *const c_char {
    LAST_ERROR.with(|cell| cell.get().cast::<c_char>().cast_const())
}

/// A short fixed name of `code` ("TENDON_E_ARGUMENT", ...); "unknown" for a
/// value that is none. Never NULL.
#[unsafe(no_mangle)]
pub extern "C" fn tendon_result_name(code: i32) -> *const c_char {
    let name: &'static [u8] = match code {
        0 => b"TENDON_OK\0",
        1 => b"TENDON_E_ARGUMENT\0",
        2 => b"TENDON_E_IPC\0",
        3 => b"TENDON_E_WRONG_THREAD\0",
        4 => b"TENDON_E_TIMEOUT\0",
        5 => b"TENDON_E_EMPTY\0",
        6 => b"TENDON_E_VERSION\0",
        7 => b"TENDON_E_CLOSED\0",
        8 => b"TENDON_E_BUSY\0",
        9 => b"TENDON_E_PANIC\0",
        _ => b"unknown\0",
    };
    name.as_ptr().cast()
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::ffi::CStr;

    fn last() -> String {
        // SAFETY: tendon_last_error never returns NULL and always ends in NUL.
        #[allow(unsafe_code)]
        unsafe { CStr::from_ptr(tendon_last_error()) }
            .to_string_lossy()
            .into_owned()
    }

    #[test]
    fn a_panic_becomes_a_code_and_a_message() {
        let r = boundary("tendon_test", || panic!("deliberately"));
        assert_eq!(r, TENDON_E_PANIC);
        assert!(
            last().starts_with("tendon_test: internal error"),
            "{}",
            last()
        );
        assert!(last().contains("deliberately"));
    }

    #[test]
    fn a_long_message_is_cut_and_still_ends_in_nul() {
        let long = "x".repeat(4 * MESSAGE_BYTES);
        let r = boundary("tendon_test", || {
            Err(fail(
                "tendon_test",
                TENDON_E_ARGUMENT,
                format_args!("{long}"),
            ))
        });
        assert_eq!(r, TENDON_E_ARGUMENT);
        assert_eq!(last().len(), MESSAGE_BYTES - 1);
    }

    #[test]
    fn every_code_has_its_name() {
        for (code, name) in [(TENDON_OK, "TENDON_OK"), (TENDON_E_PANIC, "TENDON_E_PANIC")] {
            // SAFETY: static NUL-terminated names.
            #[allow(unsafe_code)]
            let got = unsafe { CStr::from_ptr(tendon_result_name(code as i32)) };
            assert_eq!(got.to_str().unwrap(), name);
        }
    }
}
