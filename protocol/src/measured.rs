//! The one mapping between a measurement and its sample on the wire: the
//! measurement's `time_s` travels as `plant_time_s`, so that the wire
//! layout and its C header stay as they are.

use measurement::Measurement;

use crate::messages::SensorSample;

impl SensorSample {
    /// What the sample measured (the stamps, sequence and tick stay in the sample).
    pub fn measurement(&self) -> Measurement {
        Measurement {
            time_s: self.plant_time_s,
            tendon_force_n: self.tendon_force_n,
            mtu_length_m: self.mtu_length_m,
            mtu_velocity_mps: self.mtu_velocity_mps,
            activation: self.activation,
            excitation: self.excitation,
            applied_actuator_force_n: self.applied_actuator_force_n,
        }
    }

    /// A sample that carries `m`, every other field its default.
    pub fn of_measurement(m: &Measurement) -> SensorSample {
        SensorSample {
            plant_time_s: m.time_s,
            tendon_force_n: m.tendon_force_n,
            mtu_length_m: m.mtu_length_m,
            mtu_velocity_mps: m.mtu_velocity_mps,
            activation: m.activation,
            excitation: m.excitation,
            applied_actuator_force_n: m.applied_actuator_force_n,
            ..SensorSample::default()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_measurement_goes_through_a_sample_unchanged() {
        let m = Measurement {
            time_s: 1.25,
            tendon_force_n: 1800.0,
            mtu_length_m: 0.36,
            mtu_velocity_mps: -0.1,
            activation: 0.4,
            excitation: 0.5,
            applied_actuator_force_n: 120.0,
        };
        let s = SensorSample::of_measurement(&m);
        assert_eq!(s.plant_time_s, 1.25);
        assert_eq!(s.measurement(), m);
    }
}
