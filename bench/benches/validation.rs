//! Checking what arrives, as the control loop and the plant do on every
//! message: a good sensor sample (contents, freshness and order), a bad one
//! (rejected at the first non-finite field), and a good actuator command.
//!
//! `cargo bench -p bench --bench validation`

use criterion::{Criterion, criterion_group, criterion_main};
use protocol::{
    ActuatorCommand, CommandLimits, PROTOCOL_VERSION, SampleLimits, SensorSample, SequenceTracker,
    validate_command, validate_sample,
};
use rt::clock::monotonic_ns;
use std::hint::black_box;

/// A plausible mid-hop sample, published just now.
fn sample(sequence: u64, now_ns: u64) -> SensorSample {
    SensorSample {
        version: PROTOCOL_VERSION,
        is_decision_tick: 1,
        sequence,
        plant_session: 7,
        tick: sequence / 10,
        tick_mono_ns: now_ns - 20_000,
        publish_mono_ns: now_ns - 10_000,
        plant_time_s: 1.23,
        tendon_force_n: 2870.0,
        mtu_length_m: 0.372,
        mtu_velocity_mps: -0.05,
        activation: 0.61,
        excitation: 0.83,
        applied_actuator_force_n: 240.0,
        ..SensorSample::default()
    }
}

fn bench_validation(c: &mut Criterion) {
    let limits = SampleLimits::default();
    let now_ns = monotonic_ns();
    let mut tracker = SequenceTracker::new();
    let mut sequence = 1u64;
    c.bench_function("validate_sample_accepted", |b| {
        b.iter(|| {
            sequence += 1;
            let s = sample(sequence, now_ns);
            validate_sample(black_box(&s), &limits, &mut tracker, black_box(now_ns))
        })
    });

    let mut bad = sample(2, now_ns);
    bad.mtu_velocity_mps = f64::NAN;
    let mut tracker = SequenceTracker::new();
    c.bench_function("validate_sample_rejected_nan", |b| {
        b.iter(|| validate_sample(black_box(&bad), &limits, &mut tracker, black_box(now_ns)))
    });

    let command = ActuatorCommand {
        version: PROTOCOL_VERSION,
        status: 1,
        answers_sequence: 41,
        plant_session: 7,
        tick: 4,
        sample_publish_mono_ns: now_ns - 300_000,
        received_mono_ns: now_ns - 250_000,
        publish_mono_ns: now_ns - 10_000,
        actuator_force_n: 420.0,
        ..ActuatorCommand::default()
    };
    let command_limits = CommandLimits {
        actuator_max_n: 1500.0,
        ..CommandLimits::default()
    };
    c.bench_function("validate_command_accepted", |b| {
        b.iter(|| {
            validate_command(
                black_box(&command),
                &command_limits,
                7,
                41,
                black_box(now_ns),
            )
        })
    });
}

criterion_group!(benches, bench_validation);
criterion_main!(benches);
