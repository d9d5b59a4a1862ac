//! The step-by-step trace of a run as CSV, for plotting and for debugging a
//! run against another implementation.

use crate::simulate::Sample;
use std::io::{self, Write};

/// The trace's columns, in order.
/// - `excitation` is the true u(t) that drives the plant; `measured_excitation`
///   the excitation the device reported (PERSON.md's envelope m(t), or the
///   device chain's envelope of raw EMG).
/// - `actuator_force_n` is a, the force the actuator applied over the step;
///   `commanded_actuator_force_n` is c, what the device link handed it
///   (DEVICE.md; the two are equal for the ideal actuator).
/// - `raw_emg_mv` is the newest 2 kHz raw EMG sample at or before the newest
///   sensor sample (held, so each raw sample appears on several rows), `nan`
///   where the device reports an envelope (so every cell parses as a number).
pub const HEADER: &str = "t_s,excitation,activation,tendon_force_n,mtu_length_m,mtu_velocity_mps,actuator_force_n,measured_excitation,commanded_actuator_force_n,raw_emg_mv";

/// A raw EMG value with 6 decimals, or `nan` where there is none.
struct RawEmgCell(Option<f64>);

impl std::fmt::Display for RawEmgCell {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.0 {
            Some(mv) => write!(f, "{mv:.6}"),
            None => f.write_str("nan"),
        }
    }
}

/// Writes every `every`-th sample of a run.
pub struct TraceWriter<W: Write> {
    out: W,
    every: usize,
    seen: usize,
    /// The first write error; later samples are dropped so the run itself
    /// never stops for a full disk, and the caller reports it at the end.
    error: Option<io::Error>,
}

impl<W: Write> TraceWriter<W> {
    /// Writes the header; `every` is at least 1.
    pub fn new(mut out: W, every: usize) -> io::Result<Self> {
        writeln!(out, "{HEADER}")?;
        Ok(Self {
            out,
            every: every.max(1),
            seen: 0,
            error: None,
        })
    }

    /// Records a sample if it is one of every `every`.
    pub fn record(&mut self, s: &Sample) {
        let due = self.seen.is_multiple_of(self.every);
        self.seen += 1;
        if !due || self.error.is_some() {
            return;
        }
        let written = writeln!(
            self.out,
            "{:.6},{:.9},{:.9},{:.6},{:.9},{:.9},{:.6},{:.9},{:.6},{}",
            s.t_s,
            s.excitation,
            s.state.activation,
            s.outputs.tendon_force_n,
            s.state.mtu_length_m,
            s.state.mtu_velocity_mps,
            s.actuator_force_n,
            s.measured_excitation,
            s.commanded_actuator_force_n,
            RawEmgCell(s.raw_emg_mv),
        );
        if let Err(e) = written {
            self.error = Some(e);
        }
    }

    /// Flushes and returns the first error of the whole trace, if any.
    pub fn finish(mut self) -> io::Result<()> {
        if let Some(e) = self.error.take() {
            return Err(e);
        }
        self.out.flush()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::simulate::{Condition, Simulation, Timing};
    use model::{Model, Params};

    #[test]
    fn writes_the_header_and_every_kth_step() {
        let model = Model::new(&Params::default());
        let timing = Timing {
            dt_s: 0.00025,
            zoh_s: 0.01,
        };
        let sim = Simulation::new(&model, Condition::new(1.0, 0.4, 1), timing).unwrap();
        let mut buffer = Vec::new();
        let mut trace = TraceWriter::new(&mut buffer, 4).unwrap();
        sim.run_open_loop(|s| trace.record(s));
        trace.finish().unwrap();
        let text = String::from_utf8(buffer).unwrap();
        let mut lines = text.lines();
        assert_eq!(lines.next(), Some(HEADER));
        let rows: Vec<&str> = lines.collect();
        assert_eq!(rows.len(), 400);
        assert!(rows[1].starts_with("0.001000,"));
        assert_eq!(rows[0].split(',').count(), 10);
        // The same first sample as the reference trace of MODEL.md.
        assert!(rows[0].contains(",1030.050000,"), "{}", rows[0]);
    }
}
