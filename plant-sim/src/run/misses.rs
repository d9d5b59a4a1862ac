//! Every deadline miss, classified once the stall monitor has looked past its
//! window: a host stall (the whole machine was paused), the plant's own fault (published
//! late, fault injected, received late, injected stall) or the service's.

use rt::monitor::Stalls;
use std::collections::VecDeque;

const PENDING_CAPACITY: usize = 256;
/// Misses kept one by one in the summary: the first this many of any class,
/// and as many again of those that are not host stalls (on a host that stalls
/// often, host stalls alone fill the log within seconds and hide the service's).
pub const MISS_LOG_CAPACITY: usize = 64;

/// A miss waiting for the monitor to have looked at its window.
#[derive(Debug, Clone, Copy)]
pub struct PendingMiss {
    pub tick: u64,
    pub hop: usize,
    pub from_ns: u64,
    pub to_ns: u64,
    /// Why the plant itself is to blame, if it is.
    pub plant_cause: Option<&'static str>,
    pub answered_late: bool,
}

/// One classified miss, for the summary (see [`MISS_LOG_CAPACITY`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MissLog {
    pub tick: u64,
    /// "service", "host_stall" or "plant".
    pub class: &'static str,
    /// "no-answer", "answered-late", "host-stall", "fault-injected",
    /// "published-late", "received-late", "injected-stall".
    pub cause: &'static str,
}

/// Whether the summary logs a miss of `class` after `logged` others.
fn keeps_miss(logged: usize, class: &str) -> bool {
    logged < MISS_LOG_CAPACITY || (class != "host_stall" && logged < 2 * MISS_LOG_CAPACITY)
}

/// How many misses of each class.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct MissCounts {
    pub service: u64,
    pub host_stall: u64,
    pub plant: u64,
}

/// The misses of one run, by class.
pub struct MissClassifier {
    stall_log: Stalls,
    monitor_period_ns: u64,
    pending: VecDeque<PendingMiss>,
    pub log: Vec<MissLog>,
    pub hop_host_stall: Vec<bool>,
    pub counts: MissCounts,
    /// The plant's own injected stall, once it happened (wall ns from, to).
    pub injected_stall_ns: Option<(u64, u64)>,
}

impl MissClassifier {
    pub fn new(stall_log: Stalls, monitor_period_ns: u64, hops: usize) -> Self {
        Self {
            stall_log,
            monitor_period_ns,
            pending: VecDeque::with_capacity(PENDING_CAPACITY),
            log: Vec::with_capacity(2 * MISS_LOG_CAPACITY),
            hop_host_stall: vec![false; hops],
            counts: MissCounts::default(),
            injected_stall_ns: None,
        }
    }

    /// Queues a miss; the oldest is classified at once if the queue is full.
    pub fn push(&mut self, miss: PendingMiss) {
        if self.pending.len() == self.pending.capacity()
            && let Some(oldest) = self.pending.pop_front()
        {
            self.classify(oldest);
        }
        self.pending.push_back(miss);
    }

    /// Until when the monitor must have watched before every queued miss can be classified.
    pub fn needs_watch_until_ns(&self) -> Option<u64> {
        self.pending
            .back()
            .map(|m| m.to_ns + self.monitor_period_ns)
    }

    pub fn watched_until_ns(&self) -> u64 {
        self.stall_log.watched_until_ns()
    }

    fn classify(&mut self, m: PendingMiss) {
        let injected = self
            .injected_stall_ns
            .is_some_and(|(a, b)| a <= m.to_ns && b >= m.from_ns);
        let (class, cause) = if self.stall_log.overlaps(m.from_ns, m.to_ns) {
            self.counts.host_stall += 1;
            if let Some(h) = self.hop_host_stall.get_mut(m.hop) {
                *h = true;
            }
            ("host_stall", "host-stall")
        } else if let Some(cause) = m.plant_cause.or(injected.then_some("injected-stall")) {
            self.counts.plant += 1;
            ("plant", cause)
        } else {
            self.counts.service += 1;
            let cause = if m.answered_late {
                "answered-late"
            } else {
                "no-answer"
            };
            ("service", cause)
        };
        if keeps_miss(self.log.len(), class) {
            self.log.push(MissLog {
                tick: m.tick,
                class,
                cause,
            });
        }
    }

    /// Classifies the misses whose windows the monitor has looked past (all of them if `all`).
    pub fn classify_due(&mut self, all: bool) {
        if self.pending.is_empty() {
            return;
        }
        let watched = self.stall_log.watched_until_ns();
        while let Some(front) = self.pending.front().copied() {
            if !all && watched < front.to_ns + self.monitor_period_ns {
                break;
            }
            self.pending.pop_front();
            self.classify(front);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_miss_log_keeps_room_for_the_misses_host_stalls_do_not_explain() {
        let mut log = Vec::new();
        // A run whose host stalls alone would fill the log, with a service
        // miss and a plant miss late in it.
        for i in 0..500 {
            let class = match i {
                300 => "service",
                400 => "plant",
                _ => "host_stall",
            };
            if keeps_miss(log.len(), class) {
                log.push((i, class));
            }
        }
        assert_eq!(log.len(), MISS_LOG_CAPACITY + 2);
        assert!(log.contains(&(300, "service")) && log.contains(&(400, "plant")));
        // Past twice the capacity nothing more is kept, whatever its class.
        assert!(!keeps_miss(2 * MISS_LOG_CAPACITY, "service"));
    }
}
