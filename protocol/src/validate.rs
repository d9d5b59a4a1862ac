//! Checks of what arrives, one error enum per kind of message. A receiver
//! runs these before anything reaches a solver or an actuator; they never
//! allocate, so the control loop can call them.

use crate::messages::{
    ActuatorCommand, ExcitationProfile, PROTOCOL_VERSION, PlantLink, SensorSample, ServiceStatus,
    TelemetryRecord,
};
use crate::mode::{CommandMode, UnknownMode};

/// Physical ranges and freshness of an acceptable [`SensorSample`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SampleLimits {
    /// The one table the controller's plausibility check reads too.
    pub physical: measurement::PhysicalRanges,
    /// Largest plant time (s).
    pub max_plant_time_s: f64,
    /// Oldest acceptable sample: now − publish stamp (ns).
    pub max_age_ns: u64,
    /// A publish stamp this far after "now" means a broken clock (ns).
    pub max_future_ns: u64,
}

impl Default for SampleLimits {
    fn default() -> Self {
        Self {
            physical: measurement::PHYSICAL_RANGES,
            max_plant_time_s: 1.0e7,
            max_age_ns: 5_000_000,
            max_future_ns: 1_000_000,
        }
    }
}

/// Why a [`SensorSample`] was rejected.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum SampleError {
    #[error("protocol version {got}, expected {expected}")]
    WrongVersion { expected: u32, got: u32 },
    #[error("`{field}` is not finite")]
    NotFinite { field: &'static str },
    #[error("`{field}` = {value} is outside [{min}, {max}]")]
    OutOfRange {
        field: &'static str,
        value: f64,
        min: f64,
        max: f64,
    },
    #[error("sequence 0 is never published")]
    ZeroSequence,
    #[error("sequence went back from {previous} to {got}")]
    SequenceWentBack { previous: u64, got: u64 },
    #[error("sequence {sequence} arrived twice")]
    Repeated { sequence: u64 },
    #[error("stale: published {age_ns} ns ago (at most {max_ns} ns)")]
    Stale { age_ns: u64, max_ns: u64 },
    #[error("published {ahead_ns} ns in the future")]
    FromTheFuture { ahead_ns: u64 },
}

impl SampleError {
    /// A short fixed label, e.g. for counters or logs without formatting.
    pub fn kind(&self) -> &'static str {
        match self {
            SampleError::WrongVersion { .. } => "wrong-version",
            SampleError::NotFinite { .. } => "not-finite",
            SampleError::OutOfRange { .. } => "out-of-range",
            SampleError::ZeroSequence => "zero-sequence",
            SampleError::SequenceWentBack { .. } => "sequence-went-back",
            SampleError::Repeated { .. } => "repeated",
            SampleError::Stale { .. } => "stale",
            SampleError::FromTheFuture { .. } => "from-the-future",
        }
    }
}

fn finite(field: &'static str, v: f64) -> Result<f64, SampleError> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(SampleError::NotFinite { field })
    }
}

fn within(field: &'static str, v: f64, (min, max): (f64, f64)) -> Result<(), SampleError> {
    if (min..=max).contains(&finite(field, v)?) {
        Ok(())
    } else {
        Err(SampleError::OutOfRange {
            field,
            value: v,
            min,
            max,
        })
    }
}

/// Checks freshness against the receiver's clock: `now_ns − publish_ns`.
fn check_age(
    publish_ns: u64,
    now_ns: u64,
    max_age_ns: u64,
    max_future_ns: u64,
) -> Result<(), (u64, bool)> {
    if publish_ns > now_ns {
        let ahead = publish_ns - now_ns;
        return if ahead > max_future_ns {
            Err((ahead, true))
        } else {
            Ok(())
        };
    }
    let age = now_ns - publish_ns;
    if age > max_age_ns {
        Err((age, false))
    } else {
        Ok(())
    }
}

/// Version, finiteness, physical ranges and age of one sample (its age
/// only on CLOCK_MONOTONIC's timeline); no history.
pub fn check_sample_contents(
    s: &SensorSample,
    limits: &SampleLimits,
    now_ns: u64,
) -> Result<(), SampleError> {
    if s.version != PROTOCOL_VERSION {
        return Err(SampleError::WrongVersion {
            expected: PROTOCOL_VERSION,
            got: s.version,
        });
    }
    if s.sequence == 0 {
        return Err(SampleError::ZeroSequence);
    }
    within(
        "plant_time_s",
        s.plant_time_s,
        (0.0, limits.max_plant_time_s),
    )?;
    let r = &limits.physical;
    within("tendon_force_n", s.tendon_force_n, r.tendon_force_n)?;
    let (lo, hi) = r.mtu_length_m;
    let len = finite("mtu_length_m", s.mtu_length_m)?;
    if !(len > lo && len < hi) {
        return Err(SampleError::OutOfRange {
            field: "mtu_length_m",
            value: len,
            min: lo,
            max: hi,
        });
    }
    let v = r.max_abs_mtu_velocity_mps;
    within("mtu_velocity_mps", s.mtu_velocity_mps, (-v, v))?;
    within("activation", s.activation, r.activation)?;
    within("excitation", s.excitation, r.excitation)?;
    within(
        "applied_actuator_force_n",
        s.applied_actuator_force_n,
        r.applied_actuator_force_n,
    )?;
    // A sample on the device's own timeline waits for its answer however
    // long the receiver takes (a host stall included): its age says nothing
    // of the device, and a decision on it must not depend on the wall clock.
    let max_age_ns = if s.on_device_timeline() {
        u64::MAX
    } else {
        limits.max_age_ns
    };
    check_age(s.publish_mono_ns, now_ns, max_age_ns, limits.max_future_ns).map_err(
        |(ns, future)| {
            if future {
                SampleError::FromTheFuture { ahead_ns: ns }
            } else {
                SampleError::Stale {
                    age_ns: ns,
                    max_ns: limits.max_age_ns,
                }
            }
        },
    )
}

/// How an accepted sample continues the stream.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SequenceEvent {
    /// The first sample since start or since [`SequenceTracker::reset`] (e.g. after "plant lost").
    First,
    /// The next sample of the same plant; `skipped` samples were overwritten unseen.
    Next { skipped: u64 },
    /// A sample of a different plant session: a new plant, whatever its sequence.
    NewSession,
}

/// Remembers the last accepted sample's session and sequence.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct SequenceTracker {
    last: Option<(u64, u64)>,
}

impl SequenceTracker {
    pub fn new() -> Self {
        Self::default()
    }

    /// Forgets the stream: the next sample starts a new one (a plant that restarts
    /// after loss may begin again at sequence 1).
    pub fn reset(&mut self) {
        self.last = None;
    }

    /// The last accepted (session, sequence).
    pub fn last(&self) -> Option<(u64, u64)> {
        self.last
    }

    /// Checks the order of `(session, sequence)` without accepting it.
    pub fn check(&self, session: u64, sequence: u64) -> Result<SequenceEvent, SampleError> {
        match self.last {
            None => Ok(SequenceEvent::First),
            Some((s, _)) if s != session => Ok(SequenceEvent::NewSession),
            // Sequences start at 1: a 1 after anything else is a restarted plant.
            Some((_, prev)) if sequence == 1 && prev > 1 => Ok(SequenceEvent::NewSession),
            Some((_, prev)) if sequence == prev => Err(SampleError::Repeated { sequence }),
            Some((_, prev)) if sequence < prev => Err(SampleError::SequenceWentBack {
                previous: prev,
                got: sequence,
            }),
            Some((_, prev)) => Ok(SequenceEvent::Next {
                skipped: sequence - prev - 1,
            }),
        }
    }

    /// Accepts `(session, sequence)` as the newest.
    pub fn accept(&mut self, session: u64, sequence: u64) {
        self.last = Some((session, sequence));
    }
}

/// Everything about one sample: contents, then order. Only an accepted sample
/// advances `tracker`, so a corrupt sequence number cannot poison later ones.
pub fn validate_sample(
    s: &SensorSample,
    limits: &SampleLimits,
    tracker: &mut SequenceTracker,
    now_ns: u64,
) -> Result<SequenceEvent, SampleError> {
    check_sample_contents(s, limits, now_ns)?;
    let event = tracker.check(s.plant_session, s.sequence)?;
    tracker.accept(s.plant_session, s.sequence);
    Ok(event)
}

/// What the plant accepts from the controller.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CommandLimits {
    pub actuator_min_n: f64,
    pub actuator_max_n: f64,
    /// Oldest acceptable command: now − publish stamp (ns).
    pub max_age_ns: u64,
    pub max_future_ns: u64,
}

impl Default for CommandLimits {
    /// The reference actuator limits (one source of truth with the
    /// controller's default limits: a device that keeps the default accepts
    /// whatever a default tendond commands).
    fn default() -> Self {
        let limits = measurement::REFERENCE_ACTUATOR_LIMITS;
        Self {
            actuator_min_n: limits.min_n,
            actuator_max_n: limits.max_n,
            max_age_ns: 20_000_000,
            max_future_ns: 1_000_000,
        }
    }
}

/// Why an [`ActuatorCommand`] was rejected.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum CommandError {
    #[error("protocol version {got}, expected {expected}")]
    WrongVersion { expected: u32, got: u32 },
    #[error("`{field}` is not finite")]
    NotFinite { field: &'static str },
    #[error("actuator force {force_n} N is outside [{min_n}, {max_n}] N")]
    ForceOutOfLimits {
        force_n: f64,
        min_n: f64,
        max_n: f64,
    },
    #[error("unknown status {0}")]
    UnknownStatus(u8),
    #[error("answers plant session {got}, this plant is {expected}")]
    OtherSession { expected: u64, got: u64 },
    #[error("answers sequence {got}, but the newest sample sent is {newest_sent}")]
    AnswersUnsentSample { newest_sent: u64, got: u64 },
    #[error("stale: published {age_ns} ns ago (at most {max_ns} ns)")]
    Stale { age_ns: u64, max_ns: u64 },
    #[error("published {ahead_ns} ns in the future")]
    FromTheFuture { ahead_ns: u64 },
}

/// Checks a command against the plant's limits, its own session and the newest
/// sample it has sent. Whether it answers the *current* tick is the plant's
/// deadline check, not an error of the message.
pub fn validate_command(
    c: &ActuatorCommand,
    limits: &CommandLimits,
    plant_session: u64,
    newest_sent_sequence: u64,
    now_ns: u64,
) -> Result<(), CommandError> {
    if c.version != PROTOCOL_VERSION {
        return Err(CommandError::WrongVersion {
            expected: PROTOCOL_VERSION,
            got: c.version,
        });
    }
    for (field, v) in [
        ("actuator_force_n", c.actuator_force_n),
        ("predicted_peak_n", c.predicted_peak_n),
        ("predicted_peak_after_s", c.predicted_peak_after_s),
    ] {
        if !v.is_finite() {
            return Err(CommandError::NotFinite { field });
        }
    }
    if !(limits.actuator_min_n..=limits.actuator_max_n).contains(&c.actuator_force_n) {
        return Err(CommandError::ForceOutOfLimits {
            force_n: c.actuator_force_n,
            min_n: limits.actuator_min_n,
            max_n: limits.actuator_max_n,
        });
    }
    CommandMode::try_from(c.status).map_err(|UnknownMode(s)| CommandError::UnknownStatus(s))?;
    if c.plant_session != plant_session {
        return Err(CommandError::OtherSession {
            expected: plant_session,
            got: c.plant_session,
        });
    }
    if c.answers_sequence > newest_sent_sequence {
        return Err(CommandError::AnswersUnsentSample {
            newest_sent: newest_sent_sequence,
            got: c.answers_sequence,
        });
    }
    check_age(
        c.publish_mono_ns,
        now_ns,
        limits.max_age_ns,
        limits.max_future_ns,
    )
    .map_err(|(ns, future)| {
        if future {
            CommandError::FromTheFuture { ahead_ns: ns }
        } else {
            CommandError::Stale {
                age_ns: ns,
                max_ns: limits.max_age_ns,
            }
        }
    })
}

/// Why an [`ExcitationProfile`] was rejected.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum ProfileError {
    #[error("protocol version {got}, expected {expected}")]
    WrongVersion { expected: u32, got: u32 },
    #[error("`{field}` is not finite")]
    NotFinite { field: &'static str },
    #[error("`{field}` = {value} is outside [{min}, {max}]")]
    OutOfRange {
        field: &'static str,
        value: f64,
        min: f64,
        max: f64,
    },
    #[error("the hops do not start in order")]
    HopsOutOfOrder,
    #[error("generation {generation} is already applied")]
    Unchanged { generation: u64 },
}

fn check_profile_field(
    field: &'static str,
    v: f64,
    min: f64,
    max: f64,
) -> Result<(), ProfileError> {
    if !v.is_finite() {
        return Err(ProfileError::NotFinite { field });
    }
    if !(min..=max).contains(&v) {
        return Err(ProfileError::OutOfRange {
            field,
            value: v,
            min,
            max,
        });
    }
    Ok(())
}

/// Accepts a profile that is sane and of another generation than the applied
/// one (a restarted plant counts from 1 again, so "other", not "newer").
pub fn validate_profile(
    p: &ExcitationProfile,
    applied_generation: Option<u64>,
) -> Result<(), ProfileError> {
    if p.version != PROTOCOL_VERSION {
        return Err(ProfileError::WrongVersion {
            expected: PROTOCOL_VERSION,
            got: p.version,
        });
    }
    for (field, v, min, max) in [
        ("amplitude", p.amplitude, 0.0, 2.0),
        ("period_s", p.period_s, 0.05, 10.0),
        ("start_plant_time_s", p.start_plant_time_s, -1.0e7, 1.0e7),
        (
            "excitation_belief_scale",
            p.excitation_belief_scale,
            0.0,
            2.0,
        ),
    ] {
        check_profile_field(field, v, min, max)?;
    }
    if p.hop_count as usize > crate::PROFILE_HOPS {
        return Err(ProfileError::OutOfRange {
            field: "hop_count",
            value: p.hop_count as f64,
            min: 0.0,
            max: crate::PROFILE_HOPS as f64,
        });
    }
    let mut previous_start_s = f64::NEG_INFINITY;
    for hop in p.hops() {
        for (field, v, min, max) in [
            (
                "hops.start_plant_time_s",
                hop.start_plant_time_s,
                -1.0e7,
                1.0e7,
            ),
            ("hops.amplitude", hop.amplitude, 0.0, 1.0),
            ("hops.period_s", hop.period_s, 0.01, 10.0),
        ] {
            check_profile_field(field, v, min, max)?;
        }
        if hop.start_plant_time_s < previous_start_s {
            return Err(ProfileError::HopsOutOfOrder);
        }
        previous_start_s = hop.start_plant_time_s;
    }
    if applied_generation == Some(p.generation) {
        return Err(ProfileError::Unchanged {
            generation: p.generation,
        });
    }
    Ok(())
}

/// Why a [`ServiceStatus`] was rejected.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum StatusError {
    #[error("protocol version {got}, expected {expected}")]
    WrongVersion { expected: u32, got: u32 },
    #[error("unknown plant state {0}")]
    UnknownPlantLink(u8),
}

pub fn validate_status(s: &ServiceStatus) -> Result<PlantLink, StatusError> {
    if s.version != PROTOCOL_VERSION {
        return Err(StatusError::WrongVersion {
            expected: PROTOCOL_VERSION,
            got: s.version,
        });
    }
    PlantLink::from_u8(s.plant_state).ok_or(StatusError::UnknownPlantLink(s.plant_state))
}

/// Why a [`TelemetryRecord`] was rejected.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum TelemetryError {
    #[error("protocol version {got}, expected {expected}")]
    WrongVersion { expected: u32, got: u32 },
    #[error("unknown plant state {0}")]
    UnknownPlantLink(u8),
    #[error("`{field}` is {got}, not 0 or 1")]
    NotAFlag { field: &'static str, got: u8 },
}

/// The checks a reader of the telemetry stream applies (a record that
/// crossed a network may be anything); floats are not checked, since NaN
/// carries meaning in several fields and every reader shows it as such.
pub fn validate_telemetry(r: &TelemetryRecord) -> Result<PlantLink, TelemetryError> {
    if r.version != PROTOCOL_VERSION {
        return Err(TelemetryError::WrongVersion {
            expected: PROTOCOL_VERSION,
            got: r.version,
        });
    }
    for (field, got) in [
        ("reset_before", r.reset_before),
        ("deadline_missed", r.deadline_missed),
    ] {
        if got > 1 {
            return Err(TelemetryError::NotAFlag { field, got });
        }
    }
    PlantLink::from_u8(r.plant_state).ok_or(TelemetryError::UnknownPlantLink(r.plant_state))
}
