//! `tendon_device._native`: the device crate for Python drivers. Every
//! decision (stamps, decision ticks, the hold, deadlines, the ramp to zero,
//! command validation, the EMG envelope) is the Rust crate's; this layer
//! only converts, validates what Python hands in, and turns each failure
//! into an exception (`ValueError` for a bad value, naming it;
//! `RuntimeError` for a closed link or a foreign thread; `IpcError`, an
//! `OSError`, for iceoryx2).

mod config;
mod envelope;
mod link;
mod measurement;
mod thread_bound;
mod view;

use pyo3::prelude::*;

#[pymodule]
#[pyo3(name = "_native")]
fn native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<link::PyDeviceLink>()?;
    m.add_class::<config::PyLinkConfig>()?;
    m.add_class::<envelope::PyEmgEnvelope>()?;
    m.add_class::<view::Published>()?;
    m.add_class::<link::Events>()?;
    m.add("IpcError", m.py().get_type::<link::IpcError>())?;
    m.add("MEASUREMENT_FIELDS", measurement::FIELDS.to_vec())?;
    m.add("REJECT_REASONS", device::REJECT_REASONS.to_vec())?;
    m.add(
        "PUBLISHER_REFUSAL_REASONS",
        device::PUBLISHER_REFUSAL_REASONS.to_vec(),
    )?;
    Ok(())
}
