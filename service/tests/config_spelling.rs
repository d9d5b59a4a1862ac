//! tendond.toml's typed values and the sentinels they replace: both
//! spellings load and check alike, an old one is named on stderr with the
//! spelling that replaces it, and the defaults print the new spelling.

use std::process::{Command, Output};

use testkit::{Scratch, stderr, stdout};

fn tendond(args: &[&str]) -> Output {
    testkit::run(env!("CARGO_BIN_EXE_tendond"), args)
}

fn check(scratch: &Scratch, name: &str, text: &str) -> Output {
    let path = scratch.path(name);
    std::fs::write(&path, text).unwrap();
    tendond(&["--check-config", &path])
}

/// `--check-config` of `text` must exit 0 and say so; returns its stderr.
fn checks_ok(scratch: &Scratch, name: &str, text: &str) -> String {
    let o = check(scratch, name, text);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(stdout(&o).contains("configuration OK"));
    stderr(&o)
}

#[test]
fn the_defaults_print_the_new_spelling() {
    let o = tendond(&["--print-default-config"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = stdout(&o);
    assert!(text.contains("\ncpu = 1\n"), "{text}");
    assert!(
        text.contains("\ncpu_latency_limit_us = \"poll\"\n"),
        "{text}"
    );
    assert!(!text.contains("model_params"), "{text}");
}

#[test]
fn old_and_new_spellings_both_check_ok_and_only_the_old_is_warned_about() {
    let scratch = Scratch::new("tendond-spelling", "check");
    let new = "[service]\ncpu = \"none\"\ncpu_latency_limit_us = \"none\"\n";
    let quiet = checks_ok(&scratch, "new.toml", new);
    assert!(!quiet.contains("deprecated"), "{quiet}");

    let old = "[service]\ncpu = -1\ncpu_latency_limit_us = 0\nmodel_params = \"\"\n";
    let warned = checks_ok(&scratch, "old.toml", old);
    for (place, new_spelling) in [
        ("old.toml:2: `service.cpu`", "cpu = \"none\""),
        (
            "old.toml:3: `service.cpu_latency_limit_us`",
            "cpu_latency_limit_us = \"poll\"",
        ),
        (
            "old.toml:4: `service.model_params`",
            "leave `model_params` out",
        ),
    ] {
        let line = warned
            .lines()
            .find(|l| l.contains(place))
            .unwrap_or_else(|| panic!("no warning for {place}:\n{warned}"));
        assert!(line.contains("deprecated"), "{line}");
        assert!(line.contains(new_spelling), "{line}");
    }
}

#[test]
fn a_value_neither_spelling_knows_is_refused_with_exit_2() {
    let scratch = Scratch::new("tendond-spelling", "refuse");
    for (name, text) in [
        ("cpu.toml", "[service]\ncpu = -2\n"),
        ("latency.toml", "[service]\ncpu_latency_limit_us = -7\n"),
    ] {
        let o = check(&scratch, name, text);
        assert_eq!(o.status.code(), Some(2), "{name}: {}", stderr(&o));
        assert!(stderr(&o).contains(&format!("{name}:2:")), "{}", stderr(&o));
    }
}

/// `--cpu` on a command that reaches no daemon (exit 1) but reads its
/// configuration first, as every start does.
fn with_cpu_flag(value: &str) -> Output {
    let pid = std::process::id();
    let root = format!("/tmp/tendond-spell-{pid}-{}/", value.replace('-', "m"));
    let prefix = format!("iox2_sp{pid}{}_", value.len());
    let out = Command::new(env!("CARGO_BIN_EXE_tendond"))
        .args(["--cpu", value, "--instance", "spelling-check"])
        .args(["--iox2-root", &root, "--iox2-prefix", &prefix])
        .args(["status", "--timeout-s", "0"])
        .output()
        .unwrap();
    let _ = std::fs::remove_dir_all(&root);
    let _ = testkit::remove_prefix_leftovers(&prefix);
    out
}

#[test]
fn the_old_cpu_flag_still_works_with_a_warning_naming_the_new_one() {
    let new = with_cpu_flag("none");
    assert_eq!(new.status.code(), Some(1), "{}", stderr(&new));
    assert!(!stderr(&new).contains("deprecated"), "{}", stderr(&new));
    let old = with_cpu_flag("-1");
    assert_eq!(old.status.code(), Some(1), "{}", stderr(&old));
    let warned = stderr(&old);
    assert!(
        warned.contains("deprecated") && warned.contains("--cpu none"),
        "{warned}"
    );
    let bad = with_cpu_flag("-2");
    assert_eq!(bad.status.code(), Some(2), "{}", stderr(&bad));
}
