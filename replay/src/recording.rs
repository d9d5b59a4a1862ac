//! A recorded session as `tendon-replay` reads it: through the project's
//! one recording reader (the `recording` crate: CSV, MCAP, OpenSim Storage, C3D), with the
//! column contract of docs/drivers.md (`recording::Mapping::device`), then
//! held at the device link's sample period.

pub use ::recording::{MAX_ROWS, MAX_SPAN_S, RecordingError, Row};
use ::recording::{Mapping, Measurement};

/// Parses a whole recording: the column contract of docs/drivers.md, so
/// the trace of `plant-sim simulate --trace` is accepted as it is.
pub fn parse(text: &str) -> Result<Vec<Row>, RecordingError> {
    ::recording::parse(text, &Mapping::device())
}

/// Reads the recordings at `paths` (a CSV trace, an MCAP session of
/// `tendon-record` or `plant-sim simulate --trace x.mcap`, an OpenSim
/// Storage file, a C3D file; several are joined on time), with `--column
/// FIELD=NAME` options `columns`, and the excitation made from the raw EMG
/// channel `emg` where given.
pub fn read(
    paths: &[&std::path::Path],
    columns: &[String],
    emg: Option<&::recording::EmgColumn>,
) -> Result<::recording::Trace, ::recording::TraceError> {
    ::recording::read_recordings(paths, &Mapping::device(), columns, emg)
}

/// The recording held at a fixed sample period: sample n is the last row at
/// or before `first + n · period` (a recording faster than the period is
/// decimated, a slower one held).
pub struct Resampled<'a> {
    rows: &'a [Row],
    period_s: f64,
    cursor: usize,
}

impl<'a> Resampled<'a> {
    pub fn new(rows: &'a [Row], period_s: f64) -> Self {
        Self {
            rows,
            period_s,
            cursor: 0,
        }
    }

    /// How many samples the recording spans. A parsed recording spans at
    /// most `MAX_SPAN_S`; the count saturates rather than wrap for rows that
    /// did not come through `parse`.
    pub fn samples(&self) -> u64 {
        let (first, last) = (
            self.rows[0].measurement.time_s,
            self.rows[self.rows.len() - 1].measurement.time_s,
        );
        let spans = ((last - first) / self.period_s + 1e-9).floor() as u64;
        spans.saturating_add(1)
    }

    /// Sample `n`, with its time counted from the recording's first row.
    pub fn at(&mut self, n: u64) -> Measurement {
        let first = self.rows[0].measurement.time_s;
        let t = first + n as f64 * self.period_s;
        while self.cursor + 1 < self.rows.len()
            && self.rows[self.cursor + 1].measurement.time_s <= t + 1e-9
        {
            self.cursor += 1;
        }
        let mut m = self.rows[self.cursor].measurement;
        // The device's sample clock, n periods: what a driver in any
        // language computes as `n * period` for the same sample.
        m.time_s = n as f64 * self.period_s;
        m
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A row of the recording: F_T at `time_s`.
    fn row(time_s: f64, tendon_force_n: f64) -> Row {
        Row {
            line: 2,
            measurement: Measurement {
                time_s,
                tendon_force_n,
                ..Measurement::default()
            },
            commanded_actuator_force_n: None,
        }
    }

    #[test]
    fn a_recording_of_exactly_the_bound_spans_its_samples_and_huge_times_alone_are_read() {
        let text = "t_s,excitation,tendon_force_n,mtu_length_m,mtu_velocity_mps,actuator_force_n\n\
            -1e300,0,1500,0.3,0,0\n-1e300,0,1500,0.3,0,0\n";
        let rows = parse(text).unwrap();
        assert_eq!(Resampled::new(&rows, 1e-3).samples(), 1);
        let rows = [row(0.0, 1500.0), row(MAX_SPAN_S, 1500.0)];
        assert_eq!(Resampled::new(&rows, 1e-3).samples(), 14_400_001);
    }

    #[test]
    fn the_sample_count_saturates_for_rows_beyond_the_bound() {
        let rows = [row(0.0, 1500.0), row(1e300, 1500.0)];
        assert_eq!(Resampled::new(&rows, 1e-3).samples(), u64::MAX);
    }

    #[test]
    fn resampling_holds_the_last_row_at_each_period() {
        let rows = [row(0.0, 1500.0), row(0.00025, 1510.0), row(0.001, 1520.0)];
        let mut r = Resampled::new(&rows, 0.0005);
        assert_eq!(r.samples(), 3);
        assert_eq!(r.at(0).tendon_force_n, 1500.0);
        assert_eq!(r.at(1).tendon_force_n, 1510.0);
        let last = r.at(2);
        assert_eq!((last.tendon_force_n, last.time_s), (1520.0, 0.001));
    }
}
