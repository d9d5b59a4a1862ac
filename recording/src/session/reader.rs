//! Reads a session's `/tendon/sensor` channel into [`Row`]s: the samples a
//! replay feeds tendond, in the order they were recorded.

use std::collections::BTreeMap;

use serde_json::{Map, Value};

use super::{CHANNELS, CONFIGURATION_METADATA, Channel, SUMMARY_METADATA};
use crate::csv::{OutOfOrder, check_time};
use crate::mapping::{FIELDS, Field, Mapping};
use crate::{MAX_SPAN_S, Measurement, RecordingError, Row};

/// What a read found beside the rows: the messages of every channel, the
/// recorder's closing summary where the file has one, and where a file cut
/// short (a killed recorder) ends.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Recovered {
    /// Messages read, per [`Channel`] (in `Channel::ALL`'s order).
    pub messages: [u64; CHANNELS],
    /// The [`SUMMARY_METADATA`] record, if the recorder finished the file.
    pub summary: Option<BTreeMap<String, String>>,
    /// The [`CONFIGURATION_METADATA`] record: tendond's configuration and
    /// parameters in force when the file began, where it answered.
    pub configuration: Option<BTreeMap<String, String>>,
    /// Why the file ends early, if it does: it was read up to its last
    /// complete record, inside the chunk it was writing included.
    pub truncated: Option<String>,
}

impl Recovered {
    /// One line for a reader's stderr.
    pub fn describe(&self) -> String {
        let counts: Vec<String> = Channel::ALL
            .iter()
            .zip(self.messages)
            .filter(|(_, n)| *n > 0)
            .map(|(c, n)| format!("{n} on {}", c.topic()))
            .collect();
        let end = match &self.truncated {
            Some(why) => {
                format!("; the file is cut short ({why}): read up to its last complete record")
            }
            None => String::new(),
        };
        format!("messages: {}{end}", counts.join(", "))
    }
}

/// Reads the sensor channel of the MCAP session `bytes` with `mapping` (its
/// names are the sensor message's fields; `t_s` also reads `plant_time_s`),
/// at most `max_rows` rows. A file cut short is read up to its last complete
/// record and says so in [`Recovered::truncated`]; any other flaw is an
/// error naming the sensor message.
pub fn read_sensor_rows(
    bytes: &[u8],
    mapping: &Mapping,
    max_rows: usize,
) -> Result<(Vec<Row>, Recovered), RecordingError> {
    read_sensor_rows_from(bytes, mapping, max_rows)
}

/// [`read_sensor_rows`] from a reader (a file, read as the records need it).
pub fn read_sensor_rows_from(
    source: impl std::io::Read,
    mapping: &Mapping,
    max_rows: usize,
) -> Result<(Vec<Row>, Recovered), RecordingError> {
    let records = super::records::Records::new(source);
    let mut channels: BTreeMap<u16, Channel> = BTreeMap::new();
    let mut recovered = Recovered::default();
    let mut rows: Vec<Row> = Vec::new();
    for record in records {
        let record = match record {
            Ok(r) => r,
            // A writer killed while it wrote leaves a record, or the
            // chunk it was filling, unfinished: what came before stands.
            Err(e @ (mcap::McapError::UnexpectedEof | mcap::McapError::UnexpectedEoc)) => {
                recovered.truncated = Some(e.to_string());
                break;
            }
            Err(e) => return Err(mcap_error(e)),
        };
        match record {
            mcap::records::Record::Channel(c) => {
                if let Some(channel) = Channel::of_topic(&c.topic) {
                    channels.insert(c.id, channel);
                }
            }
            mcap::records::Record::Metadata(m) if m.name == SUMMARY_METADATA => {
                recovered.summary = Some(m.metadata);
            }
            mcap::records::Record::Metadata(m) if m.name == CONFIGURATION_METADATA => {
                recovered.configuration = Some(m.metadata);
            }
            mcap::records::Record::Message { header, data } => {
                let Some(&channel) = channels.get(&header.channel_id) else {
                    continue;
                };
                let n = &mut recovered.messages[channel.index()];
                *n += 1;
                if channel == Channel::Sensor {
                    let message = *n as usize;
                    if rows.len() == max_rows {
                        return Err(RecordingError::Message {
                            topic: Channel::Sensor.topic(),
                            message,
                            reason: format!("more than {max_rows} samples"),
                        });
                    }
                    let row = sensor_row(message, &data, mapping)?;
                    check_order(&rows, &row)?;
                    rows.push(row);
                }
            }
            _ => {}
        }
    }
    if rows.is_empty() {
        return Err(RecordingError::NoSensorMessages);
    }
    Ok((rows, recovered))
}

/// A message as read: its log time [ns] and its JSON object.
pub type Logged = (u64, Map<String, Value>);

/// Every message of `channel` in the MCAP session `bytes`, at most `max`,
/// as its log time [ns] and its JSON object, in file order. A file cut
/// short yields what it holds up to its last complete record.
pub fn read_channel(
    bytes: &[u8],
    channel: Channel,
    max: usize,
) -> Result<Vec<Logged>, RecordingError> {
    read_channel_from(bytes, channel, max)
}

/// [`read_channel`] from a reader (a file, read as the records need it).
pub fn read_channel_from(
    source: impl std::io::Read,
    channel: Channel,
    max: usize,
) -> Result<Vec<Logged>, RecordingError> {
    let records = super::records::Records::new(source);
    let mut ids: Vec<u16> = Vec::new();
    let mut messages = Vec::new();
    for record in records {
        let record = match record {
            Ok(r) => r,
            Err(mcap::McapError::UnexpectedEof | mcap::McapError::UnexpectedEoc) => break,
            Err(e) => return Err(mcap_error(e)),
        };
        match record {
            mcap::records::Record::Channel(c) if c.topic == channel.topic() => ids.push(c.id),
            mcap::records::Record::Message { header, data } if ids.contains(&header.channel_id) => {
                let message = messages.len() + 1;
                if message > max {
                    return Err(RecordingError::Message {
                        topic: channel.topic(),
                        message,
                        reason: format!("more than {max} messages"),
                    });
                }
                let object =
                    serde_json::from_slice(&data).map_err(|e| RecordingError::Message {
                        topic: channel.topic(),
                        message,
                        reason: format!("not a JSON object: {e}"),
                    })?;
                messages.push((header.log_time, object));
            }
            _ => {}
        }
    }
    Ok(messages)
}

fn mcap_error(e: mcap::McapError) -> RecordingError {
    RecordingError::Mcap(e.to_string())
}

/// One sensor message as a row; `message` counts the channel's messages
/// from 1.
fn sensor_row(message: usize, data: &[u8], mapping: &Mapping) -> Result<Row, RecordingError> {
    let bad = |reason: String| RecordingError::Message {
        topic: Channel::Sensor.topic(),
        message,
        reason,
    };
    let object: Map<String, Value> =
        serde_json::from_slice(data).map_err(|e| bad(format!("not a JSON object: {e}")))?;
    let mut values = [None; FIELDS];
    for (value, field) in values.iter_mut().zip(Field::ALL) {
        let mut names: Vec<&str> = mapping.names(field).iter().map(String::as_str).collect();
        if field == Field::Time {
            names.push("plant_time_s");
        }
        let Some((name, v)) = names.iter().find_map(|n| object.get(*n).map(|v| (*n, v))) else {
            if field.optional() {
                continue;
            }
            return Err(bad(format!("no field `{}`", names.join("` or `"))));
        };
        *value = Some(
            v.as_f64()
                .filter(|x| x.is_finite())
                .ok_or_else(|| bad(format!("field `{name}`: `{v}` is not a finite number")))?,
        );
    }
    let get = |f: Field| values[f as usize].unwrap_or(f64::NAN);
    let excitation = get(Field::Excitation);
    Ok(Row {
        line: message,
        measurement: Measurement {
            time_s: get(Field::Time),
            tendon_force_n: get(Field::TendonForce),
            mtu_length_m: get(Field::MtuLength),
            mtu_velocity_mps: get(Field::MtuVelocity),
            activation: values[Field::Activation as usize].unwrap_or(excitation),
            excitation,
            applied_actuator_force_n: get(Field::ActuatorForce),
        },
        commanded_actuator_force_n: values[Field::CommandedActuatorForce as usize],
    })
}

fn check_order(rows: &[Row], row: &Row) -> Result<(), RecordingError> {
    let (Some(first), Some(prev)) = (rows.first(), rows.last()) else {
        return Ok(());
    };
    let t_s = row.measurement.time_s;
    let previous_s = prev.measurement.time_s;
    let reason = match check_time(t_s, first.measurement.time_s, previous_s) {
        Ok(()) => return Ok(()),
        Err(OutOfOrder::GoesBack) => {
            format!("time {t_s} s goes back (the message before is at {previous_s} s)")
        }
        Err(OutOfOrder::SpanTooLong) => {
            format!("time {t_s} s is more than {MAX_SPAN_S} s (4 h) after the first sample")
        }
    };
    Err(RecordingError::Message {
        topic: Channel::Sensor.topic(),
        message: row.line,
        reason,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::session::{SessionWriter, WriteOptions};
    use protocol::{ActuatorCommand, SensorSample};

    /// A session of `n` samples whose floats need all 17 digits, and a
    /// command every tenth, in chunks of `chunk_bytes`.
    fn session(n: u64, chunk_bytes: u64) -> Vec<u8> {
        let options = WriteOptions {
            chunk_bytes,
            ..WriteOptions::default()
        };
        let mut w = SessionWriter::new(std::io::Cursor::new(Vec::new()), "test", options).unwrap();
        for i in 1..=n {
            let x = i as f64;
            w.sensor(&SensorSample {
                sequence: i,
                publish_mono_ns: i * 1_000_000,
                plant_time_s: x * 1e-3,
                tendon_force_n: 1000.0 + (x * 0.1).sin() / 3.0,
                mtu_length_m: 0.3 + 1e-17 * x,
                mtu_velocity_mps: -(x.sqrt()) * 1e-8,
                activation: 1.0 / (x + 2.0),
                excitation: 0.1 + x / 7.0e4,
                applied_actuator_force_n: x / 3.0,
                ..SensorSample::default()
            })
            .unwrap();
            if i % 10 == 0 {
                w.command(&ActuatorCommand {
                    publish_mono_ns: i * 1_000_000 + 1,
                    ..ActuatorCommand::default()
                })
                .unwrap();
            }
        }
        w.finish().unwrap().into_inner()
    }

    #[test]
    fn every_float_reads_back_bit_for_bit() {
        let bytes = session(500, 64 * 1024);
        let (rows, recovered) = read_sensor_rows(&bytes, &Mapping::device(), 1000).unwrap();
        assert_eq!(rows.len(), 500);
        assert_eq!(recovered.messages[Channel::Command.index()], 50);
        assert!(recovered.truncated.is_none());
        let x = 77.0f64;
        let m = rows[76].measurement;
        assert_eq!(
            m.tendon_force_n.to_bits(),
            (1000.0 + (x * 0.1).sin() / 3.0).to_bits()
        );
        assert_eq!(m.mtu_velocity_mps.to_bits(), (-(x.sqrt()) * 1e-8).to_bits());
        assert_eq!(m.activation.to_bits(), (1.0 / (x + 2.0)).to_bits());
        assert_eq!(rows[76].line, 77);
    }

    #[test]
    fn a_file_cut_short_reads_up_to_its_last_complete_chunk() {
        let bytes = session(5000, 16 * 1024);
        for cut in [bytes.len() / 2, bytes.len() - 40] {
            let (rows, recovered) =
                read_sensor_rows(&bytes[..cut], &Mapping::device(), 10_000).unwrap();
            assert!(recovered.truncated.is_some(), "cut at {cut}");
            assert!(!rows.is_empty() && rows.len() <= 5000);
            assert!(recovered.describe().contains("cut short"));
        }
    }

    #[test]
    fn bad_files_are_refused_naming_what_is_wrong() {
        let e = read_sensor_rows(b"not an mcap file", &Mapping::device(), 10).unwrap_err();
        assert!(e.to_string().starts_with("not a readable MCAP file"), "{e}");
        let bytes = session(20, 1024);
        let e = read_sensor_rows(&bytes, &Mapping::device(), 10).unwrap_err();
        assert_eq!(
            e.to_string(),
            "message 11 on /tendon/sensor: more than 10 samples"
        );
        let force = Mapping::device().with(Field::TendonForce, &["force"]);
        let e = read_sensor_rows(&bytes, &force, 100).unwrap_err();
        assert_eq!(
            e.to_string(),
            "message 1 on /tendon/sensor: no field `force`"
        );
    }
}
