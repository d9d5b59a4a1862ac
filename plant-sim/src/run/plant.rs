//! The simulated person advanced one sample period at a time.
//!
//! Each integration step is [`model::HoppingPlant::step`], the step of the
//! offline loop ([`crate::simulate::Simulation::run`]) too, with one measured
//! excitation per sample, so a lockstep run through shared memory gives bit
//! for bit the trajectory of the offline closed loop.

use crate::emg::{EmgChannel, EmgError, EmgSettings};
use crate::simulate::{Condition, Sample};
use model::person::{Hop, Person, PersonError};
use model::{
    Actuator, ActuatorError, ActuatorParams, HoppingPlant, Model, PlantOutputs, PlantState,
};

/// The plant state between two samples.
#[derive(Debug, Clone)]
pub struct PlantCore<'m> {
    plant: HoppingPlant<'m>,
    steps_per_sample: u64,
    /// The device's EMG channel.
    emg: EmgChannel,
}

impl<'m> PlantCore<'m> {
    /// From the model's static equilibrium; `condition.hops` sizes the hop record.
    pub fn new(
        model: &'m Model,
        condition: Condition,
        steps_per_sample: u64,
    ) -> Result<Self, PersonError> {
        let person = Person::new(&condition.person_config())?;
        Ok(Self {
            plant: HoppingPlant::new(
                model,
                model.dt_s(),
                person,
                condition.hops,
                condition.active_hops,
            ),
            steps_per_sample: steps_per_sample.max(1),
            emg: EmgChannel::Envelope,
        })
    }

    /// The same plant behind the actuator `params`, applying at most
    /// [`min_n`, `max_n`] (the default: the ideal actuator, no limits).
    pub fn with_actuator(
        mut self,
        params: &ActuatorParams,
        min_n: f64,
        max_n: f64,
    ) -> Result<Self, ActuatorError> {
        let actuator = Actuator::new(params, self.plant.dt_s(), min_n, max_n)?;
        self.plant = self.plant.with_actuator(actuator);
        Ok(self)
    }

    /// The same plant with the device's EMG channel `settings`.
    pub fn with_emg(mut self, settings: &EmgSettings) -> Result<Self, EmgError> {
        self.emg = EmgChannel::new(settings, self.plant.person_mut())?;
        Ok(self)
    }

    /// a at the current time if the link hands the actuator
    /// `commanded_n` now: the force sensor's reading for the sample about
    /// to be published (`commanded_n` itself for the ideal actuator).
    #[inline]
    pub fn applied_force_n(&self, commanded_n: f64) -> f64 {
        self.plant.applied_force_n(commanded_n)
    }

    /// Plant time of the current state.
    #[inline]
    pub fn time_s(&self) -> f64 {
        self.plant.time_s()
    }

    #[inline]
    pub fn state(&self) -> &PlantState {
        self.plant.state()
    }

    #[inline]
    pub fn outputs(&self) -> PlantOutputs {
        *self.plant.outputs()
    }

    /// The sensors' m(t) at the current state's time, for the sample about
    /// to be published; draws the sample's noise, so once per sample.
    #[inline]
    pub fn measure(&mut self) -> f64 {
        self.emg.measure(&mut self.plant)
    }

    /// The hop under way at the current time (the first one while standing)
    /// and the next ones, up to `out.len()`: what an oracle is told.
    pub fn coming_hops<'h>(&mut self, out: &'h mut [Hop]) -> &'h [Hop] {
        let t_s = self.time_s();
        self.plant.person_mut().coming_hops(t_s, out)
    }

    /// Integrates one sample period with the link's force held (the
    /// actuator turns it into the applied force step by step); `observe`
    /// sees every step's state before it is integrated. False once the
    /// state is not finite.
    #[inline]
    pub fn advance(&mut self, commanded_n: f64, mut observe: impl FnMut(&Sample)) -> bool {
        for _ in 0..self.steps_per_sample {
            if !self.plant.step(commanded_n, &mut observe) {
                return false;
            }
        }
        true
    }

    /// Hop index of a plant time (None while standing before the start).
    pub fn hop_of(&mut self, t_s: f64) -> Option<usize> {
        self.plant.person_mut().hop_index_at(t_s)
    }

    /// Peak of every hop begun.
    pub fn hop_peaks_n(&self) -> &[f64] {
        self.plant.hop_peaks_n()
    }

    /// t_k of every hop begun.
    pub fn hop_start_s(&self) -> &[f64] {
        self.plant.hop_start_s()
    }

    /// Mean F_ac while the person stood before the start (None: no standing).
    pub fn mean_actuator_force_before_start_n(&self) -> Option<f64> {
        self.plant.mean_actuator_force_before_start_n()
    }

    pub fn actuator_peak_n(&self) -> f64 {
        self.plant.actuator_peak_n()
    }

    /// Time average of F_ac over the steps integrated.
    pub fn actuator_mean_n(&self) -> f64 {
        self.plant.actuator_mean_n()
    }

    pub fn steps(&self) -> u64 {
        self.plant.steps_integrated()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::emg::EmgSource;
    use crate::person::Variation;
    use crate::simulate::{Simulation, Timing};
    use model::Params;
    use model::{ActuatorPreset, RawEmgConfig};

    /// The live plant stepped sample by sample against the offline run of
    /// the same device, every step compared bit for bit.
    fn live_equals_offline(actuator: &ActuatorParams, emg: &EmgSettings) {
        let model = Model::new(&Params::default());
        let condition = Condition::new(1.0, 0.4, 3).with_variation(Variation {
            start_s: 0.1,
            emg_delay_ms: 10.0,
            ..Variation::hard(11)
        });
        let timing = Timing {
            dt_s: model.dt_s(),
            zoh_s: 0.010,
        };
        let (min_n, max_n) = (0.0, 1500.0);
        // The plant core has no device link: neither has the simulation.
        let sim = Simulation::new(&model, condition, timing)
            .unwrap()
            .with_actuator(actuator, min_n, max_n)
            .unwrap()
            .with_emg(emg)
            .unwrap()
            .with_slew_limit(f64::INFINITY);
        // A command that depends on the state and on the measured force,
        // so that any difference shows.
        let policy = |s: &PlantState, applied_n: f64| {
            (s.mtu_velocity_mps * 2000.0 + 0.1 * applied_n).clamp(0.0, 1500.0)
        };
        let mut offline = Vec::new();
        let summary = sim.run(
            |r| policy(r.state, r.applied_actuator_force_n),
            |s| offline.push(*s),
        );

        let mut core = PlantCore::new(&model, condition, 4)
            .unwrap()
            .with_actuator(actuator, min_n, max_n)
            .unwrap()
            .with_emg(emg)
            .unwrap();
        let mut online = Vec::new();
        let mut force = 0.0;
        for n in 0..(offline.len() / 4) {
            core.measure();
            if n % 10 == 0 {
                force = policy(core.state(), core.applied_force_n(force));
            }
            assert!(core.advance(force, |s| online.push(*s)));
        }
        // The offline run ends with its last hop, mid-sample perhaps.
        assert!(offline.len() - online.len() < 4);
        if let Some(i) = (0..online.len()).find(|&i| offline[i] != online[i]) {
            panic!("step {i}: {:?} vs {:?}", offline[i], online[i]);
        }
        assert!(
            offline
                .iter()
                .any(|s| s.measured_excitation != s.excitation)
        );
        assert_eq!(summary.hop_peaks_n, core.hop_peaks_n());
        assert_eq!(summary.hop_start_s, core.hop_start_s());
        assert_eq!(summary.actuator_peak_n, core.actuator_peak_n());
    }

    #[test]
    fn sample_by_sample_equals_the_offline_simulation_bit_for_bit() {
        live_equals_offline(&ActuatorParams::IDEAL, &EmgSettings::default());
    }

    #[test]
    fn a_lagging_actuator_and_raw_emg_are_the_same_live_and_offline() {
        let raw = EmgSettings::with_amplifier(EmgSource::Raw, RawEmgConfig::default(), None);
        live_equals_offline(&ActuatorPreset::Slow.params(), &raw);
    }
}
