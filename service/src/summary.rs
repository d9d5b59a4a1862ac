//! What the daemon leaves at exit: the latency table, the .hgrm files, the
//! cycle record as CSV and a JSON summary (for the demo and the tests).

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use control::ControllerKind;
use protocol::ServiceNames;
use tracing::{error, info};

use crate::control_loop::LoopOutcome;
use crate::histograms::{StageHistograms, export_hgrm_files, summary_table};
use crate::status;
use rt::histograms::StageSummary;
use rt::{Outcome, RtReport};

/// Where the exit artefacts go (from the command line).
pub struct Outputs {
    pub hgrm_dir: Option<PathBuf>,
    pub record: Option<PathBuf>,
    pub json_summary: Option<PathBuf>,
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
    cpu_latency: &'a Outcome,
    record_file: Option<String>,
    recorded_cycles: usize,
    hgrm_files: Vec<String>,
}

#[allow(clippy::too_many_arguments)]
pub fn finish(
    cli: &Outputs,
    names: &ServiceNames,
    kind: ControllerKind,
    h: &StageHistograms,
    outcome: &LoopOutcome,
    counters: &status::CounterSnapshot,
    rt_report: &RtReport,
    mlock: &Outcome,
    cpu_latency: &Outcome,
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
        cpu_latency,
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
