//! What the link reports, as Python sees it: the published sample's stamps,
//! events and counters as dicts, the status as a snake_case string.

use device::{Event, LinkCounters, LinkStatus, PUBLISHER_REFUSAL_REASONS, REJECT_REASONS, Tick};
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

/// A dict of the given fields, each under its own name (`name` alone for a
/// variable of that name).
macro_rules! fields {
    (@value $name:ident) => {
        $name
    };
    (@value $name:ident, $value:expr) => {
        $value
    };
    ($py:expr, $($name:ident $(: $value:expr)?),* $(,)?) => {{
        let d = PyDict::new($py);
        $(d.set_item(stringify!($name), fields!(@value $name $(, $value)?))?;)*
        d
    }};
}

/// One event: "kind" and its fields under their Rust names (a tick as a
/// dict of its own). The patterns name every field, so a field added to
/// `Event` or `Tick` does not compile until it is shown here.
pub fn event<'py>(py: Python<'py>, e: &Event) -> PyResult<Bound<'py, PyDict>> {
    Ok(match *e {
        Event::FirstCommand { seq, wall_ns } => fields!(py, kind: "first_command", seq, wall_ns),
        Event::Lost {
            first_missed:
                Tick {
                    index,
                    seq,
                    intended_ns,
                    plant_late,
                },
            force_n,
            plant_ns,
            wall_ns,
        } => fields!(
            py,
            kind: "lost",
            first_missed: fields!(py, index, seq, intended_ns, plant_late),
            force_n,
            plant_ns,
            wall_ns,
        ),
        Event::ReachedZero { plant_ns, wall_ns } => {
            fields!(py, kind: "reached_zero", plant_ns, wall_ns)
        }
        Event::Regained {
            seq,
            plant_ns,
            wall_ns,
        } => fields!(py, kind: "regained", seq, plant_ns, wall_ns),
        Event::SlewLimited {
            commanded_n,
            plant_ns,
            wall_ns,
        } => fields!(py, kind: "slew_limited", commanded_n, plant_ns, wall_ns),
    })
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
