//! Resident memory of the soak's children, per process lifetime.

use std::collections::BTreeMap;
use std::time::{Duration, Instant};

/// Resident set size of `pid` [kB], from /proc/PID/status.
pub fn vm_rss_kb(pid: u32) -> Option<u64> {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    status
        .lines()
        .find_map(|l| l.strip_prefix("VmRSS:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
}

/// The first reading after warm-up and the largest since, per process.
#[derive(Default)]
pub struct RssTracker {
    lives: BTreeMap<u32, Life>,
}

struct Life {
    who: &'static str,
    started: Instant,
    baseline_kb: Option<u64>,
    max_kb: u64,
}

impl RssTracker {
    pub fn sample(&mut self, who: &'static str, pid: u32, warm_up: Duration) {
        let Some(kb) = vm_rss_kb(pid) else { return };
        let life = self.lives.entry(pid).or_insert(Life {
            who,
            started: Instant::now(),
            baseline_kb: None,
            max_kb: 0,
        });
        if life.started.elapsed() < warm_up {
            return;
        }
        if life.baseline_kb.is_none() {
            life.baseline_kb = Some(kb);
        }
        life.max_kb = life.max_kb.max(kb);
    }

    /// Largest growth after warm-up over all lives of each process, and
    /// how long the longest judged life was.
    pub fn growth_kb(&self) -> BTreeMap<&'static str, u64> {
        let mut out = BTreeMap::new();
        for l in self.lives.values() {
            let g = l.baseline_kb.map_or(0, |b| l.max_kb.saturating_sub(b));
            let e = out.entry(l.who).or_insert(0);
            *e = (*e).max(g);
        }
        out
    }
}
