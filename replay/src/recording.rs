//! A recorded session as CSV: the column contract of docs/drivers.md.
//!
//! Required columns (any order, others ignored): `t_s`, `tendon_force_n`,
//! `mtu_length_m`, `mtu_velocity_mps`, the measured excitation
//! (`measured_excitation`, else `excitation`) and the applied actuator force
//! (`applied_actuator_force_n`, else `actuator_force_n`). `activation` is
//! optional (else the measured excitation stands in for it). So the trace of
//! `plant-sim simulate --trace` is accepted as it is.

use device::Measurement;

/// The longest time span a recording may cover (s): 4 h, beyond any lab
/// session. It keeps the resampled sample count, and what a replay reserves
/// for it, bounded (4 h at the 1 kHz device link is 14.4 million samples).
pub const MAX_SPAN_S: f64 = 4.0 * 3600.0;

/// The most rows a recording may hold: `MAX_SPAN_S` at 4 kHz, the rate of
/// `plant-sim simulate --trace`, the fastest recording of this format.
pub const MAX_ROWS: usize = 4 * 3600 * 4000 + 1;

/// Why a recording cannot be replayed; each names the line (1 = the header).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RecordingError {
    #[error("line 1: the file is empty (expected a header: t_s,measured_excitation,...)")]
    Empty,
    #[error("line 1: no column `{0}` in the header")]
    MissingColumn(&'static str),
    #[error("line 1: column `{0}` appears twice")]
    DuplicateColumn(String),
    #[error("line {line}: {got} fields, the header has {expected}")]
    FieldCount {
        line: usize,
        got: usize,
        expected: usize,
    },
    #[error("line {line}: column `{column}`: `{value}` is not a finite number")]
    NotANumber {
        line: usize,
        column: &'static str,
        value: String,
    },
    #[error(
        "line {line}: time {} s goes back (the line before is at {} s)",
        seconds(*.t_s), seconds(*.previous_s)
    )]
    TimeGoesBack {
        line: usize,
        t_s: f64,
        previous_s: f64,
    },
    #[error("line 2: no samples after the header")]
    NoSamples,
    #[error(
        "line {line}: column `t_s`: time {} s is {} s after the first row's {} s; \
         a recording spans at most {MAX_SPAN_S} s (4 h)",
        seconds(*.t_s), seconds(.t_s - .first_s), seconds(*.first_s)
    )]
    SpanTooLong { line: usize, t_s: f64, first_s: f64 },
    #[error(
        "line {line}: more than {max_rows} rows; a recording holds at most {max_rows} (4 h at 4 kHz)"
    )]
    TooManyRows { line: usize, max_rows: usize },
}

/// A time for a message: plain when of human size, else in exponent form
/// (1e300, not three hundred digits).
fn seconds(t_s: f64) -> String {
    if t_s.abs() < 1e9 {
        format!("{t_s}")
    } else {
        format!("{t_s:e}")
    }
}

/// One recorded sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Row {
    pub t_s: f64,
    pub measurement: Measurement,
}

/// Where each quantity sits in a line.
struct Columns {
    count: usize,
    t_s: usize,
    excitation: usize,
    activation: Option<usize>,
    tendon_force_n: usize,
    mtu_length_m: usize,
    mtu_velocity_mps: usize,
    applied_n: usize,
}

impl Columns {
    fn of(header: &str) -> Result<Self, RecordingError> {
        let names: Vec<&str> = header.split(',').map(str::trim).collect();
        for (i, n) in names.iter().enumerate() {
            if names[..i].contains(n) {
                return Err(RecordingError::DuplicateColumn((*n).to_owned()));
            }
        }
        let find = |n: &str| names.iter().position(|c| *c == n);
        let need = |n: &'static str| find(n).ok_or(RecordingError::MissingColumn(n));
        Ok(Self {
            count: names.len(),
            t_s: need("t_s")?,
            excitation: find("measured_excitation").map_or_else(|| need("excitation"), Ok)?,
            activation: find("activation"),
            tendon_force_n: need("tendon_force_n")?,
            mtu_length_m: need("mtu_length_m")?,
            mtu_velocity_mps: need("mtu_velocity_mps")?,
            applied_n: find("applied_actuator_force_n")
                .map_or_else(|| need("actuator_force_n"), Ok)?,
        })
    }

    fn row(&self, line: usize, text: &str) -> Result<Row, RecordingError> {
        let fields: Vec<&str> = text.split(',').map(str::trim).collect();
        if fields.len() != self.count {
            return Err(RecordingError::FieldCount {
                line,
                got: fields.len(),
                expected: self.count,
            });
        }
        let num = |i: usize, column: &'static str| {
            fields[i]
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| RecordingError::NotANumber {
                    line,
                    column,
                    value: fields[i].to_owned(),
                })
        };
        let t_s = num(self.t_s, "t_s")?;
        let excitation = num(self.excitation, "measured_excitation")?;
        let activation = match self.activation {
            Some(i) => num(i, "activation")?,
            None => excitation,
        };
        Ok(Row {
            t_s,
            measurement: Measurement {
                time_s: t_s,
                tendon_force_n: num(self.tendon_force_n, "tendon_force_n")?,
                mtu_length_m: num(self.mtu_length_m, "mtu_length_m")?,
                mtu_velocity_mps: num(self.mtu_velocity_mps, "mtu_velocity_mps")?,
                activation,
                excitation,
                applied_actuator_force_n: num(self.applied_n, "applied_actuator_force_n")?,
            },
        })
    }
}

/// Parses a whole recording; blank lines are skipped. Time never goes back,
/// spans at most `MAX_SPAN_S`, over at most `MAX_ROWS` rows.
pub fn parse(text: &str) -> Result<Vec<Row>, RecordingError> {
    parse_at_most(text, MAX_ROWS)
}

fn parse_at_most(text: &str, max_rows: usize) -> Result<Vec<Row>, RecordingError> {
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty());
    let Some((_, header)) = lines.next() else {
        return Err(RecordingError::Empty);
    };
    let columns = Columns::of(header)?;
    let mut rows: Vec<Row> = Vec::new();
    for (i, text) in lines {
        let line = i + 1;
        if rows.len() == max_rows {
            return Err(RecordingError::TooManyRows { line, max_rows });
        }
        let row = columns.row(line, text)?;
        if let (Some(first), Some(prev)) = (rows.first(), rows.last()) {
            if row.t_s < prev.t_s {
                return Err(RecordingError::TimeGoesBack {
                    line,
                    t_s: row.t_s,
                    previous_s: prev.t_s,
                });
            }
            // A span that overflows to infinity is beyond the bound too.
            if row.t_s - first.t_s > MAX_SPAN_S {
                return Err(RecordingError::SpanTooLong {
                    line,
                    t_s: row.t_s,
                    first_s: first.t_s,
                });
            }
        }
        rows.push(row);
    }
    if rows.is_empty() {
        return Err(RecordingError::NoSamples);
    }
    Ok(rows)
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
        let (first, last) = (self.rows[0].t_s, self.rows[self.rows.len() - 1].t_s);
        let spans = ((last - first) / self.period_s + 1e-9).floor() as u64;
        spans.saturating_add(1)
    }

    /// Sample `n`, with its time counted from the recording's first row.
    pub fn at(&mut self, n: u64) -> Measurement {
        let first = self.rows[0].t_s;
        let t = first + n as f64 * self.period_s;
        while self.cursor + 1 < self.rows.len() && self.rows[self.cursor + 1].t_s <= t + 1e-9 {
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

    const TRACE: &str = "t_s,excitation,activation,tendon_force_n,mtu_length_m,mtu_velocity_mps,actuator_force_n\n\
        0.000000,0.0,0.01,1500.0,0.30,0.0,0.0\n\
        0.000250,0.1,0.02,1510.0,0.30,0.01,0.0\n\
        0.001000,0.2,0.03,1520.0,0.31,0.02,5.0\n";

    #[test]
    fn the_projects_own_trace_is_accepted_as_it_is() {
        let rows = parse(TRACE).unwrap();
        assert_eq!(rows.len(), 3);
        assert_eq!(rows[2].measurement.applied_actuator_force_n, 5.0);
        assert_eq!(rows[1].measurement.excitation, 0.1);
        assert_eq!(rows[1].measurement.activation, 0.02);
    }

    #[test]
    fn measured_excitation_wins_over_excitation_and_activation_is_optional() {
        let csv = "excitation,t_s,measured_excitation,tendon_force_n,mtu_length_m,mtu_velocity_mps,applied_actuator_force_n\n\
                   0.9,0,0.25,1000,0.3,0,0\n";
        let m = parse(csv).unwrap()[0].measurement;
        assert_eq!((m.excitation, m.activation), (0.25, 0.25));
    }

    #[test]
    fn malformed_files_name_their_line() {
        let cases = [
            ("".to_owned(), "line 1:"),
            ("\n\n".to_owned(), "line 1:"),
            (
                "t_s,excitation\n0,0\n".to_owned(),
                "line 1: no column `tendon_force_n`",
            ),
            (
                TRACE.replace("1510.0", "abc"),
                "line 3: column `tendon_force_n`: `abc`",
            ),
            (TRACE.replace("1510.0", "NaN"), "line 3:"),
            (
                TRACE.replace("0.001000", "0.000100"),
                "line 4: time 0.0001 s goes back",
            ),
            (
                TRACE.replace(",5.0", ""),
                "line 4: 6 fields, the header has 7",
            ),
            (
                TRACE.lines().next().unwrap().to_owned(),
                "line 2: no samples",
            ),
        ];
        for (csv, want) in cases {
            let e = parse(&csv).unwrap_err().to_string();
            assert!(e.starts_with(want), "{csv:?}: {e}");
        }
    }

    const HEADER: &str =
        "t_s,excitation,tendon_force_n,mtu_length_m,mtu_velocity_mps,actuator_force_n";

    fn at_times(times: &[&str]) -> String {
        let rows: Vec<String> = times
            .iter()
            .map(|t| format!("{t},0,1500,0.3,0,0"))
            .collect();
        format!("{HEADER}\n{}\n", rows.join("\n"))
    }

    #[test]
    fn a_span_beyond_the_bound_is_refused_naming_the_line_the_column_and_the_bound() {
        let cases = [
            (
                at_times(&["0", "1", "1e300"]),
                "line 4: column `t_s`: time 1e300 s is 1e300 s after the first row's 0 s; \
                 a recording spans at most 14400 s (4 h)",
            ),
            (
                at_times(&["-1.7e308", "1.7e308"]),
                "line 3: column `t_s`: time 1.7e308 s is inf s after",
            ),
            (
                at_times(&["10", "14410.001"]),
                "line 3: column `t_s`: time 14410.001 s is",
            ),
            (
                at_times(&["1e300", "-1e300"]),
                "line 3: time -1e300 s goes back",
            ),
        ];
        for (csv, want) in cases {
            let e = parse(&csv).unwrap_err().to_string();
            assert!(e.starts_with(want), "{csv:?}: {e}");
        }
    }

    #[test]
    fn a_recording_of_exactly_the_bound_spans_its_samples_and_huge_times_alone_are_read() {
        let rows = parse(&at_times(&["-1e300", "-1e300"])).unwrap();
        assert_eq!(Resampled::new(&rows, 1e-3).samples(), 1);
        let rows = parse(&at_times(&["0", "14400"])).unwrap();
        assert_eq!(Resampled::new(&rows, 1e-3).samples(), 14_400_001);
    }

    #[test]
    fn the_sample_count_saturates_for_rows_beyond_the_bound() {
        let row = |t_s| Row {
            t_s,
            measurement: parse(TRACE).unwrap()[0].measurement,
        };
        let rows = [row(0.0), row(1e300)];
        assert_eq!(Resampled::new(&rows, 1e-3).samples(), u64::MAX);
    }

    #[test]
    fn rows_beyond_the_count_are_refused_naming_the_line() {
        let csv = at_times(&["0", "0", "0.5", "1"]);
        assert_eq!(parse_at_most(&csv, 4).unwrap().len(), 4);
        let e = parse_at_most(&csv, 3).unwrap_err().to_string();
        assert_eq!(
            e,
            "line 5: more than 3 rows; a recording holds at most 3 (4 h at 4 kHz)"
        );
    }

    #[test]
    fn resampling_holds_the_last_row_at_each_period() {
        let rows = parse(TRACE).unwrap();
        let mut r = Resampled::new(&rows, 0.0005);
        assert_eq!(r.samples(), 3);
        assert_eq!(r.at(0).tendon_force_n, 1500.0);
        assert_eq!(r.at(1).tendon_force_n, 1510.0);
        let last = r.at(2);
        assert_eq!((last.tendon_force_n, last.time_s), (1520.0, 0.001));
    }
}
