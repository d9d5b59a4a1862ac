//! The recorder's ports on one instance: a queue subscriber on each service
//! (every message, oldest first) and nothing that publishes.

use iceoryx2::prelude::{Node, ipc};
use protocol::{
    ActuatorCommand, ExcitationProfile, LatestSubscriber, OpenError, SensorSample, ServiceNames,
    ServiceStatus, StreamSubscriber, TelemetryRecord, open_queue_subscriber,
    open_stream_subscriber,
};

/// Most messages taken from one service per pass: more than a host stall's
/// queue ([`protocol::SENSOR_BUFFER`]), so a pass always empties it.
pub const MAX_PER_PASS: usize = 4096;

/// The services of one instance, subscribed.
pub struct Subscriptions {
    names: ServiceNames,
    pub sensor: LatestSubscriber<SensorSample>,
    pub command: LatestSubscriber<ActuatorCommand>,
    pub status: LatestSubscriber<ServiceStatus>,
    pub profile: LatestSubscriber<ExcitationProfile>,
    /// The telemetry stream exists once tendond publishes it; until then
    /// [`Subscriptions::attach_telemetry`] tries again.
    pub telemetry: Option<StreamSubscriber<TelemetryRecord>>,
}

impl Subscriptions {
    pub fn open(node: &Node<ipc::Service>, names: ServiceNames) -> Result<Self, OpenError> {
        Ok(Self {
            sensor: open_queue_subscriber(node, &names.sensor)?,
            command: open_queue_subscriber(node, &names.command)?,
            status: open_queue_subscriber(node, &names.status)?,
            profile: open_queue_subscriber(node, &names.profile)?,
            telemetry: None,
            names,
        })
    }

    /// Subscribes to the telemetry stream if it is not yet and tendond
    /// now publishes it.
    pub fn attach_telemetry(&mut self, node: &Node<ipc::Service>) {
        if self.telemetry.is_none() {
            self.telemetry = open_stream_subscriber(node, &self.names.telemetry).ok();
        }
    }

    /// Empties the wake-up queues the recorder does not wait on.
    pub fn drain_wakeups(&self) {
        let _ = self.sensor.drain_wakeups();
        let _ = self.command.drain_wakeups();
        let _ = self.status.drain_wakeups();
        let _ = self.profile.drain_wakeups();
    }
}

/// Takes up to [`MAX_PER_PASS`] messages from `sub`, oldest first, into
/// `f`; stops at the first error `f` returns.
pub fn take_each<T, E>(
    sub: &LatestSubscriber<T>,
    mut f: impl FnMut(&T) -> Result<(), E>,
) -> Result<usize, TakeError<E>>
where
    T: core::fmt::Debug + iceoryx2::prelude::ZeroCopySend + Copy + 'static,
{
    for n in 0..MAX_PER_PASS {
        match sub.take_next() {
            Ok(Some(m)) => f(&m).map_err(TakeError::Sink)?,
            Ok(None) => return Ok(n),
            Err(e) => return Err(TakeError::Receive(format!("{}: {e:?}", sub.name()))),
        }
    }
    Ok(MAX_PER_PASS)
}

/// Why a pass over a service stopped.
#[derive(Debug)]
pub enum TakeError<E> {
    Receive(String),
    Sink(E),
}
