//! tendond: keeps the Achilles tendon force under its bound by answering
//! every decision-tick sample of the plant with an actuator command.

mod config;
mod control_loop;
mod histograms;
mod record;
mod rt;
mod signals;
mod status;

use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::mpsc::{Receiver, SyncSender, sync_channel};
use std::time::{Duration, Instant};

use clap::{Parser, Subcommand};
use control::{Controller, ControllerKind};
use model::HalfSine;
use protocol::{IpcOptions, PlantState, SampleLimits, ServiceNames, ServiceStatus};
use tracing::{error, info, warn};

use crate::config::{ConfigError, TendondConfig};
use crate::control_loop::{HistogramChannel, LoopOutcome, LoopSettings};
use crate::histograms::{Stage, StageHistograms, StageSummary, export_hgrm_files, summary_table};
use crate::rt::{Outcome, RtReport};
use crate::status::{SharedCounters, StatusLatencies, status_message};

/// Exit code of a bad configuration or command line (nothing was started).
const EXIT_CONFIG: u8 = 2;
/// Histogram sets in circulation between the control thread and the housekeeper.
const HISTOGRAM_POOL: usize = 3;

#[derive(Debug, Parser)]
#[command(
    name = "tendond",
    version,
    about = "Real-time tendon-force control daemon"
)]
struct Cli {
    /// Configuration file (TOML); every key optional.
    #[arg(long, global = true, value_name = "FILE")]
    config: Option<PathBuf>,
    /// Print the default configuration and exit.
    #[arg(long)]
    print_default_config: bool,
    /// Service-name prefix (`{instance}/tendon/...`).
    #[arg(long, global = true, value_name = "NAME")]
    instance: Option<String>,
    /// iceoryx2 root folder (else TENDON_IOX2_ROOT, else the default).
    #[arg(long, global = true, value_name = "DIR")]
    iox2_root: Option<String>,
    /// iceoryx2 file prefix (else TENDON_IOX2_PREFIX, else `iox2_`).
    #[arg(long, global = true, value_name = "PREFIX")]
    iox2_prefix: Option<String>,
    /// Core of the control thread; -1 = do not pin.
    #[arg(long, value_name = "N", allow_hyphen_values = true)]
    cpu: Option<i32>,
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
    /// Neither mlockall nor SCHED_FIFO (e.g. in tests on a busy machine).
    #[arg(long)]
    no_realtime: bool,
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Print the status of a running tendond (waits at most --timeout-s).
    Status {
        #[arg(long, default_value_t = 2.0, value_name = "SECONDS")]
        timeout_s: f64,
        /// Print the raw status as JSON.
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
    tracing_subscriber::fmt()
        .with_writer(std::io::stderr)
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env()
                .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info")),
        )
        .init();

    if cli.print_default_config {
        print!("{}", TendondConfig::default_toml());
        return ExitCode::SUCCESS;
    }
    let (cfg, text, file) = match load_config(&cli) {
        Ok(v) => v,
        Err(e) => {
            eprintln!("tendond: configuration error: {e}");
            return ExitCode::from(EXIT_CONFIG);
        }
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
        None => run_daemon(&cli, cfg, &text, &file, names, ipc),
    }
}

/// The file (or the defaults) with the command line's overrides, all checked.
fn load_config(cli: &Cli) -> Result<(TendondConfig, String, String), ConfigError> {
    let (mut cfg, text, file) = match &cli.config {
        Some(path) => {
            let cfg = TendondConfig::load(path)?;
            let text = std::fs::read_to_string(path).unwrap_or_default();
            (cfg, text, path.display().to_string())
        }
        None => (
            TendondConfig::default(),
            String::new(),
            "(defaults)".to_owned(),
        ),
    };
    let s = &mut cfg.service;
    if let Some(v) = &cli.instance {
        s.instance = v.clone();
    }
    if let Some(v) = cli.cpu {
        s.cpu = v;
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
    // tendond owns its signals (signals.rs): iceoryx2 must not install handlers.
    ipc.signal_handling = iceoryx2::prelude::SignalHandlingMode::Disabled;
    ipc
}

fn status_command(names: &ServiceNames, ipc: &IpcOptions, timeout_s: f64, json: bool) -> ExitCode {
    let timeout = Duration::from_secs_f64(timeout_s.clamp(0.0, 3600.0));
    match status::query_status(names, ipc, timeout) {
        Ok(s) if json => {
            println!("{}", status_json(&s));
            ExitCode::SUCCESS
        }
        Ok(s) => {
            print!("{}", status::format_status(&s));
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("tendond status: {e}");
            ExitCode::FAILURE
        }
    }
}

fn status_json(s: &ServiceStatus) -> String {
    serde_json::json!({
        "pid": s.pid,
        "plant_state": PlantState::from_u8(s.plant_state).map(|p| p.as_str()),
        "controller_kind": s.controller_kind,
        "last_mode": control::Mode::from_u8(s.last_mode).map(|m| m.as_str()),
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
    })
    .to_string()
}

fn run_daemon(
    cli: &Cli,
    cfg: TendondConfig,
    text: &str,
    file: &str,
    names: ServiceNames,
    ipc: IpcOptions,
) -> ExitCode {
    let s = &cfg.service;
    let params = match cfg.model_params(cli.config.as_deref(), file) {
        Ok(p) => p,
        Err(e) => {
            eprintln!("tendond: configuration error: {e}");
            return ExitCode::from(EXIT_CONFIG);
        }
    };
    let expected = HalfSine::new(
        cfg.expected_excitation.amplitude,
        cfg.expected_excitation.period_s,
    );
    let controller = match Controller::new(s.controller, &cfg.controller, &params, expected) {
        Ok(c) => c,
        Err(e) => {
            let e = TendondConfig::controller_error(text, file, &e);
            eprintln!("tendond: configuration error: {e}");
            return ExitCode::from(EXIT_CONFIG);
        }
    };
    let max_ns = (s.histogram_max_ms * 1e6) as u64;
    let pool: Result<Vec<Box<StageHistograms>>, _> = (0..HISTOGRAM_POOL + 1)
        .map(|_| StageHistograms::new(max_ns).map(Box::new))
        .collect();
    let mut pool = match pool {
        Ok(p) => p,
        Err(e) => {
            eprintln!("tendond: configuration error: service.histogram_max_ms: {e:?}");
            return ExitCode::from(EXIT_CONFIG);
        }
    };
    if let Err(e) = signals::install() {
        error!("cannot install signal handlers: {e}");
        return ExitCode::FAILURE;
    }
    let mlock = if s.lock_memory {
        rt::lock_all_memory()
    } else {
        Outcome::Skipped
    };
    if let Outcome::Refused(why) = &mlock {
        warn!("memory not locked, page faults may add latency: {why}");
    }

    let limits = &cfg.controller.limits;
    let mut cumulative = pool.pop().expect("pool has HISTOGRAM_POOL + 1 sets");
    let first = pool.pop().expect("pool has HISTOGRAM_POOL + 1 sets");
    let (full_tx, full_rx) = sync_channel(HISTOGRAM_POOL);
    let (empty_tx, empty_rx) = sync_channel(HISTOGRAM_POOL);
    for set in pool {
        let _ = empty_tx.send(set);
    }
    let settings = LoopSettings {
        names: names.clone(),
        ipc: ipc.clone(),
        controller,
        expected,
        excitation_belief: cfg.controller.excitation_belief,
        actuator_min_n: limits.actuator_min_n,
        actuator_max_n: limits.actuator_max_n,
        zoh_ns: (limits.zoh_s * 1e9).round() as u64,
        cpu: usize::try_from(s.cpu).ok(),
        fifo_priority: s.realtime_priority,
        timer_slack_ns: s.timer_slack_ns,
        prefault_stack_bytes: s.prefault_stack_bytes,
        sensor_deadline: Duration::from_secs_f64(s.sensor_deadline_ms / 1e3),
        handoff_period: Duration::from_secs_f64(s.status_period_ms / 1e3),
        sample_limits: SampleLimits {
            max_age_ns: (s.max_sample_age_ms * 1e6) as u64,
            ..SampleLimits::default()
        },
        record_capacity: cli.record.as_ref().map(|_| s.record_capacity),
        run_for_ns: cli.duration_s.map(|d| (d * 1e9) as u64),
    };
    let counters = Arc::new(SharedCounters::default());
    let (ready_tx, ready_rx) = sync_channel(1);
    let thread_counters = Arc::clone(&counters);
    let channel = HistogramChannel {
        full: full_tx,
        empty: empty_rx,
    };
    let handle = std::thread::Builder::new()
        .name("tendond-rt".to_owned())
        .stack_size(s.stack_bytes)
        .spawn(move || control_loop::run(settings, thread_counters, first, channel, ready_tx));
    let handle = match handle {
        Ok(h) => h,
        Err(e) => {
            error!("cannot start the control thread: {e}");
            return ExitCode::FAILURE;
        }
    };
    let rt_report = match ready_rx.recv_timeout(Duration::from_secs(30)) {
        Ok(Ok(r)) => r,
        Ok(Err(e)) => {
            error!("control thread could not start: {e}");
            let _ = handle.join();
            return ExitCode::FAILURE;
        }
        Err(_) => {
            error!("control thread did not report ready");
            signals::request_stop();
            let _ = handle.join();
            return ExitCode::FAILURE;
        }
    };
    log_rt_report(&rt_report);
    info!(
        instance = %names.instance,
        controller = s.controller.as_str(),
        sensor = %names.sensor,
        command = %names.command,
        "tendond running"
    );

    let started = Instant::now();
    let started_mono = protocol::monotonic_ns();
    let housekeeper = Housekeeper {
        names: &names,
        ipc: &ipc,
        kind: s.controller,
        status_period: Duration::from_secs_f64(s.status_period_ms / 1e3),
        hgrm_dir: cli.hgrm_dir.clone(),
        started_mono,
        counters: &counters,
        full: full_rx,
        empty: empty_tx,
    };
    let status_publisher = housekeeper.run(&mut cumulative, cli.duration_s, &handle);

    let outcome: LoopOutcome = match handle.join() {
        Ok(o) => o,
        Err(_) => {
            error!("the control thread panicked");
            return ExitCode::FAILURE;
        }
    };
    if let Some(last) = &outcome.last {
        cumulative.add(last);
    }
    let snapshot = counters.snapshot();
    if let Some(p) = &status_publisher {
        let _ = p.0.publish(status_message(
            &snapshot,
            s.controller,
            started_mono,
            latencies(&cumulative),
        ));
    }
    drop(status_publisher);
    if let Some(e) = &outcome.error {
        error!("control loop ended with an error: {e}");
    }
    finish(
        cli,
        &names,
        s.controller,
        &cumulative,
        &outcome,
        &snapshot,
        &rt_report,
        &mlock,
        started,
    )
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

fn latencies(h: &StageHistograms) -> StatusLatencies {
    let u = h.get(Stage::Update);
    let w = h.get(Stage::Wakeup);
    let q = |h: &hdrhistogram::Histogram<u64>, q| {
        if h.is_empty() {
            0
        } else {
            h.value_at_quantile(q)
        }
    };
    StatusLatencies {
        p99_update_ns: q(u, 0.99),
        max_update_ns: if u.is_empty() { 0 } else { u.max() },
        p99_wakeup_ns: q(w, 0.99),
    }
}

/// The non-real-time side while the loop runs: status at 1 Hz, logs of what
/// changed, histogram hand-offs, export on SIGUSR1.
struct Housekeeper<'a> {
    names: &'a ServiceNames,
    ipc: &'a IpcOptions,
    kind: ControllerKind,
    status_period: Duration,
    hgrm_dir: Option<PathBuf>,
    started_mono: u64,
    counters: &'a SharedCounters,
    full: Receiver<Box<StageHistograms>>,
    empty: SyncSender<Box<StageHistograms>>,
}

impl Housekeeper<'_> {
    fn run(
        &self,
        cumulative: &mut StageHistograms,
        duration_s: Option<f64>,
        handle: &std::thread::JoinHandle<LoopOutcome>,
    ) -> Option<(
        protocol::LatestPublisher<ServiceStatus>,
        iceoryx2::prelude::Node<iceoryx2::prelude::ipc::Service>,
    )> {
        let publisher = protocol::create_node("tendond-status", self.ipc).and_then(|node| {
            let p = protocol::open_latest_publisher::<ServiceStatus>(&node, &self.names.status)?;
            Ok((p, node))
        });
        let publisher = match publisher {
            Ok(p) => Some(p),
            Err(e) => {
                warn!("no status service: {e}");
                None
            }
        };
        let start = Instant::now();
        let mut next_status = start;
        let mut last = self.counters.snapshot();
        while !handle.is_finished() {
            while let Ok(mut set) = self.full.try_recv() {
                cumulative.add(&set);
                set.reset();
                let _ = self.empty.send(set);
            }
            if signals::take_export_request() {
                self.export(cumulative);
            }
            if let Some(d) = duration_s
                && start.elapsed().as_secs_f64() >= d + 1.0
            {
                // The loop stops itself at d; this is the backstop.
                signals::request_stop();
            }
            if Instant::now() >= next_status {
                next_status += self.status_period;
                let now = self.counters.snapshot();
                log_changes(&last, &now);
                last = now;
                if let Some((p, _)) = &publisher {
                    let _ = p.publish(status_message(
                        &now,
                        self.kind,
                        self.started_mono,
                        latencies(cumulative),
                    ));
                }
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        // Hand-offs sent just before the thread ended.
        while let Ok(set) = self.full.try_recv() {
            cumulative.add(&set);
        }
        if signals::stop_requested()
            && let Some(sig) = signals::stop_signal()
        {
            info!("signal {sig}: stopped after the current cycle, zero assistance published");
        }
        publisher
    }

    fn export(&self, h: &StageHistograms) {
        info!("latency so far:\n{}", summary_table(h));
        if let Some(dir) = &self.hgrm_dir {
            match export_hgrm_files(h, dir, "tendond-") {
                Ok(paths) => info!("wrote {} .hgrm files to {}", paths.len(), dir.display()),
                Err(e) => warn!("cannot write .hgrm files to {}: {e}", dir.display()),
            }
        }
    }
}

/// Logs what changed since the last status period (never from the control thread).
fn log_changes(a: &status::CounterSnapshot, b: &status::CounterSnapshot) {
    let lost = b.plant_lost_events.saturating_sub(a.plant_lost_events);
    if lost > 0 {
        warn!(
            times = lost,
            "plant lost: no sample within the sensor deadline; published nothing until samples returned"
        );
    }
    if (a.plant_state != b.plant_state || lost > 0)
        && PlantState::from_u8(b.plant_state) == Some(PlantState::Connected)
    {
        info!("plant connected");
    }
    if b.plant_sessions > a.plant_sessions {
        info!(sessions = b.plant_sessions, "new plant session");
    }
    let d = |x: u64, y: u64| y.saturating_sub(x);
    if d(a.rejected_samples, b.rejected_samples) > 0 {
        warn!(
            rejected = d(a.rejected_samples, b.rejected_samples),
            last_reason = record::reject_name(b.last_reject),
            "samples rejected (never fed to the solver)"
        );
    }
    if d(a.deadline_misses, b.deadline_misses) > 0 {
        warn!(
            misses = d(a.deadline_misses, b.deadline_misses),
            "commands later than one ZOH period after their tick (host stalls included; plant-sim attributes them)"
        );
    }
    if d(a.solver_failures, b.solver_failures) > 0 {
        warn!(
            failures = d(a.solver_failures, b.solver_failures),
            "solver failures (fallback used)"
        );
    }
    if d(a.publish_errors, b.publish_errors) > 0 {
        warn!(
            errors = d(a.publish_errors, b.publish_errors),
            "command publish errors"
        );
    }
    if d(a.profiles_applied, b.profiles_applied) > 0 {
        info!("new excitation profile applied");
    }
    if d(a.profiles_rejected, b.profiles_rejected) > 0 {
        warn!("excitation profile rejected");
    }
    if d(a.anti_spin_sleeps, b.anti_spin_sleeps) > 0 || d(a.wait_errors, b.wait_errors) > 0 {
        warn!(
            brakes = d(a.anti_spin_sleeps, b.anti_spin_sleeps),
            wait_errors = d(a.wait_errors, b.wait_errors),
            "the WaitSet woke with nothing to do"
        );
    }
}

#[derive(serde::Serialize)]
struct Summary<'a> {
    instance: &'a str,
    controller: &'a str,
    duration_s: f64,
    counters: &'a status::CounterSnapshot,
    stages: std::collections::BTreeMap<&'static str, StageSummary>,
    rt: &'a RtReport,
    mlock: &'a Outcome,
    record_file: Option<String>,
    recorded_cycles: usize,
    hgrm_files: Vec<String>,
}

#[allow(clippy::too_many_arguments)]
fn finish(
    cli: &Cli,
    names: &ServiceNames,
    kind: ControllerKind,
    h: &StageHistograms,
    outcome: &LoopOutcome,
    counters: &status::CounterSnapshot,
    rt_report: &RtReport,
    mlock: &Outcome,
    started: Instant,
) -> ExitCode {
    let mut failed = outcome.error.is_some();
    info!("latency:\n{}", summary_table(h));
    let mut hgrm_files = Vec::new();
    if let Some(dir) = &cli.hgrm_dir {
        match export_hgrm_files(h, dir, "tendond-") {
            Ok(paths) => hgrm_files = paths.iter().map(|p| p.display().to_string()).collect(),
            Err(e) => {
                error!("cannot write .hgrm files to {}: {e}", dir.display());
                failed = true;
            }
        }
    }
    let mut recorded = 0;
    if let (Some(path), Some(rec)) = (&cli.record, &outcome.recorder) {
        recorded = rec.len();
        let written = std::fs::File::create(path).and_then(|f| {
            let mut w = std::io::BufWriter::new(f);
            rec.write_csv(&mut w)?;
            std::io::Write::flush(&mut w)
        });
        match written {
            Ok(()) => info!(
                cycles = rec.len(),
                dropped = rec.dropped(),
                "recorded cycles written to {}",
                path.display()
            ),
            Err(e) => {
                error!("cannot write the record {}: {e}", path.display());
                failed = true;
            }
        }
    }
    let summary = Summary {
        instance: &names.instance,
        controller: kind.as_str(),
        duration_s: started.elapsed().as_secs_f64(),
        counters,
        stages: h
            .summaries()
            .into_iter()
            .map(|(s, v)| (s.name(), v))
            .collect(),
        rt: rt_report,
        mlock,
        record_file: cli.record.as_ref().map(|p| p.display().to_string()),
        recorded_cycles: recorded,
        hgrm_files,
    };
    let json =
        serde_json::to_string_pretty(&summary).unwrap_or_else(|e| format!("{{\"error\":\"{e}\"}}"));
    match &cli.json_summary {
        Some(path) => {
            if let Err(e) = std::fs::write(path, json + "\n") {
                error!("cannot write the JSON summary {}: {e}", path.display());
                failed = true;
            }
        }
        None => println!("{json}"),
    }
    if failed {
        ExitCode::FAILURE
    } else {
        ExitCode::SUCCESS
    }
}
