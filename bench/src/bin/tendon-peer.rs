//! tendon-peer: this project's NMPC and CasADi + IPOPT on the same recorded
//! problems. `export` records and times ours, `bench/peer/ipopt_nmpc.py`
//! solves them with IPOPT, `report` scores and tabulates both.
//! `bench/peer/run.sh` runs all three.

use bench::peer::capture::{CapturePlan, capture};
use bench::peer::problem::{OurResults, PeerResults, ProblemSet};
use bench::peer::report::{csv, headline, per_state, rows, summary};
use bench::timed::load_average;
use clap::{Parser, Subcommand};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

#[derive(Debug, Parser)]
#[command(
    name = "tendon-peer",
    about = "Our NMPC against CasADi + IPOPT on recorded problems"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Run closed loops, record every triggered NMPC problem, time our NMPC on each.
    Export {
        /// Folder for instances.json and ours.json.
        #[arg(long, default_value = "out/peer")]
        out: PathBuf,
        /// Excitation amplitudes A of the loops.
        #[arg(long, value_delimiter = ',', default_value = "0.8,1.0")]
        amplitudes: Vec<f64>,
        /// Hop periods T [s] of the loops.
        #[arg(long, value_delimiter = ',', default_value = "0.5,0.75,1.0")]
        periods: Vec<f64>,
        /// Hops per loop.
        #[arg(long, default_value_t = 3)]
        hops: usize,
        /// Timed replays of every loop; each instance's time is the median over them.
        #[arg(long, default_value_t = 15)]
        replays: usize,
    },
    /// Score both solvers' controls with the same cost and write the tables.
    Report {
        /// Folder with instances.json, ours.json and ipopt.json.
        #[arg(long, default_value = "out/peer")]
        dir: PathBuf,
        /// Markdown report.
        #[arg(long, default_value = "bench/peer/results.md")]
        md: PathBuf,
        /// CSV of every state.
        #[arg(long, default_value = "bench/peer/results.csv")]
        csv: PathBuf,
    },
}

fn read<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    serde_json::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))
}

fn write(path: &Path, text: &str) -> Result<(), String> {
    if let Some(parent) = path.parent() {
        std::fs::create_dir_all(parent).map_err(|e| format!("{}: {e}", parent.display()))?;
    }
    std::fs::write(path, text).map_err(|e| format!("{}: {e}", path.display()))
}

fn machine() -> String {
    let m = testkit::Machine::read();
    format!(
        "{} logical CPUs ({}), Linux {}",
        m.logical_cpus,
        m.cpu_model.unwrap_or_default(),
        m.kernel.unwrap_or_default()
    )
}

fn export(out: &Path, plan: &CapturePlan) -> Result<(), String> {
    if plan.replays == 0 {
        return Err("--replays must be at least 1".into());
    }
    let (set, ours) = capture(plan);
    if set.instances.is_empty() {
        return Err("no triggered problem was recorded".into());
    }
    if ours.nondeterministic_replays > 0 {
        return Err(format!(
            "{} replays did not reproduce the recorded solves: the times would not belong to the same problems",
            ours.nondeterministic_replays
        ));
    }
    write(&out.join("instances.json"), &to_json(&set))?;
    write(&out.join("ours.json"), &to_json(&ours))?;
    println!(
        "recorded {} problems (replica mismatches {}, nondeterministic replays {}, solver failures {} with 1 QP, {} with 2) into {}",
        set.instances.len(),
        ours.replica_mismatches,
        ours.nondeterministic_replays,
        ours.solver_failures_qp1,
        ours.solver_failures_qp2,
        out.display()
    );
    Ok(())
}

fn to_json<T: serde::Serialize>(value: &T) -> String {
    serde_json::to_string(value).expect("plain data serialises")
}

fn report(dir: &Path, md: &Path, csv_path: &Path) -> Result<(), String> {
    let set: ProblemSet = read(&dir.join("instances.json"))?;
    let ours: OurResults = read(&dir.join("ours.json"))?;
    let peer: PeerResults = read(&dir.join("ipopt.json"))?;
    let rows = rows(&set, &ours, &peer).map_err(|e| e.to_string())?;
    let summary = summary(&rows);
    let failures = |name: &str| {
        peer.runs
            .get(name)
            .map_or(0, |r| r.iter().filter(|s| !s.success).count())
    };
    let mut text = String::new();
    text.push_str("# Our NMPC against CasADi + IPOPT, side by side\n\n");
    text.push_str(
        "Produced by `bench/peer/run.sh` (see `bench/peer/README.md`); do not edit by hand.\n\n",
    );
    text.push_str(&format!(
        "- Machine: {}. Load average while timing ours: {}; while timing IPOPT: {}; at report: {}.\n",
        machine(),
        ours.load_average,
        peer.load_average,
        load_average()
    ));
    text.push_str(&format!(
        "- Peer: CasADi {} (IPOPT + MUMPS from the wheel), Python {}, options `{}`; its symbolic model matches ours to a relative {:.1e} at every checked point.\n",
        peer.casadi_version, peer.python_version, peer.options, peer.model_check_max_rel_error
    ));
    text.push_str(&format!(
        "- Ours: `Nmpc::solve` (real-time iteration, QP solver `{}`), median of {} replays of the same closed loop, each with the warm start it had there. Replica mismatches with `Controller::update`: {}; nondeterministic replays: {}; our solver failures: {} (1 QP), {} (2 QPs); IPOPT failures: {} (own guess), {} (our guess).\n",
        control::ControllerConfig::default().nmpc.qp_solver.as_str(),
        ours.qp1.first().map_or(0, |s| s.replays),
        ours.replica_mismatches,
        ours.nondeterministic_replays,
        ours.solver_failures_qp1,
        ours.solver_failures_qp2,
        failures("ipopt"),
        failures("ipopt_ws")
    ));
    text.push_str("- Cost: eq. (8) of both control sequences on the same fine RK4 rollout of the nonlinear model (0.25 ms); gap = (ours − IPOPT) / IPOPT with IPOPT's better run as reference. Ratio = IPOPT's own `t_wall_total` / our solve time (the Python call adds more; both are in the CSV). Excess = the largest tendon force above 3000 N on the rollout.\n\n");
    text.push_str("## Summary\n\n");
    text.push_str(&summary);
    text.push_str("\n## Per state\n\n");
    text.push_str(&per_state(&rows));
    write(md, &text)?;
    write(csv_path, &csv(&rows))?;
    print!("{summary}");
    println!("\nHeadline (every state is in {}):", md.display());
    print!("{}", headline(&rows));
    println!("wrote {} and {}", md.display(), csv_path.display());
    Ok(())
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Export {
            out,
            amplitudes,
            periods,
            hops,
            replays,
        } => export(
            &out,
            &CapturePlan {
                amplitudes,
                periods_s: periods,
                hops,
                replays,
            },
        ),
        Command::Report { dir, md, csv } => report(&dir, &md, &csv),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("tendon-peer: {e}");
            ExitCode::FAILURE
        }
    }
}
