//! The iceoryx2 shell around [`DeviceCore`]: it publishes the samples on
//! `{instance}/tendon/sensor`, takes commands from `{instance}/tendon/command`
//! and reads CLOCK_MONOTONIC. Ports of `ipc::Service` cannot move between
//! threads: open the link on the thread that drives the device.

use crate::core::{CommandOutcome, DeviceCore, LinkConfig, LinkCounters, LinkStatus, Measurement};
use crate::gate::{PublisherGate, Refusal, Verdict};
use crate::watchdog::{Event, Resolution};
use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::publish_subscribe;
use protocol::ipc::open_data_service;
use protocol::{
    ActuatorCommand, IpcOptions, LatestPublisher, LatestSubscriber, OpenError, PublishError,
    PublisherPolicy, SensorSample, ServiceNames, create_node, open_latest_publisher,
    open_latest_subscriber,
};
use rt::clock::monotonic_ns;

/// Where t_k of a decision tick comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TickStamp {
    /// The tick was due at this CLOCK_MONOTONIC time (a paced device).
    DueAt(u64),
    /// The publish stamp of its decision sample (a lockstep device).
    Publish,
}

/// A device's end of the protocol for one instance.
pub struct DeviceLink {
    core: DeviceCore,
    sensor: LatestPublisher<SensorSample>,
    command: LatestSubscriber<ActuatorCommand>,
    command_service: publish_subscribe::PortFactory<ipc::Service, ActuatorCommand, ()>,
    sensor_service: publish_subscribe::PortFactory<ipc::Service, SensorSample, ()>,
    /// t_k of the open tick on the device timeline.
    tick_due_ns: u64,
    gate: PublisherGate,
    last_refusal: Option<Refusal>,
    /// The command that answered the open (or last) decision tick.
    answer: Option<ActuatorCommand>,
    /// A command was refused since the open tick began: zero is applied.
    refused_since_tick: bool,
    node: Node<ipc::Service>,
}

impl DeviceLink {
    /// Opens the link of `instance` as node `node_name`, once `config`
    /// passes [`LinkConfig::check`]. The session is the
    /// opening time, so a controller sees a restarted device as new.
    /// Commands are taken only from a publisher that
    /// [`PublisherPolicy::controller`] admits (tendond of this uid); see
    /// [`Self::set_command_policy`].
    pub fn open(
        node_name: &str,
        instance: &str,
        ipc: &IpcOptions,
        config: LinkConfig,
    ) -> Result<Self, OpenError> {
        // The rule every binding applies, before anything is opened.
        config
            .check()
            .map_err(|e| OpenError::LinkConfig(e.to_string()))?;
        let names = ServiceNames::new(instance)?;
        let policy =
            PublisherPolicy::controller().map_err(|e| OpenError::Identity(e.to_string()))?;
        let node = create_node(node_name, ipc)?;
        Ok(Self {
            core: DeviceCore::new(config, monotonic_ns()),
            sensor: open_latest_publisher(&node, &names.sensor)?,
            command: open_latest_subscriber(&node, &names.command)?,
            command_service: open_data_service(&node, &names.command)?,
            sensor_service: open_data_service(&node, &names.sensor)?,
            tick_due_ns: 0,
            gate: PublisherGate::new(Some(policy)),
            last_refusal: None,
            answer: None,
            refused_since_tick: false,
            node,
        })
    }

    /// Who may publish commands; `None` takes every publisher's commands
    /// (the behaviour before publishers were identified). Publishers seen
    /// so far are judged again.
    pub fn set_command_policy(&mut self, policy: Option<PublisherPolicy>) {
        self.gate = PublisherGate::new(policy);
    }

    /// Why the last refused command publisher was refused (who it was).
    pub fn last_refusal(&self) -> Option<&Refusal> {
        self.last_refusal.as_ref()
    }

    /// The node, to open further services (e.g. a simulation's profile) on.
    pub fn node(&self) -> &Node<ipc::Service> {
        &self.node
    }

    pub fn core(&self) -> &DeviceCore {
        &self.core
    }

    /// The core, for a simulation that counts its own publishes on the link.
    pub fn core_mut(&mut self) -> &mut DeviceCore {
        &mut self.core
    }

    pub fn counters(&self) -> &LinkCounters {
        self.core.counters()
    }

    pub fn status(&self) -> LinkStatus {
        self.core.status()
    }

    /// The oldest "lost", "at zero", "resumed" or "first command" event not yet collected.
    pub fn next_event(&mut self) -> Option<Event> {
        self.core.next_event()
    }

    /// Whether a controller is there: someone publishes commands and
    /// subscribes to samples.
    pub fn controller_present(&self) -> bool {
        self.command_service.dynamic_config().number_of_publishers() >= 1
            && self.sensor_service.dynamic_config().number_of_subscribers() >= 1
    }

    /// The command listener, to wait on (a `WaitSet`, or its descriptor with poll).
    pub fn command_listener(&self) -> &iceoryx2::port::listener::Listener<ipc::Service> {
        self.command.listener()
    }

    /// t_k of the open (or last) decision tick.
    pub fn tick_due_ns(&self) -> u64 {
        self.tick_due_ns
    }

    /// Publishes `m` now, as a device paced by its own clock does: a
    /// decision sample first ends the previous tick, then opens its own.
    pub fn publish(&mut self, m: &Measurement) -> Result<SensorSample, PublishError> {
        let now = monotonic_ns();
        self.take_commands(now);
        if self.core.next_is_decision_tick() {
            self.core.resolve(now, now);
        }
        self.publish_with(m, now, TickStamp::DueAt(now), false, |_| {})
    }

    /// Publishes `m` as the sample due at `intended_ns` on the device
    /// timeline, after `corrupt` (fault injection in a simulation; a
    /// driver passes `|_| {}`). The caller has resolved the previous tick.
    pub fn publish_with(
        &mut self,
        m: &Measurement,
        intended_ns: u64,
        tick: TickStamp,
        device_late: bool,
        corrupt: impl FnOnce(&mut SensorSample),
    ) -> Result<SensorSample, PublishError> {
        let published_ns = monotonic_ns();
        let tick_mono_ns = match tick {
            TickStamp::DueAt(ns) => ns,
            TickStamp::Publish => published_ns,
        };
        let mut sample = self.core.stamp(m, tick_mono_ns, published_ns);
        corrupt(&mut sample);
        let result = self.sensor.publish(sample);
        self.core
            .sent(&sample, result.is_ok(), intended_ns, device_late);
        if sample.is_decision_tick() {
            self.tick_due_ns = tick_mono_ns;
            self.answer = None;
            self.refused_since_tick = false;
        }
        result.map(|_| sample)
    }

    /// Publishes `m` as the sample at `device_ns` on the device's own
    /// timeline, as a simulation or a replay does: a decision sample first
    /// ends the previous tick at `device_ns`. The sample says it is on the
    /// device's timeline, so tendond judges nothing of it by its wall clock,
    /// and from now on this link does not judge its commands' age either: a
    /// device that waits for every answer ([`Self::wait_command`]) gives the
    /// same commands for the same samples, host stalls or not.
    pub fn publish_at(
        &mut self,
        m: &Measurement,
        device_ns: u64,
    ) -> Result<SensorSample, PublishError> {
        self.core.use_device_timeline();
        self.take_commands(device_ns);
        if self.core.next_is_decision_tick() {
            self.core.resolve(device_ns, monotonic_ns());
        }
        self.publish_with(m, device_ns, TickStamp::Publish, false, |_| {})
    }

    /// Waits at most `timeout` for the command that answers the open
    /// decision tick, taking every command that arrives meanwhile as
    /// received at the tick's own time (a lockstep device's time stands
    /// still while it waits). True once the tick is answered, or once a
    /// refused command put the actuator to zero; false on timeout or when no
    /// tick is open.
    pub fn wait_command(&mut self, timeout: std::time::Duration) -> bool {
        let give_up = std::time::Instant::now() + timeout;
        loop {
            let Some(tick) = self.core.watchdog().outstanding() else {
                return false;
            };
            self.take_commands(tick.intended_ns);
            if self.core.watchdog().outstanding_answered() || self.refused_since_tick {
                return true;
            }
            let left = give_up.saturating_duration_since(std::time::Instant::now());
            if left.is_zero() {
                return false;
            }
            // A bounded slice, so a wake-up lost between the take and the
            // wait costs at most 10 ms, never the whole timeout.
            let slice = left.min(std::time::Duration::from_millis(10));
            let _ = self.command.listener().timed_wait(|_| {}, slice);
        }
    }

    /// The command that answered the open (or last) decision tick, if one did.
    pub fn answer(&self) -> Option<ActuatorCommand> {
        self.answer
    }

    /// The force to apply now: takes any new command, ends the open tick if
    /// its deadline has passed, and answers with the held command, the ramp
    /// to zero, or zero.
    pub fn force_now(&mut self) -> f64 {
        let now = monotonic_ns();
        self.take_commands(now);
        self.core.resolve_due(now, now);
        self.core.force_n(now, now)
    }

    /// Takes the newest command, if one arrived, as received at
    /// `device_ns`. Returns it with what the link made of it.
    pub fn take_commands(&mut self, device_ns: u64) -> Option<(ActuatorCommand, CommandOutcome)> {
        let _ = self.command.drain_wakeups();
        match self.command.take_newest_with_origin() {
            Ok(Some((cmd, origin))) => {
                if !self.admitted(origin) {
                    self.core.counters_mut().commands_unauthorized += 1;
                    return None;
                }
                let outcome = self.core.on_command(&cmd, device_ns, monotonic_ns());
                match outcome {
                    CommandOutcome::Accepted {
                        answered_tick: true,
                    } => self.answer = Some(cmd),
                    CommandOutcome::Refused(_) => self.refused_since_tick = true,
                    _ => {}
                }
                Some((cmd, outcome))
            }
            Ok(None) => None,
            Err(_) => {
                self.core.counters_mut().receive_errors += 1;
                None
            }
        }
    }

    /// Whether commands of `origin` may be taken. The first command of a
    /// new publisher identifies it (reads /proc and the iceoryx2 node
    /// files); later ones compare one id.
    fn admitted(&mut self, origin: iceoryx2::identifiers::UniquePublisherId) -> bool {
        match self
            .gate
            .admit(origin, &self.command_service, self.node.config())
        {
            Verdict::Known { admitted } => admitted,
            Verdict::Admitted(_) => true,
            Verdict::Refused(refusal) => {
                let c = self.core.counters_mut();
                c.publishers_refused += 1;
                c.publishers_refused_by_reason[refusal.reason_index()] += 1;
                self.last_refusal = Some(refusal);
                false
            }
        }
    }

    /// Ends the open tick at `device_ns` (a simulation's own timeline).
    pub fn resolve(&mut self, device_ns: u64) -> Option<Resolution> {
        self.core.resolve(device_ns, monotonic_ns())
    }

    /// F_ac at `device_ns` on a simulation's own timeline.
    pub fn force_at(&mut self, device_ns: u64) -> f64 {
        self.core.force_n(device_ns, monotonic_ns())
    }

    /// The newest command's wake-up descriptor, for `poll`.
    pub fn command_fd(&self) -> i32 {
        // SAFETY: the descriptor stays owned by the listener, which outlives
        // every use (both live in `self`); it is only polled, never closed.
        #[allow(unsafe_code)]
        unsafe {
            self.command.listener().file_descriptor().native_handle()
        }
    }
}
