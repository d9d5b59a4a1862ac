//! `tendon-safety-matrix`: the traceability of safety/hazards.toml as
//! markdown. With `--test-log FILE` (repeatable: cargo's and pytest's
//! output of this run) it prints the matrix hazard → requirement → code →
//! tests → result, which CI writes into its output; with `--doc`, the
//! tables docs/safety.md holds. It checks the file first and exits 1 on
//! any disagreement with the workspace.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Parser;
use integration_tests::safety::{SafetyFile, check, doc_tables, matrix, outcomes_from_logs};

#[derive(Debug, Parser)]
#[command(name = "tendon-safety-matrix", version)]
struct Cli {
    /// A log of this run's tests (cargo test, pytest -rA); repeatable.
    #[arg(long, value_name = "FILE")]
    test_log: Vec<PathBuf>,
    /// Print docs/safety.md's generated tables instead of the matrix.
    #[arg(long)]
    doc: bool,
    /// The repository (default: the one this binary was built from).
    #[arg(long, value_name = "DIR")]
    repo: Option<PathBuf>,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let repo = cli
        .repo
        .unwrap_or_else(|| PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/..")));
    let file = match SafetyFile::load(&repo) {
        Ok(file) => file,
        Err(e) => {
            eprintln!("tendon-safety-matrix: {e}");
            return ExitCode::from(2);
        }
    };
    let problems = check(&file, &repo);
    if !problems.is_empty() {
        for p in &problems {
            eprintln!("tendon-safety-matrix: {p}");
        }
        return ExitCode::from(1);
    }
    if cli.doc {
        print!("{}", doc_tables(&file));
        return ExitCode::SUCCESS;
    }
    let mut logs = Vec::new();
    for path in &cli.test_log {
        match std::fs::read(path) {
            Ok(bytes) => logs.push(String::from_utf8_lossy(&bytes).into_owned()),
            Err(e) => {
                eprintln!("tendon-safety-matrix: {}: {e}", path.display());
                return ExitCode::from(2);
            }
        }
    }
    print!("{}", matrix(&file, &outcomes_from_logs(&logs)));
    ExitCode::SUCCESS
}
