//! `DeviceLink`: `device::DeviceLink` for Python, on the thread that opened
//! it, until `close()`.

use crate::config::PyLinkConfig;
use crate::measurement;
use crate::thread_bound::ThreadBound;
use crate::view;
use device::DeviceLink;
use protocol::validate::SampleLimits;
use protocol::{IpcOptions, OpenError};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::time::Duration;

pyo3::create_exception!(
    tendon_device,
    IpcError,
    pyo3::exceptions::PyOSError,
    "iceoryx2 failed: a service could not be opened, or a sample not sent."
);

/// The longest `wait_command` [s]: a lockstep driver waits 0.5 s per tick.
const MAX_WAIT_S: f64 = 3600.0;
/// `wait_command` waits in slices this long, so that Ctrl-C (a Python
/// signal handler) is seen within one slice.
const WAIT_SLICE: Duration = Duration::from_millis(50);

/// A device's end of the protocol for one tendond instance.
#[pyclass(module = "tendon_device", name = "DeviceLink")]
pub struct PyDeviceLink {
    /// `None` once closed.
    link: Option<ThreadBound<DeviceLink>>,
    limits: SampleLimits,
    config: PyLinkConfig,
    instance: String,
}

fn open_error(e: OpenError) -> PyErr {
    match e {
        OpenError::Config(_)
        | OpenError::Name(_)
        | OpenError::NodeName(_)
        | OpenError::LinkConfig(_) => PyValueError::new_err(e.to_string()),
        other => IpcError::new_err(other.to_string()),
    }
}

impl PyDeviceLink {
    fn link(&mut self) -> PyResult<&mut DeviceLink> {
        match self.link.as_mut() {
            None => Err(PyRuntimeError::new_err("the DeviceLink is closed")),
            Some(bound) => bound.get_mut().map_err(|_| wrong_thread()),
        }
    }

    fn link_ref(&self) -> PyResult<&DeviceLink> {
        match self.link.as_ref() {
            None => Err(PyRuntimeError::new_err("the DeviceLink is closed")),
            Some(bound) => bound.get().map_err(|_| wrong_thread()),
        }
    }
}

fn wrong_thread() -> PyErr {
    PyRuntimeError::new_err(
        "the DeviceLink is used from a thread other than the one that opened it \
         (iceoryx2 ports cannot move between threads): open it on the thread that drives the device",
    )
}

/// The latest device time a link takes [ns]: 1e7 s, the protocol's
/// largest plant time; a deadline after it stays far from overflow.
const MAX_DEVICE_NS: u64 = 10_000_000 * 1_000_000_000;

fn device_ns_of(v: &Bound<'_, PyAny>) -> PyResult<u64> {
    crate::config::int_in("device_ns", Some(v), 0, 0, MAX_DEVICE_NS)
}

#[pymethods]
impl PyDeviceLink {
    /// Opens the link of `instance` as node `node_name`, on the iceoryx2
    /// root and prefix of `TENDON_IOX2_ROOT` / `TENDON_IOX2_PREFIX` (as
    /// tendond reads them).
    #[new]
    #[pyo3(signature = (node_name, instance, config=None))]
    fn new(node_name: &str, instance: &str, config: Option<PyLinkConfig>) -> PyResult<Self> {
        let config = config.unwrap_or(PyLinkConfig {
            inner: device::LinkConfig::default(),
        });
        let link = DeviceLink::open(node_name, instance, &IpcOptions::from_env(), config.inner)
            .map_err(open_error)?;
        Ok(Self {
            link: Some(ThreadBound::new(link)),
            limits: SampleLimits::default(),
            config,
            instance: instance.to_owned(),
        })
    }

    /// Publishes a measurement now (CLOCK_MONOTONIC), as a device paced by
    /// its own clock does. Keyword arguments: every field of a measurement.
    #[pyo3(signature = (**measurement))]
    fn publish(&mut self, measurement: Option<&Bound<'_, PyDict>>) -> PyResult<view::Published> {
        let m = measurement::from_kwargs(measurement, &self.limits)?;
        let sample = self
            .link()?
            .publish(&m)
            .map_err(|e| IpcError::new_err(e.to_string()))?;
        Ok(view::Published::of(&sample))
    }

    /// Publishes a measurement as the sample at `device_ns` on the device's
    /// own timeline (a simulation, a replay): nothing of it is judged by the
    /// wall clock.
    #[pyo3(signature = (device_ns, **measurement))]
    fn publish_at(
        &mut self,
        device_ns: &Bound<'_, PyAny>,
        measurement: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<view::Published> {
        let device_ns = device_ns_of(device_ns)?;
        let m = measurement::from_kwargs(measurement, &self.limits)?;
        let sample = self
            .link()?
            .publish_at(&m, device_ns)
            .map_err(|e| IpcError::new_err(e.to_string()))?;
        Ok(view::Published::of(&sample))
    }

    /// The force to apply now [N]: the held command, the ramp to zero, or zero.
    fn force_now(&mut self) -> PyResult<f64> {
        Ok(self.link()?.force_now())
    }

    /// The force to apply at `device_ns` on the device's own timeline [N].
    fn force_at(&mut self, device_ns: &Bound<'_, PyAny>) -> PyResult<f64> {
        let device_ns = device_ns_of(device_ns)?;
        Ok(self.link()?.force_at(device_ns))
    }

    /// Waits at most `timeout_s` for the command that answers the newest
    /// decision tick; True once it is answered (also when the answer was
    /// refused and zero applied), False on timeout or with no tick open.
    /// Other Python threads run meanwhile; Ctrl-C interrupts it.
    fn wait_command(&mut self, py: Python<'_>, timeout_s: f64) -> PyResult<bool> {
        if !(timeout_s.is_finite() && (0.0..=MAX_WAIT_S).contains(&timeout_s)) {
            return Err(PyValueError::new_err(format!(
                "`timeout_s` = {timeout_s} must be finite and in [0, {MAX_WAIT_S}] s"
            )));
        }
        let bound = match self.link.as_mut() {
            None => return Err(PyRuntimeError::new_err("the DeviceLink is closed")),
            Some(bound) if !bound.is_owner() => return Err(wrong_thread()),
            Some(bound) => bound,
        };
        let give_up = std::time::Instant::now() + Duration::from_secs_f64(timeout_s);
        loop {
            let left = give_up.saturating_duration_since(std::time::Instant::now());
            let slice = left.min(WAIT_SLICE);
            // Detached from the interpreter on this same thread, so the
            // link stays on its owner thread.
            let answered = py.detach(|| bound.get_mut().map(|link| link.wait_command(slice)));
            match answered {
                Ok(true) => return Ok(true),
                Ok(false) if slice >= left => return Ok(false),
                Ok(false) => py.check_signals()?,
                Err(_) => return Err(wrong_thread()),
            }
        }
    }

    /// The oldest event not yet collected, as a dict with a "kind"
    /// ("first_command", "lost", "reached_zero", "regained") and its
    /// fields, or None.
    pub(crate) fn next_event<'py>(
        &mut self,
        py: Python<'py>,
    ) -> PyResult<Option<Bound<'py, PyDict>>> {
        let event = self.link()?.next_event();
        event.map(|e| view::event(py, &e)).transpose()
    }

    /// An iterator over the events not yet collected (see `next_event`).
    fn events(slf: Bound<'_, Self>) -> PyResult<Events> {
        slf.try_borrow()?.link_ref()?;
        Ok(Events { link: slf.unbind() })
    }

    /// Everything the link counted since it opened, by the names of
    /// `device::LinkCounters`; counts by reason are dicts of reason to count.
    fn counters<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        view::counters(py, self.link_ref()?.counters())
    }

    /// "waiting_for_controller", "active" or "lost" (ramping to zero or,
    /// see `at_zero()`, there).
    fn status(&self) -> PyResult<&'static str> {
        Ok(view::status(self.link_ref()?.status()))
    }

    /// Whether the controller is lost and the ramp has reached zero.
    fn at_zero(&self) -> PyResult<bool> {
        Ok(matches!(
            self.link_ref()?.status(),
            device::LinkStatus::Lost { at_zero: true }
        ))
    }

    /// Whether a controller is there: someone publishes commands and
    /// subscribes to samples.
    fn controller_present(&self) -> PyResult<bool> {
        Ok(self.link_ref()?.controller_present())
    }

    #[getter]
    fn config(&self) -> PyLinkConfig {
        self.config
    }

    #[getter]
    fn instance(&self) -> &str {
        &self.instance
    }

    #[getter]
    fn closed(&self) -> bool {
        self.link.is_none()
    }

    /// Closes the link (its iceoryx2 ports and node). Closing twice is
    /// allowed; every other call after it raises RuntimeError.
    fn close(&mut self) -> PyResult<()> {
        match self.link.as_ref() {
            None => Ok(()),
            Some(bound) if !bound.is_owner() => Err(wrong_thread()),
            Some(_) => {
                self.link = None;
                Ok(())
            }
        }
    }

    fn __enter__(slf: Bound<'_, Self>) -> PyResult<Bound<'_, Self>> {
        slf.try_borrow()?.link_ref()?;
        Ok(slf)
    }

    #[pyo3(signature = (*_exc))]
    fn __exit__(&mut self, _exc: &Bound<'_, pyo3::types::PyTuple>) -> PyResult<bool> {
        self.close()?;
        Ok(false)
    }

    fn __repr__(&self) -> String {
        let state = if self.link.is_none() {
            "closed"
        } else {
            "open"
        };
        format!("DeviceLink(instance={:?}, {state})", self.instance)
    }
}

/// Iterates over a link's pending events; each step checks the thread and
/// that the link is open, as every call does.
#[pyclass(module = "tendon_device", name = "Events")]
pub struct Events {
    link: Py<PyDeviceLink>,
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
