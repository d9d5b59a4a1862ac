//! A lock-free hand-off of the plant loop's rare events (controller lost,
//! back, actuator at zero) to the thread that prints them, so that the loop
//! itself never formats, allocates or writes.

use super::deadline::Event;
use super::summary::LostEpisode;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};

/// Episodes of a lost controller kept for the summary.
const EPISODE_CAPACITY: usize = 64;

const FIELDS: usize = 4;

/// Fixed-capacity single-producer log; events past the capacity are counted
/// and dropped (the summary keeps its own record).
#[derive(Debug)]
pub struct EventLog {
    slots: Box<[[AtomicU64; FIELDS]]>,
    written: AtomicU64,
    dropped: AtomicU64,
}

/// An event as the printing thread sees it, with plant time in seconds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Logged {
    FirstCommand {
        seq: u64,
    },
    Lost {
        first_missed_tick: u64,
        force_n: f64,
        plant_s: f64,
    },
    ReachedZero {
        plant_s: f64,
    },
    Regained {
        seq: u64,
        plant_s: f64,
    },
}

impl EventLog {
    pub fn new(capacity: usize) -> Self {
        Self {
            slots: (0..capacity.max(1))
                .map(|_| std::array::from_fn(|_| AtomicU64::new(0)))
                .collect(),
            written: AtomicU64::new(0),
            dropped: AtomicU64::new(0),
        }
    }

    /// Producer side (the plant loop); `start_ns` is the plant time origin.
    pub fn push(&self, event: &Event, start_ns: u64) {
        let s = |ns: u64| (ns.saturating_sub(start_ns) as f64 / 1e9).to_bits();
        let fields = match *event {
            // Once a hop or so: counted by the link, not logged.
            Event::SlewLimited { .. } => return,
            Event::FirstCommand { seq, .. } => [0, seq, 0, 0],
            Event::Lost {
                first_missed,
                force_n,
                plant_ns,
                ..
            } => [1, first_missed.index, force_n.to_bits(), s(plant_ns)],
            Event::ReachedZero { plant_ns, .. } => [2, 0, 0, s(plant_ns)],
            Event::Regained { seq, plant_ns, .. } => [3, seq, 0, s(plant_ns)],
        };
        let n = self.written.load(Ordering::Relaxed);
        let Some(slot) = self.slots.get(n as usize) else {
            self.dropped.fetch_add(1, Ordering::Relaxed);
            return;
        };
        for (cell, v) in slot.iter().zip(fields) {
            cell.store(v, Ordering::Relaxed);
        }
        self.written.store(n + 1, Ordering::Release);
    }

    /// Consumer side: the events from index `from` on; returns the next index.
    pub fn read_from(&self, from: usize, mut each: impl FnMut(Logged)) -> usize {
        let written = self.written.load(Ordering::Acquire) as usize;
        for slot in self.slots.iter().take(written).skip(from) {
            let f: [u64; FIELDS] = std::array::from_fn(|i| slot[i].load(Ordering::Relaxed));
            let plant_s = f64::from_bits(f[3]);
            each(match f[0] {
                0 => Logged::FirstCommand { seq: f[1] },
                1 => Logged::Lost {
                    first_missed_tick: f[1],
                    force_n: f64::from_bits(f[2]),
                    plant_s,
                },
                2 => Logged::ReachedZero { plant_s },
                _ => Logged::Regained { seq: f[1], plant_s },
            });
        }
        written.max(from)
    }

    pub fn dropped(&self) -> u64 {
        self.dropped.load(Ordering::Relaxed)
    }
}

/// Turns the device link's events into episodes and live log lines.
pub struct EventSink {
    log: Arc<EventLog>,
    /// The plant time origin of the log lines.
    pub start_ns: u64,
    pub episodes: Vec<LostEpisode>,
}

impl EventSink {
    pub fn new(log: Arc<EventLog>) -> Self {
        Self {
            log,
            start_ns: 0,
            episodes: Vec::with_capacity(EPISODE_CAPACITY),
        }
    }

    pub fn on(&mut self, e: Event) {
        self.log.push(&e, self.start_ns);
        let ms = |a: u64, b: u64| a.saturating_sub(b) as f64 / 1e6;
        match e {
            Event::Lost {
                first_missed,
                force_n,
                plant_ns,
                wall_ns,
            } => {
                if self.episodes.len() < self.episodes.capacity() {
                    self.episodes.push(LostEpisode {
                        first_missed_tick: first_missed.index,
                        first_missed_tick_mono_ns: first_missed.intended_ns,
                        detected_mono_ns: wall_ns,
                        detected_after_first_missed_ms: ms(plant_ns, first_missed.intended_ns),
                        force_at_loss_n: force_n,
                        zero_mono_ns: None,
                        zero_after_first_missed_ms: None,
                        regained_mono_ns: None,
                        regained_after_first_missed_ms: None,
                    });
                }
            }
            Event::ReachedZero { plant_ns, wall_ns } => {
                if let Some(ep) = self.episodes.last_mut()
                    && ep.zero_mono_ns.is_none()
                {
                    ep.zero_mono_ns = Some(wall_ns);
                    ep.zero_after_first_missed_ms =
                        Some(ms(plant_ns, ep.first_missed_tick_mono_ns));
                }
            }
            Event::Regained {
                plant_ns, wall_ns, ..
            } => {
                if let Some(ep) = self.episodes.last_mut()
                    && ep.regained_mono_ns.is_none()
                {
                    ep.regained_mono_ns = Some(wall_ns);
                    ep.regained_after_first_missed_ms =
                        Some(ms(plant_ns, ep.first_missed_tick_mono_ns));
                }
            }
            Event::FirstCommand { .. } | Event::SlewLimited { .. } => {}
        }
    }
}

impl std::fmt::Display for Logged {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Logged::FirstCommand { seq } => {
                write!(
                    f,
                    "controller connected (first command answers sample {seq})"
                )
            }
            Logged::Lost {
                first_missed_tick,
                force_n,
                plant_s,
            } => write!(
                f,
                "controller lost at t = {plant_s:.3} s (deadline missed from tick {first_missed_tick} on); ramping the actuator from {force_n:.1} N to zero"
            ),
            Logged::ReachedZero { plant_s } => write!(f, "actuator at zero at t = {plant_s:.3} s"),
            Logged::Regained { seq, plant_s } => write!(
                f,
                "controller back at t = {plant_s:.3} s (command answering sample {seq})"
            ),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::run::deadline::Tick;

    #[test]
    fn events_come_out_in_order_and_overflow_is_counted() {
        let log = EventLog::new(2);
        let tick = Tick {
            index: 7,
            seq: 71,
            intended_ns: 0,
            plant_late: false,
        };
        log.push(&Event::FirstCommand { seq: 1, wall_ns: 0 }, 0);
        log.push(
            &Event::Lost {
                first_missed: tick,
                force_n: 250.0,
                plant_ns: 2_500_000_000,
                wall_ns: 0,
            },
            500_000_000,
        );
        log.push(
            &Event::ReachedZero {
                plant_ns: 0,
                wall_ns: 0,
            },
            0,
        );
        let mut seen = Vec::new();
        let next = log.read_from(0, |e| seen.push(e));
        assert_eq!(next, 2);
        assert_eq!(seen[0], Logged::FirstCommand { seq: 1 });
        assert_eq!(
            seen[1],
            Logged::Lost {
                first_missed_tick: 7,
                force_n: 250.0,
                plant_s: 2.0
            }
        );
        assert_eq!(log.dropped(), 1);
        assert_eq!(log.read_from(next, |_| panic!("nothing new")), 2);
    }
}
