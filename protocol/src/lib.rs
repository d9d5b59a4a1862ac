//! What `tendond` and `plant-sim` say to each other: the message types, the
//! service names, how both ends open the services, and how a receiver checks
//! what arrives. Nothing else lives here.
//!
//! Every message is `#[repr(C)]`, fixed size, `ZeroCopySend` with an explicit
//! type name, and starts with [`PROTOCOL_VERSION`]. Stamps are CLOCK_MONOTONIC
//! nanoseconds (`rt::clock::monotonic_ns`), so each process can measure
//! cross-process latency against the other's stamps.
//!
//! ```no_run
//! use protocol::*;
//! use rt::clock::monotonic_ns;
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let names = ServiceNames::new("default")?;           // "default/tendon/sensor", ...
//! let node = create_node("plant-sim", &IpcOptions::from_env())?;
//! let sensor = open_latest_publisher::<SensorSample>(&node, &names.sensor)?;
//! let command = open_latest_subscriber::<ActuatorCommand>(&node, &names.command)?;
//! sensor.publish(SensorSample { version: PROTOCOL_VERSION, sequence: 1,
//!                               publish_mono_ns: monotonic_ns(), ..Default::default() })?;
//! // attach `command.listener()` to a WaitSet, then on wake-up:
//! command.drain_wakeups()?;
//! if let Some(c) = command.take_newest()? { let _ = c.actuator_force_n; }
//! # Ok(()) }
//! ```
#![deny(unsafe_code)]

#[doc(hidden)]
pub mod fuzzing;
pub mod ipc;
mod measured;
pub mod messages;
pub mod mode;
pub mod names;
pub mod orphans;
pub mod peer;
pub mod stream;
pub mod validate;

pub use ipc::{
    IpcConfigError, IpcOptions, LatestPublisher, LatestSubscriber, MESSAGE_QUEUE, OpenError,
    PublishError, SENSOR_BUFFER, WaitError, cleanup_dead_nodes, create_node, iceoryx2_config,
    open_latest_publisher, open_latest_subscriber, open_queue_subscriber, shm_prefix,
};
pub use measurement::Measurement;
pub use messages::{
    ActuatorCommand, ExcitationProfile, PROFILE_HOPS, PROTOCOL_VERSION, PlantLink, ProfileHop,
    SensorSample, ServiceStatus, TELEMETRY_PREDICTION_POINTS, TelemetryRecord, command_flags,
    timeline,
};
pub use mode::{CommandMode, UnknownMode};
pub use names::{DEFAULT_INSTANCE, InstanceNameError, ServiceNames, validate_instance};
pub use peer::{IdentifyError, PeerIdentity, PolicyViolation, PublisherPolicy, identify_publisher};
pub use stream::{
    STREAM_BUFFER, StreamPublisher, StreamSubscriber, SubscribeError, open_stream_publisher,
    open_stream_subscriber,
};
pub use validate::{
    CommandError, CommandLimits, ProfileError, SampleError, SampleLimits, SequenceEvent,
    SequenceTracker, StatusError, TelemetryError, check_sample_contents, validate_command,
    validate_profile, validate_sample, validate_status, validate_telemetry,
};
