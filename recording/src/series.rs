//! A recording as a table of named columns over time, whatever its format:
//! what the readers of OpenSim and other lab files produce, and what
//! [`crate::join`] puts on the 1 kHz sample clock.

use crate::csv::{OutOfOrder, check_time};
use crate::{MAX_SPAN_S, RecordingError};

/// Named columns of f64 over a time column, each row from a line (or frame)
/// of its file.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    pub names: Vec<String>,
    time: usize,
    columns: Vec<Vec<f64>>,
    lines: Vec<usize>,
    /// A Storage file's `inDegrees`, where it says.
    pub in_degrees: Option<bool>,
}

impl Series {
    /// An empty table with the columns `names`, `names[time]` its time.
    pub fn new(names: Vec<String>, time: usize) -> Self {
        let columns = vec![Vec::new(); names.len()];
        Self {
            names,
            time,
            columns,
            lines: Vec::new(),
            in_degrees: None,
        }
    }

    /// Appends a row of text fields from `line`; every field must be a
    /// finite number, one per column, and time must not go back.
    pub fn push_text_row<'a>(
        &mut self,
        line: usize,
        fields: impl Iterator<Item = &'a str>,
        max_rows: usize,
    ) -> Result<(), RecordingError> {
        let bad = |reason: String| RecordingError::Storage { line, reason };
        if self.lines.len() == max_rows {
            return Err(bad(format!("more than {max_rows} rows")));
        }
        let fields: Vec<&str> = fields.collect();
        if fields.len() != self.names.len() {
            return Err(bad(format!(
                "{} fields, the labels have {}",
                fields.len(),
                self.names.len()
            )));
        }
        let mut row = Vec::with_capacity(fields.len());
        for (field, name) in fields.iter().zip(&self.names) {
            let v = field
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| bad(format!("column `{name}`: `{field}` is not a finite number")))?;
            row.push(v);
        }
        self.push(line, &row)
    }

    /// Appends a row of values, one per column, read from `line`.
    pub fn push(&mut self, line: usize, row: &[f64]) -> Result<(), RecordingError> {
        let bad = |reason: String| RecordingError::Storage { line, reason };
        let t = row[self.time];
        if let (Some(&first), Some(&previous)) = (
            self.columns[self.time].first(),
            self.columns[self.time].last(),
        ) {
            match check_time(t, first, previous) {
                Ok(()) => {}
                Err(OutOfOrder::GoesBack) => {
                    return Err(bad(format!(
                        "time {t} s goes back (the row before is at {previous} s)"
                    )));
                }
                Err(OutOfOrder::SpanTooLong) => {
                    return Err(bad(format!(
                        "time {t} s is more than {MAX_SPAN_S} s (4 h) after the first row"
                    )));
                }
            }
        }
        for (column, v) in self.columns.iter_mut().zip(row) {
            column.push(*v);
        }
        self.lines.push(line);
        Ok(())
    }

    /// Refuses a table without rows.
    pub fn finish(&self) -> Result<(), RecordingError> {
        if self.lines.is_empty() {
            return Err(RecordingError::Storage {
                line: 1,
                reason: "no rows after the column labels".to_owned(),
            });
        }
        Ok(())
    }

    pub fn rows(&self) -> usize {
        self.lines.len()
    }

    /// The index of the time column in [`Series::names`].
    pub fn time_column(&self) -> usize {
        self.time
    }

    pub fn time(&self) -> &[f64] {
        &self.columns[self.time]
    }

    /// The line (or frame) row `i` came from.
    pub fn line(&self, i: usize) -> usize {
        self.lines[i]
    }

    /// The column named `name`, if there is one.
    pub fn column(&self, name: &str) -> Option<&[f64]> {
        self.names
            .iter()
            .position(|n| n == name)
            .map(|i| self.columns[i].as_slice())
    }
}
