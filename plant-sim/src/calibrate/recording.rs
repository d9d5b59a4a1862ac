//! A recorded session read back from the trace format (`trace::HEADER`):
//! the signals a device measures, checked line by line.

use std::fmt;

/// The columns the calibration uses. The trace's `activation` is not among
/// them: a device cannot measure it, so the fit rebuilds it from the
/// excitation. Other columns are ignored.
pub const REQUIRED_COLUMNS: [&str; 6] = [
    "t_s",
    "excitation",
    "tendon_force_n",
    "mtu_length_m",
    "mtu_velocity_mps",
    "actuator_force_n",
];

/// The longest time span a trace may cover (s): 4 h, beyond any lab
/// session. The fit's work and memory grow with the trace.
pub const MAX_SPAN_S: f64 = 4.0 * 3600.0;

/// The most samples a trace may hold: `MAX_SPAN_S` at 4 kHz, the rate of
/// `plant-sim simulate --trace`, the fastest trace of this format.
pub const MAX_SAMPLES: usize = 4 * 3600 * 4000 + 1;

/// The measured signals, one entry per sample, time strictly increasing.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Recording {
    pub t_s: Vec<f64>,
    /// u, the muscle excitation in [0, 1].
    pub excitation: Vec<f64>,
    pub tendon_force_n: Vec<f64>,
    pub mtu_length_m: Vec<f64>,
    /// L̇_MT, lengthening positive.
    pub mtu_velocity_mps: Vec<f64>,
    /// F_ac, held from this sample to the next.
    pub actuator_force_n: Vec<f64>,
}

/// Why a trace cannot be read; lines are 1-based, the header is line 1.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RecordingError {
    #[error("the trace is empty (no header line)")]
    Empty,
    #[error("line 1: the header has no column `{0}` (a trace has {cols})", cols = REQUIRED_COLUMNS.join(", "))]
    MissingColumn(&'static str),
    #[error("line {line}: {found} fields, the header has {expected}")]
    FieldCount {
        line: usize,
        found: usize,
        expected: usize,
    },
    #[error("line {line}, column `{column}`: `{text}` is not a number")]
    NotANumber {
        line: usize,
        column: &'static str,
        text: String,
    },
    #[error("line {line}, column `{column}`: {value} is not a finite number")]
    NotFinite {
        line: usize,
        column: &'static str,
        value: f64,
    },
    #[error(
        "line {line}: time {} s does not come after {} s of the line before",
        seconds(*.t_s), seconds(*.previous_s)
    )]
    TimeNotIncreasing {
        line: usize,
        t_s: f64,
        previous_s: f64,
    },
    #[error("line {line}: excitation {value} is outside [0, 1]")]
    ExcitationRange { line: usize, value: f64 },
    #[error(
        "line {line}, column `t_s`: time {} s is {} s after the first sample's {} s; \
         a trace spans at most {MAX_SPAN_S} s (4 h)",
        seconds(*.t_s), seconds(.t_s - .first_s), seconds(*.first_s)
    )]
    SpanTooLong { line: usize, t_s: f64, first_s: f64 },
    #[error(
        "line {line}: more than {max_samples} samples; a trace holds at most {max_samples} (4 h at 4 kHz)"
    )]
    TooManySamples { line: usize, max_samples: usize },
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

impl Recording {
    /// Parses the text of a trace file: time strictly increasing over at most
    /// `MAX_SPAN_S` and `MAX_SAMPLES`.
    pub fn parse(text: &str) -> Result<Self, RecordingError> {
        Self::parse_at_most(text, MAX_SAMPLES)
    }

    fn parse_at_most(text: &str, max_samples: usize) -> Result<Self, RecordingError> {
        let mut lines = text
            .lines()
            .enumerate()
            .filter(|(_, l)| !l.trim().is_empty());
        let (_, header) = lines.next().ok_or(RecordingError::Empty)?;
        let names: Vec<&str> = header.split(',').map(str::trim).collect();
        let mut index = [0usize; REQUIRED_COLUMNS.len()];
        for (slot, column) in index.iter_mut().zip(REQUIRED_COLUMNS) {
            *slot = names
                .iter()
                .position(|n| *n == column)
                .ok_or(RecordingError::MissingColumn(column))?;
        }
        let mut recording = Recording::default();
        let mut row = [0.0; REQUIRED_COLUMNS.len()];
        for (i, text_line) in lines {
            let line = i + 1;
            if recording.len() == max_samples {
                return Err(RecordingError::TooManySamples { line, max_samples });
            }
            let fields: Vec<&str> = text_line.split(',').map(str::trim).collect();
            if fields.len() != names.len() {
                return Err(RecordingError::FieldCount {
                    line,
                    found: fields.len(),
                    expected: names.len(),
                });
            }
            for ((value, &at), column) in row.iter_mut().zip(&index).zip(REQUIRED_COLUMNS) {
                *value = parse_field(fields[at], line, column)?;
            }
            recording.push(line, row)?;
        }
        Ok(recording)
    }

    fn push(
        &mut self,
        line: usize,
        row: [f64; REQUIRED_COLUMNS.len()],
    ) -> Result<(), RecordingError> {
        let [
            t_s,
            excitation,
            tendon_force_n,
            mtu_length_m,
            mtu_velocity_mps,
            actuator_force_n,
        ] = row;
        if let Some(&previous_s) = self.t_s.last()
            && t_s <= previous_s
        {
            return Err(RecordingError::TimeNotIncreasing {
                line,
                t_s,
                previous_s,
            });
        }
        // A span that overflows to infinity is beyond the bound too.
        if let Some(&first_s) = self.t_s.first()
            && t_s - first_s > MAX_SPAN_S
        {
            return Err(RecordingError::SpanTooLong { line, t_s, first_s });
        }
        if !(0.0..=1.0).contains(&excitation) {
            return Err(RecordingError::ExcitationRange {
                line,
                value: excitation,
            });
        }
        self.t_s.push(t_s);
        self.excitation.push(excitation);
        self.tendon_force_n.push(tendon_force_n);
        self.mtu_length_m.push(mtu_length_m);
        self.mtu_velocity_mps.push(mtu_velocity_mps);
        self.actuator_force_n.push(actuator_force_n);
        Ok(())
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.t_s.len()
    }

    pub fn is_empty(&self) -> bool {
        self.t_s.is_empty()
    }

    /// Time from the first sample to the last.
    pub fn duration_s(&self) -> f64 {
        match (self.t_s.first(), self.t_s.last()) {
            (Some(first), Some(last)) => last - first,
            _ => 0.0,
        }
    }

    /// Number of excitation bursts (hops) that begin inside the recording:
    /// rises above a tenth of the peak excitation after being below it.
    pub fn hops(&self) -> usize {
        let peak = self.excitation.iter().copied().fold(0.0, f64::max);
        if peak <= 0.0 {
            return 0;
        }
        let on = 0.1 * peak;
        let mut active = self.excitation.first().is_some_and(|&u| u > on);
        let mut bursts = usize::from(active);
        for &u in &self.excitation {
            if !active && u > on {
                bursts += 1;
            }
            active = u > on;
        }
        bursts
    }
}

fn parse_field(text: &str, line: usize, column: &'static str) -> Result<f64, RecordingError> {
    let value: f64 = text.parse().map_err(|_| RecordingError::NotANumber {
        line,
        column,
        text: text.to_owned(),
    })?;
    if !value.is_finite() {
        return Err(RecordingError::NotFinite {
            line,
            column,
            value,
        });
    }
    Ok(value)
}

impl fmt::Display for Recording {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} samples over {:.3} s, {} hops",
            self.len(),
            self.duration_s(),
            self.hops()
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::trace::HEADER;

    fn trace(rows: &[&str]) -> String {
        std::iter::once(HEADER)
            .chain(rows.iter().copied())
            .collect::<Vec<_>>()
            .join("\n")
    }

    #[test]
    fn reads_the_trace_format_and_ignores_other_columns() {
        let text = trace(&[
            "0.0,0.0,0.0,1030.05,0.366,0.0,0.0,0.0",
            "0.00025,0.01,0.0,1030.00,0.366,0.0001,5.0,0.0",
        ]);
        let r = Recording::parse(&text).unwrap();
        assert_eq!(r.len(), 2);
        assert_eq!(r.tendon_force_n[1], 1030.0);
        assert_eq!(r.actuator_force_n[1], 5.0);
        let reordered = "excitation,t_s,extra,tendon_force_n,mtu_length_m,mtu_velocity_mps,actuator_force_n\n0.5,1.0,x,1,2,3,4\n";
        let r = Recording::parse(reordered).unwrap();
        assert_eq!((r.t_s[0], r.excitation[0]), (1.0, 0.5));
    }

    #[test]
    fn names_the_line_of_what_is_wrong() {
        let cases = [
            (trace(&["0.0,0.0,0.0,1.0,0.3,0.0"]), "line 2: 6 fields"),
            (
                trace(&["0.0,0.0,0.0,abc,0.3,0.0,0.0,0.0"]),
                "line 2, column `tendon_force_n`: `abc`",
            ),
            (
                trace(&[
                    "0.0,0.0,0.0,1,0.3,0.0,0.0,0.0",
                    "0.0,0.0,0.0,NaN,0.3,0.0,0.0,0.0",
                ]),
                "line 3, column `tendon_force_n`: NaN",
            ),
            (
                trace(&[
                    "0.1,0.0,0.0,1,0.3,0.0,0.0,0.0",
                    "0.05,0.0,0.0,1,0.3,0.0,0.0,0.0",
                ]),
                "line 3: time 0.05 s",
            ),
            (trace(&["0.1,1.5,0.0,1,0.3,0.0,0.0,0.0"]), "excitation 1.5"),
            (
                "t_s,excitation\n0,0\n".to_owned(),
                "no column `tendon_force_n`",
            ),
            (String::new(), "empty"),
        ];
        for (text, expected) in cases {
            let e = Recording::parse(&text).unwrap_err().to_string();
            assert!(e.contains(expected), "{e} should contain {expected}");
        }
    }

    #[test]
    fn a_span_beyond_the_bound_is_refused_naming_the_line_the_column_and_the_bound() {
        let row = |t: &str| format!("{t},0.0,0.0,1,0.3,0.0,0.0,0.0");
        let cases = [
            (
                trace(&[&row("0"), &row("1"), &row("1e300")]),
                "line 4, column `t_s`: time 1e300 s is 1e300 s after the first sample's 0 s; \
                 a trace spans at most 14400 s (4 h)",
            ),
            (
                trace(&[&row("-1.7e308"), &row("1.7e308")]),
                "line 3, column `t_s`: time 1.7e308 s is inf s after",
            ),
            (
                trace(&[&row("10"), &row("14410.001")]),
                "line 3, column `t_s`: time 14410.001 s is",
            ),
            (
                trace(&[&row("1e300"), &row("-1e300")]),
                "line 3: time -1e300 s does not come after",
            ),
        ];
        for (text, expected) in cases {
            let e = Recording::parse(&text).unwrap_err().to_string();
            assert!(e.starts_with(expected), "{e} should start with {expected}");
        }
        let r = Recording::parse(&trace(&[&row("0"), &row("14400")])).unwrap();
        assert_eq!(r.duration_s(), MAX_SPAN_S);
    }

    #[test]
    fn samples_beyond_the_count_are_refused_naming_the_line() {
        let row = |t: &str| format!("{t},0.0,0.0,1,0.3,0.0,0.0,0.0");
        let text = trace(&[&row("0"), &row("0.5"), &row("1")]);
        assert_eq!(Recording::parse_at_most(&text, 3).unwrap().len(), 3);
        let e = Recording::parse_at_most(&text, 2).unwrap_err().to_string();
        assert_eq!(
            e,
            "line 4: more than 2 samples; a trace holds at most 2 (4 h at 4 kHz)"
        );
    }

    #[test]
    fn counts_excitation_bursts() {
        let excitation: Vec<f64> = (0..1000)
            .map(|i| {
                (2.0 * std::f64::consts::PI * i as f64 / 400.0)
                    .sin()
                    .max(0.0)
            })
            .collect();
        let r = Recording {
            t_s: (0..1000).map(f64::from).collect(),
            excitation,
            ..Recording::default()
        };
        assert_eq!(r.hops(), 3);
    }
}
