//! Every file of the committed `tendond_config` fuzz corpus through the
//! fuzz target's checks: the stable, deterministic part of the fuzzing.

use std::path::PathBuf;

#[test]
fn every_file_of_the_tendond_config_corpus_keeps_the_invariants() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../fuzz/corpus/tendond_config");
    let mut files = 0;
    let mut accepted = 0;
    for entry in std::fs::read_dir(&dir).expect("the committed corpus") {
        let path = entry.unwrap().path();
        let bytes = std::fs::read(&path).unwrap();
        // The target skips what is not UTF-8, as the loader refuses it.
        if let Ok(text) = std::str::from_utf8(&bytes) {
            service::fuzzing::check_config(text);
            accepted +=
                usize::from(service::config::TendondConfig::from_toml_str(text, "c").is_ok());
        }
        files += 1;
    }
    assert!(files >= 1, "{} holds only {files} files", dir.display());
    assert!(
        accepted >= 1,
        "only {accepted} accepted configurations in the corpus"
    );
}
