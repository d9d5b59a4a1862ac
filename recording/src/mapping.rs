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

    /// The names `--column` knows, each with its field (`excitation` and
    /// `actuator_force_n` as they are read today).
    pub const NAMES: [&'static str; 10] = [
        "t_s",
        "measured_excitation",
        "excitation",
        "activation",
        "tendon_force_n",
        "mtu_length_m",
        "mtu_velocity_mps",
        "applied_actuator_force_n",
        "actuator_force_n",
        "commanded_actuator_force_n",
    ];

    /// The field a `--column` name stands for.
    pub fn named(name: &str) -> Option<Field> {
        Some(match name {
            "t_s" => Field::Time,
            "measured_excitation" | "excitation" => Field::Excitation,
            "activation" => Field::Activation,
            "tendon_force_n" => Field::TendonForce,
            "mtu_length_m" => Field::MtuLength,
            "mtu_velocity_mps" => Field::MtuVelocity,
            "applied_actuator_force_n" | "actuator_force_n" => Field::ActuatorForce,
            "commanded_actuator_force_n" => Field::CommandedActuatorForce,
            _ => return None,
        })
    }

    /// The field's name as `--column` spells it.
    pub fn name(self) -> &'static str {
        match self {
            Field::Time => "t_s",
            Field::Excitation => "measured_excitation",
            Field::Activation => "activation",
            Field::TendonForce => "tendon_force_n",
            Field::MtuLength => "mtu_length_m",
            Field::MtuVelocity => "mtu_velocity_mps",
            Field::ActuatorForce => "applied_actuator_force_n",
            Field::CommandedActuatorForce => "commanded_actuator_force_n",
        }
    }

    /// The field's unit per one of `unit`, the unit a file gives its column
    /// (a C3D channel's `ANALOG:UNITS`); an empty unit is the field's own.
    /// None where the two are not the same quantity.
    pub fn per_unit(self, unit: &str) -> Option<f64> {
        let unit = unit.trim();
        if unit.is_empty() {
            return Some(1.0);
        }
        match self {
            Field::Time => None,
            Field::Excitation | Field::Activation => matches!(unit, "1" | "-").then_some(1.0),
            Field::TendonForce | Field::ActuatorForce | Field::CommandedActuatorForce => match unit
            {
                "N" => Some(1.0),
                "kN" => Some(1e3),
                _ => None,
            },
            Field::MtuLength => match unit {
                "m" => Some(1.0),
                "cm" => Some(1e-2),
                "mm" => Some(1e-3),
                _ => None,
            },
            Field::MtuVelocity => match unit {
                "m/s" => Some(1.0),
                "mm/s" => Some(1e-3),
                _ => None,
            },
        }
    }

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

    /// The mapping of an OpenSim Storage file: its `time` column, the
    /// device's names for the rest.
    pub fn storage() -> Self {
        Self::device().with(Field::Time, &["time"])
    }

    /// This mapping with `--column FIELD=NAME` options over it: each field
    /// named is read from the columns its options give, in their order.
    pub fn with_columns(mut self, options: &[String]) -> Result<Self, String> {
        let mut given: Vec<(Field, Vec<String>)> = Vec::new();
        for option in options {
            let (field, name) = option
                .split_once('=')
                .map(|(f, n)| (f.trim(), n.trim()))
                .filter(|(f, n)| !f.is_empty() && !n.is_empty())
                .ok_or_else(|| format!("`{option}`: expected FIELD=NAME"))?;
            let field = Field::named(field).ok_or_else(|| {
                format!(
                    "`{option}`: `{field}` is not a field; the fields are {}",
                    Field::NAMES.join(", ")
                )
            })?;
            match given.iter_mut().find(|(f, _)| *f == field) {
                Some((_, names)) => names.push(name.to_owned()),
                None => given.push((field, vec![name.to_owned()])),
            }
        }
        for (field, names) in given {
            self.names[field.index()] = names;
        }
        Ok(self)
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
