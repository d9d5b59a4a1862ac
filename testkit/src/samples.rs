//! Messages as the validation tests build them: one that every check
//! accepts, of which a test then breaks a single field, so that the
//! protocol's checks and the controller's are judged on the same sample.

use protocol::{PROTOCOL_VERSION, SensorSample};

/// A decision-tick sample of a mid-hop state (1200 N, activation 0.4)
/// published 50 µs before `now_ns`, at plant time 10 ms a sequence number.
pub fn plausible_sample(sequence: u64, plant_session: u64, now_ns: u64) -> SensorSample {
    SensorSample {
        version: PROTOCOL_VERSION,
        is_decision_tick: 1,
        sequence,
        plant_session,
        publish_mono_ns: now_ns - 50_000,
        plant_time_s: 0.01 * sequence as f64,
        tendon_force_n: 1200.0,
        mtu_length_m: 0.35,
        mtu_velocity_mps: -0.2,
        activation: 0.4,
        excitation: 0.5,
        applied_actuator_force_n: 0.0,
        ..SensorSample::default()
    }
}
