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
