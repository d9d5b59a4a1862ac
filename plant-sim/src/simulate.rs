//! One hopping condition, integrated from the plant's own static equilibrium.
//!
//! The loop is the lockstep closed loop with the controller left open: every
//! ZOH period (10 ms) a command hook is asked for the actuator force, from the
//! state at t_k, and that force is held over [t_k, t_k + ZOH). Open loop is the
//! hook that always answers 0 N.
//!
//! The person is PERSON.md's: hops that vary from the condition's (A, T) as
//! its [`Variation`] says, and a measured excitation m(t) drawn once per
//! sensor sample (1 ms) beside the true u(t) that drives the plant.

use crate::emg::{EmgChannel, EmgSettings};
use crate::person::{Variation, end_of_hops_s};
use model::person::{Person, PersonConfig, PersonError};
use model::stepper::excitation_of;
use model::{
    Actuator, ActuatorError, ActuatorParams, HalfSine, HoppingPlant, Model, PlantOutputs,
    PlantState,
};

pub use model::stepper::Sample;
use serde::Serialize;

/// The sensors' sample period: the plant process publishes at 1 kHz, and the
/// offline loop shows the controller the same stream.
pub const SAMPLE_PERIOD_S: f64 = 0.001;

/// A hopping condition of the paper's protocol.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Condition {
    /// A, excitation amplitude in [0, 1].
    pub amplitude: f64,
    /// T, hop period.
    pub period_s: f64,
    /// Number of hops simulated.
    pub hops: usize,
    /// Excitation is switched off after this many hops (a release after
    /// activity); `None` keeps hopping to the end.
    pub active_hops: Option<usize>,
    /// How the person's hops depart from (A, T), and what the sensors add.
    pub variation: Variation,
}

/// What is wrong with a condition or with the integration settings.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ConditionError {
    #[error("amplitude = {0}: must be a number in [0, 1]")]
    Amplitude(f64),
    #[error("period = {0} s: must be a finite number > 0")]
    Period(f64),
    #[error("hops = {0}: must be in 1..=10000")]
    Hops(usize),
    #[error("dt = {0} s: must be a finite number in (0, 0.002] s")]
    Step(f64),
    #[error("period = {period_s} s is shorter than ten integration steps of {dt_s} s")]
    PeriodTooShort { period_s: f64, dt_s: f64 },
    #[error("zoh = {zoh_s} s must be a whole number of integration steps of {dt_s} s")]
    Zoh { zoh_s: f64, dt_s: f64 },
    #[error(transparent)]
    Person(#[from] PersonError),
    #[error(transparent)]
    Actuator(#[from] ActuatorError),
    #[error(transparent)]
    Emg(#[from] crate::emg::EmgError),
}

impl Condition {
    /// A condition that hops to the end.
    pub fn new(amplitude: f64, period_s: f64, hops: usize) -> Self {
        Self {
            amplitude,
            period_s,
            hops,
            active_hops: None,
            variation: Variation::default(),
        }
    }

    /// The same condition hopped by a varying person.
    pub fn with_variation(self, variation: Variation) -> Self {
        Self { variation, ..self }
    }

    /// The person generator's configuration of this condition.
    pub fn person_config(&self) -> PersonConfig {
        PersonConfig {
            amplitude: self.amplitude,
            period_s: self.period_s,
            variation: self.variation,
        }
    }

    /// Checks the numbers that come from outside.
    pub fn validate(&self) -> Result<(), ConditionError> {
        if !(0.0..=1.0).contains(&self.amplitude) {
            return Err(ConditionError::Amplitude(self.amplitude));
        }
        if !(self.period_s.is_finite() && self.period_s > 0.0) {
            return Err(ConditionError::Period(self.period_s));
        }
        if !(1..=10_000).contains(&self.hops) {
            return Err(ConditionError::Hops(self.hops));
        }
        self.person_config().validate()?;
        Ok(())
    }

    /// The excitation half-sine of the condition.
    pub fn half_sine(&self) -> HalfSine {
        HalfSine::new(self.amplitude, self.period_s)
    }

    /// u(t) of the person inside hop `hop` (None: standing before the
    /// start), or zero after the active hops.
    #[inline]
    pub fn excitation_of(&self, person: &Person, hop: Option<usize>, t_s: f64) -> f64 {
        excitation_of(person, self.active_hops, hop, t_s)
    }
}

/// Integration settings of a run.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Timing {
    /// RK4 step.
    pub dt_s: f64,
    /// Command hold period; the hook is called at every multiple of it.
    pub zoh_s: f64,
}

impl Timing {
    /// Steps per sensor sample: 1 ms when the step divides it, else every step.
    pub fn steps_per_sample(&self) -> usize {
        let ratio = SAMPLE_PERIOD_S / self.dt_s;
        let steps = ratio.round();
        if steps >= 1.0 && (ratio - steps).abs() <= 1e-6 * ratio {
            steps as usize
        } else {
            1
        }
    }

    /// Steps per ZOH period, or why the two do not fit.
    pub fn steps_per_zoh(&self) -> Result<usize, ConditionError> {
        if !(self.dt_s.is_finite() && self.dt_s > 0.0 && self.dt_s <= 0.002) {
            return Err(ConditionError::Step(self.dt_s));
        }
        let ratio = self.zoh_s / self.dt_s;
        let steps = ratio.round();
        if !(steps >= 1.0 && (ratio - steps).abs() <= 1e-6 * ratio) {
            return Err(ConditionError::Zoh {
                zoh_s: self.zoh_s,
                dt_s: self.dt_s,
            });
        }
        Ok(steps as usize)
    }
}

/// What the sensors read at one sample, as the command hook sees it.
#[derive(Debug, Clone, Copy)]
pub struct Reading<'a> {
    pub t_s: f64,
    pub state: &'a PlantState,
    pub outputs: &'a PlantOutputs,
    /// m(t), the measured EMG envelope.
    pub measured_excitation: f64,
    /// a_n, the force the actuator applies at this step under the held
    /// command (what the device's force sensor reports; the held command
    /// itself for the ideal actuator).
    pub applied_actuator_force_n: f64,
    /// The start of a ZOH period: the hook's answer is held over it.
    pub decision: bool,
}

/// How a run ended when the state stopped being a number.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Failure {
    /// Time of the first non-finite state.
    pub first_non_finite_s: f64,
}

/// The result of one run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RunSummary {
    pub condition: Condition,
    pub timing: Timing,
    /// Peak F_T of every hop, in order: the largest over [t_k, t_{k+1}).
    pub hop_peaks_n: Vec<f64>,
    /// t_k of every hop.
    pub hop_start_s: Vec<f64>,
    /// Mean F_ac while the person stood before `start_s` (None with no standing).
    pub mean_actuator_force_before_start_n: Option<f64>,
    /// Largest peak over all hops.
    pub max_peak_n: f64,
    /// Largest peak over hops 2..N (the first hop starts from rest), the
    /// statistic MODEL.md uses over a condition; equals `max_peak_n` for one hop.
    pub max_peak_after_first_hop_n: f64,
    pub actuator_peak_n: f64,
    /// Smallest F_ac over the run (negative only for an unbounded controller).
    pub actuator_min_n: f64,
    /// Mean F_ac over the run (time average).
    pub actuator_mean_n: f64,
    /// Commands that were not a finite number and were replaced by 0 N.
    pub rejected_commands: u64,
    pub steps: u64,
    pub failure: Option<Failure>,
}

/// One condition on one plant model, ready to run.
#[derive(Debug, Clone)]
pub struct Simulation<'m> {
    model: &'m Model,
    condition: Condition,
    timing: Timing,
    steps_per_zoh: usize,
    steps_per_sample: usize,
    /// Integration steps up to the end of the last hop.
    total_steps: usize,
    /// The person before the first step.
    person: Person,
    /// Where the run starts: (step index, state); `None` is t = 0 at rest.
    start: Option<(usize, PlantState)>,
    /// The actuator between the command and the plant, before the first step.
    actuator: Actuator,
    /// The device's EMG channel, before the first sample.
    emg: EmgChannel,
    /// The device link's slew limit [N/s] on the force it hands the
    /// actuator, judged at every sample as the link does.
    slew_limit_n_per_s: f64,
}

impl<'m> Simulation<'m> {
    /// Checks the condition and the timing against each other.
    pub fn new(
        model: &'m Model,
        condition: Condition,
        timing: Timing,
    ) -> Result<Self, ConditionError> {
        condition.validate()?;
        let steps_per_zoh = timing.steps_per_zoh()?;
        let shortest_s = condition.variation.shortest_period_s(condition.period_s);
        if shortest_s < 10.0 * timing.dt_s {
            return Err(ConditionError::PeriodTooShort {
                period_s: shortest_s,
                dt_s: timing.dt_s,
            });
        }
        let person = Person::new(&condition.person_config())?;
        let end_s = end_of_hops_s(&person, condition.hops);
        let steps_per_sample = timing.steps_per_sample();
        Ok(Self {
            model,
            condition,
            timing,
            steps_per_zoh,
            steps_per_sample: if steps_per_zoh.is_multiple_of(steps_per_sample) {
                steps_per_sample
            } else {
                1
            },
            total_steps: (end_s / timing.dt_s).round() as usize,
            person,
            start: None,
            actuator: Actuator::ideal(),
            emg: EmgChannel::Envelope,
            slew_limit_n_per_s: device::DEFAULT_SLEW_LIMIT_N_PER_S,
        })
    }

    /// The condition this run hops.
    pub fn condition(&self) -> &Condition {
        &self.condition
    }

    /// The same run with the actuator `params` of DEVICE.md between the
    /// command and the plant, applying at most [`min_n`, `max_n`]. The
    /// default is the ideal actuator without limits: the plant feels every
    /// finite command as it is, an unbounded controller's included.
    pub fn with_actuator(
        mut self,
        params: &ActuatorParams,
        min_n: f64,
        max_n: f64,
    ) -> Result<Self, ConditionError> {
        self.actuator = Actuator::new(params, self.timing.dt_s, min_n, max_n)?;
        Ok(self)
    }

    /// The device link's slew limit (default the device library's;
    /// `f64::INFINITY` is none).
    pub fn with_slew_limit(mut self, rate_n_per_s: f64) -> Self {
        self.slew_limit_n_per_s = rate_n_per_s;
        self
    }

    /// The same run with the device's EMG channel `settings` (the default
    /// reports PERSON.md's envelope m(t)).
    pub fn with_emg(mut self, settings: &EmgSettings) -> Result<Self, ConditionError> {
        self.emg = EmgChannel::new(settings, &self.person)?;
        Ok(self)
    }

    /// Starts the run at the integration step nearest `t_s` from `state`
    /// instead of at t = 0 from rest (e.g. to hand a mid-hop state of one
    /// model to another). The command hook is also called at that first step.
    pub fn starting_at(mut self, t_s: f64, state: PlantState) -> Self {
        let step = (t_s.max(0.0) / self.timing.dt_s).round() as usize;
        self.start = Some((step, state));
        self
    }

    /// Runs open loop: no actuator force.
    pub fn run_open_loop(&self, observe: impl FnMut(&Sample)) -> RunSummary {
        self.run(|_| 0.0, observe)
    }

    /// Runs the condition from the plant's static equilibrium.
    ///
    /// `command(reading)` is called at every sensor sample; at every t_k =
    /// k·ZOH (`reading.decision`) its answer is F_ac for [t_k, t_k + ZOH)
    /// (lockstep), otherwise it is ignored. `observe` sees every step's state
    /// before it is integrated. The run stops at the first non-finite state.
    pub fn run(
        &self,
        mut command: impl FnMut(&Reading) -> f64,
        mut observe: impl FnMut(&Sample),
    ) -> RunSummary {
        let mut plant = self.plant();
        let mut emg = self.emg.clone();
        let first_step = plant.step_index() as usize;
        let mut actuator_force_n = 0.0;
        let mut handed_n = 0.0;
        let mut slew = device::SlewLimiter::new(self.slew_limit_n_per_s);
        let mut rejected_commands = 0;
        let mut failure = None;
        for k in first_step..self.total_steps {
            if k.is_multiple_of(self.steps_per_sample) || k == first_step {
                let measured_excitation = emg.measure(&mut plant);
                let decision = k.is_multiple_of(self.steps_per_zoh) || k == first_step;
                let f = command(&Reading {
                    t_s: plant.time_s(),
                    state: plant.state(),
                    outputs: plant.outputs(),
                    measured_excitation,
                    applied_actuator_force_n: plant.applied_force_n(handed_n),
                    decision,
                });
                if decision {
                    actuator_force_n = if f.is_finite() {
                        f
                    } else {
                        rejected_commands += 1;
                        0.0
                    };
                }
                // What the link hands the actuator for this sample.
                let sample_ns = (plant.time_s() * 1e9).round() as u64;
                handed_n = slew.limit(actuator_force_n, sample_ns);
            }
            if !plant.step(handed_n, &mut observe) {
                failure = Some(Failure {
                    first_non_finite_s: plant.time_s(),
                });
                break;
            }
        }
        self.summary(&plant, rejected_commands, failure)
    }

    /// Every raw EMG sample (s_j [s], raw_j [mV]) the device's amplifier
    /// delivers over a run, in order: the same amplifier on the same person
    /// from the same seed as [`Simulation::run`]'s, so the very samples its
    /// envelope chain filtered. None unless the EMG source is raw.
    pub fn raw_emg(&self, sink: impl FnMut(f64, f64)) {
        let last_sample =
            (self.total_steps.saturating_sub(1) / self.steps_per_sample) * self.steps_per_sample;
        let until_s = last_sample as f64 * self.timing.dt_s;
        self.emg.raw_through(&self.person, until_s, sink);
    }

    /// The plant at the run's first step.
    fn plant(&self) -> HoppingPlant<'m> {
        let plant = HoppingPlant::new(
            self.model,
            self.timing.dt_s,
            self.person.clone(),
            self.condition.hops,
            self.condition.active_hops,
        )
        .with_actuator(self.actuator.clone());
        match self.start {
            Some((step, state)) => plant.starting_at(step as u64, state),
            None => plant,
        }
    }

    fn summary(
        &self,
        plant: &HoppingPlant,
        rejected_commands: u64,
        failure: Option<Failure>,
    ) -> RunSummary {
        let hop_peaks_n = plant.hop_peaks_n().to_vec();
        RunSummary {
            condition: self.condition,
            timing: self.timing,
            max_peak_n: plant.max_peak_n(),
            max_peak_after_first_hop_n: max_after_first_hop_n(&hop_peaks_n),
            hop_peaks_n,
            hop_start_s: plant.hop_start_s().to_vec(),
            mean_actuator_force_before_start_n: plant.mean_actuator_force_before_start_n(),
            actuator_peak_n: plant.actuator_peak_n(),
            actuator_min_n: plant.actuator_min_n(),
            actuator_mean_n: plant.actuator_mean_n(),
            rejected_commands,
            steps: plant.steps_integrated(),
            failure,
        }
    }
}

/// The highest hop peak from the second hop on (the first starts from rest);
/// of all hops when there is only one.
pub fn max_after_first_hop_n(hop_peaks_n: &[f64]) -> f64 {
    hop_peaks_n
        .get(1..)
        .filter(|rest| !rest.is_empty())
        .unwrap_or(hop_peaks_n)
        .iter()
        .copied()
        .fold(0.0, f64::max)
}

#[cfg(test)]
mod tests {
    use super::*;
    use model::Params;

    fn timing() -> Timing {
        Timing {
            dt_s: 0.00025,
            zoh_s: 0.010,
        }
    }

    #[test]
    fn open_loop_reproduces_the_reference_peaks() {
        let model = Model::new(&Params::default());
        let sim = Simulation::new(&model, Condition::new(1.0, 0.4, 10), timing()).unwrap();
        let run = sim.run_open_loop(|_| {});
        let expected = [
            1902.7, 3094.2, 3356.5, 3395.5, 3394.9, 3391.4, 3389.8, 3389.3, 3389.2, 3389.2,
        ];
        for (p, e) in run.hop_peaks_n.iter().zip(expected) {
            assert!((p - e).abs() < 1e-3 * e, "{p} vs {e}");
        }
        assert_eq!(run.steps, 16_000);
        assert!(run.failure.is_none());
        assert_eq!(run.max_peak_after_first_hop_n, run.max_peak_n);
    }

    #[test]
    fn the_hook_is_called_every_zoh_with_the_state_at_that_tick() {
        let model = Model::new(&Params::default());
        // Commands as they are: without the device link's slew limit.
        let sim = Simulation::new(&model, Condition::new(0.5, 0.3, 2), timing())
            .unwrap()
            .with_slew_limit(f64::INFINITY);
        let mut ticks = Vec::new();
        let mut applied = Vec::new();
        let run = sim.run(
            |r| {
                if r.decision {
                    ticks.push((r.t_s, *r.state));
                }
                100.0 * ticks.len() as f64
            },
            |sample| applied.push((sample.t_s, sample.state, sample.actuator_force_n)),
        );
        assert_eq!(ticks.len(), 60);
        for (j, (t, s)) in ticks.iter().enumerate() {
            assert!((t - j as f64 * 0.010).abs() < 1e-12);
            let (t_step, s_step, f) = applied[j * 40];
            assert_eq!((*t, *s), (t_step, s_step));
            // The command of tick j holds over the whole [t_j, t_j + 10 ms).
            for (_, _, held) in &applied[j * 40..(j + 1) * 40] {
                assert_eq!(*held, f);
                assert_eq!(f, 100.0 * (j + 1) as f64);
            }
        }
        assert_eq!(run.actuator_peak_n, 6000.0);
    }

    #[test]
    fn a_non_finite_command_is_replaced_by_zero_and_counted() {
        let model = Model::new(&Params::default());
        let sim = Simulation::new(&model, Condition::new(0.5, 0.3, 1), timing()).unwrap();
        let run = sim.run(|_| f64::NAN, |_| {});
        assert_eq!(run.rejected_commands, 30);
        assert_eq!(run.actuator_peak_n, 0.0);
    }

    #[test]
    fn bad_conditions_are_refused() {
        let model = Model::new(&Params::default());
        let bad = [
            Condition::new(1.5, 0.4, 1),
            Condition::new(f64::NAN, 0.4, 1),
            Condition::new(0.5, -0.4, 1),
            Condition::new(0.5, 0.0, 1),
            Condition::new(0.5, 0.4, 0),
            Condition::new(0.5, 0.001, 1),
        ];
        for c in bad {
            assert!(Simulation::new(&model, c, timing()).is_err(), "{c:?}");
        }
        let odd = Timing {
            dt_s: 0.0003,
            zoh_s: 0.010,
        };
        assert!(Simulation::new(&model, Condition::new(0.5, 0.4, 1), odd).is_err());
    }

    #[test]
    fn released_excitation_is_zero_after_the_active_hops() {
        let c = Condition {
            active_hops: Some(1),
            ..Condition::new(1.0, 0.4, 3)
        };
        let mut person = Person::new(&c.person_config()).unwrap();
        let at = |person: &mut Person, t_s| {
            let hop = person.hop_index_at(t_s);
            c.excitation_of(person, hop, t_s)
        };
        assert!(at(&mut person, 0.1) > 0.9);
        assert_eq!(at(&mut person, 0.5), 0.0);
    }

    #[test]
    fn a_person_who_starts_late_stands_at_rest_and_hops_as_many_hops() {
        let c = Condition::new(1.0, 0.4, 3).with_variation(Variation {
            start_s: 0.25,
            ..Variation::hard(4)
        });
        let model = Model::new(&Params::default());
        let sim = Simulation::new(&model, c, timing()).unwrap();
        let rest_n = model.outputs(&model.static_equilibrium()).tendon_force_n;
        let mut measured = Vec::new();
        let run = sim.run(
            |r| {
                measured.push(r.measured_excitation);
                if r.t_s < 0.25 { 0.0 } else { 100.0 }
            },
            |s| {
                if s.t_s < 0.25 {
                    assert_eq!(s.excitation, 0.0);
                    assert!((s.outputs.tendon_force_n - rest_n).abs() < 0.1);
                }
            },
        );
        assert_eq!(run.hop_peaks_n.len(), 3);
        assert_eq!(run.hop_start_s[0], 0.25);
        assert!(run.hop_start_s[1] > 0.25 + 0.2 && run.hop_start_s[2] > run.hop_start_s[1]);
        assert_eq!(run.mean_actuator_force_before_start_n, Some(0.0));
        // One measured sample per millisecond, noisy while standing too.
        assert!((measured.len() as f64 - run.steps as f64 / 4.0).abs() <= 1.0);
        assert!(measured[..250].iter().any(|m| *m > 0.0));
        let plain = Simulation::new(&model, Condition::new(1.0, 0.4, 3), timing()).unwrap();
        assert_eq!(
            plain
                .run_open_loop(|_| {})
                .mean_actuator_force_before_start_n,
            None
        );
    }
}
