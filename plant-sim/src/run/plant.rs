//! The simulated person advanced one sample period at a time.
//!
//! The per-step arithmetic is exactly that of [`crate::simulate::Simulation::run`]
//! (time from the step count, outputs, excitation, hop peak, RK4 with the
//! force held over the step), so a lockstep run through shared memory gives
//! bit for bit the trajectory of the offline closed loop.

use crate::simulate::{Condition, Sample};
use model::{HopPeaks, Model, PlantOutputs, PlantState};

/// The plant state between two samples.
#[derive(Debug, Clone)]
pub struct PlantCore<'m> {
    model: &'m Model,
    condition: Condition,
    dt_s: f64,
    steps_per_sample: u64,
    steps_per_hop: u64,
    step: u64,
    state: PlantState,
    peaks: HopPeaks,
    actuator_peak_n: f64,
    actuator_sum_n: f64,
}

impl<'m> PlantCore<'m> {
    /// From the model's static equilibrium; `condition.hops` sizes the peak record.
    pub fn new(model: &'m Model, condition: Condition, steps_per_sample: u64) -> Self {
        let dt_s = model.dt_s;
        Self {
            model,
            condition,
            dt_s,
            steps_per_sample: steps_per_sample.max(1),
            steps_per_hop: ((condition.period_s / dt_s).round() as u64).max(1),
            step: 0,
            state: model.static_equilibrium(),
            peaks: HopPeaks::new(condition.hops),
            actuator_peak_n: 0.0,
            actuator_sum_n: 0.0,
        }
    }

    /// Plant time of the current state.
    #[inline]
    pub fn time_s(&self) -> f64 {
        self.step as f64 * self.dt_s
    }

    #[inline]
    pub fn state(&self) -> &PlantState {
        &self.state
    }

    #[inline]
    pub fn outputs(&self) -> PlantOutputs {
        self.model.outputs(&self.state)
    }

    /// u at the current state's time.
    #[inline]
    pub fn excitation(&self) -> f64 {
        self.condition.excitation_at(self.time_s())
    }

    /// Integrates one sample period with F_ac held; `observe` sees every
    /// step's state before it is integrated. False once the state is not finite.
    #[inline]
    pub fn advance(&mut self, actuator_force_n: f64, mut observe: impl FnMut(&Sample)) -> bool {
        let model = self.model;
        let dt = self.dt_s;
        for _ in 0..self.steps_per_sample {
            let k = self.step;
            let t_s = k as f64 * dt;
            let outputs = model.outputs(&self.state);
            let excitation = self.condition.excitation_at(t_s);
            self.peaks
                .record((k / self.steps_per_hop) as usize, outputs.tendon_force_n);
            observe(&Sample {
                t_s,
                excitation,
                state: self.state,
                outputs,
                actuator_force_n,
            });
            self.actuator_peak_n = self.actuator_peak_n.max(actuator_force_n);
            self.actuator_sum_n += actuator_force_n;
            self.state = model.rk4_step(&self.state, excitation, actuator_force_n, dt);
            self.step += 1;
            if !self.state.is_finite() {
                return false;
            }
        }
        true
    }

    /// Hop index of a plant time.
    pub fn hop_of(&self, t_s: f64) -> usize {
        (t_s / self.condition.period_s + 1e-9).floor().max(0.0) as usize
    }

    pub fn hop_peaks_n(&self) -> &[f64] {
        self.peaks.peaks_n()
    }

    pub fn actuator_peak_n(&self) -> f64 {
        self.actuator_peak_n
    }

    /// Time average of F_ac over the steps integrated.
    pub fn actuator_mean_n(&self) -> f64 {
        self.actuator_sum_n / self.step.max(1) as f64
    }

    pub fn steps(&self) -> u64 {
        self.step
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::simulate::{Simulation, Timing};
    use model::Params;

    #[test]
    fn sample_by_sample_equals_the_offline_simulation_bit_for_bit() {
        let model = Model::new(&Params::default());
        let condition = Condition::new(1.0, 0.4, 3);
        let timing = Timing {
            dt_s: model.dt_s,
            zoh_s: 0.010,
        };
        let sim = Simulation::new(&model, condition, timing).unwrap();
        // A command that depends on the state, so that any difference shows.
        let policy = |s: &PlantState| (s.mtu_velocity_mps * 2000.0).clamp(0.0, 1500.0);
        let mut offline = Vec::new();
        let summary = sim.run(|_, s, _| policy(s), |s| offline.push(*s));

        let mut core = PlantCore::new(&model, condition, 4);
        let mut online = Vec::new();
        let mut force = 0.0;
        for n in 0..(offline.len() / 4) {
            if n % 10 == 0 {
                force = policy(core.state());
            }
            assert!(core.advance(force, |s| online.push(*s)));
        }
        assert_eq!(offline, online);
        assert_eq!(summary.hop_peaks_n, core.hop_peaks_n());
        assert_eq!(summary.actuator_peak_n, core.actuator_peak_n());
    }
}
