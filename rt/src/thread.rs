//! The setup of a real-time thread as a report: each step of [`crate::os`]
//! says what it got, and a refusal is a warning for the caller to log, never
//! a failure.

use crate::os;

pub use crate::clock::sleep_ns;
pub use crate::os::prefault_stack;

/// What a real-time setup step achieved.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case", tag = "state", content = "detail")]
pub enum Outcome {
    Done,
    Skipped,
    Refused(String),
}

/// What a real-time thread got from the OS.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
pub struct RtReport {
    pub cpu: Option<usize>,
    pub pinned: Outcome,
    pub fifo_priority: i32,
    pub fifo: Outcome,
    pub timer_slack: Outcome,
    pub prefaulted_stack_bytes: usize,
}

/// What a real-time thread asks of the OS for itself when it starts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ThreadSetup {
    /// The core to pin to; `None` leaves the thread where the scheduler puts it.
    pub cpu: Option<usize>,
    /// SCHED_FIFO priority; 0 or less keeps the default scheduler.
    pub fifo_priority: i32,
    /// Timer slack; 0 keeps the kernel's default.
    pub timer_slack_ns: u64,
    /// Stack touched up front, so the loop never page-faults on it.
    pub prefault_stack_bytes: usize,
}

impl ThreadSetup {
    /// Applies every step to the calling thread, in order, and says what
    /// each got; nothing here fails.
    pub fn apply_to_current_thread(&self) -> RtReport {
        let pinned = match self.cpu {
            Some(cpu) => pin_current_thread(cpu),
            None => Outcome::Skipped,
        };
        RtReport {
            cpu: self.cpu,
            pinned,
            fifo_priority: self.fifo_priority,
            fifo: set_fifo(self.fifo_priority),
            timer_slack: set_timer_slack(self.timer_slack_ns),
            prefaulted_stack_bytes: prefault_stack(self.prefault_stack_bytes),
        }
    }
}

/// Pins the calling thread to `cpu`, if this process may run there.
pub fn pin_current_thread(cpu: usize) -> Outcome {
    if !os::allowed_cpus().contains(&cpu) {
        return Outcome::Refused(format!("core {cpu} is not available to this process"));
    }
    match os::pin_to_cpu(cpu) {
        Ok(()) => Outcome::Done,
        Err(e) => Outcome::Refused(format!("sched_setaffinity to core {cpu}: {e}")),
    }
}

/// Moves the calling thread (and the threads it starts afterwards) off
/// `cpu`, so that a process's other threads leave its real-time thread's
/// core alone. Skipped when `cpu` is the only CPU available.
pub fn keep_off_cpu(cpu: usize) -> Outcome {
    let others: Vec<usize> = os::allowed_cpus()
        .into_iter()
        .filter(|&c| c != cpu)
        .collect();
    if others.is_empty() {
        return Outcome::Skipped;
    }
    match os::pin_to_cpus(&others) {
        Ok(()) => Outcome::Done,
        Err(e) => Outcome::Refused(format!("sched_setaffinity off core {cpu}: {e}")),
    }
}

/// Locks the process's memory ([`os::lock_memory`]'s policy).
pub fn lock_all_memory() -> Outcome {
    match os::lock_memory() {
        Ok(_) => Outcome::Done,
        Err(e) => Outcome::Refused(format!(
            "mlockall: {e} (raise LimitMEMLOCK / ulimit -l, or run with CAP_IPC_LOCK)"
        )),
    }
}

/// SCHED_FIFO at `priority` for the calling thread; 0 or less: skipped.
pub fn set_fifo(priority: i32) -> Outcome {
    if priority <= 0 {
        return Outcome::Skipped;
    }
    match os::set_fifo(priority) {
        Ok(()) => Outcome::Done,
        Err(e) => Outcome::Refused(format!(
            "SCHED_FIFO {priority}: {e} (raise LimitRTPRIO / ulimit -r, or CAP_SYS_NICE)"
        )),
    }
}

/// Timer slack of the calling thread; 0: skipped (the kernel's default stays).
pub fn set_timer_slack(ns: u64) -> Outcome {
    if ns == 0 {
        return Outcome::Skipped;
    }
    match os::set_timer_slack_ns(ns) {
        Ok(()) => Outcome::Done,
        Err(e) => Outcome::Refused(format!("PR_SET_TIMERSLACK: {e}")),
    }
}

/// Blocks SIGINT, SIGTERM and SIGUSR1 in the calling thread, so they go to
/// the housekeeping thread and never interrupt the control loop.
pub fn block_process_signals() -> Outcome {
    match os::block_signals(&[libc::SIGINT, libc::SIGTERM, libc::SIGUSR1]) {
        Ok(()) => Outcome::Done,
        Err(e) => Outcome::Refused(format!("pthread_sigmask: {e}")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pinning_to_a_missing_core_is_refused_not_fatal() {
        assert!(matches!(pin_current_thread(100_000), Outcome::Refused(_)));
    }

    #[test]
    fn priority_zero_skips_fifo() {
        assert_eq!(set_fifo(0), Outcome::Skipped);
    }

    #[test]
    fn slack_zero_is_skipped() {
        assert_eq!(set_timer_slack(0), Outcome::Skipped);
    }
}
