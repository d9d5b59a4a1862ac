//! SIGINT/SIGTERM (stop) and SIGUSR1 (export the histograms now) as atomic
//! flags: the only thing an async-signal-safe handler may do.

use std::sync::atomic::{AtomicBool, AtomicI32, Ordering};

static STOP: AtomicBool = AtomicBool::new(false);
static STOP_SIGNAL: AtomicI32 = AtomicI32::new(0);
static EXPORT: AtomicBool = AtomicBool::new(false);

extern "C" fn on_signal(sig: libc::c_int) {
    if sig == libc::SIGUSR1 {
        EXPORT.store(true, Ordering::SeqCst);
    } else {
        STOP_SIGNAL.store(sig, Ordering::SeqCst);
        STOP.store(true, Ordering::SeqCst);
    }
}

/// Installs the handlers. Call before any thread starts so all inherit them.
#[allow(unsafe_code)]
pub fn install() -> std::io::Result<()> {
    for sig in [libc::SIGINT, libc::SIGTERM, libc::SIGUSR1] {
        // SAFETY: `sa` is zero-initialised then filled; the handler only
        // stores to atomics, which is async-signal-safe.
        let rc = unsafe {
            let mut sa: libc::sigaction = std::mem::zeroed();
            sa.sa_sigaction = on_signal as *const () as libc::sighandler_t;
            libc::sigemptyset(&mut sa.sa_mask);
            sa.sa_flags = libc::SA_RESTART;
            libc::sigaction(sig, &sa, std::ptr::null_mut())
        };
        if rc != 0 {
            return Err(std::io::Error::last_os_error());
        }
    }
    Ok(())
}

/// Whether a stop was asked for (signal or [`request_stop`]).
pub fn stop_requested() -> bool {
    STOP.load(Ordering::Relaxed)
}

/// Asks every loop to stop (e.g. when `--duration-s` has passed).
pub fn request_stop() {
    STOP.store(true, Ordering::SeqCst);
}

/// The signal that asked for the stop, if one did.
pub fn stop_signal() -> Option<i32> {
    match STOP_SIGNAL.load(Ordering::Relaxed) {
        0 => None,
        s => Some(s),
    }
}

/// Takes a pending "export now" request (SIGUSR1).
pub fn take_export_request() -> bool {
    EXPORT.swap(false, Ordering::SeqCst)
}
