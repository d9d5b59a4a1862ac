//! A recording named by its path, read by the format its extension names:
//! `.csv` (the column contract of docs/drivers.md), `.mcap` (a session of
//! `tendon-record` or `plant-sim simulate --trace x.mcap`), or `.sto` and
//! `.mot` (OpenSim Storage). One CSV or MCAP file is read row for row;
//! anything else (a Storage file, or several files) is joined on time onto
//! the 1 kHz sample clock ([`crate::join`]).

use std::path::Path;

use crate::join::{Source, join};
use crate::series::Series;
use crate::session::{Recovered, read_sensor_rows_from};
use crate::sto::parse_storage;
use crate::{Field, MAX_ROWS, Mapping, RecordingError, Row, parse};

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
    #[error("{path}: unknown recording format `{extension}` (expected .csv, .mcap, .sto or .mot)")]
    Format { path: String, extension: String },
    #[error("--column {0}")]
    Column(String),
    #[error("{files}: {source}")]
    Join {
        files: String,
        source: RecordingError,
    },
}

/// Reads the recordings at `paths`, joined on time when there are several,
/// with `--column FIELD=NAME` options `columns` over each format's names
/// (the device's, [`Mapping::device`]).
pub fn read_traces(paths: &[&Path], columns: &[String]) -> Result<Trace, TraceError> {
    read_traces_with(paths, &Mapping::device(), columns)
}

/// [`read_traces`] with `base` for the names of a CSV or MCAP file (a
/// Storage file's time is its `time` column).
pub fn read_traces_with(
    paths: &[&Path],
    base: &Mapping,
    columns: &[String],
) -> Result<Trace, TraceError> {
    let device = base
        .clone()
        .with_columns(columns)
        .map_err(TraceError::Column)?;
    let storage = base
        .clone()
        .with(Field::Time, &["time"])
        .with_columns(columns)
        .map_err(TraceError::Column)?;
    if let [path] = paths
        && !is_storage(path)
    {
        return read_trace(path, &device);
    }
    let mut sources = Vec::new();
    let mut session = None;
    for path in paths {
        let name = path.display().to_string();
        let source = if is_storage(path) {
            let text = std::fs::read_to_string(path).map_err(|source| TraceError::Io {
                path: name.clone(),
                source,
            })?;
            let series = parse_storage(&text, MAX_ROWS).map_err(|source| TraceError::Content {
                path: name.clone(),
                source,
            })?;
            Source {
                name,
                series,
                mapping: storage.clone(),
            }
        } else {
            let trace = read_trace(path, &device)?;
            if trace.session.is_some() {
                session = trace.session;
            }
            Source {
                name,
                series: series_of(&trace.rows),
                mapping: Mapping::device(),
            }
        };
        sources.push(source);
    }
    let rows = join(&sources).map_err(|source| TraceError::Join {
        files: sources
            .iter()
            .map(|s| s.name.as_str())
            .collect::<Vec<_>>()
            .join(" + "),
        source,
    })?;
    Ok(Trace { rows, session })
}

fn is_storage(path: &Path) -> bool {
    path.extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase())
        .is_some_and(|e| e == "sto" || e == "mot")
}

/// Rows read by a format's own reader, as a table of the device's names.
fn series_of(rows: &[Row]) -> Series {
    let commanded = rows.iter().all(|r| r.commanded_actuator_force_n.is_some());
    let mut names: Vec<String> = [
        "t_s",
        "measured_excitation",
        "activation",
        "tendon_force_n",
        "mtu_length_m",
        "mtu_velocity_mps",
        "applied_actuator_force_n",
    ]
    .map(str::to_owned)
    .to_vec();
    if commanded {
        names.push(Field::NAMES[9].to_owned());
    }
    let mut series = Series::new(names, 0);
    for r in rows {
        let m = &r.measurement;
        let mut v = vec![
            m.time_s,
            m.excitation,
            m.activation,
            m.tendon_force_n,
            m.mtu_length_m,
            m.mtu_velocity_mps,
            m.applied_actuator_force_n,
        ];
        if commanded {
            v.push(r.commanded_actuator_force_n.unwrap_or(f64::NAN));
        }
        // Rows a reader accepted keep time in order: this cannot refuse.
        let _ = series.push(r.line, &v);
    }
    series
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
            let file = std::io::BufReader::new(std::fs::File::open(path).map_err(io)?);
            let (rows, recovered) =
                read_sensor_rows_from(file, mapping, MAX_ROWS).map_err(content)?;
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
