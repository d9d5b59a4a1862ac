//! tendon-latency: `plant-sim run --pacing realtime` (core 0) and `tendond`
//! (core 1) for a minute of hopping that keeps the NMPC busy, with the bare
//! iceoryx2 transport floor between the same cores measured in the same run
//! (before and after), and every tail and miss attributed to host stalls or
//! to the service.
//!
//! `cargo build --release -p service -p plant-sim -p bench && target/release/tendon-latency`

use bench::latency::floor::{FloorConfig, FloorResult, measure};
use bench::latency::plot::{Line, percentile_plot};
use bench::latency::record::{Cycle, parse};
use bench::latency::{Stage, histogram, percentile_curve, read_hgrm};
use bench::timed::load_average;
use clap::Parser;
use hdrhistogram::Histogram;
use plant_sim::run::RunSummary;
use protocol::IpcOptions;
use rt::clock::now_ns;
use rt::monitor::{MonitorConfig, MonitorReport, StallLog};
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode, Stdio};
use std::sync::Arc;
use std::time::Duration;
use testkit::Supervised;

#[derive(Debug, Parser)]
#[command(
    name = "tendon-latency",
    about = "Multi-process latency of tendond against plant-sim, with the transport floor"
)]
struct Cli {
    /// Measured plant time [s] (after the warm-up).
    #[arg(long, default_value_t = 60.0)]
    duration_s: f64,
    /// A plant run before the measured one, discarded: tendond's caches, page
    /// faults and first solves happen here.
    #[arg(long, default_value_t = 3.0)]
    warmup_s: f64,
    /// Transport floor, split half before and half after the service run [s].
    #[arg(long, default_value_t = 20.0)]
    floor_s: f64,
    /// Hopping condition: excitation amplitude and period [s].
    #[arg(long, default_value_t = 1.0)]
    amplitude: f64,
    #[arg(long, default_value_t = 0.75)]
    period: f64,
    #[arg(long, default_value_t = 0)]
    plant_cpu: usize,
    #[arg(long, default_value_t = 1)]
    service_cpu: usize,
    /// SCHED_FIFO priority of the plant thread (its stall monitor gets one more); 0 = default scheduler.
    #[arg(long, default_value_t = 70)]
    plant_rt_priority: i32,
    /// SCHED_FIFO priority tendond's control thread runs at (its configuration's default) and the floor's service thread gets.
    #[arg(long, default_value_t = 80)]
    service_rt_priority: i32,
    /// PM QoS CPU latency limit [µs] held over the whole run, floor included,
    /// and given to tendond (`[service] cpu_latency_limit_us`, default 0:
    /// idle cores poll); -1 = no request, idle cores may halt.
    #[arg(long, default_value_t = 0, allow_negative_numbers = true)]
    cpu_latency_limit_us: i64,
    /// Folder for the .hgrm files, the figure, the children's summaries and the cycle record.
    #[arg(long, default_value = "out/latency")]
    out: PathBuf,
    /// Folder of the tendond and plant-sim binaries (default: this binary's).
    #[arg(long)]
    bin_dir: Option<PathBuf>,
    /// Print one JSON object on stdout instead of the table.
    #[arg(long)]
    json: bool,
    /// Run `tendond watch` beside the measured run (not the warm-up): its
    /// JSON stream, or its dashboard in a detached tmux session; on the
    /// plant's core at nice 10, as the device's units place the bridge.
    #[arg(long, value_enum, value_name = "VIEW")]
    watch: Option<bench::latency::watch::WatchMode>,
    /// Run `tendon-record` beside the measured run (not the warm-up), into
    /// OUT/session.mcap, on the plant's core at nice 10 as its unit places it.
    #[arg(long)]
    record: bool,
}

#[derive(Debug, Serialize)]
struct Stages {
    sensor_to_wake: Stage,
    update: Stage,
    command_to_plant: Stage,
    end_to_end: Stage,
    transport_floor: Stage,
    /// The rest, for the report: the floor's other direction, the service-side
    /// end to end, and the record-based stages without host-stalled ticks.
    transport_floor_return: Stage,
    transport_floor_end_to_end: Stage,
    tick_to_command: Stage,
    sensor_to_wake_no_host_stall: Stage,
    update_no_host_stall: Stage,
    tick_to_command_no_host_stall: Stage,
    update_triggered: Stage,
    update_triggered_no_host_stall: Stage,
}

#[derive(Debug, Serialize)]
struct Count {
    count: u64,
    longest_ms: f64,
}

#[derive(Debug, Serialize)]
struct Report {
    deadline_misses: u64,
    deadline_misses_service: u64,
    deadline_misses_host_stall: u64,
    deadline_misses_plant: u64,
    host_stalls: Count,
    /// The same monitor code run beside the plant by this process (core of the plant).
    host_stalls_own_monitor: Count,
    ticks_with_host_stall: u64,
    /// The plant's account of each service-caused miss: "tick@t_s: cause".
    service_misses: Vec<String>,
    stages: Stages,
    /// sensor_to_wake / transport_floor at p50 and p99; command_to_plant / its floor at p50.
    wakeup_overhead_p50: f64,
    wakeup_overhead_p99: f64,
    command_overhead_p50: f64,
    decision_ticks: u64,
    triggered_updates: u64,
    sched_fifo_service: String,
    /// The CPU latency limit held over the run, and whether tendond held it too.
    cpu_latency_limit: String,
    plant_warnings: Vec<String>,
    warnings: Vec<String>,
    floor_unanswered_ticks: u64,
    machine: String,
    load_average_start: String,
    load_average_end: String,
    command_line: String,
}

/// `--cpu-latency-limit-us` as tendond.toml spells it: -1 is `"none"`, 0 `"poll"`.
fn tendond_latency_spelling(limit_us: i64) -> String {
    match limit_us {
        -1 => "\"none\"".to_owned(),
        0 => "\"poll\"".to_owned(),
        us => us.to_string(),
    }
}

/// A PM QoS CPU latency request, held while it lives; `None` for a negative
/// limit. This benchmark needs the limit it was asked for: a refusal is an error.
fn hold_cpu_latency_limit(limit_us: i64) -> Result<Option<rt::CpuLatencyRequest>, String> {
    if i32::try_from(limit_us).is_err() {
        return Err(format!("--cpu-latency-limit-us {limit_us}: out of range"));
    }
    match rt::request_cpu_latency(limit_us) {
        (_, Some(request)) => Ok(Some(request)),
        (rt::Outcome::Refused(why), None) => {
            Err(format!("{why}; or run with --cpu-latency-limit-us -1"))
        }
        (_, None) => Ok(None),
    }
}

fn machine() -> String {
    let m = testkit::Machine::read();
    format!(
        "{} logical CPUs, Linux {}",
        m.logical_cpus,
        m.kernel.unwrap_or_default()
    )
}

fn floor(cli: &Cli, ipc: &IpcOptions, instance: &str, seconds: f64) -> Result<FloorResult, String> {
    let fifo = |p: i32| (p > 0).then_some(p);
    measure(&FloorConfig {
        ipc: ipc.clone(),
        instance: instance.to_owned(),
        plant_cpu: cli.plant_cpu,
        service_cpu: cli.service_cpu,
        plant_priority: fifo(cli.plant_rt_priority),
        service_priority: fifo(cli.service_rt_priority),
        duration: Duration::from_secs_f64(seconds),
        sample_period_ns: 1_000_000,
        samples_per_tick: 10,
    })
}

fn run_plant(
    cli: &Cli,
    bin: &Path,
    instance: &str,
    seconds: f64,
    summary: &Path,
    hgrm: Option<&Path>,
) -> Result<RunSummary, String> {
    let mut cmd = Command::new(bin.join("plant-sim"));
    cmd.args(["run", "--pacing", "realtime", "--instance", instance])
        .args(["--cpu", &cli.plant_cpu.to_string()])
        .args(["--amplitude", &cli.amplitude.to_string()])
        .args(["--period", &cli.period.to_string()])
        .args(["--duration-s", &seconds.to_string()])
        .arg("--summary")
        .arg(summary)
        .stdout(Stdio::null());
    if cli.plant_rt_priority > 0 {
        cmd.args(["--rt-priority", &cli.plant_rt_priority.to_string()]);
    }
    if let Some(dir) = hgrm {
        cmd.arg("--hgrm-dir").arg(dir);
    }
    let status = cmd.status().map_err(|e| format!("plant-sim: {e}"))?;
    if !status.success() {
        return Err(format!("plant-sim run exited with {status}"));
    }
    let text =
        std::fs::read_to_string(summary).map_err(|e| format!("{}: {e}", summary.display()))?;
    serde_json::from_str(&text).map_err(|e| format!("{}: {e}", summary.display()))
}

/// The stages the cycle record gives per tick, split by whether a host stall
/// overlaps the tick's window (tick due − 1 ms .. command published).
struct RecordStages {
    wake: [Histogram<u64>; 2],
    update: [Histogram<u64>; 2],
    tick_to_command: [Histogram<u64>; 2],
    update_triggered: [Histogram<u64>; 2],
    stalled_ticks: u64,
    triggered: u64,
}

fn record_stages(cycles: &[Cycle], session: u64, stalls: &StallLog) -> RecordStages {
    let pair = || [histogram(), histogram()];
    let mut r = RecordStages {
        wake: pair(),
        update: pair(),
        tick_to_command: pair(),
        update_triggered: pair(),
        stalled_ticks: 0,
        triggered: 0,
    };
    for c in cycles.iter().filter(|c| c.plant_session == session) {
        let stalled = stalls.overlaps(
            c.tick_mono_ns.saturating_sub(1_000_000),
            c.command_publish_mono_ns,
        );
        r.stalled_ticks += u64::from(stalled);
        let record = |h: &mut [Histogram<u64>; 2], v: u64| {
            h[0].saturating_record(v.max(1));
            if !stalled {
                h[1].saturating_record(v.max(1));
            }
        };
        record(
            &mut r.wake,
            c.wake_mono_ns.saturating_sub(c.sample_publish_mono_ns),
        );
        record(&mut r.update, c.solve_time_ns);
        record(
            &mut r.tick_to_command,
            c.command_publish_mono_ns.saturating_sub(c.tick_mono_ns),
        );
        if c.triggered {
            r.triggered += 1;
            record(&mut r.update_triggered, c.solve_time_ns);
        }
    }
    r
}

fn table(report: &Report) -> String {
    let s = &report.stages;
    let mut out = format!(
        "{:<44} {:>7} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9}\n",
        "stage [µs]", "count", "p50", "p90", "p99", "p99.9", "p99.99", "max"
    );
    for (name, st) in [
        ("sensor publish → controller awake", &s.sensor_to_wake),
        (
            "  same, ticks without host stall",
            &s.sensor_to_wake_no_host_stall,
        ),
        ("control update (every decision tick)", &s.update),
        ("  same, triggered (NMPC) ticks", &s.update_triggered),
        ("  same, ticks without host stall", &s.update_no_host_stall),
        (
            "  triggered ticks without host stall",
            &s.update_triggered_no_host_stall,
        ),
        ("command publish → plant has it", &s.command_to_plant),
        ("end to end: tick due → plant has command", &s.end_to_end),
        (
            "service side: tick due → command published",
            &s.tick_to_command,
        ),
        (
            "  same, ticks without host stall",
            &s.tick_to_command_no_host_stall,
        ),
        (
            "transport floor: publish → awake (0 → 1)",
            &s.transport_floor,
        ),
        (
            "transport floor: publish → plant (1 → 0)",
            &s.transport_floor_return,
        ),
        (
            "transport floor: tick due → reply",
            &s.transport_floor_end_to_end,
        ),
    ] {
        out.push_str(&format!(
            "{:<44} {:>7} {:>9.1} {:>9.1} {:>9.1} {:>9.1} {:>9.1} {:>9.1}\n",
            name, st.count, st.p50, st.p90, st.p99, st.p999, st.p9999, st.max
        ));
    }
    out.push_str(&format!(
        "deadline misses {} (service {}, host stall {}, plant {}) of {} decision ticks; host stalls {} (longest {:.1} ms), own monitor {} (longest {:.1} ms); ticks touched by a stall {}\n",
        report.deadline_misses,
        report.deadline_misses_service,
        report.deadline_misses_host_stall,
        report.deadline_misses_plant,
        report.decision_ticks,
        report.host_stalls.count,
        report.host_stalls.longest_ms,
        report.host_stalls_own_monitor.count,
        report.host_stalls_own_monitor.longest_ms,
        report.ticks_with_host_stall
    ));
    for m in &report.service_misses {
        out.push_str(&format!("service-caused miss: {m}\n"));
    }
    out.push_str(&format!(
        "service wake-up over the bare transport: {:.2}× at p50, {:.2}× at p99; command hop over its floor: {:.2}× at p50\n",
        report.wakeup_overhead_p50, report.wakeup_overhead_p99, report.command_overhead_p50
    ));
    out.push_str(&format!(
        "machine: {}; tendond SCHED_FIFO: {}; CPU latency limit: {}; load {} → {}\n",
        report.machine,
        report.sched_fifo_service,
        report.cpu_latency_limit,
        report.load_average_start,
        report.load_average_end
    ));
    out
}

/// The folder of the binaries under test, checked.
fn binary_dir(cli: &Cli) -> Result<PathBuf, String> {
    let bin = match &cli.bin_dir {
        Some(d) => d.clone(),
        None => std::env::current_exe()
            .map_err(|e| e.to_string())?
            .parent()
            .ok_or("no folder of this binary")?
            .to_path_buf(),
    };
    for name in ["tendond", "plant-sim"] {
        if !bin.join(name).is_file() {
            return Err(format!(
                "{} not found: cargo build --release -p service -p plant-sim first",
                bin.join(name).display()
            ));
        }
    }
    Ok(bin)
}

/// Where one run of the benchmark writes, and its private iceoryx2 world.
struct Setup {
    bin: PathBuf,
    out: PathBuf,
    instance: String,
    root: String,
    prefix: String,
    ipc: IpcOptions,
    service_config: PathBuf,
    record: PathBuf,
    service_summary: PathBuf,
}

impl Setup {
    fn new(cli: &Cli) -> Result<Self, String> {
        let bin = binary_dir(cli)?;
        let out = cli.out.clone();
        for dir in [out.clone(), out.join("plant"), out.join("tendond")] {
            std::fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
        }
        let pid = std::process::id();
        let root = format!("/tmp/tendon-latency-{pid}/");
        let prefix = format!("iox2_lat{pid}_");
        let ipc = IpcOptions {
            root_path: Some(root.clone()),
            prefix: Some(prefix.clone()),
            ..IpcOptions::default()
        };
        // SAFETY: set before any thread of this process reads the environment.
        unsafe {
            std::env::set_var(protocol::ipc::ENV_ROOT_PATH, &root);
            std::env::set_var(protocol::ipc::ENV_PREFIX, &prefix);
        }
        let service_config = out.join("tendond.toml");
        std::fs::write(
            &service_config,
            format!(
                "[service]\ncpu_latency_limit_us = {}\n",
                tendond_latency_spelling(cli.cpu_latency_limit_us)
            ),
        )
        .map_err(|e| format!("{}: {e}", service_config.display()))?;
        Ok(Self {
            bin,
            instance: format!("latency{pid}"),
            root,
            prefix,
            ipc,
            service_config,
            record: out.join("tendond-cycles.csv"),
            service_summary: out.join("tendond-summary.json"),
            out,
        })
    }

    fn floor(&self, cli: &Cli) -> Result<FloorResult, String> {
        floor(
            cli,
            &self.ipc,
            &format!("{}-floor", self.instance),
            cli.floor_s / 2.0,
        )
    }
}

/// What the service run gave: the plant's summary and this process's own
/// stall monitor.
struct ServiceRun {
    plant: RunSummary,
    stalls: Arc<StallLog>,
    own_monitor: MonitorReport,
}

fn start_tendond(cli: &Cli, setup: &Setup) -> Result<Supervised, String> {
    let out = &setup.out;
    let mut command = Command::new(setup.bin.join("tendond"));
    command
        .args([
            "--instance",
            &setup.instance,
            "--cpu",
            &cli.service_cpu.to_string(),
        ])
        .arg("--config")
        .arg(&setup.service_config)
        .arg("--hgrm-dir")
        .arg(out.join("tendond"))
        .arg("--json-summary")
        .arg(&setup.service_summary)
        .arg("--record")
        .arg(&setup.record)
        .stdout(Stdio::null())
        .stderr(std::fs::File::create(out.join("tendond.log")).map_err(|e| e.to_string())?);
    Supervised::spawn("tendond", &mut command).map_err(|e| format!("tendond: {e}"))
}

/// tendond and the plant (warm-up, then the measured run), with this
/// process's stall monitor on the plant's core throughout.
fn run_service(cli: &Cli, setup: &Setup) -> Result<ServiceRun, String> {
    let stalls = StallLog::new(4096);
    let monitor = rt::monitor::spawn(
        stalls.clone(),
        MonitorConfig {
            period_ns: 1_000_000,
            stall_threshold_ns: 1_000_000,
            cpu: Some(cli.plant_cpu),
            fifo_priority: (cli.plant_rt_priority > 0).then_some(cli.plant_rt_priority + 1),
            fifo_required: false,
        },
    )
    .map_err(|e| format!("stall monitor: {e}"))?;
    let mut tendond = start_tendond(cli, setup)?;
    let (bin, instance, out) = (&setup.bin, &setup.instance, &setup.out);
    let plants = (|| {
        std::thread::sleep(Duration::from_millis(500));
        if cli.warmup_s > 0.0 {
            let warmup = out.join("plant-warmup.json");
            run_plant(cli, bin, instance, cli.warmup_s, &warmup, None)?;
        }
        let summary = out.join("plant-summary.json");
        let hgrm = out.join("plant");
        let view = cli
            .watch
            .map(|mode| bench::latency::watch::start(mode, bin, instance, out, cli.plant_cpu))
            .transpose()?;
        let recorder = cli
            .record
            .then(|| bench::latency::recorder::start(bin, instance, out, cli.plant_cpu))
            .transpose()?;
        let measured = run_plant(cli, bin, instance, cli.duration_s, &summary, Some(&hgrm));
        if let Some(v) = view {
            eprintln!("{}", v.stop());
        }
        if let Some(r) = recorder {
            eprintln!("{}", r.stop());
        }
        measured
    })();
    let service_status = tendond.stop(Duration::from_secs(10));
    stalls.request_stop();
    let own_monitor = monitor.join().map_err(|_| "the stall monitor panicked")?;
    let plant = plants?;
    let status = service_status.ok_or("tendond could not be reaped")?;
    if !status.success() {
        return Err(format!(
            "tendond exited with {status} (see {})",
            out.join("tendond.log").display()
        ));
    }
    Ok(ServiceRun {
        plant,
        stalls,
        own_monitor,
    })
}

/// The transport floor of both halves (before and after the service run) together.
struct Floor {
    wake: Histogram<u64>,
    back: Histogram<u64>,
    tick: Histogram<u64>,
}

impl Floor {
    fn pooled(before: &FloorResult, after: &FloorResult) -> Self {
        let mut f = Floor {
            wake: before.sensor_to_wake.clone(),
            back: before.command_to_plant.clone(),
            tick: before.tick_to_reply.clone(),
        };
        let _ = f.wake.add(&after.sensor_to_wake);
        let _ = f.back.add(&after.command_to_plant);
        let _ = f.tick.add(&after.tick_to_reply);
        f
    }
}

fn stages(rs: &RecordStages, plant: &RunSummary, floor: &Floor) -> Stages {
    let plant_stage = |key: &str| plant.latency_us.get(key).copied().unwrap_or_default();
    Stages {
        sensor_to_wake: Stage::of(&rs.wake[0]),
        update: Stage::of(&rs.update[0]),
        command_to_plant: plant_stage("command_to_plant"),
        end_to_end: plant_stage("end_to_end"),
        transport_floor: Stage::of(&floor.wake),
        transport_floor_return: Stage::of(&floor.back),
        transport_floor_end_to_end: Stage::of(&floor.tick),
        tick_to_command: Stage::of(&rs.tick_to_command[0]),
        sensor_to_wake_no_host_stall: Stage::of(&rs.wake[1]),
        update_no_host_stall: Stage::of(&rs.update[1]),
        tick_to_command_no_host_stall: Stage::of(&rs.tick_to_command[1]),
        update_triggered: Stage::of(&rs.update_triggered[0]),
        update_triggered_no_host_stall: Stage::of(&rs.update_triggered[1]),
    }
}

/// The .hgrm files of what this binary measured (the children wrote theirs)
/// and the percentile figure of all stages.
fn write_outputs(cli: &Cli, out: &Path, rs: &RecordStages, floor: &Floor) -> Result<(), String> {
    for (name, h) in [
        ("sensor_to_wake", &rs.wake[0]),
        ("update", &rs.update[0]),
        ("update_triggered", &rs.update_triggered[0]),
        ("tick_to_command", &rs.tick_to_command[0]),
        ("transport_floor", &floor.wake),
        ("transport_floor_return", &floor.back),
        ("transport_floor_end_to_end", &floor.tick),
    ] {
        rt::histograms::write_hgrm_file(out, name, h)
            .map_err(|e| format!("{}: {e}", out.join(format!("{name}.hgrm")).display()))?;
    }
    let plant_curve = |key: &str| {
        std::fs::read_to_string(out.join("plant").join(format!("{key}.hgrm")))
            .map(|t| read_hgrm(&t))
            .unwrap_or_default()
    };
    let figure = out.join("latency-percentiles.png");
    percentile_plot(
        &figure,
        &format!(
            "tendond + plant-sim, A = {}, T = {} s, {} s: latency by percentile",
            cli.amplitude, cli.period, cli.duration_s
        ),
        &[
            Line {
                label: "sensor publish → controller awake",
                points: percentile_curve(&rs.wake[0]),
            },
            Line {
                label: "control update",
                points: percentile_curve(&rs.update[0]),
            },
            Line {
                label: "command publish → plant",
                points: plant_curve("command_to_plant"),
            },
            Line {
                label: "end to end (tick due → plant has command)",
                points: plant_curve("end_to_end"),
            },
            Line {
                label: "transport floor 0 → 1 (publish → awake)",
                points: percentile_curve(&floor.wake),
            },
            Line {
                label: "transport floor 1 → 0",
                points: percentile_curve(&floor.back),
            },
        ],
    )
    .map_err(|e| e.to_string())
}

/// What tendond's summary says of its SCHED_FIFO and CPU latency request.
fn service_settings(
    cli: &Cli,
    service_summary: &Path,
    cpu_latency: Option<&rt::CpuLatencyRequest>,
) -> (String, String) {
    let service_json: serde_json::Value = std::fs::read_to_string(service_summary)
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok())
        .unwrap_or_default();
    let fifo = match service_json.pointer("/rt/fifo") {
        Some(v) if v.pointer("/state").and_then(|s| s.as_str()) == Some("done") => {
            format!("granted (priority {})", cli.service_rt_priority)
        }
        Some(v) => v.to_string(),
        None => "unknown".into(),
    };
    let limit = cli.cpu_latency_limit_us;
    let latency = match (cpu_latency, service_json.pointer("/cpu_latency/state")) {
        (None, _) => "none requested".into(),
        (Some(_), Some(state)) if state.as_str() == Some("done") => {
            format!("{limit} µs, held by this run and tendond")
        }
        (Some(_), other) => format!(
            "{limit} µs by this run; tendond: {}",
            other.map_or("unknown".into(), |v| v.to_string())
        ),
    };
    (fifo, latency)
}

fn run(cli: &Cli) -> Result<Report, String> {
    let setup = Setup::new(cli)?;
    let load_average_start = load_average();
    // Held to the end of the run, so the floor idles as the service run does.
    let cpu_latency = hold_cpu_latency_limit(cli.cpu_latency_limit_us)?;
    let floor_before = setup.floor(cli)?;
    let service = run_service(cli, &setup)?;
    let floor_after = setup.floor(cli)?;
    let _ = testkit::remove_prefix_leftovers(&setup.prefix);
    let _ = std::fs::remove_dir_all(&setup.root);
    let load_average_end = load_average();

    let floor = Floor::pooled(&floor_before, &floor_after);
    let record = &setup.record;
    let text = std::fs::read_to_string(record).map_err(|e| format!("{}: {e}", record.display()))?;
    let (cycles, _) = parse(&text)?;
    let plant = service.plant;
    let rs = record_stages(&cycles, plant.plant_session, &service.stalls);
    let stages = stages(&rs, &plant, &floor);
    write_outputs(cli, &setup.out, &rs, &floor)?;
    let (sched_fifo_service, cpu_latency_limit) =
        service_settings(cli, &setup.service_summary, cpu_latency.as_ref());

    let ratio = |a: f64, b: f64| if b > 0.0 { a / b } else { f64::NAN };
    let own = &service.own_monitor;
    let mut warnings = floor_before.warnings;
    warnings.extend(own.warnings.iter().cloned());
    warnings.extend(floor_after.warnings);
    warnings.dedup();
    Ok(Report {
        deadline_misses: plant.deadline_misses,
        deadline_misses_service: plant.deadline_misses_service,
        deadline_misses_host_stall: plant.deadline_misses_host_stall,
        deadline_misses_plant: plant.deadline_misses_plant,
        host_stalls: Count {
            count: plant.host_stalls,
            longest_ms: plant.longest_host_stall_ms,
        },
        host_stalls_own_monitor: Count {
            count: own.stalls,
            longest_ms: own.longest_stall_ns as f64 / 1e6,
        },
        ticks_with_host_stall: rs.stalled_ticks,
        service_misses: plant
            .misses
            .iter()
            .filter(|m| m.class == "service")
            .map(|m| format!("tick {} at {:.2} s: {}", m.tick, m.t_s, m.cause))
            .collect(),
        wakeup_overhead_p50: ratio(stages.sensor_to_wake.p50, stages.transport_floor.p50),
        wakeup_overhead_p99: ratio(stages.sensor_to_wake.p99, stages.transport_floor.p99),
        command_overhead_p50: ratio(
            stages.command_to_plant.p50,
            stages.transport_floor_return.p50,
        ),
        stages,
        decision_ticks: plant.decision_ticks,
        triggered_updates: rs.triggered,
        sched_fifo_service,
        cpu_latency_limit,
        plant_warnings: plant.warnings,
        warnings,
        floor_unanswered_ticks: floor_before.unanswered_ticks + floor_after.unanswered_ticks,
        machine: machine(),
        load_average_start,
        load_average_end,
        command_line: std::env::args().collect::<Vec<_>>().join(" "),
    })
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let started = now_ns();
    match run(&cli) {
        Ok(report) => {
            if cli.json {
                println!(
                    "{}",
                    serde_json::to_string_pretty(&report).expect("plain data")
                );
            } else {
                print!("{}", table(&report));
                println!(
                    "files in {} ({:.0} s)",
                    cli.out.display(),
                    (now_ns() - started) as f64 / 1e9
                );
            }
            let _ = std::fs::write(
                cli.out.join("latency.json"),
                serde_json::to_string_pretty(&report).expect("plain data"),
            );
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("tendon-latency: {e}");
            ExitCode::FAILURE
        }
    }
}
