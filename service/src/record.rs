//! A preallocated ring of every decision cycle (sample, expectation, command,
//! timings), dumped to CSV off the control thread so a run can be replayed
//! offline through `control`.

use std::io::Write;

use protocol::{ActuatorCommand, SampleError, SensorSample};

/// One answered decision tick.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct CycleRecord {
    /// When the control thread woke for this sample.
    pub wake_mono_ns: u64,
    pub sample: SensorSample,
    /// 0 = accepted, else [`reject_code`] of the validation error.
    pub rejected: u8,
    /// `Controller::reset` ran before this cycle (plant lost or new).
    pub reset_before: bool,
    /// The excitation the controller expected (amplitude as handed to it).
    pub expected_amplitude: f64,
    pub expected_period_s: f64,
    pub expected_start_s: f64,
    /// The controller's answer before the final clamp.
    pub controller_force_n: f64,
    pub command: ActuatorCommand,
}

/// One sample error of each kind, in the order of their codes (1, 2, ...):
/// the record keeps the code, its CSV writes the error's own
/// [`SampleError::kind`].
const CODED: [SampleError; 8] = [
    SampleError::WrongVersion {
        expected: 0,
        got: 0,
    },
    SampleError::NotFinite { field: "" },
    SampleError::OutOfRange {
        field: "",
        value: 0.0,
        min: 0.0,
        max: 0.0,
    },
    SampleError::ZeroSequence,
    SampleError::SequenceWentBack {
        previous: 0,
        got: 0,
    },
    SampleError::Repeated { sequence: 0 },
    SampleError::Stale {
        age_ns: 0,
        max_ns: 0,
    },
    SampleError::FromTheFuture { ahead_ns: 0 },
];

/// The record's code of a rejected sample (0 is kept for "accepted");
/// exhaustive, so that a new kind of error needs a code.
pub fn reject_code(e: &SampleError) -> u8 {
    match e {
        SampleError::WrongVersion { .. } => 1,
        SampleError::NotFinite { .. } => 2,
        SampleError::OutOfRange { .. } => 3,
        SampleError::ZeroSequence => 4,
        SampleError::SequenceWentBack { .. } => 5,
        SampleError::Repeated { .. } => 6,
        SampleError::Stale { .. } => 7,
        SampleError::FromTheFuture { .. } => 8,
    }
}

/// The kind of error a record's code stands for ("" when accepted).
pub fn reject_name(code: u8) -> &'static str {
    match code {
        0 => "",
        c => CODED
            .get(usize::from(c) - 1)
            .map_or("unknown", SampleError::kind),
    }
}

/// Fixed-capacity ring; pushing never allocates and overwrites the oldest.
#[derive(Debug)]
pub struct Recorder {
    buf: Vec<CycleRecord>,
    next: usize,
    len: usize,
    pushed: u64,
}

impl Recorder {
    /// Allocates and touches all `capacity` records up front.
    pub fn with_capacity(capacity: usize) -> Self {
        Self {
            buf: vec![CycleRecord::default(); capacity.max(1)],
            next: 0,
            len: 0,
            pushed: 0,
        }
    }

    #[inline]
    pub fn push(&mut self, r: &CycleRecord) {
        self.buf[self.next] = *r;
        self.next = (self.next + 1) % self.buf.len();
        self.len = (self.len + 1).min(self.buf.len());
        self.pushed += 1;
    }

    pub fn len(&self) -> usize {
        self.len
    }

    /// Records overwritten because the ring was full.
    pub fn dropped(&self) -> u64 {
        self.pushed - self.len as u64
    }

    /// Oldest first.
    pub fn iter(&self) -> impl Iterator<Item = &CycleRecord> {
        let cap = self.buf.len();
        let start = (self.next + cap - self.len) % cap;
        (0..self.len).map(move |i| &self.buf[(start + i) % cap])
    }

    pub const CSV_HEADER: &'static str = "wake_mono_ns,sequence,plant_session,tick,tick_mono_ns,\
sample_publish_mono_ns,plant_time_s,tendon_force_n,mtu_length_m,mtu_velocity_mps,activation,\
excitation,applied_actuator_force_n,rejected,reset_before,expected_amplitude,expected_period_s,\
expected_start_s,controller_force_n,actuator_force_n,mode,flags,horizon_steps,\
predicted_peak_n,predicted_peak_after_s,solve_time_ns,command_publish_mono_ns";

    /// Writes every record as CSV (full f64 precision, so a replay is exact).
    pub fn write_csv(&self, out: &mut impl Write) -> std::io::Result<()> {
        writeln!(out, "{}", Self::CSV_HEADER)?;
        for r in self.iter() {
            let s = &r.sample;
            let c = &r.command;
            writeln!(
                out,
                "{},{},{},{},{},{},{:?},{:?},{:?},{:?},{:?},{:?},{:?},{},{},{:?},{:?},{:?},{:?},{:?},{},{},{},{:?},{:?},{},{}",
                r.wake_mono_ns,
                s.sequence,
                s.plant_session,
                s.tick,
                s.tick_mono_ns,
                s.publish_mono_ns,
                s.plant_time_s,
                s.tendon_force_n,
                s.mtu_length_m,
                s.mtu_velocity_mps,
                s.activation,
                s.excitation,
                s.applied_actuator_force_n,
                reject_name(r.rejected),
                u8::from(r.reset_before),
                r.expected_amplitude,
                r.expected_period_s,
                r.expected_start_s,
                r.controller_force_n,
                c.actuator_force_n,
                c.status,
                c.flags,
                c.horizon_steps,
                c.predicted_peak_n,
                c.predicted_peak_after_s,
                c.solve_time_ns,
                c.publish_mono_ns,
            )?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_code_names_the_kind_of_its_error() {
        for (i, e) in CODED.iter().enumerate() {
            assert_eq!(usize::from(reject_code(e)), i + 1, "{e:?}");
            assert_eq!(reject_name(reject_code(e)), e.kind());
        }
        assert_eq!(reject_name(0), "");
        assert_eq!(reject_name(200), "unknown");
    }

    fn rec(seq: u64) -> CycleRecord {
        CycleRecord {
            sample: SensorSample {
                sequence: seq,
                tendon_force_n: 0.1 + seq as f64,
                ..SensorSample::default()
            },
            ..CycleRecord::default()
        }
    }

    #[test]
    fn the_ring_keeps_the_newest_in_order() {
        let mut r = Recorder::with_capacity(3);
        for s in 1..=5 {
            r.push(&rec(s));
        }
        assert_eq!(r.len(), 3);
        assert_eq!(r.dropped(), 2);
        let seqs: Vec<u64> = r.iter().map(|c| c.sample.sequence).collect();
        assert_eq!(seqs, [3, 4, 5]);
    }

    #[test]
    fn csv_has_one_row_per_record_and_exact_floats() {
        let mut r = Recorder::with_capacity(4);
        r.push(&rec(1));
        let mut bad = rec(2);
        bad.rejected = reject_code(&SampleError::Stale {
            age_ns: 1,
            max_ns: 0,
        });
        r.push(&bad);
        let mut out = Vec::new();
        r.write_csv(&mut out).unwrap();
        let text = String::from_utf8(out).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines.len(), 3);
        let cols = Recorder::CSV_HEADER.split(',').count();
        assert!(lines.iter().all(|l| l.split(',').count() == cols));
        assert!(lines[1].contains(",1.1,"));
        assert!(lines[2].contains(",stale,"));
    }
}
