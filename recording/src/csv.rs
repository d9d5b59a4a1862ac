//! A recording as CSV: a header line naming the columns (any order, others
//! ignored), then one row per sample; blank lines are skipped.

use crate::mapping::{FIELDS, Field, Mapping};
use crate::{Measurement, RecordingError, Row};

/// The longest time span a recording may cover (s): 4 h, beyond any lab
/// session. It bounds what a reader of it reserves: a replay's resampled
/// samples (4 h at the 1 kHz device link is 14.4 million), a fit's work.
pub const MAX_SPAN_S: f64 = 4.0 * 3600.0;

/// Why a time cannot follow the rows before it; each format words it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum OutOfOrder {
    GoesBack,
    SpanTooLong,
}

/// The one order rule of every reader: `t_s` after the row at
/// `previous_s`, and at most [`MAX_SPAN_S`] after the first at `first_s`
/// (a span that overflows to infinity is beyond the bound too).
pub(crate) fn check_time(t_s: f64, first_s: f64, previous_s: f64) -> Result<(), OutOfOrder> {
    if t_s < previous_s {
        Err(OutOfOrder::GoesBack)
    } else if t_s - first_s > MAX_SPAN_S {
        Err(OutOfOrder::SpanTooLong)
    } else {
        Ok(())
    }
}

/// The most rows a recording may hold: `MAX_SPAN_S` at 4 kHz, the rate of
/// `plant-sim simulate --trace`, the fastest recording of this format.
pub const MAX_ROWS: usize = 4 * 3600 * 4000 + 1;

/// Where each field sits in a line, with the column's name for messages.
struct Columns {
    count: usize,
    at: [Option<(usize, String)>; FIELDS],
}

impl Columns {
    fn of(header: &str, mapping: &Mapping) -> Result<Self, RecordingError> {
        let names: Vec<&str> = header.split(',').map(str::trim).collect();
        for (i, n) in names.iter().enumerate() {
            if names[..i].contains(n) {
                return Err(RecordingError::DuplicateColumn((*n).to_owned()));
            }
        }
        let mut at: [Option<(usize, String)>; FIELDS] = Default::default();
        for (slot, field) in at.iter_mut().zip(Field::ALL) {
            let wanted = mapping.names(field);
            *slot = wanted
                .iter()
                .find_map(|w| names.iter().position(|n| n == w).map(|i| (i, w.clone())));
            if slot.is_none() && !field.optional() {
                return Err(RecordingError::MissingColumn(wanted.to_vec()));
            }
        }
        Ok(Self {
            count: names.len(),
            at,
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
        let mut values = [f64::NAN; FIELDS];
        for (value, at) in values.iter_mut().zip(&self.at) {
            let Some((i, column)) = at else { continue };
            *value = fields[*i]
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| RecordingError::NotANumber {
                    line,
                    column: column.clone(),
                    value: fields[*i].to_owned(),
                })?;
        }
        let [
            t_s,
            excitation,
            activation,
            force_n,
            length_m,
            velocity_mps,
            applied_n,
            commanded_n,
        ] = values;
        Ok(Row {
            line,
            measurement: Measurement {
                time_s: t_s,
                tendon_force_n: force_n,
                mtu_length_m: length_m,
                mtu_velocity_mps: velocity_mps,
                activation: if self.at[2].is_some() {
                    activation
                } else {
                    excitation
                },
                excitation,
                applied_actuator_force_n: applied_n,
            },
            commanded_actuator_force_n: self.at[7].is_some().then_some(commanded_n),
        })
    }
}

/// Parses a whole recording with `mapping`: time never goes back, spans at
/// most `MAX_SPAN_S`, over at most `MAX_ROWS` rows, at least one.
pub fn parse(text: &str, mapping: &Mapping) -> Result<Vec<Row>, RecordingError> {
    parse_at_most(text, mapping, MAX_ROWS)
}

/// [`parse`] with a bound of `max_rows` rows.
pub fn parse_at_most(
    text: &str,
    mapping: &Mapping,
    max_rows: usize,
) -> Result<Vec<Row>, RecordingError> {
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty());
    let Some((_, header)) = lines.next() else {
        return Err(RecordingError::Empty);
    };
    let columns = Columns::of(header, mapping)?;
    let mut rows: Vec<Row> = Vec::new();
    for (i, text) in lines {
        let line = i + 1;
        if rows.len() == max_rows {
            return Err(RecordingError::TooManyRows { line, max_rows });
        }
        let row = columns.row(line, text)?;
        if let (Some(first), Some(prev)) = (rows.first(), rows.last()) {
            let t_s = row.measurement.time_s;
            let (first_s, previous_s) = (first.measurement.time_s, prev.measurement.time_s);
            match check_time(t_s, first_s, previous_s) {
                Ok(()) => {}
                Err(OutOfOrder::GoesBack) => {
                    return Err(RecordingError::TimeGoesBack {
                        line,
                        t_s,
                        previous_s,
                    });
                }
                Err(OutOfOrder::SpanTooLong) => {
                    return Err(RecordingError::SpanTooLong { line, t_s, first_s });
                }
            }
        }
        rows.push(row);
    }
    if rows.is_empty() {
        return Err(RecordingError::NoSamples);
    }
    Ok(rows)
}

#[cfg(test)]
mod tests {
    use super::*;

    const TRACE: &str = "t_s,excitation,activation,tendon_force_n,mtu_length_m,mtu_velocity_mps,actuator_force_n\n\
        0.000000,0.0,0.01,1500.0,0.30,0.0,0.0\n\
        0.000250,0.1,0.02,1510.0,0.30,0.01,0.0\n\
        0.001000,0.2,0.03,1520.0,0.31,0.02,5.0\n";

    fn read(text: &str) -> Result<Vec<Row>, RecordingError> {
        parse(text, &Mapping::device())
    }

    #[test]
    fn the_projects_own_trace_is_accepted_as_it_is() {
        let rows = read(TRACE).unwrap();
        assert_eq!(rows.len(), 3);
        assert_eq!(rows[2].measurement.applied_actuator_force_n, 5.0);
        assert_eq!(rows[1].measurement.excitation, 0.1);
        assert_eq!(rows[1].measurement.activation, 0.02);
        assert_eq!((rows[1].line, rows[1].measurement.time_s), (3, 0.00025));
    }

    #[test]
    fn measured_excitation_wins_over_excitation_and_activation_is_optional() {
        let csv = "excitation,t_s,measured_excitation,tendon_force_n,mtu_length_m,mtu_velocity_mps,applied_actuator_force_n\n\
                   0.9,0,0.25,1000,0.3,0,0\n";
        let m = read(csv).unwrap()[0].measurement;
        assert_eq!((m.excitation, m.activation), (0.25, 0.25));
    }

    #[test]
    fn a_mapping_reads_a_field_from_the_column_it_names() {
        let csv = "excitation,t_s,measured_excitation,tendon_force_n,mtu_length_m,mtu_velocity_mps,applied_actuator_force_n\n\
                   0.9,0,0.25,1000,0.3,0,0\n";
        let true_drive = Mapping::device().with(Field::Excitation, &["excitation"]);
        let m = parse(csv, &true_drive).unwrap()[0].measurement;
        assert_eq!(m.excitation, 0.9);
        let e = parse(csv, &true_drive.with(Field::TendonForce, &["force", "f"])).unwrap_err();
        assert_eq!(
            e.to_string(),
            "line 1: no column `force` or `f` in the header"
        );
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
                "t_s,t_s\n0,0\n".to_owned(),
                "line 1: column `t_s` appears twice",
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
            let e = read(&csv).unwrap_err().to_string();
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
            let e = read(&csv).unwrap_err().to_string();
            assert!(e.starts_with(want), "{csv:?}: {e}");
        }
        let rows = read(&at_times(&["0", "14400"])).unwrap();
        assert_eq!(rows[1].measurement.time_s, MAX_SPAN_S);
    }

    #[test]
    fn rows_beyond_the_count_are_refused_naming_the_line() {
        let csv = at_times(&["0", "0", "0.5", "1"]);
        assert_eq!(parse_at_most(&csv, &Mapping::device(), 4).unwrap().len(), 4);
        let e = parse_at_most(&csv, &Mapping::device(), 3)
            .unwrap_err()
            .to_string();
        assert_eq!(
            e,
            "line 5: more than 3 rows; a recording holds at most 3 (4 h at 4 kHz)"
        );
    }
}
