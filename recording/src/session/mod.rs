//! A session as MCAP: one channel per service of the protocol, each message
//! JSON with a JSON Schema, in zstd-compressed chunks. `tendon-record`
//! writes it from a running instance, `plant-sim simulate --trace x.mcap`
//! from an offline run, and [`read_sensor_rows`] reads it back.
//!
//! Why JSON Schema + JSON: Foxglove, PlotJuggler and Python's `mcap` read it
//! with their own decoders and no schema compiler; a field keeps the
//! protocol's name (`tendon_force_n`), and a float keeps every bit (serde
//! writes the shortest text that parses back to the same f64), so a replay
//! of a recording commands what a replay of its CSV commands. NaN, which
//! JSON lacks, is written `null`. zstd takes the text to some 15 % of its
//! size.

mod reader;
mod schema;
mod writer;

pub use reader::{Logged, Recovered, read_channel, read_sensor_rows};
pub use schema::schema_of;
pub use writer::{SessionWriter, WriteError, WriteOptions};

/// MCAP's name for the message encoding of every channel.
pub const MESSAGE_ENCODING: &str = "json";
/// MCAP's name for the schema encoding of every channel.
pub const SCHEMA_ENCODING: &str = "jsonschema";

/// A channel of a session: one per service of the protocol.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Channel {
    /// `SensorSample`, the device's 1 kHz measurements.
    Sensor,
    /// `ActuatorCommand`, tendond's answer to each decision tick.
    Command,
    /// `ServiceStatus`, tendond's health once a second.
    Status,
    /// `TelemetryRecord`, every answered tick with the prediction.
    Telemetry,
    /// `ExcitationProfile`, the oracle of the paper's protocol (where it runs).
    Profile,
}

/// How many channels a session has.
pub const CHANNELS: usize = 5;

impl Channel {
    pub const ALL: [Channel; CHANNELS] = [
        Channel::Sensor,
        Channel::Command,
        Channel::Status,
        Channel::Telemetry,
        Channel::Profile,
    ];

    /// The MCAP topic.
    pub fn topic(self) -> &'static str {
        match self {
            Channel::Sensor => "/tendon/sensor",
            Channel::Command => "/tendon/command",
            Channel::Status => "/tendon/status",
            Channel::Telemetry => "/tendon/telemetry",
            Channel::Profile => "/tendon/profile",
        }
    }

    /// The schema's name: the message's iceoryx2 type name, version included.
    pub fn schema_name(self) -> &'static str {
        match self {
            Channel::Sensor => "tendon.SensorSample.v2",
            Channel::Command => "tendon.ActuatorCommand.v2",
            Channel::Status => "tendon.ServiceStatus.v2",
            Channel::Telemetry => "tendon.TelemetryRecord.v2",
            Channel::Profile => "tendon.ExcitationProfile.v2",
        }
    }

    /// The channel of `topic`, if it is one of a session's.
    pub fn of_topic(topic: &str) -> Option<Channel> {
        Channel::ALL.into_iter().find(|c| c.topic() == topic)
    }

    pub(crate) fn index(self) -> usize {
        self as usize
    }
}

/// The metadata record that describes the session (instance, host,
/// versions, configuration), written first.
pub const SESSION_METADATA: &str = "tendon.session";
/// The metadata record that closes a file: counts, gaps, why it ended.
pub const SUMMARY_METADATA: &str = "tendon.recording";
