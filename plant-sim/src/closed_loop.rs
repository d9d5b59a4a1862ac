//! The closed loop of the offline runs: the plant of MODEL.md and any
//! controller, lockstep ZOH (the command computed from the state at t_k holds
//! over [t_k, t_k + ZOH)). The controller has its own beliefs about the
//! person (mass, excitation scale), separate from the plant's.

use crate::simulate::{Condition, ConditionError, RunSummary, Sample, Simulation, Timing};
use control::{Controller, ControllerConfig, ControllerKind, Counters, Mode, Observation};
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
            config: ControllerConfig::from_params(&beliefs).with_configured_sources(),
            beliefs,
        }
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
    /// Every update, and only the triggered ones.
    pub update_time_us: UpdateTimes,
    pub triggered_update_time_us: UpdateTimes,
    /// Every triggered update's time, for pooling over many runs.
    #[serde(skip)]
    pub triggered_update_samples_us: Vec<f64>,
}

/// Runs `condition` on `plant` under `setup`; `observe` sees every
/// integration step and `decide` every ZOH decision.
pub fn run_closed_loop(
    plant: &Model,
    condition: Condition,
    timing: Timing,
    setup: &ControllerSetup,
    observe: impl FnMut(&Sample),
    mut decide: impl FnMut(&Decision),
) -> Result<ClosedLoopRun, ClosedLoopError> {
    let truth = condition.half_sine();
    let simulation = Simulation::new(plant, condition, timing)?;
    let mut controller = Controller::new(
        setup.kind,
        &setup.config,
        &setup.beliefs,
        condition.half_sine(),
    )?;
    let mut applied_n = 0.0;
    let mut all_us = Vec::new();
    let mut triggered_us = Vec::new();
    let summary = simulation.run(
        |t_s, state, outputs| {
            let observation = Observation {
                t_s,
                tendon_force_n: outputs.tendon_force_n,
                mtu_length_m: state.mtu_length_m,
                mtu_velocity_mps: state.mtu_velocity_mps,
                activation: state.activation,
                measured_excitation: truth.at(t_s),
                applied_actuator_force_n: applied_n,
            };
            let started = Instant::now();
            let command = controller.update(&observation);
            let elapsed_us = started.elapsed().as_secs_f64() * 1e6;
            all_us.push(elapsed_us);
            if command.triggered {
                triggered_us.push(elapsed_us);
            }
            decide(&Decision {
                t_s,
                actuator_force_n: command.actuator_force_n,
                mode: command.mode,
                triggered: command.triggered,
                horizon_steps: command.horizon_steps,
                predicted_peak_n: command.predicted_peak_n,
                update_time_us: elapsed_us,
            });
            applied_n = command.actuator_force_n;
            applied_n
        },
        observe,
    );
    let counters: Counters = *controller.counters();
    Ok(ClosedLoopRun {
        controller: setup.kind.as_str(),
        summary,
        triggered: counters.triggered > 0,
        triggered_updates: counters.triggered,
        degraded_updates: counters.degraded,
        fallback_updates: counters.fallback_shifted_plan
            + counters.fallback_pd
            + counters.fallback_zero,
        solver_failures: counters.solver_failures,
        update_time_us: UpdateTimes::from_samples(&mut all_us),
        triggered_update_time_us: UpdateTimes::from_samples(&mut triggered_us),
        triggered_update_samples_us: triggered_us,
    })
}

/// Why a closed-loop run could not start.
#[derive(Debug, thiserror::Error)]
pub enum ClosedLoopError {
    #[error(transparent)]
    Condition(#[from] ConditionError),
    #[error(transparent)]
    Controller(#[from] control::ConfigError),
}
