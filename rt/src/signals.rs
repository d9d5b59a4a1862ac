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

/// Which handlers to install, and how an interrupted system call goes on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Handlers {
    /// SIGUSR1 sets the export flag ([`take_export_request`]) instead of
    /// ending the process.
    pub export_on_sigusr1: bool,
    /// SA_RESTART: blocking calls resume after a handler. Off, a blocking
    /// wait returns EINTR and the loop notices the stop at once.
    pub restart_interrupted_calls: bool,
}

/// Installs the handlers for SIGINT and SIGTERM (and SIGUSR1 if asked).
/// Call before any thread starts so all inherit them.
pub fn install(handlers: Handlers) -> std::io::Result<()> {
    let usr1: &[libc::c_int] = if handlers.export_on_sigusr1 {
        &[libc::SIGUSR1]
    } else {
        &[]
    };
    let flags = if handlers.restart_interrupted_calls {
        libc::SA_RESTART
    } else {
        0
    };
    for &sig in [libc::SIGINT, libc::SIGTERM].iter().chain(usr1) {
        // SAFETY: `sa` is zero-initialised then filled; the handler only
        // stores to atomics, which is async-signal-safe.
        let rc = unsafe {
            let mut sa: libc::sigaction = std::mem::zeroed();
            sa.sa_sigaction = on_signal as *const () as libc::sighandler_t;
            libc::sigemptyset(&mut sa.sa_mask);
            sa.sa_flags = flags;
            libc::sigaction(sig, &sa, std::ptr::null_mut())
        };
        if rc != 0 {
            return Err(std::io::Error::last_os_error());
        }
    }
    Ok(())
}

/// Whether a stop was asked for (signal or [`request_stop`]).
#[inline]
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

/// The name of the signal that asked for the stop ("SIGINT", "SIGTERM").
pub fn stop_signal_name() -> Option<&'static str> {
    stop_signal().map(|s| match s {
        libc::SIGINT => "SIGINT",
        libc::SIGTERM => "SIGTERM",
        _ => "signal",
    })
}

/// Takes a pending "export now" request (SIGUSR1).
pub fn take_export_request() -> bool {
    EXPORT.swap(false, Ordering::SeqCst)
}
