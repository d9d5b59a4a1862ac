//! A cyclictest-style host-stall monitor of this process: a thread that
//! sleeps to absolute 1 kHz deadlines on the plant's core and logs every
//! wake-up later than a threshold as a stall [last wake-up, this wake-up].
//! The host pauses this VM now and then, invisibly from inside; a tick whose
//! window overlaps a logged stall is put down to the host.

use plant_sim::run::pacing::{self, now_ns};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;

/// The stalls seen, as [start, end] CLOCK_MONOTONIC ns.
#[derive(Debug, Default)]
pub struct Stalls {
    intervals: Mutex<Vec<(u64, u64)>>,
    stop: AtomicBool,
}

impl Stalls {
    /// Whether a logged stall overlaps [from_ns, to_ns].
    pub fn overlaps(&self, from_ns: u64, to_ns: u64) -> bool {
        let intervals = self.intervals.lock().unwrap_or_else(|p| p.into_inner());
        intervals.iter().any(|&(s, e)| s <= to_ns && e >= from_ns)
    }

    /// (count, longest ns) of the stalls logged.
    pub fn summary(&self) -> (u64, u64) {
        let intervals = self.intervals.lock().unwrap_or_else(|p| p.into_inner());
        let longest = intervals.iter().map(|(s, e)| e - s).max().unwrap_or(0);
        (intervals.len() as u64, longest)
    }

    pub fn request_stop(&self) {
        self.stop.store(true, Ordering::Relaxed);
    }
}

/// Starts the monitor on `cpu` (SCHED_FIFO `priority` if given); returns its
/// warnings when stopped.
pub fn spawn(
    stalls: Arc<Stalls>,
    cpu: usize,
    priority: Option<i32>,
    threshold_ns: u64,
) -> std::io::Result<JoinHandle<Vec<String>>> {
    std::thread::Builder::new()
        .name("stall-monitor".into())
        .spawn(move || {
            let mut warnings = Vec::new();
            if let Err(e) = pacing::pin_to_cpu(cpu) {
                warnings.push(format!("stall monitor: not pinned to cpu {cpu}: {e}"));
            }
            let _ = pacing::set_timer_slack_ns(1);
            if let Some(p) = priority
                && let Err(e) = pacing::set_fifo(p)
            {
                warnings.push(format!("stall monitor: SCHED_FIFO {p} refused: {e}"));
            }
            let period = 1_000_000;
            let mut last = now_ns();
            let mut next = last + period;
            while !stalls.stop.load(Ordering::Relaxed) {
                pacing::sleep_until_ns(next);
                let now = now_ns();
                if now.saturating_sub(next) > threshold_ns {
                    let mut intervals = stalls.intervals.lock().unwrap_or_else(|p| p.into_inner());
                    // A stall that goes on over several wake-ups is one stall.
                    match intervals.last_mut() {
                        Some(previous) if previous.1 == last => previous.1 = now,
                        _ => intervals.push((last, now)),
                    }
                }
                last = now;
                next += period * (now.saturating_sub(next) / period + 1);
            }
            warnings
        })
}
