//! A recording named by its path, read by the format its extension names:
//! `.csv` (the column contract of docs/drivers.md), `.mcap` (a session of
//! `tendon-record` or `plant-sim simulate --trace x.mcap`), or `.sto` and
//! `.mot` (OpenSim Storage). One CSV or MCAP file is read row for row;
//! anything else (a Storage file, or several files) is joined on time onto
//! the 1 kHz sample clock ([`crate::join`]).

use std::path::Path;

use crate::c3d::parse_c3d;
use crate::c3d_check::MAX_C3D_BYTES;
use crate::emg::{EmgColumn, envelope_of};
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
    #[error(
        "{path}: unknown recording format `{extension}` (expected .csv, .mcap, .sto, .mot or .c3d)"
    )]
    Format { path: String, extension: String },
    #[error("--column {0}")]
    Column(String),
    /// `--emg-column` and `--mvc-mv` given one without the other, or a bad MVC.
    #[error("{0}")]
    EmgOptions(String),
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
    read_recordings(paths, base, columns, None)
}

/// [`read_traces_with`], and with `emg` the measured excitation made from
/// that raw EMG channel by the device's envelope chain ([`crate::emg`]).
pub fn read_recordings(
    paths: &[&Path],
    base: &Mapping,
    columns: &[String],
    emg: Option<&EmgColumn>,
) -> Result<Trace, TraceError> {
    let device = base
        .clone()
        .with_columns(columns)
        .map_err(TraceError::Column)?;
    let tables = base
        .clone()
        .with(Field::Time, &["time"])
        .with_columns(columns)
        .map_err(TraceError::Column)?;
    if emg.is_some() && columns_name(columns, Field::Excitation) {
        return Err(TraceError::Column(
            "measured_excitation=…: the excitation is made from --emg-column".to_owned(),
        ));
    }
    if let [path] = paths
        && !is_table(path)
        && emg.is_none()
    {
        return read_trace(path, &device);
    }
    let mut sources = Vec::new();
    let mut session = None;
    for path in paths {
        session = add_sources(path, &device, &tables, &mut sources)?.or(session);
    }
    let files = |sources: &[Source]| {
        sources
            .iter()
            .map(|s| s.name.as_str())
            .collect::<Vec<_>>()
            .join(" + ")
    };
    if let Some(emg) = emg {
        let envelope = envelope_source(&sources, emg).map_err(|reason| TraceError::Join {
            files: files(&sources),
            source: RecordingError::Emg(reason),
        })?;
        sources.insert(0, envelope);
    }
    let rows = join(&sources).map_err(|source| TraceError::Join {
        files: files(&sources),
        source,
    })?;
    Ok(Trace { rows, session })
}

/// The tables of the file at `path` as sources of a join: its CSV or MCAP
/// rows by `device`, a Storage file's or a C3D file's by `tables`; an MCAP
/// file's session.
fn add_sources(
    path: &Path,
    device: &Mapping,
    tables: &Mapping,
    sources: &mut Vec<Source>,
) -> Result<Option<Recovered>, TraceError> {
    let name = path.display().to_string();
    let content = |source| TraceError::Content {
        path: name.clone(),
        source,
    };
    match extension(path).as_str() {
        "sto" | "mot" => {
            let text = std::fs::read_to_string(path).map_err(io_error(&name))?;
            let series = parse_storage(&text, MAX_ROWS).map_err(content)?;
            sources.push(table_source(name.clone(), series, tables, ""));
        }
        "c3d" => {
            let bytes = read_bounded(path, MAX_C3D_BYTES).map_err(io_error(&name))?;
            let c3d = parse_c3d(&bytes, MAX_ROWS).map_err(content)?;
            if let Some(analog) = c3d.analog {
                let mut source = table_source(format!("{name} (analog)"), analog, tables, "");
                source.units = std::iter::once(String::new())
                    .chain(c3d.analog_units)
                    .collect();
                sources.push(source);
            }
            if let Some(points) = c3d.points {
                sources.push(table_source(
                    format!("{name} (points)"),
                    points,
                    tables,
                    "m",
                ));
            }
        }
        _ => {
            let trace = read_trace(path, device)?;
            sources.push(Source {
                name,
                series: series_of(&trace.rows),
                mapping: Mapping::device(),
                units: Vec::new(),
            });
            return Ok(trace.session);
        }
    }
    Ok(None)
}

/// Whether `--column` options name `field`.
fn columns_name(columns: &[String], field: Field) -> bool {
    columns.iter().any(|c| {
        c.split_once('=')
            .and_then(|(f, _)| Field::named(f.trim()))
            .is_some_and(|f| f == field)
    })
}

/// A table of a Storage or C3D file, every column but time in `unit`.
fn table_source(name: String, series: Series, mapping: &Mapping, unit: &str) -> Source {
    let mut units = vec![unit.to_owned(); series.names.len()];
    units[series.time_column()] = String::new();
    Source {
        name,
        series,
        mapping: mapping.clone(),
        units,
    }
}

/// The envelope of the first column named `emg.name` in `sources`, as a
/// source of the measured excitation.
fn envelope_source(sources: &[Source], emg: &EmgColumn) -> Result<Source, String> {
    let (source, k) = sources
        .iter()
        .find_map(|s| {
            s.series
                .names
                .iter()
                .position(|n| *n == emg.name)
                .map(|k| (s, k))
        })
        .ok_or_else(|| format!("no EMG channel `{}`", emg.name))?;
    let raw = source.series.column(&emg.name).unwrap_or_default();
    let unit = source.units.get(k).map_or("", String::as_str);
    let series = envelope_of(source.series.time(), raw, unit, emg)?;
    Ok(Source {
        name: format!("{} (envelope of {})", source.name, emg.name),
        series,
        mapping: Mapping::device().with(Field::Time, &["time"]),
        units: Vec::new(),
    })
}

fn io_error(path: &str) -> impl Fn(std::io::Error) -> TraceError + '_ {
    move |source| TraceError::Io {
        path: path.to_owned(),
        source,
    }
}

/// The file at `path`, refused when larger than `max_bytes`.
fn read_bounded(path: &Path, max_bytes: usize) -> std::io::Result<Vec<u8>> {
    let length = std::fs::metadata(path)?.len();
    if length > max_bytes as u64 {
        return Err(std::io::Error::other(format!(
            "{length} bytes; a file of this format is read up to {max_bytes}"
        )));
    }
    std::fs::read(path)
}

fn extension(path: &Path) -> String {
    path.extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default()
}

/// Whether the file is a table of its own names and clock (Storage, C3D),
/// read through the join.
fn is_table(path: &Path) -> bool {
    matches!(extension(path).as_str(), "sto" | "mot" | "c3d")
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
        names.push("commanded_actuator_force_n".to_owned());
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
    let extension = extension(path);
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
