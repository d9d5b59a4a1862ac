//! The paper's grid of hopping conditions (20 amplitudes × 16 periods), run in
//! parallel, one independent simulation per condition.

use model::Model;
use model::params::ExcitationGrid;
use plant_sim::simulate::{Condition, ConditionError, RunSummary, Simulation, Timing};
use rayon::prelude::*;
use std::io::{self, Write};

/// The conditions of a sweep.
#[derive(Debug, Clone, PartialEq)]
pub struct Grid {
    pub amplitudes: Vec<f64>,
    pub periods_s: Vec<f64>,
    pub hops: usize,
}

impl Grid {
    /// The grid a parameter set names (`[excitation]`).
    pub fn from_params(grid: &ExcitationGrid) -> Self {
        Self {
            amplitudes: grid.amplitudes.values(),
            periods_s: grid.periods.values(),
            hops: grid.hops as usize,
        }
    }

    /// Every condition, amplitude-major (the order of the CSV rows).
    pub fn conditions(&self) -> Vec<Condition> {
        self.amplitudes
            .iter()
            .flat_map(|&a| {
                self.periods_s
                    .iter()
                    .map(move |&t| Condition::new(a, t, self.hops))
            })
            .collect()
    }
}

/// Runs every condition open loop on all cores; results are in the order of
/// `Grid::conditions`. `done` is called once per finished condition (progress).
pub fn run_unassisted(
    model: &Model,
    grid: &Grid,
    timing: Timing,
    done: impl Fn() + Sync,
) -> Result<Vec<RunSummary>, ConditionError> {
    let simulations = grid
        .conditions()
        .into_iter()
        .map(|c| Simulation::new(model, c, timing))
        .collect::<Result<Vec<_>, _>>()?;
    Ok(simulations
        .par_iter()
        .map(|sim| {
            let run = sim.run_open_loop(|_| {});
            done();
            run
        })
        .collect())
}

/// One row per condition: amplitude, period_s, peak_hop_1_n..peak_hop_N_n, max_peak_n.
pub fn write_csv(mut out: impl Write, hops: usize, runs: &[RunSummary]) -> io::Result<()> {
    let hop_columns: Vec<String> = (1..=hops).map(|k| format!("peak_hop_{k}_n")).collect();
    writeln!(
        out,
        "amplitude,period_s,{},max_peak_n",
        hop_columns.join(",")
    )?;
    for run in runs {
        let peaks: Vec<String> = run.hop_peaks_n.iter().map(|p| format!("{p:.3}")).collect();
        writeln!(
            out,
            "{},{},{},{:.3}",
            run.condition.amplitude,
            run.condition.period_s,
            peaks.join(","),
            run.max_peak_n
        )?;
    }
    out.flush()
}

/// The max peak on the (period, amplitude) plane: `values[ia * periods + it]`.
pub fn max_peak_grid(grid: &Grid, runs: &[RunSummary]) -> Vec<f64> {
    // `runs` is amplitude-major, which is already the heat map's row order.
    debug_assert_eq!(runs.len(), grid.amplitudes.len() * grid.periods_s.len());
    runs.iter().map(|r| r.max_peak_n).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use model::Params;

    #[test]
    fn the_default_grid_is_the_papers() {
        let grid = Grid::from_params(&Params::default().excitation);
        assert_eq!(grid.amplitudes.len(), 20);
        assert_eq!(grid.periods_s.len(), 16);
        assert_eq!(grid.amplitudes[0], 0.05);
        assert_eq!(grid.amplitudes[19], 1.0);
        assert_eq!(grid.periods_s[5], 0.5);
        assert_eq!(grid.hops, 10);
        assert_eq!(grid.conditions().len(), 320);
    }

    #[test]
    fn a_small_sweep_matches_single_runs_and_writes_a_row_each() {
        let model = Model::new(&Params::default());
        let grid = Grid {
            amplitudes: vec![0.05, 1.0],
            periods_s: vec![0.25, 0.4],
            hops: 3,
        };
        let timing = Timing {
            dt_s: 0.00025,
            zoh_s: 0.01,
        };
        let count = std::sync::atomic::AtomicUsize::new(0);
        let runs = run_unassisted(&model, &grid, timing, || {
            count.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        })
        .unwrap();
        assert_eq!(count.into_inner(), 4);
        let single = Simulation::new(&model, Condition::new(1.0, 0.4, 3), timing)
            .unwrap()
            .run_open_loop(|_| {});
        assert_eq!(runs[3], single);
        let mut csv = Vec::new();
        write_csv(&mut csv, 3, &runs).unwrap();
        let text = String::from_utf8(csv).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(
            lines[0],
            "amplitude,period_s,peak_hop_1_n,peak_hop_2_n,peak_hop_3_n,max_peak_n"
        );
        assert_eq!(lines.len(), 5);
        assert!(lines[4].starts_with("1,0.4,1902."), "{}", lines[4]);
        assert_eq!(max_peak_grid(&grid, &runs).len(), 4);
    }
}
