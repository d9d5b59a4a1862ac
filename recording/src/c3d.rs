//! A C3D file, the motion-capture lab's format, read through `c3dio`: its
//! analog channels and its marker points, each a table on its own clock.
//!
//! - Analog: a `time` column, then one column per `ANALOG:LABELS` entry, in
//!   the channel's `ANALOG:UNITS` (the parser has applied the offsets,
//!   `SCALE` and `GEN_SCALE`). Sample j of the trial is at
//!   `t0 + j / analog_rate`.
//! - Points: a `time` column, then `LABEL_x`, `LABEL_y`, `LABEL_z` for each
//!   marker, in metres (from `POINT:UNITS` mm, cm or m). Frame i is at
//!   `t0 + i / point_rate`; a marker the cameras lost (residual < 0) is NaN.
//! - `t0 = (first_frame − 1) / point_rate`, so a trial cut from a longer
//!   capture keeps the capture's time, as OpenSim's tools count it.
//!
//! The layout is checked first ([`crate::c3d_check`]): the parser trusts
//! the file's counts and offsets.

use c3dio::C3d;

use crate::RecordingError;
use crate::c3d_check::check_layout;
use crate::series::Series;

/// A C3D file's tables.
#[derive(Debug, Clone, PartialEq)]
pub struct C3dTables {
    /// The analog channels, if the file has any.
    pub analog: Option<Series>,
    /// Each analog column's unit (after `time`), as the file spells it.
    pub analog_units: Vec<String>,
    /// The markers, if the file has any.
    pub points: Option<Series>,
}

fn refuse(reason: impl Into<String>) -> RecordingError {
    RecordingError::C3d(reason.into())
}

/// Reads the C3D file `bytes`, at most `max_rows` rows a table.
pub fn parse_c3d(bytes: &[u8], max_rows: usize) -> Result<C3dTables, RecordingError> {
    let layout = check_layout(bytes).map_err(refuse)?;
    let c3d = C3d::from_bytes(bytes).map_err(|e| refuse(format!("{e:?}")))?;
    let point_rate = c3d.points.frame_rate as f64;
    if !(point_rate.is_finite() && point_rate > 0.0 && point_rate <= 1e6) {
        return Err(refuse(format!("the point rate {point_rate} Hz is no rate")));
    }
    let t0_s = f64::from(layout.first_frame.max(1) - 1) / point_rate;
    let (analog, analog_units) = analog_table(&c3d, point_rate, t0_s, max_rows)?;
    let points = point_table(&c3d, point_rate, t0_s, max_rows)?;
    if analog.is_none() && points.is_none() {
        return Err(refuse("no analog channels and no markers"));
    }
    Ok(C3dTables {
        analog,
        analog_units,
        points,
    })
}

fn analog_table(
    c3d: &C3d,
    point_rate: f64,
    t0_s: f64,
    max_rows: usize,
) -> Result<(Option<Series>, Vec<String>), RecordingError> {
    let analog = &c3d.analog;
    let (rows, channels) = analog.size();
    if rows == 0 || channels == 0 {
        return Ok((None, Vec::new()));
    }
    if rows > max_rows {
        return Err(RecordingError::TooManyRows { line: 0, max_rows });
    }
    let derived = point_rate * analog.samples_per_channel_per_frame as f64;
    let stated = analog.rate as f64;
    if stated.is_finite() && stated > 0.0 && (stated - derived).abs() > 1e-3 * derived {
        return Err(refuse(format!(
            "ANALOG:RATE {stated} Hz ≠ the point rate × samples per frame, {derived} Hz"
        )));
    }
    let mut names = vec!["time".to_owned()];
    names.extend((0..channels).map(|k| label(&analog.labels, k, "analog")));
    let units = (0..channels)
        .map(|k| {
            analog
                .units
                .get(k)
                .map(|u| u.trim().to_owned())
                .unwrap_or_default()
        })
        .collect();
    let mut series = Series::new(names, 0);
    let mut row = vec![0.0; channels + 1];
    for j in 0..rows {
        row[0] = t0_s + j as f64 / derived;
        for (k, v) in row[1..].iter_mut().enumerate() {
            *v = analog[j][k];
        }
        series.push(j + 1, &row)?;
    }
    Ok((Some(series), units))
}

fn point_table(
    c3d: &C3d,
    point_rate: f64,
    t0_s: f64,
    max_rows: usize,
) -> Result<Option<Series>, RecordingError> {
    let points = &c3d.points;
    let (frames, markers) = points.size();
    if frames == 0 || markers == 0 {
        return Ok(None);
    }
    if frames > max_rows {
        return Err(RecordingError::TooManyRows { line: 0, max_rows });
    }
    let unit: String = points
        .units
        .iter()
        .collect::<String>()
        .trim_matches(['\0', ' '])
        .to_owned();
    let metres_per_unit = match unit.to_ascii_lowercase().as_str() {
        "mm" => 1e-3,
        "cm" => 1e-2,
        "m" => 1.0,
        _ => {
            return Err(refuse(format!(
                "POINT:UNITS `{unit}`: expected mm, cm or m"
            )));
        }
    };
    let mut names = vec!["time".to_owned()];
    for j in 0..markers {
        let label = label(&points.labels, j, "marker");
        names.extend(["x", "y", "z"].map(|axis| format!("{label}_{axis}")));
    }
    let mut series = Series::new(names, 0);
    let mut row = vec![0.0; 3 * markers + 1];
    for i in 0..frames {
        row[0] = t0_s + i as f64 / point_rate;
        for j in 0..markers {
            let p = points[i][j];
            for axis in 0..3 {
                row[1 + 3 * j + axis] = if p.residual < 0.0 {
                    f64::NAN
                } else {
                    p.point[axis] as f64 * metres_per_unit
                };
            }
        }
        series.push(i + 1, &row)?;
    }
    Ok(Some(series))
}

/// The `k`-th label, trimmed, or `default` and k + 1 where there is none.
fn label(labels: &[String], k: usize, default: &str) -> String {
    labels
        .get(k)
        .map(|l| l.trim().to_owned())
        .filter(|l| !l.is_empty())
        .unwrap_or_else(|| format!("{default}{}", k + 1))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// tests/data/small_c3d.py: HEEL z = 10·i mm at 1 kHz; EMG_SOL 0.001·j V
    /// and FORCE 1000 + j N at 2 kHz.
    const SMALL: &[u8] = include_bytes!("../tests/data/small.c3d");

    #[test]
    fn analog_channels_and_markers_read_on_their_own_clocks_in_their_units() {
        let tables = parse_c3d(SMALL, 100).unwrap();
        let analog = tables.analog.unwrap();
        assert_eq!(analog.names, ["time", "EMG_SOL", "FORCE"]);
        assert_eq!(tables.analog_units, ["V", "N"]);
        assert_eq!(analog.rows(), 10);
        assert_eq!(analog.time()[3], 3.0 / 2000.0);
        assert_eq!(analog.column("EMG_SOL").unwrap()[7], f64::from(0.007_f32));
        assert_eq!(analog.column("FORCE").unwrap()[9], 1009.0);
        let points = tables.points.unwrap();
        assert_eq!(points.names, ["time", "HEEL_x", "HEEL_y", "HEEL_z"]);
        assert_eq!(points.time()[4], 0.004);
        assert!((points.column("HEEL_z").unwrap()[4] - 0.04).abs() < 1e-12);
        assert_eq!(points.column("HEEL_x").unwrap()[4], 0.0);
    }

    #[test]
    fn a_file_beyond_the_reader_s_reach_is_refused_with_its_reason() {
        let e = parse_c3d(SMALL, 9).unwrap_err();
        assert!(
            matches!(e, RecordingError::TooManyRows { max_rows: 9, .. }),
            "{e}"
        );
        let mut inches = SMALL.to_vec();
        let at = SMALL.windows(2).position(|w| w == b"mm").unwrap();
        inches[at..at + 2].copy_from_slice(b"in");
        let e = parse_c3d(&inches, 100).unwrap_err().to_string();
        assert!(e.contains("POINT:UNITS `in`: expected mm, cm or m"), "{e}");
        let e = parse_c3d(&SMALL[..1200], 100).unwrap_err().to_string();
        assert!(
            e.starts_with("not a readable C3D file: the data starts at block 4"),
            "{e}"
        );
    }
}
