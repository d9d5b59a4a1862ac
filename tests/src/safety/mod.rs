//! The safety file `safety/hazards.toml` read, checked against the
//! workspace, and written out as docs/safety.md's tables and CI's
//! traceability matrix.
//!
//! The checks that keep the file from rotting ([`check`]):
//! - every test it names exists (a `#[test]` function of that name in that
//!   Rust file, a `test_…` function in that Python file), and is not
//!   `#[ignore]`d unless a CI script runs its file's tests with `--ignored`;
//! - every code path exists (the file, and the symbol in it where named);
//! - every requirement is verified by at least one test, and every
//!   requirement a hazard names is defined;
//! - every hazard's severity and likelihoods are on the scales.

mod names;
mod render;

use std::path::Path;

use serde::Deserialize;

pub use names::{Resolution, resolve_code, resolve_test};
pub use render::{Outcome, doc_tables, matrix, outcomes_from_logs};

/// The safety file's path in the repository.
pub const HAZARDS_TOML: &str = "safety/hazards.toml";

/// The whole file.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SafetyFile {
    pub scales: Scales,
    #[serde(rename = "requirement")]
    pub requirements: Vec<Requirement>,
    #[serde(rename = "hazard")]
    pub hazards: Vec<Hazard>,
}

/// The ISO 14971 scales: each level's meaning, and which products of
/// severity and likelihood are acceptable.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scales {
    /// Level 1..=n, each a description.
    pub severity: Vec<String>,
    pub likelihood: Vec<String>,
    /// The largest severity × likelihood accepted without further
    /// reduction.
    pub acceptable_risk: u32,
}

/// A safety requirement (SR-n) and the tests that verify it.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Requirement {
    pub id: String,
    pub text: String,
    pub verified_by: Vec<String>,
}

/// One hazard of the analysis.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Hazard {
    pub id: String,
    pub hazard: String,
    pub cause: String,
    pub harm: String,
    pub severity: u32,
    pub likelihood_before: u32,
    pub likelihood_after: u32,
    pub mitigations: Vec<Mitigation>,
    /// Tests and benches beyond the requirements' own that show it.
    #[serde(default)]
    pub verification: Vec<String>,
    pub residual: String,
}

/// Code that meets a requirement for a hazard.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Mitigation {
    /// `crate/path/file.rs` or `crate/path/file.rs::symbol`.
    pub code: String,
    pub requirement: String,
    pub what: String,
}

impl SafetyFile {
    /// Reads `text` as the safety file.
    pub fn parse(text: &str) -> Result<Self, String> {
        toml::from_str(text).map_err(|e| format!("{HAZARDS_TOML}: {e}"))
    }

    /// Reads the repository's safety file.
    pub fn load(repo: &Path) -> Result<Self, String> {
        let text = std::fs::read_to_string(repo.join(HAZARDS_TOML))
            .map_err(|e| format!("{HAZARDS_TOML}: {e}"))?;
        Self::parse(&text)
    }

    pub fn requirement(&self, id: &str) -> Option<&Requirement> {
        self.requirements.iter().find(|r| r.id == id)
    }

    /// Every test the file names, each once, in order.
    pub fn tests(&self) -> Vec<&str> {
        let mut all: Vec<&str> = Vec::new();
        let named = self
            .requirements
            .iter()
            .flat_map(|r| &r.verified_by)
            .chain(self.hazards.iter().flat_map(|h| &h.verification));
        for test in named {
            if !all.contains(&test.as_str()) {
                all.push(test);
            }
        }
        all
    }
}

/// Every way the file disagrees with the workspace at `repo`, one line
/// each; empty when it holds.
pub fn check(file: &SafetyFile, repo: &Path) -> Vec<String> {
    let mut problems = Vec::new();
    let scales = &file.scales;
    let on = |level: u32, scale: &[String]| (1..=scale.len() as u32).contains(&level);
    let mut ids: Vec<&str> = Vec::new();
    for r in &file.requirements {
        if ids.contains(&r.id.as_str()) {
            problems.push(format!("{}: defined twice", r.id));
        }
        ids.push(&r.id);
        if r.verified_by.is_empty() {
            problems.push(format!("{}: verified by no test", r.id));
        }
    }
    for h in &file.hazards {
        if ids.contains(&h.id.as_str()) {
            problems.push(format!("{}: defined twice", h.id));
        }
        ids.push(&h.id);
        for (what, level, scale) in [
            ("severity", h.severity, &scales.severity),
            ("likelihood_before", h.likelihood_before, &scales.likelihood),
            ("likelihood_after", h.likelihood_after, &scales.likelihood),
        ] {
            if !on(level, scale) {
                problems.push(format!("{}: {what} {level} is not on its scale", h.id));
            }
        }
        if h.likelihood_after > h.likelihood_before {
            problems.push(format!("{}: the mitigations raise the likelihood", h.id));
        }
        for m in &h.mitigations {
            if file.requirement(&m.requirement).is_none() {
                problems.push(format!(
                    "{}: requirement {} is not defined",
                    h.id, m.requirement
                ));
            }
            if let Resolution::Missing(why) = resolve_code(repo, &m.code) {
                problems.push(format!("{}: code `{}`: {why}", h.id, m.code));
            }
        }
    }
    for test in file.tests() {
        if let Resolution::Missing(why) = resolve_test(repo, test) {
            problems.push(format!("test `{test}`: {why}"));
        }
    }
    problems
}
