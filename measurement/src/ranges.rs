//! What a measurement of the person and the device can physically be. One
//! table: the protocol's sample validation and the controller's plausibility
//! check both read it, so a sample is either accepted by both or by neither.

/// Physical ranges of one plant state as a sensor reports it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PhysicalRanges {
    /// Inclusive range of the tendon force (N). A tendon cannot push, but a
    /// force sensor on a slack tendon reads a little noise either side of
    /// zero: such a sample is a slack tendon, not a fault.
    pub tendon_force_n: (f64, f64),
    /// Exclusive range of the musculotendon length (m).
    pub mtu_length_m: (f64, f64),
    /// Largest |MTU velocity| (m/s).
    pub max_abs_mtu_velocity_mps: f64,
    /// Inclusive range of activation (a little slack around [0, 1] for integration error).
    pub activation: (f64, f64),
    /// Inclusive range of the excitation.
    pub excitation: (f64, f64),
    /// Inclusive range of the applied actuator force (N).
    pub applied_actuator_force_n: (f64, f64),
}

/// The ranges every receiver checks against.
pub const PHYSICAL_RANGES: PhysicalRanges = PhysicalRanges {
    tendon_force_n: (-1.0, 50_000.0),
    mtu_length_m: (0.0, 2.0),
    max_abs_mtu_velocity_mps: 50.0,
    activation: (-0.01, 1.01),
    excitation: (-0.01, 2.0),
    applied_actuator_force_n: (-20_000.0, 20_000.0),
};

impl PhysicalRanges {
    /// Whether a measured excitation is finite and inside its range.
    pub fn contains_excitation(&self, excitation: f64) -> bool {
        excitation.is_finite() && (self.excitation.0..=self.excitation.1).contains(&excitation)
    }

    /// Whether a tendon force, MTU length and velocity and activation are
    /// finite and inside these ranges.
    pub fn contains_state(
        &self,
        tendon_force_n: f64,
        mtu_length_m: f64,
        mtu_velocity_mps: f64,
        activation: f64,
    ) -> bool {
        let inside = |v: f64, (lo, hi): (f64, f64)| v.is_finite() && (lo..=hi).contains(&v);
        inside(tendon_force_n, self.tendon_force_n)
            && mtu_length_m.is_finite()
            && mtu_length_m > self.mtu_length_m.0
            && mtu_length_m < self.mtu_length_m.1
            && mtu_velocity_mps.is_finite()
            && mtu_velocity_mps.abs() <= self.max_abs_mtu_velocity_mps
            && inside(activation, self.activation)
    }
}
