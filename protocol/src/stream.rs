//! The telemetry stream: a publish-subscribe service that keeps every record
//! (unlike the "latest value" services of [`crate::ipc`]). Each subscriber
//! buffers up to [`STREAM_BUFFER`] records, so one that reads at 20 Hz loses
//! nothing of a 100 Hz stream even across a pause of a second; a subscriber
//! that falls further behind loses the oldest (safe overflow), never blocks
//! the publisher. No event service: subscribers poll.

use core::fmt::Debug;

use iceoryx2::port::ReceiveError;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use iceoryx2::service::builder::publish_subscribe::PublishSubscribeOpenError;
use iceoryx2::service::port_factory::publish_subscribe;

use crate::ipc::{
    OpenError, PublishError, create_publisher, create_subscriber, open_publish_subscribe,
    send_value,
};
use crate::names::to_service_name;

/// Records each subscriber buffers.
pub const STREAM_BUFFER: usize = 512;

/// The publishing end of a stream.
pub struct StreamPublisher<T: Debug + ZeroCopySend + 'static> {
    publisher: Publisher<ipc::Service, T, ()>,
    _data: publish_subscribe::PortFactory<ipc::Service, T, ()>,
}

impl<T: Debug + ZeroCopySend + Copy + 'static> StreamPublisher<T> {
    /// Sends `value`; returns how many subscribers got it.
    pub fn publish(&self, value: T) -> Result<usize, PublishError> {
        send_value(&self.publisher, value)
    }
}

/// Opens (or creates) the stream `name` and its one publisher.
pub fn open_stream_publisher<T: Debug + ZeroCopySend + Copy + 'static>(
    node: &Node<ipc::Service>,
    name: &str,
) -> Result<StreamPublisher<T>, OpenError> {
    let data = open_publish_subscribe::<T>(node, name, STREAM_BUFFER)?;
    let publisher = create_publisher(&data, name)?;
    Ok(StreamPublisher {
        publisher,
        _data: data,
    })
}

/// Why a stream could not be subscribed to.
#[derive(Debug, thiserror::Error)]
pub enum SubscribeError {
    /// Nobody publishes it (the service does not exist, or its publisher is gone).
    #[error("no publisher on `{0}`")]
    NoPublisher(String),
    #[error("cannot open `{service}`: {source:?}")]
    Open {
        service: String,
        source: PublishSubscribeOpenError,
    },
    #[error(transparent)]
    Port(#[from] OpenError),
}

/// The receiving end of a stream.
pub struct StreamSubscriber<T: Debug + ZeroCopySend + 'static> {
    subscriber: Subscriber<ipc::Service, T, ()>,
    data: publish_subscribe::PortFactory<ipc::Service, T, ()>,
}

impl<T: Debug + ZeroCopySend + Copy + 'static> StreamSubscriber<T> {
    /// Every record that arrived since the last call, oldest first, into `f`.
    /// Returns how many.
    pub fn drain(&self, f: impl FnMut(&T)) -> Result<usize, ReceiveError> {
        self.drain_at_most(usize::MAX, f)
    }

    /// As [`Self::drain`], but stops after `max` records (the rest stay
    /// buffered), so that a reader's work per call is bounded.
    pub fn drain_at_most(&self, max: usize, mut f: impl FnMut(&T)) -> Result<usize, ReceiveError> {
        let mut n = 0;
        while n < max
            && let Some(sample) = self.subscriber.receive()?
        {
            f(sample.payload());
            n += 1;
        }
        Ok(n)
    }

    /// Whether the stream still has its publisher.
    pub fn has_publisher(&self) -> bool {
        self.data.dynamic_config().number_of_publishers() > 0
    }
}

/// Subscribes to the stream `name` if it exists and someone publishes it; a
/// monitor never creates the service itself.
pub fn open_stream_subscriber<T: Debug + ZeroCopySend + Copy + 'static>(
    node: &Node<ipc::Service>,
    name: &str,
) -> Result<StreamSubscriber<T>, SubscribeError> {
    let data = node
        .service_builder(&to_service_name(name).map_err(OpenError::from)?)
        .publish_subscribe::<T>()
        .open()
        .map_err(|source| match source {
            PublishSubscribeOpenError::DoesNotExist => SubscribeError::NoPublisher(name.to_owned()),
            source => SubscribeError::Open {
                service: name.to_owned(),
                source,
            },
        })?;
    if data.dynamic_config().number_of_publishers() == 0 {
        return Err(SubscribeError::NoPublisher(name.to_owned()));
    }
    let subscriber = create_subscriber(&data, name, STREAM_BUFFER)?;
    Ok(StreamSubscriber { subscriber, data })
}
