//! The one reader of a recorded session, used by `tendon-replay` and by the
//! subject calibration: a recording file read into [`Row`]s of the
//! project's measurement fields.
//!
//! Two formats ([`read_trace`] picks by the extension):
//! - CSV with a header line (the column contract of docs/drivers.md; the
//!   trace of `plant-sim simulate --trace` is one);
//! - MCAP, a [`session`] as `tendon-record` writes it: its `/tendon/sensor`
//!   channel is read.
//!
//! A [`Mapping`] says which column (or message field) holds which
//! [`Field`]; anything else is ignored. Every refusal is a
//! [`RecordingError`] naming the line or the message; no file content makes
//! the reader panic.

#![forbid(unsafe_code)]

pub mod c3d;
mod c3d_check;
mod csv;
pub mod emg;
mod error;
mod file;
#[doc(hidden)]
pub mod fuzzing;
pub mod join;
mod mapping;
mod series;
pub mod session;
mod sto;

pub use c3d::{C3dTables, parse_c3d};
pub use c3d_check::{MAX_C3D_BYTES, check_layout};
pub use csv::{MAX_ROWS, MAX_SPAN_S, parse, parse_at_most};
pub use emg::EmgColumn;
pub use error::RecordingError;
pub use file::{Trace, TraceError, read_recordings, read_trace, read_traces, read_traces_with};
pub use mapping::{Field, Mapping};
pub use measurement::Measurement;
pub use series::Series;
pub use sto::parse_storage;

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
