//! Time and the OS knobs of the plant's threads: CLOCK_MONOTONIC, absolute
//! sleeps, waiting on a file descriptor with a deadline, timer slack, CPU
//! pinning and SCHED_FIFO.
//!
//! Everything that sleeps takes an absolute CLOCK_MONOTONIC deadline in ns, so
//! that a late wake-up never shifts the next period (no drift, no coordinated
//! omission in what is measured from the intended times).

use std::io;

/// How the plant advances its clock.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "lowercase")]
pub enum Pacing {
    /// One sample every sample period of CLOCK_MONOTONIC, absolute deadlines.
    Realtime,
    /// As fast as the CPU allows; every decision tick waits for its command.
    Lockstep,
}

const NS_PER_S: u64 = 1_000_000_000;

/// Now on CLOCK_MONOTONIC, in ns (the clock every message is stamped with).
#[inline]
pub fn now_ns() -> u64 {
    protocol::monotonic_ns()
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

/// Timer slack of the calling thread: 1 ns makes an absolute sleep wake on
/// time instead of up to 50 µs late (the default slack).
pub fn set_timer_slack_ns(slack_ns: u64) -> io::Result<()> {
    // SAFETY: PR_SET_TIMERSLACK takes one unsigned long argument.
    let rc = unsafe { libc::prctl(libc::PR_SET_TIMERSLACK, slack_ns as libc::c_ulong, 0, 0, 0) };
    if rc == 0 {
        Ok(())
    } else {
        Err(io::Error::last_os_error())
    }
}

/// Pins the calling thread to one CPU.
pub fn pin_to_cpu(cpu: usize) -> io::Result<()> {
    if cpu >= libc::CPU_SETSIZE as usize {
        return Err(io::Error::new(
            io::ErrorKind::InvalidInput,
            format!("cpu {cpu} is out of range"),
        ));
    }
    // SAFETY: a zeroed cpu_set_t is the empty set; CPU_SET stays in bounds
    // (checked above); pid 0 is the calling thread.
    let rc = unsafe {
        let mut set: libc::cpu_set_t = std::mem::zeroed();
        libc::CPU_SET(cpu, &mut set);
        libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set)
    };
    if rc == 0 {
        Ok(())
    } else {
        Err(io::Error::last_os_error())
    }
}

/// The CPUs this process may run on.
pub fn allowed_cpus() -> Vec<usize> {
    // SAFETY: a zeroed cpu_set_t is valid; sched_getaffinity fills it; CPU_ISSET stays in bounds.
    unsafe {
        let mut set: libc::cpu_set_t = std::mem::zeroed();
        if libc::sched_getaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &mut set) != 0 {
            return Vec::new();
        }
        (0..libc::CPU_SETSIZE as usize)
            .filter(|&c| libc::CPU_ISSET(c, &set))
            .collect()
    }
}

/// Puts the calling thread under SCHED_FIFO at `priority` (1..=99). Only for
/// threads that block between periods: a spinning FIFO thread is throttled.
pub fn set_fifo(priority: i32) -> io::Result<()> {
    let param = libc::sched_param {
        sched_priority: priority,
    };
    // SAFETY: valid param; pid 0 is the calling thread.
    let rc = unsafe { libc::sched_setscheduler(0, libc::SCHED_FIFO, &param) };
    if rc == 0 {
        Ok(())
    } else {
        Err(io::Error::last_os_error())
    }
}

/// Locks the pages mapped so far into RAM, so that the loop never takes a
/// major page fault on its preallocated buffers.
pub fn lock_current_memory() -> io::Result<()> {
    // SAFETY: plain syscall with a flag argument.
    let rc = unsafe { libc::mlockall(libc::MCL_CURRENT) };
    if rc == 0 {
        Ok(())
    } else {
        Err(io::Error::last_os_error())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
        // Generous: this VM's host pauses it for up to 250 ms at a time.
        assert!(now_ns() - before < 1_000_000_000);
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

    #[test]
    fn this_process_may_use_some_cpu() {
        assert!(!allowed_cpus().is_empty());
    }

    #[test]
    fn timer_slack_can_be_set() {
        set_timer_slack_ns(1).unwrap();
    }
}
