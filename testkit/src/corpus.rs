//! The committed fuzz corpora (fuzz/corpus/<target>) through the fuzz
//! targets' checks: the stable, deterministic part of the fuzzing, run by
//! each crate's tests.

use std::path::PathBuf;

/// The folder of one target's corpus.
pub fn corpus_dir(target: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../fuzz/corpus")
        .join(target)
}

/// Every file of one corpus; panics unless it holds at least one.
pub fn corpus_files(target: &str) -> Vec<Vec<u8>> {
    let dir = corpus_dir(target);
    let files: Vec<Vec<u8>> = std::fs::read_dir(&dir)
        .expect("the committed corpus")
        .map(|entry| std::fs::read(entry.unwrap().path()).unwrap())
        .collect();
    assert!(
        !files.is_empty(),
        "{} holds only {} files",
        dir.display(),
        files.len()
    );
    files
}

/// Runs `check` (the fuzz target's invariants) on every UTF-8 file of one
/// corpus, as the text targets skip the others, and asserts that at least
/// one of them `accepts` (a corpus of refusals alone reaches too little).
/// `what` names the accepted files in the failure message.
pub fn check_text_corpus(
    target: &str,
    check: impl Fn(&str),
    accepts: impl Fn(&str) -> bool,
    what: &str,
) {
    let mut accepted = 0;
    for bytes in corpus_files(target) {
        if let Ok(text) = std::str::from_utf8(&bytes) {
            check(text);
            accepted += usize::from(accepts(text));
        }
    }
    assert!(
        accepted >= 1,
        "only {accepted} accepted {what} in the corpus"
    );
}
