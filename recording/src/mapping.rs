//! Which column of a recording holds which of the project's fields.

/// A field of a [`crate::Row`]: one quantity of a `Measurement`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Field {
    /// Time (s), never going back.
    Time,
    /// The muscle excitation u in [0, 1] the row reports.
    Excitation,
    /// The muscle activation; optional: without it the excitation stands in.
    Activation,
    TendonForce,
    MtuLength,
    /// L̇_MT, lengthening positive.
    MtuVelocity,
    /// The actuator force applied from this row to the next.
    ActuatorForce,
    /// The force the device link handed the actuator (optional: a device
    /// without a lagging actuator records only the applied force).
    CommandedActuatorForce,
}

impl Field {
    /// Every field, in the order of [`Mapping`]'s table.
    pub const ALL: [Field; FIELDS] = [
        Field::Time,
        Field::Excitation,
        Field::Activation,
        Field::TendonForce,
        Field::MtuLength,
        Field::MtuVelocity,
        Field::ActuatorForce,
        Field::CommandedActuatorForce,
    ];

    /// Whether a recording may lack the field.
    pub fn optional(self) -> bool {
        matches!(self, Field::Activation | Field::CommandedActuatorForce)
    }

    fn index(self) -> usize {
        self as usize
    }
}

/// For each field, the column names that hold it, tried in order: the
/// first the header has is read.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Mapping {
    names: [Vec<String>; FIELDS],
}

/// How many fields a recording's rows have.
pub(crate) const FIELDS: usize = 8;

impl Mapping {
    /// The column contract of docs/drivers.md: `t_s`, the measured
    /// excitation (`measured_excitation`, else `excitation`), `activation`
    /// (optional), `tendon_force_n`, `mtu_length_m`, `mtu_velocity_mps` and
    /// the applied actuator force (`applied_actuator_force_n`, else
    /// `actuator_force_n`), and the commanded force
    /// (`commanded_actuator_force_n`, optional).
    pub fn device() -> Self {
        let names = |n: &[&str]| n.iter().map(|s| (*s).to_owned()).collect();
        Self {
            names: [
                names(&["t_s"]),
                names(&["measured_excitation", "excitation"]),
                names(&["activation"]),
                names(&["tendon_force_n"]),
                names(&["mtu_length_m"]),
                names(&["mtu_velocity_mps"]),
                names(&["applied_actuator_force_n", "actuator_force_n"]),
                names(&["commanded_actuator_force_n"]),
            ],
        }
    }

    /// The same mapping with `field` read from the first of `names` the
    /// header has (and from no other column).
    pub fn with(mut self, field: Field, names: &[&str]) -> Self {
        self.names[field.index()] = names.iter().map(|s| (*s).to_owned()).collect();
        self
    }

    /// The column names that hold `field`, in the order they are tried.
    pub fn names(&self, field: Field) -> &[String] {
        &self.names[field.index()]
    }
}

impl Default for Mapping {
    fn default() -> Self {
        Self::device()
    }
}
