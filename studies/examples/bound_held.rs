//! Whether the NMPC holds the 3000 N bound on every hop (issue 26, item 5):
//! Table I's 320 conditions and the hidden conditions between its grid
//! points, under the paper's protocol (ideal actuator, oracle, configured
//! mass). Prints the largest hop of each set, Table I's pooled statistics
//! and the triggered update time over the grid.
//!
//! `cargo run --release -p studies --example bound_held`
//! (`-- --table-only` skips the hidden conditions; `-- --fine` adds the
//! quarter steps, 0.0125 apart, about 1400 conditions more).

use control::ControllerKind;
use plant_sim::closed_loop::ClosedLoopRun;
use studies::reproduce::{self, Experiment, Reproduction, report};
use studies::sweep::{ExcitationGrid, Grid};

/// Off-grid amplitudes and periods: halfway between Table I's 0.05 steps,
/// from the lowest amplitude that triggers the NMPC (0.4).
fn hidden_grids(hops: usize) -> Vec<Grid> {
    let between = |from: f64, to: f64| -> Vec<f64> {
        let count = ((to - from) / 0.05).round() as usize;
        (0..count).map(|i| from + 0.025 + 0.05 * i as f64).collect()
    };
    let table = ExcitationGrid::default();
    let all_periods: Vec<f64> = (0..=30).map(|i| 0.25 + 0.025 * i as f64).collect();
    let grid_amplitudes: Vec<f64> = table
        .amplitudes
        .values()
        .into_iter()
        .filter(|a| *a >= 0.4 - 1e-9)
        .collect();
    vec![
        Grid {
            amplitudes: between(0.4, 1.0),
            periods_s: all_periods,
            hops,
        },
        Grid {
            amplitudes: grid_amplitudes,
            periods_s: between(0.25, 1.0),
            hops,
        },
    ]
}

/// Amplitudes and periods a quarter of Table I's steps off its grid.
fn fine_grid(hops: usize) -> Grid {
    let quarters = |from: f64, count: usize| -> Vec<f64> {
        (0..count)
            .flat_map(|i| [0.0125, 0.0375].map(|d| from + d + 0.05 * i as f64))
            .collect()
    };
    Grid {
        amplitudes: quarters(0.4, 12),
        periods_s: quarters(0.25, 15),
        hops,
    }
}

/// The largest hop of any run, with its condition and hop number.
fn worst_hop(runs: &[ClosedLoopRun]) -> (f64, f64, f64, usize, usize) {
    let mut worst = (f64::NEG_INFINITY, 0.0, 0.0, 0, 0);
    let mut above = 0;
    for run in runs {
        for (k, &peak) in run.summary.hop_peaks_n.iter().enumerate() {
            above += usize::from(peak > 3000.0);
            if peak > worst.0 {
                let c = run.summary.condition;
                worst = (peak, c.amplitude, c.period_s, k + 1, 0);
            }
        }
    }
    worst.4 = above;
    worst
}

fn nmpc_runs(r: &Reproduction) -> &[ClosedLoopRun] {
    &r.runs(Experiment::Grid(ControllerKind::Nmpc))
        .expect("the NMPC ran")
        .runs
}

fn print_worst(label: &str, runs: &[ClosedLoopRun]) {
    let mut hops: Vec<(f64, f64, f64, usize)> = runs
        .iter()
        .flat_map(|run| {
            let c = run.summary.condition;
            let hops = run.summary.hop_peaks_n.iter().enumerate();
            hops.map(move |(k, &p)| (p, c.amplitude, c.period_s, k + 1))
        })
        .collect();
    hops.sort_by(|a, b| b.0.total_cmp(&a.0));
    for (p, a, t, k) in &hops[..8] {
        println!("  {p:.2} N at A = {a:.3}, T = {t:.3} s, hop {k}");
    }
    let (peak, a, t, hop, above) = worst_hop(runs);
    println!(
        "{label}: {} conditions, max hop {peak:.2} N (A = {a}, T = {t} s, hop {hop}), {above} hops above 3000.0 N",
        runs.len()
    );
}

fn main() {
    let table_only = std::env::args().any(|a| a == "--table-only");
    let table = Grid::from_params(&ExcitationGrid::default());
    let experiments = [
        Experiment::Grid(ControllerKind::Nmpc),
        Experiment::Grid(ControllerKind::None),
    ];
    let r = reproduce::run_protocol(&table, &experiments, || {}).expect("the protocol runs");
    print_worst("Table I", nmpc_runs(&r));
    let stats = report::table_stats(&r, Experiment::Grid(ControllerKind::Nmpc)).expect("pooled");
    let mut times: Vec<f64> = nmpc_runs(&r)
        .iter()
        .flat_map(|run| run.triggered_update_samples_us.iter().copied())
        .collect();
    times.sort_by(f64::total_cmp);
    println!(
        "Table I pooled: max {:.2} N, median {:.2} N, STD {:.1} N; triggered update p50 {:.0} µs p99 {:.0} µs over {}",
        stats.max_n,
        stats.median_n,
        stats.std_n,
        times[times.len() / 2],
        times[times.len() * 99 / 100],
        times.len()
    );
    if table_only {
        return;
    }
    let mut hidden = Vec::new();
    let mut grids = hidden_grids(table.hops);
    if std::env::args().any(|a| a == "--fine") {
        grids.push(fine_grid(table.hops));
    }
    for grid in grids {
        let nmpc = [Experiment::Grid(ControllerKind::Nmpc)];
        let r = reproduce::run_protocol(&grid, &nmpc, || {}).expect("the protocol runs");
        hidden.extend_from_slice(nmpc_runs(&r));
    }
    print_worst("hidden", &hidden);
}
