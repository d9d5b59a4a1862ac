//! What the demo prints and draws.

use plant_sim::run::RunSummary;
use plant_sim::run::summary::latency_table;
use serde_json::{Value, json};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use studies::plot::{self, PALETTE, Panel, Series, Style};

/// Where the demo wrote its files.
pub struct Files {
    pub png: Option<PathBuf>,
    pub hgrm_dir: PathBuf,
    pub out_dir: PathBuf,
}

/// One row of the plant's trace: t, tendon force, actuator force.
pub type TraceRow = (f64, f64, f64);

/// Reads t_s, tendon_force_n and actuator_force_n from a `--trace` CSV.
pub fn read_trace(path: &Path) -> std::io::Result<Vec<TraceRow>> {
    let text = std::fs::read_to_string(path)?;
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap_or_default().split(',').collect();
    let col = |name: &str| {
        header
            .iter()
            .position(|h| *h == name)
            .ok_or_else(|| std::io::Error::other(format!("no column {name}")))
    };
    let (t, f, a) = (
        col("t_s")?,
        col("tendon_force_n")?,
        col("actuator_force_n")?,
    );
    Ok(lines
        .filter_map(|line| {
            let v: Vec<f64> = line
                .split(',')
                .map(|x| x.parse().unwrap_or(f64::NAN))
                .collect();
            Some((*v.get(t)?, *v.get(f)?, *v.get(a)?))
        })
        .collect())
}

/// Tendon force with and without assistance and the 3000 N line; actuator force below.
pub fn plot(
    png: &Path,
    trace: &[TraceRow],
    unassisted: &[(f64, f64)],
    threshold_n: f64,
) -> Result<(), plot::PlotError> {
    let tendon = Panel {
        title: "Achilles tendon force".into(),
        x_label: "t [s]".into(),
        y_label: "F_T [N]".into(),
        series: vec![
            Series {
                label: "without assistance (offline)".into(),
                points: unassisted.to_vec(),
                colour: PALETTE[0],
                style: Style::Dashed,
            },
            Series {
                label: "with tendond (two processes, realtime)".into(),
                points: trace.iter().map(|r| (r.0, r.1)).collect(),
                colour: PALETTE[1],
                style: Style::Line,
            },
        ],
        y_range: None,
        reference_lines: vec![(threshold_n, format!("threshold {threshold_n:.0} N"))],
    };
    let actuator = Panel {
        title: "Actuator force (as applied by the plant, ZOH)".into(),
        x_label: "t [s]".into(),
        y_label: "F_ac [N]".into(),
        series: vec![Series {
            label: "actuator".into(),
            points: trace.iter().map(|r| (r.0, r.2)).collect(),
            colour: PALETTE[2],
            style: Style::Line,
        }],
        y_range: None,
        reference_lines: Vec::new(),
    };
    plot::panels(png, &[tendon, actuator], 1400, 420)
}

fn tendond_counter(t: &Value, key: &str) -> Value {
    t.pointer(&format!("/counters/{key}"))
        .cloned()
        .unwrap_or(Value::Null)
}

/// The largest peak from the third hop on (the statistics of the
/// varying-person checks), of all hops when there are fewer.
pub fn max_from_third_hop_n(hop_peaks_n: &[f64]) -> f64 {
    hop_peaks_n
        .get(2..)
        .filter(|rest| !rest.is_empty())
        .unwrap_or(hop_peaks_n)
        .iter()
        .copied()
        .fold(0.0, f64::max)
}

/// The `--json` object.
pub fn json(s: &RunSummary, unassisted_n: &[f64], t: &Value, files: &Files) -> Value {
    let latency: serde_json::Map<String, Value> = s
        .latency_us
        .iter()
        .map(|(k, p)| {
            (
                k.clone(),
                json!({"count": p.count, "p50": p.p50, "p90": p.p90, "p99": p.p99,
                       "p999": p.p999, "p9999": p.p9999, "max": p.max}),
            )
        })
        .collect();
    let max_unassisted = unassisted_n.iter().copied().fold(0.0, f64::max);
    json!({
        "excitation_source": s.excitation_source,
        "hop_start_s": s.hop_start_s,
        "mean_actuator_force_before_start_n": s.mean_actuator_force_before_start_n,
        "max_peak_from_third_hop_n": max_from_third_hop_n(&s.hop_peaks_n),
        "mass_estimate_kg": tendond_counter(t, "mass_estimate_kg"),
        // tendond never knows the true u: its error is against the measured excitation.
        "excitation_prediction_rmse": tendond_counter(t, "excitation_prediction_rmse"),
        "excitation_prediction_rmse_against": "measured",
        "instance": s.instance,
        "amplitude": s.amplitude,
        "period_s": s.period_s,
        "duration_s": s.duration_s,
        "hop_peaks_n": s.hop_peaks_n,
        "hop_peaks_unassisted_n": unassisted_n,
        "max_peak_n": s.max_peak_n,
        "max_peak_after_first_hop_n": s.max_peak_after_first_hop_n,
        "max_peak_unassisted_n": max_unassisted,
        "max_actuator_force_n": s.max_actuator_force_n,
        "mean_actuator_force_n": s.mean_actuator_force_n,
        "decision_ticks": s.decision_ticks,
        "ticks_on_time": s.ticks_on_time,
        "deadline_misses": s.deadline_misses,
        "deadline_misses_service": s.deadline_misses_service,
        "deadline_misses_host_stall": s.deadline_misses_host_stall,
        "deadline_misses_plant": s.deadline_misses_plant,
        "hops_with_host_stall_misses": s.hops_with_host_stall_misses,
        "host_stalls": s.host_stalls,
        "longest_host_stall_ms": s.longest_host_stall_ms,
        "controller_lost_events": s.controller_lost_events,
        "commands_rejected": s.commands_rejected,
        "latency_us": latency,
        "tendond": {
            "cycles": tendond_counter(t, "cycles"),
            "rejected_samples": tendond_counter(t, "rejected_samples"),
            "fallbacks": tendond_counter(t, "fallbacks"),
            "solver_failures": tendond_counter(t, "solver_failures"),
            "stages_us": t.get("stages").cloned().unwrap_or(Value::Null),
        },
        "png": files.png.as_ref().map(|p| p.display().to_string()),
        "hgrm_dir": files.hgrm_dir.display().to_string(),
        "out_dir": files.out_dir.display().to_string(),
        "warnings": s.warnings,
    })
}

/// The readable report.
pub fn text(s: &RunSummary, unassisted_n: &[f64], t: &Value, files: &Files) -> String {
    let mut o = String::new();
    let _ = writeln!(
        o,
        "\nHopping at A = {}, T = {} s for {:.1} s; threshold 3000 N.\n",
        s.amplitude, s.period_s, s.plant_time_s
    );
    let _ = writeln!(
        o,
        "{:>4} {:>22} {:>22}",
        "hop", "without assistance [N]", "with tendond [N]"
    );
    let stalled = |h: usize| s.hops_with_host_stall_misses.contains(&h);
    for (h, with) in s.hop_peaks_n.iter().enumerate() {
        let without = unassisted_n.get(h).copied().unwrap_or(f64::NAN);
        let mark = if stalled(h) { "  (host stall)" } else { "" };
        let _ = writeln!(o, "{:>4} {:>22.1} {:>22.1}{mark}", h + 1, without, with);
    }
    let max_without = plant_sim::simulate::max_after_first_hop_n(unassisted_n);
    let _ = writeln!(
        o,
        "max over hops 2..: {:.1} N without, {:.1} N with; actuator max {:.1} N, mean {:.1} N\n",
        max_without, s.max_peak_after_first_hop_n, s.max_actuator_force_n, s.mean_actuator_force_n
    );
    let rounded = |key: &str, decimals: usize| {
        tendond_counter(t, key)
            .as_f64()
            .map_or_else(|| "n/a".to_owned(), |v| format!("{v:.decimals$}"))
    };
    let _ = writeln!(
        o,
        "max over hops 3..: {:.1} N with; excitation {}, controller mass {} kg, prediction RMSE {} (against the measured excitation)\n",
        max_from_third_hop_n(&s.hop_peaks_n),
        s.excitation_source,
        rounded("mass_estimate_kg", 1),
        rounded("excitation_prediction_rmse", 3)
    );
    let _ = writeln!(
        o,
        "decision ticks {}: deadline misses {} (service {}, host stall {}, plant {}); host stalls seen {} (longest {:.1} ms); controller lost {} time(s)",
        s.decision_ticks,
        s.deadline_misses,
        s.deadline_misses_service,
        s.deadline_misses_host_stall,
        s.deadline_misses_plant,
        s.host_stalls,
        s.longest_host_stall_ms,
        s.controller_lost_events
    );
    let _ = writeln!(
        o,
        "tendond: {} cycles, {} rejected samples, {} fallbacks, {} solver failures\n",
        tendond_counter(t, "cycles"),
        tendond_counter(t, "rejected_samples"),
        tendond_counter(t, "fallbacks"),
        tendond_counter(t, "solver_failures")
    );
    o.push_str(&latency_table(&s.latency_us));
    let _ = writeln!(
        o,
        "(stamped on CLOCK_MONOTONIC in both processes, from the intended tick time; \
         host stalls are in the tail)\n"
    );
    if let Some(png) = &files.png {
        let _ = writeln!(o, "figure:     {}", png.display());
    }
    let _ = writeln!(o, "histograms: {}/*.hgrm", files.hgrm_dir.display());
    let _ = writeln!(o, "everything: {}", files.out_dir.display());
    for w in &s.warnings {
        let _ = writeln!(o, "warning: {w}");
    }
    o
}
