//! Judging a finished run of a binary as its user would: it succeeded, or it
//! refused its input the way the programs promise (exit code 2, a message
//! that names what was wrong, never a panic).

use std::process::Output;

use crate::{stderr, stdout};

/// A command line written as one string, split at white space: an argument
/// list reads as the line a user types, not as a column of words.
pub fn words(line: &str) -> Vec<&str> {
    line.split_whitespace().collect()
}

/// The run must have succeeded; returns its stdout.
#[track_caller]
pub fn assert_success(o: &Output) -> String {
    assert!(o.status.success(), "{}", stderr(o));
    stdout(o)
}

/// The run must have been refused with exit code 2 and a message on stderr
/// that mentions `mentions`, without a panic; `what` names the case in the
/// failure message. Returns the stderr.
#[track_caller]
pub fn assert_refused(o: &Output, what: &str, mentions: &str) -> String {
    let err = stderr(o);
    assert_eq!(o.status.code(), Some(2), "{what}: {err}");
    assert!(
        err.contains(mentions),
        "{what}: {err:?} does not mention {mentions}"
    );
    assert!(!err.contains("panicked"), "{what}: {err}");
    err
}
