//! A recording named by its path, read by the format its extension names:
//! `.csv` (the column contract of docs/drivers.md) or `.mcap` (a session of
//! `tendon-record` or `plant-sim simulate --trace x.mcap`).

use std::path::Path;

use crate::session::{Recovered, read_sensor_rows};
use crate::{MAX_ROWS, Mapping, RecordingError, Row, parse};

/// A recording as read: its rows, and for a session file what else it held.
#[derive(Debug, Clone, PartialEq)]
pub struct Trace {
    pub rows: Vec<Row>,
    /// For an MCAP session: its channels' counts, its summary, and whether
    /// it was cut short.
    pub session: Option<Recovered>,
}

/// Why a recording file cannot be read; the message starts with the path.
#[derive(Debug, thiserror::Error)]
pub enum TraceError {
    #[error("{path}: {source}")]
    Io {
        path: String,
        source: std::io::Error,
    },
    #[error("{path}: {source}")]
    Content {
        path: String,
        source: RecordingError,
    },
    #[error("{path}: unknown recording format `{extension}` (expected .csv or .mcap)")]
    Format { path: String, extension: String },
}

/// Reads the recording at `path` with `mapping`.
pub fn read_trace(path: &Path, mapping: &Mapping) -> Result<Trace, TraceError> {
    let name = path.display().to_string();
    let io = |source| TraceError::Io {
        path: name.clone(),
        source,
    };
    let content = |source| TraceError::Content {
        path: name.clone(),
        source,
    };
    let extension = path
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default();
    match extension.as_str() {
        "mcap" => {
            let bytes = std::fs::read(path).map_err(io)?;
            let (rows, recovered) = read_sensor_rows(&bytes, mapping, MAX_ROWS).map_err(content)?;
            Ok(Trace {
                rows,
                session: Some(recovered),
            })
        }
        // A trace without an extension is read as the CSV it always was.
        "csv" | "" => {
            let text = std::fs::read_to_string(path).map_err(io)?;
            Ok(Trace {
                rows: parse(&text, mapping).map_err(content)?,
                session: None,
            })
        }
        _ => Err(TraceError::Format {
            path: name.clone(),
            extension,
        }),
    }
}
