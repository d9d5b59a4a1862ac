//! The five payloads. Plain `#[repr(C)]` with explicit padding, so both
//! processes agree on every byte; the type name carries the version so an
//! incompatible peer fails at `open`, not at runtime.

use iceoryx2::prelude::*;

/// Bumped on every layout or meaning change; the first field of every message.
pub const PROTOCOL_VERSION: u32 = 2;

/// One plant sample, published by `plant-sim` every sample period.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
#[type_name("tendon.SensorSample.v2")]
pub struct SensorSample {
    pub version: u32,
    /// 1 if the controller must answer this sample (the start of ZOH tick `tick`), else 0.
    pub is_decision_tick: u8,
    /// Whose clock the sample's time runs on: [`timeline::MONOTONIC`] (a
    /// device paced by CLOCK_MONOTONIC, the default and 0 on older devices)
    /// or [`timeline::DEVICE`] (a lockstep device or a replay on a timeline of
    /// its own, which the receiver must not judge by its wall clock).
    pub timeline: u8,
    #[cfg_attr(feature = "serde", serde(skip))]
    pub _reserved: [u8; 2],
    /// Counts every published sample of this plant session, starting at 1
    /// (a 1 after anything else means a restarted plant).
    pub sequence: u64,
    /// Identifies one plant run (e.g. its start stamp); a new value means a new plant.
    pub plant_session: u64,
    /// Index k of the ZOH tick this sample belongs to.
    pub tick: u64,
    /// When tick k was due on CLOCK_MONOTONIC (realtime pacing); the publish stamp in lockstep.
    pub tick_mono_ns: u64,
    /// CLOCK_MONOTONIC just before publishing.
    pub publish_mono_ns: u64,
    /// Plant time of the state below.
    pub plant_time_s: f64,
    pub tendon_force_n: f64,
    pub mtu_length_m: f64,
    pub mtu_velocity_mps: f64,
    /// Muscle activation a (0..1).
    pub activation: f64,
    /// The measured EMG envelope m(t) (0..1): the true excitation u, late and
    /// noisy as a device's driver reports it (PERSON.md), not u itself.
    pub excitation: f64,
    /// The actuator force the plant applies now (F_ac,−1).
    pub applied_actuator_force_n: f64,
}

/// Values of [`SensorSample::timeline`].
pub mod timeline {
    /// Paced by CLOCK_MONOTONIC: a sample is stale once it is older than the
    /// receiver allows.
    pub const MONOTONIC: u8 = 0;
    /// The device's own timeline (lockstep, replay): it waits for every
    /// decision tick's answer, so no decision about it may depend on the
    /// wall clock.
    pub const DEVICE: u8 = 1;
}

/// Bits of [`ActuatorCommand::flags`].
pub mod command_flags {
    /// The predictor saw the threshold crossed.
    pub const TRIGGERED: u8 = 1 << 0;
    /// The answered sample was rejected by validation; the force is the safe fallback.
    pub const SAMPLE_REJECTED: u8 = 1 << 1;
    /// The service is shutting down; this is the final zero-assistance command.
    pub const SHUTDOWN: u8 = 1 << 2;
    /// The final clamp (actuator limits or NaN guard) changed the controller's answer.
    pub const CLAMPED: u8 = 1 << 3;
    /// The tick's decision sample was overwritten unseen (the receiver woke
    /// late); this answers a later sample of the same tick instead.
    pub const CATCH_UP: u8 = 1 << 4;
}

/// The controller's answer to one decision-tick sample, published by `tendond`.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
#[type_name("tendon.ActuatorCommand.v2")]
pub struct ActuatorCommand {
    pub version: u32,
    /// A [`crate::CommandMode`] byte (0 idle, 1 assisting, 2 degraded, 3 shifted plan, 4 PD, 5 zero).
    pub status: u8,
    /// [`command_flags`] bits.
    pub flags: u8,
    #[cfg_attr(feature = "serde", serde(skip))]
    pub _reserved: [u8; 2],
    /// The `sequence` of the sample this answers.
    pub answers_sequence: u64,
    /// The `plant_session` of that sample.
    pub plant_session: u64,
    /// The `tick` of that sample.
    pub tick: u64,
    /// That sample's `publish_mono_ns`, echoed so the plant measures the whole loop.
    pub sample_publish_mono_ns: u64,
    /// When the controller woke and took the sample.
    pub received_mono_ns: u64,
    /// CLOCK_MONOTONIC just before publishing this command.
    pub publish_mono_ns: u64,
    /// The force to hold over the next ZOH period; finite and inside the actuator limits.
    pub actuator_force_n: f64,
    /// Peak of the unassisted prediction over the longest horizon.
    pub predicted_peak_n: f64,
    /// Time of that peak after the sample.
    pub predicted_peak_after_s: f64,
    /// The controller update time, measured by the service's clock.
    pub solve_time_ns: u64,
    /// N of eq. (9); 0 when idle.
    pub horizon_steps: u32,
    pub interior_point_iterations: u32,
}

/// Hops an [`ExcitationProfile`] carries: the current one and the next three,
/// more than the longest horizon (150 ms) spans at the fastest tempo.
pub const PROFILE_HOPS: usize = 4;

/// One hop of the person as the plant generates it (PERSON.md): u(t) =
/// amplitude · sin(2π (t − start) / period) over the first half of the period,
/// 0 over the second.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
#[type_name("tendon.ProfileHop.v2")]
pub struct ProfileHop {
    /// t_k, plant time.
    pub start_plant_time_s: f64,
    /// A_k.
    pub amplitude: f64,
    /// T_k.
    pub period_s: f64,
}

/// What the controller is told to expect from the person, published by
/// `plant-sim` only when the controller runs on the oracle (the paper's
/// protocol; a device has no such message), at every decision tick in
/// lockstep and at least every 100 ms in realtime (history is 0).
///
/// The nominal half sine: `u(t) = excitation_belief_scale · amplitude · max(0, sin(2π (t − start) / period))`.
/// `hops[..hop_count]` are the true hops from the current one on, in order;
/// a receiver that knows them uses them rather than the half sine.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
#[type_name("tendon.ExcitationProfile.v2")]
pub struct ExcitationProfile {
    pub version: u32,
    /// Entries of `hops` in use (0..=PROFILE_HOPS).
    pub hop_count: u32,
    /// Changes with every new profile (any value, e.g. a counter or the
    /// plant's session stamp); a receiver applies a profile whose generation
    /// differs from the one it applied last.
    pub generation: u64,
    pub publish_mono_ns: u64,
    pub amplitude: f64,
    pub period_s: f64,
    /// Plant time at which the half-sine has phase 0.
    pub start_plant_time_s: f64,
    /// (1 + d) of eq. (11); 0 means "keep the controller's configured belief".
    pub excitation_belief_scale: f64,
    pub hops: [ProfileHop; PROFILE_HOPS],
}

impl ExcitationProfile {
    /// The hops in use (never more than the array holds, whatever `hop_count` says).
    pub fn hops(&self) -> &[ProfileHop] {
        &self.hops[..(self.hop_count as usize).min(PROFILE_HOPS)]
    }
}

/// Whether the controller sees a plant.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[repr(u8)]
pub enum PlantLink {
    /// No sample since start.
    #[default]
    Waiting = 0,
    /// Samples arrive within the sensor deadline.
    Connected = 1,
    /// The sensor deadline fired; nothing is published until samples return.
    Lost = 2,
}

impl PlantLink {
    pub fn from_u8(v: u8) -> Option<PlantLink> {
        Some(match v {
            0 => PlantLink::Waiting,
            1 => PlantLink::Connected,
            2 => PlantLink::Lost,
            _ => return None,
        })
    }

    pub fn as_str(&self) -> &'static str {
        match self {
            PlantLink::Waiting => "waiting",
            PlantLink::Connected => "connected",
            PlantLink::Lost => "lost",
        }
    }
}

/// The controller's health, published by `tendond` once a second.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
#[type_name("tendon.ServiceStatus.v2")]
pub struct ServiceStatus {
    pub version: u32,
    /// [`PlantLink`] as u8.
    pub plant_state: u8,
    /// 0 none, 1 nmpc, 2 pd, 3 pd-unconstrained.
    pub controller_kind: u8,
    /// The [`crate::CommandMode`] byte of the last command.
    pub last_mode: u8,
    #[cfg_attr(feature = "serde", serde(skip))]
    pub _reserved: u8,
    pub publish_mono_ns: u64,
    pub started_mono_ns: u64,
    /// Decision ticks answered.
    pub cycles: u64,
    pub samples_received: u64,
    pub commands_published: u64,
    /// Commands published later than one ZOH period after their sample.
    pub deadline_misses: u64,
    pub rejected_samples: u64,
    /// Commands that were a fallback (shifted plan, PD, zero).
    pub fallbacks: u64,
    pub solver_failures: u64,
    /// Sensor deadline expiries.
    pub sensor_timeouts: u64,
    /// Transitions to [`PlantLink::Lost`].
    pub plant_lost_events: u64,
    /// Distinct plant sessions seen.
    pub plant_sessions: u64,
    pub p99_update_ns: u64,
    pub max_update_ns: u64,
    pub p99_wakeup_ns: u64,
    pub pid: u32,
    /// Telemetry records the control thread could not hand off (its ring to
    /// the telemetry publisher was full), saturating at `u32::MAX`. Was a
    /// reserved zero before, so an older v2 tendond reads as none dropped.
    pub telemetry_dropped: u32,
    /// The controller's newest body-mass estimate (its configured mass when it does not estimate).
    pub mass_estimate_kg: f64,
    /// RMS error of the excitation predictions against the measured
    /// excitation as it arrived (tendond never knows the true u); NaN before
    /// any prediction could be scored.
    pub excitation_prediction_rmse: f64,
}

/// Points of the excitation prediction a [`TelemetryRecord`] carries.
pub const TELEMETRY_PREDICTION_POINTS: usize = 16;

/// One answered decision tick as `tendond` saw it, published off the control
/// thread on `{instance}/tendon/telemetry` for monitors (`tendond watch`):
/// the cycle's sample, command and timings, and what the controller believes.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
#[type_name("tendon.TelemetryRecord.v2")]
pub struct TelemetryRecord {
    pub version: u32,
    /// [`PlantLink`] as u8.
    pub plant_state: u8,
    /// 0 = accepted, else the sample's rejection code (1 wrong version, 2 not
    /// finite, 3 out of range, 4 zero sequence, 5 sequence went back, 6
    /// repeated, 7 stale, 8 from the future); the command is then the fallback.
    pub rejected: u8,
    /// 1 if the controller was reset before this cycle (plant lost or new).
    pub reset_before: u8,
    /// 1 if the command went out later than one ZOH period after its tick.
    pub deadline_missed: u8,
    /// When the control thread woke for the sample.
    pub wake_mono_ns: u64,
    /// The sample answered.
    pub sample: SensorSample,
    /// The command published (its `status` is the mode, `solve_time_ns` the update time).
    pub command: ActuatorCommand,
    /// The tendon force bound the controller keeps to (F_th).
    pub threshold_n: f64,
    /// The controller's answer before the final clamp.
    pub controller_force_n: f64,
    /// The excitation the controller was configured or told to expect.
    pub expected_amplitude: f64,
    pub expected_period_s: f64,
    pub expected_start_s: f64,
    /// The controller's body-mass estimate (its configured mass when it does not estimate).
    pub mass_estimate_kg: f64,
    /// RMS error of the excitation predictions so far against the measured
    /// excitation; NaN before any could be scored.
    pub excitation_prediction_rmse: f64,
    /// The excitation the controller expects: `excitation_prediction[i]` at
    /// controller time `t0 + i * dt` (the horizon, resampled).
    pub excitation_prediction_t0_s: f64,
    pub excitation_prediction_dt_s: f64,
    pub excitation_prediction: [f64; TELEMETRY_PREDICTION_POINTS],
    /// Counters of the service at this cycle (as in [`ServiceStatus`]).
    pub cycles: u64,
    pub deadline_misses: u64,
    pub rejected_samples: u64,
    pub fallbacks: u64,
    pub solver_failures: u64,
    /// Records before this one that the control thread could not hand off
    /// (its ring to the publisher was full).
    pub telemetry_dropped: u64,
}

// Fixed sizes: a change here is a protocol change (bump PROTOCOL_VERSION and the type names).
const _: () = assert!(core::mem::size_of::<SensorSample>() == 104);
const _: () = assert!(core::mem::size_of::<ActuatorCommand>() == 96);
const _: () = assert!(core::mem::size_of::<ExcitationProfile>() == 56 + 24 * PROFILE_HOPS);
const _: () = assert!(core::mem::size_of::<ServiceStatus>() == 152);
const _: () = assert!(
    core::mem::size_of::<TelemetryRecord>()
        == 16 + 104 + 96 + 8 * 9 + 8 * TELEMETRY_PREDICTION_POINTS + 8 * 6
);

impl SensorSample {
    /// Whether the controller must answer this sample.
    pub fn is_decision_tick(&self) -> bool {
        self.is_decision_tick != 0
    }

    /// Whether the sample is on the device's own timeline (lockstep).
    pub fn on_device_timeline(&self) -> bool {
        self.timeline == timeline::DEVICE
    }

    /// When its tick was due on CLOCK_MONOTONIC [ns], the start of the tick's
    /// deadline: `tick_mono_ns`, or the publish stamp from a publisher that
    /// sets none (0).
    pub fn tick_due_mono_ns(&self) -> u64 {
        if self.tick_mono_ns > 0 {
            self.tick_mono_ns
        } else {
            self.publish_mono_ns
        }
    }
}

impl ActuatorCommand {
    pub fn has_flag(&self, flag: u8) -> bool {
        self.flags & flag != 0
    }
}

impl ServiceStatus {
    pub fn plant_state(&self) -> Option<PlantLink> {
        PlantLink::from_u8(self.plant_state)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn type_names_carry_the_version() {
        // SAFETY-free: `type_name` is only unsafe to implement.
        #[allow(unsafe_code)]
        let names = unsafe {
            [
                <SensorSample as ZeroCopySend>::type_name(),
                <ActuatorCommand as ZeroCopySend>::type_name(),
                <ExcitationProfile as ZeroCopySend>::type_name(),
                <ProfileHop as ZeroCopySend>::type_name(),
                <ServiceStatus as ZeroCopySend>::type_name(),
                <TelemetryRecord as ZeroCopySend>::type_name(),
            ]
        };
        for n in names {
            assert!(n.starts_with("tendon.") && n.ends_with(".v2"), "{n}");
        }
    }

    #[test]
    fn plant_state_round_trips() {
        for s in [PlantLink::Waiting, PlantLink::Connected, PlantLink::Lost] {
            assert_eq!(PlantLink::from_u8(s as u8), Some(s));
        }
        assert_eq!(PlantLink::from_u8(9), None);
    }
}
