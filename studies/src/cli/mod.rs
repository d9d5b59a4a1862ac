//! The `tendon-study` command line: one file per command, errors mapped to
//! exit code 2 with a one-line message, never a panic on outside input.

mod parallel;
mod reproduce;
mod session_plot;
mod sweep;
mod validate;

use clap::{Parser, Subcommand};
use plant_sim::cli::PlantArgs;
use std::process::ExitCode;

/// Studies of the hopping person in an ankle exoskeleton: the unassisted
/// sweep, the model validation, the paper's reproduction and subject
/// calibration
#[derive(Debug, Parser)]
#[command(name = "tendon-study", version)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Run the paper's grid of unassisted conditions on all cores; write a CSV and the max-peak heat map.
    Sweep(sweep::SweepArgs),
    /// Compare the linearised force-velocity model with nonlinear ones and show why damping is needed.
    ValidateModel(validate::ValidateArgs),
    /// Run the paper's whole validation protocol (all controllers, excitation and weight beliefs); write CSVs, report.md and figures.
    Reproduce(reproduce::ReproduceArgs),
    /// Fit a subject's body mass, lever ratio, F0, tendon slack length and tendon stiffness to a recorded session; report confidence intervals and write a parameter file (exit 3 when a fit does not converge).
    Calibrate(calibration::CalibrateArgs),
    /// Draw the figure of a recorded session (any file the recording reader reads): tendon force and threshold, commanded and applied actuator force, measured and predicted excitation, mode, misses.
    Plot(session_plot::PlotArgs),
}

/// Everything a study can fail with: what the plant's commands fail with
/// (parameters, conditions, files, arguments), and a figure not drawn.
#[derive(Debug, thiserror::Error)]
pub enum CliError {
    #[error(transparent)]
    Plant(#[from] plant_sim::cli::CliError),
    #[error(transparent)]
    Plot(#[from] crate::plot::PlotError),
    #[error(transparent)]
    Calibrate(#[from] calibration::CommandError),
    #[error(transparent)]
    Recording(#[from] recording::TraceError),
}

impl From<plant_sim::simulate::ConditionError> for CliError {
    fn from(e: plant_sim::simulate::ConditionError) -> Self {
        CliError::Plant(e.into())
    }
}

impl From<plant_sim::cli::PlantError> for CliError {
    fn from(e: plant_sim::cli::PlantError) -> Self {
        CliError::Plant(e.into())
    }
}

impl CliError {
    /// A refused argument: `--option = value: rule`.
    pub(crate) fn argument(option: &'static str, value: String, rule: &'static str) -> Self {
        CliError::Plant(plant_sim::cli::CliError::Argument {
            option,
            value,
            rule,
        })
    }

    pub(crate) fn io(path: &std::path::Path) -> impl FnOnce(std::io::Error) -> CliError + '_ {
        move |source| CliError::Plant(plant_sim::cli::CliError::io(path)(source))
    }

    pub(crate) fn closed_loop(
        rule: &'static str,
    ) -> impl Fn(plant_sim::closed_loop::ClosedLoopError) -> CliError {
        let plant = plant_sim::cli::CliError::closed_loop(rule);
        move |e| CliError::Plant(plant(e))
    }
}

/// Runs a parsed command line.
pub fn run(cli: Cli) -> Result<(), CliError> {
    match cli.command {
        Command::Sweep(args) => sweep::run(&args),
        Command::ValidateModel(args) => validate::run(&args),
        Command::Reproduce(args) => reproduce::run(&args),
        Command::Calibrate(args) => Ok(calibration::command::run(&args)?),
        Command::Plot(args) => session_plot::run(&args),
    }
}

/// The binary's entry point: parse, run, report. Exit code 2 on any error,
/// as clap does for a malformed command line; 3 for a calibration that did
/// not converge.
pub fn main() -> ExitCode {
    match run(Cli::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("tendon-study: error: {e}");
            ExitCode::from(match &e {
                CliError::Plant(p) => p.exit_code(),
                CliError::Calibrate(c) => c.exit_code(),
                CliError::Plot(_) | CliError::Recording(_) => 2,
            })
        }
    }
}
