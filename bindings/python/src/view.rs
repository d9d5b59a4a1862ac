//! What the link reports, as Python sees it: the published sample's stamps,
//! events and counters as dicts, the status as a snake_case string.

use crate::link::PyDeviceLink;
use device::{Event, LinkCounters, LinkStatus, PUBLISHER_REFUSAL_REASONS, REJECT_REASONS};
use protocol::SensorSample;
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// What the link stamped on a published sample.
#[pyclass(module = "tendon_device", name = "Published", frozen, get_all)]
pub struct Published {
    /// The sample's sequence number (1, 2, ... in this session).
    pub sequence: u64,
    /// The ZOH tick it belongs to.
    pub tick: u64,
    /// Whether it opened a decision tick (its command is awaited).
    pub is_decision_tick: bool,
    /// t_k of its tick on CLOCK_MONOTONIC [ns].
    pub tick_mono_ns: u64,
    /// Its publish stamp on CLOCK_MONOTONIC [ns].
    pub publish_mono_ns: u64,
}

impl Published {
    pub fn of(s: &SensorSample) -> Self {
        Self {
            sequence: s.sequence,
            tick: s.tick,
            is_decision_tick: s.is_decision_tick(),
            tick_mono_ns: s.tick_mono_ns,
            publish_mono_ns: s.publish_mono_ns,
        }
    }
}

#[pymethods]
impl Published {
    fn __repr__(&self) -> String {
        format!(
            "Published(sequence={}, tick={}, is_decision_tick={}, tick_mono_ns={}, publish_mono_ns={})",
            self.sequence,
            self.tick,
            if self.is_decision_tick {
                "True"
            } else {
                "False"
            },
            self.tick_mono_ns,
            self.publish_mono_ns
        )
    }
}

/// `LinkStatus`'s variant in snake_case; `Lost { at_zero }` is "lost"
/// either way (`DeviceLink.at_zero()` tells which).
pub fn status(s: LinkStatus) -> &'static str {
    match s {
        LinkStatus::WaitingForController => "waiting_for_controller",
        LinkStatus::Active => "active",
        LinkStatus::Lost { .. } => "lost",
    }
}

/// One event: "kind" and its fields (a tick as a dict of its own).
pub fn event<'py>(py: Python<'py>, e: &Event) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    match *e {
        Event::FirstCommand { seq, wall_ns } => {
            d.set_item("kind", "first_command")?;
            d.set_item("seq", seq)?;
            d.set_item("wall_ns", wall_ns)?;
        }
        Event::Lost {
            first_missed,
            force_n,
            plant_ns,
            wall_ns,
        } => {
            let tick = PyDict::new(py);
            tick.set_item("index", first_missed.index)?;
            tick.set_item("seq", first_missed.seq)?;
            tick.set_item("intended_ns", first_missed.intended_ns)?;
            tick.set_item("plant_late", first_missed.plant_late)?;
            d.set_item("kind", "lost")?;
            d.set_item("first_missed", tick)?;
            d.set_item("force_n", force_n)?;
            d.set_item("plant_ns", plant_ns)?;
            d.set_item("wall_ns", wall_ns)?;
        }
        Event::ReachedZero { plant_ns, wall_ns } => {
            d.set_item("kind", "reached_zero")?;
            d.set_item("plant_ns", plant_ns)?;
            d.set_item("wall_ns", wall_ns)?;
        }
        Event::Regained {
            seq,
            plant_ns,
            wall_ns,
        } => {
            d.set_item("kind", "regained")?;
            d.set_item("seq", seq)?;
            d.set_item("plant_ns", plant_ns)?;
            d.set_item("wall_ns", wall_ns)?;
        }
    }
    Ok(d)
}

fn by_reason<'py>(
    py: Python<'py>,
    labels: &[&str],
    counts: &[u64],
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (label, count) in labels.iter().zip(counts) {
        d.set_item(*label, *count)?;
    }
    Ok(d)
}

/// Every field of `LinkCounters` by its name: the plain counts from
/// `LinkCounters::counts` (whose destructuring keeps them complete), then
/// the by-reason tables and the force extremes.
pub fn counters<'py>(py: Python<'py>, c: &LinkCounters) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (name, value) in c.counts() {
        d.set_item(name, value)?;
    }
    d.set_item(
        "rejected_by_reason",
        by_reason(py, &REJECT_REASONS, &c.rejected_by_reason)?,
    )?;
    d.set_item(
        "publishers_refused_by_reason",
        by_reason(
            py,
            &PUBLISHER_REFUSAL_REASONS,
            &c.publishers_refused_by_reason,
        )?,
    )?;
    d.set_item("command_force_min_n", c.command_force_min_n)?;
    d.set_item("command_force_max_n", c.command_force_max_n)?;
    Ok(d)
}

/// Iterates over a link's pending events; each step checks the thread and
/// that the link is open, as every call does.
#[pyclass(module = "tendon_device", name = "Events")]
pub struct Events {
    pub link: Py<PyDeviceLink>,
}

#[pymethods]
impl Events {
    fn __iter__(slf: PyRef<'_, Self>) -> PyRef<'_, Self> {
        slf
    }

    fn __next__<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        // A link busy on its own thread (in wait_command) is a RuntimeError, not a panic.
        self.link.bind(py).try_borrow_mut()?.next_event(py)
    }
}
