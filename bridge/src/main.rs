//! tendon-bridge: `--side device` on the device, `--side remote` on each
//! host that watches it (see the crate's documentation and docs/operating.md).

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

use bridge::{BridgeError, Context, Endpoints, device, remote, session};
use clap::{Parser, ValueEnum};
use iceoryx2::prelude::SignalHandlingMode;
use protocol::{IpcOptions, ServiceNames, create_node};

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum Side {
    /// Read the device's services, put them to Zenoh.
    Device,
    /// Take them from Zenoh, publish them on this host.
    Remote,
}

#[derive(Debug, Parser)]
#[command(
    name = "tendon-bridge",
    about = "The device's status and telemetry to other hosts over Zenoh (one direction; sensor and command never cross)"
)]
struct Cli {
    /// Which end this is.
    #[arg(long, value_enum)]
    side: Side,
    /// The device's instance name (its services are `{instance}/tendon/...`).
    #[arg(long, default_value = protocol::DEFAULT_INSTANCE)]
    instance: String,
    /// iceoryx2 root folder of this host's services (default: $TENDON_IOX2_ROOT, else iceoryx2's).
    #[arg(long)]
    iox2_root: Option<String>,
    /// iceoryx2 file prefix (default: $TENDON_IOX2_PREFIX, else iceoryx2's).
    #[arg(long)]
    iox2_prefix: Option<String>,
    /// Zenoh endpoint to listen on, e.g. tcp/0.0.0.0:7447 (repeatable).
    #[arg(long)]
    listen: Vec<String>,
    /// Zenoh endpoint of the other side, e.g. tcp/192.168.1.20:7447 (repeatable).
    #[arg(long)]
    connect: Vec<String>,
    /// Also find peers by UDP multicast scouting (off: only the endpoints given).
    #[arg(long)]
    multicast_scouting: bool,
    /// Print the counts every this many seconds (0: only at exit).
    #[arg(long, default_value_t = 60.0)]
    log_every_s: f64,
    /// Write the counts as JSON here at exit.
    #[arg(long)]
    json_summary: Option<PathBuf>,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(&cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("tendon-bridge: {e}");
            ExitCode::from(if e.is_bad_input() { 2 } else { 1 })
        }
    }
}

fn run(cli: &Cli) -> Result<(), BridgeError> {
    ServiceNames::new(&cli.instance).map_err(protocol::OpenError::Name)?;
    if !(cli.log_every_s.is_finite() && cli.log_every_s >= 0.0) {
        return Err(session::SessionError::Endpoint {
            endpoint: format!("--log-every-s {}", cli.log_every_s),
            reason: "must be a finite number of seconds, 0 or more".to_owned(),
        }
        .into());
    }
    let log_every = (cli.log_every_s > 0.0).then(|| Duration::from_secs_f64(cli.log_every_s));
    let mut ipc = IpcOptions::from_env();
    ipc.root_path = cli.iox2_root.clone().or(ipc.root_path);
    ipc.prefix = cli.iox2_prefix.clone().or(ipc.prefix);
    // SIGINT/SIGTERM set a flag the loops look at; iceoryx2 must not take them.
    ipc.signal_handling = SignalHandlingMode::Disabled;
    protocol::iceoryx2_config(&ipc)?;
    rt::signals::install(rt::signals::Handlers {
        export_on_sigusr1: false,
        restart_interrupted_calls: false,
    })
    .map_err(|e| BridgeError::Ipc(format!("signal handlers: {e}")))?;
    let endpoints = Endpoints {
        listen: cli.listen.clone(),
        connect: cli.connect.clone(),
        multicast_scouting: cli.multicast_scouting,
    };
    session::config(&endpoints)?;
    let node = create_node("tendon-bridge", &ipc)?;
    protocol::cleanup_dead_nodes(&node);
    let zenoh = session::open(&endpoints)?;
    eprintln!(
        "tendon-bridge {:?}: instance {}, listen {:?}, connect {:?}",
        cli.side, cli.instance, cli.listen, cli.connect
    );
    let cx = Context {
        node: &node,
        session: &zenoh,
        instance: &cli.instance,
        log_every,
    };
    let summary = match cli.side {
        Side::Device => device::run(&cx)?,
        Side::Remote => remote::run(&cx)?,
    };
    eprint!("{}", summary.lines());
    if let Some(path) = &cli.json_summary {
        let json = serde_json::to_string_pretty(&summary).unwrap_or_default();
        if let Err(e) = std::fs::write(path, json + "\n") {
            eprintln!("tendon-bridge: cannot write {}: {e}", path.display());
        }
    }
    Ok(())
}
