//! No function of the workspace's non-test code is longer than
//! `MAX_FUNCTION_LINES`: a long function hides its steps, which should be
//! named functions of their own.
//!
//! The scan reads every `*/src/**/*.rs` of the workspace (and of the
//! separate bridge workspace), blanks comments, strings and character
//! literals, and measures each `fn` body by matching its braces. Items under
//! `#[cfg(test)]`, and module files that a `#[cfg(test)] mod name;` pulls in,
//! are test code and are skipped.

use std::collections::HashSet;
use std::path::{Path, PathBuf};

/// The longest a function may be, from its `fn` line to its closing brace.
const MAX_FUNCTION_LINES: usize = 80;

/// One function that is too long.
#[derive(Debug)]
struct Long {
    file: PathBuf,
    name: String,
    first_line: usize,
    lines: usize,
}

#[test]
fn no_function_of_the_non_test_code_is_longer_than_the_limit() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let files = source_files(&root);
    assert!(
        files.len() > 50,
        "found only {} source files under {}",
        files.len(),
        root.display()
    );
    let mut long = Vec::new();
    let mut test_modules = HashSet::new();
    for file in &files {
        let text = std::fs::read_to_string(file).unwrap();
        test_modules.extend(test_module_files(file, &blank(&text)));
    }
    for file in files.iter().filter(|f| !test_modules.contains(*f)) {
        let text = std::fs::read_to_string(file).unwrap();
        long.extend(long_functions(file, &blank(&text), MAX_FUNCTION_LINES));
    }
    let report: Vec<String> = long
        .iter()
        .map(|l| {
            format!(
                "{}:{} fn {} ({} lines)",
                l.file.display(),
                l.first_line,
                l.name,
                l.lines
            )
        })
        .collect();
    assert!(
        report.is_empty(),
        "functions longer than {MAX_FUNCTION_LINES} lines:\n{}",
        report.join("\n")
    );
}

#[test]
fn the_scan_measures_functions_and_skips_test_code() {
    let text = "fn short() {\n    let s = \"}\";\n}\n\
                #[cfg(test)]\nmod tests {\n    fn inside() {\n\n\n\n}\n}\n\
                trait T { fn declared(&self); }\n\
                fn long<'a>(x: &'a str) -> char {\n    // }\n    let c = '}';\n\n\n    c\n}\n";
    let found = long_functions(Path::new("x.rs"), &blank(text), 3);
    let names: Vec<&str> = found.iter().map(|l| l.name.as_str()).collect();
    assert_eq!(names, ["long"], "{found:?}");
    assert_eq!(found[0].lines, 7);
    let modules = test_module_files(
        Path::new("/a/src/lib.rs"),
        &blank("#[cfg(test)]\nmod unit;\nmod real;\n"),
    );
    assert_eq!(
        modules,
        [
            PathBuf::from("/a/src/unit.rs"),
            PathBuf::from("/a/src/unit/mod.rs")
        ]
    );
}

/// Every `.rs` file below a `src` folder of a member crate (one level down
/// from the root, and `bridge/`'s own members), outside `target`.
fn source_files(root: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    for entry in std::fs::read_dir(root).unwrap().flatten() {
        let crate_dir = entry.path();
        if !crate_dir.is_dir() || entry.file_name() == "target" {
            continue;
        }
        collect_rs(&crate_dir.join("src"), &mut out);
    }
    out.sort();
    out
}

fn collect_rs(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for entry in entries.flatten() {
        let path = entry.path();
        if path.is_dir() {
            collect_rs(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

/// The text with comments, string and character literals replaced by
/// spaces (newlines kept), so that braces inside them do not count.
fn blank(text: &str) -> String {
    let c: Vec<char> = text.chars().collect();
    let mut out = String::with_capacity(text.len());
    let mut i = 0;
    let keep_newline = |ch: char| if ch == '\n' { '\n' } else { ' ' };
    while i < c.len() {
        let end = literal_end(&c, i);
        if end > i {
            out.extend(c[i..end].iter().map(|&ch| keep_newline(ch)));
            i = end;
        } else {
            out.push(c[i]);
            i += 1;
        }
    }
    out
}

/// The end of the comment or literal that starts at `i`, or `i` if none does.
fn literal_end(c: &[char], i: usize) -> usize {
    let at = |k: usize| c.get(k).copied().unwrap_or('\0');
    match (at(i), at(i + 1)) {
        ('/', '/') => (i..c.len()).find(|&k| c[k] == '\n').unwrap_or(c.len()),
        ('/', '*') => block_comment_end(c, i),
        ('"', _) => quoted_end(c, i + 1, '"'),
        ('b', '"') if !is_ident(at(i.wrapping_sub(1))) => quoted_end(c, i + 2, '"'),
        ('r', '#' | '"') | ('b', 'r') if !is_ident(at(i.wrapping_sub(1))) => raw_string_end(c, i),
        ('\'', '\\') => quoted_end(c, i + 1, '\''),
        ('\'', _) if at(i + 2) == '\'' => i + 3,
        _ => i,
    }
}

fn is_ident(ch: char) -> bool {
    ch.is_alphanumeric() || ch == '_'
}

/// Past the closing `quote` of a literal whose contents start at `i`.
fn quoted_end(c: &[char], mut i: usize, quote: char) -> usize {
    while i < c.len() {
        match c[i] {
            '\\' => i += 2,
            ch if ch == quote => return i + 1,
            _ => i += 1,
        }
    }
    c.len()
}

/// Past a nested `/* */` comment.
fn block_comment_end(c: &[char], mut i: usize) -> usize {
    let mut depth = 0;
    while i + 1 < c.len() {
        match (c[i], c[i + 1]) {
            ('/', '*') => (depth, i) = (depth + 1, i + 2),
            ('*', '/') => {
                depth -= 1;
                i += 2;
                if depth == 0 {
                    return i;
                }
            }
            _ => i += 1,
        }
    }
    c.len()
}

/// Past `r"…"`, `r#"…"#`, `br"…"`: `i` is at the `r` or `b`.
fn raw_string_end(c: &[char], i: usize) -> usize {
    let mut k = i + if c[i] == 'b' { 1 } else { 0 };
    if c.get(k) != Some(&'r') {
        return i;
    }
    k += 1;
    let hashes = c[k..].iter().take_while(|&&ch| ch == '#').count();
    k += hashes;
    if c.get(k) != Some(&'"') {
        return i;
    }
    k += 1;
    while k < c.len() {
        if c[k] == '"'
            && c[k + 1..]
                .iter()
                .take(hashes)
                .filter(|&&ch| ch == '#')
                .count()
                == hashes
        {
            return k + 1 + hashes;
        }
        k += 1;
    }
    c.len()
}

/// The index of the brace that closes the one at `open`.
fn matching_brace(c: &[char], open: usize) -> usize {
    let mut depth = 0usize;
    for (k, &ch) in c.iter().enumerate().skip(open) {
        match ch {
            '{' => depth += 1,
            '}' => {
                depth -= 1;
                if depth == 0 {
                    return k;
                }
            }
            _ => {}
        }
    }
    c.len().saturating_sub(1)
}

/// The index just past the item that starts after `from` (an attribute's
/// end): its closing brace, or its `;` if it has no body.
fn item_end(c: &[char], from: usize) -> usize {
    let mut k = from;
    while k < c.len() {
        match c[k] {
            '{' => return matching_brace(c, k) + 1,
            ';' => return k + 1,
            _ => k += 1,
        }
    }
    c.len()
}

/// The spans (start, end) of every item marked `#[cfg(test)]`.
fn test_spans(c: &[char]) -> Vec<(usize, usize)> {
    let text: String = c.iter().collect();
    let mut spans = Vec::new();
    let mut search = 0;
    while let Some(found) = text[search..].find("#[cfg(test)]") {
        let byte = search + found;
        let start = text[..byte].chars().count();
        let after = start + "#[cfg(test)]".len();
        spans.push((start, item_end(c, after)));
        search = byte + "#[cfg(test)]".len();
    }
    spans
}

/// The files of the `#[cfg(test)] mod name;` declarations in `file`.
fn test_module_files(file: &Path, blanked: &str) -> Vec<PathBuf> {
    let c: Vec<char> = blanked.chars().collect();
    let dir = module_dir(file);
    let mut out = Vec::new();
    for (start, end) in test_spans(&c) {
        let item: String = c[start + "#[cfg(test)]".len()..end].iter().collect();
        let words: Vec<&str> = item
            .split(|ch: char| !is_ident(ch))
            .filter(|w| !w.is_empty())
            .collect();
        if item.trim_end().ends_with(';') && words.len() >= 2 && words[words.len() - 2] == "mod" {
            let name = words[words.len() - 1];
            out.push(dir.join(format!("{name}.rs")));
            out.push(dir.join(name).join("mod.rs"));
        }
    }
    out
}

/// The folder in which the modules that `file` declares live.
fn module_dir(file: &Path) -> PathBuf {
    let parent = file.parent().unwrap_or(Path::new(".")).to_path_buf();
    match file.file_stem().and_then(|s| s.to_str()) {
        Some("lib" | "main" | "mod") => parent,
        Some(stem) => parent.join(stem),
        None => parent,
    }
}

/// The functions of `blanked` (outside `#[cfg(test)]` items) longer than `max_lines`.
fn long_functions(file: &Path, blanked: &str, max_lines: usize) -> Vec<Long> {
    let c: Vec<char> = blanked.chars().collect();
    let skipped = test_spans(&c);
    let line_of = |k: usize| 1 + c[..k].iter().filter(|&&ch| ch == '\n').count();
    let mut out = Vec::new();
    let mut k = 0;
    while k + 3 < c.len() {
        let is_fn = c[k..k + 2] == ['f', 'n']
            && c[k + 2].is_whitespace()
            && !is_ident(*c.get(k.wrapping_sub(1)).unwrap_or(&' '));
        if !is_fn || skipped.iter().any(|&(s, e)| k >= s && k < e) {
            k += 1;
            continue;
        }
        let name: String = c[k + 3..]
            .iter()
            .skip_while(|ch| ch.is_whitespace())
            .take_while(|&&ch| is_ident(ch))
            .collect();
        let Some(open) = body_start(&c, k) else {
            k += 2;
            continue;
        };
        let close = matching_brace(&c, open);
        let lines = line_of(close) - line_of(k) + 1;
        if lines > max_lines {
            out.push(Long {
                file: file.to_path_buf(),
                name,
                first_line: line_of(k),
                lines,
            });
        }
        // Nested functions are measured on their own as well.
        k = open + 1;
    }
    out
}

/// The opening brace of the body of the `fn` at `k`, or None for a
/// declaration without a body (`fn f();` in a trait or an extern block).
fn body_start(c: &[char], k: usize) -> Option<usize> {
    // Braces inside the signature (`impl Fn() -> T` has none, but a const
    // generic block may) are inside parentheses or angle brackets.
    let mut paren = 0i32;
    for (i, &ch) in c.iter().enumerate().skip(k) {
        match ch {
            '(' | '[' => paren += 1,
            ')' | ']' => paren -= 1,
            ';' if paren == 0 => return None,
            '{' if paren == 0 => return Some(i),
            _ => {}
        }
    }
    None
}
