//! The control thread: wait (ppoll on the sensor and profile listeners, with
//! the sensor deadline and the hand-off interval as its timeout) → read every
//! pending sample in order → validate → observe → update → write, on every
//! decision tick. Nothing in the loop allocates, locks, or
//! logs; counts go out through atomics and histograms through a channel of
//! preallocated sets.

use std::sync::Arc;
use std::sync::mpsc::{Receiver, SyncSender};
use std::time::Duration;

use control::{Command, Controller, ExcitationSource, Measurement, Mode};
use iceoryx2::prelude::*;
use model::HalfSine;
use model::person::Hop;
use plant_watch::{PlantWatch, Silence};
use protocol::{
    ActuatorCommand, ExcitationProfile, IpcOptions, LatestPublisher, LatestSubscriber,
    PROFILE_HOPS, PROTOCOL_VERSION, PlantLink, SampleLimits, SensorSample, ServiceNames,
    command_flags, create_node, open_latest_publisher, open_latest_subscriber,
    open_queue_subscriber, validate_profile,
};
use rt::clock::monotonic_ns;

use crate::histograms::{Stage, StageHistograms};
use crate::prediction_score::MeasuredPredictionScore;
use crate::record::{CycleRecord, Recorder, reject_code};
use crate::status::SharedCounters;
use crate::telemetry::{Beliefs, TelemetryTap};
use rt::{RtReport, signals};

#[cfg(test)]
mod no_allocation;
#[cfg(test)]
mod wakeups;
#[cfg(test)]
pub use no_allocation::counted_allocations;
mod plant_watch;
pub mod recycling;
mod wait;

use wait::{Waiter, Wakeup};

/// What the loop itself needs, decided before it starts: names, pinning,
/// deadlines, taps. The controller, which owns the control limits, the
/// excitation belief and the oracle's hops, is handed over beside it.
pub struct LoopSettings {
    pub names: ServiceNames,
    pub ipc: IpcOptions,
    pub thread: rt::ThreadSetup,
    pub sensor_deadline: Duration,
    pub handoff_period: Duration,
    pub sample_limits: SampleLimits,
    pub record_capacity: Option<usize>,
    /// Stop after this long (monotonic ns from the loop's start).
    pub run_for_ns: Option<u64>,
    /// Where every answered cycle goes for the telemetry stream.
    pub telemetry: Option<TelemetryTap>,
    /// Live changes of the settings (`tendond set`), swapped in at a decision tick.
    pub live: Option<crate::live_params::LoopEnd>,
}

/// The histogram hand-off: full sets go out, emptied ones come back.
pub struct HistogramChannel {
    pub full: SyncSender<Box<StageHistograms>>,
    pub empty: Receiver<Box<StageHistograms>>,
}

/// What the thread hands back when it ends.
pub struct LoopOutcome {
    pub recorder: Option<Recorder>,
    /// The set being recorded at the end (not yet handed off).
    pub last: Option<Box<StageHistograms>>,
    pub error: Option<String>,
}

/// The force actually published: inside the actuator limits and never NaN.
#[inline]
pub fn final_clamp(force_n: f64, min_n: f64, max_n: f64) -> (f64, bool) {
    // control::bounded, not f64::clamp: the limits are checked before they
    // get here, but a clamp that can panic has no place on this thread.
    let safe = control::bounded(0.0, min_n, max_n);
    if !force_n.is_finite() {
        return (safe, true);
    }
    let clamped = control::bounded(force_n, min_n, max_n);
    (clamped, clamped != force_n)
}

/// The expected excitation handed to the controller for a received profile:
/// the controller applies its own (1 + d), so a profile's excitation belief scale is
/// divided by it.
pub fn expected_from_profile(p: &ExcitationProfile, excitation_belief: f64) -> HalfSine {
    let amplitude = if p.excitation_belief_scale > 0.0 {
        p.amplitude * p.excitation_belief_scale / (1.0 + excitation_belief)
    } else {
        p.amplitude
    };
    HalfSine::new(amplitude, p.period_s)
}

/// The limits the controller was built with: the one owner of them.
fn actuator_limits(controller: &Controller) -> (f64, f64) {
    let l = &controller.config().limits;
    (l.actuator_min_n, l.actuator_max_n)
}

/// The ZOH period, each tick's deadline, from the controller's configuration.
fn zoh_ns(controller: &Controller) -> u64 {
    (controller.config().limits.zoh_s * 1e9).round() as u64
}

/// A rejected sample's stand-in: `Controller::update` answers with its
/// fallback (shifted plan, else zero) and never runs a solver on it.
const REJECTED: Measurement = Measurement::REJECTED;

/// The sample as the controller sees it; an oracle profile's hops are on
/// the plant's clock, so no offset.
fn observation_of(sample: &SensorSample) -> Measurement {
    sample.measurement()
}

/// Room to score every prediction whose horizon is still open.
fn prediction_score_for(controller: &Controller) -> MeasuredPredictionScore {
    let limits = &controller.config().limits;
    let open = (limits.horizon_max_s / limits.zoh_s).ceil().max(0.0) as usize + 1;
    MeasuredPredictionScore::new(open, controller.excitation_prediction().excitation.len())
}

/// The true coming hops of an oracle profile, on the plant's clock.
fn oracle_hops_of(p: &ExcitationProfile, out: &mut [Hop; PROFILE_HOPS]) -> usize {
    for (slot, h) in out.iter_mut().zip(p.hops()) {
        *slot = Hop {
            start_s: h.start_plant_time_s,
            amplitude: h.amplitude,
            period_s: h.period_s,
        };
    }
    p.hops().len()
}

/// Consecutive wake-ups with nothing to do before the loop brakes (never spin under FIFO).
const EMPTY_WAKEUPS_BEFORE_BRAKE: u32 = 64;
const BRAKE_NS: u64 = 1_000_000;
/// After this long without a sensor notification the loop reads the
/// subscriber itself (a lost wake-up). Half a 10 ms ZOH period: a decision
/// sample whose wake-up was lost is still answered within its period, and
/// at the plant's 1 kHz the recheck never fires.
pub(crate) const SENSOR_RECHECK: Duration = Duration::from_millis(5);

struct Ports {
    sensor: LatestSubscriber<SensorSample>,
    profile: LatestSubscriber<ExcitationProfile>,
    command: LatestPublisher<ActuatorCommand>,
    _node: Node<ipc::Service>,
}

fn open_ports(names: &ServiceNames, ipc: &IpcOptions) -> Result<Ports, protocol::OpenError> {
    let node = create_node("tendond", ipc)?;
    // Leftovers of a crashed predecessor or peer (node creation does this too).
    protocol::cleanup_dead_nodes(&node);
    Ok(Ports {
        sensor: open_queue_subscriber(&node, &names.sensor)?,
        profile: open_latest_subscriber(&node, &names.profile)?,
        command: open_latest_publisher(&node, &names.command)?,
        _node: node,
    })
}

/// State of the loop between cycles.
struct Cycle<'a> {
    settings: LoopSettings,
    controller: Controller,
    counters: &'a SharedCounters,
    hist: Box<StageHistograms>,
    recorder: Option<Recorder>,
    plant: PlantWatch,
    /// The generation of the oracle profile applied last.
    profile_generation: Option<u64>,
    score: MeasuredPredictionScore,
    /// The controller was reset since the last recorded cycle.
    reset_pending: bool,
}

impl<'a> Cycle<'a> {
    fn new(
        s: LoopSettings,
        controller: Controller,
        counters: &'a SharedCounters,
        hist: Box<StageHistograms>,
    ) -> Self {
        let record_capacity = s.record_capacity;
        let score = prediction_score_for(&controller);
        Cycle {
            settings: s,
            controller,
            counters,
            hist,
            recorder: record_capacity.map(Recorder::with_capacity),
            plant: PlantWatch::default(),
            profile_generation: None,
            score,
            reset_pending: false,
        }
    }

    /// One whole cycle: wait → read → validate → update → write → record,
    /// or whichever of those the wake-up calls for. Allocates nothing.
    fn turn(&mut self, ports: &Ports, waiter: &mut Waiter, channel: &HistogramChannel) -> Turn {
        SharedCounters::bump(&self.counters.loop_turns);
        let wakeup = match waiter.wait() {
            Ok(w) => w,
            Err(_) => {
                SharedCounters::bump(&self.counters.wait_errors);
                Wakeup::default()
            }
        };
        let woke = monotonic_ns();
        if self.plant.state() != PlantLink::Connected {
            // No tick to wait for: a change holds from the next plant's first one.
            self.apply_live_change(None);
        }
        let mut worked = false;
        // A timer's wake-up looks at the subscriber too: its sample's
        // notification may have been lost (see `wait`).
        if wakeup.sensor || wakeup.recheck || wakeup.missed_deadline {
            let took = self.on_sensor(ports, woke);
            if took && !wakeup.sensor {
                SharedCounters::bump(&self.counters.unnotified_samples);
                waiter.sample_read(woke);
            }
            // A recheck is the timer's work, not an empty wake-up to brake.
            worked |= took || wakeup.recheck;
        }
        // A sample taken in this wake-up outranks a deadline reported with it.
        if wakeup.missed_deadline && !worked {
            self.on_sensor_deadline(woke);
            worked = true;
        }
        if wakeup.profile {
            self.on_profile(ports);
            worked = true;
        }
        if wakeup.interval {
            self.hand_off(channel);
            worked = true;
        }
        Turn {
            at_ns: woke,
            worked,
        }
    }

    /// Shows the plant's state in the status.
    fn publish_plant_state(&self) {
        self.counters.plant_state.store(
            self.plant.state() as u8,
            std::sync::atomic::Ordering::Relaxed,
        );
    }

    /// A live change waiting, swapped in now: `tick` is the decision tick
    /// whose update is the first with it. Moves pointers only; the new
    /// controller brings its own limits and belief.
    fn apply_live_change(&mut self, tick: Option<u64>) {
        if let Some(live) = self.settings.live.as_mut() {
            live.apply(&mut self.controller, tick);
        }
    }

    /// `Controller::reset`, noted for the record so a replay resets too.
    fn reset_controller(&mut self) {
        self.controller.reset();
        self.reset_pending = true;
    }

    /// The plant is gone or new: forget plans, the oracle's hops and the
    /// profile generation (a new plant's first profile is applied whatever
    /// its number).
    fn forget_plant(&mut self) {
        self.reset_controller();
        self.controller.set_oracle_hops(&[]);
        self.profile_generation = None;
        self.score.forget_predictions();
    }

    fn on_sensor_deadline(&mut self, woke_ns: u64) {
        let deadline_ns = self.settings.sensor_deadline.as_nanos() as u64;
        let c = self.counters;
        match self.plant.silence(woke_ns, deadline_ns) {
            Silence::NoPlant => {}
            Silence::Grace => SharedCounters::bump(&c.deadline_graces),
            Silence::StillLost => SharedCounters::bump(&c.sensor_timeouts),
            Silence::Lost { forget } => {
                SharedCounters::bump(&c.sensor_timeouts);
                SharedCounters::bump(&c.plant_lost_events);
                self.publish_plant_state();
                if forget {
                    self.forget_plant();
                }
            }
        }
    }

    fn on_profile(&mut self, ports: &Ports) {
        let _ = ports.profile.drain_wakeups();
        self.take_profile(ports);
    }

    /// Applies the newest profile, if one arrived. A shared-memory read, no
    /// system call: cheap enough to do before every decision tick too.
    fn take_profile(&mut self, ports: &Ports) {
        let Ok(Some(p)) = ports.profile.take_newest() else {
            return;
        };
        match validate_profile(&p, self.profile_generation) {
            // Only the oracle source takes what the plant says of the person;
            // the others keep to their configuration and the samples.
            Ok(()) if self.controller.config().excitation_source == ExcitationSource::Oracle => {
                let belief = self.controller.config().excitation_belief;
                self.controller
                    .set_expected_excitation(expected_from_profile(&p, belief));
                let mut hops = [Hop::default(); PROFILE_HOPS];
                let count = oracle_hops_of(&p, &mut hops);
                self.controller.set_oracle_hops(&hops[..count]);
                self.profile_generation = Some(p.generation);
                SharedCounters::bump(&self.counters.profiles_applied);
            }
            // The same profile again is the normal periodic republication.
            Ok(()) => {}
            Err(protocol::ProfileError::Unchanged { .. }) => {}
            Err(_) => SharedCounters::bump(&self.counters.profiles_rejected),
        }
    }

    /// Reads every pending sample in order, oldest first, so that every
    /// sample feeds the controller whatever the wake-ups did; returns
    /// whether there was one. At most a queue's depth per wake-up, so a
    /// flood cannot hold the thread from its other work.
    fn on_sensor(&mut self, ports: &Ports, woke_ns: u64) -> bool {
        let _ = ports.sensor.drain_wakeups();
        // Held back one read: the newest of the wake-up is the one answered
        // on CLOCK_MONOTONIC's timeline.
        let mut held: Option<(SensorSample, u64)> = None;
        for _ in 0..protocol::SENSOR_BUFFER {
            let sample = match ports.sensor.take_next() {
                Ok(Some(s)) => s,
                Ok(None) => break,
                Err(_) => {
                    SharedCounters::bump(&self.counters.receive_errors);
                    break;
                }
            };
            // A sample published after this wake-up (the wake-up was an
            // earlier sample's, and this thread was preempted before the
            // read) is received when it is read: measured from the wake-up,
            // its age would be negative and a fresh sample rejected as from
            // the future.
            let received_ns = if sample.publish_mono_ns > woke_ns {
                monotonic_ns()
            } else {
                woke_ns
            };
            if let Some((older, at)) = held.replace((sample, received_ns)) {
                self.on_sample(ports, &older, at, false);
            }
        }
        let Some((newest, at)) = held else {
            return false;
        };
        self.on_sample(ports, &newest, at, true);
        true
    }

    /// One sample, in its order: liveness, validation, session counting,
    /// the controller's observation, and the answer if this sample is the
    /// one to answer. On the device's own timeline every decision sample is
    /// answered where it stands, so the commands depend on the samples
    /// alone; on CLOCK_MONOTONIC's only the `newest` of a wake-up is (a
    /// decision sample, or a later sample of an unanswered tick), as fresh
    /// as the wake-up allows. Only the answered sample's age is judged.
    fn on_sample(&mut self, ports: &Ports, sample: &SensorSample, received_ns: u64, newest: bool) {
        let sample = *sample;
        let c = self.counters;
        SharedCounters::bump(&c.samples_received);
        let arrival = self.plant.arrive(&sample, received_ns);
        if arrival.forget {
            self.forget_plant();
        }
        self.publish_plant_state();
        let answers = sample.on_device_timeline() || newest;
        let judged_at_ns = if answers {
            received_ns
        } else {
            sample.publish_mono_ns
        };
        let verdict = self
            .plant
            .accept(&sample, &self.settings.sample_limits, judged_at_ns);
        match verdict {
            Ok(accepted) => {
                if accepted.new_session {
                    self.reset_controller();
                }
                if accepted.counts_as_session {
                    SharedCounters::bump(&c.plant_sessions);
                }
            }
            Err(e) => {
                SharedCounters::bump(&c.rejected_samples);
                c.last_reject
                    .store(reject_code(&e), std::sync::atomic::Ordering::Relaxed);
            }
        }
        if verdict.is_ok() {
            // Every sample feeds the predictor, the activation and the mass
            // estimate, and scores the predictions that cover its time.
            let observation = observation_of(&sample);
            self.controller.observe(&observation);
            self.score
                .measured(observation.time_s, observation.excitation);
        }
        if !answers {
            return;
        }
        // A queue that overflowed (a host stall longer than the queue) may
        // have lost a tick's decision sample: answer the tick with the
        // newest sample of it rather than leave it unanswered.
        let catch_up = newest && verdict.is_ok() && self.plant.catches_up(&sample);
        if !sample.is_decision_tick() && !catch_up {
            return;
        }
        if catch_up {
            SharedCounters::bump(&c.catch_up_answers);
        }
        // The plant publishes a tick's profile before its sample. A late
        // wake-up can bring both at once, and this one was taken first: the
        // profile still holds for the sample that follows it.
        self.take_profile(ports);
        let rejected = verdict.err().map(|e| reject_code(&e));
        self.answer(ports, &sample, rejected, catch_up, received_ns);
    }

    /// Runs the controller for one decision-tick sample and publishes its command.
    fn answer(
        &mut self,
        ports: &Ports,
        sample: &SensorSample,
        rejected: Option<u8>,
        catch_up: bool,
        received_ns: u64,
    ) {
        let c = self.counters;
        SharedCounters::bump(&c.cycles);
        self.hist.record(
            Stage::Wakeup,
            received_ns.saturating_sub(sample.publish_mono_ns),
        );
        let (command, update_ns) = self.run_controller(sample, rejected);
        let (min_n, max_n) = actuator_limits(&self.controller);
        let (force_n, clamped) = final_clamp(command.actuator_force_n, min_n, max_n);
        let mut flags = 0;
        if command.triggered {
            flags |= command_flags::TRIGGERED;
        }
        if rejected.is_some() {
            flags |= command_flags::SAMPLE_REJECTED;
        }
        if clamped {
            flags |= command_flags::CLAMPED;
        }
        if catch_up {
            flags |= command_flags::CATCH_UP;
        }
        let mut out = ActuatorCommand {
            version: PROTOCOL_VERSION,
            status: service::wire_mode::status_byte(command.mode),
            flags,
            answers_sequence: sample.sequence,
            plant_session: sample.plant_session,
            tick: sample.tick,
            sample_publish_mono_ns: sample.publish_mono_ns,
            received_mono_ns: received_ns,
            actuator_force_n: force_n,
            predicted_peak_n: finite_or_zero(command.predicted_peak_n),
            predicted_peak_after_s: finite_or_zero(command.predicted_peak_after_s),
            solve_time_ns: update_ns,
            horizon_steps: command.horizon_steps,
            interior_point_iterations: command.interior_point_iterations,
            ..ActuatorCommand::default()
        };
        out.publish_mono_ns = monotonic_ns();
        match ports.command.publish(out) {
            Ok(_) => SharedCounters::bump(&c.commands_published),
            Err(_) => SharedCounters::bump(&c.publish_errors),
        }
        c.last_mode.store(
            service::wire_mode::status_byte(command.mode),
            std::sync::atomic::Ordering::Relaxed,
        );
        let missed = self.record_command_latency(sample, out.publish_mono_ns);
        self.plant.answered(sample);
        let expected = self.controller.expected_excitation();
        let cycle = CycleRecord {
            wake_mono_ns: received_ns,
            sample: *sample,
            rejected: rejected.unwrap_or(0),
            reset_before: std::mem::take(&mut self.reset_pending),
            expected_amplitude: expected.amplitude,
            expected_period_s: expected.period_s,
            expected_start_s: 0.0,
            controller_force_n: command.actuator_force_n,
            command: out,
        };
        if let Some(r) = self.recorder.as_mut() {
            r.push(&cycle);
        }
        self.tap_telemetry(&cycle, missed);
    }

    /// The controller's update on the sample (a rejected one is shown to it as
    /// [`REJECTED`]), with its counters and the update's time; returns the
    /// command and that time.
    fn run_controller(&mut self, sample: &SensorSample, rejected: Option<u8>) -> (Command, u64) {
        let c = self.counters;
        let observation = match rejected {
            None => observation_of(sample),
            Some(_) => REJECTED,
        };
        self.apply_live_change(Some(sample.tick));
        let before = self.controller.counters().solver_failures;
        let t0 = monotonic_ns();
        let command: Command = self.controller.update(&observation);
        let t1 = monotonic_ns();
        if rejected.is_none() {
            self.score
                .predicted(self.controller.excitation_prediction());
        }
        c.set_person_estimates(self.controller.mass_estimate_kg(), self.score.rmse());
        let update_ns = t1.saturating_sub(t0);
        self.hist.record(Stage::Update, update_ns);
        if self.controller.counters().solver_failures > before {
            SharedCounters::bump(&c.solver_failures);
        }
        if matches!(
            command.mode,
            Mode::FallbackShiftedPlan | Mode::FallbackPd | Mode::FallbackZero
        ) {
            SharedCounters::bump(&c.fallbacks);
        }
        (command, update_ns)
    }

    /// The sample-to-command and tick-to-command times of a command published
    /// at `published_ns`; returns whether it missed the ZOH deadline.
    fn record_command_latency(&mut self, sample: &SensorSample, published_ns: u64) -> bool {
        self.hist.record(
            Stage::SampleToCommand,
            published_ns.saturating_sub(sample.publish_mono_ns),
        );
        let tick_ns = sample.tick_due_mono_ns();
        let since_tick = published_ns.saturating_sub(tick_ns);
        self.hist.record(Stage::TickToCommand, since_tick);
        let missed = since_tick > zoh_ns(&self.controller);
        if missed {
            SharedCounters::bump(&self.counters.deadline_misses);
        }
        missed
    }

    /// The cycle and what the controller now believes, onto the telemetry ring.
    fn tap_telemetry(&mut self, cycle: &CycleRecord, missed: bool) {
        let Some(tap) = self.settings.telemetry.as_mut() else {
            return;
        };
        let controller = &self.controller;
        let beliefs = Beliefs {
            threshold_n: controller.config().limits.threshold_n,
            mass_estimate_kg: controller.mass_estimate_kg(),
            excitation_prediction_rmse: self.score.rmse(),
            prediction: controller.excitation_prediction(),
        };
        tap.push(cycle, &beliefs, self.counters, missed);
    }

    /// Hands the current histograms off and continues in an emptied set, if one is back.
    fn hand_off(&mut self, ch: &HistogramChannel) {
        if let Ok(empty) = ch.empty.try_recv() {
            let full = std::mem::replace(&mut self.hist, empty);
            // Capacity equals the pool, so this never fails while the reader lives.
            let _ = ch.full.try_send(full);
        }
    }

    /// The last word: zero assistance (clamped into the limits), answering the last sample.
    fn publish_zero(&mut self, ports: &Ports) {
        let (min_n, max_n) = actuator_limits(&self.controller);
        let (force_n, _) = final_clamp(0.0, min_n, max_n);
        let last = self.plant.final_answer();
        let out = ActuatorCommand {
            version: PROTOCOL_VERSION,
            status: service::wire_mode::status_byte(Mode::FallbackZero),
            flags: command_flags::SHUTDOWN,
            answers_sequence: last.sequence,
            plant_session: last.plant_session,
            tick: last.tick,
            sample_publish_mono_ns: last.publish_mono_ns,
            actuator_force_n: force_n,
            publish_mono_ns: monotonic_ns(),
            ..ActuatorCommand::default()
        };
        if ports.command.publish(out).is_ok() {
            SharedCounters::bump(&self.counters.commands_published);
        }
    }
}

fn finite_or_zero(v: f64) -> f64 {
    if v.is_finite() { v } else { 0.0 }
}

/// The real-time part of the thread's setup, in order; nothing here fails.
fn prepare_thread(s: &LoopSettings) -> RtReport {
    let _ = rt::block_process_signals();
    s.thread.apply_to_current_thread()
}

/// Runs the control thread with `controller` to its end. `ready` gets the
/// real-time report once the ports are open (or the reason they are not).
pub fn run(
    settings: LoopSettings,
    controller: Controller,
    counters: Arc<SharedCounters>,
    first: Box<StageHistograms>,
    channel: HistogramChannel,
    ready: SyncSender<Result<RtReport, String>>,
) -> LoopOutcome {
    let report = prepare_thread(&settings);
    recycling::enable_on_this_thread();
    let ports = match open_ports(&settings.names, &settings.ipc) {
        Ok(p) => p,
        Err(e) => {
            let msg = e.to_string();
            let _ = ready.send(Err(msg.clone()));
            return LoopOutcome {
                recorder: None,
                last: Some(first),
                error: Some(msg),
            };
        }
    };
    let mut waiter = Waiter::new(
        ports.sensor.listener(),
        ports.profile.listener(),
        settings.sensor_deadline,
        settings.handoff_period,
        SENSOR_RECHECK,
    );
    let run_for_ns = settings.run_for_ns;
    let mut cycle = Cycle::new(settings, controller, &counters, first);
    let _ = ready.send(Ok(report));

    let started = monotonic_ns();
    let mut brake = Brake::default();
    let freeze_after_ns = test_hook_freeze_after_ns();
    loop {
        let woke = cycle.turn(&ports, &mut waiter, &channel);
        if freeze_after_ns.is_some_and(|d| woke.at_ns.saturating_sub(started) >= d) {
            freeze_until_stopped();
        }
        brake.after(cycle.counters, woke.worked);
        if signals::stop_requested()
            || run_for_ns.is_some_and(|d| woke.at_ns.saturating_sub(started) >= d)
        {
            break;
        }
    }
    cycle.publish_zero(&ports);
    #[cfg(not(test))]
    recycling::disable_on_this_thread(&recycling::GLOBAL);
    LoopOutcome {
        recorder: cycle.recorder.take(),
        last: Some(cycle.hist),
        error: None,
    }
}

/// Environment variable of the test hook that hangs the control loop (it
/// stops turning, as if stuck in a solver) this many seconds after it
/// started: how the watchdog test shows that a hung loop stops the pings.
pub const ENV_FREEZE_LOOP_AFTER_S: &str = "TENDOND_TEST_FREEZE_LOOP_AFTER_S";

fn test_hook_freeze_after_ns() -> Option<u64> {
    let s: f64 = std::env::var(ENV_FREEZE_LOOP_AFTER_S)
        .ok()?
        .trim()
        .parse()
        .ok()?;
    (s.is_finite() && s >= 0.0).then_some((s * 1e9) as u64)
}

/// The hung loop of the test hook: no turns, no commands; a stop request
/// still ends it so the test can stop the daemon.
fn freeze_until_stopped() {
    while !signals::stop_requested() {
        rt::sleep_ns(10_000_000);
    }
}

/// What one turn of the loop did.
#[derive(Debug, Clone, Copy)]
struct Turn {
    at_ns: u64,
    worked: bool,
}

/// A wake-up with nothing to consume would wake again at once: brake rather
/// than spin (a spinning FIFO thread gets throttled for ~50 ms).
#[derive(Default)]
struct Brake {
    empty_wakeups: u32,
}

impl Brake {
    fn after(&mut self, counters: &SharedCounters, worked: bool) {
        self.empty_wakeups = if worked { 0 } else { self.empty_wakeups + 1 };
        if self.empty_wakeups >= EMPTY_WAKEUPS_BEFORE_BRAKE {
            SharedCounters::bump(&counters.anti_spin_sleeps);
            rt::sleep_ns(BRAKE_NS);
            self.empty_wakeups = 0;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_final_clamp_bounds_and_guards_nan() {
        assert_eq!(final_clamp(500.0, 0.0, 1500.0), (500.0, false));
        assert_eq!(final_clamp(2000.0, 0.0, 1500.0), (1500.0, true));
        assert_eq!(final_clamp(-3.0, 0.0, 1500.0), (0.0, true));
        assert_eq!(final_clamp(f64::NAN, 0.0, 1500.0), (0.0, true));
        assert_eq!(final_clamp(f64::INFINITY, 0.0, 1500.0), (0.0, true));
        // Zero assistance when zero is outside the limits is the nearest limit.
        assert_eq!(final_clamp(f64::NAN, 10.0, 1500.0), (10.0, true));
        // Limits in the wrong order or not numbers give a finite force and
        // no panic.
        assert!(final_clamp(500.0, 1500.0, 0.0).0.is_finite());
        assert!(final_clamp(500.0, f64::NAN, f64::NAN).0.is_finite());
    }

    #[test]
    fn a_profile_belief_replaces_the_configured_one() {
        let p = ExcitationProfile {
            amplitude: 0.8,
            period_s: 0.5,
            excitation_belief_scale: 1.1,
            ..ExcitationProfile::default()
        };
        let h = expected_from_profile(&p, 0.0);
        assert!((h.amplitude - 0.88).abs() < 1e-12);
        let h = expected_from_profile(&p, 0.1);
        assert!((h.amplitude - 0.8).abs() < 1e-12);
        let p = ExcitationProfile {
            excitation_belief_scale: 0.0,
            ..p
        };
        assert_eq!(expected_from_profile(&p, 0.2).amplitude, 0.8);
    }

    #[test]
    fn a_rejected_observation_never_reaches_a_solver() {
        let mut c = Controller::new(
            control::ControllerKind::Nmpc,
            &control::ControllerConfig::default(),
            &model::Params::default(),
            HalfSine::new(1.0, 0.4),
        )
        .unwrap();
        let cmd = c.update(&REJECTED);
        assert_eq!(cmd.mode, Mode::FallbackZero);
        assert_eq!(cmd.actuator_force_n, 0.0);
        assert_eq!(c.counters().rejected_observations, 1);
        assert_eq!(c.counters().solver_failures, 0);
    }
}
