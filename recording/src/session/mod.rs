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
mod records;
mod schema;
mod writer;

pub use reader::{
    Logged, Recovered, read_channel, read_channel_from, read_sensor_rows, read_sensor_rows_from,
};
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
    /// [`SettingsChange`]: a live change tendond applied (`tendond set`).
    Settings,
}

/// How many channels a session has.
pub const CHANNELS: usize = 6;

/// A live change as a recorder saw it: the settings in force after it and
/// the decision tick from which they applied.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct SettingsChange {
    /// When the recorder learnt of it (CLOCK_MONOTONIC), at most a poll
    /// period after it applied.
    pub observed_mono_ns: u64,
    /// The tick from which the change applied (null: before any tick).
    pub tick: Option<u64>,
    /// Changes tendond has applied since it started; a step of more than
    /// one means changes came faster than the recorder asked.
    pub changes_applied: u64,
    /// Every settable key's value in force after the change.
    pub settings: serde_json::Map<String, serde_json::Value>,
}

impl Channel {
    pub const ALL: [Channel; CHANNELS] = [
        Channel::Sensor,
        Channel::Command,
        Channel::Status,
        Channel::Telemetry,
        Channel::Profile,
        Channel::Settings,
    ];

    /// The MCAP topic.
    pub fn topic(self) -> &'static str {
        match self {
            Channel::Sensor => "/tendon/sensor",
            Channel::Command => "/tendon/command",
            Channel::Status => "/tendon/status",
            Channel::Telemetry => "/tendon/telemetry",
            Channel::Profile => "/tendon/profile",
            Channel::Settings => "/tendon/settings",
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
            Channel::Settings => "tendon.SettingsChange",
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
/// The metadata record of tendond's configuration and parameters in force
/// when the file began (TOML texts), and its version.
pub const CONFIGURATION_METADATA: &str = "tendon.configuration";
/// The metadata record that closes a file: counts, gaps, why it ended.
pub const SUMMARY_METADATA: &str = "tendon.recording";
