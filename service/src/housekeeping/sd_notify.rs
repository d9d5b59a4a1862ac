//! The systemd notification protocol (`sd_notify(3)`): one datagram per
//! message to the Unix socket named by `$NOTIFY_SOCKET`, and the watchdog,
//! fed only while the control loop makes progress.
//!
//! A handful of lines over `std::os::unix::net`, so no C library and no
//! dependency; outside systemd (no `$NOTIFY_SOCKET`) every call is a no-op.

use std::os::unix::net::{SocketAddr, UnixDatagram};
use std::time::{Duration, Instant};

/// The service manager's notification socket, if there is one.
pub struct Notifier {
    socket: UnixDatagram,
    addr: SocketAddr,
}

impl Notifier {
    /// From `$NOTIFY_SOCKET` (a path, or `@name` for the abstract namespace).
    pub fn from_env() -> Option<Self> {
        let name = std::env::var_os("NOTIFY_SOCKET")?;
        let bytes = std::os::unix::ffi::OsStrExt::as_bytes(name.as_os_str());
        let addr = match bytes.split_first() {
            Some((b'@', abstract_name)) => {
                <SocketAddr as std::os::linux::net::SocketAddrExt>::from_abstract_name(
                    abstract_name,
                )
                .ok()?
            }
            Some((b'/', _)) => SocketAddr::from_pathname(std::path::Path::new(&name)).ok()?,
            _ => return None,
        };
        let socket = UnixDatagram::unbound().ok()?;
        Some(Self { socket, addr })
    }

    /// Sends one notification, e.g. `READY=1`; a lost one is not an error
    /// worth stopping the daemon for.
    pub fn notify(&self, state: &str) -> std::io::Result<()> {
        self.socket
            .send_to_addr(state.as_bytes(), &self.addr)
            .map(|_| ())
    }
}

/// The watchdog period systemd asks for (`$WATCHDOG_USEC`), if it is meant
/// for this process (`$WATCHDOG_PID` absent or equal to our pid).
pub fn watchdog_period() -> Option<Duration> {
    if let Ok(pid) = std::env::var("WATCHDOG_PID")
        && pid.trim().parse::<u32>().ok() != Some(std::process::id())
    {
        return None;
    }
    let usec: u64 = std::env::var("WATCHDOG_USEC").ok()?.trim().parse().ok()?;
    (usec > 0).then(|| Duration::from_micros(usec))
}

/// Sends `WATCHDOG=1` twice per watchdog period, but only when the control
/// loop's progress counter moved since the last ping: a hung loop stops the
/// pings even though this (housekeeping) thread is still alive.
pub struct Watchdog {
    every: Duration,
    next: Instant,
    last_progress: u64,
}

impl Watchdog {
    pub fn new(period: Duration, progress: u64) -> Self {
        let every = period / 2;
        Self {
            every,
            next: Instant::now() + every,
            last_progress: progress,
        }
    }

    /// Whether to ping now, given the loop's progress counter.
    pub fn due(&mut self, now: Instant, progress: u64) -> bool {
        if now < self.next {
            return false;
        }
        self.next = now + self.every;
        let moved = progress != self.last_progress;
        self.last_progress = progress;
        moved
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_watchdog_pings_only_while_the_loop_moves() {
        let period = Duration::from_millis(100);
        let mut w = Watchdog::new(period, 0);
        let t0 = Instant::now();
        assert!(!w.due(t0, 1), "not before half a period");
        assert!(w.due(t0 + Duration::from_millis(60), 5));
        assert!(
            !w.due(t0 + Duration::from_millis(70), 9),
            "once per half period"
        );
        assert!(
            !w.due(t0 + Duration::from_millis(120), 5),
            "the loop did not move"
        );
        assert!(w.due(t0 + Duration::from_millis(180), 6), "it moves again");
    }
}
