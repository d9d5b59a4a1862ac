//! The invariants of the recording reader, checked on any text: the body of
//! the `replay_recording` fuzz target and of the test that replays its
//! corpus. Each check panics when an invariant breaks.

use crate::recording::{Resampled, parse};

/// The device link's sample period, at which the replay resamples (s).
const SAMPLE_PERIOD_S: f64 = 1e-3;

/// Samples walked through the resampler; longer recordings are cut there.
const MAX_WALKED: u64 = 20_000;

/// `tendon-replay`'s reader on `text`, then the promises of an accepted
/// recording: at least one row, every value finite, time never going back;
/// the resampler spans it with a sample count that matches its duration and
/// hands out each row's measurement in order, at times one period apart.
pub fn check_recording(text: &str) {
    let Ok(rows) = parse(text) else {
        return;
    };
    assert!(!rows.is_empty());
    for r in &rows {
        let m = &r.measurement;
        assert!(m.is_finite(), "{r:?}");
    }
    assert!(
        rows.windows(2)
            .all(|w| w[0].measurement.time_s <= w[1].measurement.time_s)
    );

    let mut resampled = Resampled::new(&rows, SAMPLE_PERIOD_S);
    let samples = resampled.samples();
    let duration_s = rows[rows.len() - 1].measurement.time_s - rows[0].measurement.time_s;
    assert!(samples >= 1);
    assert!(
        (samples - 1) as f64 * SAMPLE_PERIOD_S <= duration_s + 1e-6,
        "{samples} samples for {duration_s} s"
    );
    let first_s = rows[0].measurement.time_s.abs();
    let mut previous_row = 0;
    for n in 0..samples.min(MAX_WALKED) {
        let m = resampled.at(n);
        // first + n·period − first: exact up to the rounding of the sum.
        let want_s = n as f64 * SAMPLE_PERIOD_S;
        let rounding_s = 4.0 * f64::EPSILON * (first_s + want_s) + 1e-12;
        assert!((m.time_s - want_s).abs() <= rounding_s, "{n}: {m:?}");
        // The measurement is one of the rows', never an earlier one than before.
        let row = rows[previous_row..]
            .iter()
            .position(|r| r.measurement.tendon_force_n.to_bits() == m.tendon_force_n.to_bits())
            .map(|i| i + previous_row)
            .unwrap_or_else(|| panic!("sample {n} is not a row of the recording: {m:?}"));
        previous_row = row;
    }
}
