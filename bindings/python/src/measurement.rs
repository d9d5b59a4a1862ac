//! A measurement from Python keyword arguments: every field of
//! `device::Measurement` by name, each a finite number within what tendond
//! accepts, or a `ValueError` that names the field.

use device::{CheckMeasurement, Measurement};
use protocol::validate::SampleLimits;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString};

/// The fields of `device::Measurement`, in its order.
pub const FIELDS: [&str; 7] = [
    "time_s",
    "tendon_force_n",
    "mtu_length_m",
    "mtu_velocity_mps",
    "activation",
    "excitation",
    "applied_actuator_force_n",
];

fn slot(m: &mut Measurement, i: usize) -> &mut f64 {
    match i {
        0 => &mut m.time_s,
        1 => &mut m.tendon_force_n,
        2 => &mut m.mtu_length_m,
        3 => &mut m.mtu_velocity_mps,
        4 => &mut m.activation,
        5 => &mut m.excitation,
        _ => &mut m.applied_actuator_force_n,
    }
}

/// The measurement the keyword arguments give, checked against `limits` by
/// `Measurement::check` (the protocol's own check of a sample's contents).
/// Nothing is allocated unless an argument is refused.
pub fn from_kwargs(
    kwargs: Option<&Bound<'_, PyDict>>,
    limits: &SampleLimits,
) -> PyResult<Measurement> {
    let mut m = Measurement::default();
    let mut seen = [false; FIELDS.len()];
    if let Some(kwargs) = kwargs {
        for (key, value) in kwargs.iter() {
            let key = key.cast_into::<PyString>()?;
            let name = key.to_str()?;
            let Some(i) = FIELDS.iter().position(|f| *f == name) else {
                return Err(PyValueError::new_err(format!(
                    "unknown field `{name}`; a measurement has {}",
                    FIELDS.join(", ")
                )));
            };
            *slot(&mut m, i) = value.extract::<f64>().map_err(|_| {
                PyValueError::new_err(format!(
                    "`{name}` must be a number, got {}",
                    value
                        .get_type()
                        .name()
                        .map_or_else(|_| "?".to_owned(), |n| n.to_string())
                ))
            })?;
            seen[i] = true;
        }
    }
    if let Some(i) = seen.iter().position(|s| !s) {
        let missing: Vec<&str> = (i..FIELDS.len())
            .filter(|&j| !seen[j])
            .map(|j| FIELDS[j])
            .collect();
        return Err(PyValueError::new_err(format!(
            "missing field `{}` (missing: {})",
            FIELDS[i],
            missing.join(", ")
        )));
    }
    m.check(limits)
        .map_err(|e| PyValueError::new_err(e.to_string()))?;
    Ok(m)
}
