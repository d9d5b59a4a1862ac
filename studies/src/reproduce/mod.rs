//! The paper's validation protocol (its section III.B) on the reference
//! plant: the 320-condition grid for every controller, the excitation-belief
//! runs (eq. 11) and the weight-belief runs (eq. 12), then the tables and
//! figures that put our numbers beside the paper's.

pub mod device;
pub mod figures;
pub mod person;
pub mod report;
pub mod stats;

use crate::sweep::Grid;
use control::ControllerKind;
use model::{ActuatorParams, ActuatorPreset, Model, Params};
use plant_sim::closed_loop::{ClosedLoopError, ClosedLoopRun, ControllerSetup, run_closed_loop_on};
use plant_sim::simulate::{Condition, Simulation, Timing};
use rayon::prelude::*;
use std::io::{self, Write};

/// Excitation beliefs d of eq. (11), as in the paper's Table II.
pub const EXCITATION_BELIEFS: [f64; 4] = [0.1, 0.2, -0.1, -0.2];
/// Excitation beliefs also run with the observed activation (the extremes).
pub const OBSERVED_ACTIVATION_BELIEFS: [f64; 2] = [0.2, -0.2];
/// Weight beliefs d_w of eq. (12) besides 0 (the grid itself).
pub const WEIGHT_BELIEFS: [f64; 4] = [-0.4, -0.2, 0.2, 0.4];
/// An actuator limit that binds on this plant (1500 N never does), so that
/// the constrained PD's failure of the paper's Table I can show.
pub const LOW_ACTUATOR_MAX_N: f64 = 700.0;
/// The lagging actuators of DEVICE.md that Table I is also run on.
pub const LAGGING_ACTUATORS: [ActuatorPreset; 2] = [ActuatorPreset::Bowden, ActuatorPreset::Slow];

/// One experiment of the protocol: a controller (with a belief) over the grid.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Experiment {
    /// The reference controller, plant and controller agree.
    Grid(ControllerKind),
    /// The NMPC expects (1 + d)·u and integrates its own activation from it
    /// (the paper's protocol: it never sees the true activation).
    ExcitationBelief(f64),
    /// The NMPC expects (1 + d)·u but starts every prediction from the
    /// observed activation.
    ExcitationBeliefObservedActivation(f64),
    /// The plant's mass is (1 + d_w)·m, the controller keeps m.
    WeightBelief { d_w: f64, kind: ControllerKind },
    /// The reference controller with the actuator limited to [`LOW_ACTUATOR_MAX_N`].
    LowActuatorLimit(ControllerKind),
    /// The reference NMPC on a device whose actuator is `preset`, planning
    /// with that actuator (`informed`) or believing it ideal.
    DeviceActuator {
        preset: ActuatorPreset,
        informed: bool,
    },
}

impl Experiment {
    /// The file-name stem of its CSV.
    pub fn name(&self) -> String {
        match self {
            Experiment::Grid(kind) => format!("grid-{}", kind.as_str()),
            Experiment::ExcitationBelief(d) => format!("excitation-belief-{:+.0}pct", d * 100.0),
            Experiment::ExcitationBeliefObservedActivation(d) => {
                format!("excitation-belief-{:+.0}pct-observed-activation", d * 100.0)
            }
            Experiment::WeightBelief { d_w, kind } => {
                format!("weight-belief-{:+.0}pct-{}", d_w * 100.0, kind.as_str())
            }
            Experiment::LowActuatorLimit(kind) => {
                format!("grid-{:.0}n-{}", LOW_ACTUATOR_MAX_N, kind.as_str())
            }
            Experiment::DeviceActuator { preset, informed } => format!(
                "grid-{}-nmpc{}",
                preset.as_str(),
                if *informed { "" } else { "-believing-ideal" }
            ),
        }
    }

    /// The device's actuator between the command and the plant, where it
    /// is not the ideal one.
    pub fn device_actuator(&self) -> Option<ActuatorParams> {
        match self {
            Experiment::DeviceActuator { preset, .. } => Some(preset.params()),
            _ => None,
        }
    }

    fn kind(&self) -> ControllerKind {
        match self {
            Experiment::Grid(kind)
            | Experiment::WeightBelief { kind, .. }
            | Experiment::LowActuatorLimit(kind) => *kind,
            Experiment::ExcitationBelief(_)
            | Experiment::ExcitationBeliefObservedActivation(_)
            | Experiment::DeviceActuator { .. } => ControllerKind::Nmpc,
        }
    }

    fn plant_mass_kg(&self, reference_kg: f64) -> f64 {
        match self {
            Experiment::WeightBelief { d_w, .. } => (1.0 + d_w) * reference_kg,
            _ => reference_kg,
        }
    }

    fn setup(&self) -> ControllerSetup {
        let mut setup = ControllerSetup::paper(self.kind());
        match self {
            Experiment::ExcitationBelief(d) => {
                setup.config.excitation_belief = *d;
                setup.config.activation_source = control::ActivationSource::Believed;
            }
            Experiment::ExcitationBeliefObservedActivation(d) => {
                setup.config.excitation_belief = *d;
            }
            Experiment::LowActuatorLimit(_) => {
                setup.config.limits.actuator_max_n = LOW_ACTUATOR_MAX_N;
            }
            Experiment::DeviceActuator {
                preset,
                informed: true,
            } => setup.config.actuator = preset.params(),
            _ => {}
        }
        setup
    }

    /// Every experiment of the protocol, the heaviest first.
    pub fn protocol() -> Vec<Experiment> {
        let mut all = vec![Experiment::Grid(ControllerKind::Nmpc)];
        for preset in LAGGING_ACTUATORS {
            all.extend(
                [true, false].map(|informed| Experiment::DeviceActuator { preset, informed }),
            );
        }
        all.extend(EXCITATION_BELIEFS.map(Experiment::ExcitationBelief));
        all.extend(OBSERVED_ACTIVATION_BELIEFS.map(Experiment::ExcitationBeliefObservedActivation));
        all.extend(WEIGHT_BELIEFS.map(|d_w| Experiment::WeightBelief {
            d_w,
            kind: ControllerKind::Nmpc,
        }));
        all.extend(
            [
                ControllerKind::Pd,
                ControllerKind::PdUnconstrained,
                ControllerKind::None,
            ]
            .map(Experiment::Grid),
        );
        all.extend(WEIGHT_BELIEFS.map(|d_w| Experiment::WeightBelief {
            d_w,
            kind: ControllerKind::None,
        }));
        // Unassisted, the limit changes nothing: Grid(None) is that row.
        all.extend(
            [
                ControllerKind::Nmpc,
                ControllerKind::Pd,
                ControllerKind::PdUnconstrained,
            ]
            .map(Experiment::LowActuatorLimit),
        );
        all
    }
}

/// The runs of one experiment, in the grid's condition order.
#[derive(Debug, Clone)]
pub struct ExperimentRuns {
    pub experiment: Experiment,
    pub plant_mass_kg: f64,
    pub runs: Vec<ClosedLoopRun>,
}

/// Everything the protocol produced.
#[derive(Debug, Clone)]
pub struct Reproduction {
    pub grid: Grid,
    pub threshold_n: f64,
    pub experiments: Vec<ExperimentRuns>,
    pub wall_time_s: f64,
    pub threads: usize,
}

impl Reproduction {
    /// The runs of an experiment.
    pub fn runs(&self, experiment: Experiment) -> Option<&ExperimentRuns> {
        self.experiments.iter().find(|e| e.experiment == experiment)
    }

    /// The unassisted runs on the same plant as `experiment`.
    pub fn unassisted_for(&self, experiment: Experiment) -> Option<&ExperimentRuns> {
        match experiment {
            Experiment::WeightBelief { d_w, .. } => self.runs(Experiment::WeightBelief {
                d_w,
                kind: ControllerKind::None,
            }),
            _ => self.runs(Experiment::Grid(ControllerKind::None)),
        }
    }
}

/// The number of jobs `run_protocol` will run (for a progress bar).
pub fn job_count(grid: &Grid, experiments: &[Experiment]) -> usize {
    grid.conditions().len() * experiments.len()
}

/// Runs every experiment over the grid on all cores.
pub fn run_protocol(
    grid: &Grid,
    experiments: &[Experiment],
    done: impl Fn() + Sync,
) -> Result<Reproduction, ClosedLoopError> {
    let started = std::time::Instant::now();
    let params = Params::default();
    let reference = Model::new(&params);
    let timing = Timing {
        dt_s: params.integration.dt_s,
        zoh_s: control::ControlLimits::default().zoh_s,
    };
    let conditions: Vec<Condition> = grid.conditions();
    let jobs: Vec<(usize, usize)> = (0..experiments.len())
        .flat_map(|e| (0..conditions.len()).map(move |c| (e, c)))
        .collect();
    let setups: Vec<ControllerSetup> = experiments.iter().map(|e| e.setup()).collect();
    let plants: Vec<Model> = experiments
        .iter()
        .map(|e| {
            reference
                .clone()
                .with_mass(e.plant_mass_kg(reference.mass_kg()))
        })
        .collect();
    let limits = control::ControlLimits::default();
    let results = jobs
        .par_iter()
        .map(|&(e, c)| {
            let simulation = Simulation::new(&plants[e], conditions[c], timing)?;
            let simulation = match experiments[e].device_actuator() {
                Some(actuator) => simulation.with_actuator(
                    &actuator,
                    limits.actuator_min_n,
                    limits.actuator_max_n,
                )?,
                None => simulation,
            };
            let run = run_closed_loop_on(simulation, &setups[e], |_| {}, |_| {});
            done();
            run
        })
        .collect::<Result<Vec<_>, _>>()?;
    let mut results = results.into_iter();
    let experiments = experiments
        .iter()
        .enumerate()
        .map(|(e, &experiment)| ExperimentRuns {
            experiment,
            plant_mass_kg: plants[e].mass_kg(),
            runs: results.by_ref().take(conditions.len()).collect(),
        })
        .collect();
    Ok(Reproduction {
        grid: grid.clone(),
        threshold_n: control::ControlLimits::default().threshold_n,
        experiments,
        wall_time_s: started.elapsed().as_secs_f64(),
        threads: rayon::current_num_threads(),
    })
}

/// One row per condition of an experiment.
pub fn write_csv(mut out: impl Write, runs: &ExperimentRuns) -> io::Result<()> {
    let hops = runs.runs.first().map_or(0, |r| r.summary.hop_peaks_n.len());
    let hop_columns: Vec<String> = (1..=hops).map(|k| format!("peak_hop_{k}_n")).collect();
    writeln!(
        out,
        "amplitude,period_s,plant_mass_kg,{},max_peak_after_first_hop_n,max_actuator_force_n,mean_actuator_force_n,triggered,triggered_updates,degraded_updates,fallback_updates,solver_failures,triggered_update_p50_us,triggered_update_p99_us",
        hop_columns.join(",")
    )?;
    for r in &runs.runs {
        let s = &r.summary;
        let peaks: Vec<String> = s.hop_peaks_n.iter().map(|p| format!("{p:.2}")).collect();
        writeln!(
            out,
            "{},{},{},{},{:.2},{:.2},{:.2},{},{},{},{},{},{:.1},{:.1}",
            s.condition.amplitude,
            s.condition.period_s,
            runs.plant_mass_kg,
            peaks.join(","),
            s.max_peak_after_first_hop_n,
            s.actuator_peak_n,
            s.actuator_mean_n,
            r.triggered,
            r.triggered_updates,
            r.degraded_updates,
            r.fallback_updates,
            r.solver_failures,
            r.triggered_update_time_us.p50_us,
            r.triggered_update_time_us.p99_us,
        )?;
    }
    out.flush()
}
