//! The services that leave the device's host, and how their messages become
//! bytes on Zenoh and back. Only what [`CROSSING`] lists crosses, and only
//! from the device to the remote side: sensor samples, commands and
//! excitation profiles never leave the device's host.
//!
//! A Zenoh payload is one or more whole messages back to back (a latest-value
//! service sends one, a stream up to [`STREAM_BATCH`]); the remote side
//! refuses a payload of any other size, or with any message that fails the
//! checks the local reader of that service applies.

use core::fmt::Debug;

use iceoryx2::prelude::{Node, ZeroCopySend, ipc};
use protocol::{OpenError, ServiceStatus, TelemetryRecord, validate_status, validate_telemetry};

use crate::ends;

/// The services that cross, by the suffix after `{instance}/tendon/`, each
/// with its message type. Adding a service is one line here.
pub const CROSSING: &[Crossing] = &[
    Crossing::latest::<ServiceStatus>("status"),
    Crossing::stream::<TelemetryRecord>("telemetry"),
];

/// Messages of a stream in one Zenoh payload at the most: 32 telemetry
/// records are 15 kB, a third of a second of a 100 Hz stream.
pub const STREAM_BATCH: usize = 32;

/// One service that crosses: its name, its message type's size and name,
/// and the two ends typed by that message.
#[derive(Clone, Copy)]
pub struct Crossing {
    /// `{instance}/tendon/{suffix}` is the iceoryx2 service.
    pub suffix: &'static str,
    /// The message's size [bytes]; every Zenoh payload is a multiple of it.
    pub size_bytes: usize,
    /// Messages in one Zenoh payload at the most.
    pub max_batch: usize,
    type_name: fn() -> &'static str,
    open_device: OpenEnd<dyn DeviceEnd>,
    open_remote: OpenEnd<dyn RemoteEnd>,
}

/// Opens one end of a crossing on a node, by the service's full name.
type OpenEnd<End> = fn(&Node<ipc::Service>, &str) -> Result<Box<End>, OpenError>;

impl Crossing {
    /// A latest-value service `suffix` carrying `T` (listener and newest value).
    pub const fn latest<T: Message>(suffix: &'static str) -> Self {
        Self {
            suffix,
            size_bytes: size_of::<T>(),
            max_batch: 1,
            type_name: type_name_of::<T>,
            open_device: ends::open_latest_device::<T>,
            open_remote: ends::open_latest_remote::<T>,
        }
    }

    /// A stream `suffix` carrying `T`, every message of which crosses.
    pub const fn stream<T: Message>(suffix: &'static str) -> Self {
        Self {
            suffix,
            size_bytes: size_of::<T>(),
            max_batch: STREAM_BATCH,
            type_name: type_name_of::<T>,
            open_device: ends::open_stream_device::<T>,
            open_remote: ends::open_stream_remote::<T>,
        }
    }

    /// The largest payload the remote side takes [bytes].
    pub fn max_payload_bytes(&self) -> usize {
        self.size_bytes * self.max_batch
    }

    /// The iceoryx2 service name on either host.
    pub fn service_name(&self, instance: &str) -> String {
        format!("{instance}/tendon/{}", self.suffix)
    }

    /// The Zenoh key: the instance, the service and the message's versioned
    /// type name, so that a remote of another protocol version hears nothing
    /// rather than bytes of another layout.
    pub fn key(&self, instance: &str) -> String {
        format!("tendon/{instance}/{}/{}", self.suffix, (self.type_name)())
    }

    /// The device's end: a subscriber on the local service.
    pub fn open_device(
        &self,
        node: &Node<ipc::Service>,
        instance: &str,
    ) -> Result<Box<dyn DeviceEnd>, OpenError> {
        (self.open_device)(node, &self.service_name(instance))
    }

    /// The remote's end: the only publisher of the mirrored service.
    pub fn open_remote(
        &self,
        node: &Node<ipc::Service>,
        instance: &str,
    ) -> Result<Box<dyn RemoteEnd>, OpenError> {
        (self.open_remote)(node, &self.service_name(instance))
    }
}

/// A message that may cross: a `#[repr(C)]` plain-old-data struct of the
/// protocol crate, without implicit padding (each has explicit reserved
/// fields and a size assertion), for which every bit pattern is a value
/// (integers and floats only).
pub trait Message: Debug + ZeroCopySend + Copy + 'static {
    /// The checks the local reader of the service applies to a message.
    fn check(&self) -> Result<(), String>;
}

impl Message for ServiceStatus {
    fn check(&self) -> Result<(), String> {
        validate_status(self).map(drop).map_err(|e| e.to_string())
    }
}

impl Message for TelemetryRecord {
    fn check(&self) -> Result<(), String> {
        validate_telemetry(self)
            .map(drop)
            .map_err(|e| e.to_string())
    }
}

fn type_name_of<T: Message>() -> &'static str {
    // SAFETY: reading the type name has no precondition; the function is
    // unsafe only to implement.
    unsafe { <T as ZeroCopySend>::type_name() }
}

/// The device's end of one crossing service.
pub trait DeviceEnd {
    /// The listener to wait on for new messages; none for a stream (polled).
    fn listener(&self) -> Option<&iceoryx2::port::listener::Listener<ipc::Service>>;
    /// Appends the messages that arrived since the last call to `out`, as
    /// bytes, at most one subscriber buffer's worth; returns how many.
    /// `node` is the one the end was opened on (a stream reopens on it when
    /// its publisher comes back).
    fn take(&self, node: &Node<ipc::Service>, out: &mut Vec<u8>) -> Result<usize, String>;
}

/// The remote's end of one crossing service.
pub trait RemoteEnd {
    /// Publishes the messages of one payload; returns how many. A payload
    /// that is not whole messages, has too many or any that fails its check
    /// is refused whole.
    fn publish_payload(&self, payload: &[u8]) -> Result<usize, RejectOrFail>;
}

/// Why a payload was not republished.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum RejectOrFail {
    #[error("payload of {got} bytes where a message has {want} and at most {max} may come")]
    WrongSize { got: usize, want: usize, max: usize },
    #[error("invalid message: {0}")]
    Invalid(String),
    #[error("publishing failed: {0}")]
    Publish(String),
}

impl RejectOrFail {
    /// Whether the payload was at fault (rather than this host's publisher).
    pub fn is_rejection(&self) -> bool {
        !matches!(self, RejectOrFail::Publish(_))
    }
}

/// The messages of `payload`, every one checked, or why it is refused.
pub fn decode<T: Message>(payload: &[u8], max_batch: usize) -> Result<Vec<T>, RejectOrFail> {
    let want = size_of::<T>();
    let wrong = || RejectOrFail::WrongSize {
        got: payload.len(),
        want,
        max: max_batch,
    };
    if payload.is_empty() || !payload.len().is_multiple_of(want) || payload.len() / want > max_batch
    {
        return Err(wrong());
    }
    let mut messages = Vec::with_capacity(payload.len() / want);
    for chunk in payload.chunks_exact(want) {
        let message = from_bytes::<T>(chunk).ok_or_else(wrong)?;
        message.check().map_err(RejectOrFail::Invalid)?;
        messages.push(message);
    }
    Ok(messages)
}

/// The message's bytes as they lie in shared memory.
pub fn as_bytes<T: Message>(message: &T) -> &[u8] {
    // SAFETY: `Message` types are repr(C) without implicit padding, so all
    // `size_of::<T>()` bytes are initialised; the slice borrows `message`.
    unsafe { core::slice::from_raw_parts((message as *const T).cast::<u8>(), size_of::<T>()) }
}

/// The message whose bytes are `bytes`, or `None` if the size differs.
pub fn from_bytes<T: Message>(bytes: &[u8]) -> Option<T> {
    (bytes.len() == size_of::<T>()).then(|| {
        // SAFETY: the length is checked, the read is unaligned-safe, and
        // every bit pattern is a value of a `Message` type.
        unsafe { core::ptr::read_unaligned(bytes.as_ptr().cast::<T>()) }
    })
}

#[cfg(test)]
#[path = "crossing_tests.rs"]
mod tests;
