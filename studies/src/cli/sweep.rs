//! `tendon-study sweep`: the paper's unassisted grid (its Fig. 5a) on all cores.

use super::{CliError, PlantArgs, parallel};
use crate::plot::{self, Contour, HeatMap};
use crate::sweep::{self, ExcitationGrid, Grid};
use clap::Args;
use std::io::BufWriter;
use std::path::PathBuf;
use std::time::Instant;

#[derive(Debug, Clone, Args)]
pub struct SweepArgs {
    /// Folder for unassisted.csv and unassisted-max-peak.png (created if missing).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Hops per condition (defaults to excitation.hops).
    #[arg(long, value_name = "N")]
    pub hops: Option<usize>,
    /// Worker threads (defaults to one per core).
    #[arg(long, value_name = "N")]
    pub jobs: Option<usize>,
    #[command(flatten)]
    pub plant: PlantArgs,
}

pub fn run(args: &SweepArgs) -> Result<(), CliError> {
    let plant = args.plant.load()?;
    let mut grid = Grid::from_params(&grid_of(args.plant.params.as_deref())?);
    if let Some(hops) = args.hops {
        grid.hops = hops;
    }
    std::fs::create_dir_all(&args.out).map_err(CliError::io(&args.out))?;
    let conditions = grid.amplitudes.len() * grid.periods_s.len();
    let progress = parallel::progress_bar(conditions, "conditions");
    let pool = parallel::thread_pool(args.jobs)?;
    let started = Instant::now();
    let runs = pool
        .install(|| sweep::run_unassisted(&plant.model, &grid, plant.timing, || progress.inc(1)))?;
    let wall_s = started.elapsed().as_secs_f64();
    progress.finish_and_clear();

    let csv_path = args.out.join("unassisted.csv");
    let file = std::fs::File::create(&csv_path).map_err(CliError::io(&csv_path))?;
    sweep::write_csv(BufWriter::new(file), grid.hops, &runs).map_err(CliError::io(&csv_path))?;

    let threshold_n = plant.limits.threshold_n;
    let png_path = args.out.join("unassisted-max-peak.png");
    let values = sweep::max_peak_grid(&grid, &runs);
    let contours = [Contour {
        level: threshold_n,
        label: format!("{threshold_n} N threshold"),
    }];
    plot::heat_map(
        &png_path,
        &HeatMap {
            title: &format!(
                "Unassisted hopping: max peak tendon force over {} hops",
                grid.hops
            ),
            x_label: "hop period T [s]",
            y_label: "excitation amplitude A",
            value_label: "max peak tendon force [N]",
            xs: &grid.periods_s,
            ys: &grid.amplitudes,
            values: &values,
            contours: &contours,
        },
    )?;

    let above = runs.iter().filter(|r| r.max_peak_n > threshold_n).count();
    let highest = runs.iter().map(|r| r.max_peak_n).fold(0.0, f64::max);
    println!(
        "{conditions} conditions × {} hops in {wall_s:.2} s on {} threads",
        grid.hops,
        pool.current_num_threads()
    );
    println!(
        "{above} conditions exceed {threshold_n} N unassisted; highest max peak {highest:.1} N"
    );
    println!("wrote {} and {}", csv_path.display(), png_path.display());
    Ok(())
}

/// The `[excitation]` table of the parameter file (the reference grid without one).
fn grid_of(path: Option<&std::path::Path>) -> Result<ExcitationGrid, CliError> {
    let Some(path) = path else {
        return Ok(ExcitationGrid::default());
    };
    let text = std::fs::read_to_string(path).map_err(CliError::io(path))?;
    ExcitationGrid::from_toml_str(&text, &path.display().to_string())
        .map_err(|e| CliError::Plant(e.into()))
}
