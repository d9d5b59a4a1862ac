//! The operating-system knobs of a real-time thread, one syscall each:
//! CPU pinning, SCHED_FIFO, timer slack, memory locking, the signal mask and
//! a prefaulted stack. Each returns the kernel's answer; whether a refusal is
//! fatal is the caller's policy ([`crate::thread`] turns them into reported
//! outcomes).

use std::hint::black_box;
use std::io;

/// Pins the calling thread to one CPU.
pub fn pin_to_cpu(cpu: usize) -> io::Result<()> {
    pin_to_cpus(&[cpu])
}

/// Confines the calling thread to `cpus` (threads it starts afterwards
/// inherit the set).
pub fn pin_to_cpus(cpus: &[usize]) -> io::Result<()> {
    if cpus.is_empty() || cpus.iter().any(|&c| c >= libc::CPU_SETSIZE as usize) {
        return Err(io::Error::new(
            io::ErrorKind::InvalidInput,
            format!("cpu set {cpus:?} is empty or out of range"),
        ));
    }
    // SAFETY: a zeroed cpu_set_t is the empty set; every CPU_SET index was
    // checked above to be in bounds; pid 0 is the calling thread.
    let rc = unsafe {
        let mut set: libc::cpu_set_t = std::mem::zeroed();
        for &cpu in cpus {
            libc::CPU_SET(cpu, &mut set);
        }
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
    // SAFETY: pthread_self() is the calling thread; `param` is a valid sched_param.
    let rc = unsafe { libc::pthread_setschedparam(libc::pthread_self(), libc::SCHED_FIFO, &param) };
    if rc == 0 {
        Ok(())
    } else {
        Err(io::Error::from_raw_os_error(rc))
    }
}

/// Timer slack of the calling thread: how late the kernel may wake it. 1 ns
/// makes an absolute sleep wake on time instead of up to 50 µs late (the
/// default slack).
pub fn set_timer_slack_ns(slack_ns: u64) -> io::Result<()> {
    // SAFETY: PR_SET_TIMERSLACK takes one unsigned long and affects only this thread.
    let rc = unsafe { libc::prctl(libc::PR_SET_TIMERSLACK, slack_ns as libc::c_ulong, 0, 0, 0) };
    if rc == 0 {
        Ok(())
    } else {
        Err(io::Error::last_os_error())
    }
}

/// Whether [`lock_memory`] also locks what is mapped later.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MemoryLock {
    /// MCL_CURRENT | MCL_FUTURE: heap growth and new mappings are locked too.
    CurrentAndFuture,
    /// MCL_CURRENT only.
    Current,
}

/// The one memory-locking policy of the project: lock what is mapped now,
/// and what is mapped later only when RLIMIT_MEMLOCK is unlimited. Under a
/// finite limit MCL_FUTURE would turn a later allocation or shared-memory
/// mapping that crosses the limit into a failure (an abort, for the heap).
pub fn memory_lock_policy() -> MemoryLock {
    let mut limit = libc::rlimit {
        rlim_cur: 0,
        rlim_max: 0,
    };
    // SAFETY: `limit` is a valid, writable rlimit.
    let rc = unsafe { libc::getrlimit(libc::RLIMIT_MEMLOCK, &mut limit) };
    if rc == 0 && limit.rlim_cur == libc::RLIM_INFINITY {
        MemoryLock::CurrentAndFuture
    } else {
        MemoryLock::Current
    }
}

/// mlockall under [`memory_lock_policy`]: no page faults from swapped-out
/// memory. Returns the policy applied.
pub fn lock_memory() -> io::Result<MemoryLock> {
    let policy = memory_lock_policy();
    let flags = match policy {
        MemoryLock::CurrentAndFuture => libc::MCL_CURRENT | libc::MCL_FUTURE,
        MemoryLock::Current => libc::MCL_CURRENT,
    };
    // SAFETY: plain syscall with constant flags.
    if unsafe { libc::mlockall(flags) } == 0 {
        Ok(policy)
    } else {
        Err(io::Error::last_os_error())
    }
}

/// Blocks `signals` in the calling thread (and the threads it starts later),
/// so that they go to another thread and never interrupt this one.
pub fn block_signals(signals: &[libc::c_int]) -> io::Result<()> {
    // SAFETY: `set` is initialised by sigemptyset before use; pthread_sigmask
    // only changes the calling thread's mask.
    let rc = unsafe {
        let mut set: libc::sigset_t = std::mem::zeroed();
        libc::sigemptyset(&mut set);
        for &s in signals {
            libc::sigaddset(&mut set, s);
        }
        libc::pthread_sigmask(libc::SIG_BLOCK, &set, std::ptr::null_mut())
    };
    if rc == 0 {
        Ok(())
    } else {
        Err(io::Error::from_raw_os_error(rc))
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
/// before the loop runs. Returns the bytes touched (whole 16 KiB chunks).
pub fn prefault_stack(bytes: usize) -> usize {
    let chunks = bytes / PREFAULT_CHUNK;
    if chunks > 0 {
        touch_stack(chunks);
    }
    chunks * PREFAULT_CHUNK
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn this_process_may_use_some_cpu() {
        assert!(!allowed_cpus().is_empty());
    }

    #[test]
    fn timer_slack_can_be_set() {
        set_timer_slack_ns(1).unwrap();
    }

    #[test]
    fn a_cpu_out_of_range_is_refused() {
        assert!(pin_to_cpu(1 << 20).is_err());
        assert!(pin_to_cpus(&[0, 1 << 20]).is_err());
        assert!(pin_to_cpus(&[]).is_err());
    }

    #[test]
    fn a_thread_can_be_confined_to_a_set_and_its_children_inherit_it() {
        let all = allowed_cpus();
        let first = all[0];
        std::thread::spawn(move || {
            pin_to_cpus(&[first]).unwrap();
            assert_eq!(allowed_cpus(), vec![first]);
            let child = std::thread::spawn(allowed_cpus).join().unwrap();
            assert_eq!(child, vec![first]);
        })
        .join()
        .unwrap();
    }

    #[test]
    fn prefaulting_touches_whole_chunks() {
        assert_eq!(prefault_stack(100 << 10), 96 << 10);
        assert_eq!(prefault_stack(1000), 0);
    }

    #[test]
    fn the_lock_policy_follows_the_limit() {
        // Either answer is valid; what matters is that it is decided once, here.
        let policy = memory_lock_policy();
        assert!(matches!(
            policy,
            MemoryLock::Current | MemoryLock::CurrentAndFuture
        ));
    }
}
