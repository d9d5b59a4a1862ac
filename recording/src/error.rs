//! Why a recording cannot be read; each names the line of a CSV (1 = the
//! header) or the sensor message of an MCAP session (1 = the first).

use crate::csv::MAX_SPAN_S;

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RecordingError {
    #[error("line 1: the file is empty (expected a header: t_s,measured_excitation,...)")]
    Empty,
    #[error("line 1: no column `{}` in the header", .0.join("` or `"))]
    MissingColumn(Vec<String>),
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
        column: String,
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
    #[error("line {line}: {reason}")]
    Storage { line: usize, reason: String },
    #[error("no column `{names}` in {files}")]
    NoField { names: String, files: String },
    #[error("the files share no span of time")]
    NoOverlap,
    #[error(
        "time {} s is beyond ±1e9 s, where the 1 kHz clock cannot be counted",
        seconds(*.t_s)
    )]
    ClockOutOfRange { t_s: f64 },
    #[error("not a readable MCAP file: {0}")]
    Mcap(String),
    #[error("column `{column}` of {file} is in `{unit}`, which is no unit of {field}")]
    Unit {
        column: String,
        file: String,
        unit: String,
        field: &'static str,
    },
    #[error(
        "{file}: row {row}: column `{column}` ({field}) is not a finite number at t = {} s",
        seconds(*.t_s)
    )]
    NotFinite {
        file: String,
        row: usize,
        column: String,
        field: &'static str,
        t_s: f64,
    },
    #[error("--emg-column: {0}")]
    Emg(String),
    #[error("not a readable C3D file: {0}")]
    C3d(String),
    #[error("no messages on /tendon/sensor (a session file's samples)")]
    NoSensorMessages,
    #[error("message {message} on {topic}: {reason}")]
    Message {
        topic: &'static str,
        message: usize,
        reason: String,
    },
}

/// A time for a message: plain when of human size, else in exponent form
/// (1e300, not three hundred digits).
pub fn seconds(t_s: f64) -> String {
    if t_s.abs() < 1e9 {
        format!("{t_s}")
    } else {
        format!("{t_s:e}")
    }
}
