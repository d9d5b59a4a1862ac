//! The validation study as text: markdown for the record, a few lines for the console.

use super::{BLOW_UP_VMAX, StabilityRun, Study};
use crate::markdown::table_header;
use model::Model;
use std::fmt::Write;

/// How a near-zero-activation run ended, in words.
pub fn outcome(run: &StabilityRun) -> String {
    match (run.failure, run.blow_up_s) {
        (Some(f), Some(b)) => format!(
            "fails: fibre speed above {BLOW_UP_VMAX} V_max at t = {:.2} ms (a = {:.2e}), state not finite from t = {:.2} ms",
            b * 1e3,
            run.blow_up_activation.unwrap_or(f64::NAN),
            f.first_non_finite_s * 1e3
        ),
        (Some(f), None) => format!(
            "fails: state not finite from t = {:.2} ms",
            f.first_non_finite_s * 1e3
        ),
        (None, Some(b)) => format!(
            "diverges: fibre speed above {BLOW_UP_VMAX} V_max from t = {:.2} ms (a = {:.2e}; max {:.3e} m/s)",
            b * 1e3,
            run.blow_up_activation.unwrap_or(f64::NAN),
            run.max_abs_fiber_velocity_mps
        ),
        (None, None) => format!(
            "stays bounded for {:.2} s (max fibre speed {:.3} m/s)",
            run.simulated_s, run.max_abs_fiber_velocity_mps
        ),
    }
}

fn percent(x: f64) -> String {
    format!("{:.2} %", 100.0 * x)
}

/// The columns of the force-velocity comparison.
const COMPARISON_COLUMNS: [&str; 10] = [
    "A",
    "T [s]",
    "hops",
    "NRMSE vs CEINMS",
    "R² vs CEINMS",
    "NRMSE vs De Groote",
    "R² vs De Groote",
    "max peak linear [N]",
    "max peak CEINMS [N]",
    "max peak De Groote [N]",
];

/// The columns of the near-zero-activation runs.
const STABILITY_COLUMNS: [&str; 5] = [
    "scenario",
    "damping b",
    "outcome",
    "largest F_T seen [N]",
    "activation at end",
];

/// An agreement as (NRMSE of range in %, R² to 4 decimals).
fn cells(a: &super::Agreement) -> (String, String) {
    (percent(a.nrmse_of_range), format!("{:.4}", a.r_squared))
}

/// The markdown report; `figure` is the PNG's file name beside it.
pub fn markdown(study: &Study, model: &Model, figure: &str) -> String {
    let mut md = String::new();
    let dt_ms = study.timing.dt_s * 1e3;
    let _ = writeln!(
        md,
        "# Model validation on hopping trajectories\n\n\
         Written by `tendon-study validate-model`. The evidence of the paper's section III.A,\n\
         on this project's hopping plant (MODEL.md) instead of the paper's walking,\n\
         running and dynamometer data: every run starts from the plant's static\n\
         equilibrium, with no actuator force, RK4 at dt = {dt_ms} ms.\n\n\
         ![tendon force traces]({figure})\n"
    );
    let _ = writeln!(
        md,
        "## 1. Linearised against nonlinear force-velocity relation (the paper's Fig. 4)\n\n\
         The model under test is the paper's: f_V(ṽ) = k1·ṽ + k2 with k1 = 2.2, k2 = 1, and\n\
         parallel damping b = {b}, so the fibre velocity is explicit (eq. 5). The references\n\
         keep everything else and replace f_V by a nonlinear curve: the default CEINMS\n\
         points (piecewise linear) or the smooth De Groote et al. (2016) curve; their fibre\n\
         velocity solves the force balance by a safeguarded Newton iteration.\n\n\
         **NRMSE** = RMS(F_T,linear − F_T,reference) / (max − min of F_T,reference), over\n\
         every {dt_ms} ms sample of all hops (the first hop, from rest, included).\n\
         **R²** = squared Pearson correlation of the two tendon-force traces (the paper's\n\
         \"correlation coefficient R²\"). The paper reports 5.2–7.7 % NRMSE and R² of\n\
         0.937–0.982 for the linearised model against CEINMS.\n",
        b = model.damping()
    );
    table_header(&mut md, &COMPARISON_COLUMNS);
    for c in &study.comparisons {
        let ((cei_nrmse, cei_r2), (dg_nrmse, dg_r2)) =
            (cells(&c.vs_ceinms), cells(&c.vs_de_groote));
        let _ = writeln!(
            md,
            "| {} | {} | {} | {cei_nrmse} | {cei_r2} | {dg_nrmse} | {dg_r2} | {:.1} | {:.1} | {:.1} |",
            c.amplitude,
            c.period_s,
            c.hops,
            c.max_peak_linear_n,
            c.max_peak_ceinms_n,
            c.max_peak_de_groote_n
        );
    }
    let _ = writeln!(
        md,
        "\n## 2. Near zero activation: with and without parallel damping\n\n\
         The paper notes that its earlier, undamped model becomes unstable whenever\n\
         activation is close to zero. Undamped here means the same linearised model with\n\
         b = 0: the denominator of the fibre velocity, F0·(k1·a·f_L + b), then vanishes\n\
         with the activation. A fibre speed above {BLOW_UP_VMAX} V_max ({:.2} m/s) is\n\
         counted as a blow-up; fibre velocity is taken from successive fibre lengths.\n",
        BLOW_UP_VMAX * model.max_velocity_mps()
    );
    table_header(&mut md, &STABILITY_COLUMNS);
    for case in &study.stability {
        for run in [&case.damped, &case.undamped] {
            let _ = writeln!(
                md,
                "| {} ({}) | {} | {} | {:.1} | {:.3e} |",
                case.name,
                case.description,
                run.damping,
                outcome(run),
                run.max_tendon_force_n,
                run.last_activation
            );
        }
    }
    md
}

/// A few lines for the terminal.
pub fn console(study: &Study) -> String {
    let mut text = String::from("linearised F-V vs nonlinear (NRMSE of range, R²):\n");
    for c in &study.comparisons {
        let ((cei_nrmse, cei_r2), (dg_nrmse, dg_r2)) =
            (cells(&c.vs_ceinms), cells(&c.vs_de_groote));
        let _ = writeln!(
            text,
            "  A = {:<4} T = {:<4} s   CEINMS {cei_nrmse} / {cei_r2}   De Groote {dg_nrmse} / {dg_r2}",
            c.amplitude, c.period_s,
        );
    }
    text += "near zero activation:\n";
    for case in &study.stability {
        let _ = writeln!(
            text,
            "  {:<8} damped:   {}",
            case.name,
            outcome(&case.damped)
        );
        let _ = writeln!(text, "  {:<8} undamped: {}", "", outcome(&case.undamped));
    }
    text
}
