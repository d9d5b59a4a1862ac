//! One measurement of the person and the device, shared from the lowest
//! crate that needs it: the device library fills it in, the protocol carries
//! it (as `SensorSample`), the controller decides on it. Also the physical
//! ranges that make a measurement plausible, which the protocol's sample
//! validation and the controller's plausibility check both read, and the
//! reference actuator limits, which the controller's configuration and the
//! device's command validation both start from.
#![forbid(unsafe_code)]

mod ranges;

pub use ranges::{PHYSICAL_RANGES, PhysicalRanges};

/// What the sensors report at one instant. C's `tendon_measurement` is this
/// very struct (the device library's C ABI takes it as it is).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Measurement {
    /// Time of the measurement (s), on the device's (or plant's) timeline:
    /// since the start of its session. The controller evaluates the
    /// expected excitation from it.
    pub time_s: f64,
    /// F_T, the tendon force (N).
    pub tendon_force_n: f64,
    pub mtu_length_m: f64,
    pub mtu_velocity_mps: f64,
    /// Muscle activation a in [0, 1]: the true activation in simulation; a
    /// device without an activation estimate passes the measured excitation.
    /// Read by the controller only with `activation_source = observed`.
    pub activation: f64,
    /// m(t), the measured excitation in [0, 1]: the normalised EMG envelope.
    pub excitation: f64,
    /// F_ac,−1: the actuator force applied now (N).
    pub applied_actuator_force_n: f64,
}

// The C header declares the struct, not its constants: C has no NaN
// literal to spell `REJECTED` with.
/// cbindgen:ignore
impl Measurement {
    /// A rejected sample's stand-in: non-finite, so a controller answers it
    /// with its fallback and never runs a solver on it.
    pub const REJECTED: Measurement = Measurement {
        time_s: f64::NAN,
        tendon_force_n: f64::NAN,
        mtu_length_m: f64::NAN,
        mtu_velocity_mps: f64::NAN,
        activation: f64::NAN,
        excitation: f64::NAN,
        applied_actuator_force_n: f64::NAN,
    };

    /// Whether every field is finite.
    pub fn is_finite(&self) -> bool {
        [
            self.time_s,
            self.tendon_force_n,
            self.mtu_length_m,
            self.mtu_velocity_mps,
            self.activation,
            self.excitation,
            self.applied_actuator_force_n,
        ]
        .iter()
        .all(|v| v.is_finite())
    }
}

/// The force range the actuator may be commanded to (N).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ActuatorRange {
    pub min_n: f64,
    /// Along the Achilles line of action.
    pub max_n: f64,
}

/// The reference parameter set's actuator limits: the default of the
/// controller's `[control]` limits and of a device's command validation, so
/// that a device that keeps its default accepts whatever a default tendond
/// commands.
pub const REFERENCE_ACTUATOR_LIMITS: ActuatorRange = ActuatorRange {
    min_n: 0.0,
    max_n: 1500.0,
};

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_rejected_measurement_is_not_finite_and_a_default_one_is() {
        assert!(!Measurement::REJECTED.is_finite());
        assert!(Measurement::default().is_finite());
        let one_nan = Measurement {
            excitation: f64::NAN,
            ..Measurement::default()
        };
        assert!(!one_nan.is_finite());
    }

    #[test]
    fn the_reference_actuator_limits_are_inside_the_physical_range() {
        let (lo, hi) = PHYSICAL_RANGES.applied_actuator_force_n;
        let r = REFERENCE_ACTUATOR_LIMITS;
        assert!(lo <= r.min_n && r.min_n < r.max_n && r.max_n <= hi);
    }
}
