//! `LinkConfig`: `device::LinkConfig` with its command limits flattened,
//! every argument checked when it is made: its type and the range this
//! class documents here, then `device::LinkConfig::check`, the rule the C
//! binding applies too.

use device::LinkConfig;
use protocol::CommandLimits;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

/// The largest actuator force a command limit may name [N]: what tendond
/// accepts as an applied force (`model::PHYSICAL_RANGES`).
const ACTUATOR_BOUND_N: f64 = 20_000.0;
const SECOND_NS: u64 = 1_000_000_000;

/// How the device samples and how strict it is with its controller.
#[pyclass(
    module = "tendon_device",
    name = "LinkConfig",
    frozen,
    eq,
    from_py_object
)]
#[derive(Clone, Copy, PartialEq)]
pub struct PyLinkConfig {
    pub inner: LinkConfig,
}

/// How Python shows `v`, for a message that says what was given.
fn shown(v: &Bound<'_, PyAny>) -> String {
    v.repr().map_or_else(|_| "?".to_owned(), |r| r.to_string())
}

/// `v` as an integer in [min, max] (`default` when absent), else a
/// ValueError naming the argument.
pub(crate) fn int_in(
    name: &str,
    v: Option<&Bound<'_, PyAny>>,
    default: u64,
    min: u64,
    max: u64,
) -> PyResult<u64> {
    let Some(v) = v else { return Ok(default) };
    // A float that is a whole number would pass silently as an int elsewhere;
    // here a count or a time in ns is an int.
    match v.extract::<u64>() {
        Ok(n) if (min..=max).contains(&n) => Ok(n),
        _ => Err(PyValueError::new_err(format!(
            "`{name}` must be an integer in [{min}, {max}], got {}",
            shown(v)
        ))),
    }
}

fn force_in(name: &str, v: Option<&Bound<'_, PyAny>>, default: f64) -> PyResult<f64> {
    let Some(v) = v else { return Ok(default) };
    match v.extract::<f64>() {
        Ok(f) if f.is_finite() && f.abs() <= ACTUATOR_BOUND_N => Ok(f),
        _ => Err(PyValueError::new_err(format!(
            "`{name}` must be a finite force in [-{ACTUATOR_BOUND_N}, {ACTUATOR_BOUND_N}] N, got {}",
            shown(v)
        ))),
    }
}

/// The slew limit [N/s]: a number > 0, `math.inf` for none.
fn rate_in(v: Option<&Bound<'_, PyAny>>, default: f64) -> PyResult<f64> {
    let Some(v) = v else { return Ok(default) };
    match v.extract::<f64>() {
        Ok(r) if r > 0.0 => Ok(r),
        _ => Err(PyValueError::new_err(format!(
            "`slew_limit_n_per_s` must be a rate > 0 N/s (math.inf: no limit), got {}",
            shown(v)
        ))),
    }
}

/// A `device::LinkConfig` field path as this class's keyword names it
/// (the command limits are flattened).
fn python_name(field: &'static str) -> &'static str {
    match field {
        "command_limits.actuator_min_n" => "actuator_min_n",
        "command_limits.actuator_max_n" => "actuator_max_n",
        "command_limits.max_age_ns" => "command_max_age_ns",
        "command_limits.max_future_ns" => "command_max_future_ns",
        other => other,
    }
}

#[pymethods]
impl PyLinkConfig {
    /// Every argument defaults to `device::LinkConfig::default()` (1 kHz,
    /// a tick every 10 samples, lost after 3 misses, a 50 ms ramp, the
    /// reference actuator limits 0 … 1500 N, commands at most 20 ms old, a
    /// slew limit of 50 000 N/s; `math.inf` turns it off).
    #[new]
    #[pyo3(signature = (*, sample_period_ns=None, samples_per_tick=None, lost_after_misses=None,
                        ramp_ns=None, actuator_min_n=None, actuator_max_n=None,
                        command_max_age_ns=None, command_max_future_ns=None,
                        slew_limit_n_per_s=None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        sample_period_ns: Option<&Bound<'_, PyAny>>,
        samples_per_tick: Option<&Bound<'_, PyAny>>,
        lost_after_misses: Option<&Bound<'_, PyAny>>,
        ramp_ns: Option<&Bound<'_, PyAny>>,
        actuator_min_n: Option<&Bound<'_, PyAny>>,
        actuator_max_n: Option<&Bound<'_, PyAny>>,
        command_max_age_ns: Option<&Bound<'_, PyAny>>,
        command_max_future_ns: Option<&Bound<'_, PyAny>>,
        slew_limit_n_per_s: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let d = LinkConfig::default();
        let dl = d.command_limits;
        let inner = LinkConfig {
            // 1 µs … 1 s: beyond either end no device samples, and the hold
            // period (period × samples per tick) stays far from overflow.
            sample_period_ns: int_in(
                "sample_period_ns",
                sample_period_ns,
                d.sample_period_ns,
                1_000,
                SECOND_NS,
            )?,
            samples_per_tick: int_in(
                "samples_per_tick",
                samples_per_tick,
                d.samples_per_tick,
                1,
                1_000,
            )?,
            lost_after_misses: int_in(
                "lost_after_misses",
                lost_after_misses,
                d.lost_after_misses.into(),
                1,
                1_000,
            )? as u32,
            ramp_ns: int_in("ramp_ns", ramp_ns, d.ramp_ns, 0, 60 * SECOND_NS)?,
            command_limits: CommandLimits {
                actuator_min_n: force_in("actuator_min_n", actuator_min_n, dl.actuator_min_n)?,
                actuator_max_n: force_in("actuator_max_n", actuator_max_n, dl.actuator_max_n)?,
                max_age_ns: int_in(
                    "command_max_age_ns",
                    command_max_age_ns,
                    dl.max_age_ns,
                    1,
                    10 * SECOND_NS,
                )?,
                max_future_ns: int_in(
                    "command_max_future_ns",
                    command_max_future_ns,
                    dl.max_future_ns,
                    0,
                    10 * SECOND_NS,
                )?,
            },
            slew_limit_n_per_s: rate_in(slew_limit_n_per_s, d.slew_limit_n_per_s)?,
        };
        inner
            .check()
            .map_err(|e| PyValueError::new_err(format!("`{}` {}", python_name(e.field), e.rule)))?;
        Ok(Self { inner })
    }

    #[getter]
    fn sample_period_ns(&self) -> u64 {
        self.inner.sample_period_ns
    }
    #[getter]
    fn samples_per_tick(&self) -> u64 {
        self.inner.samples_per_tick
    }
    #[getter]
    fn lost_after_misses(&self) -> u32 {
        self.inner.lost_after_misses
    }
    #[getter]
    fn ramp_ns(&self) -> u64 {
        self.inner.ramp_ns
    }
    #[getter]
    fn actuator_min_n(&self) -> f64 {
        self.inner.command_limits.actuator_min_n
    }
    #[getter]
    fn actuator_max_n(&self) -> f64 {
        self.inner.command_limits.actuator_max_n
    }
    #[getter]
    fn command_max_age_ns(&self) -> u64 {
        self.inner.command_limits.max_age_ns
    }
    #[getter]
    fn command_max_future_ns(&self) -> u64 {
        self.inner.command_limits.max_future_ns
    }
    #[getter]
    fn slew_limit_n_per_s(&self) -> f64 {
        self.inner.slew_limit_n_per_s
    }
    /// The hold period, which is also each tick's deadline after t_k [ns].
    #[getter]
    fn zoh_ns(&self) -> u64 {
        self.inner.zoh_ns()
    }

    fn __repr__(&self) -> String {
        let c = &self.inner;
        let l = &c.command_limits;
        format!(
            "LinkConfig(sample_period_ns={}, samples_per_tick={}, lost_after_misses={}, ramp_ns={}, \
             actuator_min_n={:?}, actuator_max_n={:?}, command_max_age_ns={}, \
             command_max_future_ns={}, slew_limit_n_per_s={:?})",
            c.sample_period_ns,
            c.samples_per_tick,
            c.lost_after_misses,
            c.ramp_ns,
            l.actuator_min_n,
            l.actuator_max_n,
            l.max_age_ns,
            l.max_future_ns,
            c.slew_limit_n_per_s
        )
    }
}
