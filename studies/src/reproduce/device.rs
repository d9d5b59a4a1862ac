//! The device as a real one is (DEVICE.md), with the NMPC working from its
//! measurements alone (predicted excitation, estimated mass): the
//! amplifier's raw EMG made into the excitation by the device library's
//! envelope chain, and an actuator that follows the command late, smoothed
//! and rate-limited, on a varying person. Then a figure of one hop on the
//! slow actuator: the command against the applied force, and u, m and the
//! predicted excitation.

use crate::markdown::table_header;
use crate::plot::{self, PALETTE, Panel, Series, Style};
use control::{ControllerKind, ExcitationSource, MassSource};
use model::{ActuatorParams, ActuatorPreset, Model, Params, RawEmgConfig, Variation};
use plant_sim::closed_loop::{ClosedLoopError, ClosedLoopRun, ControllerSetup, run_closed_loop_on};
use plant_sim::emg::{EmgSettings, EmgSource};
use plant_sim::simulate::{Condition, Simulation, Timing};
use rayon::prelude::*;
use std::fmt::Write as _;
use std::path::Path;

/// Seeds of the varying person.
pub const SEEDS: [u64; 3] = [1, 2, 3];
/// The amplitudes and periods the study spans: A ∈ [0.7, 1.0], T ∈ [0.35, 0.8] s.
pub const AMPLITUDES: [f64; 3] = [0.7, 0.85, 1.0];
pub const PERIODS_S: [f64; 4] = [0.35, 0.5, 0.65, 0.8];
const HOPS: usize = 12;
/// Hops counted: from the third on (the first two teach the predictor the pace).
const FIRST_COUNTED_HOP: usize = 2;
/// The bound a run on measurements alone is held to, a margin of 10 N
/// over the threshold for what no sensor shows in time.
pub const MEASURED_BOUND_N: f64 = 3010.0;
/// The envelope's own lag in the delayed-envelope cases [ms].
pub const ENVELOPE_DELAY_MS: f64 = 40.0;

/// The EMG channel of one case.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Emg {
    /// Raw EMG through DEVICE.md's default chain; the controller keeps its
    /// default delay for that chain.
    Raw,
    /// PERSON.md's envelope, [`ENVELOPE_DELAY_MS`] late; the controller
    /// believes it `controller_delay_ms` late.
    DelayedEnvelope { controller_delay_ms: f64 },
}

/// One device and what the controller believes of it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Case {
    pub emg: Emg,
    pub actuator: ActuatorPreset,
    /// The NMPC plans with the device's actuator; otherwise with the ideal one.
    pub informed: bool,
}

/// The cases of the study, the reference (raw EMG, ideal actuator) first.
pub const CASES: [Case; 7] = [
    Case {
        emg: Emg::Raw,
        actuator: ActuatorPreset::Ideal,
        informed: true,
    },
    Case {
        emg: Emg::Raw,
        actuator: ActuatorPreset::Bowden,
        informed: true,
    },
    Case {
        emg: Emg::Raw,
        actuator: ActuatorPreset::Bowden,
        informed: false,
    },
    Case {
        emg: Emg::Raw,
        actuator: ActuatorPreset::Slow,
        informed: true,
    },
    Case {
        emg: Emg::Raw,
        actuator: ActuatorPreset::Slow,
        informed: false,
    },
    Case {
        emg: Emg::DelayedEnvelope {
            controller_delay_ms: ENVELOPE_DELAY_MS,
        },
        actuator: ActuatorPreset::Ideal,
        informed: true,
    },
    Case {
        emg: Emg::DelayedEnvelope {
            controller_delay_ms: 0.0,
        },
        actuator: ActuatorPreset::Ideal,
        informed: true,
    },
];

impl Case {
    fn emg_settings(&self) -> EmgSettings {
        match self.emg {
            Emg::Raw => EmgSettings::with_amplifier(EmgSource::Raw, RawEmgConfig::default(), None),
            Emg::DelayedEnvelope { .. } => EmgSettings::default(),
        }
    }

    fn variation(&self, seed: u64) -> Variation {
        Variation {
            emg_delay_ms: match self.emg {
                Emg::Raw => 0.0,
                Emg::DelayedEnvelope { .. } => ENVELOPE_DELAY_MS,
            },
            ..Variation::hard(seed)
        }
    }

    fn setup(&self, emg: &EmgSettings) -> ControllerSetup {
        let mut s = ControllerSetup::reference(ControllerKind::Nmpc);
        s.config.excitation_source = ExcitationSource::Predicted;
        s.config.mass_source = MassSource::Estimated;
        s.config.emg_delay_ms = match self.emg {
            Emg::Raw => emg.chain_lag_ms(),
            Emg::DelayedEnvelope {
                controller_delay_ms,
            } => controller_delay_ms,
        };
        s.config.actuator = if self.informed {
            self.actuator.params()
        } else {
            ActuatorParams::IDEAL
        };
        s
    }

    /// The case as the table names it.
    pub fn emg_label(&self) -> String {
        match self.emg {
            Emg::Raw => "raw, default chain".to_owned(),
            Emg::DelayedEnvelope {
                controller_delay_ms,
            } => format!(
                "envelope {ENVELOPE_DELAY_MS:.0} ms late, believed {controller_delay_ms:.0} ms"
            ),
        }
    }

    /// The simulated device of this case hopping `condition`, the
    /// controller it runs, and the controller's setup.
    fn simulation<'m>(
        &self,
        model: &'m Model,
        condition: Condition,
        timing: Timing,
    ) -> Result<(Simulation<'m>, ControllerSetup), ClosedLoopError> {
        let limits = control::ControlLimits::default();
        let emg = self.emg_settings();
        let simulation = Simulation::new(model, condition, timing)?
            .with_actuator(
                &self.actuator.params(),
                limits.actuator_min_n,
                limits.actuator_max_n,
            )?
            .with_emg(&emg)?;
        Ok((simulation, self.setup(&emg)))
    }
}

fn timing(params: &Params) -> Timing {
    Timing {
        dt_s: params.integration.dt_s,
        zoh_s: control::ControlLimits::default().zoh_s,
    }
}

/// One case over every condition and seed.
#[derive(Debug, Clone)]
pub struct CaseRow {
    pub case: Case,
    /// Largest and median peak over the counted hops of every run.
    pub max_n: f64,
    pub median_n: f64,
    /// Counted hops, and those above [`MEASURED_BOUND_N`].
    pub hops: usize,
    pub hops_above_bound: usize,
    /// (A, T, seed) of the run with the largest peak.
    pub worst: (f64, f64, u64),
    pub max_actuator_n: f64,
    pub mean_actuator_n: f64,
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v.get(v.len() / 2).copied().unwrap_or(f64::NAN)
}

fn row(case: Case, runs: &[(f64, f64, u64, ClosedLoopRun)]) -> CaseRow {
    let counted = |r: &ClosedLoopRun| {
        r.summary
            .hop_peaks_n
            .iter()
            .skip(FIRST_COUNTED_HOP)
            .copied()
            .collect::<Vec<_>>()
    };
    let peaks: Vec<f64> = runs.iter().flat_map(|(.., r)| counted(r)).collect();
    let worst = runs
        .iter()
        .map(|(a, t, s, r)| ((*a, *t, *s), counted(r).into_iter().fold(0.0, f64::max)))
        .max_by(|x, y| x.1.total_cmp(&y.1))
        .map_or((f64::NAN, f64::NAN, 0), |(w, _)| w);
    CaseRow {
        case,
        max_n: peaks.iter().copied().fold(0.0, f64::max),
        hops_above_bound: peaks.iter().filter(|p| **p > MEASURED_BOUND_N).count(),
        hops: peaks.len(),
        median_n: median(peaks),
        worst,
        max_actuator_n: runs
            .iter()
            .map(|(.., r)| r.summary.actuator_peak_n)
            .fold(0.0, f64::max),
        mean_actuator_n: runs
            .iter()
            .map(|(.., r)| r.summary.actuator_mean_n)
            .sum::<f64>()
            / runs.len().max(1) as f64,
    }
}

/// Runs every case over the conditions and seeds, on all cores.
pub fn run_study() -> Result<Vec<CaseRow>, ClosedLoopError> {
    let params = Params::default();
    let model = Model::new(&params);
    let jobs: Vec<(usize, f64, f64, u64)> = (0..CASES.len())
        .flat_map(|k| {
            AMPLITUDES.iter().flat_map(move |&a| {
                PERIODS_S
                    .iter()
                    .flat_map(move |&t| SEEDS.map(|s| (k, a, t, s)))
            })
        })
        .collect();
    let runs = jobs
        .par_iter()
        .map(|&(k, a, t, seed)| {
            let case = CASES[k];
            let condition = Condition::new(a, t, HOPS).with_variation(case.variation(seed));
            let (simulation, setup) = case.simulation(&model, condition, timing(&params))?;
            Ok((
                k,
                (
                    a,
                    t,
                    seed,
                    run_closed_loop_on(simulation, &setup, |_| {}, |_| {})?,
                ),
            ))
        })
        .collect::<Result<Vec<_>, ClosedLoopError>>()?;
    Ok(CASES
        .iter()
        .enumerate()
        .map(|(k, &case)| {
            let mine: Vec<_> = runs
                .iter()
                .filter(|(kk, _)| *kk == k)
                .map(|(_, r)| r.clone())
                .collect();
            row(case, &mine)
        })
        .collect())
}

/// The study as a section of report.md.
pub fn markdown(rows: &[CaseRow]) -> String {
    let mut md = String::from("\n## The device as a real one is (NMPC on measurements alone)\n\n");
    let _ = writeln!(
        md,
        "A varying person (amplitude_cv 0.1, period_cv 0.05, emg_noise 0.05; seeds {SEEDS:?}) at A ∈ {AMPLITUDES:?} × T ∈ {PERIODS_S:?} s, {HOPS} hops, hopping in a device that reports raw EMG made into the excitation by the device library's envelope chain (high-pass 20 Hz, rectify, low-pass 6 Hz; the controller's default `emg_delay_ms` is its lag, {:.1} ms), or PERSON.md's envelope {ENVELOPE_DELAY_MS:.0} ms late. The NMPC predicts the excitation and estimates the mass. Statistics over hops 3 and later of every run; the bound is {MEASURED_BOUND_N:.0} N. F_ac mean is the mean over the runs, and its ratio is to the first row's (raw EMG, ideal actuator).\n",
        control::ENVELOPE_CHAIN_LAG_MS
    );
    table_header(
        &mut md,
        &[
            "EMG",
            "device actuator",
            "NMPC plans with",
            "max [N]",
            "worst run (A, T, seed)",
            "median [N]",
            "hops > bound",
            "F_ac max [N]",
            "F_ac mean [N]",
            "F_ac mean / reference",
        ],
    );
    let reference_n = rows.first().map_or(f64::NAN, |r| r.mean_actuator_n);
    for r in rows {
        let (a, t, seed) = r.worst;
        let _ = writeln!(
            md,
            "| {} | {} | {} | {:.1} | {a}, {t} s, {seed} | {:.1} | {} of {} | {:.0} | {:.1} | {:.2} |",
            r.case.emg_label(),
            r.case.actuator.as_str(),
            if r.case.informed {
                r.case.actuator.as_str()
            } else {
                "ideal"
            },
            r.max_n,
            r.median_n,
            r.hops_above_bound,
            r.hops,
            r.max_actuator_n,
            r.mean_actuator_n,
            r.mean_actuator_n / reference_n
        );
    }
    md.push_str("\n- One hop on the `slow` actuator with raw EMG, the NMPC informed: the command against the applied force, and the true excitation u, the measured envelope m and the excitation the controller predicted 100 ms earlier: ![device-one-hop.png](device-one-hop.png)\n");
    md
}

/// The signals of one run drawn in the one-hop figure, every 4th step.
#[derive(Default)]
struct Traces {
    tendon_n: Vec<(f64, f64)>,
    commanded_n: Vec<(f64, f64)>,
    applied_n: Vec<(f64, f64)>,
    truth: Vec<(f64, f64)>,
    measured: Vec<(f64, f64)>,
    expected: Vec<(f64, f64)>,
}

impl Traces {
    /// The same traces inside [from_s, to_s].
    fn window(self, from_s: f64, to_s: f64) -> Self {
        let keep = |v: Vec<(f64, f64)>| -> Vec<(f64, f64)> {
            v.into_iter()
                .filter(|(t, _)| (from_s..=to_s).contains(t))
                .collect()
        };
        Self {
            tendon_n: keep(self.tendon_n),
            commanded_n: keep(self.commanded_n),
            applied_n: keep(self.applied_n),
            truth: keep(self.truth),
            measured: keep(self.measured),
            expected: keep(self.expected),
        }
    }
}

/// The run of the one-hop figure: A = 1, T = 0.4 s, seed 1, on the
/// `slow` actuator with raw EMG, the NMPC informed; its traces around the
/// highest hop from the third on, and that hop's peak.
fn one_hop_run() -> Result<(Traces, f64), ClosedLoopError> {
    let params = Params::default();
    let model = Model::new(&params);
    let case = Case {
        emg: Emg::Raw,
        actuator: ActuatorPreset::Slow,
        informed: true,
    };
    let condition = Condition::new(1.0, 0.4, 8).with_variation(case.variation(SEEDS[0]));
    let (simulation, setup) = case.simulation(&model, condition, timing(&params))?;
    let mut traces = Traces::default();
    let mut k = 0usize;
    let run = run_closed_loop_on(
        simulation,
        &setup,
        |s| {
            if k.is_multiple_of(4) {
                traces.tendon_n.push((s.t_s, s.outputs.tendon_force_n));
                traces
                    .commanded_n
                    .push((s.t_s, s.commanded_actuator_force_n));
                traces.applied_n.push((s.t_s, s.actuator_force_n));
                traces.truth.push((s.t_s, s.excitation));
                traces.measured.push((s.t_s, s.measured_excitation));
            }
            k += 1;
        },
        |d| {
            traces
                .expected
                .push((d.t_s + 0.1, d.expected_excitation_in_100ms))
        },
    )?;
    // The highest counted hop's peak, found in the tendon-force trace.
    let hop_start_s = condition.period_s * FIRST_COUNTED_HOP as f64;
    let peak_t_s = traces
        .tendon_n
        .iter()
        .filter(|(t, _)| *t >= hop_start_s)
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .map_or(hop_start_s, |(t, _)| *t);
    let peak_n = run
        .summary
        .hop_peaks_n
        .iter()
        .skip(FIRST_COUNTED_HOP)
        .copied()
        .fold(0.0, f64::max);
    Ok((traces.window(peak_t_s - 0.3, peak_t_s + 0.15), peak_n))
}

/// The tendon force, the commanded and applied actuator force, and u, m
/// and the predicted excitation through the hop of [`one_hop_run`].
pub fn one_hop_figure(out: &Path, threshold_n: f64) -> Result<(), super::figures::FigureError> {
    let (traces, peak_n) = one_hop_run()?;
    let series = |label: &str, points: Vec<(f64, f64)>, colour: usize, style: Style| Series {
        label: label.to_owned(),
        points,
        colour: PALETTE[colour],
        style,
    };
    let mut tendon = Panel::new(
        &format!("Tendon force, slow actuator, raw EMG, A = 1, T = 0.4 s (peak {peak_n:.0} N)"),
        "t [s]",
        "F_T [N]",
    )
    .with_threshold_n(threshold_n);
    tendon
        .series
        .push(series("F_T", traces.tendon_n, 0, Style::Line));
    let mut actuator = Panel::new(
        "Actuator force: commanded c and applied a (τ 30 ms, d 8 ms, R 6 kN/s)",
        "t [s]",
        "F_ac [N]",
    );
    actuator.series = vec![
        series("commanded c", traces.commanded_n, 1, Style::Dashed),
        series("applied a", traces.applied_n, 0, Style::Line),
    ];
    let mut excitation = Panel::new(
        "Excitation: true u, measured envelope m, predicted 100 ms earlier",
        "t [s]",
        "u",
    );
    excitation.series = vec![
        series("true u", traces.truth, 0, Style::Line),
        series(
            "measured m (raw EMG through the chain)",
            traces.measured,
            2,
            Style::Line,
        ),
        series(
            "predicted 100 ms earlier",
            traces.expected,
            1,
            Style::Dashed,
        ),
    ];
    excitation.y_range = Some((0.0, 1.2));
    plot::panels(
        &out.join("device-one-hop.png"),
        &[tendon, actuator, excitation],
        1100,
        330,
    )?;
    Ok(())
}
