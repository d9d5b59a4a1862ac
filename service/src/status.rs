//! Health counters shared by the control thread (single writer, relaxed
//! atomics) with the housekeeping thread that publishes them once a second,
//! and the `tendond status` client.

use std::sync::atomic::{AtomicU8, AtomicU64, Ordering::Relaxed};
use std::time::Duration;

use protocol::{
    IpcOptions, PROTOCOL_VERSION, PlantLink, ServiceNames, ServiceStatus, create_node,
    open_latest_subscriber, validate_status,
};

/// What the control thread counts. Written only by it; read by anyone.
#[derive(Debug, Default)]
pub struct SharedCounters {
    pub cycles: AtomicU64,
    pub samples_received: AtomicU64,
    pub commands_published: AtomicU64,
    pub publish_errors: AtomicU64,
    pub deadline_misses: AtomicU64,
    pub rejected_samples: AtomicU64,
    pub fallbacks: AtomicU64,
    pub solver_failures: AtomicU64,
    pub sensor_timeouts: AtomicU64,
    /// Sensor deadlines forgiven once because this thread woke late itself.
    pub deadline_graces: AtomicU64,
    /// Ticks answered from a later sample because their decision sample was overwritten.
    pub catch_up_answers: AtomicU64,
    pub plant_lost_events: AtomicU64,
    pub plant_sessions: AtomicU64,
    pub profiles_applied: AtomicU64,
    pub profiles_rejected: AtomicU64,
    pub wait_errors: AtomicU64,
    pub anti_spin_sleeps: AtomicU64,
    /// Samples found in shared memory by a recheck or a deadline's wake-up
    /// rather than by their own notification (a lost wake-up).
    pub unnotified_samples: AtomicU64,
    /// Reads of the sensor subscriber that failed (iceoryx2's receive).
    pub receive_errors: AtomicU64,
    /// Telemetry records the control thread could not hand off (its ring
    /// to the publisher thread was full).
    pub telemetry_dropped: AtomicU64,
    /// Turns of the control loop (every wake-up): the loop's sign of life,
    /// which the systemd watchdog is fed from.
    pub loop_turns: AtomicU64,
    pub plant_state: AtomicU8,
    pub last_mode: AtomicU8,
    /// [`crate::record::reject_code`] of the newest rejection.
    pub last_reject: AtomicU8,
    /// f64 bits of the controller's mass estimate and of the prediction RMSE.
    pub mass_estimate_kg_bits: AtomicU64,
    pub excitation_prediction_rmse_bits: AtomicU64,
}

/// A plain copy of the counters at one instant.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct CounterSnapshot {
    pub cycles: u64,
    pub samples_received: u64,
    pub commands_published: u64,
    pub publish_errors: u64,
    pub deadline_misses: u64,
    pub rejected_samples: u64,
    pub fallbacks: u64,
    pub solver_failures: u64,
    pub sensor_timeouts: u64,
    pub deadline_graces: u64,
    pub catch_up_answers: u64,
    pub plant_lost_events: u64,
    pub plant_sessions: u64,
    pub profiles_applied: u64,
    pub profiles_rejected: u64,
    pub wait_errors: u64,
    pub anti_spin_sleeps: u64,
    pub unnotified_samples: u64,
    pub receive_errors: u64,
    pub telemetry_dropped: u64,
    #[serde(skip)]
    pub plant_state: u8,
    #[serde(skip)]
    pub last_mode: u8,
    /// Why the newest rejected sample was rejected (its kind, as in the
    /// log and the recording; null while none was).
    #[serde(rename = "last_reject_reason", serialize_with = "reject_reason")]
    pub last_reject: u8,
    /// The controller's body mass now (its estimate, or the configured mass).
    pub mass_estimate_kg: f64,
    /// RMS error of the excitation predictions against the measured
    /// excitation as it arrived (null before any hop was scored).
    pub excitation_prediction_rmse: Option<f64>,
}

fn reject_reason<S: serde::Serializer>(code: &u8, s: S) -> Result<S::Ok, S::Error> {
    match crate::record::reject_name(*code) {
        "" => s.serialize_none(),
        kind => s.serialize_some(kind),
    }
}

impl SharedCounters {
    #[inline]
    pub fn bump(counter: &AtomicU64) {
        counter.fetch_add(1, Relaxed);
    }

    /// What the controller now believes of the person (written by the control thread only).
    #[inline]
    pub fn set_person_estimates(&self, mass_estimate_kg: f64, excitation_prediction_rmse: f64) {
        self.mass_estimate_kg_bits
            .store(mass_estimate_kg.to_bits(), Relaxed);
        self.excitation_prediction_rmse_bits
            .store(excitation_prediction_rmse.to_bits(), Relaxed);
    }

    pub fn snapshot(&self) -> CounterSnapshot {
        CounterSnapshot {
            cycles: self.cycles.load(Relaxed),
            samples_received: self.samples_received.load(Relaxed),
            commands_published: self.commands_published.load(Relaxed),
            publish_errors: self.publish_errors.load(Relaxed),
            deadline_misses: self.deadline_misses.load(Relaxed),
            rejected_samples: self.rejected_samples.load(Relaxed),
            fallbacks: self.fallbacks.load(Relaxed),
            solver_failures: self.solver_failures.load(Relaxed),
            sensor_timeouts: self.sensor_timeouts.load(Relaxed),
            deadline_graces: self.deadline_graces.load(Relaxed),
            catch_up_answers: self.catch_up_answers.load(Relaxed),
            plant_lost_events: self.plant_lost_events.load(Relaxed),
            plant_sessions: self.plant_sessions.load(Relaxed),
            profiles_applied: self.profiles_applied.load(Relaxed),
            profiles_rejected: self.profiles_rejected.load(Relaxed),
            wait_errors: self.wait_errors.load(Relaxed),
            anti_spin_sleeps: self.anti_spin_sleeps.load(Relaxed),
            unnotified_samples: self.unnotified_samples.load(Relaxed),
            receive_errors: self.receive_errors.load(Relaxed),
            telemetry_dropped: self.telemetry_dropped.load(Relaxed),
            plant_state: self.plant_state.load(Relaxed),
            last_mode: self.last_mode.load(Relaxed),
            last_reject: self.last_reject.load(Relaxed),
            mass_estimate_kg: f64::from_bits(self.mass_estimate_kg_bits.load(Relaxed)),
            excitation_prediction_rmse: Some(f64::from_bits(
                self.excitation_prediction_rmse_bits.load(Relaxed),
            ))
            .filter(|e| e.is_finite()),
        }
    }
}

/// Index of a controller kind in the status message.
pub fn kind_code(kind: control::ControllerKind) -> u8 {
    match kind {
        control::ControllerKind::None => 0,
        control::ControllerKind::Nmpc => 1,
        control::ControllerKind::Pd => 2,
        control::ControllerKind::PdUnconstrained => 3,
    }
}

fn kind_name(code: u8) -> &'static str {
    match code {
        0 => "none",
        1 => "nmpc",
        2 => "pd",
        3 => "pd-unconstrained",
        _ => "?",
    }
}

/// Latencies the status message carries (ns).
#[derive(Debug, Clone, Copy, Default)]
pub struct StatusLatencies {
    pub p99_update_ns: u64,
    pub max_update_ns: u64,
    pub p99_wakeup_ns: u64,
}

/// The status message for `snapshot`.
pub fn status_message(
    s: &CounterSnapshot,
    kind: control::ControllerKind,
    started_mono_ns: u64,
    lat: StatusLatencies,
) -> ServiceStatus {
    ServiceStatus {
        version: PROTOCOL_VERSION,
        plant_state: s.plant_state,
        controller_kind: kind_code(kind),
        last_mode: s.last_mode,
        publish_mono_ns: rt::clock::monotonic_ns(),
        started_mono_ns,
        cycles: s.cycles,
        samples_received: s.samples_received,
        commands_published: s.commands_published,
        deadline_misses: s.deadline_misses,
        rejected_samples: s.rejected_samples,
        fallbacks: s.fallbacks,
        solver_failures: s.solver_failures,
        sensor_timeouts: s.sensor_timeouts,
        plant_lost_events: s.plant_lost_events,
        plant_sessions: s.plant_sessions,
        p99_update_ns: lat.p99_update_ns,
        max_update_ns: lat.max_update_ns,
        p99_wakeup_ns: lat.p99_wakeup_ns,
        pid: std::process::id(),
        telemetry_dropped: u32::try_from(s.telemetry_dropped).unwrap_or(u32::MAX),
        mass_estimate_kg: s.mass_estimate_kg,
        excitation_prediction_rmse: s.excitation_prediction_rmse.unwrap_or(f64::NAN),
        ..ServiceStatus::default()
    }
}

/// A human-readable status report.
pub fn format_status(s: &ServiceStatus) -> String {
    let plant = PlantLink::from_u8(s.plant_state).map_or("?", |p| p.as_str());
    let mode = protocol::CommandMode::name_of(s.last_mode).unwrap_or("?");
    let up_s = s.publish_mono_ns.saturating_sub(s.started_mono_ns) as f64 / 1e9;
    format!(
        "tendond pid {pid}, up {up_s:.1} s, controller {kind}, plant {plant}, last mode {mode}\n\
         cycles             {cycles}\n\
         samples received   {samples}\n\
         commands published {commands}\n\
         deadline misses    {misses}\n\
         rejected samples   {rejected}\n\
         fallbacks          {fallbacks}\n\
         solver failures    {failures}\n\
         sensor timeouts    {timeouts}\n\
         plant lost events  {lost}\n\
         plant sessions     {sessions}\n\
         update p99 / max   {p99:.1} / {max:.1} us\n\
         wake-up p99        {wake:.1} us\n\
         telemetry dropped  {dropped}\n\
         mass estimate      {mass:.2} kg\n\
         prediction RMSE    {rmse} (against the measured excitation)\n",
        pid = s.pid,
        kind = kind_name(s.controller_kind),
        cycles = s.cycles,
        samples = s.samples_received,
        commands = s.commands_published,
        misses = s.deadline_misses,
        rejected = s.rejected_samples,
        fallbacks = s.fallbacks,
        failures = s.solver_failures,
        timeouts = s.sensor_timeouts,
        lost = s.plant_lost_events,
        sessions = s.plant_sessions,
        p99 = s.p99_update_ns as f64 / 1e3,
        max = s.max_update_ns as f64 / 1e3,
        wake = s.p99_wakeup_ns as f64 / 1e3,
        dropped = s.telemetry_dropped,
        mass = s.mass_estimate_kg,
        rmse = if s.excitation_prediction_rmse.is_finite() {
            format!("{:.4}", s.excitation_prediction_rmse)
        } else {
            "-".to_owned()
        },
    )
}

/// Why `tendond status` printed nothing.
#[derive(Debug, thiserror::Error)]
pub enum StatusQueryError {
    #[error(transparent)]
    Open(#[from] protocol::OpenError),
    #[error(transparent)]
    Wait(#[from] protocol::WaitError),
    #[error("no status from instance `{instance}` within {timeout:?}: is tendond running?")]
    NoAnswer { instance: String, timeout: Duration },
    #[error("the status message is invalid: {0}")]
    Invalid(#[from] protocol::StatusError),
}

/// Waits up to `timeout` for the status of a running daemon.
pub fn query_status(
    names: &ServiceNames,
    ipc: &IpcOptions,
    timeout: Duration,
) -> Result<ServiceStatus, StatusQueryError> {
    let node = create_node("tendond-status", ipc)?;
    let sub = open_latest_subscriber::<ServiceStatus>(&node, &names.status)?;
    let status = sub
        .wait_newest(timeout)?
        .ok_or_else(|| StatusQueryError::NoAnswer {
            instance: names.instance.clone(),
            timeout,
        })?;
    validate_status(&status)?;
    Ok(status)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_status_message_carries_the_counters() {
        let c = SharedCounters::default();
        SharedCounters::bump(&c.cycles);
        SharedCounters::bump(&c.rejected_samples);
        c.telemetry_dropped.store(7, Relaxed);
        c.plant_state.store(PlantLink::Lost as u8, Relaxed);
        let m = status_message(
            &c.snapshot(),
            control::ControllerKind::Pd,
            0,
            StatusLatencies::default(),
        );
        assert_eq!(m.cycles, 1);
        assert_eq!(m.rejected_samples, 1);
        assert_eq!(m.telemetry_dropped, 7);
        assert_eq!(validate_status(&m), Ok(PlantLink::Lost));
        let text = format_status(&m);
        assert!(text.contains("plant lost"), "{text}");
        assert!(text.contains("controller pd"), "{text}");
        assert!(text.contains("telemetry dropped  7\n"), "{text}");
        c.telemetry_dropped.store(u64::MAX, Relaxed);
        let m = status_message(
            &c.snapshot(),
            control::ControllerKind::Pd,
            0,
            StatusLatencies::default(),
        );
        assert_eq!(m.telemetry_dropped, u32::MAX);
    }
}
