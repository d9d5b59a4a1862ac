//! The paper's grid of hopping conditions (20 amplitudes × 16 periods), run in
//! parallel, one independent simulation per condition.

use model::Model;
use model::params::{ParamError, check_placed, parse_placed};
use model::rules::{Rule, broken, count_within, positive, relation};
use plant_sim::simulate::{Condition, ConditionError, RunSummary, Simulation, Timing};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::io::{self, Write};

/// The shape of every hop of the grid.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum HopShape {
    /// u = A · max(0, sin(2π t / T)).
    #[default]
    HalfSine,
}

/// An inclusive arithmetic range `start, start + step, …, stop`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GridRange {
    pub start: f64,
    pub stop: f64,
    pub step: f64,
}

impl GridRange {
    /// The values of the range; rounding keeps 0.05-steps free of 0.30000000000000004.
    pub fn values(&self) -> Vec<f64> {
        let count = ((self.stop - self.start) / self.step + 1e-9).floor() as usize + 1;
        (0..count)
            .map(|i| ((self.start + i as f64 * self.step) * 1e9).round() / 1e9)
            .collect()
    }
}

/// The paper's grid of hopping conditions.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ExcitationGrid {
    pub shape: HopShape,
    pub amplitudes: GridRange,
    /// Periods T [s].
    pub periods: GridRange,
    pub hops: u32,
}

impl Default for ExcitationGrid {
    fn default() -> Self {
        Self {
            shape: HopShape::HalfSine,
            amplitudes: GridRange {
                start: 0.05,
                stop: 1.0,
                step: 0.05,
            },
            periods: GridRange {
                start: 0.25,
                stop: 1.0,
                step: 0.05,
            },
            hops: 10,
        }
    }
}

/// What the studies read of a parameter file: its `[excitation]` table
/// (the physics and control read the others).
#[derive(Deserialize, Default)]
#[serde(default)]
struct GridTable {
    excitation: ExcitationGrid,
}

impl ExcitationGrid {
    /// The `[excitation]` table of a parameter file; errors name the key and its line.
    pub fn from_toml_str(text: &str, path: &str) -> Result<Self, ParamError> {
        let grid = parse_placed::<GridTable>(text, path)?.excitation;
        check_placed(text, path, &broken(&[("", &grid.rules())]))?;
        Ok(grid)
    }

    fn rules(&self) -> [Rule; 9] {
        let amplitudes = self.amplitudes.rules(
            "excitation.amplitudes",
            1.0,
            "stop must be in [start, 1] (excitation is at most 1)",
        );
        let periods = self.periods.rules(
            "excitation.periods",
            100.0,
            "stop must be in [start, 100] s",
        );
        let [a_start, a_step, a_stop, a_count] = amplitudes;
        let [p_start, p_step, p_stop, p_count] = periods;
        let hops = count_within(
            "excitation.hops",
            self.hops.into(),
            1,
            10_000,
            "must be in 1..=10000",
        );
        [
            a_start, a_step, a_stop, p_start, p_step, p_stop, a_count, p_count, hops,
        ]
    }
}

impl GridRange {
    /// The range's rules as the file key `key`: start and step > 0, stop in
    /// [start, `max`], and at most 10000 values (reported after the bounds
    /// of every range).
    fn rules(&self, key: &'static str, max: f64, stop_rule: &'static str) -> [Rule; 4] {
        let r = self;
        [
            positive(key, r.start),
            positive(key, r.step),
            relation(key, r.stop, r.stop >= r.start && r.stop <= max, stop_rule),
            relation(
                key,
                r.step,
                (r.stop - r.start) / r.step <= 1e4,
                "at most 10000 grid values",
            ),
        ]
    }
}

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

    const DEPLOYED: &str = include_str!("../../deploy/params.toml");

    #[test]
    fn the_deployed_grid_is_the_default_and_bad_values_are_named() {
        let grid = ExcitationGrid::from_toml_str(DEPLOYED, "p.toml").unwrap();
        assert_eq!(grid, ExcitationGrid::default());
        let at = |line: &str| {
            1 + DEPLOYED[..DEPLOYED.find(line).unwrap()]
                .matches('\n')
                .count()
        };
        for (line, replacement, key) in [
            ("hops = 10", "hops = 0", "excitation.hops"),
            (
                "shape = \"half-sine\"",
                "shape = \"square\"",
                "excitation.shape",
            ),
        ] {
            let text = DEPLOYED.replacen(line, replacement, 1);
            let message = ExcitationGrid::from_toml_str(&text, "p.toml")
                .unwrap_err()
                .to_string();
            assert!(
                message.contains(key) && message.contains(&format!("line {}", at(line))),
                "{message}"
            );
        }
    }

    #[test]
    fn the_default_grid_is_the_papers() {
        let grid = Grid::from_params(&ExcitationGrid::default());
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
        let model = Model::new(&model::Params::default());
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
