//! `tendon-replay --trace FILE [--trace FILE2 …] --out COMMANDS.csv`: a recorded session
//! replayed through tendond as a device driver would (through the device
//! link), writing what tendond commanded at every decision tick. Open loop:
//! the recorded person does not react to the commands.

#![deny(unsafe_code)]

mod daemon;
mod session;

use clap::Parser;
use device::{DeviceLink, LinkConfig};
use protocol::IpcOptions;
use session::Pacing;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::{Duration, Instant};
use tendon_replay::recording;

/// A bad recording or command line.
const EXIT_INPUT: u8 = 2;
/// How long to wait for a controller to appear on the instance.
const WAIT_CONTROLLER: Duration = Duration::from_secs(20);

/// Replay a recorded session through tendond and write what it commanded
#[derive(Debug, Parser)]
#[command(name = "tendon-replay", version)]
struct Cli {
    /// The recording: CSV (docs/drivers.md gives the columns; `plant-sim simulate --trace` writes one), an MCAP session of `tendon-record`, an OpenSim Storage file (.sto, .mot), or a C3D file (.c3d). Several are joined on time (docs/recordings.md).
    #[arg(long, value_name = "FILE", required = true)]
    trace: Vec<PathBuf>,
    /// Read FIELD from the file's column NAME (repeatable): t_s, measured_excitation, activation, tendon_force_n, mtu_length_m, mtu_velocity_mps, applied_actuator_force_n, commanded_actuator_force_n.
    #[arg(long, value_name = "FIELD=NAME")]
    column: Vec<String>,
    /// Make the measured excitation from this raw EMG channel (a C3D analog label; another file's column is read in mV) with the device's envelope chain, DEVICE.md's defaults; needs --mvc-mv.
    #[arg(long, value_name = "NAME")]
    emg_column: Option<String>,
    /// The subject's MVC envelope [mV] that normalises --emg-column.
    #[arg(long, value_name = "V", allow_negative_numbers = true)]
    mvc_mv: Option<f64>,
    /// Where to write one line per decision tick.
    #[arg(long, value_name = "COMMANDS.csv")]
    out: PathBuf,
    /// lockstep: every decision tick waits for its command (as fast as tendond answers); realtime: one sample per millisecond.
    #[arg(long, value_enum, default_value_t = Pacing::Lockstep)]
    pacing: Pacing,
    /// A running tendond's instance; without it the replay starts its own tendond.
    #[arg(long, value_name = "NAME")]
    instance: Option<String>,
    /// Where the started tendond's log goes (default: discarded).
    #[arg(long, value_name = "FILE")]
    tendond_log: Option<PathBuf>,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(&cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err((code, message)) => {
            eprintln!("tendon-replay: {message}");
            ExitCode::from(code)
        }
    }
}

/// The device link at the protocol's rates, with the deployed actuator limits
/// (the reference limits, tendond's default: `CommandLimits::default()`).
fn link_config() -> LinkConfig {
    LinkConfig::default()
}

fn run(cli: &Cli) -> Result<(), (u8, String)> {
    let input = |m: String| (EXIT_INPUT, m);
    let paths: Vec<&std::path::Path> = cli.trace.iter().map(PathBuf::as_path).collect();
    let emg = ::recording::EmgColumn::from_options(cli.emg_column.as_deref(), cli.mvc_mv)
        .map_err(input)?;
    let trace =
        recording::read(&paths, &cli.column, emg.as_ref()).map_err(|e| input(e.to_string()))?;
    if let Some(session) = &trace.session {
        eprintln!("tendon-replay: {}", session.describe());
    }
    let rows = trace.rows;
    if let Some(name) = &cli.instance {
        protocol::validate_instance(name).map_err(|e| input(format!("--instance: {e}")))?;
    }
    let instance = cli
        .instance
        .clone()
        .unwrap_or_else(|| format!("replay-{}", std::process::id()));
    let _daemon = match cli.instance {
        Some(_) => None,
        None => Some(
            daemon::Daemon::start(&instance, cli.tendond_log.as_deref())
                .map_err(|e| (1, e.to_string()))?,
        ),
    };
    let mut link = DeviceLink::open(
        "tendon-replay",
        &instance,
        &IpcOptions::from_env(),
        link_config(),
    )
    .map_err(|e| (1, format!("instance `{instance}`: {e}")))?;
    let give_up = Instant::now() + WAIT_CONTROLLER;
    while !link.controller_present() {
        if Instant::now() >= give_up {
            return Err((
                1,
                format!("no tendond on instance `{instance}` after {WAIT_CONTROLLER:?}"),
            ));
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let replayed = session::replay(&mut link, &rows, cli.pacing);
    let file =
        std::fs::File::create(&cli.out).map_err(|e| (1, format!("{}: {e}", cli.out.display())))?;
    session::write_commands(&mut std::io::BufWriter::new(file), &replayed.ticks)
        .map_err(|e| (1, format!("{}: {e}", cli.out.display())))?;
    let answered = replayed
        .ticks
        .iter()
        .filter(|t| t.command.is_some())
        .count();
    let c = link.counters();
    eprintln!(
        "tendon-replay: {} samples, {} decision ticks, {} answered in time, {} misses, {} commands refused",
        replayed.samples,
        replayed.ticks.len(),
        answered,
        c.misses,
        c.commands_refused
    );
    Ok(())
}
