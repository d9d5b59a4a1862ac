//! The services that leave the device's host, and how their messages become
//! bytes on Zenoh and back. Only what [`CROSSING`] lists crosses, and only
//! from the device to the remote side: sensor samples, commands and
//! excitation profiles never leave the device's host.
//!
//! A Zenoh payload is one or more whole messages back to back (a latest-value
//! service sends one, a stream up to [`STREAM_BATCH`]); the remote side
//! refuses a payload of any other size, or with any message that fails the
//! checks the local reader of that service applies.

use iceoryx2::prelude::{Node, ZeroCopySend, ipc};
use protocol::{OpenError, ServiceStatus, TelemetryRecord};

use crate::ends;
pub use crate::message::{
    DeviceEnd, Message, RejectOrFail, RemoteEnd, STREAM_BATCH, as_bytes, decode, from_bytes,
};

/// The services that cross, by the suffix after `{instance}/tendon/`, each
/// with its message type. Adding a service is one line here.
pub const CROSSING: &[Crossing] = &[
    Crossing::latest::<ServiceStatus>("status"),
    Crossing::stream::<TelemetryRecord>("telemetry"),
];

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

fn type_name_of<T: Message>() -> &'static str {
    // SAFETY: reading the type name has no precondition; the function is
    // unsafe only to implement.
    unsafe { <T as ZeroCopySend>::type_name() }
}

#[cfg(test)]
#[path = "crossing_tests.rs"]
mod tests;
