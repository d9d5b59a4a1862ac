//! A cyclictest-style monitor: a thread that sleeps to absolute 1 kHz
//! deadlines and records how late it wakes. A host can pause a whole virtual
//! machine now and then, invisibly from inside (a host stall); a wake-up later
//! than the stall threshold is such a pause (or a core taken away), and every
//! deadline miss of the plant (and of the latency benchmark) is classified
//! against the stalls logged here.
//!
//! `plant-sim run` runs one monitor on every core the system uses (the
//! plant's and the controller's), under SCHED_FIFO above the controller: the
//! host may take a single core away, and a controller that computes for long
//! must not look like a stall. Each monitor only writes atomics; the plant
//! thread reads them without locks.

use crate::clock::{self, now_ns};
use crate::histograms::{Histogram, new_histogram};
use crate::os;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::thread::JoinHandle;

/// How the monitor runs.
#[derive(Debug, Clone, Copy)]
pub struct MonitorConfig {
    /// Time between two deadlines (1 ms for the 1 kHz of cyclictest).
    pub period_ns: u64,
    /// A wake-up later than this is a stall.
    pub stall_threshold_ns: u64,
    /// The core the monitor watches; `None` leaves it to the scheduler.
    pub cpu: Option<usize>,
    /// SCHED_FIFO priority; `None` keeps the normal scheduling.
    pub fifo_priority: Option<i32>,
    /// Without SCHED_FIFO this monitor would be starved by a busy
    /// controller on its core and report its computing as stalls: give up
    /// instead of running.
    pub fifo_required: bool,
}

/// The stalls seen so far: a ring the monitor writes and the plant reads.
#[derive(Debug)]
pub struct StallLog {
    starts_ns: Box<[AtomicU64]>,
    ends_ns: Box<[AtomicU64]>,
    written: AtomicU64,
    /// Every stall that ended before this time has been logged.
    watched_until_ns: AtomicU64,
    stop: AtomicBool,
}

impl StallLog {
    /// Room for the last `capacity` stalls.
    pub fn new(capacity: usize) -> Arc<Self> {
        let capacity = capacity.max(1);
        Arc::new(Self {
            starts_ns: (0..capacity).map(|_| AtomicU64::new(0)).collect(),
            ends_ns: (0..capacity).map(|_| AtomicU64::new(0)).collect(),
            written: AtomicU64::new(0),
            watched_until_ns: AtomicU64::new(now_ns()),
            stop: AtomicBool::new(false),
        })
    }

    fn push(&self, start_ns: u64, end_ns: u64) {
        let n = self.written.load(Ordering::Relaxed);
        let i = (n % self.starts_ns.len() as u64) as usize;
        self.starts_ns[i].store(start_ns, Ordering::Relaxed);
        self.ends_ns[i].store(end_ns, Ordering::Relaxed);
        self.written.store(n + 1, Ordering::Release);
    }

    fn set_watched_until(&self, t_ns: u64) {
        self.watched_until_ns.store(t_ns, Ordering::Release);
    }

    /// Up to when the monitor has looked: a window that ends before this can
    /// be classified now.
    pub fn watched_until_ns(&self) -> u64 {
        self.watched_until_ns.load(Ordering::Acquire)
    }

    /// Whether a logged stall overlaps [from_ns, to_ns].
    pub fn overlaps(&self, from_ns: u64, to_ns: u64) -> bool {
        let written = self.written.load(Ordering::Acquire);
        let capacity = self.starts_ns.len() as u64;
        let first = written.saturating_sub(capacity);
        (first..written).rev().any(|n| {
            let i = (n % capacity) as usize;
            let start = self.starts_ns[i].load(Ordering::Relaxed);
            let end = self.ends_ns[i].load(Ordering::Relaxed);
            start <= to_ns && end >= from_ns
        })
    }

    /// Asks the monitor thread to finish.
    pub fn request_stop(&self) {
        self.stop.store(true, Ordering::Relaxed);
    }

    fn stop_requested(&self) -> bool {
        self.stop.load(Ordering::Relaxed)
    }
}

/// What the monitor saw over the run.
#[derive(Debug)]
pub struct MonitorReport {
    /// Wake-up lateness, ns.
    pub lateness: Histogram,
    pub stalls: u64,
    pub longest_stall_ns: u64,
    pub stalled_ns: u64,
    pub cpu: Option<usize>,
    /// False when it could not run as configured (and logged nothing).
    pub active: bool,
    /// Setup steps that did not work (pinning, FIFO), for the summary.
    pub warnings: Vec<String>,
}

/// The stall logs of all monitors, read together.
#[derive(Debug, Clone, Default)]
pub struct Stalls {
    logs: Vec<Arc<StallLog>>,
}

impl Stalls {
    pub fn new(logs: Vec<Arc<StallLog>>) -> Self {
        Self { logs }
    }

    /// Whether any monitor logged a stall overlapping [from_ns, to_ns].
    pub fn overlaps(&self, from_ns: u64, to_ns: u64) -> bool {
        self.logs.iter().any(|l| l.overlaps(from_ns, to_ns))
    }

    /// Up to when every monitor has looked.
    pub fn watched_until_ns(&self) -> u64 {
        self.logs
            .iter()
            .map(|l| l.watched_until_ns())
            .min()
            .unwrap_or(u64::MAX)
    }

    pub fn request_stop(&self) {
        for l in &self.logs {
            l.request_stop();
        }
    }
}

/// Starts the monitor thread; it runs until [`StallLog::request_stop`].
pub fn spawn(
    log: Arc<StallLog>,
    config: MonitorConfig,
) -> std::io::Result<JoinHandle<MonitorReport>> {
    std::thread::Builder::new()
        .name(match config.cpu {
            Some(cpu) => format!("stall-mon-{cpu}"),
            None => "stall-monitor".into(),
        })
        .spawn(move || run(&log, config))
}

fn run(log: &StallLog, config: MonitorConfig) -> MonitorReport {
    let mut warnings = Vec::new();
    let name = match config.cpu {
        Some(cpu) => format!("monitor on cpu {cpu}"),
        None => "monitor".to_owned(),
    };
    if prepare_thread(&config, &name, &mut warnings) {
        return watch(log, &config, warnings);
    }
    // Off: nothing is watched, and no stall will ever be logged.
    log.set_watched_until(u64::MAX);
    MonitorReport {
        lateness: new_histogram(),
        stalls: 0,
        longest_stall_ns: 0,
        stalled_ns: 0,
        cpu: config.cpu,
        active: false,
        warnings,
    }
}

/// Timer slack, pinning and FIFO for the monitor thread; false when a
/// refusal means it must stay off (each refusal is a warning).
fn prepare_thread(config: &MonitorConfig, name: &str, warnings: &mut Vec<String>) -> bool {
    if let Err(e) = os::set_timer_slack_ns(1) {
        warnings.push(format!("{name}: timer slack not set: {e}"));
    }
    if let Some(cpu) = config.cpu
        && let Err(e) = os::pin_to_cpu(cpu)
    {
        warnings.push(format!("{name}: not pinned: {e}"));
        if config.fifo_required {
            return false;
        }
    }
    if let Some(priority) = config.fifo_priority
        && let Err(e) = os::set_fifo(priority)
    {
        warnings.push(format!("{name}: SCHED_FIFO {priority} refused: {e}"));
        if config.fifo_required {
            warnings.push(format!(
                "{name}: off (without FIFO a busy controller would look like a stall)"
            ));
            return false;
        }
    }
    true
}

/// The watch itself, until the log asks it to stop: sleeps to absolute
/// deadlines, records each wake-up's lateness and logs the stalls.
fn watch(log: &StallLog, config: &MonitorConfig, warnings: Vec<String>) -> MonitorReport {
    let period = config.period_ns.max(1);
    let mut lateness = new_histogram();
    let (mut stalls, mut longest, mut stalled) = (0u64, 0u64, 0u64);
    let mut run_start: Option<u64> = None;
    let mut last_wake = now_ns();
    log.set_watched_until(last_wake);
    let mut next = last_wake + period;
    while !log.stop_requested() {
        clock::sleep_until_ns(next);
        let now = now_ns();
        let late = now.saturating_sub(next);
        lateness.saturating_record(late.max(1));
        if late > config.stall_threshold_ns {
            // The pause began some time after the previous wake-up: log the
            // whole gap, so that no overlap is missed.
            log.push(last_wake, now);
            // Pauses come in bursts with the machine running for microseconds
            // in between: back-to-back late wake-ups are one stall.
            let start = *run_start.get_or_insert_with(|| {
                stalls += 1;
                next
            });
            longest = longest.max(now - start);
            stalled += late;
        } else {
            run_start = None;
        }
        log.set_watched_until(now);
        last_wake = now;
        // After a stall, skip the periods that passed (one overrun, not a burst).
        next += period * (now.saturating_sub(next) / period + 1);
    }
    MonitorReport {
        lateness,
        stalls,
        longest_stall_ns: longest,
        stalled_ns: stalled,
        cpu: config.cpu,
        active: true,
        warnings,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn overlaps_finds_a_logged_stall_and_nothing_else() {
        let log = StallLog::new(4);
        log.push(1_000, 2_000);
        log.push(10_000, 30_000);
        assert!(log.overlaps(1_500, 1_600));
        assert!(log.overlaps(0, 1_000));
        assert!(log.overlaps(29_000, 40_000));
        assert!(!log.overlaps(2_001, 9_999));
        assert!(!log.overlaps(30_001, 50_000));
    }

    #[test]
    fn the_ring_keeps_the_newest_stalls() {
        let log = StallLog::new(2);
        log.push(100, 200);
        log.push(300, 400);
        log.push(500, 600);
        assert!(!log.overlaps(100, 200));
        assert!(log.overlaps(300, 400) && log.overlaps(500, 600));
    }

    #[test]
    fn the_monitor_runs_and_stops() {
        let log = StallLog::new(16);
        let config = MonitorConfig {
            period_ns: 1_000_000,
            stall_threshold_ns: 1_000_000,
            cpu: None,
            fifo_priority: None,
            fifo_required: false,
        };
        let before = log.watched_until_ns();
        let handle = spawn(log.clone(), config).unwrap();
        // Watch for 30 ms of the monitor's own clock, however long the
        // host takes to give it that.
        let give_up = std::time::Instant::now() + std::time::Duration::from_secs(10);
        while log.watched_until_ns() < before + 30_000_000 && std::time::Instant::now() < give_up {
            std::thread::sleep(std::time::Duration::from_millis(5));
        }
        log.request_stop();
        let report = handle.join().unwrap();
        // Without a stall, no wake-up is more than 2 ms after the last.
        let n = report.lateness.len();
        assert!(n >= 15 || report.stalls > 0, "{n} wake-ups, no stall");
    }
}
