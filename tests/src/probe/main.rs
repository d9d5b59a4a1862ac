//! `tendon-probe`: a stranger on the services, for the access tests. It
//! opens one end of an instance's sensor or command service the way any
//! iceoryx2 program can, under whatever uid and node name it is given, and
//! prints one JSON line saying what it managed (`"ok"`, `"error"`), then,
//! for the publishing commands, one more when it stops.
//!
//!     tendon-probe open-sensor|open-command|publish-sensor|publish-command
//!         [--iox2-root DIR] [--prefix P] --instance X [--node-name N]
//!         [--hold-s S] [--answer] [--force-n F]
//!
//! `publish-command --answer` reads the sensor service and answers every
//! decision tick with a valid command of `--force-n`, as tendond would.
//! Exit code 0 if the port opened, 1 if it did not, 2 for a bad command line.

use clap::{Parser, ValueEnum};
use iceoryx2::prelude::*;
use protocol::{
    ActuatorCommand, IpcOptions, PROTOCOL_VERSION, SensorSample, ServiceNames, create_node,
    open_latest_publisher, open_latest_subscriber,
};
use rt::clock::monotonic_ns;
use std::time::{Duration, Instant};

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum Action {
    OpenSensor,
    OpenCommand,
    PublishSensor,
    PublishCommand,
}

/// Open the tendon services as a stranger
#[derive(Debug, Parser)]
#[command(name = "tendon-probe")]
struct Cli {
    action: Action,
    /// iceoryx2 root folder (else $TENDON_IOX2_ROOT, else iceoryx2's default).
    #[arg(long)]
    iox2_root: Option<String>,
    /// iceoryx2 file prefix (else $TENDON_IOX2_PREFIX).
    #[arg(long)]
    prefix: Option<String>,
    #[arg(long, default_value = protocol::DEFAULT_INSTANCE)]
    instance: String,
    /// The node name to declare.
    #[arg(long, default_value = "tendon-probe")]
    node_name: String,
    /// How long to keep a publisher open [s] (until SIGINT/SIGTERM at most).
    #[arg(long, default_value_t = 0.0)]
    hold_s: f64,
    /// publish-command: answer every decision tick seen on the sensor service.
    #[arg(long)]
    answer: bool,
    /// The force the answers command [N].
    #[arg(long, default_value_t = 100.0)]
    force_n: f64,
}

fn main() {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let code = if e.use_stderr() { 2 } else { 0 };
            let _ = e.print();
            std::process::exit(code);
        }
    };
    if !(cli.hold_s.is_finite() && cli.hold_s >= 0.0 && cli.force_n.is_finite()) {
        eprintln!("--hold-s must be finite and >= 0, --force-n finite");
        std::process::exit(2);
    }
    let code = match run(&cli) {
        Ok(()) => 0,
        Err(e) => {
            println!(
                "{}",
                serde_json::json!({ "ok": false, "uid": uid(), "error": e })
            );
            1
        }
    };
    std::process::exit(code);
}

fn uid() -> Option<u32> {
    protocol::peer::own_uid().ok()
}

fn options(cli: &Cli) -> IpcOptions {
    let mut o = IpcOptions::from_env();
    if cli.iox2_root.is_some() {
        o.root_path = cli.iox2_root.clone();
    }
    if cli.prefix.is_some() {
        o.prefix = cli.prefix.clone();
    }
    o
}

fn opened() {
    println!("{}", serde_json::json!({ "ok": true, "uid": uid() }));
}

fn run(cli: &Cli) -> Result<(), String> {
    let names = ServiceNames::new(&cli.instance).map_err(|e| e.to_string())?;
    let node = create_node(&cli.node_name, &options(cli)).map_err(|e| e.to_string())?;
    let e = |e: protocol::OpenError| e.to_string();
    match cli.action {
        Action::OpenSensor => {
            open_latest_subscriber::<SensorSample>(&node, &names.sensor).map_err(e)?;
            opened();
        }
        Action::OpenCommand => {
            open_latest_subscriber::<ActuatorCommand>(&node, &names.command).map_err(e)?;
            opened();
        }
        Action::PublishSensor => {
            let _p = open_latest_publisher::<SensorSample>(&node, &names.sensor).map_err(e)?;
            opened();
            hold(&node, cli.hold_s, || {});
        }
        Action::PublishCommand => {
            let p = open_latest_publisher::<ActuatorCommand>(&node, &names.command).map_err(e)?;
            let sensor = if cli.answer {
                Some(open_latest_subscriber::<SensorSample>(&node, &names.sensor).map_err(e)?)
            } else {
                None
            };
            opened();
            let mut published = 0u64;
            hold(&node, cli.hold_s, || {
                let Some(s) = sensor.as_ref().and_then(|s| s.take_newest().ok().flatten()) else {
                    return;
                };
                if s.is_decision_tick() && p.publish(answer(&s, cli.force_n)).is_ok() {
                    published += 1;
                }
            });
            println!(
                "{}",
                serde_json::json!({ "ok": true, "commands_published": published })
            );
        }
    }
    Ok(())
}

/// A command that passes every check of the device's validation.
fn answer(s: &SensorSample, force_n: f64) -> ActuatorCommand {
    let now = monotonic_ns();
    ActuatorCommand {
        version: PROTOCOL_VERSION,
        status: protocol::CommandMode::Assisting.into(),
        answers_sequence: s.sequence,
        plant_session: s.plant_session,
        tick: s.tick,
        sample_publish_mono_ns: s.publish_mono_ns,
        received_mono_ns: now,
        publish_mono_ns: now,
        actuator_force_n: force_n,
        ..Default::default()
    }
}

/// Calls `each` every millisecond for `hold_s`, or until a signal.
fn hold(node: &Node<ipc::Service>, hold_s: f64, mut each: impl FnMut()) {
    let until = Instant::now() + Duration::from_secs_f64(hold_s);
    while Instant::now() < until {
        each();
        if node.wait(Duration::from_millis(1)).is_err() {
            break;
        }
    }
}
