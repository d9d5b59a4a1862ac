//! The C and C++ code on docs/drivers.md is the compiled examples': every
//! ```c block is a verbatim slice of bindings/c/examples/*.c, every ```cpp
//! block of bindings/cpp/examples/*.cpp, so the page cannot drift from what
//! CI builds and runs.

use std::path::Path;

fn sources(dir: &Path, ext: &str) -> Vec<String> {
    let mut out: Vec<String> = std::fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .filter_map(Result::ok)
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == ext))
        .map(|p| std::fs::read_to_string(p).expect("example source"))
        .collect();
    out.sort();
    out
}

#[test]
fn every_c_and_cpp_excerpt_on_drivers_md_is_in_a_compiled_example() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let page = std::fs::read_to_string(root.join("docs/drivers.md")).expect("docs/drivers.md");
    let c = sources(&root.join("bindings/c/examples"), "c");
    let cpp = sources(&root.join("bindings/cpp/examples"), "cpp");
    let mut checked = 0;
    let mut lines = page.lines();
    while let Some(line) = lines.next() {
        let examples = match line.trim_end() {
            "```c" => &c,
            "```cpp" => &cpp,
            _ => continue,
        };
        let block: Vec<&str> = lines
            .by_ref()
            .take_while(|l| l.trim_end() != "```")
            .collect();
        let excerpt = block.join("\n");
        assert!(
            examples.iter().any(|s| s.contains(&excerpt)),
            "this excerpt of docs/drivers.md is in no example:\n{excerpt}"
        );
        checked += 1;
    }
    assert!(
        checked >= 3,
        "only {checked} C/C++ excerpts found on docs/drivers.md"
    );
}
