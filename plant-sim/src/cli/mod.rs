//! The `plant-sim` command line: one file per command, errors mapped to exit
//! code 2 with a one-line message, never a panic on outside input.

pub mod belief;
pub mod device;
pub mod person;
pub mod plant;
mod simulate;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

pub use device::DeviceArgs;
pub use person::{PersonArgs, SourceArgs};
pub use plant::{PlantArgs, PlantError};

/// The hopping person in an ankle exoskeleton: the plant process and the
/// one-condition offline simulation
#[derive(Debug, Parser)]
#[command(name = "plant-sim", version)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

/// The commands; the real-time plant process (`run`) joins this list.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Run one hopping condition from the plant's static equilibrium and report every hop's peak tendon force.
    Simulate(Box<simulate::SimulateArgs>),
    /// Moved to `tendon-study sweep`.
    #[command(hide = true, disable_help_flag = true)]
    Sweep(Moved),
    /// Moved to `tendon-study validate-model`.
    #[command(hide = true, disable_help_flag = true)]
    ValidateModel(Moved),
    /// Moved to `tendon-study reproduce`.
    #[command(hide = true, disable_help_flag = true)]
    Reproduce(Moved),
    /// The plant as a process: publish samples over iceoryx2, hold tendond's commands, keep every decision tick's deadline, report latencies.
    Run(Box<crate::run::RunArgs>),
    /// Fit a subject's body mass, lever ratio, F0, tendon slack length and tendon stiffness to a recorded session; report confidence intervals and write a parameter file (exit 3 when a fit does not converge). The same as `tendon-study calibrate`, its home.
    Calibrate(calibration::CalibrateArgs),
}

/// The arguments of a command that moved to `tendon-study`, taken as they
/// come so that the one line naming the new command is all a user sees.
#[derive(Debug, Clone, clap::Args)]
pub struct Moved {
    #[arg(trailing_var_arg = true, allow_hyphen_values = true, hide = true)]
    pub args: Vec<String>,
}

/// Everything a command can fail with; all are the caller's to fix.
#[derive(Debug, thiserror::Error)]
pub enum CliError {
    #[error(transparent)]
    Params(#[from] model::ParamError),
    #[error(transparent)]
    Plant(#[from] PlantError),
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
    Run(#[from] Box<crate::run::RunError>),
    #[error(transparent)]
    Calibrate(#[from] calibration::CommandError),
    #[error(
        "`plant-sim {command}` is now `tendon-study {command}` (cargo build --release -p studies)"
    )]
    Moved { command: &'static str },
    #[error("--{option} = {value}: {rule}")]
    Argument {
        option: &'static str,
        value: String,
        rule: &'static str,
    },
}

impl CliError {
    /// 3 for a calibration that did not converge, 2 for every other error
    /// (bad input or configuration, as clap's own).
    pub fn exit_code(&self) -> u8 {
        match self {
            CliError::Calibrate(e) => e.exit_code(),
            _ => 2,
        }
    }

    /// A closed loop that could not start; `rule` says whose controller
    /// configuration was refused.
    pub fn closed_loop(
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

    /// A file or folder that could not be read or written.
    pub fn io(path: &std::path::Path) -> impl FnOnce(std::io::Error) -> CliError + '_ {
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
        Command::Sweep(_) => Err(CliError::Moved { command: "sweep" }),
        Command::ValidateModel(_) => Err(CliError::Moved {
            command: "validate-model",
        }),
        Command::Reproduce(_) => Err(CliError::Moved {
            command: "reproduce",
        }),
        Command::Calibrate(args) => Ok(calibration::command::run(&args)?),
        Command::Run(args) => crate::run::run(&args).map_err(|e| CliError::Run(Box::new(e))),
    }
}

/// The binary's entry point: parse, run, report. Exit code 2 on any error,
/// as clap does for a malformed command line; 3 for a calibration that did
/// not converge.
pub fn main() -> ExitCode {
    match run(Cli::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("plant-sim: error: {e}");
            ExitCode::from(e.exit_code())
        }
    }
}
