//! Everything the device side decides, with time injected: which sample is a
//! decision tick, the stamps and sequence of every sample, command
//! validation, the hold (ZOH), the deadline of every tick, the ramp to zero
//! on loss, the events and the counters. No clock, no IPC, no allocation
//! after [`DeviceCore::new`]: [`crate::DeviceLink`] is the thin shell that
//! adds the clock and iceoryx2.
#![forbid(unsafe_code)]

use crate::counters::reject_index;
pub use crate::counters::{LinkCounters, REJECT_REASONS};
use crate::slew::SlewLimiter;
use crate::watchdog::{Event, Resolution, Tick, WatchConfig, Watchdog};
use protocol::{
    ActuatorCommand, CommandError, CommandLimits, PROTOCOL_VERSION, SensorSample, command_flags,
    validate_command,
};

/// How the device samples and how strict it is with its controller.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinkConfig {
    /// Time between two samples (1 ms at the protocol's 1 kHz).
    pub sample_period_ns: u64,
    /// Samples per ZOH period; the first of each is the decision tick (10).
    pub samples_per_tick: u64,
    /// Consecutive misses after which the controller is lost (3).
    pub lost_after_misses: u32,
    /// Time for the actuator to ramp from the held force to zero once lost.
    pub ramp_ns: u64,
    /// What a command may say (actuator limits, age).
    pub command_limits: CommandLimits,
    /// How fast the force handed to the actuator may grow away from zero
    /// [N/s]; a fall is never limited ([`crate::slew`]). `f64::INFINITY`
    /// turns the limit off.
    pub slew_limit_n_per_s: f64,
}

/// The default growth limit [N/s]: the actuator's whole default range
/// (1500 N) in no less than 30 ms, three decision ticks. docs/safety.md
/// (H-01) and docs/drivers.md give the reasons.
pub const DEFAULT_SLEW_LIMIT_N_PER_S: f64 = 50_000.0;

impl Default for LinkConfig {
    fn default() -> Self {
        Self {
            sample_period_ns: 1_000_000,
            samples_per_tick: 10,
            lost_after_misses: 3,
            ramp_ns: 50_000_000,
            command_limits: CommandLimits::default(),
            slew_limit_n_per_s: DEFAULT_SLEW_LIMIT_N_PER_S,
        }
    }
}

impl LinkConfig {
    /// The hold period, which is also each tick's deadline after t_k.
    pub fn zoh_ns(&self) -> u64 {
        self.sample_period_ns * self.samples_per_tick.max(1)
    }

    pub fn watch(&self) -> WatchConfig {
        WatchConfig {
            zoh_ns: self.zoh_ns(),
            lost_after_misses: self.lost_after_misses,
            ramp_ns: self.ramp_ns,
        }
    }
}

/// What the device measured at one sample; the link adds every stamp. The
/// workspace's one measurement type, which tendond's controller decides on.
pub use measurement::Measurement;

/// Why a valid command was not taken.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Ignored {
    /// It answers a sample no newer than the command already held.
    OutOfOrder,
    /// Its `tick` is not the tick of the sample it answers.
    WrongTick { tick: u64, expected: u64 },
}

/// What the link did with one received command.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum CommandOutcome {
    /// Held from now on; `answered_tick` if it is the answer of the open tick.
    Accepted { answered_tick: bool },
    /// Valid, but about another time: nothing changed.
    Ignored(Ignored),
    /// Invalid for this session or its stamps (other session, unsent
    /// sample, stale, from the future): nothing changed.
    Rejected(CommandError),
    /// Its contents cannot be applied (not finite, outside the actuator
    /// limits, wrong version, unknown status): zero is applied instead.
    Refused(CommandError),
}

/// Whether the command itself is unusable (then zero is applied), rather
/// than merely not meant for this moment.
fn is_refusal(e: &CommandError) -> bool {
    matches!(
        e,
        CommandError::WrongVersion { .. }
            | CommandError::NotFinite { .. }
            | CommandError::ForceOutOfLimits { .. }
            | CommandError::UnknownStatus(_)
    )
}

/// The device's view of its controller.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LinkStatus {
    /// No controller has answered yet: zero is applied.
    WaitingForController,
    /// Commands arrive; the newest is held.
    Active,
    /// Too many misses: the actuator ramps to zero (or is there).
    Lost { at_zero: bool },
}

const EVENT_CAPACITY: usize = 8;

/// A fixed ring of events between two collections by the caller.
#[derive(Debug, Clone)]
struct EventQueue {
    slots: [Option<Event>; EVENT_CAPACITY],
    head: usize,
    len: usize,
}

impl EventQueue {
    fn new() -> Self {
        Self {
            slots: [None; EVENT_CAPACITY],
            head: 0,
            len: 0,
        }
    }

    fn push(&mut self, e: Event) -> bool {
        if self.len == EVENT_CAPACITY {
            return false;
        }
        self.slots[(self.head + self.len) % EVENT_CAPACITY] = Some(e);
        self.len += 1;
        true
    }

    fn pop(&mut self) -> Option<Event> {
        if self.len == 0 {
            return None;
        }
        let e = self.slots[self.head].take();
        self.head = (self.head + 1) % EVENT_CAPACITY;
        self.len -= 1;
        e
    }
}

/// Collects watchdog events into the queue and counts them.
fn record(queue: &mut EventQueue, counters: &mut LinkCounters, e: Event) {
    match e {
        Event::Lost { .. } => counters.controller_lost_events += 1,
        Event::Regained { .. } => counters.controller_resumed_events += 1,
        Event::SlewLimited { .. } => counters.slew_limit_events += 1,
        _ => {}
    }
    if !queue.push(e) {
        counters.events_dropped += 1;
    }
}

/// The device side of one session, with time injected.
#[derive(Debug, Clone)]
pub struct DeviceCore {
    config: LinkConfig,
    session: u64,
    watchdog: Watchdog,
    counters: LinkCounters,
    events: EventQueue,
    /// Samples stamped so far; the next sample's sequence is this + 1.
    stamped: u64,
    newest_sent_seq: u64,
    /// The samples run on the device's own timeline (lockstep): they say so,
    /// and commands are not judged by their age on the wall clock.
    device_timeline: bool,
    /// The growth limit between the watchdog's force and the actuator.
    slew: SlewLimiter,
}

impl DeviceCore {
    /// A session identified by `session` (non-zero, new for every run of the device).
    pub fn new(config: LinkConfig, session: u64) -> Self {
        Self {
            config,
            session: session.max(1),
            watchdog: Watchdog::new(config.watch()),
            counters: LinkCounters::default(),
            events: EventQueue::new(),
            stamped: 0,
            newest_sent_seq: 0,
            device_timeline: false,
            slew: SlewLimiter::new(config.slew_limit_n_per_s),
        }
    }

    /// From now on the samples are on the device's own timeline: each says
    /// so ([`protocol::timeline::DEVICE`]), and a command's age on the wall
    /// clock is not judged (the device waits for it, whatever a host stall
    /// makes of the wall clock).
    pub fn use_device_timeline(&mut self) {
        self.device_timeline = true;
    }

    /// Whether the samples are on the device's own timeline.
    pub fn on_device_timeline(&self) -> bool {
        self.device_timeline
    }

    pub fn config(&self) -> &LinkConfig {
        &self.config
    }

    pub fn session(&self) -> u64 {
        self.session
    }

    pub fn counters(&self) -> &LinkCounters {
        &self.counters
    }

    pub fn counters_mut(&mut self) -> &mut LinkCounters {
        &mut self.counters
    }

    pub fn watchdog(&self) -> &Watchdog {
        &self.watchdog
    }

    /// The sequence number the next sample gets.
    pub fn next_sequence(&self) -> u64 {
        self.stamped + 1
    }

    /// Whether the next sample starts a ZOH tick.
    pub fn next_is_decision_tick(&self) -> bool {
        self.stamped
            .is_multiple_of(self.config.samples_per_tick.max(1))
    }

    /// The tick that the sample `sequence` of this session belongs to.
    pub fn tick_of(&self, sequence: u64) -> u64 {
        sequence.saturating_sub(1) / self.config.samples_per_tick.max(1)
    }

    pub fn status(&self) -> LinkStatus {
        if !self.watchdog.controller_seen() {
            LinkStatus::WaitingForController
        } else if self.watchdog.is_lost() {
            LinkStatus::Lost {
                at_zero: self.watchdog.at_zero(),
            }
        } else {
            LinkStatus::Active
        }
    }

    /// The oldest event not yet collected.
    pub fn next_event(&mut self) -> Option<Event> {
        self.events.pop()
    }

    /// The next sample of `m`, with every protocol field filled in:
    /// `tick_mono_ns` is t_k of its tick, `publish_mono_ns` the publish stamp.
    pub fn stamp(
        &mut self,
        m: &Measurement,
        tick_mono_ns: u64,
        publish_mono_ns: u64,
    ) -> SensorSample {
        let is_tick = self.next_is_decision_tick();
        self.stamped += 1;
        let sequence = self.stamped;
        SensorSample {
            version: PROTOCOL_VERSION,
            is_decision_tick: is_tick as u8,
            timeline: if self.device_timeline {
                protocol::timeline::DEVICE
            } else {
                protocol::timeline::MONOTONIC
            },
            _reserved: [0; 2],
            sequence,
            plant_session: self.session,
            tick: self.tick_of(sequence),
            tick_mono_ns,
            publish_mono_ns,
            ..SensorSample::of_measurement(m)
        }
    }

    /// The sample stamped last was handed to the transport (`published`
    /// says whether it went out). A decision tick opens its deadline from
    /// `intended_ns`; `device_late` marks a tick the device itself published
    /// late (its own stall), whose miss does not count towards a loss.
    pub fn sent(
        &mut self,
        sample: &SensorSample,
        published: bool,
        intended_ns: u64,
        device_late: bool,
    ) {
        if published {
            self.counters.samples_published += 1;
        } else {
            self.counters.publish_failures += 1;
        }
        self.newest_sent_seq = self.stamped;
        if sample.is_decision_tick() {
            self.counters.decision_ticks += 1;
            self.watchdog.open_tick(Tick {
                index: self.tick_of(self.stamped),
                seq: self.stamped,
                intended_ns,
                plant_late: device_late,
            });
        }
    }

    /// Checks and takes one command received at `device_ns` (`wall_ns` on
    /// CLOCK_MONOTONIC, for its age).
    pub fn on_command(
        &mut self,
        cmd: &ActuatorCommand,
        device_ns: u64,
        wall_ns: u64,
    ) -> CommandOutcome {
        self.counters.commands_received += 1;
        let limits = &self.config.command_limits;
        // On the device's own timeline a command is as old as the wait for
        // it, which the device chose: its age is judged as zero.
        let judged_at_ns = if self.device_timeline {
            cmd.publish_mono_ns
        } else {
            wall_ns
        };
        if let Err(e) = validate_command(
            cmd,
            limits,
            self.session,
            self.newest_sent_seq,
            judged_at_ns,
        ) {
            self.counters.commands_rejected += 1;
            self.counters.rejected_by_reason[reject_index(&e)] += 1;
            if is_refusal(&e) {
                self.counters.commands_refused += 1;
                self.watchdog.refuse();
                return CommandOutcome::Refused(e);
            }
            return CommandOutcome::Rejected(e);
        }
        let expected = self.tick_of(cmd.answers_sequence);
        if cmd.tick != expected {
            self.counters.commands_wrong_tick += 1;
            return CommandOutcome::Ignored(Ignored::WrongTick {
                tick: cmd.tick,
                expected,
            });
        }
        let f = cmd.actuator_force_n;
        let c = &mut self.counters;
        c.command_force_min_n = Some(c.command_force_min_n.map_or(f, |m| m.min(f)));
        c.command_force_max_n = Some(c.command_force_max_n.map_or(f, |m| m.max(f)));
        let catch_up_tick = cmd.has_flag(command_flags::CATCH_UP).then_some(cmd.tick);
        let answered_before = self.watchdog.outstanding_answered();
        let (events, counters) = (&mut self.events, &mut self.counters);
        let fresh = self.watchdog.on_command(
            cmd.answers_sequence,
            catch_up_tick,
            f,
            device_ns,
            wall_ns,
            &mut |e| record(events, counters, e),
        );
        if !fresh {
            self.counters.commands_out_of_order += 1;
            return CommandOutcome::Ignored(Ignored::OutOfOrder);
        }
        CommandOutcome::Accepted {
            answered_tick: !answered_before && self.watchdog.outstanding_answered(),
        }
    }

    /// Ends the open tick at `device_ns` (its deadline has come, or a
    /// lockstep device gave up waiting), counting how it ended.
    pub fn resolve(&mut self, device_ns: u64, wall_ns: u64) -> Option<Resolution> {
        let (events, counters) = (&mut self.events, &mut self.counters);
        let r = self
            .watchdog
            .resolve(device_ns, wall_ns, &mut |e| record(events, counters, e))?;
        let c = &mut self.counters;
        match r {
            Resolution::OnTime { .. } => c.ticks_on_time += 1,
            Resolution::Missed(m) => {
                c.misses += 1;
                if m.answered_ns.is_some() {
                    c.late_commands += 1;
                }
            }
            Resolution::BeforeController { .. } => c.ticks_before_controller += 1,
        }
        Some(r)
    }

    /// Resolves the open tick only if its deadline has passed at `device_ns`.
    pub fn resolve_due(&mut self, device_ns: u64, wall_ns: u64) -> Option<Resolution> {
        let due = self
            .watchdog
            .outstanding()?
            .deadline_ns(self.config.zoh_ns());
        if device_ns < due {
            return None;
        }
        self.resolve(device_ns, wall_ns)
    }

    /// F_ac to apply from `device_ns` on: the held command, the ramp to zero
    /// while the controller is lost, zero before any controller; its growth
    /// away from zero limited to `slew_limit_n_per_s`.
    pub fn force_n(&mut self, device_ns: u64, wall_ns: u64) -> f64 {
        let (events, counters) = (&mut self.events, &mut self.counters);
        let target_n = self
            .watchdog
            .applied_force_n(device_ns, wall_ns, &mut |e| record(events, counters, e));
        let was_limited = self.slew.limited();
        let handed_n = self.slew.limit(target_n, device_ns);
        if self.slew.limited() {
            self.counters.slew_limited_samples += 1;
            if !was_limited {
                let e = Event::SlewLimited {
                    commanded_n: target_n,
                    plant_ns: device_ns,
                    wall_ns,
                };
                record(&mut self.events, &mut self.counters, e);
            }
        }
        handed_n
    }
}

#[cfg(test)]
#[path = "core_tests.rs"]
mod tests;
