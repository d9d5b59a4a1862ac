//! Every file of the committed `model_params` and `calibrate_trace` fuzz
//! corpora through the fuzz targets' checks (the calibration's live in the
//! `calibration` crate, which `plant-sim calibrate` runs): the stable,
//! deterministic part of the fuzzing.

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
fn every_file_of_the_model_params_corpus_keeps_the_invariants() {
    let (texts, files) = corpus("model_params");
    assert!(files >= 1, "only {files} files");
    for text in &texts {
        plant_sim::fuzzing::check_params(text);
    }
    let accepted = texts
        .iter()
        .filter(|t| model::Params::from_toml_str(t, "p").is_ok())
        .count();
    assert!(accepted >= 1, "only {accepted} accepted parameter files");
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
