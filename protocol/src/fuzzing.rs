//! The invariants of the receivers' checks, on messages built from any bytes:
//! the body of the `protocol_messages` fuzz target and of the test that
//! replays its corpus. Each check panics when an invariant breaks.

use crate::messages::{
    ActuatorCommand, ExcitationProfile, PROFILE_HOPS, PROTOCOL_VERSION, ProfileHop, SensorSample,
};
use crate::validate::{
    CommandLimits, SampleError, SampleLimits, SequenceEvent, SequenceTracker, validate_command,
    validate_profile, validate_sample,
};

/// The receiver's clock in every check (ns).
const NOW_NS: u64 = 1_000_000_000_000;

/// Reads fields from the fuzz bytes; past the end every read is zero.
/// A float is either raw bits or a value near a range (edges included), so
/// that the mutator reaches both sides of every bound.
pub struct Bytes<'a> {
    rest: &'a [u8],
}

impl<'a> Bytes<'a> {
    pub fn new(data: &'a [u8]) -> Self {
        Self { rest: data }
    }

    pub fn is_empty(&self) -> bool {
        self.rest.is_empty()
    }

    fn take<const N: usize>(&mut self) -> [u8; N] {
        let mut out = [0u8; N];
        let n = N.min(self.rest.len());
        out[..n].copy_from_slice(&self.rest[..n]);
        self.rest = &self.rest[n..];
        out
    }

    pub fn u8(&mut self) -> u8 {
        self.take::<1>()[0]
    }

    pub fn u32(&mut self) -> u32 {
        u32::from_le_bytes(self.take())
    }

    pub fn u64(&mut self) -> u64 {
        u64::from_le_bytes(self.take())
    }

    /// A float for a field whose valid values are `[lo, hi]`.
    pub fn f64_near(&mut self, lo: f64, hi: f64) -> f64 {
        let width = hi - lo;
        match self.u8() % 8 {
            0 => f64::from_le_bytes(self.take()),
            1 => lo,
            2 => hi,
            3 => [f64::NAN, f64::INFINITY, f64::NEG_INFINITY, -0.0][usize::from(self.u8() % 4)],
            _ => {
                let x = f64::from(u16::from_le_bytes(self.take())) / f64::from(u16::MAX);
                lo - 0.1 * width + 1.2 * width * x
            }
        }
    }

    /// A stamp within ±`span_ns` of [`NOW_NS`].
    pub fn stamp_near_now(&mut self, span_ns: u64) -> u64 {
        let offset = self.u64() % (2 * span_ns + 1);
        NOW_NS - span_ns + offset
    }
}

/// How many messages of a stream each check accepted.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Accepted {
    pub samples: usize,
    pub commands: usize,
    pub profiles: usize,
}

/// Feeds a stream of samples, commands and profiles built from `data`
/// through the receivers' checks.
pub fn check_messages(data: &[u8]) -> Accepted {
    let mut bytes = Bytes::new(data);
    let limits = SampleLimits::default();
    let mut tracker = SequenceTracker::new();
    let mut applied_generation = None;
    let mut accepted = Accepted::default();
    while !bytes.is_empty() {
        match bytes.u8() % 3 {
            0 => {
                let ok = check_one_sample(&sample(&mut bytes), &limits, &mut tracker);
                accepted.samples += usize::from(ok);
            }
            1 => {
                let ok = check_one_command(&command(&mut bytes), &mut bytes);
                accepted.commands += usize::from(ok);
            }
            _ => {
                let p = profile(&mut bytes);
                if check_one_profile(&p, applied_generation) {
                    applied_generation = Some(p.generation);
                    accepted.profiles += 1;
                }
            }
        }
    }
    accepted
}

/// A sample close to what a plant sends: version and sequence mostly right.
pub fn sample(b: &mut Bytes) -> SensorSample {
    let r = measurement::PHYSICAL_RANGES;
    let v = r.max_abs_mtu_velocity_mps;
    SensorSample {
        version: if b.u8() < 250 {
            PROTOCOL_VERSION
        } else {
            b.u32()
        },
        is_decision_tick: b.u8(),
        // Any u64, wrapping: the tracker must take every sequence.
        sequence: u64::from(b.u8() % 8).wrapping_add(if b.u8() < 16 { b.u64() } else { 0 }),
        plant_session: u64::from(b.u8() % 3),
        tick: b.u64(),
        tick_mono_ns: b.u64(),
        publish_mono_ns: b.stamp_near_now(10_000_000),
        plant_time_s: b.f64_near(0.0, 1.0e7),
        tendon_force_n: b.f64_near(r.tendon_force_n.0, r.tendon_force_n.1),
        mtu_length_m: b.f64_near(r.mtu_length_m.0, r.mtu_length_m.1),
        mtu_velocity_mps: b.f64_near(-v, v),
        activation: b.f64_near(r.activation.0, r.activation.1),
        excitation: b.f64_near(r.excitation.0, r.excitation.1),
        applied_actuator_force_n: b
            .f64_near(r.applied_actuator_force_n.0, r.applied_actuator_force_n.1),
        ..SensorSample::default()
    }
}

/// An accepted sample has every field finite and inside the physical ranges,
/// the controller's plausibility check (the same table) accepts it too, and
/// only an accepted sample moves the tracker. Returns whether it was accepted.
pub fn check_one_sample(
    s: &SensorSample,
    limits: &SampleLimits,
    tracker: &mut SequenceTracker,
) -> bool {
    let before = *tracker;
    let verdict = validate_sample(s, limits, tracker, NOW_NS);
    let r = &limits.physical;
    let (lo, hi) = r.applied_actuator_force_n;
    let plausible = r.contains_state(
        s.tendon_force_n,
        s.mtu_length_m,
        s.mtu_velocity_mps,
        s.activation,
    ) && r.contains_excitation(s.excitation)
        && s.applied_actuator_force_n.is_finite()
        && (lo..=hi).contains(&s.applied_actuator_force_n);
    match verdict {
        Ok(event) => {
            assert!(plausible, "accepted but implausible: {s:?}");
            assert_eq!(s.version, PROTOCOL_VERSION);
            assert_ne!(s.sequence, 0);
            assert!((0.0..=limits.max_plant_time_s).contains(&s.plant_time_s));
            assert!(s.publish_mono_ns <= NOW_NS + limits.max_future_ns);
            assert!(NOW_NS - s.publish_mono_ns.min(NOW_NS) <= limits.max_age_ns);
            assert_eq!(tracker.last(), Some((s.plant_session, s.sequence)));
            match (before.last(), event) {
                (None, SequenceEvent::First) => {}
                (Some((session, prev)), SequenceEvent::Next { skipped }) => {
                    assert_eq!(session, s.plant_session);
                    assert_eq!(skipped, s.sequence - prev - 1);
                }
                (Some(_), SequenceEvent::NewSession) => {}
                other => panic!("event {other:?} for {s:?}"),
            }
            true
        }
        Err(e) => {
            assert_eq!(*tracker, before, "a rejected sample moved the tracker");
            let physical = matches!(
                e,
                SampleError::NotFinite { .. } | SampleError::OutOfRange { .. }
            );
            // Only the physical fields (not plant time) are the controller's business.
            let time_ok = s.plant_time_s.is_finite()
                && (0.0..=limits.max_plant_time_s).contains(&s.plant_time_s);
            if physical && time_ok {
                assert!(!plausible, "refused as {e} but plausible: {s:?}");
            }
            assert!(!e.kind().is_empty());
            false
        }
    }
}

/// A command as tendond could publish it, or not.
pub fn command(b: &mut Bytes) -> ActuatorCommand {
    let limits = CommandLimits::default();
    ActuatorCommand {
        version: if b.u8() < 250 {
            PROTOCOL_VERSION
        } else {
            b.u32()
        },
        status: b.u8() % 8,
        flags: b.u8(),
        answers_sequence: u64::from(b.u8()),
        plant_session: u64::from(b.u8() % 3),
        tick: b.u64(),
        sample_publish_mono_ns: b.u64(),
        received_mono_ns: b.u64(),
        publish_mono_ns: b.stamp_near_now(40_000_000),
        actuator_force_n: b.f64_near(limits.actuator_min_n, limits.actuator_max_n),
        predicted_peak_n: b.f64_near(0.0, 1e4),
        predicted_peak_after_s: b.f64_near(0.0, 0.2),
        solve_time_ns: b.u64(),
        horizon_steps: b.u32(),
        interior_point_iterations: b.u32(),
        ..ActuatorCommand::default()
    }
}

/// An accepted command is finite, inside the limits, of a known status, of
/// this plant's session, answers a sample that was sent, and is fresh.
/// Returns whether it was accepted.
pub fn check_one_command(c: &ActuatorCommand, b: &mut Bytes) -> bool {
    let limits = CommandLimits::default();
    let session = u64::from(b.u8() % 3);
    let newest_sent = u64::from(b.u8());
    let Ok(()) = validate_command(c, &limits, session, newest_sent, NOW_NS) else {
        return false;
    };
    assert_eq!(c.version, PROTOCOL_VERSION);
    for v in [
        c.actuator_force_n,
        c.predicted_peak_n,
        c.predicted_peak_after_s,
    ] {
        assert!(v.is_finite(), "{c:?}");
    }
    assert!((limits.actuator_min_n..=limits.actuator_max_n).contains(&c.actuator_force_n));
    assert!(crate::CommandMode::try_from(c.status).is_ok(), "{c:?}");
    assert_eq!(c.plant_session, session);
    assert!(c.answers_sequence <= newest_sent);
    assert!(c.publish_mono_ns <= NOW_NS + limits.max_future_ns);
    assert!(NOW_NS - c.publish_mono_ns.min(NOW_NS) <= limits.max_age_ns);
    true
}

/// A profile with a hop count that may lie about the array.
pub fn profile(b: &mut Bytes) -> ExcitationProfile {
    let mut hops = [ProfileHop::default(); PROFILE_HOPS];
    for hop in &mut hops {
        *hop = ProfileHop {
            start_plant_time_s: b.f64_near(-1.0e7, 1.0e7),
            amplitude: b.f64_near(0.0, 1.0),
            period_s: b.f64_near(0.01, 10.0),
        };
    }
    ExcitationProfile {
        version: if b.u8() < 250 {
            PROTOCOL_VERSION
        } else {
            b.u32()
        },
        hop_count: u32::from(b.u8() % 8),
        generation: u64::from(b.u8() % 4),
        publish_mono_ns: b.u64(),
        amplitude: b.f64_near(0.0, 2.0),
        period_s: b.f64_near(0.05, 10.0),
        start_plant_time_s: b.f64_near(-1.0e7, 1.0e7),
        excitation_belief_scale: b.f64_near(0.0, 2.0),
        hops,
    }
}

/// An accepted profile has every number finite and in range, at most
/// [`PROFILE_HOPS`] hops in start order, and another generation than the
/// applied one. Returns whether it was accepted.
pub fn check_one_profile(p: &ExcitationProfile, applied_generation: Option<u64>) -> bool {
    if validate_profile(p, applied_generation).is_err() {
        return false;
    }
    assert_eq!(p.version, PROTOCOL_VERSION);
    assert_ne!(Some(p.generation), applied_generation);
    assert!((0.0..=2.0).contains(&p.amplitude), "{p:?}");
    assert!((0.05..=10.0).contains(&p.period_s), "{p:?}");
    assert!(p.start_plant_time_s.abs() <= 1.0e7, "{p:?}");
    assert!((0.0..=2.0).contains(&p.excitation_belief_scale), "{p:?}");
    assert!(p.hop_count as usize <= PROFILE_HOPS);
    let hops = p.hops();
    assert_eq!(hops.len(), p.hop_count as usize);
    for h in hops {
        assert!((0.0..=1.0).contains(&h.amplitude), "{p:?}");
        assert!((0.01..=10.0).contains(&h.period_s), "{p:?}");
        assert!(h.start_plant_time_s.abs() <= 1.0e7, "{p:?}");
    }
    assert!(
        hops.windows(2)
            .all(|w| w[0].start_plant_time_s <= w[1].start_plant_time_s)
    );
    true
}
