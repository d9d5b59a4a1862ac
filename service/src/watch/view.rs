//! What the dashboard shows, folded from the telemetry records as they
//! arrive: the last seconds of forces and modes, the per-hop peaks, the
//! latency percentiles since the view started, and the newest beliefs.

use std::collections::VecDeque;

use hdrhistogram::Histogram;
use protocol::TelemetryRecord;

/// Seconds of history the charts scroll over.
pub const WINDOW_S: f64 = 10.0;
/// Ticks kept (WINDOW_S at the 10 ms ZOH, with room for a faster one).
const WINDOW_TICKS: usize = 2048;
/// Hop peaks kept.
pub const PEAKS_KEPT: usize = 12;
/// A hop begins when the tendon force rises above this share of the
/// threshold after having fallen below [`HOP_FALL`] of it (hysteresis, so
/// the small second bump of a landing is not a hop).
const HOP_RISE: f64 = 0.33;
const HOP_FALL: f64 = 0.15;
/// Latencies above this are clamped into the top bucket.
const LATENCY_MAX_NS: u64 = 1_000_000_000;

/// One tick of the scrolling charts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Point {
    pub plant_time_s: f64,
    pub tendon_force_n: f64,
    pub actuator_force_n: f64,
    /// The command's [`protocol::CommandMode`] byte.
    pub mode: u8,
}

/// The largest tendon force of one hop.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HopPeak {
    pub plant_time_s: f64,
    pub tendon_force_n: f64,
}

/// Hop segmentation on the tendon force.
#[derive(Debug, Default)]
struct HopDetector {
    /// The force fell below the fall level since the last hop began.
    armed: bool,
    /// The hop in progress, if any.
    current: Option<HopPeak>,
}

impl HopDetector {
    /// Feeds one tick; returns the peak of a hop that just ended.
    fn feed(&mut self, t_s: f64, force_n: f64, threshold_n: f64) -> Option<HopPeak> {
        let rise = HOP_RISE * threshold_n;
        let fall = HOP_FALL * threshold_n;
        if let Some(p) = self.current.as_mut() {
            if force_n > p.tendon_force_n {
                *p = HopPeak {
                    plant_time_s: t_s,
                    tendon_force_n: force_n,
                };
            }
            if force_n < fall {
                self.armed = true;
                return self.current.take();
            }
            return None;
        }
        if force_n < fall {
            self.armed = true;
        } else if self.armed && force_n > rise {
            self.armed = false;
            self.current = Some(HopPeak {
                plant_time_s: t_s,
                tendon_force_n: force_n,
            });
        }
        None
    }
}

/// Latency percentiles of one stage since the view started.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Percentiles {
    pub count: u64,
    pub p50_ns: u64,
    pub p99_ns: u64,
    pub max_ns: u64,
}

fn percentiles(h: &Histogram<u64>) -> Percentiles {
    if h.is_empty() {
        return Percentiles::default();
    }
    Percentiles {
        count: h.len(),
        p50_ns: h.value_at_quantile(0.50),
        p99_ns: h.value_at_quantile(0.99),
        max_ns: h.max(),
    }
}

/// Everything the dashboard draws.
pub struct ViewState {
    pub instance: String,
    pub points: VecDeque<Point>,
    pub peaks: VecDeque<HopPeak>,
    /// Hops seen since the view started.
    pub hops: u64,
    pub latest: Option<TelemetryRecord>,
    /// Records received, and those the stream lost (gaps in `cycles`).
    pub received: u64,
    pub stream_lost: u64,
    /// Deadline misses in the records since the view started.
    pub misses_seen: u64,
    /// Whether tendond is there (a publisher on the stream).
    pub connected: bool,
    hops_detector: HopDetector,
    update: Histogram<u64>,
    tick_to_command: Histogram<u64>,
    wakeup: Histogram<u64>,
}

fn histogram() -> Histogram<u64> {
    // 3 significant digits over 1 ns..1 s: valid bounds, cannot fail.
    Histogram::new_with_bounds(1, LATENCY_MAX_NS, 3).expect("valid histogram bounds")
}

impl ViewState {
    pub fn new(instance: &str) -> Self {
        Self {
            instance: instance.to_owned(),
            points: VecDeque::with_capacity(WINDOW_TICKS),
            peaks: VecDeque::with_capacity(PEAKS_KEPT),
            hops: 0,
            latest: None,
            received: 0,
            stream_lost: 0,
            misses_seen: 0,
            connected: false,
            hops_detector: HopDetector::default(),
            update: histogram(),
            tick_to_command: histogram(),
            wakeup: histogram(),
        }
    }

    /// Folds one record in.
    pub fn push(&mut self, r: &TelemetryRecord) {
        if let Some(prev) = &self.latest
            && r.cycles > prev.cycles + 1
            && r.sample.plant_session == prev.sample.plant_session
        {
            self.stream_lost += r.cycles - prev.cycles - 1;
        }
        self.received += 1;
        self.misses_seen += u64::from(r.deadline_missed != 0);
        let s = &r.sample;
        let c = &r.command;
        let tick_ns = s.tick_due_mono_ns();
        let clamp = |v: u64| v.clamp(1, LATENCY_MAX_NS);
        self.update.saturating_record(clamp(c.solve_time_ns));
        self.tick_to_command
            .saturating_record(clamp(c.publish_mono_ns.saturating_sub(tick_ns)));
        self.wakeup
            .saturating_record(clamp(r.wake_mono_ns.saturating_sub(s.publish_mono_ns)));
        // A plant whose clock went back is a new plant: start the charts anew.
        if self
            .points
            .back()
            .is_some_and(|p| s.plant_time_s < p.plant_time_s)
        {
            self.points.clear();
            self.hops_detector = HopDetector::default();
        }
        if self.points.len() == WINDOW_TICKS {
            self.points.pop_front();
        }
        self.points.push_back(Point {
            plant_time_s: s.plant_time_s,
            tendon_force_n: s.tendon_force_n,
            actuator_force_n: c.actuator_force_n,
            mode: c.status,
        });
        while self
            .points
            .front()
            .is_some_and(|p| s.plant_time_s - p.plant_time_s > WINDOW_S)
        {
            self.points.pop_front();
        }
        if let Some(peak) =
            self.hops_detector
                .feed(s.plant_time_s, s.tendon_force_n, r.threshold_n.max(1.0))
        {
            self.hops += 1;
            if self.peaks.len() == PEAKS_KEPT {
                self.peaks.pop_front();
            }
            self.peaks.push_back(peak);
        }
        self.latest = Some(*r);
    }

    pub fn update_latency(&self) -> Percentiles {
        percentiles(&self.update)
    }

    pub fn tick_to_command_latency(&self) -> Percentiles {
        percentiles(&self.tick_to_command)
    }

    pub fn wakeup_latency(&self) -> Percentiles {
        percentiles(&self.wakeup)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn record(cycles: u64, t_s: f64, force_n: f64) -> TelemetryRecord {
        let mut r = TelemetryRecord {
            cycles,
            threshold_n: 3000.0,
            ..TelemetryRecord::default()
        };
        r.sample.plant_time_s = t_s;
        r.sample.tendon_force_n = force_n;
        r.command.solve_time_ns = 1000 * cycles;
        r
    }

    #[test]
    fn hops_are_cut_at_the_fall_and_keep_their_peak() {
        let mut v = ViewState::new("x");
        // Standing (1000 N) is no hop until the force has fallen once.
        let forces = [
            1000.0, 1400.0, 300.0, 2500.0, 3100.0, 2000.0, 480.0, 300.0, 2900.0, 100.0,
        ];
        for (i, f) in forces.iter().enumerate() {
            v.push(&record(i as u64 + 1, i as f64 * 0.01, *f));
        }
        let peaks: Vec<f64> = v.peaks.iter().map(|p| p.tendon_force_n).collect();
        assert_eq!(peaks, [3100.0, 2900.0]);
        assert_eq!(v.hops, 2);
    }

    #[test]
    fn gaps_in_cycles_count_as_stream_losses_and_the_window_scrolls() {
        let mut v = ViewState::new("x");
        v.push(&record(1, 0.0, 0.0));
        v.push(&record(2, 0.01, 0.0));
        v.push(&record(5, 0.04, 0.0));
        assert_eq!((v.received, v.stream_lost), (3, 2));
        v.push(&record(6, 0.04 + WINDOW_S + 0.005, 0.0));
        assert_eq!(v.points.len(), 1);
        // Three significant digits: the histogram's bucket of 6000 ns.
        assert!(v.update_latency().max_ns.abs_diff(6000) <= 6);
    }
}
