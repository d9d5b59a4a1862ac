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
