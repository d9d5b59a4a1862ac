//! The safety file as markdown: docs/safety.md's register and requirement
//! tables, and CI's traceability matrix with each test's result in this
//! run (read from the test logs: cargo's `test NAME ... ok` lines and
//! pytest's `-rA` summary).

use std::collections::BTreeMap;
use std::fmt::Write;

use super::{Hazard, SafetyFile};

/// A test's result in this run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Outcome {
    Passed,
    Ignored,
    Failed,
}

/// Each test function's result in `logs`, by its name (a name that ran in
/// several binaries keeps its worst result).
pub fn outcomes_from_logs(logs: &[String]) -> BTreeMap<String, Outcome> {
    let mut outcomes = BTreeMap::new();
    let mut note = |name: &str, outcome: Outcome| {
        let name = name.rsplit("::").next().unwrap_or(name);
        let name = name.split('[').next().unwrap_or(name).to_owned();
        let worst = outcomes
            .get(&name)
            .map_or(outcome, |&o: &Outcome| o.max(outcome));
        outcomes.insert(name, worst);
    };
    for line in logs.iter().flat_map(|l| l.lines()) {
        let line = line.trim();
        if let Some(rest) = line.strip_prefix("test ")
            && let Some((name, result)) = rest.split_once(" ... ")
        {
            let name = name.trim_end_matches(" - should panic");
            match result.split(',').next().unwrap_or("").trim() {
                "ok" => note(name, Outcome::Passed),
                "FAILED" => note(name, Outcome::Failed),
                "ignored" => note(name, Outcome::Ignored),
                _ => {}
            }
        } else if let Some((status, rest)) = line.split_once(' ') {
            let id = rest.split(" - ").next().unwrap_or(rest).trim();
            match status {
                "PASSED" if id.contains("::") => note(id, Outcome::Passed),
                "FAILED" | "ERROR" if id.contains("::") => note(id, Outcome::Failed),
                _ => {}
            }
        }
    }
    outcomes
}

fn function(test: &str) -> &str {
    test.rsplit("::").next().unwrap_or(test)
}

/// The results of `tests` in words: "3 passed", "1 FAILED: x; 2 passed".
fn summary(tests: &[&str], outcomes: &BTreeMap<String, Outcome>) -> String {
    let (mut passed, mut failed, mut ignored, mut absent) = (0, Vec::new(), 0, 0);
    for t in tests {
        match outcomes.get(function(t)) {
            Some(Outcome::Passed) => passed += 1,
            Some(Outcome::Failed) => failed.push(function(t)),
            Some(Outcome::Ignored) => ignored += 1,
            // A bench, a script, or a test of a step that wrote no log.
            None => absent += 1,
        }
    }
    let mut parts = Vec::new();
    if !failed.is_empty() {
        parts.push(format!("{} FAILED: {}", failed.len(), failed.join(", ")));
    }
    if passed > 0 {
        parts.push(format!("{passed} passed"));
    }
    if ignored > 0 {
        parts.push(format!("{ignored} ignored"));
    }
    if absent > 0 {
        parts.push(format!("{absent} not in this run's logs"));
    }
    parts.join("; ")
}

/// The tests of `hazard`: its requirements' and its own.
fn tests_of<'a>(file: &'a SafetyFile, hazard: &'a Hazard) -> Vec<&'a str> {
    let mut tests: Vec<&str> = Vec::new();
    let of_requirements = hazard
        .mitigations
        .iter()
        .filter_map(|m| file.requirement(&m.requirement))
        .flat_map(|r| r.verified_by.iter());
    for t in of_requirements.chain(&hazard.verification) {
        if !tests.contains(&t.as_str()) {
            tests.push(t);
        }
    }
    tests
}

/// CI's matrix: hazard → requirement → code → tests → this run's result.
pub fn matrix(file: &SafetyFile, outcomes: &BTreeMap<String, Outcome>) -> String {
    let mut out = String::from(
        "| hazard | requirement | code | tests | result of this run |\n|---|---|---|---|---|\n",
    );
    for h in &file.hazards {
        for m in &h.mitigations {
            let tests: Vec<&str> = file
                .requirement(&m.requirement)
                .map(|r| r.verified_by.iter().map(String::as_str).collect())
                .unwrap_or_default();
            let _ = writeln!(
                out,
                "| {} {} | {} | `{}` | {} | {} |",
                h.id,
                h.hazard,
                m.requirement,
                m.code,
                tests
                    .iter()
                    .map(|t| function(t))
                    .collect::<Vec<_>>()
                    .join(", "),
                summary(&tests, outcomes)
            );
        }
        if !h.verification.is_empty() {
            let own: Vec<&str> = h.verification.iter().map(String::as_str).collect();
            let _ = writeln!(
                out,
                "| {} {} | (the hazard's own) | | {} | {} |",
                h.id,
                h.hazard,
                own.iter()
                    .map(|t| function(t))
                    .collect::<Vec<_>>()
                    .join(", "),
                summary(&own, outcomes)
            );
        }
    }
    let all = file.tests();
    let _ = writeln!(out, "\nAll named tests: {}.", summary(&all, outcomes));
    out
}

/// docs/safety.md's generated tables: the hazard register and the
/// requirements with their tests.
pub fn doc_tables(file: &SafetyFile) -> String {
    let acceptable = file.scales.acceptable_risk;
    let risk = |s: u32, l: u32| {
        let r = s * l;
        format!(
            "{r}{}",
            if r > acceptable {
                " (not acceptable)"
            } else {
                ""
            }
        )
    };
    let mut out = String::from("| level | severity (S) | likelihood (L) |\n|---|---|---|\n");
    let levels = file.scales.severity.len().max(file.scales.likelihood.len());
    for level in 0..levels {
        let _ = writeln!(
            out,
            "| {} | {} | {} |",
            level + 1,
            file.scales.severity.get(level).map_or("", String::as_str),
            file.scales.likelihood.get(level).map_or("", String::as_str)
        );
    }
    let _ = writeln!(
        out,
        "\nRisk = S × L; at most {acceptable} is acceptable without further reduction.\n"
    );
    out.push_str(
        "| id | hazard | S | L before | risk before | L after | risk after | requirements | tests | residual risk |\n\
         |---|---|---|---|---|---|---|---|---|---|\n",
    );
    for h in &file.hazards {
        let mut requirements: Vec<&str> = Vec::new();
        for m in &h.mitigations {
            if !requirements.contains(&m.requirement.as_str()) {
                requirements.push(&m.requirement);
            }
        }
        let _ = writeln!(
            out,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            h.id,
            h.hazard,
            h.severity,
            h.likelihood_before,
            risk(h.severity, h.likelihood_before),
            h.likelihood_after,
            risk(h.severity, h.likelihood_after),
            requirements.join(", "),
            tests_of(file, h).len(),
            h.residual
        );
    }
    out.push_str("\n| requirement | verified by |\n|---|---|\n");
    for r in &file.requirements {
        let tests: Vec<String> = r.verified_by.iter().map(|t| format!("`{t}`")).collect();
        let _ = writeln!(out, "| **{}** {} | {} |", r.id, r.text, tests.join("<br>"));
    }
    out
}
