//! The PM QoS CPU latency request (`/dev/cpu_dma_latency`): how deep idle
//! cores may sleep while the request is held.

use crate::thread::Outcome;

/// A held PM QoS CPU latency request: released when dropped (the kernel
/// drops it when the file closes, also on a crash).
#[derive(Debug)]
pub struct CpuLatencyRequest {
    _file: std::fs::File,
}

/// Asks the kernel to keep every idle core in states that wake within
/// `limit_us`. 0 keeps idle cores polling: on a virtual machine a halted
/// core costs a hypervisor exit and entry on each wake-up and resumes with
/// cold caches (docs/performance.md has what that costs the NMPC update).
/// Negative, or beyond i32: no request.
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_negative_limit_asks_for_nothing() {
        let (outcome, request) = request_cpu_latency(-1);
        assert_eq!(outcome, Outcome::Skipped);
        assert!(request.is_none());
    }
}
