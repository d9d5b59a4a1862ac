//! tendond: keeps the Achilles tendon force under its bound by answering
//! every decision-tick sample of the plant with an actuator command.

mod control_loop;
mod histograms;
mod housekeeping;
mod live_params;
mod logs;
mod prediction_score;
mod record;
mod status;
mod summary;
mod telemetry;
mod watch;

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::mpsc::{Receiver, SyncSender, sync_channel};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use clap::{Parser, Subcommand};
use control::{Controller, ControllerKind};
use model::HalfSine;
use protocol::{IpcOptions, PlantLink, SampleLimits, ServiceNames, ServiceStatus};
use tracing::{error, info, warn};

use crate::control_loop::{HistogramChannel, LoopOutcome, LoopSettings};
use crate::histograms::StageHistograms;
use crate::status::{SharedCounters, status_message};
use rt::{Outcome, RtReport, signals};
use service::config::{self, ConfigError, TendondConfig};

/// Exit code of a bad configuration or command line (nothing was started).
const EXIT_CONFIG: u8 = 2;
/// Histogram sets in circulation between the control thread and the housekeeper.
const HISTOGRAM_POOL: usize = 3;

/// Real-time tendon-force control daemon
#[derive(Debug, Parser)]
#[command(name = "tendond", version)]
struct Cli {
    /// Configuration file (TOML); every key optional.
    #[arg(long, global = true, value_name = "FILE")]
    config: Option<PathBuf>,
    /// Print the default configuration and exit.
    #[arg(long)]
    print_default_config: bool,
    /// Check a configuration file (and the parameter file it names) as a
    /// start would, print one line and exit: 0 if valid, 2 if not.
    #[arg(long, value_name = "FILE")]
    check_config: Option<PathBuf>,
    /// Service-name prefix (`{instance}/tendon/...`).
    #[arg(long, global = true, value_name = "NAME")]
    instance: Option<String>,
    /// iceoryx2 root folder (else TENDON_IOX2_ROOT, else the default).
    #[arg(long, global = true, value_name = "DIR")]
    iox2_root: Option<String>,
    /// iceoryx2 file prefix (else TENDON_IOX2_PREFIX, else `iox2_`).
    #[arg(long, global = true, value_name = "PREFIX")]
    iox2_prefix: Option<String>,
    /// Core of the control thread; `none` = do not pin (`-1`, deprecated, too).
    #[arg(long, value_name = "N|none", allow_hyphen_values = true, value_parser = config::parse_cpu_flag)]
    cpu: Option<config::CpuFlag>,
    /// nmpc, pd or none.
    #[arg(long, value_parser = parse_kind)]
    controller: Option<ControllerKind>,
    /// Stop after this many seconds (else run until SIGINT/SIGTERM).
    #[arg(long, value_name = "SECONDS")]
    duration_s: Option<f64>,
    /// Write one .hgrm per stage here at exit and on SIGUSR1.
    #[arg(long, value_name = "DIR")]
    hgrm_dir: Option<PathBuf>,
    /// Write the JSON summary here at exit (else print it on stdout).
    #[arg(long, value_name = "FILE")]
    json_summary: Option<PathBuf>,
    /// Record every cycle and write them as CSV here at exit.
    #[arg(long, value_name = "FILE")]
    record: Option<PathBuf>,
    /// No mlockall, SCHED_FIFO or CPU latency request (e.g. in tests on a busy machine).
    #[arg(long)]
    no_realtime: bool,
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Print the status of a running tendond (waits at most --timeout-s), with the controller's body-mass estimate and the RMS error of its excitation predictions. tendond never knows the true excitation, so that error is against the measured excitation as the samples bring it (EMG noise and delay included).
    Status {
        #[arg(long, default_value_t = 2.0, value_name = "SECONDS")]
        timeout_s: f64,
        /// Print the raw status as JSON.
        #[arg(long)]
        json: bool,
    },
    /// Watch a running tendond: a terminal dashboard of the telemetry stream
    /// (tendon force against the threshold, actuator force and mode, per-hop
    /// peaks, deadline misses and latency percentiles, the mass estimate and
    /// the excitation prediction). Ends on q, Esc or Ctrl-C.
    Watch {
        /// Stream one JSON line per cycle on stdout instead (no terminal needed).
        #[arg(long)]
        json: bool,
        /// Stop after this many seconds.
        #[arg(long, value_name = "SECONDS")]
        duration_s: Option<f64>,
    },
    /// Change settings of a running tendond: KEY=VALUE with the configuration
    /// file's dotted keys (`tendond get` lists those that can be set), all in
    /// one atomic change at a decision-tick boundary. Prints the tick at which
    /// it took effect; exit 2 if refused (nothing changed), 1 if no daemon answers.
    Set {
        #[arg(required = true, value_name = "KEY=VALUE")]
        assignments: Vec<String>,
        #[arg(long, default_value_t = 2.0, value_name = "SECONDS")]
        timeout_s: f64,
        /// Print the acknowledgement as JSON.
        #[arg(long)]
        json: bool,
    },
    /// Print settings in force in a running tendond (every settable key if none is named).
    Get {
        #[arg(value_name = "KEY")]
        keys: Vec<String>,
        #[arg(long, default_value_t = 2.0, value_name = "SECONDS")]
        timeout_s: f64,
        /// Print them as JSON, with the last change's tick.
        #[arg(long)]
        json: bool,
    },
}

fn parse_kind(s: &str) -> Result<ControllerKind, String> {
    let kind: ControllerKind = s.parse()?;
    if kind.is_bounded() {
        Ok(kind)
    } else {
        Err(format!("`{s}` has no actuator bound; use nmpc, pd or none"))
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    logs::init();

    if cli.print_default_config {
        print!("{}", TendondConfig::default_toml());
        return ExitCode::SUCCESS;
    }
    if let Some(path) = &cli.check_config {
        return check_config(path);
    }
    let (cfg, text, file) = match load_config(&cli) {
        Ok(v) => v,
        Err(e) => return config_error(&e),
    };
    let ipc = ipc_options(&cfg);
    let names = match ServiceNames::new(&cfg.service.instance) {
        Ok(n) => n,
        Err(e) => {
            eprintln!("tendond: configuration error: instance: {e}");
            return ExitCode::from(EXIT_CONFIG);
        }
    };
    match cli.command {
        Some(Command::Status { timeout_s, json }) => status_command(&names, &ipc, timeout_s, json),
        Some(Command::Watch { json, duration_s }) => watch::run(&names, &ipc, json, duration_s),
        Some(Command::Set {
            assignments,
            timeout_s,
            json,
        }) => live_params::client::set_command(
            &names.instance,
            &ipc,
            &assignments,
            timeout(timeout_s),
            json,
        ),
        Some(Command::Get {
            keys,
            timeout_s,
            json,
        }) => {
            live_params::client::get_command(&names.instance, &ipc, &keys, timeout(timeout_s), json)
        }
        None => match build_controller(cli.config.as_deref(), &cfg, &text, &file) {
            Ok((controller, params)) => {
                let in_force = live_params::InForce {
                    cfg: cfg.clone(),
                    params,
                };
                run_daemon(&cli, in_force, controller, names, ipc)
            }
            Err(e) => config_error(&e),
        },
    }
}

fn config_error(e: &ConfigError) -> ExitCode {
    eprintln!("tendond: configuration error: {e}");
    ExitCode::from(EXIT_CONFIG)
}

/// `--check-config FILE`: every check a start makes before real-time setup, nothing else.
fn check_config(path: &Path) -> ExitCode {
    let file = path.display().to_string();
    let checked = TendondConfig::load(path).and_then(|mut cfg| {
        let text = std::fs::read_to_string(path).unwrap_or_default();
        warn_deprecated(&text, &file);
        cfg.adopt_calibrated_actuator(Some(path), &text)?;
        build_controller(Some(path), &cfg, &text, &file)
    });
    match checked {
        Ok(_) => {
            println!("tendond: {file}: configuration OK");
            ExitCode::SUCCESS
        }
        Err(e) => config_error(&e),
    }
}

/// The model parameters the configuration names and the controller built
/// from them: the last checks before anything real-time is set up.
fn build_controller(
    config_path: Option<&Path>,
    cfg: &TendondConfig,
    text: &str,
    file: &str,
) -> Result<(Controller, model::Params), ConfigError> {
    let params = cfg.model_params(config_path, file)?;
    let expected = HalfSine::new(
        cfg.expected_excitation.amplitude,
        cfg.expected_excitation.period_s,
    );
    Controller::new(cfg.service.controller, &cfg.controller, &params, expected)
        .map(|c| (c, params))
        .map_err(|e| TendondConfig::controller_error(text, file, &e))
}

/// Names each old spelling `text` (read from `file`) uses, with its new one.
fn warn_deprecated(text: &str, file: &str) {
    for d in config::deprecated_spellings(text) {
        let line = d.line.map(|l| format!(":{l}")).unwrap_or_default();
        warn!("{file}{line}: {d}");
    }
}

/// The file (or the defaults) with the command line's overrides, all checked.
fn load_config(cli: &Cli) -> Result<(TendondConfig, String, String), ConfigError> {
    let (mut cfg, text, file) = match &cli.config {
        Some(path) => {
            let cfg = TendondConfig::load(path)?;
            let text = std::fs::read_to_string(path).unwrap_or_default();
            let file = path.display().to_string();
            warn_deprecated(&text, &file);
            (cfg, text, file)
        }
        None => (
            TendondConfig::default(),
            String::new(),
            "(defaults)".to_owned(),
        ),
    };
    if let Some(from) = cfg.adopt_calibrated_actuator(cli.config.as_deref(), &text)? {
        info!("{file}: the controller plans with the actuator of {from}'s [controller.actuator]");
    }
    let s = &mut cfg.service;
    if let Some(v) = &cli.instance {
        s.instance = v.clone();
    }
    if let Some(v) = cli.cpu {
        s.cpu = v.cpu;
        if v.deprecated {
            warn!("command line: {}", config::CPU_FLAG_DEPRECATED);
        }
    }
    if let Some(v) = cli.controller {
        s.controller = v;
    }
    if let Some(v) = &cli.iox2_root {
        s.iox2_root = v.clone();
    }
    if let Some(v) = &cli.iox2_prefix {
        s.iox2_prefix = v.clone();
    }
    if cli.no_realtime {
        s.realtime_priority = 0;
        s.lock_memory = false;
        s.cpu_latency_limit_us = config::CpuLatency::None;
    }
    if let Some(d) = cli.duration_s
        && !(d.is_finite() && d > 0.0)
    {
        return Err(ConfigError::Invalid {
            file: "command line".to_owned(),
            key: "--duration-s".to_owned(),
            line: None,
            value: d.to_string(),
            rule: "must be a positive number of seconds".to_owned(),
        });
    }
    cfg.check(&text, "command line")?;
    Ok((cfg, text, file))
}

fn ipc_options(cfg: &TendondConfig) -> IpcOptions {
    let mut ipc = IpcOptions::from_env();
    if !cfg.service.iox2_root.is_empty() {
        ipc.root_path = Some(cfg.service.iox2_root.clone());
    }
    if !cfg.service.iox2_prefix.is_empty() {
        ipc.prefix = Some(cfg.service.iox2_prefix.clone());
    }
    // tendond owns its signals (rt::signals): iceoryx2 must not install handlers.
    ipc.signal_handling = iceoryx2::prelude::SignalHandlingMode::Disabled;
    ipc
}

/// A command's `--timeout-s`, bounded.
fn timeout(timeout_s: f64) -> Duration {
    Duration::from_secs_f64(timeout_s.clamp(0.0, 3600.0))
}

fn status_command(names: &ServiceNames, ipc: &IpcOptions, timeout_s: f64, json: bool) -> ExitCode {
    let timeout = timeout(timeout_s);
    match status::query_status(names, ipc, timeout) {
        Ok(s) => {
            let live = live_params::client::settings_for_status(&names.instance, ipc, timeout);
            if json {
                let mut v = status_json(&s);
                live_params::client::add_to_status_json(&mut v, live.as_ref());
                println!("{v}");
            } else {
                print!("{}", status::format_status(&s));
                print!("{}", live_params::client::format_for_status(live.as_ref()));
            }
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("tendond status: {e}");
            ExitCode::FAILURE
        }
    }
}

fn status_json(s: &ServiceStatus) -> serde_json::Value {
    serde_json::json!({
        "pid": s.pid,
        "plant_state": PlantLink::from_u8(s.plant_state).map(|p| p.as_str()),
        "controller_kind": s.controller_kind,
        "last_mode": protocol::CommandMode::name_of(s.last_mode),
        "cycles": s.cycles,
        "samples_received": s.samples_received,
        "commands_published": s.commands_published,
        "deadline_misses": s.deadline_misses,
        "rejected_samples": s.rejected_samples,
        "fallbacks": s.fallbacks,
        "solver_failures": s.solver_failures,
        "sensor_timeouts": s.sensor_timeouts,
        "plant_lost_events": s.plant_lost_events,
        "plant_sessions": s.plant_sessions,
        "p99_update_ns": s.p99_update_ns,
        "max_update_ns": s.max_update_ns,
        "p99_wakeup_ns": s.p99_wakeup_ns,
        "telemetry_dropped": s.telemetry_dropped,
        "mass_estimate_kg": s.mass_estimate_kg,
        "excitation_prediction_rmse": Some(s.excitation_prediction_rmse).filter(|e| e.is_finite()),
    })
}

/// What the process holds while the loop runs: memory lock and CPU latency request.
struct ProcessSetup {
    mlock: Outcome,
    cpu_latency: Outcome,
    /// Held until the daemon returns: the kernel drops the request with the file.
    _cpu_latency_request: Option<rt::CpuLatencyRequest>,
}

fn prepare_process(s: &config::ServiceConfig) -> ProcessSetup {
    let mlock = if s.lock_memory {
        rt::lock_all_memory()
    } else {
        Outcome::Skipped
    };
    if let Outcome::Refused(why) = &mlock {
        warn!("memory not locked, page faults may add latency: {why}");
    }
    let limit_us = s.cpu_latency_limit_us.limit_us();
    let (cpu_latency, request) = match limit_us {
        Some(us) => rt::request_cpu_latency(us.into()),
        None => (Outcome::Skipped, None),
    };
    match &cpu_latency {
        Outcome::Done => info!(
            limit_us = limit_us.unwrap_or(0),
            "idle cores held to the CPU latency limit"
        ),
        Outcome::Refused(why) => {
            warn!("CPU latency limit not held, wake-ups may be slower: {why}")
        }
        Outcome::Skipped => {}
    }
    ProcessSetup {
        mlock,
        cpu_latency,
        _cpu_latency_request: request,
    }
}

/// The histogram sets: one cumulative, one for the control thread and the
/// pool that circulates between it and the housekeeper.
struct Histograms {
    cumulative: Box<StageHistograms>,
    first: Box<StageHistograms>,
    /// Boxed as the channels carry them: a set moves between threads by pointer.
    #[allow(clippy::vec_box)]
    spare: Vec<Box<StageHistograms>>,
}

fn histograms(histogram_max_ms: f64) -> Result<Histograms, String> {
    let max_ns = (histogram_max_ms * 1e6) as u64;
    let make = || {
        StageHistograms::new(max_ns)
            .map(Box::new)
            .map_err(|e| format!("{e:?}"))
    };
    Ok(Histograms {
        cumulative: make()?,
        first: make()?,
        spare: (0..HISTOGRAM_POOL - 1)
            .map(|_| make())
            .collect::<Result<_, _>>()?,
    })
}

fn loop_settings(
    cli: &Cli,
    cfg: &TendondConfig,
    live: live_params::LoopEnd,
    names: &ServiceNames,
    ipc: &IpcOptions,
) -> LoopSettings {
    let s = &cfg.service;
    LoopSettings {
        names: names.clone(),
        ipc: ipc.clone(),
        thread: rt::ThreadSetup {
            cpu: s.cpu,
            fifo_priority: s.realtime_priority,
            timer_slack_ns: s.timer_slack_ns,
            prefault_stack_bytes: s.prefault_stack_bytes,
        },
        sensor_deadline: Duration::from_secs_f64(s.sensor_deadline_ms / 1e3),
        handoff_period: Duration::from_secs_f64(s.status_period_ms / 1e3),
        sample_limits: SampleLimits {
            max_age_ns: (s.max_sample_age_ms * 1e6) as u64,
            ..SampleLimits::default()
        },
        record_capacity: cli.record.as_ref().map(|_| s.record_capacity),
        run_for_ns: cli.duration_s.map(|d| (d * 1e9) as u64),
        telemetry: None,
        live: Some(live),
    }
}

/// Segments that a predecessor or peer, killed while creating them, left
/// empty would hang the control thread's node creation for ever
/// (`protocol::orphans`): they are removed here first, and named.
fn remove_abandoned_segments(ipc: &IpcOptions) {
    // A prefix that is not a file name is the control thread's error to report.
    let Ok(prefix) = protocol::shm_prefix(ipc) else {
        return;
    };
    let removed =
        protocol::orphans::remove_empty_segments(&prefix, protocol::orphans::EMPTY_SEGMENT_GRACE);
    if !removed.is_empty() {
        warn!(
            count = removed.len(),
            segments = ?removed,
            "removed the shared-memory segments that a killed process left empty"
        );
    }
}

/// Starts the control thread and waits until it reports its real-time setup.
fn start_control_thread(
    (settings, controller): (LoopSettings, Controller),
    stack_bytes: usize,
    counters: &Arc<SharedCounters>,
    first: Box<StageHistograms>,
    channel: HistogramChannel,
) -> Result<(JoinHandle<LoopOutcome>, RtReport), ExitCode> {
    let (ready_tx, ready_rx) = sync_channel(1);
    let thread_counters = Arc::clone(counters);
    let handle = std::thread::Builder::new()
        .name("tendond-rt".to_owned())
        .stack_size(stack_bytes)
        .spawn(move || {
            control_loop::run(
                settings,
                controller,
                thread_counters,
                first,
                channel,
                ready_tx,
            )
        })
        .map_err(|e| {
            error!("cannot start the control thread: {e}");
            ExitCode::FAILURE
        })?;
    match ready_rx.recv_timeout(Duration::from_secs(30)) {
        Ok(Ok(r)) => Ok((handle, r)),
        Ok(Err(e)) => {
            error!("control thread could not start: {e}");
            let _ = handle.join();
            Err(ExitCode::FAILURE)
        }
        Err(_) => {
            error!("control thread did not report ready");
            signals::request_stop();
            let _ = handle.join();
            Err(ExitCode::FAILURE)
        }
    }
}

fn run_daemon(
    cli: &Cli,
    in_force: live_params::InForce,
    controller: Controller,
    names: ServiceNames,
    ipc: IpcOptions,
) -> ExitCode {
    let cfg = &in_force.cfg.clone();
    let s = &cfg.service;
    let Histograms {
        mut cumulative,
        first,
        spare,
    } = match histograms_and_signals(s) {
        Ok(h) => h,
        Err(code) => return code,
    };
    let process = prepare_process(s);
    let (channel, (full_rx, empty_tx)) = histogram_pool(spare);
    let (tap, drain) = telemetry::telemetry_ring(telemetry::TELEMETRY_RING);
    let (server_end, loop_end) = live_params::handoff::channel();
    let mut settings = loop_settings(cli, cfg, loop_end, &names, &ipc);
    settings.telemetry = Some(tap);
    let counters = Arc::new(SharedCounters::default());
    let live = live_params::ServerSetup {
        in_force,
        ends: server_end,
    };
    remove_abandoned_segments(&ipc);
    let (handle, rt_report) = match start_control_thread(
        (settings, controller),
        s.stack_bytes,
        &counters,
        first,
        channel,
    ) {
        Ok(v) => v,
        Err(code) => return code,
    };
    log_rt_report(&rt_report);
    keep_other_threads_off_the_control_core(&rt_report);
    // Started after the move, so that it inherits the other cores; the ring
    // holds seconds of records meanwhile.
    let telemetry = telemetry::spawn_publisher(&names, &ipc, drain, Arc::clone(&counters))
        .map_err(|e| warn!("no telemetry thread: {e}"))
        .ok();
    info!(
        instance = %names.instance,
        controller = s.controller.as_str(),
        sensor = %names.sensor,
        command = %names.command,
        "tendond running"
    );
    let running = Running {
        handle,
        rt_report,
        counters,
        hand_offs: (full_rx, empty_tx),
        telemetry,
        live,
    };
    supervise(cli, s, (&names, &ipc), running, &mut cumulative, &process)
}

/// What the daemon holds while its control thread runs.
struct Running {
    handle: JoinHandle<LoopOutcome>,
    rt_report: RtReport,
    counters: Arc<SharedCounters>,
    hand_offs: HousekeepingEnds,
    telemetry: Option<JoinHandle<telemetry::PublisherReport>>,
    live: live_params::ServerSetup,
}

/// Keeps house until the control thread ends, then joins every thread and
/// writes the summary.
fn supervise(
    cli: &Cli,
    s: &config::ServiceConfig,
    (names, ipc): (&ServiceNames, &IpcOptions),
    running: Running,
    cumulative: &mut StageHistograms,
    process: &ProcessSetup,
) -> ExitCode {
    let Running {
        handle,
        rt_report,
        counters,
        hand_offs: (full, empty),
        telemetry,
        live,
    } = running;
    let started = Instant::now();
    let started_mono = rt::clock::monotonic_ns();
    let housekeeper = housekeeping::Housekeeper {
        names,
        ipc,
        status_period: Duration::from_secs_f64(s.status_period_ms / 1e3),
        hgrm_dir: cli.hgrm_dir.clone(),
        started_mono,
        counters: &counters,
        full,
        empty,
    };
    let (status_publisher, kind) = housekeeper.run(cumulative, cli.duration_s, &handle, live);
    let Some((outcome, snapshot)) = join_the_loop(
        handle,
        cumulative,
        &counters,
        status_publisher,
        (kind, started_mono),
    ) else {
        return ExitCode::FAILURE;
    };
    // The control thread has dropped its tap: the publisher sends what is left and ends.
    if let Some(t) = telemetry {
        let _ = t.join();
    }
    let outputs = summary::Outputs {
        hgrm_dir: cli.hgrm_dir.clone(),
        record: cli.record.clone(),
        json_summary: cli.json_summary.clone(),
    };
    summary::finish(
        &outputs,
        names,
        kind,
        cumulative,
        &outcome,
        &snapshot,
        &rt_report,
        &process.mlock,
        &process.cpu_latency,
        started,
    )
}

/// Housekeeping (this thread), the live-parameter server and the telemetry
/// publisher leave the pinned control thread's core to it: on a two-core
/// board the scheduler would otherwise wake them there, and every wake-up
/// beside the loop costs it cache and, at worst, a preemption's latency.
fn keep_other_threads_off_the_control_core(rt_report: &RtReport) {
    let (Some(cpu), Outcome::Done) = (rt_report.cpu, &rt_report.pinned) else {
        return;
    };
    match rt::thread::keep_off_cpu(cpu) {
        Outcome::Done => info!(
            control_core = cpu,
            "tendond's other threads keep off the control core"
        ),
        Outcome::Skipped => {}
        Outcome::Refused(why) => warn!("other threads stay on every core: {why}"),
    }
}

/// Housekeeping's ends of the histogram pool: full sets in, empty ones back.
type HousekeepingEnds = (
    Receiver<Box<StageHistograms>>,
    SyncSender<Box<StageHistograms>>,
);

/// The two channels on which histogram sets go round between the control
/// thread (the `HistogramChannel` ends) and housekeeping (the returned ends:
/// full sets in, empty ones back), with the spare sets already empty-side.
/// The sets stay boxed as the channels carry them.
#[allow(clippy::vec_box)]
fn histogram_pool(spare: Vec<Box<StageHistograms>>) -> (HistogramChannel, HousekeepingEnds) {
    let (full_tx, full_rx) = sync_channel(HISTOGRAM_POOL);
    let (empty_tx, empty_rx) = sync_channel(HISTOGRAM_POOL);
    for set in spare {
        let _ = empty_tx.send(set);
    }
    let channel = HistogramChannel {
        full: full_tx,
        empty: empty_rx,
    };
    (channel, (full_rx, empty_tx))
}

/// The daemon's histogram sets (a bad `service.histogram_max_ms` is a
/// configuration error) and its signal handlers.
fn histograms_and_signals(s: &config::ServiceConfig) -> Result<Histograms, ExitCode> {
    let sets = histograms(s.histogram_max_ms).map_err(|e| {
        eprintln!("tendond: configuration error: service.histogram_max_ms: {e}");
        ExitCode::from(EXIT_CONFIG)
    })?;
    signals::install(signals::Handlers {
        export_on_sigusr1: true,
        restart_interrupted_calls: true,
    })
    .map_err(|e| {
        error!("cannot install signal handlers: {e}");
        ExitCode::FAILURE
    })?;
    Ok(sets)
}

/// Joins the control thread, adds its last histograms and publishes the
/// final status; None if the thread panicked.
fn join_the_loop(
    handle: JoinHandle<LoopOutcome>,
    cumulative: &mut StageHistograms,
    counters: &SharedCounters,
    status_publisher: Option<housekeeping::StatusPort>,
    (kind, started_mono): (ControllerKind, u64),
) -> Option<(LoopOutcome, status::CounterSnapshot)> {
    let Ok(outcome) = handle.join() else {
        error!("the control thread panicked");
        return None;
    };
    if let Some(last) = &outcome.last {
        cumulative.add(last);
    }
    let snapshot = counters.snapshot();
    if let Some(p) = &status_publisher {
        let _ = p.0.publish(status_message(
            &snapshot,
            kind,
            started_mono,
            housekeeping::latencies(cumulative),
        ));
    }
    drop(status_publisher);
    if let Some(e) = &outcome.error {
        error!("control loop ended with an error: {e}");
    }
    Some((outcome, snapshot))
}

fn log_rt_report(r: &RtReport) {
    for (what, o) in [
        ("core pinning", &r.pinned),
        ("SCHED_FIFO", &r.fifo),
        ("timer slack", &r.timer_slack),
    ] {
        match o {
            Outcome::Done => info!("{what}: done"),
            Outcome::Skipped => info!("{what}: not asked for"),
            Outcome::Refused(why) => warn!("{what} refused, running without it: {why}"),
        }
    }
}
