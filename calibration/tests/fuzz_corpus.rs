//! Every file of the committed `calibrate_trace` fuzz corpus through the fuzz
//! target's checks: the stable, deterministic part
//! of the fuzzing.

use std::path::PathBuf;

/// The UTF-8 files of one corpus (the targets skip the others) and how many files it has.
fn corpus(target: &str) -> (Vec<String>, usize) {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../fuzz/corpus")
        .join(target);
    let mut texts = Vec::new();
    let mut files = 0;
    for entry in std::fs::read_dir(&dir).expect("the committed corpus") {
        let bytes = std::fs::read(entry.unwrap().path()).unwrap();
        texts.extend(String::from_utf8(bytes).ok());
        files += 1;
    }
    (texts, files)
}

#[test]
fn every_file_of_the_calibrate_trace_corpus_keeps_the_invariants() {
    let (texts, files) = corpus("calibrate_trace");
    assert!(files >= 1, "only {files} files");
    for text in &texts {
        calibration::fuzzing::check_trace(text);
    }
    let accepted = texts
        .iter()
        .filter(|t| calibration::Recording::parse(t).is_ok())
        .count();
    assert!(accepted >= 1, "only {accepted} readable traces");
}
