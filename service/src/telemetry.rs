//! The telemetry stream out of the control thread: one [`TelemetryRecord`]
//! per answered tick goes into a bounded ring (`rtrb`, preallocated; a push
//! never blocks nor allocates, a full ring counts a drop in
//! [`SharedCounters::telemetry_dropped`], which the status carries), and a
//! thread of its own publishes the records on `{instance}/tendon/telemetry`.

use std::sync::Arc;
use std::sync::atomic::Ordering::Relaxed;
use std::thread::JoinHandle;
use std::time::Duration;

use protocol::{
    IpcOptions, PROTOCOL_VERSION, ServiceNames, TELEMETRY_PREDICTION_POINTS, TelemetryRecord,
    create_node, open_stream_publisher,
};
use tracing::{info, warn};

use crate::record::CycleRecord;
use crate::status::SharedCounters;

/// Records the ring holds: 10 s of ticks, more than any host stall lasts.
pub const TELEMETRY_RING: usize = 1024;
/// How often the publisher empties the ring.
const PUBLISH_PERIOD: Duration = Duration::from_millis(10);

/// The control thread's end of the ring.
pub struct TelemetryTap {
    producer: rtrb::Producer<TelemetryRecord>,
    /// The record being filled; reused, so a cycle moves no more than one.
    scratch: TelemetryRecord,
}

/// The publisher thread's end.
pub struct TelemetryDrain {
    consumer: rtrb::Consumer<TelemetryRecord>,
}

/// A ring of `capacity` records (allocated here, once).
pub fn telemetry_ring(capacity: usize) -> (TelemetryTap, TelemetryDrain) {
    let (producer, consumer) = rtrb::RingBuffer::new(capacity.max(1));
    let tap = TelemetryTap {
        producer,
        scratch: TelemetryRecord {
            version: PROTOCOL_VERSION,
            ..TelemetryRecord::default()
        },
    };
    (tap, TelemetryDrain { consumer })
}

/// What the controller believes at a cycle, beside the cycle's record.
pub struct Beliefs<'a> {
    pub threshold_n: f64,
    pub mass_estimate_kg: f64,
    pub excitation_prediction_rmse: f64,
    /// `Controller::excitation_prediction`.
    pub prediction: control::Forecast<'a>,
}

impl TelemetryTap {
    /// Hands one cycle to the publisher; never blocks, never allocates.
    #[inline]
    pub fn push(
        &mut self,
        cycle: &CycleRecord,
        beliefs: &Beliefs<'_>,
        counters: &SharedCounters,
        deadline_missed: bool,
    ) {
        let r = &mut self.scratch;
        r.plant_state = counters.plant_state.load(Relaxed);
        r.rejected = cycle.rejected;
        r.reset_before = u8::from(cycle.reset_before);
        r.deadline_missed = u8::from(deadline_missed);
        r.wake_mono_ns = cycle.wake_mono_ns;
        r.sample = cycle.sample;
        r.command = cycle.command;
        r.threshold_n = beliefs.threshold_n;
        r.controller_force_n = cycle.controller_force_n;
        r.expected_amplitude = cycle.expected_amplitude;
        r.expected_period_s = cycle.expected_period_s;
        r.expected_start_s = cycle.expected_start_s;
        r.mass_estimate_kg = beliefs.mass_estimate_kg;
        r.excitation_prediction_rmse = beliefs.excitation_prediction_rmse;
        let control::Forecast {
            t0_s,
            dt_s,
            excitation: u,
        } = beliefs.prediction;
        r.excitation_prediction_t0_s = t0_s;
        r.excitation_prediction_dt_s = resample(dt_s, u, &mut r.excitation_prediction);
        r.cycles = counters.cycles.load(Relaxed);
        r.deadline_misses = counters.deadline_misses.load(Relaxed);
        r.rejected_samples = counters.rejected_samples.load(Relaxed);
        r.fallbacks = counters.fallbacks.load(Relaxed);
        r.solver_failures = counters.solver_failures.load(Relaxed);
        r.telemetry_dropped = counters.telemetry_dropped.load(Relaxed);
        if self.producer.push(*r).is_err() {
            SharedCounters::bump(&counters.telemetry_dropped);
        }
    }
}

/// `u` (spaced `dt_s`) at `out.len()` evenly spread points, first and last
/// included; returns their spacing. An empty prediction is all zeros.
pub fn resample(dt_s: f64, u: &[f64], out: &mut [f64; TELEMETRY_PREDICTION_POINTS]) -> f64 {
    let Some(last) = u.len().checked_sub(1) else {
        *out = [0.0; TELEMETRY_PREDICTION_POINTS];
        return 0.0;
    };
    let steps = TELEMETRY_PREDICTION_POINTS - 1;
    for (i, o) in out.iter_mut().enumerate() {
        *o = u[i * last / steps];
    }
    dt_s * last as f64 / steps as f64
}

/// What the publisher did, for the log at exit.
#[derive(Debug, Default, Clone, Copy)]
pub struct PublisherReport {
    pub published: u64,
    pub publish_errors: u64,
    pub dropped_in_ring: u64,
}

/// Starts the publisher thread: it empties the ring every 10 ms onto the
/// stream until the tap is gone (the control thread ended) and the ring is
/// empty; `counters` are the tap's, read for the drops at the end.
pub fn spawn_publisher(
    names: &ServiceNames,
    ipc: &IpcOptions,
    drain: TelemetryDrain,
    counters: Arc<SharedCounters>,
) -> std::io::Result<JoinHandle<PublisherReport>> {
    let name = names.telemetry.clone();
    let ipc = ipc.clone();
    std::thread::Builder::new()
        .name("tendond-telemetry".to_owned())
        .spawn(move || publish_until_abandoned(&name, &ipc, drain, &counters))
}

fn publish_until_abandoned(
    name: &str,
    ipc: &IpcOptions,
    mut drain: TelemetryDrain,
    counters: &SharedCounters,
) -> PublisherReport {
    // Ports of `ipc::Service` stay on the thread that opened them.
    let publisher = create_node("tendond-telemetry", ipc)
        .and_then(|node| Ok((open_stream_publisher::<TelemetryRecord>(&node, name)?, node)));
    let publisher = match publisher {
        Ok(p) => Some(p),
        Err(e) => {
            warn!("no telemetry service (records are discarded): {e}");
            None
        }
    };
    let mut report = PublisherReport::default();
    loop {
        while let Ok(r) = drain.consumer.pop() {
            let Some((p, _)) = &publisher else { continue };
            match p.publish(r) {
                Ok(_) => report.published += 1,
                Err(_) => report.publish_errors += 1,
            }
        }
        // Abandoned and emptied: the last records are out.
        if drain.consumer.is_abandoned() && drain.consumer.is_empty() {
            break;
        }
        std::thread::sleep(PUBLISH_PERIOD);
    }
    report.dropped_in_ring = counters.telemetry_dropped.load(Relaxed);
    if report.dropped_in_ring > 0 || report.publish_errors > 0 {
        warn!(
            dropped = report.dropped_in_ring,
            publish_errors = report.publish_errors,
            "telemetry records lost"
        );
    } else {
        info!(published = report.published, "telemetry stream closed");
    }
    report
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn resampling_keeps_both_ends_and_the_span() {
        let u: Vec<f64> = (0..151).map(|i| i as f64).collect();
        let mut out = [0.0; TELEMETRY_PREDICTION_POINTS];
        let dt = resample(0.001, &u, &mut out);
        assert_eq!(out[0], 0.0);
        assert_eq!(out[TELEMETRY_PREDICTION_POINTS - 1], 150.0);
        assert!((dt * (TELEMETRY_PREDICTION_POINTS - 1) as f64 - 0.150).abs() < 1e-12);
        assert_eq!(resample(0.001, &[], &mut out), 0.0);
        assert!(out.iter().all(|&v| v == 0.0));
    }

    #[test]
    fn a_full_ring_counts_drops_and_never_blocks() {
        let (mut tap, mut drain) = telemetry_ring(2);
        let counters = SharedCounters::default();
        let beliefs = Beliefs {
            threshold_n: 3000.0,
            mass_estimate_kg: 70.0,
            excitation_prediction_rmse: f64::NAN,
            prediction: control::Forecast {
                t0_s: 0.0,
                dt_s: 0.001,
                excitation: &[0.5; 10],
            },
        };
        for seq in 1..=5 {
            let mut c = CycleRecord::default();
            c.sample.sequence = seq;
            tap.push(&c, &beliefs, &counters, false);
        }
        assert_eq!(counters.telemetry_dropped.load(Relaxed), 3);
        assert_eq!(counters.snapshot().telemetry_dropped, 3);
        let a = drain.consumer.pop().unwrap();
        let b = drain.consumer.pop().unwrap();
        assert_eq!((a.sample.sequence, b.sample.sequence), (1, 2));
        assert_eq!(b.threshold_n, 3000.0);
        assert_eq!(b.excitation_prediction[3], 0.5);
        assert!(drain.consumer.pop().is_err());
        let mut c = CycleRecord::default();
        c.sample.sequence = 6;
        tap.push(&c, &beliefs, &counters, true);
        let r = drain.consumer.pop().unwrap();
        assert_eq!((r.telemetry_dropped, r.deadline_missed), (3, 1));
    }
}
