//! `tendon-study reproduce`: the paper's whole validation protocol, its tables
//! and figures, on all cores.

use super::{CliError, parallel};
use crate::reproduce::{self, Experiment, figures, report};
use crate::sweep::{ExcitationGrid, Grid};
use clap::Args;
use std::io::BufWriter;
use std::path::PathBuf;

#[derive(Debug, Clone, Args)]
pub struct ReproduceArgs {
    /// Folder for the CSVs, report.md and the figures (created if missing).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Take every K-th amplitude and period of the grid (1 = the paper's 20 × 16).
    #[arg(long, value_name = "K", default_value_t = 1)]
    pub grid_stride: usize,
    /// Worker threads (defaults to one per core).
    #[arg(long, value_name = "N")]
    pub jobs: Option<usize>,
}

fn stride(values: &[f64], k: usize) -> Vec<f64> {
    // Keep the last value (the hardest amplitude, the longest period) in any stride.
    let mut kept: Vec<f64> = values.iter().rev().step_by(k).copied().collect();
    kept.reverse();
    kept
}

pub fn run(args: &ReproduceArgs) -> Result<(), CliError> {
    if args.grid_stride == 0 {
        return Err(CliError::argument(
            "grid-stride",
            "0".into(),
            "must be at least 1",
        ));
    }
    let mut grid = Grid::from_params(&ExcitationGrid::default());
    grid.amplitudes = stride(&grid.amplitudes, args.grid_stride);
    grid.periods_s = stride(&grid.periods_s, args.grid_stride);
    std::fs::create_dir_all(&args.out).map_err(CliError::io(&args.out))?;

    let experiments = Experiment::protocol();
    let jobs = reproduce::job_count(&grid, &experiments);
    let progress = parallel::progress_bar(jobs, "closed-loop runs");
    let pool = parallel::thread_pool(args.jobs)?;
    let reproduction = pool
        .install(|| reproduce::run_protocol(&grid, &experiments, || progress.inc(1)))
        .map_err(CliError::closed_loop(REFUSED))?;
    progress.finish_and_clear();

    for runs in &reproduction.experiments {
        let path = args.out.join(format!("{}.csv", runs.experiment.name()));
        let file = std::fs::File::create(&path).map_err(CliError::io(&path))?;
        reproduce::write_csv(BufWriter::new(file), runs).map_err(CliError::io(&path))?;
    }
    figures::contour_panels(&reproduction, &args.out)?;
    figures::time_series(&args.out, reproduction.threshold_n).map_err(figure_failed)?;
    figures::sensitivity(&reproduction, &args.out)?;
    let person = pool
        .install(reproduce::person::run_study)
        .map_err(CliError::closed_loop(REFUSED))?;
    reproduce::person::prediction_figure(&args.out).map_err(figure_failed)?;
    let device = pool
        .install(reproduce::device::run_study)
        .map_err(CliError::closed_loop(REFUSED))?;
    reproduce::device::one_hop_figure(&args.out, reproduction.threshold_n)
        .map_err(figure_failed)?;

    let facts = report::RunFacts {
        command: if args.grid_stride == 1 {
            "tendon-study reproduce --out DIR".to_owned()
        } else {
            format!(
                "tendon-study reproduce --out DIR --grid-stride {}",
                args.grid_stride
            )
        },
        machine: machine_description(),
    };
    let md = report::markdown(&reproduction, &facts)
        + &reproduce::person::markdown(&person)
        + &reproduce::device::markdown(&device);
    let path = args.out.join("report.md");
    std::fs::write(&path, &md).map_err(CliError::io(&path))?;

    let nmpc = report::table_stats(
        &reproduction,
        Experiment::Grid(control::ControllerKind::Nmpc),
    );
    println!(
        "{} closed-loop runs in {:.0} s; NMPC over the conditions above the threshold: {}",
        jobs,
        reproduction.wall_time_s,
        nmpc.map_or("no condition above the threshold".to_owned(), |s| format!(
            "max {:.1} N, median {:.1} N, STD {:.1} N, NRMSE {:.2} %",
            s.max_n,
            s.median_n,
            s.std_n,
            s.nrmse * 100.0
        ))
    );
    println!("report: {}", path.display());
    Ok(())
}

/// Why a closed loop of the reproduction could not start.
const REFUSED: &str = "the reference controller configuration was refused";

/// A figure that could not be drawn, or whose runs could not start.
fn figure_failed(e: figures::FigureError) -> CliError {
    match e {
        figures::FigureError::Plot(p) => CliError::Plot(p),
        figures::FigureError::Run(r) => CliError::closed_loop(REFUSED)(r),
    }
}

/// Cores and kernel, for the report's header.
fn machine_description() -> String {
    let m = testkit::Machine::read();
    format!(
        "{} cores ({}), Linux {}",
        m.logical_cpus,
        m.cpu_model.as_deref().unwrap_or("unknown CPU"),
        m.kernel.as_deref().unwrap_or("unknown kernel")
    )
}
