//! The services that leave the device's host, and how one of their messages
//! becomes bytes on Zenoh and back. Only what [`CROSSING`] lists crosses, and
//! only from the device to the remote side: sensor samples, commands and
//! excitation profiles never leave the device's host.

use core::fmt::Debug;

use iceoryx2::prelude::{Node, ZeroCopySend, ipc};
use protocol::{LatestPublisher, LatestSubscriber, OpenError, ServiceStatus};

/// The services that cross, by the suffix after `{instance}/tendon/`, each
/// with its message type. Adding a service is one line here.
pub const CROSSING: &[Crossing] = &[Crossing::of::<ServiceStatus>("status")];

/// One service that crosses: its name and its message type's size and name,
/// with the two ends typed by that message.
#[derive(Clone, Copy)]
pub struct Crossing {
    /// `{instance}/tendon/{suffix}` is the iceoryx2 service.
    pub suffix: &'static str,
    /// The message's size [bytes]; every Zenoh payload must have it.
    pub size_bytes: usize,
    type_name: fn() -> &'static str,
    open_device: OpenEnd<dyn DeviceEnd>,
    open_remote: OpenEnd<dyn RemoteEnd>,
}

/// Opens one end of a crossing on a node, by the service's full name.
type OpenEnd<End> = fn(&Node<ipc::Service>, &str) -> Result<Box<End>, OpenError>;

impl Crossing {
    /// The crossing of the service `suffix`, which carries `T`.
    pub const fn of<T: Message>(suffix: &'static str) -> Self {
        Self {
            suffix,
            size_bytes: size_of::<T>(),
            type_name: type_name_of::<T>,
            open_device: open_device_end::<T>,
            open_remote: open_remote_end::<T>,
        }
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
pub trait Message: Debug + ZeroCopySend + Copy + 'static {}
impl Message for ServiceStatus {}

fn type_name_of<T: Message>() -> &'static str {
    // SAFETY: reading the type name has no precondition; the function is
    // unsafe only to implement.
    unsafe { <T as ZeroCopySend>::type_name() }
}

/// The device's end of one crossing service.
pub trait DeviceEnd {
    /// The listener to wait on for new messages.
    fn listener(&self) -> &iceoryx2::port::listener::Listener<ipc::Service>;
    /// The newest message as bytes, if one arrived; `buf` is reused.
    fn take_newest(&self, buf: &mut Vec<u8>) -> Result<bool, String>;
}

/// The remote's end of one crossing service.
pub trait RemoteEnd {
    /// Publishes `bytes`, which must be one message of the service's type.
    fn publish_bytes(&self, bytes: &[u8]) -> Result<(), RejectOrFail>;
}

/// Why a payload was not republished.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum RejectOrFail {
    #[error("payload of {got} bytes where a message has {want}")]
    WrongSize { got: usize, want: usize },
    #[error("publishing failed: {0}")]
    Publish(String),
}

struct DeviceSide<T: Message>(LatestSubscriber<T>);
struct RemoteSide<T: Message>(LatestPublisher<T>);

fn open_device_end<T: Message>(
    node: &Node<ipc::Service>,
    name: &str,
) -> Result<Box<dyn DeviceEnd>, OpenError> {
    Ok(Box::new(DeviceSide(protocol::open_latest_subscriber::<T>(
        node, name,
    )?)))
}

fn open_remote_end<T: Message>(
    node: &Node<ipc::Service>,
    name: &str,
) -> Result<Box<dyn RemoteEnd>, OpenError> {
    Ok(Box::new(RemoteSide(protocol::open_latest_publisher::<T>(
        node, name,
    )?)))
}

impl<T: Message> DeviceEnd for DeviceSide<T> {
    fn listener(&self) -> &iceoryx2::port::listener::Listener<ipc::Service> {
        self.0.listener()
    }

    fn take_newest(&self, buf: &mut Vec<u8>) -> Result<bool, String> {
        self.0.drain_wakeups().map_err(|e| format!("{e:?}"))?;
        match self.0.take_newest().map_err(|e| format!("{e:?}"))? {
            Some(message) => {
                buf.clear();
                buf.extend_from_slice(as_bytes(&message));
                Ok(true)
            }
            None => Ok(false),
        }
    }
}

impl<T: Message> RemoteEnd for RemoteSide<T> {
    fn publish_bytes(&self, bytes: &[u8]) -> Result<(), RejectOrFail> {
        let message = from_bytes::<T>(bytes).ok_or(RejectOrFail::WrongSize {
            got: bytes.len(),
            want: size_of::<T>(),
        })?;
        self.0
            .publish(message)
            .map(|_| ())
            .map_err(|e| RejectOrFail::Publish(e.to_string()))
    }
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
mod tests {
    use super::*;

    #[test]
    fn a_status_round_trips_bit_exactly() {
        let status = ServiceStatus {
            version: protocol::PROTOCOL_VERSION,
            cycles: 12_345,
            mass_estimate_kg: 71.25,
            excitation_prediction_rmse: f64::NAN,
            pid: 42,
            ..ServiceStatus::default()
        };
        let bytes = as_bytes(&status).to_vec();
        assert_eq!(bytes.len(), 152);
        let back = from_bytes::<ServiceStatus>(&bytes).unwrap();
        assert_eq!(as_bytes(&back), &bytes[..]);
        assert_eq!(back.cycles, 12_345);
        assert!(from_bytes::<ServiceStatus>(&bytes[..151]).is_none());
    }

    #[test]
    fn keys_carry_instance_service_and_type_version() {
        let status = CROSSING.iter().find(|c| c.suffix == "status").unwrap();
        assert_eq!(status.service_name("lab-3"), "lab-3/tendon/status");
        assert_eq!(
            status.key("lab-3"),
            "tendon/lab-3/status/tendon.ServiceStatus.v2"
        );
    }

    #[test]
    fn commands_and_samples_never_cross() {
        for c in CROSSING {
            assert!(
                !matches!(c.suffix, "sensor" | "command" | "profile"),
                "{}",
                c.suffix
            );
        }
    }
}
