//! `tendon-study calibrate` (and `plant-sim calibrate`, the same command
//! under its first name): a subject's parameters from a recorded session.

use crate::actuator::ActuatorCalibration;
use crate::{
    Calibration, CalibrationError, DEFAULT_MAX_ITERATIONS, Estimate, FitSummary, Recording,
    calibrate,
};
use clap::Args;
use model::Params;
use serde::Serialize;
use std::path::PathBuf;
use std::time::Instant;

#[derive(Debug, Clone, Args)]
pub struct CalibrateArgs {
    /// The recorded session: the trace of `simulate --trace` (t_s, excitation, tendon_force_n, mtu_length_m, mtu_velocity_mps, actuator_force_n; other columns are ignored), an MCAP session, an OpenSim Storage file, or a C3D file; several are joined on time (docs/recordings.md).
    #[arg(long, value_name = "FILE", required = true)]
    pub trace: Vec<PathBuf>,
    /// Read FIELD from the file's column NAME (repeatable; docs/recordings.md).
    #[arg(long, value_name = "FIELD=NAME")]
    pub column: Vec<String>,
    /// Make the measured excitation from this raw EMG channel (a C3D analog label; another file's column is read in mV) with the device's envelope chain, DEVICE.md's defaults; needs --mvc-mv.
    #[arg(long, value_name = "NAME")]
    pub emg_column: Option<String>,
    /// The subject's MVC envelope [mV] that normalises --emg-column.
    #[arg(long, value_name = "V", allow_negative_numbers = true)]
    pub mvc_mv: Option<f64>,
    /// Start values and every parameter the fit holds (TOML, the shape of deploy/params.toml; defaults to the reference set).
    #[arg(long, value_name = "FILE")]
    pub params: Option<PathBuf>,
    /// Write the calibrated parameter file here (loads with `simulate --params` and tendond's `service.model_params`).
    #[arg(long, value_name = "FILE")]
    pub out: Option<PathBuf>,
    /// Print one JSON object instead of the table.
    #[arg(long)]
    pub json: bool,
    /// Write `--out` even when a fit did not converge (the exit code is 3 all the same).
    #[arg(long)]
    pub force: bool,
    /// Levenberg–Marquardt iterations each fit (body, muscle) may take.
    #[arg(long, value_name = "N", default_value_t = DEFAULT_MAX_ITERATIONS as u16,
          value_parser = clap::value_parser!(u16).range(1..))]
    pub max_iterations: u16,
}

/// Everything the command can fail with; all are the caller's to fix.
#[derive(Debug, thiserror::Error)]
pub enum CommandError {
    #[error(transparent)]
    Params(#[from] model::ParamError),
    #[error("{path}: {source}")]
    Io {
        path: String,
        source: std::io::Error,
    },
    #[error(transparent)]
    Read(#[from] recording::TraceError),
    #[error("{trace}: {source}")]
    Calibration {
        trace: String,
        source: CalibrationError,
    },
    /// A calibration that ran but whose fit did not converge: its report was
    /// printed; a distinct exit code, since its numbers are not a result.
    #[error("{trace}: {what}")]
    NotConverged { trace: String, what: String },
}

/// The exit code of a calibration whose fit did not converge.
pub const EXIT_NOT_CONVERGED: u8 = 3;

impl CommandError {
    /// 3 for a calibration that did not converge, 2 for every other error
    /// (bad input, as clap's own).
    pub fn exit_code(&self) -> u8 {
        match self {
            CommandError::NotConverged { .. } => EXIT_NOT_CONVERGED,
            _ => 2,
        }
    }

    fn io(path: &std::path::Path) -> impl FnOnce(std::io::Error) -> CommandError + '_ {
        move |source| CommandError::Io {
            path: path.display().to_string(),
            source,
        }
    }
}

/// What `--json` prints.
#[derive(Debug, Serialize)]
struct Report<'a> {
    trace: String,
    #[serde(flatten)]
    calibration: &'a Calibration,
    tendon_toe_exponent: f64,
    tendon_toe_strain: f64,
    elapsed_s: f64,
    out: Option<String>,
}

/// Runs the command: the report on stdout, the parameter file if asked.
pub fn run(args: &CalibrateArgs) -> Result<(), CommandError> {
    let start = match &args.params {
        Some(path) => {
            let text = std::fs::read_to_string(path).map_err(CommandError::io(path))?;
            Params::from_toml_str(&text, &path.display().to_string())?
        }
        None => Params::default(),
    };
    let paths: Vec<&std::path::Path> = args.trace.iter().map(PathBuf::as_path).collect();
    let emg = recording::EmgColumn::from_options(args.emg_column.as_deref(), args.mvc_mv)
        .map_err(recording::TraceError::EmgOptions)?;
    let read =
        recording::read_recordings(&paths, &crate::trace::mapping(), &args.column, emg.as_ref())?;
    let trace = paths
        .iter()
        .map(|p| p.display().to_string())
        .collect::<Vec<_>>()
        .join(" + ");
    let in_trace = |source| CommandError::Calibration {
        trace: trace.clone(),
        source,
    };
    let began = Instant::now();
    let recording = Recording::of_rows(&read.rows).map_err(|e| in_trace(e.into()))?;
    let calibration =
        calibrate(&recording, &start, args.max_iterations.into()).map_err(in_trace)?;
    let elapsed_s = began.elapsed().as_secs_f64();
    // A fit that did not converge is no calibration: its file is kept from
    // the controller unless asked for, and the exit code says so.
    let write = calibration.converged || args.force;
    let written = args.out.as_ref().filter(|_| write);
    if let Some(path) = written {
        std::fs::write(path, parameter_file(&calibration, &trace))
            .map_err(CommandError::io(path))?;
    }
    let tendon = &calibration.params.muscle.tendon;
    if args.json {
        let report = Report {
            trace: trace.clone(),
            calibration: &calibration,
            tendon_toe_exponent: tendon.toe_exponent,
            tendon_toe_strain: tendon.toe_strain,
            elapsed_s,
            out: written.map(|p| p.display().to_string()),
        };
        // A plain struct of numbers and strings always serialises.
        println!("{}", serde_json::to_string(&report).unwrap_or_default());
    } else {
        print!("{}", table(&calibration, &trace, elapsed_s));
        if let Some(path) = written {
            println!("parameters written to {}", path.display());
        }
    }
    if calibration.converged {
        return Ok(());
    }
    Err(CommandError::NotConverged {
        trace,
        what: not_converged(&calibration, args.out.is_some(), written.is_some()),
    })
}

fn not_converged(c: &Calibration, asked: bool, written: bool) -> String {
    let failed: Vec<String> = [("body", &c.body_fit), ("muscle", &c.muscle_fit)]
        .iter()
        .filter(|(_, f)| !f.converged)
        .map(|(name, f)| format!("the {name} fit ({})", f.convergence.describe()))
        .collect();
    let file = match (asked, written) {
        (true, true) => "; --out written anyway (--force)",
        (true, false) => "; --out not written (--force writes it)",
        _ => "",
    };
    format!("did not converge: {}{file}", failed.join(", "))
}

/// The whole parameter set as TOML, the calibrated values in place.
fn parameter_file(c: &Calibration, trace: &str) -> String {
    // Params is plain numbers, strings and tables: it always serialises.
    let body = toml::to_string(&c.params).unwrap_or_default();
    format!(
        "# Calibrated by `tendon-study calibrate` from {trace} ({} samples, {} hops).\n\
         # Fitted: body.mass, body.lever_ratio, muscle.max_isometric_force, muscle.tendon_slack_length,\n\
         # and the tendon stiffness (muscle.tendon.toe_exponent and toe_strain together).\n\n{body}",
        c.samples, c.hops
    ) + &actuator_table(c)
}

/// `[controller.actuator]` of the identified actuator, or nothing.
fn actuator_table(c: &Calibration) -> String {
    #[derive(serde::Serialize)]
    struct Controller {
        actuator: model::ActuatorParams,
    }
    #[derive(serde::Serialize)]
    struct Table {
        controller: Controller,
    }
    let Some(actuator) = &c.actuator else {
        return String::new();
    };
    let table = Table {
        controller: Controller {
            actuator: actuator.params(),
        },
    };
    // Three numbers in a table: it always serialises.
    let body = toml::to_string(&table).unwrap_or_default();
    let rate = if actuator.rate_n_per_s.is_none() {
        "# rate_n_per_s is left out: the recording never reached the rate limit.\n"
    } else {
        ""
    };
    format!(
        "\n# The actuator, identified from commanded_actuator_force_n and actuator_force_n.\n\
         # tendond plans with it when service.model_params names this file and its own\n\
         # configuration has no [controller.actuator].\n{rate}{body}"
    )
}

fn table(c: &Calibration, trace: &str, elapsed_s: f64) -> String {
    let mut text = format!(
        "calibration of {trace}: {} samples over {:.3} s, {} hops, {:.2} s\n\n {:<34} {:>12} {:>12} {:>12}  {:<27}\n",
        c.samples,
        c.duration_s,
        c.hops,
        elapsed_s,
        "parameter",
        "start",
        "estimate",
        "std error",
        "95 % interval"
    );
    let rows: [(&str, &Estimate); 5] = [
        ("body mass [kg]", &c.mass_kg),
        ("lever ratio r", &c.lever_ratio),
        ("F0, max isometric force [N]", &c.max_isometric_force_n),
        ("tendon slack length [m]", &c.tendon_slack_length_m),
        (
            "tendon stiffness [F0/strain]",
            &c.tendon_normalized_stiffness,
        ),
    ];
    for (name, e) in rows {
        text += &format!(
            " {name:<34} {:>12.6} {:>12.6} {:>12.3e}  [{:.6}, {:.6}]\n",
            e.start, e.estimate, e.std_error, e.ci95_low, e.ci95_high
        );
    }
    text += &format!(
        " {:<34} {:>12} {:>12.1}\n",
        "tendon stiffness [N/m]", "", c.tendon_stiffness_n_per_m
    );
    text += &format!(
        " {:<34} {:>12} {:>12.3}\n\n",
        "mass / lever-ratio correlation", "", c.mass_lever_correlation
    );
    text += &fit_line("body (eq. 6b)", "m/s^2", &c.body_fit);
    text += &fit_line("muscle (tendon force)", "N", &c.muscle_fit);
    text += &actuator_lines(c.actuator.as_ref());
    text
}

/// The actuator's τ, d and R, or why the trace does not give them.
fn actuator_lines(a: Option<&ActuatorCalibration>) -> String {
    let Some(a) = a else {
        return " actuator: not identified (the trace needs commanded_actuator_force_n, and a command that moves)\n".to_owned();
    };
    let mut text = format!(
        "\n actuator (DEVICE.md), residual RMS {:.3e} N over {} samples:\n",
        a.residual_rms_n, a.samples
    );
    let rows = [
        ("tau_ms", Some(&a.tau_ms)),
        ("delay_ms", Some(&a.delay_ms)),
        ("rate_n_per_s", a.rate_n_per_s.as_ref()),
    ];
    for (name, e) in rows {
        text += &match e {
            Some(e) => format!(
                " {name:<34} {:>12.3} {:>12.3} {:>12.3e}  [{:.3}, {:.3}]\n",
                e.start, e.estimate, e.std_error, e.ci95_low, e.ci95_high
            ),
            None => format!(
                " {name:<34} {:>12} {:>12}  not reached (the applied force changed at most {:.0} N/s)\n",
                "", "unlimited", a.fastest_change_n_per_s
            ),
        };
    }
    text
}

fn fit_line(name: &str, unit: &str, f: &FitSummary) -> String {
    format!(
        " {name:<22} residual RMS {:.3e} {unit} over {} residuals, {} iterations, {} evaluations, {}\n",
        f.residual_rms,
        f.residuals,
        f.iterations,
        f.evaluations,
        f.convergence.describe()
    )
}
