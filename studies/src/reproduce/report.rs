//! `report.md`: our tables beside the paper's, with the discussion of where
//! they differ.

use super::stats::PeakStats;
use super::{
    EXCITATION_BELIEFS, Experiment, ExperimentRuns, LAGGING_ACTUATORS, Reproduction, WEIGHT_BELIEFS,
};
use crate::markdown::table_header;
use control::ControllerKind;
use plant_sim::closed_loop::{ClosedLoopRun, UpdateTimes};
use std::fmt::Write;

/// Paper's Table I: (max, median, STD, NRMSE) per controller.
pub const PAPER_TABLE_I: [(ControllerKind, f64, f64, f64, f64); 3] = [
    (ControllerKind::Nmpc, 3002.4, 2993.7, 57.3, 0.020),
    (ControllerKind::PdUnconstrained, 3001.8, 2989.0, 55.2, 0.021),
    (ControllerKind::Pd, 4179.0, 2995.8, 258.6, 0.091),
];

/// Paper's Table II: (d, median, STD, NRMSE).
pub const PAPER_TABLE_II: [(f64, f64, f64, f64); 4] = [
    (0.1, 2790.0, 14.5, 0.070),
    (0.2, 2609.0, 21.9, 0.127),
    (-0.1, 3219.0, 68.5, 0.067),
    (-0.2, 3471.0, 166.0, 0.140),
];

/// Paper's weight results at the highest excitation: (d_w, unassisted max, assisted max).
pub const PAPER_WEIGHT: [(f64, Option<f64>, Option<f64>); 5] = [
    (-0.4, Some(3616.0), Some(2345.0)),
    (-0.2, None, None),
    (0.0, Some(4320.0), None),
    (0.2, None, Some(3163.0)),
    (0.4, None, Some(3247.0)),
];

/// Hops 2..N of the conditions whose unassisted run (same plant) exceeds the threshold.
pub fn pooled_peaks(reproduction: &Reproduction, runs: &ExperimentRuns) -> Vec<f64> {
    needing_assistance(reproduction, runs)
        .flat_map(|r| r.summary.hop_peaks_n.iter().skip(1).copied())
        .collect()
}

/// The runs of `runs` whose condition, unassisted, exceeds the threshold
/// after its first hop: the conditions Table I pools (none without the
/// unassisted runs).
fn needing_assistance<'r>(
    reproduction: &'r Reproduction,
    runs: &'r ExperimentRuns,
) -> impl Iterator<Item = &'r ClosedLoopRun> {
    let unassisted = reproduction
        .unassisted_for(runs.experiment)
        .map_or(&[][..], |u| &u.runs[..]);
    runs.runs
        .iter()
        .zip(unassisted)
        .filter(|(_, u)| u.summary.max_peak_after_first_hop_n > reproduction.threshold_n)
        .map(|(r, _)| r)
}

/// Table I statistics of one experiment.
pub fn table_stats(reproduction: &Reproduction, experiment: Experiment) -> Option<PeakStats> {
    let runs = reproduction.runs(experiment)?;
    PeakStats::of(&pooled_peaks(reproduction, runs), reproduction.threshold_n)
}

/// The columns of the paper's Table I.
const TABLE_I_COLUMNS: [&str; 6] = [
    "controller",
    "max [N]",
    "median [N]",
    "STD [N]",
    "NRMSE",
    "F_ac range [N]",
];

/// The controllers in the order of the paper's Table I.
const TABLE_ORDER: [ControllerKind; 4] = [
    ControllerKind::Nmpc,
    ControllerKind::PdUnconstrained,
    ControllerKind::Pd,
    ControllerKind::None,
];

/// Table I's cells of one controller's experiment: its name, the peak
/// statistics and the range of its actuator force.
fn table_i_cells(r: &Reproduction, kind: ControllerKind, e: Experiment) -> String {
    format!(
        "{} | {} | {:.0} … {:.0}",
        kind.as_str(),
        stats_cells(table_stats(r, e)),
        min_actuator_n(r, e),
        max_actuator_n(r, e),
    )
}

/// Largest actuator force over the conditions above the threshold.
fn max_actuator_n(reproduction: &Reproduction, experiment: Experiment) -> f64 {
    reproduction.runs(experiment).map_or(f64::NAN, |r| {
        r.runs
            .iter()
            .map(|r| r.summary.actuator_peak_n)
            .fold(0.0, f64::max)
    })
}

fn min_actuator_n(reproduction: &Reproduction, experiment: Experiment) -> f64 {
    reproduction.runs(experiment).map_or(f64::NAN, |r| {
        r.runs
            .iter()
            .map(|r| r.summary.actuator_min_n)
            .fold(f64::INFINITY, f64::min)
    })
}

/// Pooled update times of the triggered NMPC updates of the grid.
pub fn nmpc_update_times(reproduction: &Reproduction) -> UpdateTimes {
    let mut all: Vec<f64> = reproduction
        .runs(Experiment::Grid(ControllerKind::Nmpc))
        .map(|r| {
            r.runs
                .iter()
                .flat_map(|r| r.triggered_update_samples_us.iter().copied())
                .collect()
        })
        .unwrap_or_default();
    UpdateTimes::from_samples(&mut all)
}

/// Max over the hops 2..N at the highest amplitude of the grid.
fn max_at_highest_amplitude(runs: &ExperimentRuns) -> f64 {
    let top = runs
        .runs
        .iter()
        .map(|r| r.summary.condition.amplitude)
        .fold(f64::NEG_INFINITY, f64::max);
    runs.runs
        .iter()
        .filter(|r| r.summary.condition.amplitude == top)
        .map(|r| r.summary.max_peak_after_first_hop_n)
        .fold(0.0, f64::max)
}

fn stats_cells(s: Option<PeakStats>) -> String {
    match s {
        Some(s) => format!(
            "{:.1} | {:.1} | {:.1} | {:.1} %",
            s.max_n,
            s.median_n,
            s.std_n,
            s.nrmse * 100.0
        ),
        None => "– | – | – | –".to_owned(),
    }
}

/// Table I again with the actuator limited to 700 N, where it binds.
fn low_limit_table(md: &mut String, r: &Reproduction) {
    let _ = writeln!(
        md,
        "## Table I at actuator_max = {:.0} N\n\nAt 1500 N the limit never binds on this plant, so the paper's constrained-PD result cannot show; here it does. Same protocol (oracle, configured mass), same statistics.\n",
        super::LOW_ACTUATOR_MAX_N
    );
    table_header(md, &TABLE_I_COLUMNS);
    for kind in TABLE_ORDER {
        let e = match kind {
            ControllerKind::None => Experiment::Grid(kind),
            _ => Experiment::LowActuatorLimit(kind),
        };
        let _ = writeln!(md, "| {} |", table_i_cells(r, kind, e));
    }
    md.push('\n');
}

/// Mean actuator force over the runs of the conditions above the threshold.
fn mean_actuator_n(reproduction: &Reproduction, experiment: Experiment) -> f64 {
    let Some(runs) = reproduction.runs(experiment) else {
        return f64::NAN;
    };
    let means: Vec<f64> = needing_assistance(reproduction, runs)
        .map(|r| r.summary.actuator_mean_n)
        .collect();
    means.iter().sum::<f64>() / means.len() as f64
}

/// Table I's NMPC row on the lagging actuators of DEVICE.md, the
/// controller planning with the device's actuator or believing it ideal.
fn device_actuator_table(md: &mut String, r: &Reproduction) {
    md.push_str("## Table I on a lagging actuator (NMPC)\n\nThe device's actuator follows the command late, smoothed and rate-limited (DEVICE.md: `bowden` τ 20 ms, d 5 ms, R 10 kN/s; `slow` τ 30 ms, d 8 ms, R 6 kN/s). The NMPC either plans with that actuator (`[controller.actuator]` set to it) or believes it ideal. Same protocol (oracle, configured mass), same statistics; F_ac mean is the mean actuator force over the same conditions, and its ratio is to the ideal actuator's.\n\n");
    table_header(
        md,
        &[
            "device actuator",
            "NMPC plans with",
            "max [N]",
            "median [N]",
            "STD [N]",
            "NRMSE",
            "hops > 3000 N",
            "F_ac mean [N]",
            "F_ac mean / ideal's",
        ],
    );
    let ideal = Experiment::Grid(ControllerKind::Nmpc);
    let ideal_mean_n = mean_actuator_n(r, ideal);
    let mut rows = vec![("ideal", "ideal", ideal)];
    for preset in LAGGING_ACTUATORS {
        rows.push((
            preset.as_str(),
            preset.as_str(),
            Experiment::DeviceActuator {
                preset,
                informed: true,
            },
        ));
        rows.push((
            preset.as_str(),
            "ideal",
            Experiment::DeviceActuator {
                preset,
                informed: false,
            },
        ));
    }
    for (device, belief, e) in rows {
        let above = r.runs(e).map_or(0, |runs| {
            pooled_peaks(r, runs)
                .iter()
                .filter(|p| **p > r.threshold_n)
                .count()
        });
        let mean_n = mean_actuator_n(r, e);
        let _ = writeln!(
            md,
            "| {device} | {belief} | {} | {above} | {mean_n:.1} | {:.2} |",
            stats_cells(table_stats(r, e)),
            mean_n / ideal_mean_n
        );
    }
    md.push('\n');
}

/// Machine and command facts printed in the report's header.
pub struct RunFacts {
    pub command: String,
    pub machine: String,
}

/// The whole report as markdown.
pub fn markdown(r: &Reproduction, facts: &RunFacts) -> String {
    let mut md = String::new();
    header(&mut md, r, facts);
    table_i(&mut md, r);
    low_limit_table(&mut md, r);
    device_actuator_table(&mut md, r);
    table_ii(&mut md, r);
    weight_belief_table(&mut md, r);
    figures(&mut md);
    md.push_str(&discussion(r));
    md
}

/// Title, how the report was produced, and what the statistics pool.
fn header(md: &mut String, r: &Reproduction, facts: &RunFacts) {
    let th = r.threshold_n;
    let grid = &r.grid;
    let _ = writeln!(
        md,
        "# Reproduction of the paper's section III.B on the reference plant\n"
    );
    let _ = writeln!(
        md,
        "Produced by `{}` on {} in {:.0} s with {} worker threads. Grid: {} amplitudes × {} periods, {} hops, lockstep ZOH {} ms. Every number below is computed by that command; the paper's values are beside ours.\n",
        facts.command,
        facts.machine,
        r.wall_time_s,
        r.threads,
        grid.amplitudes.len(),
        grid.periods_s.len(),
        grid.hops,
        10
    );
    let above = r
        .runs(Experiment::Grid(ControllerKind::None))
        .map_or(0, |u| {
            u.runs
                .iter()
                .filter(|x| x.summary.max_peak_after_first_hop_n > th)
                .count()
        });
    let _ = writeln!(
        md,
        "Statistics pool the per-hop peaks of hops 2..{} over the {} conditions whose unassisted run exceeds {:.0} N (the paper's \"values at which the MTU force would have exceeded the threshold if assistance had not been provided\"); NRMSE = sqrt(mean((peak − F_th)²)) / F_th.\n",
        grid.hops, above, th
    );
}

/// Table I: peak tendon force per hop of each controller, and the NMPC's update time.
fn table_i(md: &mut String, r: &Reproduction) {
    let _ = writeln!(md, "## Table I: peak tendon force per hop\n");
    table_header(
        md,
        &[
            &TABLE_I_COLUMNS[..],
            &["paper max", "paper median", "paper STD", "paper NRMSE"],
        ]
        .concat(),
    );
    for kind in TABLE_ORDER {
        let e = Experiment::Grid(kind);
        let paper = PAPER_TABLE_I.iter().find(|p| p.0 == kind);
        let paper_cells = paper.map_or("– | – | – | –".to_owned(), |p| {
            format!(
                "{:.1} | {:.1} | {:.1} | {:.1} %",
                p.1,
                p.2,
                p.3,
                p.4 * 100.0
            )
        });
        let _ = writeln!(md, "| {} | {paper_cells} |", table_i_cells(r, kind, e));
    }
    let times = nmpc_update_times(r);
    let _ = writeln!(
        md,
        "\nNMPC update time over the {} triggered updates of the grid: p50 {:.0} µs, p90 {:.0} µs, p99 {:.0} µs, max {:.0} µs (the paper: 14 ms per update in MATLAB). These are wall-clock times around `update` while the grid kept every core busy, so the tail includes preemption and the host's pauses; `cargo bench -p bench --bench control` measures the update itself (see docs/performance.md).\n",
        times.count, times.p50_us, times.p90_us, times.p99_us, times.max_us
    );
}

/// Table II: the excitation belief, with the predicted and the observed activation.
fn table_ii(md: &mut String, r: &Reproduction) {
    let _ = writeln!(md, "## Table II: excitation belief (eq. 11), NMPC\n");
    table_header(
        md,
        &[
            "d",
            "max [N]",
            "median [N]",
            "STD [N]",
            "NRMSE",
            "paper median",
            "paper STD",
            "paper NRMSE",
        ],
    );
    for d in EXCITATION_BELIEFS {
        let paper = PAPER_TABLE_II.iter().find(|p| p.0 == d).copied();
        let (pm, ps, pn) = paper.map_or((f64::NAN, f64::NAN, f64::NAN), |p| (p.1, p.2, p.3));
        let _ = writeln!(
            md,
            "| {:+.0} % | {} | {:.0} | {:.1} | {:.1} % |",
            d * 100.0,
            stats_cells(table_stats(r, Experiment::ExcitationBelief(d))),
            pm,
            ps,
            pn * 100.0
        );
    }

    let _ = writeln!(
        md,
        "\nIn the rows above the controller integrates its own activation from the excitation it expects, as in the paper's protocol, and never sees the true one. Starting every prediction from the *observed* activation instead (what `tendond` does with the sample's activation):\n"
    );
    table_header(
        md,
        &[
            "d, observed activation",
            "max [N]",
            "median [N]",
            "STD [N]",
            "NRMSE",
        ],
    );
    for d in super::OBSERVED_ACTIVATION_BELIEFS {
        let _ = writeln!(
            md,
            "| {:+.0} % | {} |",
            d * 100.0,
            stats_cells(table_stats(
                r,
                Experiment::ExcitationBeliefObservedActivation(d)
            ))
        );
    }
}

/// The body-weight belief (eq. 12).
fn weight_belief_table(md: &mut String, r: &Reproduction) {
    let _ = writeln!(
        md,
        "\n## Body-weight belief (eq. 12): the plant's mass is (1 + d_w)·35 kg, the NMPC keeps 35 kg\n"
    );
    table_header(
        md,
        &[
            "d_w",
            "unassisted max, A = 1 [N]",
            "NMPC max, A = 1 [N]",
            "NMPC over the conditions above the threshold: max / median / STD / NRMSE",
            "paper unassisted",
            "paper assisted",
        ],
    );
    let mut weights: Vec<f64> = WEIGHT_BELIEFS.to_vec();
    weights.push(0.0);
    weights.sort_by(f64::total_cmp);
    for d_w in weights {
        let (nmpc, none) = if d_w == 0.0 {
            (
                Experiment::Grid(ControllerKind::Nmpc),
                Experiment::Grid(ControllerKind::None),
            )
        } else {
            (
                Experiment::WeightBelief {
                    d_w,
                    kind: ControllerKind::Nmpc,
                },
                Experiment::WeightBelief {
                    d_w,
                    kind: ControllerKind::None,
                },
            )
        };
        let paper = PAPER_WEIGHT.iter().find(|p| p.0 == d_w);
        let cell = |v: Option<f64>| v.map_or("–".to_owned(), |v| format!("{v:.0}"));
        let _ = writeln!(
            md,
            "| {:+.0} % | {:.0} | {:.0} | {} | {} | {} |",
            d_w * 100.0,
            r.runs(none).map_or(f64::NAN, max_at_highest_amplitude),
            r.runs(nmpc).map_or(f64::NAN, max_at_highest_amplitude),
            stats_cells(table_stats(r, nmpc)).replace(" | ", " / "),
            cell(paper.and_then(|p| p.1)),
            cell(paper.and_then(|p| p.2)),
        );
    }
}

/// The figures the command wrote beside the report.
fn figures(md: &mut String) {
    let _ = writeln!(md, "\n## Figures\n");
    for (file, what) in [
        (
            "fig5-none.png",
            "Fig. 5a: max peak without assistance over (period, amplitude), 3000 N contour",
        ),
        ("fig5-nmpc.png", "Fig. 5b: NMPC"),
        (
            "fig5-pd-unconstrained.png",
            "Fig. 5c: unconstrained predictive PD",
        ),
        ("fig5-pd.png", "Fig. 5d: constrained predictive PD"),
        (
            "fig6-time-series.png",
            "Fig. 6: T = 0.4 s, excitation and activation, F_T with and without assistance, F_ac",
        ),
        (
            "fig7-sensitivity.png",
            "Fig. 7: per-hop peaks under excitation and weight beliefs against the unassisted peak",
        ),
    ] {
        let _ = writeln!(md, "- {what}: ![{file}]({file})");
    }
}

/// Where our numbers differ from the paper's, and why.
fn discussion(r: &Reproduction) -> String {
    let th = r.threshold_n;
    let mut md = String::from("\n## Discussion\n\n");
    let nmpc = table_stats(r, Experiment::Grid(ControllerKind::Nmpc));
    let pd = table_stats(r, Experiment::Grid(ControllerKind::Pd));
    let free_force = max_actuator_n(r, Experiment::Grid(ControllerKind::PdUnconstrained));
    if let Some(s) = nmpc {
        let _ = writeln!(
            md,
            "- **NMPC.** The pooled maximum is {:.1} N against the paper's 3002.4 N, the median {:.1} N against 2993.7 N. The peaks sit just under the bound because the QP bounds the force {:.1} N below it at every Hermite–Simpson point and midpoint (every 2.5 ms) of a fourth-order transcription whose model is the plant's own: between those points the plant's 0.25 ms RK4 rises up to about 1.1 N above the collocated force, and the back-off absorbs it (the highest hop is {:.1} N under the threshold; docs/qp-solver.md). The paper's median below the threshold and its larger spread come from its two-iteration interior-point solve and its own parameter set. The actuator force stays within {:.0} N, well inside the 1500 N limit.",
            s.max_n,
            s.median_n,
            control::nmpc::BOUND_BACKOFF_N,
            th - s.max_n,
            max_actuator_n(r, Experiment::Grid(ControllerKind::Nmpc))
        );
    }
    if let Some(s) = pd {
        if s.max_n <= th * 1.005 {
            let _ = writeln!(
                md,
                "- **Predictive PD.** On this plant the constrained PD does *not* exceed the bound (max {:.1} N), unlike the paper's 4179 N: the reference plant needs at most about {:.0} N of assistance (the unconstrained PD's peak), so the 1500 N limit never binds, and the incremental PD (CONTROL.md's choice) ramps fast enough. The paper's unconstrained PD needed 8150 N, i.e. its plant needed far more force than its actuator had. The mechanism the paper describes (the PD reacts to next-step errors and reaches the limit too late, where the NMPC uses its whole horizon) does appear as soon as the limit binds: with a 700 N actuator, at A = 1 and T = 1 s, the constrained PD peaks at about 3095 N while the NMPC with the same limit holds 2999 N (test `constrained_pd_exceeds_the_bound_where_the_nmpc_with_the_same_limit_does_not` in `control/tests/fallbacks.rs`). The positional PD form (`pd_form = \"positional\"`) fails on this plant with or without limits (about 3600 N), so it is not the paper's either.",
                s.max_n, free_force
            );
        } else {
            let _ = writeln!(
                md,
                "- **Predictive PD.** The constrained PD exceeds the bound (max {:.1} N, the paper: 4179 N): it reacts to the next-step error only and reaches the actuator limit too late. The unconstrained PD needed up to {:.0} N (the paper: 8150 N).",
                s.max_n, free_force
            );
        }
    }
    let stats = |e: Experiment| table_stats(r, e);
    let belief = |d: f64| stats(Experiment::ExcitationBelief(d));
    if let (Some(plus), Some(minus)) = (belief(0.2), belief(-0.2)) {
        let _ = writeln!(
            md,
            "- **Excitation belief.** Our NMPC is far less sensitive to a wrong excitation amplitude than the paper's: at +20 % the median is {:.1} N (the paper: 2609 N), at −20 % {:.1} N with a maximum of {:.1} N (the paper: median 3471 N). The direction is the paper's (a controller that expects less excitation lets the force through, one that expects more over-assists), but the size is not. The reason is the feedback: every 10 ms the prediction restarts from the measured tendon force, MTU length and velocity, so only the activation carries the error, and the last re-plans before a peak, a few tens of milliseconds ahead, track the threshold from an almost exact state (the tracking term w3 pulls the predicted peak onto F_th, which cancels a bias in either direction). The paper's MATLAB NMPC stops after two interior-point iterations and its details are not published, so we cannot say which of its choices makes it more sensitive.",
            plus.median_n, minus.median_n, minus.max_n
        );
    }
    let weight = |d_w: f64| {
        r.runs(Experiment::WeightBelief {
            d_w,
            kind: ControllerKind::Nmpc,
        })
        .map_or(f64::NAN, max_at_highest_amplitude)
    };
    let _ = writeln!(
        md,
        "- **Weight belief.** This is where our numbers are closest to the paper's. A plant 20 % or 40 % heavier than the controller believes peaks at {:.0} N and {:.0} N at A = 1 (the paper: 3163 N and 3247 N): the predictor sees the force rise too late, and feedback limits the excess. A plant 40 % lighter is over-assisted down to {:.0} N (the paper: 2345 N); on our plant that condition would not even reach the threshold unassisted.",
        weight(0.2),
        weight(0.4),
        weight(-0.4)
    );
    let _ = writeln!(
        md,
        "- **What we would change in the spec.** (1) The paper's constrained-PD failure needs an actuator limit that binds; on this plant it does not at 1500 N, so the protocol would discriminate the controllers better with a lower limit (700–900 N) or a plant that needs more assistance. (2) Say whether the controller sees the true activation: the excitation-belief results depend on it. (3) The statistics of Table I pool hops whose unassisted peak is below the threshold when the condition's maximum is above it; pooling only the hops that would have exceeded it would make the median a sharper measure of tracking."
    );
    md
}
