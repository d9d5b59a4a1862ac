//! safety/hazards.toml against the workspace: every test it names exists
//! and runs in CI, every code path exists, every requirement is verified;
//! docs/safety.md holds the tables the file gives; and the check notices a
//! test renamed or a requirement left without tests.

use std::path::{Path, PathBuf};

use integration_tests::safety::{
    Resolution, SafetyFile, check, doc_tables, matrix, outcomes_from_logs, resolve_code,
    resolve_test,
};

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn file() -> SafetyFile {
    SafetyFile::load(&repo()).unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn the_safety_file_agrees_with_the_workspace() {
    let file = file();
    let problems = check(&file, &repo());
    assert!(
        problems.is_empty(),
        "safety/hazards.toml:\n{}",
        problems.join("\n")
    );
    assert!(file.hazards.len() >= 15, "{} hazards", file.hazards.len());
}

#[test]
fn docs_safety_md_holds_the_tables_of_the_file() {
    let doc = std::fs::read_to_string(repo().join("docs/safety.md")).unwrap();
    let begin = "<!-- tables: tendon-safety-matrix --doc -->\n";
    let end = "<!-- end of tables -->";
    let start = doc.find(begin).expect("docs/safety.md marks its tables") + begin.len();
    let stop = doc[start..].find(end).expect("the tables' end marker") + start;
    assert_eq!(
        doc[start..stop],
        doc_tables(&file()),
        "docs/safety.md is behind safety/hazards.toml: \
         cargo run -p integration-tests --bin tendon-safety-matrix -- --doc"
    );
}

#[test]
fn a_renamed_test_or_a_requirement_without_tests_fails_the_check() {
    let repo = repo();
    let mut file = file();
    for requirement in &mut file.requirements {
        let first = requirement.verified_by[0].clone();
        assert_eq!(resolve_test(&repo, &first), Resolution::Found, "{first}");
        requirement.verified_by[0] = format!("{first}_renamed");
    }
    let problems = check(&file, &repo);
    assert!(
        problems.len() >= file.requirements.len(),
        "every renamed test is reported: {problems:?}"
    );
    file.requirements[0].verified_by.clear();
    let id = file.requirements[0].id.clone();
    assert!(check(&file, &repo).contains(&format!("{id}: verified by no test")));
    for (name, why) in [
        (
            "tests/tests/traceability.rs::no_such_test",
            "no fn no_such_test",
        ),
        ("tests/lib.rs::repo", "no fn repo"),
        ("../outside.rs::x", "not a path inside"),
        (
            "tests/tests/traceability.rs::file",
            "fn file in tests/tests/traceability.rs is not a #[test]",
        ),
        (
            "bindings/python/tests/test_c3d.py::simulate",
            "no pytest function simulate",
        ),
    ] {
        match resolve_test(&repo, name) {
            Resolution::Missing(reason) => assert!(reason.contains(why), "{name}: {reason}"),
            Resolution::Found => panic!("{name} resolved"),
        }
    }
    assert_eq!(
        resolve_code(&repo, "tests/src/safety/mod.rs::SafetyFile"),
        Resolution::Found
    );
    assert!(matches!(
        resolve_code(&repo, "tests/src/safety/mod.rs::SafetyFil"),
        Resolution::Missing(_)
    ));
}

#[test]
fn the_matrix_gives_each_test_its_result_in_this_run() {
    let file = file();
    let first = file.requirements[0].verified_by[0].clone();
    let name = first.rsplit("::").next().unwrap();
    let log = format!("test some::path::{name} ... FAILED\ntest other ... ok\n");
    let m = matrix(&file, &outcomes_from_logs(&[log]));
    assert!(m.contains(&format!("FAILED: {name}")), "{m}");
    let outcomes = outcomes_from_logs(&["test a::b ... ok\ntest c ... ignored, needs a device\n\
         PASSED tests/test_c3d.py::test_x\nFAILED tests/test_y.py::test_y[3] - assert 1"
        .to_owned()]);
    assert_eq!(outcomes.len(), 4, "{outcomes:?}");
    assert_eq!(
        outcomes["test_y"],
        integration_tests::safety::Outcome::Failed
    );
}
