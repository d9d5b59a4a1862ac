//! `tendon-study plot --trace FILE --out FIG.png`: the figure of a session
//! from any file the recording reader reads. Panels: the tendon force
//! against the threshold, with the deadline misses marked; the commanded
//! and the applied actuator force; the measured excitation, with the one
//! tendond predicted where the file holds its telemetry; and the command's
//! mode. An MCAP session (`tendon-record`, `simulate --trace x.mcap`) gives
//! them all; a CSV or Storage file the panels its columns allow.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use clap::Args;
use figure::plot::{PALETTE, Panel, Series, Style, panels};
use recording::session::{Channel, Logged, read_channel_from};

use super::CliError;

/// How far ahead the plotted prediction looks [s]: the shortest horizon.
const PREDICTION_AHEAD_S: f64 = 0.1;
/// Messages of one channel a figure reads, at most: 4 h of samples.
const MAX_MESSAGES: usize = 4 * 3600 * 1000;

#[derive(Debug, Clone, Args)]
pub struct PlotArgs {
    /// The session: CSV, MCAP, or OpenSim Storage; several are joined on time (docs/recordings.md).
    #[arg(long, value_name = "FILE", required = true)]
    pub trace: Vec<PathBuf>,
    /// Read FIELD from the file's column NAME (repeatable).
    #[arg(long, value_name = "FIELD=NAME")]
    pub column: Vec<String>,
    /// Make the measured excitation from this raw EMG channel (a C3D analog label; another file's column is read in mV) with the device's envelope chain, DEVICE.md's defaults; needs --mvc-mv.
    #[arg(long, value_name = "NAME")]
    pub emg_column: Option<String>,
    /// The subject's MVC envelope [mV] that normalises --emg-column.
    #[arg(long, value_name = "V", allow_negative_numbers = true)]
    pub mvc_mv: Option<f64>,
    /// The figure (PNG).
    #[arg(long, value_name = "FIG.png")]
    pub out: PathBuf,
    /// The tendon force bound drawn, where the file does not record tendond's [N].
    #[arg(long, value_name = "N", default_value_t = 3000.0)]
    pub threshold_n: f64,
}

/// What an MCAP session adds to its rows, on the plant's time axis.
#[derive(Default)]
struct Recorded {
    commanded: Vec<(f64, f64)>,
    mode: Vec<(f64, f64)>,
    predicted: Vec<(f64, f64)>,
    misses: Vec<f64>,
    threshold_n: Option<f64>,
}

pub fn run(args: &PlotArgs) -> Result<(), CliError> {
    if !(args.threshold_n.is_finite() && args.threshold_n > 0.0) {
        return Err(CliError::argument(
            "threshold-n",
            args.threshold_n.to_string(),
            "must be a finite force > 0",
        ));
    }
    let paths: Vec<&Path> = args.trace.iter().map(PathBuf::as_path).collect();
    let emg = recording::EmgColumn::from_options(args.emg_column.as_deref(), args.mvc_mv)
        .map_err(recording::TraceError::EmgOptions)?;
    let trace = recording::read_recordings(
        &paths,
        &recording::Mapping::device(),
        &args.column,
        emg.as_ref(),
    )?;
    let mut recorded = Recorded::default();
    for path in paths.iter().filter(|p| is_mcap(p)) {
        recorded = recorded_of(path)?;
    }
    let threshold_n = recorded.threshold_n.unwrap_or(args.threshold_n);
    let figure = figure_of(&trace.rows, &recorded, threshold_n);
    panels(&args.out, &figure, 1400, 300)?;
    println!(
        "plot: {} ({} panels, {} samples)",
        args.out.display(),
        figure.len(),
        trace.rows.len()
    );
    Ok(())
}

fn series(label: &str, points: Vec<(f64, f64)>, colour: usize, style: Style) -> Series {
    Series {
        label: label.to_owned(),
        points,
        colour: PALETTE[colour],
        style,
    }
}

/// The panels of `rows` and what the session file recorded beside them.
fn figure_of(rows: &[recording::Row], recorded: &Recorded, threshold_n: f64) -> Vec<Panel> {
    let t = |r: &recording::Row| r.measurement.time_s;
    let force: Vec<(f64, f64)> = rows
        .iter()
        .map(|r| (t(r), r.measurement.tendon_force_n))
        .collect();
    let mut force_panel =
        Panel::new("Tendon force", "t [s]", "F_T [N]").with_threshold_n(threshold_n);
    force_panel
        .series
        .push(series("tendon force", force.clone(), 0, Style::Line));
    if !recorded.misses.is_empty() {
        let marks = recorded
            .misses
            .iter()
            .map(|&m| (m, force_at(&force, m)))
            .collect();
        force_panel
            .series
            .push(series("deadline misses", marks, 1, Style::Points));
    }
    let mut actuator = Panel::new("Actuator force", "t [s]", "F_ac [N]");
    let commanded: Vec<(f64, f64)> = if recorded.commanded.is_empty() {
        rows.iter()
            .filter_map(|r| r.commanded_actuator_force_n.map(|c| (t(r), c)))
            .collect()
    } else {
        recorded.commanded.clone()
    };
    if !commanded.is_empty() {
        actuator
            .series
            .push(series("commanded", commanded, 1, Style::Dashed));
    }
    let applied = rows
        .iter()
        .map(|r| (t(r), r.measurement.applied_actuator_force_n));
    actuator
        .series
        .push(series("applied", applied.collect(), 0, Style::Line));
    let mut excitation = Panel::new("Excitation", "t [s]", "u, m [-]");
    excitation.y_range = Some((-0.05, 1.05));
    let measured = rows.iter().map(|r| (t(r), r.measurement.excitation));
    excitation
        .series
        .push(series("measured", measured.collect(), 0, Style::Line));
    if !recorded.predicted.is_empty() {
        let label = format!("predicted {:.0} ms before", PREDICTION_AHEAD_S * 1e3);
        excitation
            .series
            .push(series(&label, recorded.predicted.clone(), 3, Style::Dashed));
    }
    let mut figure = vec![force_panel, actuator, excitation];
    if !recorded.mode.is_empty() {
        let mut mode = Panel::new(
            "Mode (0 idle, 1 assisting, 2 degraded, 3-5 fallbacks)",
            "t [s]",
            "mode",
        );
        mode.y_range = Some((-0.5, 5.5));
        mode.series
            .push(series("mode", recorded.mode.clone(), 2, Style::Line));
        figure.push(mode);
    }
    figure
}

fn is_mcap(path: &Path) -> bool {
    path.extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("mcap"))
}

/// The tendon force at the sample nearest `t_s` (the rows are in time order).
fn force_at(force: &[(f64, f64)], t_s: f64) -> f64 {
    let i = force
        .partition_point(|p| p.0 < t_s)
        .min(force.len().saturating_sub(1));
    force.get(i).map_or(f64::NAN, |p| p.1)
}

/// The commands, modes, predictions and misses of the MCAP session at
/// `path`, each at the plant time of the sample it answered.
fn recorded_of(path: &Path) -> Result<Recorded, CliError> {
    let read = |channel| -> Result<Vec<Logged>, CliError> {
        let file = std::fs::File::open(path).map_err(CliError::io(path))?;
        read_channel_from(std::io::BufReader::new(file), channel, MAX_MESSAGES).map_err(|source| {
            CliError::Recording(recording::TraceError::Content {
                path: path.display().to_string(),
                source,
            })
        })
    };
    let number = |m: &Logged, k: &str| m.1.get(k).and_then(serde_json::Value::as_f64);
    let sensor = read(Channel::Sensor)?;
    let plant_time: HashMap<u64, f64> = sensor
        .iter()
        .filter_map(|m| Some((m.1.get("sequence")?.as_u64()?, number(m, "plant_time_s")?)))
        .collect();
    let mut r = Recorded::default();
    for c in read(Channel::Command)? {
        let seq =
            c.1.get("answers_sequence")
                .and_then(serde_json::Value::as_u64);
        let Some(&t) = seq.and_then(|s| plant_time.get(&s)) else {
            continue;
        };
        if let Some(f) = number(&c, "actuator_force_n") {
            r.commanded.push((t, f));
        }
        if let Some(m) = number(&c, "status") {
            r.mode.push((t, m));
        }
    }
    for rec in read(Channel::Telemetry)? {
        let o = &rec.1;
        let sample_t = o
            .get("sample")
            .and_then(|s| s.get("plant_time_s"))
            .and_then(|v| v.as_f64());
        let Some(t) = sample_t else { continue };
        r.threshold_n = o
            .get("threshold_n")
            .and_then(|v| v.as_f64())
            .or(r.threshold_n);
        if o.get("deadline_missed").and_then(|v| v.as_u64()) == Some(1) {
            r.misses.push(t);
        }
        let (Some(t0), Some(dt)) = (
            number(&rec, "excitation_prediction_t0_s"),
            number(&rec, "excitation_prediction_dt_s"),
        ) else {
            continue;
        };
        let points = o.get("excitation_prediction").and_then(|v| v.as_array());
        if dt > 0.0
            && let Some(points) = points
        {
            let i =
                ((PREDICTION_AHEAD_S / dt).round() as usize).min(points.len().saturating_sub(1));
            if let Some(u) = points.get(i).and_then(|v| v.as_f64()) {
                r.predicted.push((t0 + i as f64 * dt, u));
            }
        }
    }
    Ok(r)
}
