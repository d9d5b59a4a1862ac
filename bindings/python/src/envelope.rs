//! `EmgEnvelope`: `device::emg::Envelope`, the raw EMG to excitation chain
//! of DEVICE.md, sample by sample (`push`) or over a recording (`filter`).

use device::emg::{Envelope, EnvelopeError, EnvelopeSettings, MAX_RAW_MV};
use pyo3::buffer::PyBuffer;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyList};

/// Raw surface EMG [mV] at the amplifier's rate to the normalised envelope.
#[pyclass(module = "tendon_device", name = "EmgEnvelope")]
pub struct PyEmgEnvelope {
    inner: Envelope,
}

fn value_error(e: EnvelopeError) -> PyErr {
    PyValueError::new_err(e.to_string())
}

/// SciPy's sos rows (b0, b1, b2, 1, a1, a2) of the sections.
fn sos_rows<const S: usize>(rows: [[f64; 5]; S]) -> Vec<[f64; 6]> {
    rows.iter()
        .map(|&[b0, b1, b2, a1, a2]| [b0, b1, b2, 1.0, a1, a2])
        .collect()
}

impl PyEmgEnvelope {
    /// The raw samples of `raw`: a 1-D buffer of float64 read at once, else
    /// any iterable of numbers.
    fn samples(raw: &Bound<'_, PyAny>) -> PyResult<Vec<f64>> {
        if let Ok(buffer) = PyBuffer::<f64>::get(raw) {
            if buffer.dimensions() != 1 {
                return Err(PyValueError::new_err(format!(
                    "raw_mv must be one-dimensional, got {} dimensions",
                    buffer.dimensions()
                )));
            }
            return buffer.to_vec(raw.py());
        }
        let mut out = Vec::new();
        for (i, item) in raw.try_iter()?.enumerate() {
            let item = item?;
            out.push(item.extract::<f64>().map_err(|_| {
                PyValueError::new_err(format!(
                    "raw_mv[{i}] must be a number, got {}",
                    item.repr()
                        .map_or_else(|_| "?".to_owned(), |r| r.to_string())
                ))
            })?);
        }
        Ok(out)
    }
}

#[pymethods]
impl PyEmgEnvelope {
    #[new]
    #[pyo3(signature = (sample_rate_hz, high_pass_hz=20.0, low_pass_hz=6.0, mvc_mv=0.798))]
    fn new(
        sample_rate_hz: f64,
        high_pass_hz: f64,
        low_pass_hz: f64,
        mvc_mv: f64,
    ) -> PyResult<Self> {
        let settings = EnvelopeSettings {
            high_pass_hz,
            low_pass_hz,
            mvc_mv,
        };
        Ok(Self {
            inner: Envelope::new(sample_rate_hz, settings).map_err(value_error)?,
        })
    }

    /// The envelope in [0, 1] after the raw sample `raw_mv` [mV]. A value
    /// that is no EMG (not finite, beyond ±1e6 mV) raises `ValueError` and
    /// leaves the filter state as it was.
    fn push(&mut self, raw_mv: &Bound<'_, PyAny>) -> PyResult<f64> {
        let raw_mv = raw_mv.extract::<f64>().map_err(|_| {
            PyValueError::new_err(format!(
                "`raw_mv` must be a number, got {}",
                raw_mv
                    .repr()
                    .map_or_else(|_| "?".to_owned(), |r| r.to_string())
            ))
        })?;
        self.inner.try_push(raw_mv).map_err(value_error)
    }

    /// The envelope of a whole recording, from the zero state as SciPy's
    /// `sosfilt` starts (this object's own `push` state is left as it is).
    /// A numpy array in gives a numpy float64 array out, anything else a list.
    fn filter<'py>(&self, raw_mv: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
        let py = raw_mv.py();
        let mut samples = Self::samples(raw_mv)?;
        let mut envelope = self.inner.clone();
        envelope.reset();
        for (i, x) in samples.iter_mut().enumerate() {
            *x = envelope.try_push(*x).map_err(|_| {
                PyValueError::new_err(format!(
                    "raw_mv[{i}] = {x} is not finite or outside ±{MAX_RAW_MV} mV"
                ))
            })?;
        }
        let is_ndarray = raw_mv
            .get_type()
            .module()
            .is_ok_and(|m| m.to_str().is_ok_and(|m| m == "numpy"));
        if is_ndarray {
            let bytes: Vec<u8> = samples.iter().flat_map(|x| x.to_ne_bytes()).collect();
            let numpy = py.import("numpy")?;
            let array = numpy.call_method1("frombuffer", (PyBytes::new(py, &bytes), "float64"))?;
            return array.call_method0("copy");
        }
        Ok(PyList::new(py, samples)?.into_any())
    }

    /// Back to the zero state (a new session, an electrode replaced).
    fn reset(&mut self) {
        self.inner.reset();
    }

    #[getter]
    fn sample_rate_hz(&self) -> f64 {
        self.inner.sample_rate_hz()
    }
    #[getter]
    fn high_pass_hz(&self) -> f64 {
        self.inner.settings().high_pass_hz
    }
    #[getter]
    fn low_pass_hz(&self) -> f64 {
        self.inner.settings().low_pass_hz
    }
    #[getter]
    fn mvc_mv(&self) -> f64 {
        self.inner.settings().mvc_mv
    }
    /// The high-pass sections as SciPy's `butter(..., output='sos')` rows.
    #[getter]
    fn high_pass_sos(&self) -> Vec<[f64; 6]> {
        sos_rows(self.inner.high_pass_sections())
    }
    /// The low-pass section as SciPy's `butter(..., output='sos')` rows.
    #[getter]
    fn low_pass_sos(&self) -> Vec<[f64; 6]> {
        sos_rows(self.inner.low_pass_sections())
    }

    fn __repr__(&self) -> String {
        let s = self.inner.settings();
        format!(
            "EmgEnvelope(sample_rate_hz={:?}, high_pass_hz={:?}, low_pass_hz={:?}, mvc_mv={:?})",
            self.inner.sample_rate_hz(),
            s.high_pass_hz,
            s.low_pass_hz,
            s.mvc_mv
        )
    }
}
