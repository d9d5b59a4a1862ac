//! tendon-soak: plant-sim and tendond in realtime for a while, with faults
//! injected at seeded random times (kill -9 and restart of either process,
//! SIGSTOP/SIGCONT stalls of either, bad samples, a bad configuration on
//! restart), the invariants judged all along, one JSON report at the end.
//! Exit 0 when no invariant was violated, 1 otherwise, 2 on bad usage.

mod judge;
mod plan;
mod rss;
mod run;

use std::process::ExitCode;

use clap::Parser;

/// Soak plant-sim and tendond under injected faults and judge the safety invariants.
#[derive(Debug, Parser)]
#[command(name = "tendon-soak")]
struct Cli {
    /// How long to run [s].
    #[arg(long, default_value_t = 120.0, value_name = "S")]
    duration_s: f64,
    /// Seed of the fault schedule (the same seed, the same faults).
    #[arg(long, default_value_t = 1, value_name = "N")]
    seed: u64,
    /// Print the report as one JSON object (else a short text).
    #[arg(long)]
    json: bool,
    /// Folder for the configurations, summaries and logs of the run (default: a temporary one, removed).
    #[arg(long, value_name = "DIR")]
    out: Option<std::path::PathBuf>,
    /// Let tendond use SCHED_FIFO, mlockall and its pinned core (off: the machine is shared).
    #[arg(long)]
    realtime: bool,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    if !(cli.duration_s.is_finite() && (5.0..=86_400.0).contains(&cli.duration_s)) {
        eprintln!("tendon-soak: --duration-s must be between 5 and 86400");
        return ExitCode::from(2);
    }
    let settings = run::Settings {
        duration_s: cli.duration_s,
        seed: cli.seed,
        out: cli.out,
        realtime: cli.realtime,
    };
    let report = match run::soak(&settings) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("tendon-soak: {e}");
            return ExitCode::from(2);
        }
    };
    if cli.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&report).unwrap_or_default()
        );
    } else {
        println!("{}", report.text());
    }
    if report.invariant_violations.is_empty() {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    }
}
