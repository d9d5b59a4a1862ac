#![allow(dead_code)]
//! A minimal lockstep closed loop for the controller's own tests: the command
//! computed from the state at t_k holds over [t_k, t_k + ZOH).

use control::{Command, Controller, ControllerConfig, ControllerKind};
use model::{HalfSine, HopPeaks, Model, Params, Variation};

pub struct Run {
    pub hop_peaks_n: Vec<f64>,
    pub max_actuator_n: f64,
    pub min_actuator_n: f64,
    pub commands: Vec<Command>,
}

pub fn closed_loop(
    kind: ControllerKind,
    config: &ControllerConfig,
    amplitude: f64,
    period_s: f64,
    hops: usize,
) -> Run {
    let params = Params::default();
    let plant = Model::new(&params);
    let excitation = HalfSine::new(amplitude, period_s);
    let mut controller = Controller::new(kind, config, &params, excitation).expect("valid config");
    let mut state = plant.static_equilibrium();
    let mut peaks = HopPeaks::new(hops);
    let steps_per_zoh = (config.limits.zoh_s / plant.dt_s()).round() as usize;
    let total = (hops as f64 * period_s / plant.dt_s()).round() as usize;
    let mut force_n = 0.0;
    let (mut max_f, mut min_f) = (0.0f64, 0.0f64);
    let mut commands = Vec::new();
    for k in 0..total {
        let t = k as f64 * plant.dt_s();
        let tendon_force_n = plant.tendon_force_of(&state);
        if k % steps_per_zoh == 0 {
            let command = controller.update(&control::measure_state(
                t,
                &state,
                tendon_force_n,
                excitation.at(t),
                force_n,
            ));
            force_n = command.actuator_force_n;
            max_f = max_f.max(force_n);
            min_f = min_f.min(force_n);
            commands.push(command);
        }
        peaks.record(excitation.hop_index(t), tendon_force_n);
        state = plant.rk4_step(&state, excitation.at(t), force_n, plant.dt_s());
    }
    Run {
        hop_peaks_n: peaks.peaks_n().to_vec(),
        max_actuator_n: max_f,
        min_actuator_n: min_f,
        commands,
    }
}

/// What a run of the varying person shows.
pub struct PersonRun {
    /// Peak tendon force of every hop that started, in order.
    pub hop_peaks_n: Vec<f64>,
    pub hop_start_s: Vec<f64>,
    /// (t, F_ac) of every decision.
    pub actuator_n: Vec<(f64, f64)>,
    pub mass_estimate_kg: f64,
    /// RMS of û − u over the horizon, at the decisions where a hop was predicted or happened.
    pub excitation_prediction_rmse: f64,
}

impl PersonRun {
    /// Largest peak of the hops from `first` (0-based) on.
    pub fn max_peak_from(&self, first: usize) -> f64 {
        self.hop_peaks_n
            .iter()
            .skip(first)
            .copied()
            .fold(0.0, f64::max)
    }

    /// Largest peak of the hops that start at or after `t_s`, skipping `skip` of them.
    pub fn max_peak_after(&self, t_s: f64, skip: usize) -> f64 {
        let first = self
            .hop_start_s
            .iter()
            .position(|&s| s >= t_s)
            .unwrap_or(usize::MAX);
        self.max_peak_from(first.saturating_add(skip))
    }

    pub fn mean_actuator_between(&self, from_s: f64, to_s: f64) -> f64 {
        let inside: Vec<f64> = self
            .actuator_n
            .iter()
            .filter(|(t, _)| *t >= from_s && *t < to_s)
            .map(|(_, f)| *f)
            .collect();
        inside.iter().sum::<f64>() / inside.len().max(1) as f64
    }

    pub fn actuator_range_n(&self) -> (f64, f64) {
        self.actuator_n
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), (_, f)| {
                (lo.min(*f), hi.max(*f))
            })
    }
}

/// The plant of MODEL.md (mass `plant_mass_kg`) driven by `person`, sampled
/// at 1 kHz (every sample observed, a decision every ZOH), for `duration_s`;
/// the controller believes the reference person with `controller_mass_kg`.
pub fn person_loop(
    kind: ControllerKind,
    config: &ControllerConfig,
    person: &model::PersonConfig,
    plant_mass_kg: f64,
    controller_mass_kg: f64,
    duration_s: f64,
) -> PersonRun {
    let mut beliefs = Params::default();
    beliefs.body.mass_kg = controller_mass_kg;
    let plant = Model::new(&Params::default()).with_mass(plant_mass_kg);
    let configured = HalfSine::new(person.amplitude, person.period_s);
    let mut controller = Controller::new(kind, config, &beliefs, configured).expect("valid config");
    let mut truth = model::Person::new(person).expect("valid person");
    let mut state = plant.static_equilibrium();
    let dt = plant.dt_s();
    let per_sample = (1e-3 / dt).round() as usize;
    let per_zoh = (config.limits.zoh_s / dt).round() as usize;
    let mut hops = [model::Hop::default(); model::person::MAX_COMING_HOPS];
    let mut peaks: Vec<f64> = Vec::new();
    let mut starts: Vec<f64> = Vec::new();
    let mut actuator_n = Vec::new();
    let (mut squared, mut count) = (0.0, 0usize);
    let mut force_n = 0.0;
    for k in 0..(duration_s / dt).round() as usize {
        let t = k as f64 * dt;
        let tendon_force_n = plant.tendon_force_of(&state);
        if k % per_sample == 0 {
            let observation = control::measure_state(
                t,
                &state,
                tendon_force_n,
                truth.measured_excitation_at(t),
                force_n,
            );
            if k % per_zoh == 0 {
                let coming = truth.coming_hops(t, &mut hops).to_vec();
                controller.set_oracle_hops(&coming);
                force_n = controller.update(&observation).actuator_force_n;
                actuator_n.push((t, force_n));
                let forecast = controller.excitation_prediction();
                let (t0, step, predicted) = (forecast.t0_s, forecast.dt_s, forecast.excitation);
                let errors: Vec<(f64, f64)> = predicted
                    .iter()
                    .enumerate()
                    .map(|(i, u)| (*u, truth.excitation_at(t0 + i as f64 * step)))
                    .collect();
                if errors.iter().any(|(p, u)| *p > 0.05 || *u > 0.05) {
                    squared += errors.iter().map(|(p, u)| (p - u).powi(2)).sum::<f64>();
                    count += errors.len();
                }
            } else {
                controller.observe(&observation);
            }
        }
        if let Some(hop) = truth.hop_index_at(t) {
            if hop >= peaks.len() {
                peaks.resize(hop + 1, 0.0);
                starts.resize(hop + 1, 0.0);
                starts[hop] = truth.hop(hop).map_or(t, |h| h.start_s);
            }
            peaks[hop] = peaks[hop].max(tendon_force_n);
        }
        state = plant.rk4_step(&state, truth.excitation_at(t), force_n, dt);
    }
    PersonRun {
        hop_peaks_n: peaks,
        hop_start_s: starts,
        actuator_n,
        mass_estimate_kg: controller.mass_estimate_kg(),
        excitation_prediction_rmse: (squared / count.max(1) as f64).sqrt(),
    }
}

/// The varying person of the hard condition.
pub fn varying(amplitude: f64, period_s: f64, seed: u64) -> model::PersonConfig {
    model::PersonConfig::varying(amplitude, period_s, Variation::hard(seed))
}

/// `person` speeding up from its own period to T = 0.4 s over [2, 4] s.
pub fn speeding_up(person: model::PersonConfig) -> model::PersonConfig {
    model::PersonConfig {
        variation: Variation {
            period_to_s: Some(0.4),
            change_start_s: 2.0,
            change_end_s: 4.0,
            ..person.variation
        },
        ..person
    }
}

/// A controller of `kind` that believes the reference person hopping at
/// A = 1, T = 0.4 s.
pub fn reference_controller(kind: ControllerKind, config: &ControllerConfig) -> Controller {
    Controller::new(kind, config, &Params::default(), HalfSine::new(1.0, 0.4))
        .expect("valid config")
}

/// The plant `steps` steps of its own dt after its static equilibrium,
/// driven open loop by `excitation`.
pub fn open_loop(plant: &Model, excitation: &HalfSine, steps: usize) -> model::PlantState {
    let dt = plant.dt_s();
    (0..steps).fold(plant.static_equilibrium(), |s, k| {
        plant.rk4_step(&s, excitation.at(k as f64 * dt), 0.0, dt)
    })
}

/// A lockstep loop from the plant's static equilibrium over `steps` of its
/// own steps: every 40th step (the 10 ms ZOH) `decide` answers the state
/// measured then with the force that holds until the next decision;
/// `stepped` sees every new state.
pub fn lockstep(
    plant: &Model,
    excitation: &HalfSine,
    steps: usize,
    mut decide: impl FnMut(&control::Measurement) -> f64,
    mut stepped: impl FnMut(&model::PlantState),
) {
    let dt = plant.dt_s();
    let mut s = plant.static_equilibrium();
    let mut force_n = 0.0;
    for k in 0..steps {
        let t = k as f64 * dt;
        if k % 40 == 0 {
            force_n = decide(&control::measure_state(
                t,
                &s,
                plant.tendon_force_of(&s),
                excitation.at(t),
                force_n,
            ));
        }
        s = plant.rk4_step(&s, excitation.at(t), force_n, dt);
        stepped(&s);
    }
}
