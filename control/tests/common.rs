#![allow(dead_code)]
//! A minimal lockstep closed loop for the controller's own tests: the command
//! computed from the state at t_k holds over [t_k, t_k + ZOH).

use control::{Command, Controller, ControllerConfig, ControllerKind, Observation};
use model::{HalfSine, HopPeaks, Model, Params};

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
    let steps_per_zoh = (config.limits.zoh_s / plant.dt_s).round() as usize;
    let total = (hops as f64 * period_s / plant.dt_s).round() as usize;
    let mut force_n = 0.0;
    let (mut max_f, mut min_f) = (0.0f64, 0.0f64);
    let mut commands = Vec::new();
    for k in 0..total {
        let t = k as f64 * plant.dt_s;
        let tendon_force_n = plant.tendon_force_of(&state);
        if k % steps_per_zoh == 0 {
            let command = controller.update(&Observation {
                t_s: t,
                tendon_force_n,
                mtu_length_m: state.mtu_length_m,
                mtu_velocity_mps: state.mtu_velocity_mps,
                activation: state.activation,
                measured_excitation: excitation.at(t),
                applied_actuator_force_n: force_n,
            });
            force_n = command.actuator_force_n;
            max_f = max_f.max(force_n);
            min_f = min_f.min(force_n);
            commands.push(command);
        }
        peaks.record(excitation.hop_index(t), tendon_force_n);
        state = plant.rk4_step(&state, excitation.at(t), force_n, plant.dt_s);
    }
    Run {
        hop_peaks_n: peaks.peaks_n().to_vec(),
        max_actuator_n: max_f,
        min_actuator_n: min_f,
        commands,
    }
}
