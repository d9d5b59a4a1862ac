//! `simulate --trace x.mcap`: an offline run written as a recorded device
//! session (docs/recordings.md), so that it opens, replays and plots as a
//! live one does. The sensor channel carries what the controller measured
//! at every sample; the command channel every decision. An offline run has
//! no clock: every stamp is the plant time in nanoseconds, and the status
//! and telemetry channels (tendond's) are absent.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::Path;

use control::Measurement;
use protocol::{ActuatorCommand, PROTOCOL_VERSION, SensorSample, command_flags, timeline};
use recording::session::{SESSION_METADATA, SUMMARY_METADATA, SessionWriter, WriteOptions};

use crate::closed_loop::Decision;

/// An offline run being written; the first write error is kept and
/// reported by [`OfflineSession::finish`] (the run itself goes on).
pub struct OfflineSession {
    writer: SessionWriter<BufWriter<File>>,
    sequence: u64,
    decisions: u64,
    decision_sequence: u64,
    error: Option<String>,
}

/// The plant time `t_s` as a stamp.
fn stamp_ns(t_s: f64) -> u64 {
    (t_s * 1e9).round().max(0.0) as u64
}

impl OfflineSession {
    /// Creates `path`, its session metadata naming the command line.
    pub fn create(path: &Path) -> std::io::Result<Self> {
        let file = BufWriter::new(File::create(path)?);
        let library = format!("plant-sim {}", env!("CARGO_PKG_VERSION"));
        let mut writer = SessionWriter::new(file, &library, WriteOptions::default())
            .map_err(std::io::Error::other)?;
        let mut meta = BTreeMap::new();
        meta.insert("source".into(), "plant-sim simulate (offline)".into());
        meta.insert(
            "command_line".into(),
            std::env::args().collect::<Vec<_>>().join(" "),
        );
        meta.insert("protocol_version".into(), PROTOCOL_VERSION.to_string());
        meta.insert("stamps".into(), "plant time [ns]".into());
        writer
            .metadata(SESSION_METADATA, meta)
            .map_err(std::io::Error::other)?;
        Ok(Self {
            writer,
            sequence: 0,
            decisions: 0,
            decision_sequence: 0,
            error: None,
        })
    }

    /// The sample the controller got, as the device would publish it.
    pub fn sample(&mut self, m: &Measurement, decision: bool) {
        self.sequence += 1;
        if decision {
            self.decision_sequence = self.sequence;
        }
        let t_ns = stamp_ns(m.time_s);
        let sample = SensorSample {
            version: PROTOCOL_VERSION,
            is_decision_tick: u8::from(decision),
            timeline: timeline::DEVICE,
            sequence: self.sequence,
            plant_session: 1,
            tick: self.decisions,
            tick_mono_ns: t_ns,
            publish_mono_ns: t_ns,
            ..SensorSample::of_measurement(m)
        };
        let written = self.writer.sensor(&sample);
        self.keep(written);
    }

    /// The controller's answer to the last decision sample.
    pub fn decision(&mut self, d: &Decision) {
        let t_ns = stamp_ns(d.t_s);
        let command = ActuatorCommand {
            version: PROTOCOL_VERSION,
            status: wire::status_byte(d.mode),
            flags: if d.triggered {
                command_flags::TRIGGERED
            } else {
                0
            },
            answers_sequence: self.decision_sequence,
            plant_session: 1,
            tick: self.decisions,
            sample_publish_mono_ns: t_ns,
            received_mono_ns: t_ns,
            publish_mono_ns: t_ns,
            actuator_force_n: d.actuator_force_n,
            predicted_peak_n: d.predicted_peak_n,
            // Not among what an offline decision reports.
            predicted_peak_after_s: f64::NAN,
            solve_time_ns: (d.update_time_us * 1e3).round().max(0.0) as u64,
            horizon_steps: d.horizon_steps,
            interior_point_iterations: 0,
            ..ActuatorCommand::default()
        };
        self.decisions += 1;
        let written = self.writer.command(&command);
        self.keep(written);
    }

    fn keep(&mut self, written: Result<(), recording::session::WriteError>) {
        if let (Err(e), None) = (written, &self.error) {
            self.error = Some(e.to_string());
        }
    }

    /// Closes the file; the first error of the whole run, if any.
    pub fn finish(mut self) -> Result<(), String> {
        if let Some(e) = self.error.take() {
            return Err(e);
        }
        let mut summary = BTreeMap::new();
        summary.insert("messages /tendon/sensor".into(), self.sequence.to_string());
        summary.insert(
            "messages /tendon/command".into(),
            self.decisions.to_string(),
        );
        summary.insert("ended".into(), "the run's last step".into());
        self.writer
            .metadata(SUMMARY_METADATA, summary)
            .map_err(|e| e.to_string())?;
        let mut file = self.writer.finish().map_err(|e| e.to_string())?;
        std::io::Write::flush(&mut file).map_err(|e| e.to_string())
    }
}
