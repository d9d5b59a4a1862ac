//! Files joined on time and put on the device's 1 kHz sample clock.
//!
//! Each field is read from the first file that has it (in the order the
//! files were given). The joined recording spans the time all those files
//! share, at `t_n = start + n · 1 ms`. A file whose rows already sit on
//! that clock (every step 1 ms within 1 ns) is read row for row, its values
//! as they are; any other is interpolated linearly between its two rows
//! around `t_n`. A missing `mtu_velocity_mps` is the central difference of
//! the joined `mtu_length_m` (one-sided at the ends); nothing else is made
//! up.

use crate::mapping::{FIELDS, Field, Mapping};
use crate::series::Series;
use crate::{MAX_ROWS, Measurement, RecordingError, Row};

/// The device link's sample period [s].
pub const SAMPLE_PERIOD_S: f64 = 1e-3;
/// The largest time a joined recording may start or end at [s].
pub const MAX_CLOCK_S: f64 = 1e9;
/// How far a row's time may sit from the clock and still be read as it is.
const ON_CLOCK_S: f64 = 1e-9;

/// One file of a join: its table and the names its fields go by.
pub struct Source {
    pub name: String,
    pub series: Series,
    pub mapping: Mapping,
    /// The unit of each column, where the file says (a C3D file's analog
    /// channels, its markers in m); empty where it does not.
    pub units: Vec<String>,
}

/// Where a field is read from: the source, its column, and how.
struct Reading<'a> {
    source: &'a Source,
    column: usize,
    time: &'a [f64],
    values: &'a [f64],
    /// The field's unit per unit of the column (1 but for a C3D channel in
    /// kN, mm, ...).
    scale: f64,
    /// The row of `t_0` when the source sits on the clock.
    on_clock_from: Option<usize>,
}

impl Reading<'_> {
    fn at(&self, n: usize, t: f64, cursor: &mut usize) -> f64 {
        self.unscaled_at(n, t, cursor) * self.scale
    }

    /// The refusal of a value that is not a finite number at sample `n`:
    /// the file, its row (a text file's line, a C3D file's frame or
    /// sample) at or before `t`, and the column.
    fn not_finite(&self, n: usize, t: f64, cursor: usize, field: Field) -> RecordingError {
        let row = self.on_clock_from.map_or(cursor, |first| first + n);
        RecordingError::NotFinite {
            file: self.source.name.clone(),
            row: self.source.series.line(row),
            column: self.source.series.names[self.column].clone(),
            field: field.name(),
            t_s: t,
        }
    }

    fn unscaled_at(&self, n: usize, t: f64, cursor: &mut usize) -> f64 {
        if let Some(first) = self.on_clock_from {
            return self.values[first + n];
        }
        while *cursor + 1 < self.time.len() && self.time[*cursor + 1] <= t {
            *cursor += 1;
        }
        let i = *cursor;
        if i + 1 >= self.time.len() || self.time[i + 1] == self.time[i] {
            return self.values[i];
        }
        let w = ((t - self.time[i]) / (self.time[i + 1] - self.time[i])).clamp(0.0, 1.0);
        self.values[i] + w * (self.values[i + 1] - self.values[i])
    }
}

/// Joins `sources` into rows on the 1 kHz clock.
pub fn join(sources: &[Source]) -> Result<Vec<Row>, RecordingError> {
    let (found, scales) = find_fields(sources)?;
    let derive_velocity =
        found[Field::MtuVelocity as usize].is_none() && found[Field::MtuLength as usize].is_some();
    for (field, f) in Field::ALL.iter().zip(&found) {
        let derivable = *field == Field::MtuVelocity && derive_velocity;
        if f.is_none() && !field.optional() && *field != Field::Time && !derivable {
            let names: Vec<&str> = sources
                .iter()
                .flat_map(|s| s.mapping.names(*field).iter().map(String::as_str))
                .collect();
            let files: Vec<&str> = sources.iter().map(|s| s.name.as_str()).collect();
            return Err(RecordingError::NoField {
                names: names.join("` or `"),
                files: files.join(", "),
            });
        }
    }
    let used: Vec<usize> = found.iter().flatten().map(|(i, _, _)| *i).collect();
    let start = used
        .iter()
        .map(|&i| sources[i].series.time()[0])
        .fold(f64::NEG_INFINITY, f64::max);
    let end = used
        .iter()
        .map(|&i| *sources[i].series.time().last().unwrap_or(&f64::NAN))
        .fold(f64::INFINITY, f64::min);
    if start.is_nan() || end.is_nan() || end < start {
        return Err(RecordingError::NoOverlap);
    }
    // Beyond this, f64 cannot count the clock's milliseconds exactly
    // enough (its step there is 0.1 µs).
    if let Some(&t_s) = [start, end].iter().find(|t| t.abs() > MAX_CLOCK_S) {
        return Err(RecordingError::ClockOutOfRange { t_s });
    }
    let samples = ((end - start) / SAMPLE_PERIOD_S + 1e-9).floor() as usize + 1;
    if samples > MAX_ROWS {
        return Err(RecordingError::TooManyRows {
            line: 0,
            max_rows: MAX_ROWS,
        });
    }
    let readings: Vec<Option<Reading>> = found
        .iter()
        .zip(scales)
        .map(|(f, scale)| {
            f.map(|(i, k, values)| {
                let time = sources[i].series.time();
                Reading {
                    source: &sources[i],
                    column: k,
                    time,
                    values,
                    scale,
                    on_clock_from: on_clock(time, start, samples),
                }
            })
        })
        .collect();
    let mut values = [f64::NAN; FIELDS];
    let mut cursors = [0usize; FIELDS];
    let mut rows = Vec::with_capacity(samples);
    for n in 0..samples {
        let t = start + n as f64 * SAMPLE_PERIOD_S;
        for (k, r) in readings.iter().enumerate() {
            let Some(r) = r else { continue };
            values[k] = r.at(n, t, &mut cursors[k]);
            if !values[k].is_finite() {
                return Err(r.not_finite(n, t, cursors[k], Field::ALL[k]));
            }
        }
        rows.push(row(n, t, &values, &found));
    }
    if derive_velocity {
        differentiate_length(&mut rows);
    }
    Ok(rows)
}

/// For each field, the source it is read from, the column's index there,
/// and its values.
type Found<'a> = Vec<Option<(usize, usize, &'a [f64])>>;

/// Where each field is read, and the field's unit per unit of its column.
fn find_fields(sources: &[Source]) -> Result<(Found<'_>, [f64; FIELDS]), RecordingError> {
    let mut found = Vec::with_capacity(FIELDS);
    let mut scales = [1.0; FIELDS];
    for &field in &Field::ALL {
        let hit = sources.iter().enumerate().find_map(|(i, s)| {
            s.mapping.names(field).iter().find_map(|n| {
                let k = s.series.names.iter().position(|c| c == n)?;
                Some((i, k, s.series.column(n)?))
            })
        });
        if let Some((i, k, _)) = hit
            && field != Field::Time
        {
            let unit = sources[i].units.get(k).map_or("", String::as_str);
            scales[field as usize] = field.per_unit(unit).ok_or_else(|| RecordingError::Unit {
                column: sources[i].series.names[k].clone(),
                file: sources[i].name.clone(),
                unit: unit.to_owned(),
                field: field.name(),
            })?;
        }
        found.push(hit);
    }
    Ok((found, scales))
}

/// The row of `start` if `time` sits on the 1 kHz clock from there for
/// `samples` rows.
fn on_clock(time: &[f64], start: f64, samples: usize) -> Option<usize> {
    let first = time.iter().position(|&t| (t - start).abs() <= ON_CLOCK_S)?;
    let rows = time.get(first..first + samples)?;
    rows.iter()
        .enumerate()
        .all(|(n, &t)| (t - (start + n as f64 * SAMPLE_PERIOD_S)).abs() <= ON_CLOCK_S)
        .then_some(first)
}

fn row(n: usize, t: f64, v: &[f64; FIELDS], found: &Found) -> Row {
    let get = |f: Field| v[f as usize];
    let excitation = get(Field::Excitation);
    Row {
        line: n + 1,
        measurement: Measurement {
            time_s: t,
            tendon_force_n: get(Field::TendonForce),
            mtu_length_m: get(Field::MtuLength),
            mtu_velocity_mps: get(Field::MtuVelocity),
            activation: if found[Field::Activation as usize].is_some() {
                get(Field::Activation)
            } else {
                excitation
            },
            excitation,
            applied_actuator_force_n: get(Field::ActuatorForce),
        },
        commanded_actuator_force_n: found[Field::CommandedActuatorForce as usize]
            .is_some()
            .then(|| get(Field::CommandedActuatorForce)),
    }
}

/// `mtu_velocity_mps` as the central difference of `mtu_length_m` over the
/// 1 kHz clock, one-sided at the first and the last sample.
fn differentiate_length(rows: &mut [Row]) {
    let n = rows.len();
    let length = |i: usize, rows: &[Row]| rows[i].measurement.mtu_length_m;
    let velocities: Vec<f64> = (0..n)
        .map(|i| {
            if n < 2 {
                0.0
            } else if i == 0 {
                (length(1, rows) - length(0, rows)) / SAMPLE_PERIOD_S
            } else if i == n - 1 {
                (length(n - 1, rows) - length(n - 2, rows)) / SAMPLE_PERIOD_S
            } else {
                (length(i + 1, rows) - length(i - 1, rows)) / (2.0 * SAMPLE_PERIOD_S)
            }
        })
        .collect();
    for (r, v) in rows.iter_mut().zip(velocities) {
        r.measurement.mtu_velocity_mps = v;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sto::parse_storage;

    fn storage(rows: &[[f64; 4]], labels: &str) -> Series {
        let mut text = format!("version=1\ninDegrees=no\nendheader\n{labels}\n");
        for r in rows {
            text.push_str(&format!("{}\t{}\t{}\t{}\n", r[0], r[1], r[2], r[3]));
        }
        parse_storage(&text, 100_000).unwrap()
    }

    fn mapping(columns: &[&str]) -> Mapping {
        let columns: Vec<String> = columns.iter().map(|s| (*s).to_owned()).collect();
        Mapping::storage().with_columns(&columns).unwrap()
    }

    #[test]
    fn a_file_on_the_clock_is_read_as_it_is_and_a_slower_one_interpolated() {
        let kinematics = |period: f64, n: usize| -> Vec<[f64; 4]> {
            (0..n)
                .map(|i| {
                    let t = i as f64 * period;
                    [
                        t,
                        0.3 + 0.01 * (7.0 * t).sin(),
                        1000.0 + 1e4 * t * t,
                        0.1 + t / 3.0,
                    ]
                })
                .collect()
        };
        let m = mapping(&[
            "mtu_length_m=L",
            "tendon_force_n=F",
            "measured_excitation=u",
            "applied_actuator_force_n=F",
        ]);
        let fast = kinematics(1e-3, 50);
        let rows = join(&[Source {
            name: "fast.sto".into(),
            series: storage(&fast, "time L F u"),
            mapping: m.clone(),
            units: Vec::new(),
        }])
        .unwrap();
        assert_eq!(rows.len(), 50);
        assert_eq!(
            rows[17].measurement.mtu_length_m.to_bits(),
            fast[17][1].to_bits()
        );
        let slow = kinematics(1e-2, 6);
        let rows = join(&[Source {
            name: "slow.sto".into(),
            series: storage(&slow, "time L F u"),
            mapping: m,
            units: Vec::new(),
        }])
        .unwrap();
        assert_eq!(rows.len(), 51);
        let halfway = (slow[2][2] + slow[3][2]) / 2.0;
        assert!((rows[25].measurement.tendon_force_n - halfway).abs() < 1e-9);
        // Velocity: the difference of the interpolated length.
        let slope = (slow[3][1] - slow[2][1]) / 1e-2;
        assert!((rows[25].measurement.mtu_velocity_mps - slope).abs() < 1e-9);
    }

    #[test]
    fn files_are_joined_on_the_time_they_share_and_a_missing_field_is_named() {
        let lengths: Vec<[f64; 4]> = (0..=20).map(|i| [i as f64 * 1e-3, 0.3, 0.0, 0.0]).collect();
        let forces: Vec<[f64; 4]> = (5..=30)
            .map(|i| [i as f64 * 1e-3, 1500.0, 0.2, 10.0])
            .collect();
        let sources = [
            Source {
                name: "lengths.sto".into(),
                units: Vec::new(),
                series: storage(&lengths, "time soleus_L x y"),
                mapping: mapping(&["mtu_length_m=soleus_L"]),
            },
            Source {
                name: "forces.sto".into(),
                units: Vec::new(),
                series: storage(&forces, "time F u Fa"),
                mapping: mapping(&[
                    "tendon_force_n=F",
                    "measured_excitation=u",
                    "applied_actuator_force_n=Fa",
                ]),
            },
        ];
        let rows = join(&sources).unwrap();
        assert_eq!(rows.len(), 16);
        assert!((rows[0].measurement.time_s - 0.005).abs() < 1e-12);
        assert_eq!(rows[3].measurement.tendon_force_n, 1500.0);
        assert_eq!(rows[3].measurement.mtu_velocity_mps, 0.0);
        let e = join(&sources[..1]).unwrap_err().to_string();
        assert_eq!(
            e,
            "no column `measured_excitation` or `excitation` in lengths.sto"
        );
    }

    #[test]
    fn a_clock_beyond_a_billion_seconds_is_refused() {
        let far = storage(
            &[[1e12, 0.3, 1000.0, 0.1], [1e12 + 1.0, 0.3, 1000.0, 0.1]],
            "time L F u",
        );
        let e = join(&[Source {
            name: "far.sto".into(),
            series: far,
            mapping: mapping(&[
                "mtu_length_m=L",
                "tendon_force_n=F",
                "measured_excitation=u",
                "applied_actuator_force_n=F",
            ]),
            units: Vec::new(),
        }])
        .unwrap_err();
        assert_eq!(e, RecordingError::ClockOutOfRange { t_s: 1e12 });
    }
}
