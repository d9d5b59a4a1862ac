//! The `plant-sim` command line: one file per command, errors mapped to exit
//! code 2 with a one-line message, never a panic on outside input.

mod parallel;
mod person;
mod plant;
mod reproduce;
mod simulate;
mod sweep;
mod validate;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

pub use person::{PersonArgs, SourceArgs};
pub use plant::PlantArgs;

#[derive(Debug, Parser)]
#[command(
    name = "plant-sim",
    version,
    about = "The hopping person in an ankle exoskeleton: offline simulations, sweeps and model validation",
    long_about = None
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

/// The commands; the real-time plant process (`run`) joins this list.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Run one hopping condition from the plant's static equilibrium and report every hop's peak tendon force.
    Simulate(simulate::SimulateArgs),
    /// Run the paper's grid of unassisted conditions on all cores; write a CSV and the max-peak heat map.
    Sweep(sweep::SweepArgs),
    /// Compare the linearised force-velocity model with nonlinear ones and show why damping is needed.
    ValidateModel(validate::ValidateArgs),
    /// Run the paper's whole validation protocol (all controllers, excitation and weight beliefs); write CSVs, report.md and figures.
    Reproduce(reproduce::ReproduceArgs),
    /// The plant as a process: publish samples over iceoryx2, hold tendond's commands, keep every decision tick's deadline, report latencies.
    Run(Box<crate::run::RunArgs>),
}

/// Everything a command can fail with; all are the caller's to fix.
#[derive(Debug, thiserror::Error)]
pub enum CliError {
    #[error(transparent)]
    Params(#[from] model::ParamError),
    #[error("{option}: {source}")]
    Override {
        option: &'static str,
        source: model::ParamError,
    },
    #[error(transparent)]
    Condition(#[from] crate::simulate::ConditionError),
    #[error("{path}: {source}")]
    Io {
        path: String,
        source: std::io::Error,
    },
    #[error(transparent)]
    Plot(#[from] crate::plot::PlotError),
    #[error(transparent)]
    Run(#[from] Box<crate::run::RunError>),
    #[error("--{option} = {value}: {rule}")]
    Argument {
        option: &'static str,
        value: String,
        rule: &'static str,
    },
}

impl CliError {
    /// A closed loop that could not start; `rule` says whose controller
    /// configuration was refused.
    pub(crate) fn closed_loop(
        rule: &'static str,
    ) -> impl Fn(crate::closed_loop::ClosedLoopError) -> CliError {
        move |e| match e {
            crate::closed_loop::ClosedLoopError::Condition(c) => CliError::Condition(c),
            crate::closed_loop::ClosedLoopError::Controller(c) => CliError::Argument {
                option: "controller",
                value: c.to_string(),
                rule,
            },
        }
    }

    pub(crate) fn io(path: &std::path::Path) -> impl FnOnce(std::io::Error) -> CliError + '_ {
        move |source| CliError::Io {
            path: path.display().to_string(),
            source,
        }
    }
}

/// Runs a parsed command line.
pub fn run(cli: Cli) -> Result<(), CliError> {
    match cli.command {
        Command::Simulate(args) => simulate::run(&args),
        Command::Sweep(args) => sweep::run(&args),
        Command::ValidateModel(args) => validate::run(&args),
        Command::Reproduce(args) => reproduce::run(&args),
        Command::Run(args) => crate::run::run(&args).map_err(|e| CliError::Run(Box::new(e))),
    }
}

/// The binary's entry point: parse, run, report. Exit code 2 on any error,
/// as clap does for a malformed command line.
pub fn main() -> ExitCode {
    match run(Cli::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("plant-sim: error: {e}");
            ExitCode::from(2)
        }
    }
}
