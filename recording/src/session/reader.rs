//! Reads a session's `/tendon/sensor` channel into [`Row`]s: the samples a
//! replay feeds tendond, in the order they were recorded.

use std::collections::BTreeMap;

use serde_json::{Map, Value};

use super::{CHANNELS, Channel, SUMMARY_METADATA};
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
    /// Why the file ends early, if it does: it was read up to its last
    /// complete record (of a live recording, its last complete chunk).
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
                format!("; the file is cut short ({why}): recovered up to its last complete chunk")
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
    let records = mcap::read::ChunkFlattener::new(bytes).map_err(mcap_error)?;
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

fn mcap_error(e: mcap::McapError) -> RecordingError {
    RecordingError::Mcap(e.to_string())
}

/// One sensor message as a row; `message` counts the channel's messages
/// from 1.
fn sensor_row(message: usize, data: &[u8], mapping: &Mapping) -> Result<Row, RecordingError> {
    let bad = |reason: String| RecordingError::Message { message, reason };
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
    let reason = if t_s < prev.measurement.time_s {
        format!(
            "time {t_s} s goes back (the message before is at {} s)",
            prev.measurement.time_s
        )
    } else if t_s - first.measurement.time_s > MAX_SPAN_S {
        format!("time {t_s} s is more than {MAX_SPAN_S} s (4 h) after the first sample")
    } else {
        return Ok(());
    };
    Err(RecordingError::Message {
        message: row.line,
        reason,
    })
}
