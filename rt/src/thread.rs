//! The operating-system side of a real-time thread: core pinning, memory
//! locking, SCHED_FIFO, timer slack, a prefaulted stack. Each step reports
//! what it got; a refusal is a warning for the caller to log, never a failure.

use std::hint::black_box;

/// What a real-time setup step achieved.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case", tag = "state", content = "detail")]
pub enum Outcome {
    Done,
    Skipped,
    Refused(String),
}

/// What the control thread got from the OS.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
pub struct RtReport {
    pub cpu: Option<usize>,
    pub pinned: Outcome,
    pub fifo_priority: i32,
    pub fifo: Outcome,
    pub timer_slack: Outcome,
    pub prefaulted_stack_bytes: usize,
}

fn errno_text() -> String {
    std::io::Error::last_os_error().to_string()
}

/// Pins the calling thread to `cpu`; `core_affinity` only says yes or no.
pub fn pin_current_thread(cpu: usize) -> Outcome {
    let known = core_affinity::get_core_ids().unwrap_or_default();
    if !known.iter().any(|c| c.id == cpu) {
        return Outcome::Refused(format!("core {cpu} is not available to this process"));
    }
    if core_affinity::set_for_current(core_affinity::CoreId { id: cpu }) {
        Outcome::Done
    } else {
        Outcome::Refused(format!("sched_setaffinity to core {cpu} failed"))
    }
}

/// mlockall(MCL_CURRENT | MCL_FUTURE): no page faults from swapped-out memory.
#[allow(unsafe_code)]
pub fn lock_all_memory() -> Outcome {
    // SAFETY: plain syscall with constant flags.
    let rc = unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) };
    if rc == 0 {
        Outcome::Done
    } else {
        Outcome::Refused(format!(
            "mlockall: {} (raise LimitMEMLOCK / ulimit -l, or run with CAP_IPC_LOCK)",
            errno_text()
        ))
    }
}

/// SCHED_FIFO at `priority` for the calling thread.
#[allow(unsafe_code)]
pub fn set_fifo(priority: i32) -> Outcome {
    if priority <= 0 {
        return Outcome::Skipped;
    }
    let param = libc::sched_param {
        sched_priority: priority,
    };
    // SAFETY: pthread_self() is the calling thread; `param` is a valid sched_param.
    let rc = unsafe { libc::pthread_setschedparam(libc::pthread_self(), libc::SCHED_FIFO, &param) };
    if rc == 0 {
        Outcome::Done
    } else {
        Outcome::Refused(format!(
            "SCHED_FIFO {priority}: {} (raise LimitRTPRIO / ulimit -r, or CAP_SYS_NICE)",
            std::io::Error::from_raw_os_error(rc)
        ))
    }
}

/// Timer slack of the calling thread: how late the kernel may wake it.
#[allow(unsafe_code)]
pub fn set_timer_slack(ns: u64) -> Outcome {
    if ns == 0 {
        return Outcome::Skipped;
    }
    // SAFETY: PR_SET_TIMERSLACK takes one unsigned long and affects only this thread.
    let rc = unsafe { libc::prctl(libc::PR_SET_TIMERSLACK, ns as libc::c_ulong, 0, 0, 0) };
    if rc == 0 {
        Outcome::Done
    } else {
        Outcome::Refused(format!("PR_SET_TIMERSLACK: {}", errno_text()))
    }
}

/// A held PM QoS CPU latency request: released when dropped (the kernel
/// drops it when the file closes, also on a crash).
#[derive(Debug)]
pub struct CpuLatencyRequest {
    _file: std::fs::File,
}

/// Asks the kernel to keep every idle core in states that wake within
/// `limit_us` (/dev/cpu_dma_latency). 0 keeps idle cores polling: on a KVM
/// guest a halted vCPU costs a VM exit and entry on each wake-up (~35 µs on
/// the project's machine) and resumes with cold caches, which showed as a
/// 14–38 % slower NMPC update after each 10 ms idle. Negative: no request.
pub fn request_cpu_latency(limit_us: i64) -> (Outcome, Option<CpuLatencyRequest>) {
    use std::io::Write;
    let Ok(limit) = i32::try_from(limit_us) else {
        return (Outcome::Skipped, None);
    };
    if limit < 0 {
        return (Outcome::Skipped, None);
    }
    let opened = std::fs::OpenOptions::new()
        .write(true)
        .open("/dev/cpu_dma_latency")
        .and_then(|mut f| f.write_all(&limit.to_ne_bytes()).map(|()| f));
    match opened {
        Ok(file) => (Outcome::Done, Some(CpuLatencyRequest { _file: file })),
        Err(e) => (
            Outcome::Refused(format!(
                "/dev/cpu_dma_latency: {e} (needs root or write access to it; see deploy/HOST-SETUP.md)"
            )),
            None,
        ),
    }
}

const PREFAULT_CHUNK: usize = 16 << 10;

#[inline(never)]
fn touch_stack(chunks: usize) {
    let mut buf = [0u8; PREFAULT_CHUNK];
    black_box(&mut buf);
    if chunks > 1 {
        touch_stack(chunks - 1);
    }
    black_box(&buf);
}

/// Touches about `bytes` of stack below the caller so its pages are resident
/// before the loop runs. Returns the bytes touched.
pub fn prefault_stack(bytes: usize) -> usize {
    let chunks = bytes / PREFAULT_CHUNK;
    if chunks > 0 {
        touch_stack(chunks);
    }
    chunks * PREFAULT_CHUNK
}

/// Blocks SIGINT, SIGTERM and SIGUSR1 in the calling thread, so they go to
/// the housekeeping thread and never interrupt the control loop.
#[allow(unsafe_code)]
pub fn block_process_signals() -> Outcome {
    // SAFETY: `set` is initialised by sigemptyset before use; pthread_sigmask
    // only changes the calling thread's mask.
    unsafe {
        let mut set: libc::sigset_t = std::mem::zeroed();
        libc::sigemptyset(&mut set);
        for s in [libc::SIGINT, libc::SIGTERM, libc::SIGUSR1] {
            libc::sigaddset(&mut set, s);
        }
        let rc = libc::pthread_sigmask(libc::SIG_BLOCK, &set, std::ptr::null_mut());
        if rc == 0 {
            Outcome::Done
        } else {
            Outcome::Refused(format!(
                "pthread_sigmask: {}",
                std::io::Error::from_raw_os_error(rc)
            ))
        }
    }
}

/// Sleeps `ns` on CLOCK_MONOTONIC without allocating (the anti-spin brake).
#[allow(unsafe_code)]
pub fn sleep_ns(ns: u64) {
    let ts = libc::timespec {
        tv_sec: (ns / 1_000_000_000) as libc::time_t,
        tv_nsec: (ns % 1_000_000_000) as libc::c_long,
    };
    // SAFETY: relative sleep with a valid timespec; an early return on a signal is fine.
    unsafe {
        libc::clock_nanosleep(libc::CLOCK_MONOTONIC, 0, &ts, std::ptr::null_mut());
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn prefaulting_touches_whole_chunks() {
        assert_eq!(prefault_stack(100 << 10), 96 << 10);
        assert_eq!(prefault_stack(1000), 0);
    }

    #[test]
    fn pinning_to_a_missing_core_is_refused_not_fatal() {
        assert!(matches!(pin_current_thread(100_000), Outcome::Refused(_)));
    }

    #[test]
    fn priority_zero_skips_fifo() {
        assert_eq!(set_fifo(0), Outcome::Skipped);
    }
}
