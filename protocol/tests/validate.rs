//! The checks a receiver runs on what arrives, message by message: each
//! broken field is named, and a rejected sample leaves the sequence tracker
//! where it was.

use protocol::{
    ActuatorCommand, CommandError, CommandLimits, ExcitationProfile, PROTOCOL_VERSION, PlantLink,
    ProfileError, SampleError, SampleLimits, SensorSample, SequenceEvent, SequenceTracker,
    ServiceStatus, StatusError, TelemetryError, TelemetryRecord, check_sample_contents,
    validate_command, validate_profile, validate_sample, validate_status, validate_telemetry,
};

const NOW: u64 = 10_000_000_000;

fn sample(sequence: u64) -> SensorSample {
    testkit::samples::plausible_sample(sequence, 42, NOW)
}

/// What the full check says of sample `s` arriving after those `t` has seen.
fn feed(t: &mut SequenceTracker, s: &SensorSample) -> Result<SequenceEvent, SampleError> {
    validate_sample(s, &SampleLimits::default(), t, NOW)
}

/// What the contents check says of `sample(1)` with one field changed.
fn with(change: impl FnOnce(&mut SensorSample)) -> Result<(), SampleError> {
    let mut s = sample(1);
    change(&mut s);
    check_sample_contents(&s, &SampleLimits::default(), NOW)
}

#[test]
fn a_good_sample_passes_and_advances() {
    let mut t = SequenceTracker::new();
    assert_eq!(feed(&mut t, &sample(1)), Ok(SequenceEvent::First));
    assert_eq!(
        feed(&mut t, &sample(4)),
        Ok(SequenceEvent::Next { skipped: 2 })
    );
    assert_eq!(t.last(), Some((42, 4)));
}

#[test]
fn non_finite_and_out_of_range_fields_are_named() {
    assert_eq!(
        with(|s| s.tendon_force_n = f64::NAN),
        Err(SampleError::NotFinite {
            field: "tendon_force_n"
        })
    );
    assert_eq!(
        with(|s| s.mtu_velocity_mps = f64::INFINITY),
        Err(SampleError::NotFinite {
            field: "mtu_velocity_mps"
        })
    );
    assert!(matches!(
        with(|s| s.activation = 3.0),
        Err(SampleError::OutOfRange {
            field: "activation",
            ..
        })
    ));
    assert!(matches!(
        with(|s| s.mtu_length_m = 0.0),
        Err(SampleError::OutOfRange {
            field: "mtu_length_m",
            ..
        })
    ));
    assert!(matches!(
        with(|s| s.version = 99),
        Err(SampleError::WrongVersion { got: 99, .. })
    ));
}

#[test]
fn stale_and_future_samples_are_rejected() {
    let l = SampleLimits::default();
    let mut s = sample(1);
    s.publish_mono_ns = NOW - 6_000_000;
    assert_eq!(
        check_sample_contents(&s, &l, NOW),
        Err(SampleError::Stale {
            age_ns: 6_000_000,
            max_ns: 5_000_000
        })
    );
    s.publish_mono_ns = NOW + 2_000_000;
    assert_eq!(
        check_sample_contents(&s, &l, NOW),
        Err(SampleError::FromTheFuture {
            ahead_ns: 2_000_000
        })
    );
    // A little clock skew between two reads on different cores is fine.
    s.publish_mono_ns = NOW + 1000;
    assert!(check_sample_contents(&s, &l, NOW).is_ok());
}

#[test]
fn a_sample_on_the_device_timeline_is_never_stale_but_never_from_the_future() {
    let l = SampleLimits::default();
    let mut s = sample(1);
    s.timeline = protocol::timeline::DEVICE;
    s.publish_mono_ns = NOW - 10_000_000_000;
    assert!(check_sample_contents(&s, &l, NOW).is_ok());
    s.publish_mono_ns = NOW + 2_000_000;
    assert!(matches!(
        check_sample_contents(&s, &l, NOW),
        Err(SampleError::FromTheFuture { .. })
    ));
    // Any other value is judged as CLOCK_MONOTONIC's, the strict reading.
    s.timeline = 7;
    s.publish_mono_ns = NOW - 6_000_000;
    assert!(matches!(
        check_sample_contents(&s, &l, NOW),
        Err(SampleError::Stale { .. })
    ));
}

#[test]
fn sequence_going_back_or_repeating_is_rejected_and_not_accepted() {
    let mut t = SequenceTracker::new();
    feed(&mut t, &sample(10)).unwrap();
    assert_eq!(
        feed(&mut t, &sample(9)),
        Err(SampleError::SequenceWentBack {
            previous: 10,
            got: 9
        })
    );
    assert_eq!(
        feed(&mut t, &sample(10)),
        Err(SampleError::Repeated { sequence: 10 })
    );
    assert_eq!(t.last(), Some((42, 10)));
}

#[test]
fn a_restart_after_reset_or_a_new_session_is_a_new_plant() {
    let mut t = SequenceTracker::new();
    feed(&mut t, &sample(500)).unwrap();
    t.reset();
    assert_eq!(feed(&mut t, &sample(1)), Ok(SequenceEvent::First));
    let mut other = sample(1);
    other.plant_session = 43;
    feed(&mut t, &sample(7)).unwrap();
    assert_eq!(feed(&mut t, &other), Ok(SequenceEvent::NewSession));
    // Same session value but sequence 1 again: a restart, not "went back".
    feed(&mut t, &sample(9)).unwrap();
    let mut again = sample(1);
    again.plant_session = 43;
    assert_eq!(feed(&mut t, &again), Ok(SequenceEvent::NewSession));
}

#[test]
fn a_rejected_sample_does_not_advance_the_tracker() {
    let mut t = SequenceTracker::new();
    feed(&mut t, &sample(3)).unwrap();
    let mut bad = sample(1_000_000);
    bad.activation = f64::NAN;
    assert!(feed(&mut t, &bad).is_err());
    assert!(feed(&mut t, &sample(4)).is_ok());
}

fn command() -> ActuatorCommand {
    ActuatorCommand {
        version: PROTOCOL_VERSION,
        answers_sequence: 10,
        plant_session: 42,
        publish_mono_ns: NOW - 100_000,
        actuator_force_n: 300.0,
        ..ActuatorCommand::default()
    }
}

#[test]
fn commands_are_checked() {
    let l = CommandLimits::default();
    assert!(validate_command(&command(), &l, 42, 10, NOW).is_ok());
    let mut c = command();
    c.actuator_force_n = f64::NAN;
    assert_eq!(
        validate_command(&c, &l, 42, 10, NOW),
        Err(CommandError::NotFinite {
            field: "actuator_force_n"
        })
    );
    c.actuator_force_n = l.actuator_max_n + 1.0;
    assert!(matches!(
        validate_command(&c, &l, 42, 10, NOW),
        Err(CommandError::ForceOutOfLimits { .. })
    ));
    let mut c = command();
    c.status = 6;
    assert_eq!(
        validate_command(&c, &l, 42, 10, NOW),
        Err(CommandError::UnknownStatus(6))
    );
    assert!(matches!(
        validate_command(&command(), &l, 41, 10, NOW),
        Err(CommandError::OtherSession { .. })
    ));
    assert!(matches!(
        validate_command(&command(), &l, 42, 9, NOW),
        Err(CommandError::AnswersUnsentSample { .. })
    ));
    let mut c = command();
    c.publish_mono_ns = NOW - 30_000_000;
    assert!(matches!(
        validate_command(&c, &l, 42, 10, NOW),
        Err(CommandError::Stale { .. })
    ));
}

#[test]
fn profiles_are_checked() {
    let p = ExcitationProfile {
        version: PROTOCOL_VERSION,
        generation: 2,
        amplitude: 0.5,
        period_s: 0.5,
        excitation_belief_scale: 1.0,
        ..ExcitationProfile::default()
    };
    assert!(validate_profile(&p, None).is_ok());
    assert!(validate_profile(&p, Some(1)).is_ok());
    assert!(validate_profile(&p, Some(7)).is_ok());
    assert_eq!(
        validate_profile(&p, Some(2)),
        Err(ProfileError::Unchanged { generation: 2 })
    );
    let mut bad = p;
    bad.period_s = 0.0;
    assert!(matches!(
        validate_profile(&bad, None),
        Err(ProfileError::OutOfRange {
            field: "period_s",
            ..
        })
    ));
    bad.period_s = f64::NAN;
    assert_eq!(
        validate_profile(&bad, None),
        Err(ProfileError::NotFinite { field: "period_s" })
    );
}

#[test]
fn the_hops_of_a_profile_are_checked() {
    let hop = |start_plant_time_s: f64, amplitude: f64| protocol::ProfileHop {
        start_plant_time_s,
        amplitude,
        period_s: 0.4,
    };
    let mut p = ExcitationProfile {
        version: PROTOCOL_VERSION,
        generation: 2,
        amplitude: 1.0,
        period_s: 0.4,
        hop_count: 2,
        ..ExcitationProfile::default()
    };
    p.hops[0] = hop(1.0, 0.9);
    p.hops[1] = hop(1.4, 1.0);
    assert!(validate_profile(&p, None).is_ok());
    assert_eq!(p.hops().len(), 2);
    p.hops[1] = hop(0.9, 1.0);
    assert_eq!(
        validate_profile(&p, None),
        Err(ProfileError::HopsOutOfOrder)
    );
    p.hops[1] = hop(1.4, f64::NAN);
    assert!(matches!(
        validate_profile(&p, None),
        Err(ProfileError::NotFinite { .. })
    ));
    p.hops[1] = hop(1.4, 1.0);
    p.hop_count = protocol::PROFILE_HOPS as u32 + 1;
    assert!(matches!(
        validate_profile(&p, None),
        Err(ProfileError::OutOfRange {
            field: "hop_count",
            ..
        })
    ));
    // A count past the array never reads past it.
    assert_eq!(p.hops().len(), protocol::PROFILE_HOPS);
}

#[test]
fn status_is_checked() {
    let s = ServiceStatus {
        version: PROTOCOL_VERSION,
        plant_state: 1,
        ..ServiceStatus::default()
    };
    assert_eq!(validate_status(&s), Ok(PlantLink::Connected));
    let s = ServiceStatus {
        plant_state: 7,
        ..s
    };
    assert_eq!(validate_status(&s), Err(StatusError::UnknownPlantLink(7)));
}

#[test]
fn telemetry_is_checked() {
    let r = TelemetryRecord {
        version: PROTOCOL_VERSION,
        plant_state: 2,
        deadline_missed: 1,
        ..TelemetryRecord::default()
    };
    assert_eq!(validate_telemetry(&r), Ok(PlantLink::Lost));
    let wrong = TelemetryRecord { version: 1, ..r };
    assert!(matches!(
        validate_telemetry(&wrong),
        Err(TelemetryError::WrongVersion { got: 1, .. })
    ));
    let state = TelemetryRecord {
        plant_state: 3,
        ..r
    };
    assert_eq!(
        validate_telemetry(&state),
        Err(TelemetryError::UnknownPlantLink(3))
    );
    let flag = TelemetryRecord {
        reset_before: 2,
        ..r
    };
    assert!(matches!(
        validate_telemetry(&flag),
        Err(TelemetryError::NotAFlag {
            field: "reset_before",
            got: 2
        })
    ));
}
