//! Every file of the committed `model_params` and `calibrate_trace` fuzz
//! corpora through the fuzz targets' checks (the calibration's live in the
//! `calibration` crate, which `plant-sim calibrate` runs): the stable,
//! deterministic part of the fuzzing.

use testkit::corpus::check_text_corpus;

#[test]
fn every_file_of_the_model_params_corpus_keeps_the_invariants() {
    check_text_corpus(
        "model_params",
        plant_sim::fuzzing::check_params,
        |t| model::Params::from_toml_str(t, "p").is_ok(),
        "parameter files",
    );
}

#[test]
fn every_file_of_the_calibrate_trace_corpus_keeps_the_invariants() {
    check_text_corpus(
        "calibrate_trace",
        calibration::fuzzing::check_trace,
        |t| calibration::Recording::parse(t).is_ok(),
        "traces",
    );
}
