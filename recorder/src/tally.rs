//! What a recording holds against what was published: per channel the
//! messages written, and the gaps each channel's own counters reveal.

use std::collections::BTreeMap;

use protocol::{ActuatorCommand, SensorSample, ServiceStatus, TelemetryRecord};
use recording::session::{CHANNELS, Channel};

/// The counts of a recording so far.
#[derive(Debug, Clone, Default)]
pub struct Tally {
    pub messages: [u64; CHANNELS],
    /// Samples missing between recorded ones of one plant session
    /// (`sequence` counts every published sample).
    pub sensor_gaps: u64,
    /// Plant sessions seen (a new `plant_session` stamp).
    pub plant_sessions: u64,
    /// Samples a plant session published before the recording saw its
    /// first (that sample's `sequence` less one).
    pub sensor_before_start: u64,
    /// Samples whose `sequence` did not rise (a restarted or faulty device).
    pub sensor_out_of_order: u64,
    last_sample: Option<(u64, u64)>,
    /// Telemetry records missing between recorded ones (`cycles` counts
    /// every answered tick), less those tendond itself could not hand off.
    pub telemetry_gaps: u64,
    /// Records tendond could not hand off to its telemetry publisher.
    pub telemetry_dropped_by_tendond: u64,
    last_telemetry: Option<(u64, u64)>,
    /// tendond's `commands_published` at the first and the last status
    /// recorded, and the commands recorded with a publish stamp between
    /// the two statuses' stamps.
    status_window: Option<StatusWindow>,
}

#[derive(Debug, Clone, Copy)]
struct StatusWindow {
    first_ns: u64,
    first_published: u64,
    last_ns: u64,
    last_published: u64,
    recorded_between: u64,
    /// Recorded after the last status: counted once the next one comes.
    pending: u64,
}

impl Tally {
    pub fn sensor(&mut self, s: &SensorSample) {
        self.count(Channel::Sensor);
        match self.last_sample {
            Some((session, last)) if session == s.plant_session => {
                if s.sequence > last {
                    self.sensor_gaps += s.sequence - last - 1;
                } else {
                    self.sensor_out_of_order += 1;
                }
            }
            _ => {
                self.plant_sessions += 1;
                self.sensor_before_start += s.sequence.saturating_sub(1);
            }
        }
        self.last_sample = Some((s.plant_session, s.sequence));
    }

    pub fn command(&mut self, c: &ActuatorCommand) {
        self.count(Channel::Command);
        if let Some(w) = &mut self.status_window
            && c.publish_mono_ns > w.last_ns
        {
            w.pending += 1;
        }
    }

    pub fn status(&mut self, s: &ServiceStatus) {
        self.count(Channel::Status);
        match &mut self.status_window {
            None => {
                self.status_window = Some(StatusWindow {
                    first_ns: s.publish_mono_ns,
                    first_published: s.commands_published,
                    last_ns: s.publish_mono_ns,
                    last_published: s.commands_published,
                    recorded_between: 0,
                    pending: 0,
                });
            }
            Some(w) => {
                w.last_ns = s.publish_mono_ns;
                w.last_published = s.commands_published;
                w.recorded_between += std::mem::take(&mut w.pending);
            }
        }
    }

    pub fn telemetry(&mut self, t: &TelemetryRecord) {
        self.count(Channel::Telemetry);
        if let Some((cycles, dropped)) = self.last_telemetry
            && t.cycles > cycles
        {
            let dropped_here = t.telemetry_dropped.saturating_sub(dropped);
            self.telemetry_dropped_by_tendond += dropped_here;
            self.telemetry_gaps += (t.cycles - cycles - 1).saturating_sub(dropped_here);
        }
        self.last_telemetry = Some((t.cycles, t.telemetry_dropped));
    }

    pub fn count(&mut self, channel: Channel) {
        self.messages[channel_index(channel)] += 1;
    }

    /// Commands tendond counted as published between the first and the
    /// last status recorded, and the commands recorded in that window; the
    /// two are equal when nothing was lost (a command published in the
    /// instant a status was taken may fall on either side).
    pub fn command_check(&self) -> Option<(u64, u64)> {
        let w = self.status_window?;
        (w.last_ns > w.first_ns).then(|| {
            (
                w.last_published.saturating_sub(w.first_published),
                w.recorded_between,
            )
        })
    }

    /// The counts as a metadata record.
    pub fn entries(&self) -> BTreeMap<String, String> {
        let mut m = BTreeMap::new();
        for c in Channel::ALL {
            m.insert(
                format!("messages {}", c.topic()),
                self.messages[channel_index(c)].to_string(),
            );
        }
        m.insert("sensor_gaps".into(), self.sensor_gaps.to_string());
        m.insert(
            "sensor_out_of_order".into(),
            self.sensor_out_of_order.to_string(),
        );
        m.insert("plant_sessions".into(), self.plant_sessions.to_string());
        m.insert(
            "sensor_before_start".into(),
            self.sensor_before_start.to_string(),
        );
        m.insert("telemetry_gaps".into(), self.telemetry_gaps.to_string());
        m.insert(
            "telemetry_dropped_by_tendond".into(),
            self.telemetry_dropped_by_tendond.to_string(),
        );
        if let Some((published, recorded)) = self.command_check() {
            m.insert(
                "commands_published_in_status_window".into(),
                published.to_string(),
            );
            m.insert(
                "commands_recorded_in_status_window".into(),
                recorded.to_string(),
            );
        }
        m
    }
}

fn channel_index(c: Channel) -> usize {
    Channel::ALL.iter().position(|x| *x == c).unwrap_or(0)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(session: u64, sequence: u64) -> SensorSample {
        SensorSample {
            plant_session: session,
            sequence,
            ..Default::default()
        }
    }

    #[test]
    fn missing_sequences_are_gaps_and_a_new_session_is_not() {
        let mut t = Tally::default();
        for (session, seq) in [(7, 1), (7, 2), (7, 5), (9, 4), (9, 5), (9, 5)] {
            t.sensor(&sample(session, seq));
        }
        assert_eq!(t.sensor_gaps, 2);
        assert_eq!(t.sensor_before_start, 3);
        assert_eq!(t.plant_sessions, 2);
        assert_eq!(t.sensor_out_of_order, 1);
        assert_eq!(t.messages[0], 6);
    }

    #[test]
    fn telemetry_gaps_exclude_what_tendond_dropped_itself() {
        let mut t = Tally::default();
        let rec = |cycles, dropped| TelemetryRecord {
            cycles,
            telemetry_dropped: dropped,
            ..Default::default()
        };
        for (c, d) in [(1, 0), (2, 0), (5, 1), (6, 1)] {
            t.telemetry(&rec(c, d));
        }
        assert_eq!((t.telemetry_gaps, t.telemetry_dropped_by_tendond), (1, 1));
    }

    #[test]
    fn commands_are_checked_against_the_status_counter() {
        let mut t = Tally::default();
        let status = |ns, published| ServiceStatus {
            publish_mono_ns: ns,
            commands_published: published,
            ..Default::default()
        };
        let command = |ns| ActuatorCommand {
            publish_mono_ns: ns,
            ..Default::default()
        };
        t.command(&command(5));
        t.status(&status(10, 100));
        for ns in [11, 12, 13] {
            t.command(&command(ns));
        }
        t.status(&status(20, 103));
        t.command(&command(21));
        assert_eq!(t.command_check(), Some((3, 3)));
    }
}
