//! The paper's Fig. 5, 6 and 7 from the protocol's runs.

use super::{EXCITATION_BELIEFS, Experiment, Reproduction, WEIGHT_BELIEFS};
use crate::plot::{self, Contour, HeatMap, PALETTE, Panel, PlotError, Series, Style};
use control::ControllerKind;
use model::{Model, Params};
use plant_sim::closed_loop::{ClosedLoopError, ControllerSetup, run_closed_loop};
use plant_sim::simulate::{Condition, Timing};
use std::path::Path;

/// Fig. 5: the max peak (hops 2..N) over (period, amplitude) per controller.
pub fn contour_panels(r: &Reproduction, out: &Path) -> Result<(), PlotError> {
    let contours = [Contour {
        level: r.threshold_n,
        label: format!("{:.0} N", r.threshold_n),
    }];
    for (kind, title) in [
        (ControllerKind::None, "(a) no assistance"),
        (ControllerKind::Nmpc, "(b) NMPC"),
        (
            ControllerKind::PdUnconstrained,
            "(c) unconstrained predictive PD",
        ),
        (ControllerKind::Pd, "(d) constrained predictive PD"),
    ] {
        let Some(runs) = r.runs(Experiment::Grid(kind)) else {
            continue;
        };
        let values: Vec<f64> = runs
            .runs
            .iter()
            .map(|x| x.summary.max_peak_after_first_hop_n)
            .collect();
        let periods_ms: Vec<f64> = r.grid.periods_s.iter().map(|t| t * 1000.0).collect();
        let title = format!("Peak tendon force, {title}");
        plot::heat_map(
            &out.join(format!("fig5-{}.png", kind.as_str())),
            &HeatMap {
                title: &title,
                x_label: "excitation period [ms]",
                y_label: "excitation amplitude",
                value_label: "max peak F_T, hops 2..N [N]",
                xs: &periods_ms,
                ys: &r.grid.amplitudes,
                values: &values,
                contours: &contours,
            },
        )?;
    }
    Ok(())
}

/// One recorded run for the time series.
struct Trace {
    t_s: Vec<f64>,
    excitation: Vec<f64>,
    activation: Vec<f64>,
    tendon_force_n: Vec<f64>,
    actuator_force_n: Vec<f64>,
}

fn trace(kind: ControllerKind, condition: Condition) -> Result<Trace, ClosedLoopError> {
    let params = Params::default();
    let plant = Model::new(&params);
    let timing = Timing {
        dt_s: params.integration.dt_s,
        zoh_s: control::ControlLimits::default().zoh_s,
    };
    let mut t = Trace {
        t_s: Vec::new(),
        excitation: Vec::new(),
        activation: Vec::new(),
        tendon_force_n: Vec::new(),
        actuator_force_n: Vec::new(),
    };
    let mut k = 0usize;
    run_closed_loop(
        &plant,
        condition,
        timing,
        &ControllerSetup::paper(kind),
        |s| {
            // Every 1 ms is plenty for a figure.
            if k.is_multiple_of(4) {
                t.t_s.push(s.t_s);
                t.excitation.push(s.excitation);
                t.activation.push(s.state.activation);
                t.tendon_force_n.push(s.outputs.tendon_force_n);
                t.actuator_force_n.push(s.actuator_force_n);
            }
            k += 1;
        },
        |_| {},
    )?;
    Ok(t)
}

fn series(label: String, xs: &[f64], ys: &[f64], colour: usize, style: Style) -> Series {
    Series {
        label,
        points: xs.iter().copied().zip(ys.iter().copied()).collect(),
        colour: PALETTE[colour % PALETTE.len()],
        style,
    }
}

/// Fig. 6: the hopping at T = 0.4 s for several amplitudes, NMPC and PD.
pub fn time_series(out: &Path, threshold_n: f64) -> Result<(), FigureError> {
    let amplitudes = [0.6, 0.8, 1.0];
    let hops = 4;
    let mut panels = vec![
        Panel::new(
            "Excitation (dashed) and activation, T = 0.4 s",
            "time [s]",
            "u, a",
        ),
        Panel::new(
            "Tendon force: no assistance (dashed) and NMPC",
            "time [s]",
            "F_T [N]",
        )
        .with_threshold_n(threshold_n),
        Panel::new(
            "Tendon force: constrained predictive PD",
            "time [s]",
            "F_T [N]",
        )
        .with_threshold_n(threshold_n),
        Panel::new(
            "Actuator force: NMPC (solid) and constrained PD (dashed)",
            "time [s]",
            "F_ac [N]",
        ),
    ];
    for (i, a) in amplitudes.into_iter().enumerate() {
        let c = Condition::new(a, 0.4, hops);
        let none = trace(ControllerKind::None, c)?;
        let nmpc = trace(ControllerKind::Nmpc, c)?;
        let pd = trace(ControllerKind::Pd, c)?;
        // (panel, what is drawn, which run, which signal, style)
        let drawn: [(usize, &str, &Trace, &[f64], Style); 7] = [
            (0, "u", &none, &none.excitation, Style::Dashed),
            (0, "a", &none, &none.activation, Style::Line),
            (1, "none", &none, &none.tendon_force_n, Style::Dashed),
            (1, "NMPC", &nmpc, &nmpc.tendon_force_n, Style::Line),
            (2, "PD", &pd, &pd.tendon_force_n, Style::Line),
            (3, "NMPC", &nmpc, &nmpc.actuator_force_n, Style::Line),
            (3, "PD", &pd, &pd.actuator_force_n, Style::Dashed),
        ];
        for (panel, name, run, values, style) in drawn {
            let label = format!("{name}, A = {a}");
            panels[panel]
                .series
                .push(series(label, &run.t_s, values, i, style));
        }
    }
    plot::panels(&out.join("fig6-time-series.png"), &panels, 1100, 330)?;
    Ok(())
}

/// Fig. 7: every hop's assisted peak against its unassisted peak, per belief.
pub fn sensitivity(r: &Reproduction, out: &Path) -> Result<(), PlotError> {
    let points = |e: Experiment| -> Vec<(f64, f64)> {
        let (Some(runs), Some(none)) = (r.runs(e), r.unassisted_for(e)) else {
            return Vec::new();
        };
        runs.runs
            .iter()
            .zip(&none.runs)
            .filter(|(_, u)| u.summary.max_peak_after_first_hop_n > r.threshold_n)
            .flat_map(|(a, u)| {
                u.summary.hop_peaks_n[1..]
                    .iter()
                    .copied()
                    .zip(a.summary.hop_peaks_n[1..].iter().copied())
            })
            .collect()
    };
    let reference = |label: &str| Series {
        label: label.to_owned(),
        points: points(Experiment::Grid(ControllerKind::Nmpc)),
        colour: plotters::style::RGBColor(0, 0, 0),
        style: Style::Points,
    };
    // One panel per belief: d = 0 in black, then each belief's runs.
    let belief_panel = |title: &str, zero: &str, beliefs: Vec<(String, Experiment)>| {
        let mut panel = Panel::new(
            title,
            "unassisted peak of the same hop [N]",
            "assisted peak [N]",
        )
        .with_threshold_n(r.threshold_n);
        panel.series.push(reference(zero));
        for (i, (label, e)) in beliefs.into_iter().enumerate() {
            panel.series.push(Series {
                label,
                points: points(e),
                colour: PALETTE[i % PALETTE.len()],
                style: Style::Points,
            });
        }
        panel
    };
    let excitation = belief_panel(
        "Excitation belief (eq. 11): NMPC peak per hop",
        "d = 0",
        EXCITATION_BELIEFS
            .into_iter()
            .map(|d| {
                let label = format!("d = {:+.0} %", d * 100.0);
                (label, Experiment::ExcitationBelief(d))
            })
            .collect(),
    );
    let weight = belief_panel(
        "Weight belief (eq. 12): NMPC peak per hop, plant mass (1 + d_w)·35 kg",
        "d_w = 0",
        WEIGHT_BELIEFS
            .into_iter()
            .map(|d_w| {
                let label = format!("d_w = {:+.0} %", d_w * 100.0);
                let kind = ControllerKind::Nmpc;
                (label, Experiment::WeightBelief { d_w, kind })
            })
            .collect(),
    );
    plot::panels(
        &out.join("fig7-sensitivity.png"),
        &[excitation, weight],
        1000,
        480,
    )
}

/// A figure that needed its own runs.
#[derive(Debug, thiserror::Error)]
pub enum FigureError {
    #[error(transparent)]
    Plot(#[from] PlotError),
    #[error(transparent)]
    Run(#[from] ClosedLoopError),
}
