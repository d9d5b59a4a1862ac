//! A test's or a code path's name in the safety file resolved against the
//! repository's files.
//!
//! - A test is `path/file.rs::function` (a `#[test]` function; attributes
//!   and comments may sit between the attribute and the `fn`),
//!   `path/test_file.py::test_function`, or a bare path (a bench or a
//!   script, which must exist).
//! - Code is `path` (a file or folder) or `path/file.rs::symbol` (the
//!   identifier appears in that file).

use std::path::Path;

/// Whether a name was found, and why not.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Resolution {
    Found,
    Missing(String),
}

/// The CI scripts, where an `#[ignore]`d test must be run with
/// `--ignored`.
const CI_SCRIPTS: [&str; 4] = [
    ".ci/run",
    "bindings/ci.sh",
    "bindings/python/ci.sh",
    "bridge/ci.sh",
];

fn read(repo: &Path, path: &str) -> Result<String, String> {
    if path.is_empty() || path.starts_with('/') || path.split('/').any(|p| p == "..") {
        return Err(format!("`{path}` is not a path inside the repository"));
    }
    std::fs::read_to_string(repo.join(path)).map_err(|e| format!("{path}: {e}"))
}

/// Resolves the test `name`.
pub fn resolve_test(repo: &Path, name: &str) -> Resolution {
    let Some((path, function)) = name.rsplit_once("::") else {
        return if !name.is_empty() && repo.join(name).is_file() {
            Resolution::Found
        } else {
            Resolution::Missing(format!("no file {name}"))
        };
    };
    let text = match read(repo, path) {
        Ok(text) => text,
        Err(e) => return Resolution::Missing(e),
    };
    if path.ends_with(".py") {
        let defined = text
            .lines()
            .any(|l| l.trim_start().starts_with(&format!("def {function}(")));
        return if function.starts_with("test_") && defined {
            Resolution::Found
        } else {
            Resolution::Missing(format!("no pytest function {function} in {path}"))
        };
    }
    let lines: Vec<&str> = text.lines().collect();
    let Some(at) = lines.iter().position(|l| defines(l, function)) else {
        return Resolution::Missing(format!("no fn {function} in {path}"));
    };
    let attributes: Vec<&str> = lines[..at]
        .iter()
        .rev()
        .map(|l| l.trim())
        .take_while(|l| l.starts_with("#[") || l.starts_with("//") || l.is_empty())
        .collect();
    if !attributes.iter().any(|a| a.starts_with("#[test]")) {
        return Resolution::Missing(format!("fn {function} in {path} is not a #[test]"));
    }
    if attributes.iter().any(|a| a.starts_with("#[ignore")) && !run_ignored(repo, path) {
        return Resolution::Missing(format!(
            "fn {function} in {path} is #[ignore]d and no CI script runs it with --ignored"
        ));
    }
    Resolution::Found
}

/// Whether `line` begins the definition of the function `name`.
fn defines(line: &str, name: &str) -> bool {
    let line = line.trim_start();
    let line = line.strip_prefix("pub ").unwrap_or(line);
    let line = line.strip_prefix("async ").unwrap_or(line);
    line.strip_prefix("fn ")
        .and_then(|rest| rest.strip_prefix(name))
        .is_some_and(|rest| rest.starts_with('(') || rest.starts_with('<'))
}

/// Whether a CI script runs the ignored tests of the test file `path`: a
/// line with `--ignored` that names the file's test target.
fn run_ignored(repo: &Path, path: &str) -> bool {
    let stem = Path::new(path)
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    CI_SCRIPTS.iter().any(|script| {
        read(repo, script).is_ok_and(|text| {
            text.lines()
                .any(|l| l.contains("--ignored") && l.contains(&format!("--test {stem}")))
        })
    })
}

/// Resolves the code path `code`.
pub fn resolve_code(repo: &Path, code: &str) -> Resolution {
    let (path, symbol) = match code.split_once("::") {
        Some((path, symbol)) => (path, Some(symbol)),
        None => (code, None),
    };
    let Some(symbol) = symbol else {
        return if !path.is_empty() && !path.contains("..") && repo.join(path).exists() {
            Resolution::Found
        } else {
            Resolution::Missing(format!("no file or folder {path}"))
        };
    };
    match read(repo, path) {
        Ok(text) if has_identifier(&text, symbol) => Resolution::Found,
        Ok(_) => Resolution::Missing(format!("no `{symbol}` in {path}")),
        Err(e) => Resolution::Missing(e),
    }
}

/// Whether `text` holds `name` as a whole identifier.
fn has_identifier(text: &str, name: &str) -> bool {
    let is_ident = |c: char| c.is_alphanumeric() || c == '_';
    !name.is_empty()
        && text.match_indices(name).any(|(i, _)| {
            let before = text[..i].chars().next_back();
            let after = text[i + name.len()..].chars().next();
            !before.is_some_and(is_ident) && !after.is_some_and(is_ident)
        })
}
