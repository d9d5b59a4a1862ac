//! Whether a measurement is one tendond accepts, checked before it is
//! published, so that a driver learns which field is wrong at once instead
//! of tendond dropping the sample. One source of truth: the protocol's own
//! check of a sample's contents, with the measurement's field names.
#![forbid(unsafe_code)]

use crate::core::Measurement;
use protocol::{PROTOCOL_VERSION, SampleError, SampleLimits, SensorSample, check_sample_contents};

/// A measurement field that tendond would refuse.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum MeasurementError {
    #[error("measurement `{field}` = {value} is not finite")]
    NotFinite { field: &'static str, value: f64 },
    #[error("measurement `{field}` = {value} is outside [{min}, {max}]")]
    OutOfRange {
        field: &'static str,
        value: f64,
        min: f64,
        max: f64,
    },
}

impl MeasurementError {
    /// The name of the offending [`Measurement`] field.
    pub fn field(&self) -> &'static str {
        match self {
            MeasurementError::NotFinite { field, .. }
            | MeasurementError::OutOfRange { field, .. } => field,
        }
    }
}

/// The device's check of a measurement before it is published (the
/// measurement type lives in the `measurement` crate, below the protocol).
pub trait CheckMeasurement {
    /// Every field finite and within `limits` (the ranges tendond checks;
    /// freshness and order are the link's and tendond's business). The
    /// first bad field, in declaration order, is named.
    fn check(&self, limits: &SampleLimits) -> Result<(), MeasurementError>;
}

impl CheckMeasurement for Measurement {
    fn check(&self, limits: &SampleLimits) -> Result<(), MeasurementError> {
        let sample = SensorSample {
            version: PROTOCOL_VERSION,
            sequence: 1,
            ..SensorSample::of_measurement(self)
        };
        // Publish stamp and "now" agree, so only the contents are judged.
        match check_sample_contents(&sample, limits, 0) {
            Ok(()) => Ok(()),
            Err(SampleError::NotFinite { field }) => {
                let field = measurement_field(field);
                Err(MeasurementError::NotFinite {
                    field,
                    value: value_of(self, field),
                })
            }
            Err(SampleError::OutOfRange {
                field,
                value,
                min,
                max,
            }) => Err(MeasurementError::OutOfRange {
                field: measurement_field(field),
                value,
                min,
                max,
            }),
            // Version, sequence and stamps are set above to values that pass.
            Err(_) => Ok(()),
        }
    }
}

fn value_of(m: &Measurement, field: &str) -> f64 {
    match field {
        "time_s" => m.time_s,
        "tendon_force_n" => m.tendon_force_n,
        "mtu_length_m" => m.mtu_length_m,
        "mtu_velocity_mps" => m.mtu_velocity_mps,
        "activation" => m.activation,
        "excitation" => m.excitation,
        _ => m.applied_actuator_force_n,
    }
}

/// The sample's name of a field to the measurement's.
fn measurement_field(sample_field: &'static str) -> &'static str {
    match sample_field {
        "plant_time_s" => "time_s",
        other => other,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn good() -> Measurement {
        Measurement {
            time_s: 1.5,
            tendon_force_n: 2500.0,
            mtu_length_m: 0.37,
            mtu_velocity_mps: -0.1,
            activation: 0.5,
            excitation: 0.6,
            applied_actuator_force_n: 100.0,
        }
    }

    #[test]
    fn a_plausible_measurement_passes() {
        assert_eq!(good().check(&SampleLimits::default()), Ok(()));
    }

    #[test]
    fn each_bad_field_is_named() {
        let limits = SampleLimits::default();
        type Set = fn(&mut Measurement, f64);
        let fields: [(&str, Set); 7] = [
            ("time_s", |m, v| m.time_s = v),
            ("tendon_force_n", |m, v| m.tendon_force_n = v),
            ("mtu_length_m", |m, v| m.mtu_length_m = v),
            ("mtu_velocity_mps", |m, v| m.mtu_velocity_mps = v),
            ("activation", |m, v| m.activation = v),
            ("excitation", |m, v| m.excitation = v),
            ("applied_actuator_force_n", |m, v| {
                m.applied_actuator_force_n = v
            }),
        ];
        for (name, set) in fields {
            for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
                let mut m = good();
                set(&mut m, bad);
                let e = m.check(&limits).unwrap_err();
                assert!(matches!(e, MeasurementError::NotFinite { .. }), "{e}");
                assert_eq!(e.field(), name);
                assert!(e.to_string().contains(name), "{e}");
            }
            let mut m = good();
            set(&mut m, -1.0e9);
            let e = m.check(&limits).unwrap_err();
            assert!(matches!(e, MeasurementError::OutOfRange { .. }), "{e}");
            assert_eq!(e.field(), name, "{e}");
        }
    }
}
