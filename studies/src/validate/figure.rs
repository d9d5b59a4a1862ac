//! The validation figure: tendon force of the linearised and nonlinear models
//! on one hopping condition, then a release after activity with and without damping.

use super::{BLOW_UP_VMAX, ForceVelocityComparison, StabilityCase, Study};
use crate::plot::{self, PALETTE, Panel, PlotError, Series, Style};
use std::path::Path;

/// Every 4th sample (1 ms at the default step) is plenty for a figure.
const EVERY: usize = 4;

pub fn draw(path: &Path, study: &Study, threshold_n: f64) -> Result<(), PlotError> {
    let mut panels = Vec::new();
    if let Some(c) = study.comparisons.first() {
        panels.push(comparison_panel(c, study.timing.dt_s, threshold_n));
    }
    if let Some(case) = study.stability.iter().find(|c| c.name == "release") {
        panels.extend(release_panels(case));
    }
    plot::panels(path, &panels, 1100, 360)
}

/// The tendon force of the three force-velocity models on one condition.
fn comparison_panel(c: &ForceVelocityComparison, dt_s: f64, threshold_n: f64) -> Panel {
    let names = [
        "linearised F-V (the paper's model)",
        "CEINMS points F-V",
        "De Groote F-V",
    ];
    let styles = [Style::Line, Style::Dashed, Style::Dashed];
    let series = c
        .traces_n
        .iter()
        .zip(names)
        .zip(styles)
        .enumerate()
        .map(|(i, ((trace, name), style))| Series {
            label: name.to_owned(),
            points: trace
                .iter()
                .enumerate()
                .step_by(EVERY)
                .map(|(k, f)| (k as f64 * dt_s, *f))
                .collect(),
            colour: PALETTE[i],
            style,
        })
        .collect();
    Panel {
        title: format!(
            "Tendon force, A = {}, T = {} s: linearised vs nonlinear force-velocity",
            c.amplitude, c.period_s
        ),
        x_label: "time [s]".into(),
        y_label: "tendon force [N]".into(),
        series,
        y_range: None,
        reference_lines: vec![(threshold_n, format!("{threshold_n} N threshold"))],
    }
}

/// The release after one hop, damped and undamped: tendon force, then
/// fibre velocity.
fn release_panels(case: &StabilityCase) -> [Panel; 2] {
    let runs = [(&case.damped, PALETTE[0]), (&case.undamped, PALETTE[1])];
    let label = |b: f64| format!("damping b = {b}");
    let force_top = 1.3 * case.damped.max_tendon_force_n;
    let v_limit = case.damped.blow_up_speed_mps;
    [
        Panel {
            title: "Release after one hop (A = 1, T = 0.4 s): tendon force".into(),
            x_label: "time [s]".into(),
            y_label: "tendon force [N]".into(),
            series: runs
                .iter()
                .map(|(run, colour)| Series {
                    label: label(run.damping),
                    points: run.tendon_force_n.iter().step_by(EVERY).copied().collect(),
                    colour: *colour,
                    style: Style::Line,
                })
                .collect(),
            y_range: Some((0.0, force_top)),
            reference_lines: Vec::new(),
        },
        Panel {
            title: format!(
                "Release: fibre velocity (clipped at ±{BLOW_UP_VMAX} V_max, the blow-up criterion)"
            ),
            x_label: "time [s]".into(),
            y_label: "fibre velocity [m/s]".into(),
            series: runs
                .iter()
                .map(|(run, colour)| Series {
                    label: label(run.damping),
                    // Every sample: a blow-up can last a few steps only.
                    points: run.fiber_velocity_mps.clone(),
                    colour: *colour,
                    style: Style::Line,
                })
                .collect(),
            y_range: Some((-1.05 * v_limit, 1.05 * v_limit)),
            reference_lines: Vec::new(),
        },
    ]
}
