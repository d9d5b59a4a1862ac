//! Every file of the committed `replay_recording` fuzz corpus through the
//! fuzz target's checks: the stable, deterministic part of the fuzzing.

use std::path::PathBuf;

#[test]
fn every_file_of_the_replay_recording_corpus_keeps_the_invariants() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../fuzz/corpus/replay_recording");
    let mut files = 0;
    let mut accepted = 0;
    for entry in std::fs::read_dir(&dir).expect("the committed corpus") {
        let bytes = std::fs::read(entry.unwrap().path()).unwrap();
        if let Ok(text) = std::str::from_utf8(&bytes) {
            tendon_replay::fuzzing::check_recording(text);
            accepted += usize::from(tendon_replay::recording::parse(text).is_ok());
        }
        files += 1;
    }
    assert!(files >= 1, "{} holds only {files} files", dir.display());
    assert!(
        accepted >= 1,
        "only {accepted} accepted recordings in the corpus"
    );
}
