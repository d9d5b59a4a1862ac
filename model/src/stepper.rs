//! The hopping plant advanced one integration step at a time: the person's
//! true u(t) and the actuator force held over the step drive one RK4 step,
//! and each hop's peak tendon force is kept.
//!
//! The offline closed loop and the plant process both step the plant through
//! this one type, so a lockstep run over shared memory reproduces the offline
//! run bit for bit.

use crate::actuator::Actuator;
use crate::hop_record::{HopRecord, StandingForce};
use crate::person::Person;
use crate::{Model, PlantOutputs, PlantState};

/// The plant at one integration step, with the inputs held over the step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    pub t_s: f64,
    /// The true u(t) that drives the plant.
    pub excitation: f64,
    /// m(t) of the newest sensor sample (held between samples).
    pub measured_excitation: f64,
    /// The newest raw EMG sample the device's amplifier delivered [mV]
    /// (held between samples); none where the device reports an envelope.
    pub raw_emg_mv: Option<f64>,
    pub state: PlantState,
    pub outputs: PlantOutputs,
    /// F_ac = a, the force the actuator applied over [t, t + dt).
    pub actuator_force_n: f64,
    /// c, the force the device link handed the actuator for this step
    /// (`actuator_force_n` itself for the ideal actuator).
    pub commanded_actuator_force_n: f64,
}

/// What a device's EMG channel reports at one sensor sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EmgReading {
    /// The normalised excitation the sample carries, in [0, 1].
    pub excitation: f64,
    /// The newest raw sample behind it [mV], if the device has one.
    pub raw_emg_mv: Option<f64>,
}

/// u(t) of `person` inside hop `hop` (None: standing before the start), or
/// zero from hop `active_hops` on (a release after activity).
#[inline]
pub fn excitation_of(
    person: &Person,
    active_hops: Option<usize>,
    hop: Option<usize>,
    t_s: f64,
) -> f64 {
    match (hop, active_hops) {
        (Some(k), Some(n)) if k >= n => 0.0,
        (Some(k), _) => person.hop(k).map_or(0.0, |h| h.excitation_at(t_s)),
        (None, _) => 0.0,
    }
}

/// The person, the plant state and what a run keeps, between two steps.
#[derive(Debug, Clone)]
pub struct HoppingPlant<'m> {
    model: &'m Model,
    dt_s: f64,
    person: Person,
    active_hops: Option<usize>,
    /// Index k of the current state: its time is k·dt, not a running sum,
    /// so that long runs do not drift against the excitation.
    step: u64,
    state: PlantState,
    outputs: PlantOutputs,
    /// m(t) of the newest sensor sample.
    measured_excitation: f64,
    raw_emg_mv: Option<f64>,
    hops: HopRecord,
    standing: StandingForce,
    steps_integrated: u64,
    /// DEVICE.md's actuator between the link's command and the plant.
    actuator: Actuator,
    actuator_peak_n: f64,
    actuator_min_n: f64,
    actuator_sum_n: f64,
}

impl<'m> HoppingPlant<'m> {
    /// At t = 0 from the model's static equilibrium; the first `hop_capacity`
    /// hops are recorded, and u is zero from hop `active_hops` on.
    pub fn new(
        model: &'m Model,
        dt_s: f64,
        person: Person,
        hop_capacity: usize,
        active_hops: Option<usize>,
    ) -> Self {
        let state = model.static_equilibrium();
        Self {
            model,
            dt_s,
            person,
            active_hops,
            step: 0,
            state,
            outputs: model.outputs(&state),
            measured_excitation: 0.0,
            raw_emg_mv: None,
            hops: HopRecord::new(hop_capacity),
            standing: StandingForce::default(),
            steps_integrated: 0,
            actuator: Actuator::ideal(),
            actuator_peak_n: 0.0,
            actuator_min_n: f64::INFINITY,
            actuator_sum_n: 0.0,
        }
    }

    /// The same plant started at step `step` from `state`.
    pub fn starting_at(mut self, step: u64, state: PlantState) -> Self {
        self.step = step;
        self.state = state;
        self.outputs = self.model.outputs(&state);
        self
    }

    /// The same plant behind `actuator`, built for this plant's step. The
    /// default is the ideal actuator without limits: the plant feels every
    /// finite command as it is.
    pub fn with_actuator(mut self, actuator: Actuator) -> Self {
        self.actuator = actuator;
        self
    }

    /// a at the current time if the link hands the actuator `commanded_n`
    /// now: what the force sensor reports in the sample about to be
    /// published, while that sample's answer may still change the command.
    #[inline]
    pub fn applied_force_n(&self, commanded_n: f64) -> f64 {
        self.actuator.peek(commanded_n)
    }

    /// The integration step [s].
    pub fn dt_s(&self) -> f64 {
        self.dt_s
    }

    /// Index k of the current state.
    #[inline]
    pub fn step_index(&self) -> u64 {
        self.step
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
    pub fn outputs(&self) -> &PlantOutputs {
        &self.outputs
    }

    /// The person hopping; asking it ahead draws no noise and changes no hop.
    pub fn person_mut(&mut self) -> &mut Person {
        &mut self.person
    }

    /// The sensors' m(t) at the current state's time; draws the sample's
    /// noise, so once per sensor sample.
    #[inline]
    pub fn measure(&mut self) -> f64 {
        self.measured_excitation = self.person.measured_excitation_at(self.time_s());
        self.measured_excitation
    }

    /// The sensors' excitation at the current state's time as `emg` makes
    /// it from the person (a device's own EMG chain); once per sensor sample.
    #[inline]
    pub fn measure_with(&mut self, emg: impl FnOnce(&mut Person, f64) -> EmgReading) -> f64 {
        let t_s = self.time_s();
        let reading = emg(&mut self.person, t_s);
        self.measured_excitation = reading.excitation;
        self.raw_emg_mv = reading.raw_emg_mv;
        self.measured_excitation
    }

    /// One RK4 step with the link's command `commanded_n` for it: the
    /// actuator turns it into the F_ac held over the step. `observe` sees
    /// the state before it is integrated. False once the new state is not
    /// finite.
    #[inline]
    pub fn step(&mut self, commanded_n: f64, observe: impl FnOnce(&Sample)) -> bool {
        let actuator_force_n = self.actuator.step(commanded_n);
        let t_s = self.time_s();
        let hop = self.person.hop_index_at(t_s);
        let excitation = excitation_of(&self.person, self.active_hops, hop, t_s);
        self.hops
            .record(&self.person, hop, self.outputs.tendon_force_n);
        let standing = t_s < self.person.config().variation.start_s;
        self.standing.record(standing, actuator_force_n);
        observe(&Sample {
            t_s,
            excitation,
            measured_excitation: self.measured_excitation,
            raw_emg_mv: self.raw_emg_mv,
            state: self.state,
            outputs: self.outputs,
            actuator_force_n,
            commanded_actuator_force_n: commanded_n,
        });
        self.actuator_peak_n = self.actuator_peak_n.max(actuator_force_n);
        self.actuator_min_n = self.actuator_min_n.min(actuator_force_n);
        self.actuator_sum_n += actuator_force_n;
        self.state = self
            .model
            .rk4_step(&self.state, excitation, actuator_force_n, self.dt_s);
        self.outputs = self.model.outputs(&self.state);
        self.step += 1;
        self.steps_integrated += 1;
        self.state.is_finite()
    }

    /// Peak of every hop begun.
    pub fn hop_peaks_n(&self) -> &[f64] {
        self.hops.peaks_n()
    }

    /// t_k of every hop begun.
    pub fn hop_start_s(&self) -> &[f64] {
        self.hops.start_s()
    }

    /// Largest peak over all hops.
    pub fn max_peak_n(&self) -> f64 {
        self.hops.max_n()
    }

    /// Mean F_ac while the person stood before the start (None: no standing).
    pub fn mean_actuator_force_before_start_n(&self) -> Option<f64> {
        self.standing.mean_n()
    }

    pub fn actuator_peak_n(&self) -> f64 {
        self.actuator_peak_n
    }

    /// Smallest F_ac over the steps integrated (0 before the first).
    pub fn actuator_min_n(&self) -> f64 {
        if self.steps_integrated > 0 {
            self.actuator_min_n
        } else {
            0.0
        }
    }

    /// Time average of F_ac over the steps integrated.
    pub fn actuator_mean_n(&self) -> f64 {
        self.actuator_sum_n / self.steps_integrated.max(1) as f64
    }

    /// Steps integrated since the start.
    pub fn steps_integrated(&self) -> u64 {
        self.steps_integrated
    }
}
