//! What crosses, as bytes: the messages that may cross, their encoding in a
//! Zenoh payload (one or more whole messages back to back, at most
//! [`STREAM_BATCH`] of a stream) and checked decoding, and the two ends'
//! traits that [`crate::ends`] implements for each kind of service.

use core::fmt::Debug;

use iceoryx2::prelude::{Node, ZeroCopySend, ipc};
use protocol::{ServiceStatus, TelemetryRecord, validate_status, validate_telemetry};

/// Messages of a stream in one Zenoh payload at the most: 32 telemetry
/// records are 15 kB, a third of a second of a 100 Hz stream.
pub const STREAM_BATCH: usize = 32;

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
