//! The invariants of the MCAP session reader, checked on any bytes: the
//! body of the `replay_session` fuzz target and of the test that replays its
//! corpus. Each check panics when an invariant breaks.

use crate::session::{Channel, read_channel, read_sensor_rows};
use crate::{MAX_SPAN_S, Mapping};

/// Rows and messages a fuzzed file may yield: the bound a reader is given.
const MAX_ROWS: usize = 100_000;

/// The session reader on `bytes`, then the promises of an accepted file: at
/// least one row and at most the bound, every value finite, time never
/// going back and spanning at most `MAX_SPAN_S`, the rows numbered as the
/// messages were, and every channel read alike without a panic.
pub fn check_session(bytes: &[u8]) {
    for channel in Channel::ALL {
        let _ = read_channel(bytes, channel, MAX_ROWS);
    }
    let Ok((rows, recovered)) = read_sensor_rows(bytes, &Mapping::device(), MAX_ROWS) else {
        return;
    };
    assert!(!rows.is_empty() && rows.len() <= MAX_ROWS);
    assert!(rows.len() as u64 <= recovered.messages[0]);
    let first_s = rows[0].measurement.time_s;
    for pair in rows.windows(2) {
        assert!(pair[1].measurement.time_s >= pair[0].measurement.time_s);
        assert!(pair[1].line > pair[0].line);
    }
    for r in &rows {
        let m = &r.measurement;
        assert!(m.is_finite());
        assert!(m.time_s - first_s <= MAX_SPAN_S);
    }
    let _ = recovered.describe();
}

/// The C3D reader on `bytes` (the layout check, then `c3dio`), then the
/// promises of an accepted file: a table with rows within the bound, each
/// row as wide as its labels, and time never going back.
pub fn check_c3d(bytes: &[u8]) {
    let Ok(tables) = crate::parse_c3d(bytes, MAX_ROWS) else {
        return;
    };
    assert!(tables.analog.is_some() || tables.points.is_some());
    for series in [&tables.analog, &tables.points].into_iter().flatten() {
        assert!(series.rows() >= 1 && series.rows() <= MAX_ROWS);
        assert!(series.time().windows(2).all(|p| p[1] >= p[0]));
        for name in &series.names {
            assert_eq!(series.column(name).map(<[f64]>::len), Some(series.rows()));
        }
    }
    if let Some(analog) = &tables.analog {
        assert_eq!(tables.analog_units.len() + 1, analog.names.len());
    }
}

/// The Storage reader on `text`, then the join of what it accepted, with
/// every field read from one of its columns: an accepted file has at
/// least one row within the bound, finite values, time never going back;
/// its join is refused with a reason or yields finite rows on the 1 kHz
/// clock within the bound.
pub fn check_storage(text: &str) {
    let Ok(series) = crate::parse_storage(text, MAX_ROWS) else {
        return;
    };
    assert!(series.rows() >= 1 && series.rows() <= MAX_ROWS);
    assert!(series.time().windows(2).all(|p| p[1] >= p[0]));
    for name in &series.names {
        let column = series.column(name).expect("a named column");
        assert!(column.iter().all(|v| v.is_finite()));
    }
    let others: Vec<String> = (0..series.names.len())
        .filter(|&k| k != series.time_column())
        .map(|k| series.names[k].clone())
        .collect();
    if others.is_empty() {
        return;
    }
    let columns: Vec<String> = crate::Field::NAMES[1..]
        .iter()
        .zip(others.iter().cycle())
        .map(|(field, name)| format!("{field}={name}"))
        .collect();
    let Ok(mapping) = Mapping::storage().with_columns(&columns) else {
        return;
    };
    let source = crate::join::Source {
        name: "fuzz.sto".to_owned(),
        series,
        mapping,
        units: Vec::new(),
    };
    // A span of 4 h at 1 kHz is 14.4 M rows: bounded, but too slow for a
    // fuzzer; the join's own bound is what is checked here.
    if source.series.time().last().unwrap_or(&0.0) - source.series.time()[0] > 60.0 {
        return;
    }
    if let Ok(rows) = crate::join::join(std::slice::from_ref(&source)) {
        assert!(!rows.is_empty() && rows.len() <= crate::MAX_ROWS);
        for pair in rows.windows(2) {
            assert!(pair[1].measurement.time_s > pair[0].measurement.time_s);
        }
        assert!(rows.iter().all(|r| r.measurement.is_finite()));
    }
}
