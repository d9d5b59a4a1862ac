//! The excitation the controller expected at its last update, as the
//! status and telemetry report it.

/// The excitation expected over horizon_max at the predictor's step:
/// `excitation[i]` at `t0_s + i · dt_s`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Forecast<'a> {
    /// The time of the update's observation (s, the plant's clock).
    pub t0_s: f64,
    pub dt_s: f64,
    pub excitation: &'a [f64],
}

/// The buffer the updates fill, allocated once.
#[derive(Debug)]
pub(super) struct ForecastBuffer {
    pub(super) t0_s: f64,
    pub(super) excitation: Vec<f64>,
    /// Another hypothesis of the same span (a later onset), filled and
    /// swapped with `excitation` when it predicts the higher peak.
    pub(super) alternative: Vec<f64>,
}

impl ForecastBuffer {
    pub(super) fn new(steps: usize) -> Self {
        Self {
            t0_s: 0.0,
            excitation: vec![0.0; steps + 1],
            alternative: vec![0.0; steps + 1],
        }
    }

    pub(super) fn view(&self, dt_s: f64) -> Forecast<'_> {
        Forecast {
            t0_s: self.t0_s,
            dt_s,
            excitation: &self.excitation,
        }
    }
}
