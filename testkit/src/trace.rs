//! Traces and recordings as the tests read and write them: CSV with one
//! header line and rows of numbers.

/// The numeric rows of a CSV text after its header line; panics on a field
/// that is not a number (a test's trace is the program's output, and a
/// malformed one is the failure).
pub fn csv_rows(text: &str) -> Vec<Vec<f64>> {
    text.lines()
        .skip(1)
        .map(|l| {
            l.split(',')
                .map(|x| x.parse().unwrap_or_else(|e| panic!("{x:?} in {l:?}: {e}")))
                .collect()
        })
        .collect()
}

/// The header line's column names.
pub fn csv_header(text: &str) -> Vec<&str> {
    text.lines().next().unwrap_or_default().split(',').collect()
}
