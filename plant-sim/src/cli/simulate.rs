//! `plant-sim simulate`: one condition, open loop, from the plant's own rest state.

use super::{CliError, PlantArgs};
use crate::simulate::{Condition, RunSummary, Simulation};
use crate::trace::TraceWriter;
use clap::Args;
use serde::Serialize;
use std::io::BufWriter;
use std::path::PathBuf;

#[derive(Debug, Clone, Args)]
pub struct SimulateArgs {
    /// Excitation amplitude A in [0, 1]: u(t) = A·max(0, sin(2πt/T)).
    #[arg(long, value_name = "A", allow_negative_numbers = true)]
    pub amplitude: f64,
    /// Hop period T [s].
    #[arg(long, value_name = "S", allow_negative_numbers = true)]
    pub period: f64,
    /// Number of hops to simulate.
    #[arg(long, value_name = "N", default_value_t = 10)]
    pub hops: usize,
    #[command(flatten)]
    pub plant: PlantArgs,
    /// Write the trajectory as CSV (t_s, excitation, activation, tendon_force_n, mtu_length_m, mtu_velocity_mps, actuator_force_n).
    #[arg(long, value_name = "FILE.csv")]
    pub trace: Option<PathBuf>,
    /// Write every K-th integration step to the trace.
    #[arg(long, value_name = "K", default_value_t = 1)]
    pub trace_every: usize,
    /// Print one JSON object instead of the readable summary.
    #[arg(long)]
    pub json: bool,
}

/// What `--json` prints.
#[derive(Debug, Serialize)]
struct Report<'a> {
    amplitude: f64,
    period_s: f64,
    hops: usize,
    mass_kg: f64,
    dt_s: f64,
    zoh_s: f64,
    controller: &'static str,
    hop_peaks_n: &'a [f64],
    max_peak_n: f64,
    max_peak_after_first_hop_n: f64,
    threshold_n: f64,
    above_threshold: bool,
    actuator_peak_n: f64,
    actuator_mean_n: f64,
    steps: u64,
    first_non_finite_s: Option<f64>,
    trace: Option<String>,
}

pub fn run(args: &SimulateArgs) -> Result<(), CliError> {
    let plant = args.plant.load()?;
    if args.trace_every == 0 {
        return Err(CliError::Argument {
            option: "trace-every",
            value: "0".into(),
            rule: "must be at least 1",
        });
    }
    let condition = Condition::new(args.amplitude, args.period, args.hops);
    let sim = Simulation::new(&plant.model, condition, plant.timing)?;
    let run = match &args.trace {
        None => sim.run_open_loop(|_| {}),
        Some(path) => {
            let file = std::fs::File::create(path).map_err(CliError::io(path))?;
            let mut trace = TraceWriter::new(BufWriter::new(file), args.trace_every)
                .map_err(CliError::io(path))?;
            let run = sim.run_open_loop(|s| trace.record(s));
            trace.finish().map_err(CliError::io(path))?;
            run
        }
    };
    let threshold_n = plant.params.control.threshold_n;
    if args.json {
        let report = Report {
            amplitude: args.amplitude,
            period_s: args.period,
            hops: args.hops,
            mass_kg: plant.model.mass_kg,
            dt_s: plant.timing.dt_s,
            zoh_s: plant.timing.zoh_s,
            controller: "none",
            hop_peaks_n: &run.hop_peaks_n,
            max_peak_n: run.max_peak_n,
            max_peak_after_first_hop_n: run.max_peak_after_first_hop_n,
            threshold_n,
            above_threshold: run.max_peak_n > threshold_n,
            actuator_peak_n: run.actuator_peak_n,
            actuator_mean_n: run.actuator_mean_n,
            steps: run.steps,
            first_non_finite_s: run.failure.map(|f| f.first_non_finite_s),
            trace: args.trace.as_ref().map(|p| p.display().to_string()),
        };
        // A plain struct of numbers and strings always serialises.
        println!("{}", serde_json::to_string(&report).unwrap_or_default());
    } else {
        print!("{}", summary(&run, plant.model.mass_kg, threshold_n));
        if let Some(path) = &args.trace {
            println!("trace: {}", path.display());
        }
    }
    Ok(())
}

/// The readable report of a run.
fn summary(run: &RunSummary, mass_kg: f64, threshold_n: f64) -> String {
    let c = &run.condition;
    let mut text = format!(
        "open loop, A = {}, T = {} s, {} hops, body mass {} kg, dt = {} ms\n hop  peak tendon force [N]\n",
        c.amplitude,
        c.period_s,
        c.hops,
        mass_kg,
        run.timing.dt_s * 1e3
    );
    for (k, p) in run.hop_peaks_n.iter().enumerate() {
        let mark = if *p > threshold_n {
            "  above threshold"
        } else {
            ""
        };
        text += &format!("{:>4}  {p:>10.1}{mark}\n", k + 1);
    }
    let verdict = if run.max_peak_n > threshold_n {
        format!(
            "ABOVE the {threshold_n} N threshold by {:.1} N",
            run.max_peak_n - threshold_n
        )
    } else {
        format!(
            "below the {threshold_n} N threshold by {:.1} N",
            threshold_n - run.max_peak_n
        )
    };
    text += &format!("max peak {:.1} N: {verdict}\n", run.max_peak_n);
    if let Some(f) = run.failure {
        text += &format!(
            "the state stopped being finite at t = {} s\n",
            f.first_non_finite_s
        );
    }
    text
}
