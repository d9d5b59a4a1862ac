//! The docs stay a manual: the README, the performance page and the
//! architecture page keep to their length, a changelog exists, and no file
//! of the tree speaks of the machine the project was built on (a host's
//! pauses are "host stalls"; a report may name a CPU and its core count).
//!
//! The scan reads every UTF-8 file of the workspace but build output,
//! version control, local outputs, fuzz corpora and the generated
//! reproduction data.

use std::path::{Path, PathBuf};

/// Folders never scanned, by name, wherever they are.
const SKIPPED_FOLDERS: [&str; 7] = [
    ".git",
    "target",
    ".venv",
    "out",
    "corpus",
    "artifacts",
    "reproduction",
];

/// The longest a page may be, in lines.
const PAGE_LIMITS: [(&str, usize); 4] = [
    ("README.md", 150),
    ("docs/performance.md", 300),
    ("docs/architecture.md", 150),
    ("docs/safety.md", 400),
];

/// The phrases that speak of one machine instead of the software, each as
/// its words: kept apart here so that this file does not hold them.
fn banned_phrases() -> Vec<String> {
    let pairs: [(&str, &str); 12] = [
        ("the", "VM"),
        ("this", "VM"),
        ("our", "VM"),
        ("the", "guest"),
        ("this", "guest"),
        ("our", "guest"),
        ("dev", "host"),
        ("dev", "VM"),
        ("development", "machine"),
        ("development", "host"),
        ("this 2-core", "machine"),
        ("performance.md", "B12"),
    ];
    pairs
        .iter()
        .map(|(a, b)| format!("{a} {b}").to_lowercase())
        .collect()
}

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

#[test]
fn the_pages_keep_to_their_length_and_a_changelog_exists() {
    let root = root();
    for (page, limit) in PAGE_LIMITS {
        let text = std::fs::read_to_string(root.join(page)).unwrap();
        let lines = text.lines().count();
        assert!(lines <= limit, "{page} has {lines} lines, at most {limit}");
    }
    let changelog = std::fs::read_to_string(root.join("CHANGELOG.md")).unwrap();
    assert!(
        changelog.contains("## [Unreleased]"),
        "CHANGELOG.md has no Unreleased section"
    );
}

#[test]
fn no_file_speaks_of_the_machine_it_was_built_on() {
    let root = root();
    let mut files = Vec::new();
    collect(&root, &mut files);
    assert!(
        files.len() > 100,
        "found only {} files under {}",
        files.len(),
        root.display()
    );
    let phrases = banned_phrases();
    let mut found = Vec::new();
    for file in &files {
        let Ok(text) = std::fs::read_to_string(file) else {
            continue; // not UTF-8: a binary or data file
        };
        for (n, line) in text.lines().enumerate() {
            let lower = line.to_lowercase();
            for phrase in &phrases {
                if contains_words(&lower, phrase) {
                    let shown = file.strip_prefix(&root).unwrap_or(file);
                    found.push(format!("{}:{}: {}", shown.display(), n + 1, line.trim()));
                }
            }
        }
    }
    assert!(
        found.is_empty(),
        "say \"host stalls\", or name the CPU and core count:\n{}",
        found.join("\n")
    );
}

/// Whether `phrase` occurs in `text` as whole words.
fn contains_words(text: &str, phrase: &str) -> bool {
    let word = |c: Option<char>| c.is_some_and(|c| c.is_alphanumeric() || c == '_');
    text.match_indices(phrase).any(|(at, _)| {
        let before = text[..at].chars().next_back();
        let after = text[at + phrase.len()..].chars().next();
        !word(before) && !word(after)
    })
}

fn collect(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for entry in entries.flatten() {
        let path = entry.path();
        let name = entry.file_name();
        let Ok(kind) = entry.file_type() else {
            continue;
        };
        if kind.is_dir() {
            if !SKIPPED_FOLDERS.iter().any(|s| name == *s) {
                collect(&path, out);
            }
        } else if kind.is_file() {
            out.push(path);
        }
    }
}

#[test]
fn a_phrase_is_found_only_as_whole_words() {
    let phrase = &banned_phrases()[0];
    assert!(contains_words(&format!("paused ({phrase} was"), phrase));
    assert!(contains_words(phrase, phrase));
    assert!(!contains_words(&format!("brea{phrase}x"), phrase));
    assert!(!contains_words(&format!("{phrase}s"), phrase));
}
