//! The plant loop: every sample period publish the plant's state, integrate
//! four RK4 steps with the newest command held, and keep the deadline of every
//! decision tick.
//!
//! Realtime pacing sleeps to absolute deadlines and, between them, waits on
//! the command listener so that every command is stamped when it arrives.
//! Lockstep pacing blocks every decision tick until its command is there and
//! applies it at t_k, which is exactly the offline closed loop.
//!
//! Everything is allocated before the first sample; the loop itself only
//! reads and writes preallocated memory, atomics and shared memory.

use super::deadline::{Event, Resolution, Tick, WatchConfig, Watchdog};
use super::events::EventLog;
use super::faults::{Fault, FaultPlan, Stall};
use super::latency::{Stage, StageHistograms};
use super::pacing::{self, Pacing, Readiness, now_ns};
use super::plant::PlantCore;
use super::ports::Ports;
use super::summary::LostEpisode;
use crate::simulate::{Condition, Sample};
use model::Model;
use protocol::{
    ActuatorCommand, CommandError, CommandLimits, ExcitationProfile, IpcOptions, OpenError,
    PROTOCOL_VERSION, SensorSample, validate_command,
};
use rt::monitor::Stalls;
use rt::signals;
use std::collections::VecDeque;
use std::sync::Arc;

const MS: u64 = 1_000_000;
/// The realtime wait polls for commands until this close to the next sample,
/// then finishes with an absolute clock_nanosleep.
const FINAL_APPROACH_NS: u64 = 100_000;
/// Longest single wait in lockstep, so that a signal is noticed.
const LOCKSTEP_POLL_NS: u64 = 20 * MS;
/// Lockstep wait for a tick's command while the controller is lost.
const LOCKSTEP_WAIT_WHILE_LOST_NS: u64 = 2 * MS;
const PENDING_CAPACITY: usize = 256;
const EPISODE_CAPACITY: usize = 64;
/// Misses kept one by one in the summary: the first this many of any class,
/// and as many again of those that are not host stalls (on this VM host
/// stalls alone would fill the log within seconds and hide the service's).
pub const MISS_LOG_CAPACITY: usize = 64;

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
    pub monitor_period_ns: u64,
    pub lockstep_timeout_ns: u64,
    pub wait_controller_ns: u64,
    /// Realtime pacing re-publishes the excitation profile every this many ticks.
    pub profile_every_ticks: u64,
    pub stall: Option<Stall>,
    pub faults: Vec<Fault>,
    pub command_limits: CommandLimits,
    pub cpu: Option<usize>,
    pub fifo_priority: Option<i32>,
    pub record_trace: bool,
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
}

/// What the loop counted.
#[derive(Debug, Clone, Default)]
pub struct Counters {
    pub samples_published: u64,
    pub publish_failures: u64,
    pub decision_ticks: u64,
    pub ticks_on_time: u64,
    pub ticks_before_controller: u64,
    pub ticks_unresolved: u64,
    pub misses: u64,
    pub misses_service: u64,
    pub misses_host_stall: u64,
    pub misses_plant: u64,
    pub late_commands: u64,
    pub commands_received: u64,
    pub commands_rejected: u64,
    pub rejected_by_reason: [u64; REJECT_REASONS.len()],
    pub commands_out_of_order: u64,
    pub receive_errors: u64,
    pub command_force_min_n: Option<f64>,
    pub command_force_max_n: Option<f64>,
    pub controller_lost_events: u64,
}

/// Labels of [`CommandError`] variants, in the order of [`reject_index`].
pub const REJECT_REASONS: [&str; 8] = [
    "wrong-version",
    "not-finite",
    "force-out-of-limits",
    "unknown-status",
    "other-session",
    "answers-unsent-sample",
    "stale",
    "from-the-future",
];

fn reject_index(e: &CommandError) -> usize {
    match e {
        CommandError::WrongVersion { .. } => 0,
        CommandError::NotFinite { .. } => 1,
        CommandError::ForceOutOfLimits { .. } => 2,
        CommandError::UnknownStatus(_) => 3,
        CommandError::OtherSession { .. } => 4,
        CommandError::AnswersUnsentSample { .. } => 5,
        CommandError::Stale { .. } => 6,
        CommandError::FromTheFuture { .. } => 7,
    }
}

/// The loop's results, handed back to the main thread.
#[derive(Debug)]
pub struct LoopOutput {
    pub counters: Counters,
    pub stages: StageHistograms,
    pub episodes: Vec<LostEpisode>,
    pub hop_peaks_n: Vec<f64>,
    pub hops_with_host_stall_misses: Vec<usize>,
    pub actuator_peak_n: f64,
    pub actuator_mean_n: f64,
    pub plant_time_s: f64,
    pub trace: Vec<Sample>,
    pub plant_session: u64,
    pub stop_reason: String,
    pub faults_injected: u64,
    pub controller_seen: bool,
    pub misses: Vec<MissLog>,
    pub warnings: Vec<String>,
}

/// A miss waiting for the monitor to have looked at its window.
#[derive(Debug, Clone, Copy)]
struct PendingMiss {
    tick: u64,
    hop: usize,
    from_ns: u64,
    to_ns: u64,
    /// Why the plant itself is to blame, if it is.
    plant_cause: Option<&'static str>,
    answered_late: bool,
}

/// Whether the summary logs a miss of `class` after `logged` others.
fn keeps_miss(logged: usize, class: &str) -> bool {
    logged < MISS_LOG_CAPACITY || (class != "host_stall" && logged < 2 * MISS_LOG_CAPACITY)
}

/// One classified miss, for the summary (see [`MISS_LOG_CAPACITY`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MissLog {
    pub tick: u64,
    /// "service", "host_stall" or "plant".
    pub class: &'static str,
    /// "no-answer", "answered-late", "host-stall", "fault-injected",
    /// "published-late", "received-late", "injected-stall".
    pub cause: &'static str,
}

/// The command that answered the outstanding tick.
#[derive(Debug, Clone, Copy)]
struct Answer {
    receipt_ns: u64,
    publish_ns: u64,
}

/// Turns watchdog events into episodes and live log lines.
struct EventSink {
    log: Arc<EventLog>,
    start_ns: u64,
    episodes: Vec<LostEpisode>,
    lost_events: u64,
}

impl EventSink {
    fn on(&mut self, e: Event) {
        self.log.push(&e, self.start_ns);
        let ms = |a: u64, b: u64| a.saturating_sub(b) as f64 / 1e6;
        match e {
            Event::Lost {
                first_missed,
                force_n,
                plant_ns,
                wall_ns,
            } => {
                self.lost_events += 1;
                if self.episodes.len() < self.episodes.capacity() {
                    self.episodes.push(LostEpisode {
                        first_missed_tick: first_missed.index,
                        first_missed_tick_mono_ns: first_missed.intended_ns,
                        detected_mono_ns: wall_ns,
                        detected_after_first_missed_ms: ms(plant_ns, first_missed.intended_ns),
                        force_at_loss_n: force_n,
                        zero_mono_ns: None,
                        zero_after_first_missed_ms: None,
                        regained_mono_ns: None,
                        regained_after_first_missed_ms: None,
                    });
                }
            }
            Event::ReachedZero { plant_ns, wall_ns } => {
                if let Some(ep) = self.episodes.last_mut()
                    && ep.zero_mono_ns.is_none()
                {
                    ep.zero_mono_ns = Some(wall_ns);
                    ep.zero_after_first_missed_ms =
                        Some(ms(plant_ns, ep.first_missed_tick_mono_ns));
                }
            }
            Event::Regained {
                plant_ns, wall_ns, ..
            } => {
                if let Some(ep) = self.episodes.last_mut()
                    && ep.regained_mono_ns.is_none()
                {
                    ep.regained_mono_ns = Some(wall_ns);
                    ep.regained_after_first_missed_ms =
                        Some(ms(plant_ns, ep.first_missed_tick_mono_ns));
                }
            }
            Event::FirstCommand { .. } => {}
        }
    }
}

struct Plant<'a> {
    plan: &'a LoopPlan,
    lockstep: bool,
    core: PlantCore<'a>,
    ports: Ports,
    command_fd: i32,
    watchdog: Watchdog,
    sink: EventSink,
    stages: StageHistograms,
    c: Counters,
    faults: FaultPlan,
    pending: VecDeque<PendingMiss>,
    stall_log: Stalls,
    hop_host_stall: Vec<bool>,
    trace: Vec<Sample>,
    session: u64,
    newest_sent_seq: u64,
    /// When the outstanding tick was due on the wall clock (realtime: t_k;
    /// lockstep: its publish stamp).
    tick_due_ns: u64,
    answer: Option<Answer>,
    stall_done: bool,
    injected_stall_ns: Option<(u64, u64)>,
    t0_ns: u64,
    /// Why the plant is to blame for the outstanding tick, if it is.
    tick_cause: Option<&'static str>,
    miss_log: Vec<MissLog>,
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
    let ports = Ports::open(&plan.instance, &plan.ipc)?;
    let command_fd = ports.command_fd();
    let trace_capacity = if plan.record_trace {
        (plan.total_samples * plan.steps_per_sample) as usize
    } else {
        0
    };
    let session = now_ns().max(1);
    let mut plant = Plant {
        plan,
        lockstep: plan.pacing == Pacing::Lockstep,
        core: PlantCore::new(model, plan.condition, plan.steps_per_sample),
        ports,
        command_fd,
        watchdog: Watchdog::new(plan.watch),
        sink: EventSink {
            log,
            start_ns: 0,
            episodes: Vec::with_capacity(EPISODE_CAPACITY),
            lost_events: 0,
        },
        stages: StageHistograms::default(),
        c: Counters::default(),
        faults: FaultPlan::new(plan.faults.clone()),
        pending: VecDeque::with_capacity(PENDING_CAPACITY),
        stall_log: stalls,
        hop_host_stall: vec![false; plan.condition.hops],
        trace: Vec::with_capacity(trace_capacity),
        session,
        newest_sent_seq: 0,
        tick_due_ns: 0,
        answer: None,
        stall_done: false,
        injected_stall_ns: None,
        t0_ns: 0,
        tick_cause: None,
        miss_log: Vec::with_capacity(2 * MISS_LOG_CAPACITY),
    };

    if !plant.wait_for_controller() {
        if plant.lockstep {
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
    if !plant.lockstep {
        if let Some(priority) = plan.fifo_priority
            && let Err(e) = pacing::set_fifo(priority)
        {
            warnings.push(format!("plant: SCHED_FIFO {priority} refused: {e}"));
        }
        if let Err(e) = pacing::lock_memory() {
            warnings.push(format!("plant: memory not locked: {e}"));
        }
    }
    let stop_reason = plant.run_loop();
    plant.finish();
    let hops_with_host_stall_misses = plant
        .hop_host_stall
        .iter()
        .enumerate()
        .filter_map(|(i, s)| s.then_some(i))
        .collect();
    plant.c.controller_lost_events = plant.sink.lost_events;
    Ok(LoopOutput {
        counters: std::mem::take(&mut plant.c),
        stages: std::mem::take(&mut plant.stages),
        episodes: std::mem::take(&mut plant.sink.episodes),
        hop_peaks_n: plant.core.hop_peaks_n().to_vec(),
        hops_with_host_stall_misses,
        actuator_peak_n: plant.core.actuator_peak_n(),
        actuator_mean_n: plant.core.actuator_mean_n(),
        plant_time_s: plant.core.time_s(),
        trace: std::mem::take(&mut plant.trace),
        plant_session: plant.session,
        stop_reason,
        faults_injected: plant.faults.injected(),
        controller_seen: plant.watchdog.controller_seen(),
        misses: std::mem::take(&mut plant.miss_log),
        warnings,
    })
}

impl Plant<'_> {
    fn wait_for_controller(&self) -> bool {
        let give_up = now_ns() + self.plan.wait_controller_ns;
        loop {
            if self.ports.controller_present() {
                return true;
            }
            if signals::stop_requested() || now_ns() >= give_up {
                return false;
            }
            pacing::sleep_until_ns(now_ns() + 5 * MS);
        }
    }

    fn run_loop(&mut self) -> String {
        let plan = self.plan;
        let period = plan.sample_period_ns;
        let spt = plan.samples_per_tick;
        // Realtime starts 2 ms from now so that the first sample is on time.
        self.t0_ns = now_ns() + if self.lockstep { 0 } else { 2 * MS };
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
            let is_tick = n.is_multiple_of(spt);
            if is_tick {
                // Realtime: t_k + ZOH of the previous tick is now.
                self.resolve_outstanding(intended, wall);
            }
            let mut force = self
                .watchdog
                .applied_force_n(intended, wall, &mut |e| self.sink.on(e));
            self.publish_sample(n, intended, is_tick, force);
            if is_tick && self.lockstep {
                self.wait_for_answer(intended);
                self.resolve_outstanding(intended, now_ns());
                force = self
                    .watchdog
                    .applied_force_n(intended, now_ns(), &mut |e| self.sink.on(e));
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
            self.classify_due(false);
            if !self.lockstep {
                self.wait_until(intended + period);
            }
        }
        // The last tick's deadline is the end of the run.
        let end = self.t0_ns + plan.total_samples * period;
        if !self.lockstep && self.watchdog.outstanding().is_some() {
            self.drain(None);
            self.resolve_outstanding(end, now_ns());
        }
        "duration".to_owned()
    }

    /// After the loop: settle the open tick and classify every miss.
    fn finish(&mut self) {
        if self.watchdog.outstanding().is_some() {
            if self.watchdog.outstanding_answered() {
                let now = now_ns();
                self.resolve_outstanding(now, now);
            } else {
                self.c.ticks_unresolved += 1;
            }
        }
        // Give the monitor the time to look past the last window.
        let needed = self
            .pending
            .back()
            .map(|m| m.to_ns + self.plan.monitor_period_ns);
        if let Some(needed) = needed {
            let give_up = now_ns() + 50 * MS;
            while self.stall_log.watched_until_ns() < needed && now_ns() < give_up {
                pacing::sleep_until_ns(now_ns() + MS);
            }
        }
        self.classify_due(true);
    }

    fn maybe_stall(&mut self) {
        let Some(stall) = self.plan.stall else { return };
        if self.stall_done || self.core.time_s() < stall.at_s {
            return;
        }
        self.stall_done = true;
        let start = now_ns();
        pacing::sleep_until_ns(start + stall.duration_ms * MS);
        self.injected_stall_ns = Some((start, now_ns()));
    }

    fn publish_profile(&mut self) {
        let c = &self.plan.condition;
        let profile = ExcitationProfile {
            version: PROTOCOL_VERSION,
            _reserved: 0,
            // Newer with every plant session, so a controller that saw an
            // earlier plant takes this one's profile.
            generation: self.session,
            publish_mono_ns: now_ns(),
            amplitude: c.amplitude,
            period_s: c.period_s,
            start_plant_time_s: 0.0,
            belief_scale: 0.0,
        };
        if self.ports.profile.publish(profile).is_err() {
            self.c.publish_failures += 1;
        }
    }

    fn publish_sample(&mut self, n: u64, intended: u64, is_tick: bool, force: f64) {
        let spt = self.plan.samples_per_tick;
        let tick = n / spt;
        if is_tick && (self.lockstep || tick.is_multiple_of(self.plan.profile_every_ticks.max(1))) {
            self.publish_profile();
        }
        let out = self.core.outputs();
        let state = *self.core.state();
        let mut sample = SensorSample {
            version: PROTOCOL_VERSION,
            is_decision_tick: is_tick as u8,
            _reserved: [0; 3],
            sequence: n + 1,
            plant_session: self.session,
            tick,
            tick_mono_ns: 0,
            publish_mono_ns: 0,
            plant_time_s: self.core.time_s(),
            tendon_force_n: out.tendon_force_n,
            mtu_length_m: state.mtu_length_m,
            mtu_velocity_mps: state.mtu_velocity_mps,
            activation: state.activation,
            excitation: self.core.excitation(),
            applied_actuator_force_n: force,
        };
        let fault = self.faults.take(sample.sequence);
        let published_ns = now_ns();
        sample.publish_mono_ns = published_ns;
        sample.tick_mono_ns = if self.lockstep {
            published_ns
        } else {
            self.t0_ns + tick * spt * self.plan.sample_period_ns
        };
        if let Some(kind) = fault {
            kind.apply(&mut sample);
        }
        match self.ports.sensor.publish(sample) {
            Ok(_) => self.c.samples_published += 1,
            Err(_) => self.c.publish_failures += 1,
        }
        self.newest_sent_seq = n + 1;
        let late = published_ns.saturating_sub(intended);
        if !self.lockstep {
            self.stages.record(Stage::SamplePublish, late);
        }
        if is_tick {
            self.c.decision_ticks += 1;
            self.answer = None;
            self.tick_due_ns = if self.lockstep {
                published_ns
            } else {
                intended
            };
            self.tick_cause = if fault.is_some() {
                Some("fault-injected")
            } else if !self.lockstep && late > self.plan.late_threshold_ns {
                Some("published-late")
            } else {
                None
            };
            self.watchdog.open_tick(Tick {
                index: tick,
                seq: n + 1,
                intended_ns: intended,
                plant_late: self.tick_cause.is_some(),
            });
        }
    }

    /// Takes the newest command, if one arrived. `stamp` is the plant time
    /// of receipt in lockstep; realtime uses the wall clock.
    fn drain(&mut self, stamp: Option<u64>) {
        let _ = self.ports.command.drain_wakeups();
        match self.ports.command.take_newest() {
            Ok(Some(command)) => self.on_command(&command, stamp),
            Ok(None) => {}
            Err(_) => self.c.receive_errors += 1,
        }
    }

    fn on_command(&mut self, cmd: &ActuatorCommand, stamp: Option<u64>) {
        let wall = now_ns();
        self.c.commands_received += 1;
        if let Err(e) = validate_command(
            cmd,
            &self.plan.command_limits,
            self.session,
            self.newest_sent_seq,
            wall,
        ) {
            self.c.commands_rejected += 1;
            self.c.rejected_by_reason[reject_index(&e)] += 1;
            return;
        }
        let f = cmd.actuator_force_n;
        self.c.command_force_min_n = Some(self.c.command_force_min_n.map_or(f, |m| m.min(f)));
        self.c.command_force_max_n = Some(self.c.command_force_max_n.map_or(f, |m| m.max(f)));
        let catch_up_tick =
            (cmd.flags & protocol::command_flags::CATCH_UP != 0).then_some(cmd.tick);
        let answered_before = self.watchdog.outstanding_answered();
        let fresh = self.watchdog.on_command(
            cmd.answers_sequence,
            catch_up_tick,
            f,
            stamp.unwrap_or(wall),
            wall,
            &mut |e| self.sink.on(e),
        );
        if !fresh {
            self.c.commands_out_of_order += 1;
            return;
        }
        // The watchdog decides which command answers the open tick.
        if !answered_before && self.watchdog.outstanding_answered() {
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
    }

    fn resolve_outstanding(&mut self, plant_ns: u64, wall: u64) {
        let Some(resolution) = self
            .watchdog
            .resolve(plant_ns, wall, &mut |e| self.sink.on(e))
        else {
            return;
        };
        let due = self.tick_due_ns;
        match resolution {
            Resolution::OnTime { .. } => {
                self.c.ticks_on_time += 1;
                let receipt = self.answer.map_or(wall, |a| a.receipt_ns);
                self.stages
                    .record(Stage::EndToEnd, receipt.saturating_sub(due));
            }
            Resolution::Missed(miss) => {
                self.c.misses += 1;
                self.stages
                    .record(Stage::EndToEnd, wall.saturating_sub(due));
                if miss.answered_ns.is_some() {
                    self.c.late_commands += 1;
                }
                let deadline = due + self.plan.watch.zoh_ns;
                // Published in time but taken late: the plant's side of the hop.
                let published_in_time =
                    !self.lockstep && self.answer.is_some_and(|a| a.publish_ns <= deadline);
                let tick_s = miss.tick.index as f64 * self.plan.watch.zoh_ns as f64 / 1e9;
                let pending = PendingMiss {
                    hop: self.core.hop_of(tick_s),
                    from_ns: due.saturating_sub(self.plan.monitor_period_ns),
                    to_ns: wall.max(deadline),
                    tick: miss.tick.index,
                    plant_cause: self
                        .tick_cause
                        .or(published_in_time.then_some("received-late")),
                    answered_late: miss.answered_ns.is_some(),
                };
                if self.pending.len() == self.pending.capacity()
                    && let Some(oldest) = self.pending.pop_front()
                {
                    self.classify(oldest);
                }
                self.pending.push_back(pending);
            }
            Resolution::BeforeController { .. } => self.c.ticks_before_controller += 1,
        }
    }

    fn classify(&mut self, m: PendingMiss) {
        let injected = self
            .injected_stall_ns
            .is_some_and(|(a, b)| a <= m.to_ns && b >= m.from_ns);
        let (class, cause) = if self.stall_log.overlaps(m.from_ns, m.to_ns) {
            self.c.misses_host_stall += 1;
            if let Some(h) = self.hop_host_stall.get_mut(m.hop) {
                *h = true;
            }
            ("host_stall", "host-stall")
        } else if let Some(cause) = m.plant_cause.or(injected.then_some("injected-stall")) {
            self.c.misses_plant += 1;
            ("plant", cause)
        } else {
            self.c.misses_service += 1;
            let cause = if m.answered_late {
                "answered-late"
            } else {
                "no-answer"
            };
            ("service", cause)
        };
        if keeps_miss(self.miss_log.len(), class) {
            self.miss_log.push(MissLog {
                tick: m.tick,
                class,
                cause,
            });
        }
    }

    /// Classifies the misses whose windows the monitor has looked past.
    fn classify_due(&mut self, all: bool) {
        if self.pending.is_empty() {
            return;
        }
        let watched = self.stall_log.watched_until_ns();
        while let Some(front) = self.pending.front().copied() {
            if !all && watched < front.to_ns + self.plan.monitor_period_ns {
                break;
            }
            self.pending.pop_front();
            self.classify(front);
        }
    }

    /// Lockstep: blocks until the outstanding tick has its command, a signal,
    /// or the lockstep timeout.
    fn wait_for_answer(&mut self, plant_ns: u64) {
        // A lost controller is not waited for at every tick: the run goes on
        // unassisted and picks the controller up when it answers again.
        let timeout = if self.watchdog.is_lost() {
            LOCKSTEP_WAIT_WHILE_LOST_NS.min(self.plan.lockstep_timeout_ns)
        } else {
            self.plan.lockstep_timeout_ns
        };
        let give_up = now_ns() + timeout;
        loop {
            self.drain(Some(plant_ns));
            if self.watchdog.outstanding_answered() || signals::stop_requested() {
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_miss_log_keeps_room_for_the_misses_host_stalls_do_not_explain() {
        let mut log = Vec::new();
        // A run whose host stalls alone would fill the log, with a service
        // miss and a plant miss late in it.
        for i in 0..500 {
            let class = match i {
                300 => "service",
                400 => "plant",
                _ => "host_stall",
            };
            if keeps_miss(log.len(), class) {
                log.push((i, class));
            }
        }
        assert_eq!(log.len(), MISS_LOG_CAPACITY + 2);
        assert!(log.contains(&(300, "service")) && log.contains(&(400, "plant")));
        // Past twice the capacity nothing more is kept, whatever its class.
        assert!(!keeps_miss(2 * MISS_LOG_CAPACITY, "service"));
    }
}
