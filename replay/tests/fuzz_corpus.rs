//! Every file of the committed `replay_recording` fuzz corpus through the
//! fuzz target's checks: the stable, deterministic part of the fuzzing.

#[test]
fn every_file_of_the_replay_recording_corpus_keeps_the_invariants() {
    testkit::corpus::check_text_corpus(
        "replay_recording",
        tendon_replay::fuzzing::check_recording,
        |text| tendon_replay::recording::parse(text).is_ok(),
        "recordings",
    );
}
