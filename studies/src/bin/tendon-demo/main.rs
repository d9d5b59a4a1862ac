//! `tendon-demo`: the whole system in one command.
//!
//! Starts `tendond` pinned to core 1 and `plant-sim run --pacing realtime`
//! pinned to core 0 as two processes talking over iceoryx2, hops a condition
//! above the 3000 N threshold, stops both cleanly, runs the same condition
//! unassisted in-process for comparison, and reports per-hop peaks with and
//! without assistance, deadline misses (service / host stall), the latency
//! of every stage, a PNG of the run and the .hgrm files.
//!
//! `cargo build --release -p plant-sim -p service -p studies` builds the
//! three binaries into target/release/; the demo finds its siblings next to
//! its own executable.

mod report;

use clap::Parser;
use plant_sim::cli::{DeviceArgs, PersonArgs, SourceArgs};
use plant_sim::run::RunSummary as PlantRunSummary;
use plant_sim::simulate::{Condition, RunSummary, Simulation, Timing};
use std::fs::File;
use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode, ExitStatus};
use std::time::Duration;
use testkit::IpcSandbox;
use testkit::{Supervised, sibling_binary};

/// Run tendond and the simulated hopping person as two real-time processes,
/// and report
#[derive(Debug, Parser)]
#[command(name = "tendon-demo", version)]
struct Args {
    /// Seconds of hopping.
    #[arg(long, default_value_t = 10.0, allow_negative_numbers = true)]
    duration_s: f64,
    /// Excitation amplitude A in [0, 1].
    #[arg(long, default_value_t = 1.0, allow_negative_numbers = true)]
    amplitude: f64,
    /// Hop period T [s].
    #[arg(long, default_value_t = 0.4, allow_negative_numbers = true)]
    period: f64,
    /// Folder for the PNG, the trace, the summaries, the logs and the .hgrm files.
    #[arg(long, default_value = "out/tendon-demo")]
    out: PathBuf,
    /// Print one JSON object on stdout instead of the report.
    #[arg(long)]
    json: bool,
    /// Core of the plant process.
    #[arg(long, default_value_t = 0)]
    plant_cpu: usize,
    /// Core of tendond's control thread.
    #[arg(long, default_value_t = 1)]
    tendond_cpu: usize,
    /// Neither SCHED_FIFO nor mlockall for either process.
    #[arg(long)]
    no_realtime: bool,
    #[command(flatten)]
    person: PersonArgs,
    /// The simulated device's actuator and EMG channel, passed on to plant-sim.
    #[command(flatten)]
    device: DeviceArgs,
    #[command(flatten)]
    sources: SourceArgs,
    /// tendond's QP solver: riccati (structured, Clarabel as its fallback) or clarabel.
    #[arg(long, value_name = "SOLVER", default_value = "riccati")]
    qp_solver: control::QpSolver,
}

#[derive(Debug, thiserror::Error)]
enum DemoError {
    #[error("{0} not found next to {1}: build all three with `cargo build --release`")]
    Missing(&'static str, String),
    #[error("--{0}: {1}")]
    Argument(&'static str, String),
    #[error("{path}: {source}")]
    Io {
        path: String,
        source: std::io::Error,
    },
    #[error("{0}")]
    Failed(String),
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> DemoError + '_ {
    move |source| DemoError::Io {
        path: path.display().to_string(),
        source,
    }
}

fn main() -> ExitCode {
    let args = Args::parse();
    match run(&args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e @ (DemoError::Argument(..) | DemoError::Missing(..))) => {
            eprintln!("tendon-demo: {e}");
            ExitCode::from(2)
        }
        Err(e) => {
            eprintln!("tendon-demo: {e}");
            ExitCode::FAILURE
        }
    }
}

fn binary(name: &'static str) -> Result<PathBuf, DemoError> {
    sibling_binary(name).ok_or_else(|| {
        let here = std::env::current_exe()
            .map(|p| p.display().to_string())
            .unwrap_or_default();
        DemoError::Missing(name, here)
    })
}

fn run(args: &Args) -> Result<(), DemoError> {
    let condition = condition_of(args)?;
    let (plant_bin, tendond_bin) = (binary("plant-sim")?, binary("tendond")?);
    std::fs::create_dir_all(&args.out).map_err(io(&args.out))?;
    let out = |name: &str| args.out.join(name);
    let hgrm_dir = out("hgrm");
    let instance = format!("demo-{}", std::process::id());
    let sandbox = IpcSandbox::new("demo");

    // The controller first; the plant waits until it is there.
    let mut tendond_cmd = tendond_command(args, &tendond_bin, &instance, &hgrm_dir)?;
    sandbox.apply(&mut tendond_cmd);
    let mut tendond = Supervised::spawn("tendond", &mut tendond_cmd).map_err(io(&tendond_bin))?;
    let mut plant_cmd = plant_command(args, &plant_bin, &instance, &hgrm_dir)?;
    sandbox.apply(&mut plant_cmd);
    let mut plant = Supervised::spawn("plant-sim", &mut plant_cmd).map_err(io(&plant_bin))?;
    if !args.json {
        eprintln!(
            "tendon-demo: tendond (core {}) and plant-sim (core {}) on instance {instance}, {} s of hopping at A = {}, T = {} s ...",
            args.tendond_cpu, args.plant_cpu, args.duration_s, args.amplitude, args.period
        );
    }

    // Meanwhile, the same condition without assistance (offline, in-process).
    let (unassisted, unassisted_trace) = run_unassisted(args, condition)?;

    let plant_status = plant.wait_timeout(Duration::from_secs_f64(args.duration_s + 60.0));
    if plant_status.is_none() {
        plant.stop(Duration::from_secs(5));
    }
    let tendond_status = tendond.stop(Duration::from_secs(5));
    drop((plant, tendond));
    sandbox.clean();
    check_exits(args, plant_status, tendond_status)?;
    report_run(args, &unassisted, &unassisted_trace, hgrm_dir)
}

/// The condition of the arguments, with every hop that can begin within
/// the duration (the shortest is half the period).
fn condition_of(args: &Args) -> Result<Condition, DemoError> {
    if !(args.duration_s.is_finite() && args.duration_s > 0.0 && args.duration_s <= 600.0) {
        return Err(DemoError::Argument(
            "duration-s",
            "must be in (0, 600] s".into(),
        ));
    }
    // The device options are checked here, before any process starts.
    args.device
        .actuator()
        .map_err(|e| DemoError::Argument("actuator", e.to_string()))?;
    args.device
        .emg()
        .map_err(|e| DemoError::Argument("emg", e.to_string()))?;
    let variation = args.person.variation();
    let hopping_s = (args.duration_s - variation.start_s).max(0.0);
    let condition = Condition::new(
        args.amplitude,
        args.period,
        (hopping_s / variation.shortest_period_s(args.period) - 1e-9)
            .ceil()
            .clamp(1.0, 10_000.0) as usize,
    )
    .with_variation(variation);
    condition
        .validate()
        .map_err(|e| DemoError::Argument("amplitude/--period", e.to_string()))?;
    Ok(condition)
}

/// The device's actuator as tendond's `[controller.actuator]`, so that the
/// controller is informed as `plant-sim simulate`'s is by default; none for
/// the ideal actuator, and none (with a note) for a delay the NMPC's stage
/// cannot hold.
fn actuator_table(a: &model::ActuatorParams) -> String {
    if a.is_ideal() {
        return String::new();
    }
    if a.delay_ms >= control::ControlLimits::default().zoh_s * 1e3 {
        eprintln!(
            "tendon-demo: the actuator's {} ms delay is a period or more: tendond plans with the ideal actuator",
            a.delay_ms
        );
        return String::new();
    }
    let rate = a
        .rate_n_per_s
        .map_or(String::new(), |r| format!("rate_n_per_s = {r:?}\n"));
    format!(
        "\n[controller.actuator]\ntau_ms = {:?}\ndelay_ms = {:?}\n{rate}",
        a.tau_ms, a.delay_ms
    )
}

/// tendond with the sources and the solver written to its configuration
/// file, as a deployment would; stdout and stderr share one log file (and
/// its offset).
fn tendond_command(
    args: &Args,
    tendond_bin: &Path,
    instance: &str,
    hgrm_dir: &Path,
) -> Result<Command, DemoError> {
    let out = |name: &str| args.out.join(name);
    let tendond_log = File::create(out("tendond.log")).map_err(io(&args.out))?;
    let tendond_err = tendond_log.try_clone().map_err(io(&args.out))?;
    let config = out("tendond.toml");
    // A deployment on raw EMG sets its envelope chain's lag; the device
    // options were checked before any process started.
    let emg_delay_ms = args.device.emg().map_or(0.0, |e| e.chain_lag_ms());
    let actuator = args
        .device
        .actuator()
        .map_or_else(|_| String::new(), |a| actuator_table(&a));
    std::fs::write(
        &config,
        format!(
            "[controller]\nexcitation_source = \"{}\"\nmass_source = \"{}\"\nemg_delay_ms = {emg_delay_ms:?}\n\n[controller.nmpc]\nqp_solver = \"{}\"\n{actuator}",
            args.sources.excitation_source.as_str(),
            args.sources.mass_source.as_str(),
            args.qp_solver.as_str()
        ),
    )
    .map_err(io(&config))?;
    let mut cmd = Command::new(tendond_bin);
    cmd.arg("--config")
        .arg(&config)
        .args(["--instance", instance])
        .args(["--cpu", &args.tendond_cpu.to_string()])
        .arg("--json-summary")
        .arg(out("tendond.json"))
        .arg("--hgrm-dir")
        .arg(hgrm_dir)
        .stdout(tendond_log)
        .stderr(tendond_err);
    if args.no_realtime {
        cmd.arg("--no-realtime");
    }
    Ok(cmd)
}

/// `plant-sim run` in realtime, waiting for the controller.
fn plant_command(
    args: &Args,
    plant_bin: &Path,
    instance: &str,
    hgrm_dir: &Path,
) -> Result<Command, DemoError> {
    let out = |name: &str| args.out.join(name);
    let mut cmd = Command::new(plant_bin);
    cmd.args(["run", "--pacing", "realtime", "--instance", instance])
        .args(["--cpu", &args.plant_cpu.to_string()])
        .args(["--amplitude", &args.amplitude.to_string()])
        .args(["--period", &args.period.to_string()])
        .args(["--duration-s", &args.duration_s.to_string()])
        .args(args.person.to_args())
        .args(args.device.to_args())
        .args([
            "--excitation-source",
            args.sources.excitation_source.as_str(),
        ])
        .args(["--wait-controller-s", "30", "--trace-every", "4", "--json"])
        .arg("--summary")
        .arg(out("plant.json"))
        .arg("--trace")
        .arg(out("trace.csv"))
        .arg("--hgrm-dir")
        .arg(hgrm_dir)
        .stdout(File::create(out("plant.out")).map_err(io(&args.out))?)
        .stderr(File::create(out("plant.log")).map_err(io(&args.out))?);
    if !args.no_realtime {
        cmd.args(["--rt-priority", "70"]);
    }
    Ok(cmd)
}

/// The condition offline without assistance, and its F_T every 4 steps
/// within the duration: the same hops as the plant's (same seed).
fn run_unassisted(
    args: &Args,
    condition: Condition,
) -> Result<(RunSummary, Vec<(f64, f64)>), DemoError> {
    let model = model::Model::new(&model::Params::default());
    let timing = Timing {
        dt_s: model.dt_s(),
        zoh_s: control::ControlLimits::default().zoh_s,
    };
    let mut trace = Vec::new();
    let summary = Simulation::new(&model, condition, timing)
        .map_err(|e| DemoError::Argument("amplitude/--period", e.to_string()))?
        .run_open_loop(|s| {
            if s.t_s <= args.duration_s && ((s.t_s / timing.dt_s).round() as u64).is_multiple_of(4)
            {
                trace.push((s.t_s, s.outputs.tendon_force_n));
            }
        });
    Ok((summary, trace))
}

/// The plant must have exited cleanly; tendond's unclean exit is only a warning.
fn check_exits(
    args: &Args,
    plant_status: Option<ExitStatus>,
    tendond_status: Option<ExitStatus>,
) -> Result<(), DemoError> {
    let log_hint = format!("see {}", args.out.display());
    match plant_status {
        Some(s) if s.success() => {}
        Some(s) => {
            return Err(DemoError::Failed(format!(
                "plant-sim exited with {s}; {log_hint}"
            )));
        }
        None => {
            return Err(DemoError::Failed(format!(
                "plant-sim hung and was killed; {log_hint}"
            )));
        }
    }
    if !tendond_status.is_some_and(|s| s.success()) {
        eprintln!(
            "tendon-demo: warning: tendond did not exit cleanly ({tendond_status:?}); {log_hint}"
        );
    }
    Ok(())
}

/// Reads both processes' summaries and the trace, draws the figure and
/// prints the report (or the JSON object).
fn report_run(
    args: &Args,
    unassisted: &RunSummary,
    unassisted_trace: &[(f64, f64)],
    hgrm_dir: PathBuf,
) -> Result<(), DemoError> {
    let out = |name: &str| args.out.join(name);
    let plant_summary: PlantRunSummary = read_json(&out("plant.json"))?;
    // The hops the run began (the offline run was sized for the most there could be).
    let hops_run = plant_summary.hop_peaks_n.len();
    let unassisted_n = &unassisted.hop_peaks_n[..hops_run.min(unassisted.hop_peaks_n.len())];
    let tendond_summary: serde_json::Value = read_json(&out("tendond.json")).unwrap_or_default();
    let trace = report::read_trace(&out("trace.csv")).map_err(io(&out("trace.csv")))?;
    let png = out("tendon-demo.png");
    let plotted = report::plot(&png, &trace, unassisted_trace, 3000.0);
    if let Err(e) = &plotted {
        eprintln!("tendon-demo: warning: no figure: {e}");
    }
    let files = report::Files {
        png: plotted.is_ok().then(|| png.clone()),
        hgrm_dir,
        out_dir: args.out.clone(),
    };
    if args.json {
        let mut v = report::json(&plant_summary, unassisted_n, &tendond_summary, &files);
        v["mass_source"] = args.sources.mass_source.as_str().into();
        println!("{}", serde_json::to_string_pretty(&v).unwrap_or_default());
    } else {
        print!(
            "{}",
            report::text(&plant_summary, unassisted_n, &tendond_summary, &files)
        );
    }
    Ok(())
}

fn read_json<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T, DemoError> {
    let text = std::fs::read_to_string(path).map_err(io(path))?;
    serde_json::from_str(&text).map_err(|e| DemoError::Io {
        path: path.display().to_string(),
        source: std::io::Error::other(e),
    })
}
