//! `plant-sim simulate`: one condition from the plant's own rest state, open
//! loop or with a controller in the lockstep loop.

use super::belief::ControllerActuatorArgs;
use super::plant::Plant;
use super::{CliError, PersonArgs, PlantArgs, SourceArgs};
use crate::closed_loop::{
    ClosedLoopRun, ControllerSetup, UpdateTimes, run_closed_loop_measured, run_closed_loop_on,
};
use crate::session::OfflineSession;
use crate::simulate::{Condition, RunSummary, Sample, Simulation};
use crate::trace::TraceWriter;
use clap::Args;
use control::{ActivationSource, ControllerKind};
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
    #[command(flatten)]
    pub person: PersonArgs,
    #[command(flatten)]
    pub sources: SourceArgs,
    /// Write the trajectory as CSV (t_s, excitation (the true u), activation, tendon_force_n, mtu_length_m, mtu_velocity_mps, actuator_force_n, measured_excitation), or, to a FILE.mcap, the run as a recorded device session (its samples and commands; docs/recordings.md).
    #[arg(long, value_name = "FILE.csv|FILE.mcap")]
    pub trace: Option<PathBuf>,
    /// With --emg-source raw: write every raw EMG sample the amplifier delivered, at its own 2 kHz, as CSV (t_s, raw_emg_mv): the samples the envelope chain made measured_excitation from.
    #[arg(long, value_name = "FILE.csv")]
    pub raw_emg_trace: Option<PathBuf>,
    /// Write every K-th integration step to the CSV trace (an MCAP session has every sample).
    #[arg(long, value_name = "K", default_value_t = 1)]
    pub trace_every: usize,
    /// Print one JSON object instead of the readable summary.
    #[arg(long)]
    pub json: bool,
    /// Controller in the loop: none, nmpc, pd (bounded) or pd-unconstrained.
    #[arg(long, value_name = "KIND", default_value = "none")]
    pub controller: ControllerKind,
    /// d of the paper's eq. (11): the controller expects (1 + d)·u.
    #[arg(
        long,
        value_name = "D",
        default_value_t = 0.0,
        allow_negative_numbers = true
    )]
    pub excitation_belief: f64,
    /// Where the controller's activation comes from: observed (the plant's) or believed (integrated from the excitation it expects).
    #[arg(long, value_name = "SOURCE", default_value = "observed")]
    pub activation_source: ActivationArg,
    /// Body mass the controller believes [kg] (defaults to body.mass of the parameters, whatever --mass gives the plant).
    #[arg(long, value_name = "KG", allow_negative_numbers = true)]
    pub controller_mass: Option<f64>,
    /// How late the controller takes the measured excitation to be against
    /// the muscle [ms] (`controller.emg_delay_ms`; the predicted source
    /// compensates it). Defaults to the device's: 37.5 ms, the lag of the
    /// envelope chain, with `--emg-source raw`, else 0.
    #[arg(long, value_name = "MS", allow_negative_numbers = true)]
    pub controller_emg_delay_ms: Option<f64>,
    /// How far below the threshold the controller plans with the predicted
    /// source [N] (`controller.prediction_margin_n`; default 20).
    #[arg(long, value_name = "N", allow_negative_numbers = true)]
    pub controller_prediction_margin_n: Option<f64>,
    #[command(flatten)]
    pub controller_actuator: ControllerActuatorArgs,
    /// The NMPC's QP solver: riccati (structured, Clarabel as its fallback) or clarabel.
    #[arg(long, value_name = "SOLVER", default_value = "riccati")]
    pub qp_solver: control::QpSolver,
}

/// `--activation-source`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ActivationArg {
    Observed,
    Believed,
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
    excitation_source: &'static str,
    mass_source: &'static str,
    /// One peak per hop: the largest tendon force over [t_k, t_{k+1}).
    hop_peaks_n: &'a [f64],
    hop_start_s: &'a [f64],
    /// Only when --start-s is given.
    #[serde(skip_serializing_if = "Option::is_none")]
    mean_actuator_force_before_start_n: Option<f64>,
    /// The controller's body mass at the end of the run.
    mass_estimate_kg: f64,
    /// RMS error of the expected excitation against the true u over the horizon (null without a hop or a controller).
    excitation_prediction_rmse: Option<f64>,
    person: crate::person::Variation,
    actuator: super::plant::ActuatorReport,
    /// The device link's slew limit [N/s]; null when off.
    slew_limit_n_per_s: Option<f64>,
    /// The device's EMG channel (DEVICE.md).
    emg: crate::emg::EmgReport,
    max_peak_n: f64,
    max_peak_after_first_hop_n: f64,
    threshold_n: f64,
    above_threshold: bool,
    actuator_peak_n: f64,
    actuator_mean_n: f64,
    steps: u64,
    first_non_finite_s: Option<f64>,
    trace: Option<String>,
    max_actuator_force_n: f64,
    mean_actuator_force_n: f64,
    min_actuator_force_n: f64,
    controller_mass_kg: f64,
    /// The actuator the controller plans with (`rate_n_per_s` null where unlimited).
    controller_actuator: model::ActuatorParams,
    excitation_belief: f64,
    triggered: bool,
    triggered_updates: u64,
    degraded_updates: u64,
    fallback_updates: u64,
    solver_failures: u64,
    /// Every update's time and the triggered ones', measured around `update`.
    update_time_us: UpdateTimes,
    triggered_update_time_us: UpdateTimes,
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
    if let Some(path) = &args.raw_emg_trace
        && plant.emg.source != crate::emg::EmgSource::Raw
    {
        return Err(CliError::Argument {
            option: "raw-emg-trace",
            value: path.display().to_string(),
            rule: "needs --emg-source raw (an envelope source has no raw EMG)",
        });
    }
    let condition = Condition::new(args.amplitude, args.period, args.hops)
        .with_variation(args.person.variation());
    let setup = controller_setup(args, &plant)?;
    let simulation = Simulation::new(&plant.model, condition, plant.timing)?
        .with_actuator(
            &plant.actuator,
            plant.limits.actuator_min_n,
            plant.limits.actuator_max_n,
        )?
        .with_emg(&plant.emg)?
        .with_slew_limit(plant.slew_limit_n_per_s);
    let closed = |observe: &mut dyn FnMut(&Sample)| {
        run_closed_loop_on(simulation.clone(), &setup, observe, |_| {}).map_err(
            CliError::closed_loop("the controller refused its configuration"),
        )
    };
    let run = match &args.trace {
        None => closed(&mut |_| {})?,
        Some(path) if is_session_file(path) => {
            let session =
                std::cell::RefCell::new(OfflineSession::create(path).map_err(CliError::io(path))?);
            let run = run_closed_loop_measured(
                simulation.clone(),
                &setup,
                |_| {},
                |d| session.borrow_mut().decision(d),
                |m, decision| session.borrow_mut().sample(m, decision),
            )
            .map_err(CliError::closed_loop(
                "the controller refused its configuration",
            ))?;
            session
                .into_inner()
                .finish()
                .map_err(|e| CliError::io(path)(std::io::Error::other(e)))?;
            run
        }
        Some(path) => {
            let file = std::fs::File::create(path).map_err(CliError::io(path))?;
            let mut trace = TraceWriter::new(BufWriter::new(file), args.trace_every)
                .map_err(CliError::io(path))?;
            let run = closed(&mut |s| trace.record(s))?;
            trace.finish().map_err(CliError::io(path))?;
            run
        }
    };
    if let Some(path) = &args.raw_emg_trace {
        write_raw_emg(path, &simulation).map_err(CliError::io(path))?;
    }
    print_report(args, &plant, &condition, &setup, &run);
    Ok(())
}

/// The run's raw EMG at its own rate, one line per sample.
fn write_raw_emg(path: &std::path::Path, simulation: &Simulation) -> std::io::Result<()> {
    use std::io::Write;
    let mut out = BufWriter::new(std::fs::File::create(path)?);
    writeln!(out, "t_s,raw_emg_mv")?;
    let mut result = Ok(());
    simulation.raw_emg(|t_s, raw_mv| {
        if result.is_ok() {
            // The shortest text that reads back to the same f64.
            result = writeln!(out, "{t_s:.6},{raw_mv:e}");
        }
    });
    result?;
    out.flush()
}

/// Whether `path` names an MCAP session rather than a CSV trace.
fn is_session_file(path: &std::path::Path) -> bool {
    path.extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("mcap"))
}

/// The controller of the run: it believes the parameters as configured,
/// with its own mass, and the options' sources and solver.
fn controller_setup(args: &SimulateArgs, plant: &Plant) -> Result<ControllerSetup, CliError> {
    let beliefs = match args.controller_mass {
        Some(mass_kg) => plant
            .params
            .overridden(|p| p.body.mass_kg = mass_kg)
            .map_err(|source| CliError::Override {
                option: "--controller-mass",
                source,
            })?,
        None => plant.params.clone(),
    };
    let mut setup = ControllerSetup {
        kind: args.controller,
        config: control::ControllerConfig::with_limits(plant.limits.clone())
            .with_configured_sources(),
        beliefs,
    };
    setup.config.excitation_belief = args.excitation_belief;
    setup.config.excitation_source = args.sources.excitation_source;
    setup.config.mass_source = args.sources.mass_source;
    setup.config.nmpc.qp_solver = args.qp_solver;
    setup.config.emg_delay_ms = args
        .controller_emg_delay_ms
        .unwrap_or_else(|| plant.emg.chain_lag_ms());
    setup.config.actuator = args.controller_actuator.params(&plant.actuator);
    if let Some(margin_n) = args.controller_prediction_margin_n {
        setup.config.prediction_margin_n = margin_n;
    }
    setup.config.activation_source = match args.activation_source {
        ActivationArg::Observed => ActivationSource::Observed,
        ActivationArg::Believed => ActivationSource::Believed,
    };
    Ok(setup)
}

/// Prints the run's report: one JSON object with `--json`, else the table.
fn print_report(
    args: &SimulateArgs,
    plant: &Plant,
    condition: &Condition,
    setup: &ControllerSetup,
    run: &ClosedLoopRun,
) {
    let threshold_n = plant.limits.threshold_n;
    if args.json {
        let report = Report {
            amplitude: args.amplitude,
            period_s: args.period,
            hops: args.hops,
            mass_kg: plant.model.mass_kg(),
            dt_s: plant.timing.dt_s,
            zoh_s: plant.timing.zoh_s,
            controller: run.controller,
            excitation_source: run.excitation_source,
            mass_source: run.mass_source,
            hop_peaks_n: &run.summary.hop_peaks_n,
            hop_start_s: &run.summary.hop_start_s,
            mean_actuator_force_before_start_n: run.summary.mean_actuator_force_before_start_n,
            mass_estimate_kg: run.mass_estimate_kg,
            excitation_prediction_rmse: run.excitation_prediction_rmse,
            person: condition.variation,
            actuator: plant.actuator_report(),
            slew_limit_n_per_s: Some(plant.slew_limit_n_per_s).filter(|r| r.is_finite()),
            emg: plant.emg.report(),
            max_peak_n: run.summary.max_peak_n,
            max_peak_after_first_hop_n: run.summary.max_peak_after_first_hop_n,
            threshold_n,
            above_threshold: run.summary.max_peak_n > threshold_n,
            actuator_peak_n: run.summary.actuator_peak_n,
            actuator_mean_n: run.summary.actuator_mean_n,
            steps: run.summary.steps,
            first_non_finite_s: run.summary.failure.map(|f| f.first_non_finite_s),
            trace: args.trace.as_ref().map(|p| p.display().to_string()),
            max_actuator_force_n: run.summary.actuator_peak_n,
            mean_actuator_force_n: run.summary.actuator_mean_n,
            min_actuator_force_n: run.summary.actuator_min_n,
            controller_mass_kg: setup.beliefs.body.mass_kg,
            controller_actuator: setup.config.actuator,
            excitation_belief: args.excitation_belief,
            triggered: run.triggered,
            triggered_updates: run.triggered_updates,
            degraded_updates: run.degraded_updates,
            fallback_updates: run.fallback_updates,
            solver_failures: run.solver_failures,
            update_time_us: run.update_time_us,
            triggered_update_time_us: run.triggered_update_time_us,
        };
        // A plain struct of numbers and strings always serialises.
        println!("{}", serde_json::to_string(&report).unwrap_or_default());
    } else {
        print!(
            "{}",
            summary(&run.summary, plant.model.mass_kg(), threshold_n, run)
        );
        if let Some(path) = &args.trace {
            println!("trace: {}", path.display());
        }
    }
}

/// The readable report of a run.
fn summary(run: &RunSummary, mass_kg: f64, threshold_n: f64, closed: &ClosedLoopRun) -> String {
    let c = &run.condition;
    let mode = if closed.controller == "none" {
        "open loop".to_owned()
    } else {
        format!("controller {}", closed.controller)
    };
    let mut text = format!(
        "{mode}, A = {}, T = {} s, {} hops, body mass {} kg, dt = {} ms\n hop  start [s]  peak tendon force [N]\n",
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
        let start_s = run.hop_start_s.get(k).copied().unwrap_or(f64::NAN);
        text += &format!("{:>4}  {start_s:>9.3}  {p:>10.1}{mark}\n", k + 1);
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
    if closed.controller != "none" {
        let t = &closed.triggered_update_time_us;
        text += &format!(
            "actuator force {:.1} N max, {:.1} N mean; triggered in {} of {} updates ({} degraded, {} fallbacks)\nupdate time when triggered: p50 {:.0} us, p99 {:.0} us, max {:.0} us\n",
            run.actuator_peak_n,
            run.actuator_mean_n,
            closed.triggered_updates,
            closed.update_time_us.count,
            closed.degraded_updates,
            closed.fallback_updates,
            t.p50_us,
            t.p99_us,
            t.max_us
        );
        let rmse = closed
            .excitation_prediction_rmse
            .map_or("-".to_owned(), |e| format!("{e:.4}"));
        text += &format!(
            "excitation {} (prediction RMSE {rmse}); mass {} (last {:.2} kg)\n",
            closed.excitation_source, closed.mass_source, closed.mass_estimate_kg
        );
    }
    if let Some(f) = run.mean_actuator_force_before_start_n {
        text += &format!("mean actuator force before the start: {f:.2} N\n");
    }
    if let Some(f) = run.failure {
        text += &format!(
            "the state stopped being finite at t = {} s\n",
            f.first_non_finite_s
        );
    }
    text
}
