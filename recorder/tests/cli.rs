//! tendon-record's command line: what it refuses, before it opens anything.

use testkit::{Scratch, assert_refused};

const RECORD: &str = env!("CARGO_BIN_EXE_tendon-record");

#[test]
fn bad_command_lines_are_refused_with_exit_2_and_nothing_written() {
    let s = Scratch::new("tendon-record", "cli");
    let existing = s.path("kept.mcap");
    std::fs::write(&existing, b"an earlier session").unwrap();
    let fresh = s.path("fresh.mcap");
    let cases: [(&str, Vec<&str>, &str); 5] = [
        (
            "exists",
            vec!["--out", &existing],
            "exists: pass --overwrite",
        ),
        (
            "instance",
            vec!["--instance", "a/b", "--out", &fresh],
            "--instance",
        ),
        (
            "duration",
            vec!["--out", &fresh, "--duration-s", "-1"],
            "--duration-s",
        ),
        (
            "split",
            vec!["--out", &fresh, "--split-s", "nan"],
            "--split-s",
        ),
        (
            "size",
            vec!["--out", &fresh, "--max-size-mb", "0"],
            "--max-size-mb",
        ),
    ];
    for (name, args, mentions) in cases {
        assert_refused(&testkit::run(RECORD, &args), name, mentions);
    }
    assert_eq!(std::fs::read(&existing).unwrap(), b"an earlier session");
    assert!(!std::path::Path::new(&fresh).exists());
}
