//! CLOCK_MONOTONIC: now, absolute sleeps, and waiting on a file descriptor
//! with a deadline.
//!
//! Everything that sleeps takes an absolute CLOCK_MONOTONIC deadline in ns, so
//! that a late wake-up never shifts the next period (no drift, no coordinated
//! omission in what is measured from the intended times).

use std::io;

const NS_PER_S: u64 = 1_000_000_000;

/// Now on CLOCK_MONOTONIC, in ns: the clock every message is stamped with.
/// Never allocates; vDSO-fast.
#[inline]
pub fn monotonic_ns() -> u64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid, writable timespec; CLOCK_MONOTONIC always exists on Linux.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts) };
    if rc != 0 {
        return 0;
    }
    (ts.tv_sec as u64)
        .saturating_mul(NS_PER_S)
        .saturating_add(ts.tv_nsec as u64)
}

/// Now on CLOCK_MONOTONIC, in ns (the name the loops read it by).
#[inline]
pub fn now_ns() -> u64 {
    monotonic_ns()
}

fn timespec_of(t_ns: u64) -> libc::timespec {
    libc::timespec {
        tv_sec: (t_ns / NS_PER_S) as libc::time_t,
        tv_nsec: (t_ns % NS_PER_S) as libc::c_long,
    }
}

/// Whether a wait ended at its deadline or early because of a signal.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Woke {
    Deadline,
    Interrupted,
}

/// Sleeps until CLOCK_MONOTONIC reaches `deadline_ns` (clock_nanosleep with
/// TIMER_ABSTIME): a deadline in the past returns at once.
pub fn sleep_until_ns(deadline_ns: u64) -> Woke {
    let ts = timespec_of(deadline_ns);
    // SAFETY: `ts` is a valid timespec; the remainder pointer may be null with TIMER_ABSTIME.
    let rc = unsafe {
        libc::clock_nanosleep(
            libc::CLOCK_MONOTONIC,
            libc::TIMER_ABSTIME,
            &ts,
            std::ptr::null_mut(),
        )
    };
    if rc == libc::EINTR {
        Woke::Interrupted
    } else {
        Woke::Deadline
    }
}

/// Sleeps `ns` on CLOCK_MONOTONIC without allocating; a signal may end it early.
pub fn sleep_ns(ns: u64) {
    let ts = timespec_of(ns);
    // SAFETY: relative sleep with a valid timespec; an early return on a signal is fine.
    unsafe {
        libc::clock_nanosleep(libc::CLOCK_MONOTONIC, 0, &ts, std::ptr::null_mut());
    }
}

/// What a wait on a file descriptor returned.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Readiness {
    Readable,
    TimedOut,
    Interrupted,
}

/// Waits until `fd` is readable or CLOCK_MONOTONIC reaches `deadline_ns`.
///
/// ppoll takes a relative timeout with nanosecond resolution (epoll and socket
/// timeouts round to milliseconds or jiffies); it is recomputed from the
/// absolute deadline on every call.
pub fn wait_readable_until(fd: i32, deadline_ns: u64) -> Readiness {
    let now = now_ns();
    if now >= deadline_ns {
        return Readiness::TimedOut;
    }
    let timeout = timespec_of(deadline_ns - now);
    let mut pfd = libc::pollfd {
        fd,
        events: libc::POLLIN,
        revents: 0,
    };
    // SAFETY: one valid pollfd, a valid timeout, no signal mask change.
    let rc = unsafe { libc::ppoll(&mut pfd, 1, &timeout, std::ptr::null()) };
    match rc {
        n if n > 0 => Readiness::Readable,
        0 => Readiness::TimedOut,
        _ => {
            if io::Error::last_os_error().raw_os_error() == Some(libc::EINTR) {
                Readiness::Interrupted
            } else {
                // A broken descriptor: treat as a timeout so the caller's
                // clock keeps the loop going instead of spinning on an error.
                sleep_until_ns(deadline_ns);
                Readiness::TimedOut
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn monotonic_never_goes_back() {
        let a = monotonic_ns();
        let b = monotonic_ns();
        assert!(a > 0);
        assert!(b >= a);
    }

    #[test]
    fn an_absolute_sleep_does_not_wake_early() {
        let deadline = now_ns() + 2_000_000;
        assert_eq!(sleep_until_ns(deadline), Woke::Deadline);
        assert!(now_ns() >= deadline);
    }

    #[test]
    fn a_past_deadline_returns_at_once() {
        let before = now_ns();
        sleep_until_ns(before.saturating_sub(1_000_000));
        // Generous: a virtual machine's host may pause it for a quarter second.
        assert!(now_ns() - before < 1_000_000_000);
    }

    #[test]
    fn a_relative_sleep_lasts_at_least_its_length() {
        let before = now_ns();
        sleep_ns(1_000_000);
        assert!(now_ns() - before >= 1_000_000);
    }

    #[test]
    fn waiting_on_a_silent_pipe_times_out_at_the_deadline() {
        let mut fds = [0i32; 2];
        // SAFETY: a valid two-element array.
        assert_eq!(unsafe { libc::pipe(fds.as_mut_ptr()) }, 0);
        let deadline = now_ns() + 3_000_000;
        assert_eq!(wait_readable_until(fds[0], deadline), Readiness::TimedOut);
        assert!(now_ns() >= deadline);
        // SAFETY: writing one byte from a valid buffer to our own pipe.
        assert_eq!(unsafe { libc::write(fds[1], [1u8].as_ptr().cast(), 1) }, 1);
        assert_eq!(
            wait_readable_until(fds[0], now_ns() + 1_000_000_000),
            Readiness::Readable
        );
        // SAFETY: closing our own descriptors.
        unsafe {
            libc::close(fds[0]);
            libc::close(fds[1]);
        }
    }
}
