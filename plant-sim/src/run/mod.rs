//! `plant-sim run`: the plant as a process, talking to `tendond` over
//! iceoryx2 shared memory.
//!
//! Three threads: the plant loop ([`plant_loop`], owns the ports), the stall
//! monitor (`rt::monitor`), and the main thread, which prints the loop's rare
//! events as they happen and writes the summary at the end.
//!
//! | file | what |
//! |---|---|
//! | [`args`] | options and their checks |
//! | [`pacing`] | realtime or lockstep, and the clock and thread knobs from `rt` |
//! | [`plant`] | the person, advanced one sample at a time |
//! | [`plant_loop`] | the person behind a device link: publish, integrate, pace |
//! | [`ports`] | the device link and the oracle profile publisher |
//! | [`misses`] | each deadline miss classified: service, host stall or plant |
//! | [`deadline`] | the device crate's watchdog (ticks, controller lost and back) |
//! | [`faults`] | corrupted samples and plant stalls for tests |
//! | [`latency`] | the stages of the latency histograms |
//! | [`summary`] | the JSON and text report |

pub mod args;
pub use device::watchdog as deadline;
pub mod events;
pub mod faults;
pub mod latency;
pub mod misses;
pub mod pacing;
pub mod plant;
pub mod plant_loop;
pub mod ports;
pub mod summary;

pub use args::RunArgs;
pub use summary::RunSummary;

use crate::trace::TraceWriter;
use events::EventLog;
use latency::Stage;
use plant_loop::{LoopOutput, REJECT_REASONS};
use rt::histograms::{Percentiles, new_histogram, write_hgrm_file};
use rt::monitor::{self, MonitorReport, StallLog, Stalls};
use rt::signals;
use std::io::BufWriter;
use std::path::Path;
use std::sync::Arc;
use std::time::Duration;

/// Why `plant-sim run` could not run.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    #[error(transparent)]
    Args(#[from] args::ArgError),
    #[error(transparent)]
    Loop(#[from] plant_loop::LoopError),
    #[error("cannot start the {what} thread: {source}")]
    Thread {
        what: &'static str,
        source: std::io::Error,
    },
    #[error("cannot install the SIGINT/SIGTERM handler: {0}")]
    Signals(std::io::Error),
    #[error("the plant thread panicked")]
    Panicked,
    #[error("{path}: {source}")]
    Write {
        path: String,
        source: std::io::Error,
    },
}

fn write_error(path: &Path) -> impl FnOnce(std::io::Error) -> RunError + '_ {
    move |source| RunError::Write {
        path: path.display().to_string(),
        source,
    }
}

/// Runs the plant process until the duration has passed or SIGINT/SIGTERM.
pub fn run(args: &RunArgs) -> Result<(), RunError> {
    let checked = args.check()?;
    // No SA_RESTART: a blocking wait returns EINTR and the loop stops at once.
    signals::install(signals::Handlers {
        export_on_sigusr1: false,
        restart_interrupted_calls: false,
    })
    .map_err(RunError::Signals)?;

    // One stall monitor per watched CPU, each with its own log.
    let mut logs = Vec::new();
    let mut monitors = Vec::new();
    for config in &checked.monitors {
        let log = StallLog::new(1024);
        let handle = monitor::spawn(log.clone(), *config).map_err(|source| RunError::Thread {
            what: "monitor",
            source,
        })?;
        logs.push(log);
        monitors.push(handle);
    }
    let stalls = Stalls::new(logs);

    let log = Arc::new(EventLog::new(1024));
    let plan = checked.plan.clone();
    let model = checked.model.clone();
    let (loop_log, loop_stalls) = (log.clone(), stalls.clone());
    let plant = std::thread::Builder::new()
        .name("plant".into())
        .spawn(move || plant_loop::run(&plan, &model, loop_stalls, loop_log))
        .map_err(|source| RunError::Thread {
            what: "plant",
            source,
        })?;

    // Live report of the loop's rare events, off the loop's thread.
    let mut next = 0;
    while !plant.is_finished() {
        std::thread::sleep(Duration::from_millis(20));
        next = log.read_from(next, |e| eprintln!("plant-sim: {e}"));
    }
    let output = plant.join().map_err(|_| RunError::Panicked);
    log.read_from(next, |e| eprintln!("plant-sim: {e}"));
    stalls.request_stop();
    let reports = monitors
        .into_iter()
        .map(|m| m.join().map_err(|_| RunError::Panicked))
        .collect::<Result<Vec<_>, _>>()?;
    let output = output??;
    let report = merge_reports(&reports);

    let mut summary = summarize(args, &checked, &output, &report);
    summary.monitors = reports.iter().map(summary::MonitorSummary::of).collect();
    if let Some(path) = &args.trace {
        write_trace(path, &output, args.trace_every)?;
    }
    if let Some(dir) = &args.hgrm_dir {
        rt::histograms::export_hgrm_files(&output.stages, dir, "").map_err(write_error(dir))?;
        write_hgrm_file(dir, "monitor_lateness", &report.lateness).map_err(write_error(dir))?;
        for r in reports.iter().filter(|r| r.active) {
            if let Some(cpu) = r.cpu {
                let name = format!("monitor_lateness_cpu{cpu}");
                write_hgrm_file(dir, &name, &r.lateness).map_err(write_error(dir))?;
            }
        }
    }
    let json = serde_json::to_string_pretty(&summary).expect("plain data serializes");
    if let Some(path) = &args.summary {
        std::fs::write(path, format!("{json}\n")).map_err(write_error(path))?;
    }
    if args.json {
        println!("{json}");
    } else {
        print!("{}", summary.to_text());
    }
    Ok(())
}

/// All monitors as one: their lateness pooled, a stall counted once (the
/// monitor that saw most), the longest of any.
fn merge_reports(reports: &[MonitorReport]) -> MonitorReport {
    let mut lateness = new_histogram();
    let active: Vec<&MonitorReport> = reports.iter().filter(|r| r.active).collect();
    for r in &active {
        let _ = lateness.add(&r.lateness);
    }
    MonitorReport {
        lateness,
        stalls: active.iter().map(|r| r.stalls).max().unwrap_or(0),
        longest_stall_ns: active.iter().map(|r| r.longest_stall_ns).max().unwrap_or(0),
        stalled_ns: active.iter().map(|r| r.stalled_ns).max().unwrap_or(0),
        cpu: None,
        active: !active.is_empty(),
        warnings: reports
            .iter()
            .flat_map(|r| r.warnings.iter().cloned())
            .collect(),
    }
}

fn write_trace(path: &Path, output: &LoopOutput, every: usize) -> Result<(), RunError> {
    let file = std::fs::File::create(path).map_err(write_error(path))?;
    let mut trace = TraceWriter::new(BufWriter::new(file), every).map_err(write_error(path))?;
    for s in &output.trace {
        trace.record(s);
    }
    trace.finish().map_err(write_error(path))
}

fn summarize(
    args: &RunArgs,
    checked: &args::Checked,
    out: &LoopOutput,
    report: &monitor::MonitorReport,
) -> RunSummary {
    let (c, m) = (&out.link, &out.miss_counts);
    let plan = &checked.plan;
    let peaks = &out.hop_peaks_n;
    RunSummary {
        pacing: plan.pacing,
        instance: plan.instance.clone(),
        plant_session: out.plant_session,
        amplitude: args.amplitude,
        period_s: args.period,
        duration_s: args.duration_s,
        sample_hz: args.sample_hz,
        plant_time_s: out.plant_time_s,
        stop_reason: out.stop_reason.clone(),
        samples_published: c.samples_published,
        publish_failures: c.publish_failures,
        decision_ticks: c.decision_ticks,
        ticks_on_time: c.ticks_on_time,
        ticks_before_controller: c.ticks_before_controller,
        ticks_unresolved: out.ticks_unresolved,
        deadline_misses: c.misses,
        deadline_misses_service: m.service,
        deadline_misses_host_stall: m.host_stall,
        deadline_misses_plant: m.plant,
        late_commands: c.late_commands,
        commands_received: c.commands_received,
        commands_rejected: c.commands_rejected,
        commands_rejected_by_reason: nonzero_by_reason(&REJECT_REASONS, &c.rejected_by_reason),
        commands_unauthorized: c.commands_unauthorized,
        command_publishers_refused_by_reason: nonzero_by_reason(
            &device::PUBLISHER_REFUSAL_REASONS,
            &c.publishers_refused_by_reason,
        ),
        command_publisher_refused: out.command_publisher_refused.clone(),
        commands_out_of_order: c.commands_out_of_order + c.commands_wrong_tick,
        command_force_min_n: c.command_force_min_n,
        command_force_max_n: c.command_force_max_n,
        controller_seen: out.controller_seen,
        controller_lost_events: c.controller_lost_events,
        controller_episodes: out.episodes.clone(),
        misses: miss_records(out, plan.watch.zoh_ns),
        host_stalls: report.stalls,
        longest_host_stall_ms: report.longest_stall_ns as f64 / 1e6,
        host_stalled_ms: report.stalled_ns as f64 / 1e6,
        monitors: Vec::new(),
        hop_peaks_n: peaks.clone(),
        hop_start_s: out.hop_start_s.clone(),
        mean_actuator_force_before_start_n: out.mean_actuator_force_before_start_n,
        excitation_source: args.excitation_source.as_str().to_owned(),
        max_peak_n: peaks.iter().copied().fold(0.0, f64::max),
        max_peak_after_first_hop_n: crate::simulate::max_after_first_hop_n(peaks),
        hops_with_host_stall_misses: out.hops_with_host_stall_misses.clone(),
        max_actuator_force_n: out.actuator_peak_n,
        mean_actuator_force_n: out.actuator_mean_n,
        actuator: Some(checked.actuator),
        emg: Some(checked.emg),
        latency_us: latency_us(out, report),
        faults: plan.faults.clone(),
        faults_injected: out.faults_injected,
        stall: plan.stall,
        trace: args.trace.as_ref().map(|p| p.display().to_string()),
        hgrm_dir: args.hgrm_dir.as_ref().map(|p| p.display().to_string()),
        warnings: warnings(out, report),
    }
}

/// Every stage's latency percentiles, and the stall monitors' lateness.
fn latency_us(
    out: &LoopOutput,
    report: &monitor::MonitorReport,
) -> std::collections::BTreeMap<String, Percentiles> {
    let mut latency_us: std::collections::BTreeMap<String, Percentiles> = Stage::ALL
        .iter()
        .map(|s| (s.key().to_owned(), Percentiles::of(out.stages.get(*s))))
        .collect();
    latency_us.insert(
        "monitor_lateness".to_owned(),
        Percentiles::of(&report.lateness),
    );
    latency_us
}

/// The reasons whose count is not zero, with their counts.
fn nonzero_by_reason(reasons: &[&str], counts: &[u64]) -> std::collections::BTreeMap<String, u64> {
    reasons
        .iter()
        .zip(counts)
        .filter(|(_, n)| **n > 0)
        .map(|(k, n)| ((*k).to_owned(), *n))
        .collect()
}

/// The missed ticks, each with its time on the plant's clock.
fn miss_records(out: &LoopOutput, zoh_ns: u64) -> Vec<summary::MissRecord> {
    out.misses
        .iter()
        .map(|m| summary::MissRecord {
            tick: m.tick,
            t_s: m.tick as f64 * zoh_ns as f64 / 1e9,
            class: m.class.to_owned(),
            cause: m.cause.to_owned(),
        })
        .collect()
}

/// The monitors' and the loop's warnings, and what the counters warn of.
fn warnings(out: &LoopOutput, report: &monitor::MonitorReport) -> Vec<String> {
    let c = &out.link;
    let mut warnings = report.warnings.clone();
    warnings.extend(out.warnings.iter().cloned());
    if let Some(refused) = &out.command_publisher_refused {
        warnings.push(format!(
            "{} commands of a refused publisher dropped; last refused: {refused}",
            c.commands_unauthorized
        ));
    }
    if c.receive_errors > 0 {
        warnings.push(format!("{} command receive errors", c.receive_errors));
    }
    warnings
}
