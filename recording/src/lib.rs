//! The one reader of a recorded session, used by `tendon-replay` and by the
//! subject calibration: a recording file read into [`Row`]s of the
//! project's measurement fields.
//!
//! Today's format is CSV with a header line (the column contract of
//! docs/drivers.md; the trace of `plant-sim simulate --trace` is one). A
//! [`Mapping`] says which column holds which [`Field`]; any other column is
//! ignored. Every refusal is a [`RecordingError`] naming the line (1 = the
//! header); no file content makes the reader panic.

#![forbid(unsafe_code)]

mod csv;
mod error;
mod mapping;

pub use csv::{MAX_ROWS, MAX_SPAN_S, parse, parse_at_most};
pub use error::RecordingError;
pub use mapping::{Field, Mapping};
pub use measurement::Measurement;

/// One recorded sample: its fields as a [`Measurement`] (its `time_s` is
/// the recording's time column), and the line it was read from, for the
/// messages of checks made after reading.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Row {
    pub line: usize,
    pub measurement: Measurement,
    /// The force the device link handed the actuator, where recorded.
    pub commanded_actuator_force_n: Option<f64>,
}
