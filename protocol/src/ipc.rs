//! How both processes open the services, so that they open them identically:
//! publish-subscribe with one publisher, no history and safe overflow, each
//! paired with an event service of the same name for wake-up. The device
//! and the daemon read commands, status and profiles for their newest value
//! (a subscriber buffer of one); a recorder queues them ([`MESSAGE_QUEUE`]).
//! The sensor service lets a subscriber queue [`SENSOR_BUFFER`] samples, so
//! that tendond (and a recorder) can read every sample in order, even the
//! catch-up after a host stall.
//!
//! Ports of `ipc::Service` cannot move between threads: open them on the
//! thread that uses them.

use core::fmt::Debug;
use core::time::Duration;

use iceoryx2::config::Config;
use iceoryx2::identifiers::UniquePublisherId;
use iceoryx2::node::NodeCreationFailure;
use iceoryx2::port::listener::{Listener, ListenerCreateError, ListenerWaitError};
use iceoryx2::port::notifier::{Notifier, NotifierCreateError, NotifierNotifyError};
use iceoryx2::port::publisher::{Publisher, PublisherCreateError};
use iceoryx2::port::subscriber::{Subscriber, SubscriberCreateError};
use iceoryx2::port::{LoanError, ReceiveError, SendError};
use iceoryx2::prelude::*;
use iceoryx2::service::builder::event::EventOpenOrCreateError;
use iceoryx2::service::builder::publish_subscribe::PublishSubscribeOpenOrCreateError;
use iceoryx2::service::port_factory::{event, publish_subscribe};

use crate::names::{InstanceNameError, to_service_name};

/// Most subscribers of one service (the peer, `tendond status`, monitors, tests).
pub const MAX_SUBSCRIBERS: usize = 8;
/// Most listeners of one event service.
pub const MAX_LISTENERS: usize = 8;
/// Most nodes that may open one service.
pub const MAX_NODES: usize = 16;

/// Samples a subscriber of the sensor service may queue: a host stall of
/// half a second at the protocol's 1 kHz. Host stalls of 20-250 ms are
/// common; a queue that overflows loses its oldest samples, which the
/// receiver's sequence check counts.
pub const SENSOR_BUFFER: usize = 512;

/// Messages a queue subscriber of the command, profile and status services
/// may queue: 640 ms of commands at the 100 Hz decision rate, longer than
/// the sensor queue's host stall, so that a recorder keeps every command
/// through the same stall. The device and `tendond status` subscribe with a
/// buffer of 1 (the newest value) and are not affected.
pub const MESSAGE_QUEUE: usize = 64;

/// The largest subscriber buffer the service of payload `T` allows: every
/// opener of a service must ask for the same, so it is a property of the
/// payload, decided here once.
fn subscriber_max_buffer<T: 'static>() -> usize {
    if core::any::TypeId::of::<T>() == core::any::TypeId::of::<crate::SensorSample>() {
        SENSOR_BUFFER
    } else {
        MESSAGE_QUEUE
    }
}

/// Environment variable for the iceoryx2 root folder (static service and node files).
pub const ENV_ROOT_PATH: &str = "TENDON_IOX2_ROOT";
/// Environment variable for the iceoryx2 file prefix (the `/dev/shm` names).
pub const ENV_PREFIX: &str = "TENDON_IOX2_PREFIX";

/// Where this process's iceoryx2 resources live. Two processes meet only if
/// both fields agree; give every parallel test its own pair. Keep prefixes
/// starting with `iox2_` so leftovers in `/dev/shm` are easy to spot.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct IpcOptions {
    /// Absolute folder, e.g. `/tmp/iceoryx2-test-42/`; `None` = the iceoryx2 default.
    pub root_path: Option<String>,
    /// File prefix, e.g. `iox2_t42_`; `None` = the iceoryx2 default (`iox2_`).
    pub prefix: Option<String>,
    /// How the nodes treat SIGINT/SIGTERM (see [`SignalHandlingMode`]).
    pub signal_handling: SignalHandlingMode,
}

impl IpcOptions {
    /// The defaults, overridden by [`ENV_ROOT_PATH`] and [`ENV_PREFIX`] when set.
    pub fn from_env() -> Self {
        let non_empty = |k| std::env::var(k).ok().filter(|v: &String| !v.is_empty());
        Self {
            root_path: non_empty(ENV_ROOT_PATH),
            prefix: non_empty(ENV_PREFIX),
            signal_handling: SignalHandlingMode::default(),
        }
    }
}

/// Why an iceoryx2 configuration could not be built.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum IpcConfigError {
    #[error("iceoryx2 root path `{0}` must be an absolute, valid path")]
    RootPath(String),
    #[error("iceoryx2 prefix `{0}` must be a valid file name")]
    Prefix(String),
}

/// The iceoryx2 configuration for `options`: iceoryx2's defaults (never a
/// host config file, so both processes agree) with the root path and prefix
/// replaced.
pub fn iceoryx2_config(options: &IpcOptions) -> Result<Config, IpcConfigError> {
    let mut config = Config::default();
    if let Some(root) = &options.root_path {
        let with_slash = if root.ends_with('/') {
            root.clone()
        } else {
            format!("{root}/")
        };
        let path = Path::new(with_slash.as_bytes())
            .ok()
            .filter(|p| p.is_absolute())
            .ok_or_else(|| IpcConfigError::RootPath(root.clone()))?;
        config.global.set_root_path(&path);
    }
    if let Some(prefix) = &options.prefix {
        config.global.prefix =
            FileName::new(prefix.as_bytes()).map_err(|_| IpcConfigError::Prefix(prefix.clone()))?;
    }
    Ok(config)
}

/// Why a node, a service or a port could not be opened.
#[derive(Debug, thiserror::Error)]
pub enum OpenError {
    #[error(transparent)]
    Config(#[from] IpcConfigError),
    #[error(transparent)]
    Name(#[from] InstanceNameError),
    #[error("cannot read this process's identity for the publisher policy: {0}")]
    Identity(String),
    /// The device's LinkConfig breaks a rule (device::LinkConfig::check).
    #[error("link configuration: {0}")]
    LinkConfig(String),
    #[error("`{0}` is not a valid node name")]
    NodeName(String),
    #[error("cannot create the iceoryx2 node: {0:?}")]
    Node(NodeCreationFailure),
    #[error("cannot open publish-subscribe service `{service}`: {source:?}")]
    PublishSubscribe {
        service: String,
        source: PublishSubscribeOpenOrCreateError,
    },
    #[error("cannot open event service `{service}`: {source:?}")]
    Event {
        service: String,
        source: EventOpenOrCreateError,
    },
    #[error(
        "cannot create a publisher on `{service}` (another publisher already running?): {source:?}"
    )]
    Publisher {
        service: String,
        source: PublisherCreateError,
    },
    #[error("cannot create a subscriber on `{service}`: {source:?}")]
    Subscriber {
        service: String,
        source: SubscriberCreateError,
    },
    #[error("cannot create a notifier on `{service}`: {source:?}")]
    Notifier {
        service: String,
        source: NotifierCreateError,
    },
    #[error("cannot create a listener on `{service}`: {source:?}")]
    Listener {
        service: String,
        source: ListenerCreateError,
    },
}

/// A node named `name` (e.g. `tendond`, `plant-sim`) with `options`. Creating
/// it removes the leftovers of dead nodes with the same root and prefix,
/// after the segments a kill left empty, on which that cleanup would hang
/// ([`crate::orphans`]; this may wait up to
/// [`crate::orphans::EMPTY_SEGMENT_GRACE`]).
pub fn create_node(name: &str, options: &IpcOptions) -> Result<Node<ipc::Service>, OpenError> {
    let config = iceoryx2_config(options)?;
    let node_name = NodeName::new(name).map_err(|_| OpenError::NodeName(name.to_owned()))?;
    crate::orphans::remove_empty_segments(&prefix_of(&config), crate::orphans::EMPTY_SEGMENT_GRACE);
    NodeBuilder::new()
        .name(&node_name)
        .config(&config)
        .signal_handling_mode(options.signal_handling)
        .create::<ipc::Service>()
        .map_err(OpenError::Node)
}

/// The file prefix of `options` in /dev/shm (iceoryx2's `iox2_` by default).
pub fn shm_prefix(options: &IpcOptions) -> Result<String, IpcConfigError> {
    iceoryx2_config(options).map(|c| prefix_of(&c))
}

fn prefix_of(config: &Config) -> String {
    String::from_utf8_lossy(config.global.prefix.as_bytes()).into_owned()
}

/// Removes the stale resources of every dead node this node can see; returns
/// (cleaned, failed).
pub fn cleanup_dead_nodes(node: &Node<ipc::Service>) -> (u64, u64) {
    let state = node.try_cleanup_dead_nodes();
    (state.cleanups, state.failed_cleanups)
}

/// Opens (or creates) the publish-subscribe service `name` of payload `T`
/// (subscriber buffers as [`subscriber_max_buffer`] decides).
pub fn open_data_service<T: Debug + ZeroCopySend + 'static>(
    node: &Node<ipc::Service>,
    name: &str,
) -> Result<publish_subscribe::PortFactory<ipc::Service, T, ()>, OpenError> {
    open_publish_subscribe::<T>(node, name, subscriber_max_buffer::<T>())
}

/// Opens (or creates) the publish-subscribe service `name` as every service
/// of this protocol is set up: one publisher, no history, one borrowed
/// sample, and `subscriber_buffer` samples per subscriber of which the
/// oldest is dropped when a subscriber falls behind (never blocking the
/// publisher).
pub(crate) fn open_publish_subscribe<T: Debug + ZeroCopySend + 'static>(
    node: &Node<ipc::Service>,
    name: &str,
    subscriber_buffer: usize,
) -> Result<publish_subscribe::PortFactory<ipc::Service, T, ()>, OpenError> {
    node.service_builder(&to_service_name(name)?)
        .publish_subscribe::<T>()
        .history_size(0)
        .subscriber_max_buffer_size(subscriber_buffer)
        .subscriber_max_borrowed_samples(1)
        .enable_safe_overflow(true)
        .max_publishers(1)
        .max_subscribers(MAX_SUBSCRIBERS)
        .max_nodes(MAX_NODES)
        .open_or_create()
        .map_err(|source| OpenError::PublishSubscribe {
            service: name.to_owned(),
            source,
        })
}

/// The publisher port of the service `name`.
pub(crate) fn create_publisher<T: Debug + ZeroCopySend + 'static>(
    data: &publish_subscribe::PortFactory<ipc::Service, T, ()>,
    name: &str,
) -> Result<Publisher<ipc::Service, T, ()>, OpenError> {
    data.publisher_builder()
        .create()
        .map_err(|source| OpenError::Publisher {
            service: name.to_owned(),
            source,
        })
}

/// A subscriber port of the service `name` that buffers `buffer` samples.
pub(crate) fn create_subscriber<T: Debug + ZeroCopySend + 'static>(
    data: &publish_subscribe::PortFactory<ipc::Service, T, ()>,
    name: &str,
    buffer: usize,
) -> Result<Subscriber<ipc::Service, T, ()>, OpenError> {
    data.subscriber_builder()
        .buffer_size(buffer)
        .create()
        .map_err(|source| OpenError::Subscriber {
            service: name.to_owned(),
            source,
        })
}

/// Writes `value` straight into a loaned sample and sends it; returns how
/// many subscribers got it.
pub(crate) fn send_value<T: Debug + ZeroCopySend + Copy + 'static>(
    publisher: &Publisher<ipc::Service, T, ()>,
    value: T,
) -> Result<usize, PublishError> {
    let sample = publisher.loan_uninit().map_err(PublishError::Loan)?;
    sample
        .write_payload(value)
        .send()
        .map_err(PublishError::Send)
}

/// Opens (or creates) the wake-up event service `name` (one notifier).
pub fn open_wakeup_service(
    node: &Node<ipc::Service>,
    name: &str,
) -> Result<event::PortFactory<ipc::Service>, OpenError> {
    node.service_builder(&to_service_name(name)?)
        .event()
        .max_notifiers(1)
        .max_listeners(MAX_LISTENERS)
        .max_nodes(MAX_NODES)
        .open_or_create()
        .map_err(|source| OpenError::Event {
            service: name.to_owned(),
            source,
        })
}

/// One of the project's services as iceoryx2 opens it: its data and its
/// wake-up service, held open as long as a port on them lives (declared
/// after the ports, so dropped after them).
struct OpenService<T: Debug + ZeroCopySend + 'static> {
    name: String,
    data: publish_subscribe::PortFactory<ipc::Service, T, ()>,
    wakeup: event::PortFactory<ipc::Service>,
}

impl<T: Debug + ZeroCopySend + 'static> OpenService<T> {
    fn open(node: &Node<ipc::Service>, name: &str) -> Result<Self, OpenError> {
        Ok(Self {
            name: name.to_owned(),
            data: open_data_service::<T>(node, name)?,
            wakeup: open_wakeup_service(node, name)?,
        })
    }
}

/// The sending end of one service: publisher plus wake-up notifier.
pub struct LatestPublisher<T: Debug + ZeroCopySend + 'static> {
    publisher: Publisher<ipc::Service, T, ()>,
    notifier: Notifier<ipc::Service>,
    service: OpenService<T>,
}

/// Why a message could not be published.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum PublishError {
    #[error("cannot loan a sample: {0:?}")]
    Loan(LoanError),
    #[error("cannot send the sample: {0:?}")]
    Send(SendError),
    #[error("sent, but cannot notify the receivers: {0:?}")]
    Notify(NotifierNotifyError),
}

impl<T: Debug + ZeroCopySend + Copy + 'static> LatestPublisher<T> {
    /// The service name this publishes on.
    pub fn name(&self) -> &str {
        &self.service.name
    }

    /// Writes `value` straight into shared memory, sends it, then wakes the
    /// listeners. Returns how many subscribers got it. iceoryx2 0.10's loan
    /// allocates one small block per sample (freed at send); tendond's
    /// control thread recycles it (`service` `control_loop::recycling`).
    pub fn publish(&self, value: T) -> Result<usize, PublishError> {
        let receivers = send_value(&self.publisher, value)?;
        self.notifier.notify().map_err(PublishError::Notify)?;
        Ok(receivers)
    }
}

/// Opens the sending end of the service `name` (data + wake-up).
pub fn open_latest_publisher<T: Debug + ZeroCopySend + Copy + 'static>(
    node: &Node<ipc::Service>,
    name: &str,
) -> Result<LatestPublisher<T>, OpenError> {
    let service = OpenService::<T>::open(node, name)?;
    let publisher = create_publisher(&service.data, name)?;
    let notifier = service
        .wakeup
        .notifier_builder()
        .create()
        .map_err(|source| OpenError::Notifier {
            service: name.to_owned(),
            source,
        })?;
    Ok(LatestPublisher {
        publisher,
        notifier,
        service,
    })
}

/// The receiving end of one service: subscriber plus wake-up listener. Its
/// buffer is 1 ([`open_latest_subscriber`]: the newest value) or a queue
/// ([`open_queue_subscriber`]: every sample, oldest first).
pub struct LatestSubscriber<T: Debug + ZeroCopySend + 'static> {
    subscriber: Subscriber<ipc::Service, T, ()>,
    listener: Listener<ipc::Service>,
    service: OpenService<T>,
}

/// Why [`LatestSubscriber::wait_newest`] failed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum WaitError {
    #[error("waiting for a wake-up failed: {0:?}")]
    Listener(ListenerWaitError),
    #[error("receiving failed: {0:?}")]
    Receive(ReceiveError),
}

impl<T: Debug + ZeroCopySend + Copy + 'static> LatestSubscriber<T> {
    /// The service name this subscribes to.
    pub fn name(&self) -> &str {
        &self.service.name
    }

    /// The wake-up listener, to attach to a `WaitSet`.
    pub fn listener(&self) -> &Listener<ipc::Service> {
        &self.listener
    }

    /// Consumes pending wake-ups without blocking (a `WaitSet` does not), so
    /// the next wait blocks again. Returns how many there were.
    pub fn drain_wakeups(&self) -> Result<u64, ListenerWaitError> {
        self.listener.try_wait(|_| {})
    }

    /// The oldest sample not yet taken, if any: a queue subscriber reads
    /// every sample in order with it. Copies it out so no shared-memory
    /// sample is held.
    pub fn take_next(&self) -> Result<Option<T>, ReceiveError> {
        Ok(self.subscriber.receive()?.map(|sample| *sample.payload()))
    }

    /// The newest sample, if any arrived since the last call; older ones still
    /// queued are dropped. Copies it out so no shared-memory sample is held.
    pub fn take_newest(&self) -> Result<Option<T>, ReceiveError> {
        let mut newest = None;
        while let Some(sample) = self.subscriber.receive()? {
            newest = Some(*sample.payload());
        }
        Ok(newest)
    }

    /// As [`Self::take_newest`], with the publisher port the sample came
    /// from (read from the sample's header: no system call), so that a
    /// receiver can accept samples of an identified publisher only.
    pub fn take_newest_with_origin(&self) -> Result<Option<(T, UniquePublisherId)>, ReceiveError> {
        let mut newest = None;
        while let Some(sample) = self.subscriber.receive()? {
            newest = Some((*sample.payload(), sample.origin()));
        }
        Ok(newest)
    }

    /// Blocks up to `timeout` for a sample (for non-real-time callers such as
    /// `tendond status`). Returns `None` on timeout.
    pub fn wait_newest(&self, timeout: Duration) -> Result<Option<T>, WaitError> {
        let start = std::time::Instant::now();
        loop {
            if let Some(v) = self.take_newest().map_err(WaitError::Receive)? {
                return Ok(Some(v));
            }
            let left = timeout.saturating_sub(start.elapsed());
            if left.is_zero() {
                return Ok(None);
            }
            self.listener
                .timed_wait(|_| {}, left)
                .map_err(WaitError::Listener)?;
        }
    }
}

/// Opens the receiving end of the service `name` (data + wake-up) for its
/// newest value.
pub fn open_latest_subscriber<T: Debug + ZeroCopySend + Copy + 'static>(
    node: &Node<ipc::Service>,
    name: &str,
) -> Result<LatestSubscriber<T>, OpenError> {
    open_subscriber(node, name, 1)
}

/// Opens the receiving end of the service `name` with the largest queue its
/// payload allows ([`SENSOR_BUFFER`] for samples), to read with
/// [`LatestSubscriber::take_next`].
pub fn open_queue_subscriber<T: Debug + ZeroCopySend + Copy + 'static>(
    node: &Node<ipc::Service>,
    name: &str,
) -> Result<LatestSubscriber<T>, OpenError> {
    open_subscriber(node, name, subscriber_max_buffer::<T>())
}

fn open_subscriber<T: Debug + ZeroCopySend + Copy + 'static>(
    node: &Node<ipc::Service>,
    name: &str,
    buffer: usize,
) -> Result<LatestSubscriber<T>, OpenError> {
    let service = OpenService::<T>::open(node, name)?;
    let subscriber = create_subscriber(&service.data, name, buffer)?;
    let listener = service
        .wakeup
        .listener_builder()
        .create()
        .map_err(|source| OpenError::Listener {
            service: name.to_owned(),
            source,
        })?;
    Ok(LatestSubscriber {
        subscriber,
        listener,
        service,
    })
}
