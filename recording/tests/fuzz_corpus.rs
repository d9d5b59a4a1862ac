//! Every file of the committed `replay_session` fuzz corpus through the
//! fuzz target's checks: the stable, deterministic part of the fuzzing.

#[test]
fn every_file_of_the_replay_session_corpus_keeps_the_invariants() {
    let mut accepted = 0;
    for bytes in testkit::corpus::corpus_files("replay_session") {
        recording::fuzzing::check_session(&bytes);
        accepted += usize::from(
            recording::session::read_sensor_rows(&bytes, &recording::Mapping::device(), 100_000)
                .is_ok(),
        );
    }
    assert!(
        accepted >= 1,
        "only {accepted} accepted sessions in the corpus"
    );
}

#[test]
fn every_file_of_the_read_c3d_corpus_keeps_the_invariants() {
    let mut accepted = 0;
    for bytes in testkit::corpus::corpus_files("read_c3d") {
        recording::fuzzing::check_c3d(&bytes);
        accepted += usize::from(recording::parse_c3d(&bytes, 100_000).is_ok());
    }
    assert!(
        accepted >= 3,
        "only {accepted} accepted C3D files in the corpus"
    );
}

#[test]
fn every_file_of_the_read_storage_corpus_keeps_the_invariants() {
    let mut accepted = 0;
    for bytes in testkit::corpus::corpus_files("read_storage") {
        let Ok(text) = std::str::from_utf8(&bytes) else {
            continue;
        };
        recording::fuzzing::check_storage(text);
        accepted += usize::from(recording::parse_storage(text, 100_000).is_ok());
    }
    assert!(
        accepted >= 3,
        "only {accepted} accepted Storage files in the corpus"
    );
}
