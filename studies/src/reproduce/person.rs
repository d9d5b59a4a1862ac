//! The person as a device sees them: the hard conditions hopped by a
//! varying person with a noisy EMG, under each excitation source; a plant
//! heavier or lighter than the controller's starting belief, with the mass
//! estimated or configured; and a figure of the predicted excitation against
//! the true one through a change of pace. All with the NMPC.

use crate::markdown::table_header;
use crate::plot::{self, PALETTE, Panel, PlotError, Series, Style};
use control::{ControllerKind, ExcitationSource, MassSource};
use model::{Model, Params};
use plant_sim::closed_loop::{ClosedLoopError, ClosedLoopRun, ControllerSetup, run_closed_loop};
use plant_sim::person::Variation;
use plant_sim::simulate::{Condition, Simulation, Timing};
use rayon::prelude::*;
use std::fmt::Write as _;
use std::path::Path;

/// Seeds of the varying person.
pub const SEEDS: [u64; 3] = [1, 2, 3];
/// Plant mass errors against the controller's starting belief, (1 + d)·35 kg.
pub const MASS_ERRORS: [f64; 4] = [-0.4, -0.2, 0.2, 0.4];
const HOPS: usize = 12;
const AMPLITUDES: [f64; 3] = [0.8, 0.9, 1.0];
const PERIODS_S: [f64; 4] = [0.3, 0.4, 0.5, 0.6];
const SOURCES: [ExcitationSource; 3] = [
    ExcitationSource::Oracle,
    ExcitationSource::Predicted,
    ExcitationSource::Configured,
];

fn timing(params: &Params) -> Timing {
    Timing {
        dt_s: params.integration.dt_s,
        zoh_s: control::ControlLimits::default().zoh_s,
    }
}

fn setup(excitation: ExcitationSource, mass: MassSource) -> ControllerSetup {
    let mut s = ControllerSetup::reference(ControllerKind::Nmpc);
    s.config.excitation_source = excitation;
    s.config.mass_source = mass;
    s
}

fn max_from(run: &ClosedLoopRun, first_hop: usize) -> f64 {
    run.summary
        .hop_peaks_n
        .iter()
        .skip(first_hop)
        .copied()
        .fold(0.0, f64::max)
}

/// One excitation source over the hard conditions and the seeds.
#[derive(Debug, Clone)]
pub struct SourceRow {
    pub source: ExcitationSource,
    /// Largest and median peak over hops 3.. of every run.
    pub max_n: f64,
    pub median_n: f64,
    /// Largest excess of a run's max over the oracle run of the same condition and seed.
    pub oracle_gap_n: f64,
    pub max_actuator_n: f64,
    pub mean_actuator_n: f64,
    pub mean_rmse: f64,
}

/// One plant mass, with the mass estimated or configured.
#[derive(Debug, Clone)]
pub struct MassRow {
    pub d: f64,
    pub source: MassSource,
    pub plant_mass_kg: f64,
    /// Largest peak over hops 4..
    pub max_n: f64,
    pub mass_estimate_kg: f64,
}

/// The study's results.
#[derive(Debug, Clone)]
pub struct PersonStudy {
    pub conditions: Vec<(f64, f64)>,
    pub sources: Vec<SourceRow>,
    pub mass: Vec<MassRow>,
}

/// The (A, T) of the candidates whose steady unassisted peaks exceed the threshold.
fn hard_conditions(model: &Model, params: &Params) -> Vec<(f64, f64)> {
    let mut hard = Vec::new();
    for a in AMPLITUDES {
        for t in PERIODS_S {
            let run = Simulation::new(model, Condition::new(a, t, HOPS), timing(params))
                .map(|s| s.run_open_loop(|_| {}));
            if run.is_ok_and(|r| {
                r.max_peak_after_first_hop_n > control::ControlLimits::default().threshold_n
            }) {
                hard.push((a, t));
            }
        }
    }
    hard
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v.get(v.len() / 2).copied().unwrap_or(f64::NAN)
}

/// Runs the varying-person and the mass studies on all cores.
pub fn run_study() -> Result<PersonStudy, ClosedLoopError> {
    let params = Params::default();
    let model = Model::new(&params);
    let conditions = hard_conditions(&model, &params);
    let jobs: Vec<(usize, u64, usize)> = (0..conditions.len())
        .flat_map(|c| {
            SEEDS
                .iter()
                .flat_map(move |&s| (0..SOURCES.len()).map(move |k| (c, s, k)))
        })
        .collect();
    let runs = jobs
        .par_iter()
        .map(|&(c, seed, k)| {
            let (a, t) = conditions[c];
            let condition = Condition::new(a, t, HOPS).with_variation(Variation::hard(seed));
            let s = setup(SOURCES[k], MassSource::Estimated);
            run_closed_loop(&model, condition, timing(&params), &s, |_| {}, |_| {})
        })
        .collect::<Result<Vec<_>, _>>()?;
    let oracle_max = |c: usize, seed: u64| {
        jobs.iter()
            .zip(&runs)
            .find(|((cc, s, k), _)| *cc == c && *s == seed && *k == 0)
            .map_or(f64::NAN, |(_, r)| max_from(r, 2))
    };
    let sources = (0..SOURCES.len())
        .map(|k| {
            let mine: Vec<(&(usize, u64, usize), &ClosedLoopRun)> =
                jobs.iter().zip(&runs).filter(|(j, _)| j.2 == k).collect();
            let peaks: Vec<f64> = mine
                .iter()
                .flat_map(|(_, r)| r.summary.hop_peaks_n.iter().skip(2).copied())
                .collect();
            let n = mine.len().max(1) as f64;
            SourceRow {
                source: SOURCES[k],
                max_n: peaks.iter().copied().fold(0.0, f64::max),
                median_n: median(peaks),
                oracle_gap_n: mine
                    .iter()
                    .map(|((c, s, _), r)| max_from(r, 2) - oracle_max(*c, *s))
                    .fold(f64::NEG_INFINITY, f64::max),
                max_actuator_n: mine
                    .iter()
                    .map(|(_, r)| r.summary.actuator_peak_n)
                    .fold(0.0, f64::max),
                mean_actuator_n: mine
                    .iter()
                    .map(|(_, r)| r.summary.actuator_mean_n)
                    .sum::<f64>()
                    / n,
                mean_rmse: mine
                    .iter()
                    .filter_map(|(_, r)| r.excitation_prediction_rmse)
                    .sum::<f64>()
                    / n,
            }
        })
        .collect();
    Ok(PersonStudy {
        conditions,
        sources,
        mass: mass_study(&params)?,
    })
}

/// The plant's mass is (1 + d)·35 kg; the controller starts from 35 kg.
fn mass_study(params: &Params) -> Result<Vec<MassRow>, ClosedLoopError> {
    let jobs: Vec<(f64, MassSource)> = MASS_ERRORS
        .iter()
        .flat_map(|&d| [MassSource::Estimated, MassSource::Configured].map(|m| (d, m)))
        .collect();
    jobs.par_iter()
        .map(|&(d, source)| {
            let plant = Model::new(params).with_mass((1.0 + d) * params.body.mass_kg);
            let condition =
                Condition::new(1.0, 0.4, HOPS + 4).with_variation(Variation::hard(SEEDS[0]));
            let s = setup(ExcitationSource::Predicted, source);
            let run = run_closed_loop(&plant, condition, timing(params), &s, |_| {}, |_| {})?;
            Ok(MassRow {
                d,
                source,
                plant_mass_kg: plant.mass_kg(),
                max_n: max_from(&run, 3),
                mass_estimate_kg: run.mass_estimate_kg,
            })
        })
        .collect()
}

/// The study as a section of report.md.
pub fn markdown(study: &PersonStudy) -> String {
    let mut md = String::from("\n## The person as a device sees them (NMPC)\n\n");
    let conditions: Vec<String> = study
        .conditions
        .iter()
        .map(|(a, t)| format!("A = {a}, T = {t} s"))
        .collect();
    let _ = writeln!(
        md,
        "The hard conditions among A ∈ {{0.8, 0.9, 1.0}} × T ∈ {{0.3, 0.4, 0.5, 0.6}} s (steady unassisted peaks above 3000 N: {}), hopped by a varying person (amplitude_cv 0.1, period_cv 0.05, emg_noise 0.05; seeds {:?}), {} hops; statistics over hops 3 and later, mass estimated. The gap is the largest excess of a run's peak over the oracle run of the same condition and seed; RMSE is the expected excitation over the horizon against the true u.\n",
        conditions.join("; "),
        SEEDS,
        HOPS
    );
    table_header(
        &mut md,
        &[
            "excitation source",
            "max [N]",
            "median [N]",
            "gap to oracle [N]",
            "F_ac max [N]",
            "F_ac mean [N]",
            "prediction RMSE",
        ],
    );
    for r in &study.sources {
        let _ = writeln!(
            md,
            "| {} | {:.1} | {:.1} | {:+.1} | {:.0} | {:.1} | {:.3} |",
            r.source.as_str(),
            r.max_n,
            r.median_n,
            r.oracle_gap_n,
            r.max_actuator_n,
            r.mean_actuator_n,
            r.mean_rmse
        );
    }
    let _ = writeln!(
        md,
        "\nThe plant's mass (1 + d)·35 kg, the controller starting from 35 kg, at A = 1, T = 0.4 s with the varying person (seed {}), {} hops, predicted excitation; the max is over hops 4 and later.\n",
        SEEDS[0],
        HOPS + 4
    );
    table_header(
        &mut md,
        &[
            "d",
            "plant mass [kg]",
            "mass source",
            "max [N]",
            "last estimate [kg]",
            "estimate error",
        ],
    );
    for r in &study.mass {
        let _ = writeln!(
            md,
            "| {:+.0} % | {:.1} | {} | {:.1} | {:.2} | {:+.1} % |",
            r.d * 100.0,
            r.plant_mass_kg,
            r.source.as_str(),
            r.max_n,
            r.mass_estimate_kg,
            (r.mass_estimate_kg / r.plant_mass_kg - 1.0) * 100.0
        );
    }
    md
}

/// The predicted excitation (100 ms ahead) against the true u through a
/// change of pace from T = 0.5 s to T = 0.35 s over 2 s.
pub fn prediction_figure(out: &Path) -> Result<(), super::figures::FigureError> {
    let params = Params::default();
    let model = Model::new(&params);
    let condition = Condition::new(1.0, 0.5, 14).with_variation(Variation {
        period_to_s: Some(0.35),
        change_start_s: 2.0,
        change_end_s: 4.0,
        ..Variation::hard(SEEDS[0])
    });
    let (mut truth, mut measured, mut expected) = (Vec::new(), Vec::new(), Vec::new());
    let mut k = 0usize;
    run_closed_loop(
        &model,
        condition,
        timing(&params),
        &setup(ExcitationSource::Predicted, MassSource::Estimated),
        |s| {
            if k.is_multiple_of(4) {
                truth.push((s.t_s, s.excitation));
                measured.push((s.t_s, s.measured_excitation));
            }
            k += 1;
        },
        |d| expected.push((d.t_s + 0.1, d.expected_excitation_in_100ms)),
    )?;
    let series = |label: &str, points: Vec<(f64, f64)>, colour: usize, style: Style| Series {
        label: label.to_owned(),
        points,
        colour: PALETTE[colour],
        style,
    };
    let panel = Panel {
        title: "Excitation through a change of pace (T 0.5 s → 0.35 s over 2–4 s)".into(),
        x_label: "t [s]".into(),
        y_label: "u".into(),
        series: vec![
            series("measured EMG envelope m", measured, 2, Style::Line),
            series("true u", truth, 0, Style::Line),
            series("predicted 100 ms earlier", expected, 1, Style::Dashed),
        ],
        y_range: Some((0.0, 1.2)),
        reference_lines: Vec::new(),
    };
    plot::panels(&out.join("person-prediction.png"), &[panel], 1400, 420)
        .map_err(|e: PlotError| e.into())
}
