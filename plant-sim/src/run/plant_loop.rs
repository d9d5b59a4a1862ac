//! The plant loop: the simulated person behind a device link. Every sample
//! period it publishes the person's state through the link, integrates four
//! RK4 steps with the force the link answers (the held command, the ramp to
//! zero, or zero), and classifies every deadline miss the link reports.
//!
//! Realtime pacing sleeps to absolute deadlines and, between them, waits on
//! the command listener so that every command is stamped when it arrives.
//! Lockstep pacing blocks every decision tick until its command is there and
//! applies it at t_k, which is exactly the offline closed loop.
//!
//! Everything is allocated before the first sample; the loop itself only
//! reads and writes preallocated memory, atomics and shared memory.

use super::deadline::{Resolution, WatchConfig};
use super::events::{EventLog, EventSink};
use super::faults::{Fault, FaultPlan, Stall};
use super::latency::{Stage, StageHistograms};
use super::misses::{MissClassifier, MissCounts, MissLog, PendingMiss};
use super::pacing::{self, Pacing, Readiness, now_ns};
use super::plant::PlantCore;
use super::ports::Ports;
use super::summary::LostEpisode;
use crate::simulate::{Condition, Sample};
use device::{CommandOutcome, LinkConfig, LinkCounters, Measurement, TickStamp};
use model::ActuatorParams;
use model::Model;
use model::person::Hop;
use protocol::{
    ActuatorCommand, CommandLimits, ExcitationProfile, IpcOptions, OpenError, PROFILE_HOPS,
    PROTOCOL_VERSION, ProfileHop,
};
use rt::monitor::Stalls;
use rt::signals;
use std::sync::Arc;

pub use device::REJECT_REASONS;

const MS: u64 = 1_000_000;
/// The realtime wait polls for commands until this close to the next sample,
/// then finishes with an absolute clock_nanosleep.
const FINAL_APPROACH_NS: u64 = 100_000;
/// Longest single wait in lockstep, so that a signal is noticed.
const LOCKSTEP_POLL_NS: u64 = 20 * MS;
/// Lockstep wait for a tick's command while the controller is lost.
const LOCKSTEP_WAIT_WHILE_LOST_NS: u64 = 2 * MS;

/// Everything the loop needs to know, checked beforehand.
#[derive(Debug, Clone)]
pub struct LoopPlan {
    pub pacing: Pacing,
    pub instance: String,
    pub ipc: IpcOptions,
    pub condition: Condition,
    pub sample_period_ns: u64,
    pub samples_per_tick: u64,
    pub steps_per_sample: u64,
    pub total_samples: u64,
    pub watch: WatchConfig,
    /// A sample published later than this after its due time is the plant's
    /// own stall; the monitor uses the same threshold.
    pub late_threshold_ns: u64,
    /// Period of the stall monitors' own wake-ups.
    pub monitor_period_ns: u64,
    /// Lockstep: how long a decision tick waits for its command (then a miss).
    pub lockstep_timeout_ns: u64,
    /// How long to wait at start for a controller on the instance; lockstep
    /// fails without one, realtime runs unassisted.
    pub wait_controller_ns: u64,
    /// Publish the person's true coming hops (the oracle source); a device
    /// has no such message, so otherwise nothing is published on it.
    pub oracle_profile: bool,
    /// Realtime pacing re-publishes the excitation profile every this many ticks.
    pub profile_every_ticks: u64,
    pub stall: Option<Stall>,
    pub faults: Vec<Fault>,
    /// What a command may ask for; anything else is refused.
    pub command_limits: CommandLimits,
    /// The device's actuator between the link's force and the plant
    /// (inside the command limits).
    pub actuator: ActuatorParams,
    /// The device's EMG channel.
    pub emg: crate::emg::EmgSettings,
    /// The device link's slew limit [N/s] (`f64::INFINITY`: off).
    pub slew_limit_n_per_s: f64,
    /// The CPU the plant thread is pinned to, if any.
    pub cpu: Option<usize>,
    /// SCHED_FIFO priority of the plant thread, if it runs at one.
    pub fifo_priority: Option<i32>,
    /// Keep every step for `--trace` (preallocated).
    pub record_trace: bool,
}

impl LoopPlan {
    /// The device link's configuration: the same as a driver's at these rates.
    pub fn link_config(&self) -> LinkConfig {
        LinkConfig {
            sample_period_ns: self.sample_period_ns,
            samples_per_tick: self.samples_per_tick,
            lost_after_misses: self.watch.lost_after_misses,
            ramp_ns: self.watch.ramp_ns,
            command_limits: self.command_limits,
            slew_limit_n_per_s: self.slew_limit_n_per_s,
        }
    }
}

/// Why the loop could not start.
#[derive(Debug, thiserror::Error)]
pub enum LoopError {
    #[error(transparent)]
    Open(#[from] OpenError),
    #[error(
        "no controller on instance `{instance}` after {waited_s:.1} s (lockstep needs one: start tendond first)"
    )]
    NoController { instance: String, waited_s: f64 },
    #[error(transparent)]
    Person(#[from] model::person::PersonError),
    #[error(transparent)]
    Actuator(#[from] model::ActuatorError),
    #[error(transparent)]
    Emg(#[from] crate::emg::EmgError),
}

/// The loop's results, handed back to the main thread.
#[derive(Debug)]
pub struct LoopOutput {
    /// What the device link counted.
    pub link: LinkCounters,
    /// The link's misses, by the plant's classification.
    pub miss_counts: MissCounts,
    /// Ticks still open when a signal stopped the run.
    pub ticks_unresolved: u64,
    pub stages: StageHistograms,
    pub episodes: Vec<LostEpisode>,
    pub hop_peaks_n: Vec<f64>,
    pub hop_start_s: Vec<f64>,
    pub mean_actuator_force_before_start_n: Option<f64>,
    pub hops_with_host_stall_misses: Vec<usize>,
    pub actuator_peak_n: f64,
    pub actuator_mean_n: f64,
    pub plant_time_s: f64,
    pub trace: Vec<Sample>,
    pub plant_session: u64,
    pub stop_reason: String,
    pub faults_injected: u64,
    pub controller_seen: bool,
    /// Who the last refused command publisher was, and why.
    pub command_publisher_refused: Option<String>,
    pub misses: Vec<MissLog>,
    pub warnings: Vec<String>,
}

/// The command that answered the outstanding tick.
#[derive(Debug, Clone, Copy)]
struct Answer {
    receipt_ns: u64,
    publish_ns: u64,
}

struct Plant<'a> {
    plan: &'a LoopPlan,
    lockstep: bool,
    core: PlantCore<'a>,
    ports: Ports,
    command_fd: i32,
    sink: EventSink,
    stages: StageHistograms,
    faults: FaultPlan,
    misses: MissClassifier,
    trace: Vec<Sample>,
    ticks_unresolved: u64,
    answer: Option<Answer>,
    stall_done: bool,
    t0_ns: u64,
    /// Why the plant is to blame for the outstanding tick, if it is.
    tick_cause: Option<&'static str>,
}

/// Runs the plant on the calling thread until the duration has passed or a
/// signal arrived.
pub fn run(
    plan: &LoopPlan,
    model: &Model,
    stalls: Stalls,
    log: Arc<EventLog>,
) -> Result<LoopOutput, LoopError> {
    let mut warnings = Vec::new();
    if let Some(cpu) = plan.cpu
        && let Err(e) = pacing::pin_to_cpu(cpu)
    {
        warnings.push(format!("plant: not pinned to cpu {cpu}: {e}"));
    }
    if let Err(e) = pacing::set_timer_slack_ns(1) {
        warnings.push(format!("plant: timer slack not set: {e}"));
    }
    let ports = Ports::open(&plan.instance, &plan.ipc, plan.link_config())?;
    let trace_capacity = if plan.record_trace {
        (plan.total_samples * plan.steps_per_sample) as usize
    } else {
        0
    };
    let mut plant = Plant {
        plan,
        lockstep: plan.pacing == Pacing::Lockstep,
        core: PlantCore::new(model, plan.condition, plan.steps_per_sample)?
            .with_actuator(
                &plan.actuator,
                plan.command_limits.actuator_min_n,
                plan.command_limits.actuator_max_n,
            )?
            .with_emg(&plan.emg)?,
        command_fd: ports.link.command_fd(),
        ports,
        sink: EventSink::new(log),
        stages: StageHistograms::default(),
        faults: FaultPlan::new(plan.faults.clone()),
        misses: MissClassifier::new(stalls, plan.monitor_period_ns, plan.condition.hops),
        trace: Vec::with_capacity(trace_capacity),
        ticks_unresolved: 0,
        answer: None,
        stall_done: false,
        t0_ns: 0,
        tick_cause: None,
    };
    plant.prepare(&mut warnings)?;
    let stop_reason = plant.run_loop();
    plant.finish();
    Ok(plant.output(stop_reason, warnings))
}

impl Plant<'_> {
    /// Waits for a controller, then takes the real-time privileges of realtime pacing.
    fn prepare(&self, warnings: &mut Vec<String>) -> Result<(), LoopError> {
        let plan = self.plan;
        if !self.wait_for_controller() {
            if self.lockstep {
                return Err(LoopError::NoController {
                    instance: plan.instance.clone(),
                    waited_s: plan.wait_controller_ns as f64 / 1e9,
                });
            }
            warnings.push(format!(
                "no controller on instance `{}` after {:.1} s: running unassisted until one answers",
                plan.instance,
                plan.wait_controller_ns as f64 / 1e9
            ));
        }
        if !self.lockstep {
            if let Some(priority) = plan.fifo_priority
                && let Err(e) = pacing::set_fifo(priority)
            {
                warnings.push(format!("plant: SCHED_FIFO {priority} refused: {e}"));
            }
            if let Err(e) = pacing::lock_memory() {
                warnings.push(format!("plant: memory not locked: {e}"));
            }
        }
        Ok(())
    }

    fn output(mut self, stop_reason: String, warnings: Vec<String>) -> LoopOutput {
        let link = &self.ports.link;
        let hops_with_host_stall_misses = self
            .misses
            .hop_host_stall
            .iter()
            .enumerate()
            .filter_map(|(i, s)| s.then_some(i))
            .collect();
        LoopOutput {
            link: *link.counters(),
            miss_counts: self.misses.counts,
            ticks_unresolved: self.ticks_unresolved,
            stages: std::mem::take(&mut self.stages),
            episodes: std::mem::take(&mut self.sink.episodes),
            hop_peaks_n: self.core.hop_peaks_n().to_vec(),
            hop_start_s: self.core.hop_start_s().to_vec(),
            mean_actuator_force_before_start_n: self.core.mean_actuator_force_before_start_n(),
            hops_with_host_stall_misses,
            actuator_peak_n: self.core.actuator_peak_n(),
            actuator_mean_n: self.core.actuator_mean_n(),
            plant_time_s: self.core.time_s(),
            trace: std::mem::take(&mut self.trace),
            plant_session: link.core().session(),
            stop_reason,
            faults_injected: self.faults.injected(),
            controller_seen: link.core().watchdog().controller_seen(),
            command_publisher_refused: link.last_refusal().map(ToString::to_string),
            misses: std::mem::take(&mut self.misses.log),
            warnings,
        }
    }

    fn wait_for_controller(&self) -> bool {
        let give_up = now_ns() + self.plan.wait_controller_ns;
        loop {
            if self.ports.link.controller_present() {
                return true;
            }
            if signals::stop_requested() || now_ns() >= give_up {
                return false;
            }
            pacing::sleep_until_ns(now_ns() + 5 * MS);
        }
    }

    /// Hands the link's new events to the log and the episodes.
    fn pump_events(&mut self) {
        while let Some(e) = self.ports.link.next_event() {
            self.sink.on(e);
        }
    }

    /// F_ac at `plant_ns`, as the link answers it.
    fn force_at(&mut self, plant_ns: u64) -> f64 {
        let f = self.ports.link.force_at(plant_ns);
        self.pump_events();
        f
    }

    fn run_loop(&mut self) -> String {
        let plan = self.plan;
        let period = plan.sample_period_ns;
        // Realtime starts 2 ms from now so that the first sample is on time.
        self.t0_ns = now_ns() + if self.lockstep { 0 } else { 2 * MS };
        if self.lockstep {
            // The plant's time stands still while it waits for each answer:
            // nothing tendond or the link decides may read the wall clock.
            self.ports.link.core_mut().use_device_timeline();
        }
        self.sink.start_ns = self.t0_ns;
        self.publish_profile();
        if !self.lockstep {
            pacing::sleep_until_ns(self.t0_ns);
        }
        for n in 0..plan.total_samples {
            let intended = self.t0_ns + n * period;
            if let Some(name) = signals::stop_signal_name() {
                return name.to_owned();
            }
            self.maybe_stall();
            let wall = now_ns();
            self.drain(if self.lockstep { Some(intended) } else { None });
            let is_tick = n.is_multiple_of(plan.samples_per_tick);
            if is_tick {
                // Realtime: t_k + ZOH of the previous tick is now.
                self.resolve_outstanding(intended, wall);
            }
            let mut force = self.force_at(intended);
            self.publish_sample(n, intended, force);
            if is_tick && self.lockstep {
                self.wait_for_answer(intended);
                self.resolve_outstanding(intended, now_ns());
                force = self.force_at(intended);
            }
            let trace = &mut self.trace;
            let finite = self.core.advance(force, |s| {
                if trace.len() < trace.capacity() {
                    trace.push(*s);
                }
            });
            if !finite {
                return "plant-not-finite".to_owned();
            }
            self.misses.classify_due(false);
            if !self.lockstep {
                self.wait_until(intended + period);
            }
        }
        // The last tick's deadline is the end of the run.
        let end = self.t0_ns + plan.total_samples * period;
        if !self.lockstep && self.ports.link.core().watchdog().outstanding().is_some() {
            self.drain(None);
            self.resolve_outstanding(end, now_ns());
        }
        "duration".to_owned()
    }

    /// After the loop: settle the open tick and classify every miss.
    fn finish(&mut self) {
        let watchdog = self.ports.link.core().watchdog();
        if watchdog.outstanding().is_some() {
            if watchdog.outstanding_answered() {
                let now = now_ns();
                self.resolve_outstanding(now, now);
            } else {
                self.ticks_unresolved += 1;
            }
        }
        // Give the monitor the time to look past the last window.
        if let Some(needed) = self.misses.needs_watch_until_ns() {
            let give_up = now_ns() + 50 * MS;
            while self.misses.watched_until_ns() < needed && now_ns() < give_up {
                pacing::sleep_until_ns(now_ns() + MS);
            }
        }
        self.misses.classify_due(true);
    }

    fn maybe_stall(&mut self) {
        let Some(stall) = self.plan.stall else { return };
        if self.stall_done || self.core.time_s() < stall.at_s {
            return;
        }
        self.stall_done = true;
        let start = now_ns();
        pacing::sleep_until_ns(start + stall.duration_ms * MS);
        self.misses.injected_stall_ns = Some((start, now_ns()));
    }

    fn publish_profile(&mut self) {
        if !self.plan.oracle_profile {
            return;
        }
        let c = &self.plan.condition;
        let mut coming = [Hop::default(); PROFILE_HOPS];
        let hop_now = self.core.hop_of(self.core.time_s());
        let hops = self.core.coming_hops(&mut coming);
        let mut profile = ExcitationProfile {
            version: PROTOCOL_VERSION,
            hop_count: hops.len() as u32,
            // New with every plant session and every hop, so a controller
            // that saw an earlier plant or hop takes this one.
            generation: self
                .ports
                .link
                .core()
                .session()
                .wrapping_add(hop_now.map_or(0, |k| k as u64 + 1)),
            publish_mono_ns: now_ns(),
            amplitude: c.amplitude,
            period_s: c.period_s,
            start_plant_time_s: c.variation.start_s,
            excitation_belief_scale: 0.0,
            ..ExcitationProfile::default()
        };
        for (slot, hop) in profile.hops.iter_mut().zip(hops) {
            *slot = ProfileHop {
                start_plant_time_s: hop.start_s,
                amplitude: hop.amplitude,
                period_s: hop.period_s,
            };
        }
        if self.ports.profile.publish(profile).is_err() {
            self.ports.link.core_mut().counters_mut().publish_failures += 1;
        }
    }

    /// What the simulated device measures: the person's state and the force applied.
    fn measurement(&mut self, force_n: f64) -> Measurement {
        let out = self.core.outputs();
        let state = *self.core.state();
        Measurement {
            time_s: self.core.time_s(),
            tendon_force_n: out.tendon_force_n,
            mtu_length_m: state.mtu_length_m,
            mtu_velocity_mps: state.mtu_velocity_mps,
            activation: state.activation,
            excitation: self.core.measure(),
            applied_actuator_force_n: self.core.applied_force_n(force_n),
        }
    }

    fn publish_sample(&mut self, n: u64, intended: u64, force: f64) {
        let spt = self.plan.samples_per_tick;
        let tick = n / spt;
        let is_tick = self.ports.link.core().next_is_decision_tick();
        if is_tick && (self.lockstep || tick.is_multiple_of(self.plan.profile_every_ticks.max(1))) {
            self.publish_profile();
        }
        let m = self.measurement(force);
        let fault = self.faults.take(self.ports.link.core().next_sequence());
        let late = now_ns().saturating_sub(intended);
        let tick_cause = if fault.is_some() {
            Some("fault-injected")
        } else if !self.lockstep && late > self.plan.late_threshold_ns {
            Some("published-late")
        } else {
            None
        };
        let stamp = if self.lockstep {
            TickStamp::Publish
        } else {
            TickStamp::DueAt(self.t0_ns + tick * spt * self.plan.sample_period_ns)
        };
        let _ = self
            .ports
            .link
            .publish_with(&m, intended, stamp, tick_cause.is_some(), |s| {
                if let Some(kind) = fault {
                    kind.apply(s);
                }
            });
        if !self.lockstep {
            self.stages.record(Stage::SamplePublish, late);
        }
        if is_tick {
            self.answer = None;
            self.tick_cause = tick_cause;
        }
    }

    /// Takes the newest command, if one arrived. `stamp` is the plant time
    /// of receipt in lockstep; realtime uses the wall clock.
    fn drain(&mut self, stamp: Option<u64>) {
        let wall = now_ns();
        let taken = self.ports.link.take_commands(stamp.unwrap_or(wall));
        self.pump_events();
        if let Some((
            cmd,
            CommandOutcome::Accepted {
                answered_tick: true,
            },
        )) = taken
        {
            self.on_answer(&cmd, wall);
        }
    }

    /// The link took `cmd` as the answer of the open tick: the loop's stages.
    fn on_answer(&mut self, cmd: &ActuatorCommand, wall: u64) {
        self.answer = Some(Answer {
            receipt_ns: wall,
            publish_ns: cmd.publish_mono_ns,
        });
        let s = &mut self.stages;
        s.record(
            Stage::SensorToController,
            cmd.received_mono_ns
                .saturating_sub(cmd.sample_publish_mono_ns),
        );
        s.record(
            Stage::ControlUpdate,
            cmd.publish_mono_ns.saturating_sub(cmd.received_mono_ns),
        );
        s.record(
            Stage::CommandToPlant,
            wall.saturating_sub(cmd.publish_mono_ns),
        );
    }

    fn resolve_outstanding(&mut self, plant_ns: u64, wall: u64) {
        let Some(resolution) = self.ports.link.resolve(plant_ns) else {
            return;
        };
        self.pump_events();
        let due = self.ports.link.tick_due_ns();
        match resolution {
            Resolution::OnTime { .. } => {
                let receipt = self.answer.map_or(wall, |a| a.receipt_ns);
                self.stages
                    .record(Stage::EndToEnd, receipt.saturating_sub(due));
            }
            Resolution::Missed(miss) => {
                self.stages
                    .record(Stage::EndToEnd, wall.saturating_sub(due));
                let zoh_ns = self.ports.link.core().config().zoh_ns();
                let deadline = due + zoh_ns;
                // Published in time but taken late: the plant's side of the hop.
                let published_in_time =
                    !self.lockstep && self.answer.is_some_and(|a| a.publish_ns <= deadline);
                let tick_s = miss.tick.index as f64 * zoh_ns as f64 / 1e9;
                self.misses.push(PendingMiss {
                    hop: self.core.hop_of(tick_s).unwrap_or(usize::MAX),
                    from_ns: due.saturating_sub(self.plan.monitor_period_ns),
                    to_ns: wall.max(deadline),
                    tick: miss.tick.index,
                    plant_cause: self
                        .tick_cause
                        .or(published_in_time.then_some("received-late")),
                    answered_late: miss.answered_ns.is_some(),
                });
            }
            Resolution::BeforeController { .. } => {}
        }
    }

    /// Lockstep: blocks until the outstanding tick has its command, a signal,
    /// or the lockstep timeout.
    fn wait_for_answer(&mut self, plant_ns: u64) {
        // A lost controller is not waited for at every tick: the run goes on
        // unassisted and picks the controller up when it answers again.
        let timeout = if self.ports.link.core().watchdog().is_lost() {
            LOCKSTEP_WAIT_WHILE_LOST_NS.min(self.plan.lockstep_timeout_ns)
        } else {
            self.plan.lockstep_timeout_ns
        };
        let give_up = now_ns() + timeout;
        loop {
            self.drain(Some(plant_ns));
            if self.ports.link.core().watchdog().outstanding_answered() || signals::stop_requested()
            {
                return;
            }
            let now = now_ns();
            if now >= give_up {
                return;
            }
            let until = give_up.min(now + LOCKSTEP_POLL_NS);
            pacing::wait_readable_until(self.command_fd, until);
        }
    }

    /// Realtime: takes commands as they arrive until `target`, then sleeps to
    /// it exactly.
    fn wait_until(&mut self, target: u64) {
        loop {
            if signals::stop_requested() {
                return;
            }
            let now = now_ns();
            if now + FINAL_APPROACH_NS >= target {
                break;
            }
            if pacing::wait_readable_until(self.command_fd, target - FINAL_APPROACH_NS)
                == Readiness::Readable
            {
                self.drain(None);
            }
        }
        pacing::sleep_until_ns(target);
    }
}
