//! The children's logs of a test, for its failure messages: a failed
//! multi-process test shows what each process said last.

use std::path::{Path, PathBuf};

/// The last `lines` lines of every `*.log` file in `dir`, by file name.
pub fn log_tails(dir: &Path, lines: usize) -> String {
    let mut names: Vec<PathBuf> = std::fs::read_dir(dir)
        .map(|d| d.filter_map(Result::ok).map(|e| e.path()).collect())
        .unwrap_or_default();
    names.sort();
    names
        .iter()
        .filter(|p| p.extension().is_some_and(|e| e == "log"))
        .map(|p| {
            let text = std::fs::read_to_string(p).unwrap_or_default();
            let tail: Vec<&str> = text.lines().rev().take(lines).collect();
            let tail: Vec<&str> = tail.into_iter().rev().collect();
            format!("--- {} ---\n{}\n", p.display(), tail.join("\n"))
        })
        .collect()
}

/// A log file at `path` for a child's stdout and stderr together.
pub fn log_file(path: &Path) -> (std::fs::File, std::fs::File) {
    let out =
        std::fs::File::create(path).unwrap_or_else(|e| panic!("log file {}: {e}", path.display()));
    let err = out.try_clone().expect("log file");
    (out, err)
}
