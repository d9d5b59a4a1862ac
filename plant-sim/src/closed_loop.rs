//! The closed loop of the offline runs: the plant of MODEL.md and any
//! controller, lockstep ZOH (the command computed from the state at t_k holds
//! over [t_k, t_k + ZOH)). The controller has its own beliefs about the
//! person (mass, excitation scale), separate from the plant's.
//!
//! The controller sees every 1 kHz sample (`observe`) and answers at every
//! decision tick (`update`). With the `oracle` source it is told the
//! person's true coming hops before each update, read from a twin of the
//! plant's person (same seed, same hops); the same twin scores the
//! excitation the controller expected against the truth.

use crate::simulate::{Condition, ConditionError, Reading, RunSummary, Sample, Simulation, Timing};
use control::{Controller, ControllerConfig, ControllerKind, Counters, ExcitationSource, Mode};
use model::person::{Hop, MAX_COMING_HOPS, Person};
use model::{Model, Params};
use serde::Serialize;
use std::time::Instant;

/// A controller and what it believes.
#[derive(Debug, Clone)]
pub struct ControllerSetup {
    pub kind: ControllerKind,
    pub config: ControllerConfig,
    /// The controller's model of the person (its mass may differ from the plant's).
    pub beliefs: Params,
}

impl ControllerSetup {
    /// The spec's controller of a kind, believing the reference person.
    pub fn reference(kind: ControllerKind) -> Self {
        let beliefs = Params::default();
        Self {
            kind,
            config: ControllerConfig::default().with_configured_sources(),
            beliefs,
        }
    }

    /// The paper's protocol: the reference controller told the person's
    /// true coming hops (the oracle), with the configured mass.
    pub fn paper(kind: ControllerKind) -> Self {
        let mut setup = Self::reference(kind);
        setup.config.excitation_source = ExcitationSource::Oracle;
        setup.config.mass_source = control::MassSource::Configured;
        setup
    }
}

/// Percentiles of the controller's update time, measured here around each
/// `update` call (the controller has no clock).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Default)]
pub struct UpdateTimes {
    pub count: usize,
    pub p50_us: f64,
    pub p90_us: f64,
    pub p99_us: f64,
    pub max_us: f64,
}

impl UpdateTimes {
    pub fn from_samples(samples_us: &mut [f64]) -> Self {
        if samples_us.is_empty() {
            return Self::default();
        }
        samples_us.sort_by(f64::total_cmp);
        let at = |q: f64| samples_us[((samples_us.len() - 1) as f64 * q).round() as usize];
        Self {
            count: samples_us.len(),
            p50_us: at(0.5),
            p90_us: at(0.9),
            p99_us: at(0.99),
            max_us: samples_us[samples_us.len() - 1],
        }
    }
}

/// One ZOH decision of the controller.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Decision {
    pub t_s: f64,
    pub actuator_force_n: f64,
    pub mode: Mode,
    pub triggered: bool,
    pub horizon_steps: u32,
    pub predicted_peak_n: f64,
    pub update_time_us: f64,
    /// The excitation the controller expects 100 ms after the tick (the
    /// shortest horizon), for figures of the prediction against the truth.
    pub expected_excitation_in_100ms: f64,
}

/// The result of one closed-loop run.
#[derive(Debug, Clone, Serialize)]
pub struct ClosedLoopRun {
    pub controller: &'static str,
    #[serde(flatten)]
    pub summary: RunSummary,
    /// Whether the controller ever triggered.
    pub triggered: bool,
    pub triggered_updates: u64,
    pub degraded_updates: u64,
    pub fallback_updates: u64,
    pub solver_failures: u64,
    /// QP solves the structured solver failed and Clarabel answered.
    pub qp_fallbacks: u64,
    /// Every update, and only the triggered ones.
    pub update_time_us: UpdateTimes,
    pub triggered_update_time_us: UpdateTimes,
    /// Every triggered update's time, for pooling over many runs.
    #[serde(skip)]
    pub triggered_update_samples_us: Vec<f64>,
    pub excitation_source: &'static str,
    pub mass_source: &'static str,
    /// The controller's body mass at the end of the run.
    pub mass_estimate_kg: f64,
    /// RMS error of the expected excitation against the true u over the
    /// horizon, at the decision ticks where a hop was expected or happened
    /// (None if there was none, or no controller).
    pub excitation_prediction_rmse: Option<f64>,
}

/// u above this counts as "a hop expected or happening" for the score.
const HOP_EXCITATION: f64 = 0.01;

/// The squared error of the controller's expected excitation against the truth.
#[derive(Debug, Clone, Copy, Default)]
pub struct PredictionScore {
    sum_sq: f64,
    points: u64,
}

impl PredictionScore {
    /// Scores one update's expectation against the true u of
    /// `condition`'s person (`truth`, a twin of the plant's person).
    pub fn score(
        &mut self,
        condition: &Condition,
        truth: &mut Person,
        forecast: control::Forecast<'_>,
    ) {
        let (t0_s, dt_s, expected) = (forecast.t0_s, forecast.dt_s, forecast.excitation);
        let true_at = |truth: &mut Person, i: usize| {
            let t_s = t0_s + i as f64 * dt_s;
            let hop = truth.hop_index_at(t_s);
            condition.excitation_of(truth, hop, t_s)
        };
        let mut hop_seen = expected.iter().any(|u| *u > HOP_EXCITATION);
        let (mut sum_sq, mut points) = (0.0, 0);
        for (i, u) in expected.iter().enumerate() {
            let truth_u = true_at(truth, i);
            hop_seen |= truth_u > HOP_EXCITATION;
            sum_sq += (u - truth_u).powi(2);
            points += 1;
        }
        if hop_seen {
            self.sum_sq += sum_sq;
            self.points += points;
        }
    }

    pub fn rmse(&self) -> Option<f64> {
        (self.points > 0).then(|| (self.sum_sq / self.points as f64).sqrt())
    }
}

/// Runs `condition` on `plant` under `setup`; `observe` sees every
/// integration step and `decide` every ZOH decision.
pub fn run_closed_loop(
    plant: &Model,
    condition: Condition,
    timing: Timing,
    setup: &ControllerSetup,
    observe: impl FnMut(&Sample),
    decide: impl FnMut(&Decision),
) -> Result<ClosedLoopRun, ClosedLoopError> {
    let simulation = Simulation::new(plant, condition, timing)?;
    run_closed_loop_on(simulation, setup, observe, decide)
}

/// Runs `simulation` (its plant, condition and actuator) under `setup`.
pub fn run_closed_loop_on(
    simulation: Simulation<'_>,
    setup: &ControllerSetup,
    observe: impl FnMut(&Sample),
    decide: impl FnMut(&Decision),
) -> Result<ClosedLoopRun, ClosedLoopError> {
    run_closed_loop_measured(simulation, setup, observe, decide, |_, _| {})
}

/// [`run_closed_loop_on`], showing `measured` every sample the controller
/// gets (what a device would publish) and whether it is a decision tick's.
pub fn run_closed_loop_measured(
    simulation: Simulation<'_>,
    setup: &ControllerSetup,
    observe: impl FnMut(&Sample),
    mut decide: impl FnMut(&Decision),
    mut measured: impl FnMut(&control::Measurement, bool),
) -> Result<ClosedLoopRun, ClosedLoopError> {
    let condition = *simulation.condition();
    let mut controller = Controller::new(
        setup.kind,
        &setup.config,
        &setup.beliefs,
        condition.half_sine(),
    )?;
    let oracle = setup.config.excitation_source == ExcitationSource::Oracle;
    let mut twin = Person::new(&condition.person_config()).map_err(ConditionError::from)?;
    let mut coming = [Hop::default(); MAX_COMING_HOPS];
    let mut score = PredictionScore::default();
    let mut commanded_n = 0.0;
    let mut all_us = Vec::new();
    let mut triggered_us = Vec::new();
    let summary = simulation.run(
        |r: &Reading| {
            let observation = control::measure_state(
                r.t_s,
                r.state,
                r.outputs.tendon_force_n,
                r.measured_excitation,
                r.applied_actuator_force_n,
            );
            measured(&observation, r.decision);
            if !r.decision {
                controller.observe(&observation);
                return commanded_n;
            }
            if oracle {
                controller.set_oracle_hops(twin.coming_hops(r.t_s, &mut coming));
            }
            let t_s = r.t_s;
            let started = Instant::now();
            let command = controller.update(&observation);
            let elapsed_us = started.elapsed().as_secs_f64() * 1e6;
            all_us.push(elapsed_us);
            if command.triggered {
                triggered_us.push(elapsed_us);
            }
            if setup.kind != ControllerKind::None {
                score.score(&condition, &mut twin, controller.excitation_prediction());
            }
            decide(&Decision {
                t_s,
                actuator_force_n: command.actuator_force_n,
                mode: command.mode,
                triggered: command.triggered,
                horizon_steps: command.horizon_steps,
                predicted_peak_n: command.predicted_peak_n,
                update_time_us: elapsed_us,
                expected_excitation_in_100ms: expected_in(controller.excitation_prediction(), 0.1),
            });
            commanded_n = command.actuator_force_n;
            commanded_n
        },
        observe,
    );
    Ok(finished(
        setup,
        summary,
        &controller,
        all_us,
        triggered_us,
        &score,
    ))
}

/// What a closed loop reports once it has run: the controller's counters
/// and estimates, the update times and the prediction score.
fn finished(
    setup: &ControllerSetup,
    summary: RunSummary,
    controller: &Controller,
    mut all_us: Vec<f64>,
    mut triggered_us: Vec<f64>,
    score: &PredictionScore,
) -> ClosedLoopRun {
    let counters: Counters = *controller.counters();
    ClosedLoopRun {
        controller: setup.kind.as_str(),
        summary,
        triggered: counters.triggered > 0,
        triggered_updates: counters.triggered,
        degraded_updates: counters.degraded,
        fallback_updates: counters.fallback_shifted_plan
            + counters.fallback_pd
            + counters.fallback_zero,
        solver_failures: counters.solver_failures,
        qp_fallbacks: counters.qp_fallbacks,
        update_time_us: UpdateTimes::from_samples(&mut all_us),
        triggered_update_time_us: UpdateTimes::from_samples(&mut triggered_us),
        triggered_update_samples_us: triggered_us,
        excitation_source: setup.config.excitation_source.as_str(),
        mass_source: setup.config.mass_source.as_str(),
        mass_estimate_kg: controller.mass_estimate_kg(),
        excitation_prediction_rmse: score.rmse(),
    }
}

/// u of an expectation at `ahead_s` after its start (0 past its end).
fn expected_in(forecast: control::Forecast<'_>, ahead_s: f64) -> f64 {
    let (dt_s, u) = (forecast.dt_s, forecast.excitation);
    let i = (ahead_s / dt_s).round();
    if dt_s > 0.0 && i >= 0.0 {
        u.get(i as usize).copied().unwrap_or(0.0)
    } else {
        0.0
    }
}

/// Why a closed-loop run could not start.
#[derive(Debug, thiserror::Error)]
pub enum ClosedLoopError {
    #[error(transparent)]
    Condition(#[from] ConditionError),
    #[error(transparent)]
    Controller(#[from] control::ConfigError),
}
