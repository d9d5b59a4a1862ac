//! Every file of the committed `tendond_config` fuzz corpus through the
//! fuzz target's checks: the stable, deterministic part of the fuzzing.

#[test]
fn every_file_of_the_tendond_config_corpus_keeps_the_invariants() {
    // The target skips what is not UTF-8, as the loader refuses it.
    testkit::corpus::check_text_corpus(
        "tendond_config",
        service::fuzzing::check_config,
        |text| service::config::TendondConfig::from_toml_str(text, "c").is_ok(),
        "configurations",
    );
}
