//! The stream of `tendond watch --json` judged as each of its readers
//! judges it (on tendond's own host, and across the bridge).

use serde_json::Value;

use crate::json::{array_len, counter_span, strictly_rising};

/// Every cycle once and in order, and nothing lost: the lines are at least
/// 95 % of the cycles they span and, when no host stall (`host_stalls`)
/// excuses a missed tick, of the decision ticks; each line carries the
/// threshold `threshold_n`, a mode and the 16-point excitation forecast.
#[track_caller]
pub fn assert_watch_stream(lines: &[Value], threshold_n: f64, host_stalls: u64) {
    let n = lines.len();
    let (cycles, ticks) = (counter_span(lines, "cycles"), counter_span(lines, "tick"));
    assert!(
        n as f64 >= 0.95 * cycles as f64,
        "{n} lines of {cycles} cycles"
    );
    if host_stalls == 0 {
        assert!(
            n as f64 >= 0.95 * ticks as f64,
            "{n} lines of {ticks} ticks"
        );
    }
    for v in lines {
        assert_eq!(v["threshold_n"].as_f64(), Some(threshold_n), "{v}");
        assert!(v["mode"].is_string(), "{v}");
        assert_eq!(array_len(v, "excitation_prediction"), Some(16), "{v}");
    }
    assert!(strictly_rising(lines, "cycles"), "cycles out of order");
}
