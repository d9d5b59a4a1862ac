//! The protocol's sample validation and the controller's plausibility check
//! read one table of physical ranges: a sample is accepted by both or by
//! neither, so an accepted sample is never answered as rejected.

mod common;

use control::ControllerKind;
use protocol::{SampleLimits, SensorSample, check_sample_contents};

const NOW: u64 = 10_000_000_000;

fn sample() -> SensorSample {
    SensorSample {
        plant_time_s: 0.6,
        ..testkit::samples::plausible_sample(7, 1, NOW)
    }
}

/// Whether the controller treats the sample's state as plausible.
fn controller_accepts(s: &SensorSample) -> bool {
    let mut c = common::default_controller(ControllerKind::Pd);
    c.update(&s.measurement());
    c.counters().rejected_observations == 0
}

#[test]
fn a_noisy_slack_tendon_sample_is_accepted_by_both() {
    let mut s = sample();
    s.tendon_force_n = -0.6;
    assert_eq!(
        check_sample_contents(&s, &SampleLimits::default(), NOW),
        Ok(())
    );
    assert!(controller_accepts(&s));
}

#[test]
fn protocol_and_controller_agree_at_every_edge_of_the_table() {
    let r = SampleLimits::default().physical;
    let eps = 1e-6;
    let edges = |(lo, hi): (f64, f64)| [lo - eps, lo, lo + eps, hi - eps, hi, hi + eps, f64::NAN];
    type Set = fn(&mut SensorSample, f64);
    let fields: [(&str, (f64, f64), Set); 5] = [
        ("tendon_force_n", r.tendon_force_n, |s, v| {
            s.tendon_force_n = v
        }),
        ("mtu_length_m", r.mtu_length_m, |s, v| s.mtu_length_m = v),
        (
            "mtu_velocity_mps",
            (-r.max_abs_mtu_velocity_mps, r.max_abs_mtu_velocity_mps),
            |s, v| s.mtu_velocity_mps = v,
        ),
        ("activation", r.activation, |s, v| s.activation = v),
        (
            "applied_actuator_force_n",
            r.applied_actuator_force_n,
            |s, v| s.applied_actuator_force_n = v,
        ),
    ];
    for (name, range, set) in fields {
        for v in edges(range) {
            let mut s = sample();
            set(&mut s, v);
            let protocol = check_sample_contents(&s, &SampleLimits::default(), NOW).is_ok();
            assert_eq!(
                protocol,
                controller_accepts(&s),
                "{name} = {v}: protocol accepts {protocol}"
            );
        }
    }
}
