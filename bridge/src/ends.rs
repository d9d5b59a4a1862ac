//! The two ends of each kind of crossing service, typed by its message: on
//! the device a subscriber (of a latest-value service, or of a stream, read
//! to the last record), on the remote side the one publisher of the mirror.

use std::cell::{Cell, RefCell};
use std::marker::PhantomData;
use std::time::{Duration, Instant};

use iceoryx2::port::listener::Listener;
use iceoryx2::prelude::{Node, ipc};
use protocol::{
    LatestPublisher, LatestSubscriber, OpenError, STREAM_BUFFER, StreamPublisher, StreamSubscriber,
    SubscribeError,
};

use crate::message::{DeviceEnd, Message, RejectOrFail, RemoteEnd, STREAM_BATCH, as_bytes, decode};

/// How often a stream without a publisher (tendond not started yet, or
/// restarting) is looked for again.
const RESUBSCRIBE_PERIOD: Duration = Duration::from_millis(500);

struct LatestDevice<T: Message>(LatestSubscriber<T>);

/// A stream's subscriber, opened once tendond publishes the stream and
/// again after it came back (inner mutability: the WaitSet borrows the
/// device's ends for as long as the bridge runs).
struct StreamDevice<T: Message> {
    name: String,
    subscriber: RefCell<Option<StreamSubscriber<T>>>,
    next_try: Cell<Instant>,
}

/// The remote's publisher of `T`, of either kind, and how many messages a
/// payload may hold.
struct Remote<T, P> {
    publisher: P,
    max_batch: usize,
    message: PhantomData<T>,
}

pub fn open_latest_device<T: Message>(
    node: &Node<ipc::Service>,
    name: &str,
) -> Result<Box<dyn DeviceEnd>, OpenError> {
    let subscriber = protocol::open_latest_subscriber::<T>(node, name)?;
    Ok(Box::new(LatestDevice(subscriber)))
}

pub fn open_stream_device<T: Message>(
    _: &Node<ipc::Service>,
    name: &str,
) -> Result<Box<dyn DeviceEnd>, OpenError> {
    // The stream exists once tendond runs: the first `take` subscribes.
    Ok(Box::new(StreamDevice::<T> {
        name: name.to_owned(),
        subscriber: RefCell::new(None),
        next_try: Cell::new(Instant::now()),
    }))
}

pub fn open_latest_remote<T: Message>(
    node: &Node<ipc::Service>,
    name: &str,
) -> Result<Box<dyn RemoteEnd>, OpenError> {
    Ok(Box::new(Remote {
        publisher: protocol::open_latest_publisher::<T>(node, name)?,
        max_batch: 1,
        message: PhantomData::<T>,
    }))
}

pub fn open_stream_remote<T: Message>(
    node: &Node<ipc::Service>,
    name: &str,
) -> Result<Box<dyn RemoteEnd>, OpenError> {
    Ok(Box::new(Remote {
        publisher: protocol::open_stream_publisher::<T>(node, name)?,
        max_batch: STREAM_BATCH,
        message: PhantomData::<T>,
    }))
}

impl<T: Message> DeviceEnd for LatestDevice<T> {
    fn listener(&self) -> Option<&Listener<ipc::Service>> {
        Some(self.0.listener())
    }

    fn take(&self, _: &Node<ipc::Service>, out: &mut Vec<u8>) -> Result<usize, String> {
        self.0.drain_wakeups().map_err(|e| format!("{e:?}"))?;
        match self.0.take_newest().map_err(|e| format!("{e:?}"))? {
            Some(message) => {
                out.extend_from_slice(as_bytes(&message));
                Ok(1)
            }
            None => Ok(0),
        }
    }
}

impl<T: Message> StreamDevice<T> {
    /// Subscribes if the stream has a publisher; a missing one is no error.
    fn subscribe(&self, node: &Node<ipc::Service>) -> Result<(), SubscribeError> {
        self.next_try.set(Instant::now() + RESUBSCRIBE_PERIOD);
        match protocol::open_stream_subscriber::<T>(node, &self.name) {
            Ok(s) => *self.subscriber.borrow_mut() = Some(s),
            Err(SubscribeError::NoPublisher(_)) => {}
            Err(e) => return Err(e),
        }
        Ok(())
    }
}

impl<T: Message> DeviceEnd for StreamDevice<T> {
    fn listener(&self) -> Option<&Listener<ipc::Service>> {
        None
    }

    fn take(&self, node: &Node<ipc::Service>, out: &mut Vec<u8>) -> Result<usize, String> {
        if self.subscriber.borrow().is_none() && Instant::now() >= self.next_try.get() {
            self.subscribe(node).map_err(|e| e.to_string())?;
        }
        let mut subscriber = self.subscriber.borrow_mut();
        let Some(s) = subscriber.as_ref() else {
            return Ok(0);
        };
        let n = s
            .drain_at_most(STREAM_BUFFER, |m| out.extend_from_slice(as_bytes(m)))
            .map_err(|e| format!("{e:?}"))?;
        if n == 0 && !s.has_publisher() {
            // tendond is gone: subscribe afresh to the next one.
            *subscriber = None;
        }
        Ok(n)
    }
}

/// A local publisher of `T`, of either kind.
trait Publish<T> {
    fn send(&self, message: T) -> Result<(), String>;
}

impl<T: Message> Publish<T> for LatestPublisher<T> {
    fn send(&self, message: T) -> Result<(), String> {
        self.publish(message).map(drop).map_err(|e| e.to_string())
    }
}

impl<T: Message> Publish<T> for StreamPublisher<T> {
    fn send(&self, message: T) -> Result<(), String> {
        self.publish(message).map(drop).map_err(|e| e.to_string())
    }
}

impl<T: Message, P: Publish<T>> RemoteEnd for Remote<T, P> {
    fn publish_payload(&self, payload: &[u8]) -> Result<usize, RejectOrFail> {
        let messages = decode::<T>(payload, self.max_batch)?;
        for m in &messages {
            self.publisher.send(*m).map_err(RejectOrFail::Publish)?;
        }
        Ok(messages.len())
    }
}
