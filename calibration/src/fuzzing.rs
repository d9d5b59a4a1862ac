//! The invariants of the calibration's recording reader, checked on any
//! text: the body of the `calibrate_trace` fuzz target and of the test that
//! replays its corpus. Each check panics when an invariant breaks.

use crate::{CalibrationError, Recording};
use model::Params;

/// Longest trace the calibration itself is run on (samples): the fit's cost
/// grows with the trace, and the reader is what is fuzzed.
const MAX_CALIBRATED_SAMPLES: usize = 3000;

/// The calibration's reader on `text`, then the promises of an
/// accepted trace: one finite value per column and sample, time strictly
/// increasing, excitation in [0, 1], a finite duration and hop count; and a
/// calibration of it either refuses with a reason or returns valid, finite
/// estimates.
pub fn check_trace(text: &str) {
    let Ok(recording) = Recording::parse(text) else {
        return;
    };
    let n = recording.len();
    for column in [
        &recording.excitation,
        &recording.tendon_force_n,
        &recording.mtu_length_m,
        &recording.mtu_velocity_mps,
        &recording.actuator_force_n,
    ] {
        assert_eq!(column.len(), n);
        assert!(column.iter().all(|v| v.is_finite()));
    }
    assert!(recording.t_s.windows(2).all(|w| w[0] < w[1]));
    assert!(recording.t_s.iter().all(|t| t.is_finite()));
    assert!(recording.excitation.iter().all(|u| (0.0..=1.0).contains(u)));
    let duration_s = recording.duration_s();
    assert!(duration_s.is_finite() && duration_s >= 0.0, "{duration_s}");
    assert!(recording.hops() <= n.div_ceil(2));
    let _ = recording.to_string();

    if n > MAX_CALIBRATED_SAMPLES {
        return;
    }
    match crate::calibrate(
        &recording,
        &Params::default(),
        crate::DEFAULT_MAX_ITERATIONS,
    ) {
        Ok(c) => {
            assert!(c.params.validate().is_ok(), "{:?}", c.params);
            for v in [
                c.mass_kg.estimate,
                c.max_isometric_force_n.estimate,
                c.tendon_slack_length_m.estimate,
                c.tendon_normalized_stiffness.estimate,
                c.tendon_stiffness_n_per_m,
            ] {
                assert!(v.is_finite(), "{c:?}");
            }
        }
        Err(CalibrationError::Recording(e)) => panic!("read once, refused again: {e}"),
        Err(e) => assert!(!e.to_string().is_empty()),
    }
}
