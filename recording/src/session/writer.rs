//! Writes a session: [`SessionWriter`] over any seekable sink (a file, a
//! buffer), a channel registered at its first message.

use std::collections::BTreeMap;
use std::io::{Seek, Write};

use protocol::{ActuatorCommand, ExcitationProfile, SensorSample, ServiceStatus, TelemetryRecord};
use serde::Serialize;

use super::{CHANNELS, Channel, MESSAGE_ENCODING, SCHEMA_ENCODING, SettingsChange, schema_of};

/// How a session file is chunked.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct WriteOptions {
    /// Uncompressed bytes per chunk. A chunk is what a killed writer can
    /// lose: 256 KiB is some half a second of a live session.
    pub chunk_bytes: u64,
    /// zstd level (0 = zstd's default, 3).
    pub zstd_level: u32,
}

impl Default for WriteOptions {
    fn default() -> Self {
        Self {
            chunk_bytes: 256 * 1024,
            zstd_level: 0,
        }
    }
}

/// A session being written. Every `write_*` encodes into one reused buffer;
/// a full chunk is compressed and written by the call that fills it, on the
/// caller's thread (zstd gets no worker threads of its own, so a recorder's
/// CPU is one thread's).
pub struct SessionWriter<W: Write + Seek> {
    mcap: mcap::Writer<W>,
    channel_ids: [Option<u16>; CHANNELS],
    messages: [u64; CHANNELS],
    json: Vec<u8>,
}

/// Why a session could not be written.
#[derive(Debug, thiserror::Error)]
pub enum WriteError {
    #[error("MCAP: {0}")]
    Mcap(#[from] mcap::McapError),
    #[error("JSON: {0}")]
    Json(#[from] serde_json::Error),
}

impl<W: Write + Seek> SessionWriter<W> {
    /// Starts a session on `sink`, the MCAP header naming `library` (e.g.
    /// `tendon-record 0.1.0`).
    pub fn new(sink: W, library: &str, options: WriteOptions) -> Result<Self, WriteError> {
        let mcap = mcap::WriteOptions::new()
            .profile("")
            .library(library)
            .compression(Some(mcap::Compression::Zstd))
            .compression_level(options.zstd_level)
            .compression_threads(0)
            .chunk_size(Some(options.chunk_bytes))
            .create(sink)?;
        Ok(Self {
            mcap,
            channel_ids: [None; CHANNELS],
            messages: [0; CHANNELS],
            json: Vec::with_capacity(4096),
        })
    }

    pub fn sensor(&mut self, s: &SensorSample) -> Result<(), WriteError> {
        self.write(Channel::Sensor, s, s.publish_mono_ns)
    }

    pub fn command(&mut self, c: &ActuatorCommand) -> Result<(), WriteError> {
        self.write(Channel::Command, c, c.publish_mono_ns)
    }

    pub fn status(&mut self, s: &ServiceStatus) -> Result<(), WriteError> {
        self.write(Channel::Status, s, s.publish_mono_ns)
    }

    /// A telemetry record has no publish stamp of its own: it is logged at
    /// its command's.
    pub fn telemetry(&mut self, t: &TelemetryRecord) -> Result<(), WriteError> {
        self.write(Channel::Telemetry, t, t.command.publish_mono_ns)
    }

    pub fn profile(&mut self, p: &ExcitationProfile) -> Result<(), WriteError> {
        self.write(Channel::Profile, p, p.publish_mono_ns)
    }

    /// A live change, logged when the recorder saw it.
    pub fn settings(&mut self, change: &SettingsChange) -> Result<(), WriteError> {
        self.write(Channel::Settings, change, change.observed_mono_ns)
    }

    /// A metadata record (`name`, then key-value pairs).
    pub fn metadata(
        &mut self,
        name: &str,
        entries: BTreeMap<String, String>,
    ) -> Result<(), WriteError> {
        self.mcap.write_metadata(&mcap::records::Metadata {
            name: name.to_owned(),
            metadata: entries,
        })?;
        Ok(())
    }

    /// Messages written on `channel` so far.
    pub fn messages(&self, channel: Channel) -> u64 {
        self.messages[channel.index()]
    }

    /// Writes the last chunk, the summary and the footer: a file that every
    /// reader opens whole. Returns the sink.
    pub fn finish(mut self) -> Result<W, WriteError> {
        self.mcap.finish()?;
        Ok(self.mcap.into_inner())
    }

    fn write<T: Serialize + Default>(
        &mut self,
        channel: Channel,
        message: &T,
        log_time_ns: u64,
    ) -> Result<(), WriteError> {
        let channel_id = match self.channel_ids[channel.index()] {
            Some(id) => id,
            None => self.add_channel::<T>(channel)?,
        };
        self.json.clear();
        serde_json::to_writer(&mut self.json, message)?;
        let n = &mut self.messages[channel.index()];
        *n += 1;
        self.mcap.write_to_known_channel(
            &mcap::records::MessageHeader {
                channel_id,
                // MCAP's sequence is 32 bits; it wraps after 49 days at 1 kHz.
                sequence: *n as u32,
                log_time: log_time_ns,
                publish_time: log_time_ns,
            },
            &self.json,
        )?;
        Ok(())
    }

    fn add_channel<T: Serialize + Default>(&mut self, channel: Channel) -> Result<u16, WriteError> {
        let example = serde_json::to_value(T::default())?;
        let schema = serde_json::to_vec(&schema_of(channel.schema_name(), &example))?;
        let schema_id = self
            .mcap
            .add_schema(channel.schema_name(), SCHEMA_ENCODING, &schema)?;
        let id = self.mcap.add_channel(
            schema_id,
            channel.topic(),
            MESSAGE_ENCODING,
            &BTreeMap::new(),
        )?;
        self.channel_ids[channel.index()] = Some(id);
        Ok(id)
    }
}
