//! The control thread's wait: `ppoll` on the two listeners' file descriptors
//! with a timeout at the earliest of the sensor deadline, the hand-off
//! interval and the sensor recheck. iceoryx2 0.10's
//! `WaitSet::wait_and_process_once` builds small vectors on every wake-up;
//! this does the same multiplexing with two `pollfd`s on the stack and
//! allocates nothing.
//!
//! The recheck is there because a wake-up can be lost: the sample is in
//! shared memory, but its notification never makes the descriptor readable
//! (a notifier's error is only logged by iceoryx2; a lockstep run once
//! waited a whole sensor deadline on a sample that had been published).
//! After a silence of one recheck period the loop looks at the subscriber
//! itself, so a lost wake-up costs at most that period, not the plant.

use std::os::fd::RawFd;
use std::time::Duration;

use iceoryx2::port::listener::Listener;
use iceoryx2::prelude::FileDescriptorBased;
use iceoryx2::prelude::ipc;
use rt::clock::monotonic_ns;

/// What one wake-up brought, in the WaitSet's terms.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Wakeup {
    /// The sensor listener has a notification.
    pub sensor: bool,
    /// No sensor notification within the sensor deadline.
    pub missed_deadline: bool,
    /// The profile listener has a notification.
    pub profile: bool,
    /// The hand-off interval elapsed.
    pub interval: bool,
    /// No sensor notification for one recheck period: look at the
    /// subscriber anyway.
    pub recheck: bool,
}

/// Waits on the sensor and profile listeners, with a deadline on the sensor
/// (restarted by every sensor notification and by every missed deadline) and
/// a periodic interval, as `WaitSet::attach_deadline` and `attach_interval` do.
pub struct Waiter {
    fds: [libc::pollfd; 2],
    sensor_deadline_ns: u64,
    interval_ns: u64,
    recheck_ns: u64,
    sensor_due_ns: u64,
    interval_due_ns: u64,
    recheck_due_ns: u64,
}

fn fd_of(listener: &Listener<ipc::Service>) -> RawFd {
    // SAFETY: only read, never closed here; the listener keeps it open for
    // as long as the waiter may poll it (the caller's contract).
    #[allow(unsafe_code)]
    unsafe {
        listener.file_descriptor().native_handle()
    }
}

fn pollfd(fd: RawFd) -> libc::pollfd {
    libc::pollfd {
        fd,
        events: libc::POLLIN,
        revents: 0,
    }
}

impl Waiter {
    /// The listeners must outlive the waiter (they own the descriptors).
    /// A `recheck` at or beyond the sensor deadline never fires: the
    /// deadline's own wake-up looks at the subscriber.
    pub fn new(
        sensor: &Listener<ipc::Service>,
        profile: &Listener<ipc::Service>,
        sensor_deadline: Duration,
        interval: Duration,
        recheck: Duration,
    ) -> Self {
        let now = monotonic_ns();
        let sensor_deadline_ns = (sensor_deadline.as_nanos() as u64).max(1);
        let interval_ns = (interval.as_nanos() as u64).max(1);
        let recheck_ns = (recheck.as_nanos() as u64).max(1);
        Self {
            fds: [pollfd(fd_of(sensor)), pollfd(fd_of(profile))],
            sensor_deadline_ns,
            interval_ns,
            recheck_ns,
            sensor_due_ns: now + sensor_deadline_ns,
            interval_due_ns: now + interval_ns,
            recheck_due_ns: now + recheck_ns,
        }
    }

    /// Blocks until a listener has a notification or a timer is due.
    /// An interrupted wait returns an empty wake-up; the caller checks its
    /// stop flag after every wake-up, as it would after a WaitSet's.
    pub fn wait(&mut self) -> std::io::Result<Wakeup> {
        let now = monotonic_ns();
        let due = self
            .sensor_due_ns
            .min(self.interval_due_ns)
            .min(self.recheck_due_ns);
        let left = due.saturating_sub(now);
        let timeout = libc::timespec {
            tv_sec: (left / 1_000_000_000) as libc::time_t,
            tv_nsec: (left % 1_000_000_000) as libc::c_long,
        };
        for fd in &mut self.fds {
            fd.revents = 0;
        }
        // SAFETY: `fds` is a live array of two initialised pollfd, `timeout`
        // a valid timespec; a null sigmask keeps the thread's mask.
        #[allow(unsafe_code)]
        let rc = unsafe {
            libc::ppoll(
                self.fds.as_mut_ptr(),
                self.fds.len() as libc::nfds_t,
                &timeout,
                std::ptr::null(),
            )
        };
        if rc < 0 {
            let e = std::io::Error::last_os_error();
            return if e.kind() == std::io::ErrorKind::Interrupted {
                Ok(Wakeup::default())
            } else {
                Err(e)
            };
        }
        let woke = monotonic_ns();
        // Errors and hang-ups count as readable: the receiver's own call
        // then reports them instead of the wait spinning on them unseen.
        let ready = |p: &libc::pollfd| p.revents != 0;
        let mut w = Wakeup {
            sensor: ready(&self.fds[0]),
            profile: ready(&self.fds[1]),
            ..Wakeup::default()
        };
        if w.sensor {
            self.sensor_due_ns = woke + self.sensor_deadline_ns;
            self.recheck_due_ns = woke + self.recheck_ns;
        } else if woke >= self.sensor_due_ns {
            w.missed_deadline = true;
            self.sensor_due_ns = woke + self.sensor_deadline_ns;
            self.recheck_due_ns = woke + self.recheck_ns;
        } else if woke >= self.recheck_due_ns {
            w.recheck = true;
            self.recheck_due_ns = woke + self.recheck_ns;
        }
        if woke >= self.interval_due_ns {
            w.interval = true;
            self.interval_due_ns += self.interval_ns;
            if self.interval_due_ns <= woke {
                // Late by more than a period (a host stall): no burst of catch-ups.
                self.interval_due_ns = woke + self.interval_ns;
            }
        }
        Ok(w)
    }

    /// A sample was read without its notification (by a recheck): the
    /// sensor deadline restarts as a notification would have restarted it,
    /// so that samples whose wake-ups keep failing do not lose the plant.
    pub fn sample_read(&mut self, at_ns: u64) {
        self.sensor_due_ns = at_ns + self.sensor_deadline_ns;
    }
}
