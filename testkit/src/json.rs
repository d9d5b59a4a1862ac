//! JSON output of the programs as the tests judge it: `--json` objects,
//! summaries, and the line-per-cycle stream of `tendond watch --json`.

use serde_json::Value;

/// One JSON value per line; panics on a line that is not one (the stream
/// is the program's output, and a malformed line is the failure).
pub fn json_lines(text: &str) -> Vec<Value> {
    text.lines()
        .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("{e}: {l}")))
        .collect()
}

/// A JSON file, parsed; `context` (the children's logs) explains a failure.
pub fn read_json(path: &std::path::Path, context: impl FnOnce() -> String) -> Value {
    let text = std::fs::read_to_string(path)
        .unwrap_or_else(|e| panic!("{}: {e}\n{}", path.display(), context()));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// A counter of `v`; panics if it is missing.
pub fn u64_field(v: &Value, key: &str) -> u64 {
    v[key]
        .as_u64()
        .unwrap_or_else(|| panic!("{key} missing in {v}"))
}

/// Whether counter `key` rises strictly from each line to the next: every
/// record once, in order.
pub fn strictly_rising(lines: &[Value], key: &str) -> bool {
    lines
        .windows(2)
        .all(|w| u64_field(&w[1], key) > u64_field(&w[0], key))
}

/// The length of array `key` of `v`, if it is one.
pub fn array_len(v: &Value, key: &str) -> Option<usize> {
    v[key].as_array().map(Vec::len)
}

/// How many values of counter `key` the first to the last line of a stream
/// span, both ends included.
pub fn counter_span(lines: &[Value], key: &str) -> u64 {
    match (lines.first(), lines.last()) {
        (Some(first), Some(last)) => u64_field(last, key) - u64_field(first, key) + 1,
        _ => 0,
    }
}
