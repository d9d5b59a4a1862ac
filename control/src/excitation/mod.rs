//! Predicting the coming excitation from the measured EMG envelope alone.
//!
//! The predictors see every published sample (1 kHz) through
//! `Controller::observe`, not only the decision samples (every 10 ms): at
//! `emg_noise` 0.05 a single sample says little, and an onset seen 10 ms
//! late costs a tenth of a hop's rise. Fed only the decision samples they
//! still work, with a later onset and a noisier amplitude.
//!
//! # Policy when unsure
//!
//! An under-predicted hop overshoots the threshold; an over-predicted one
//! costs some needless assistance. So the amplitude errs high, and the
//! onset is bracketed rather than guessed:
//! - the coming hop's amplitude is the largest of the last few hops' peaks
//!   (noise on the envelope lifts it further), times 1 + `amplitude_margin`;
//!   the hop under way is raised to what its samples so far show;
//! - the next onset is expected after the shortest of the last few periods,
//!   shortened by `early_fraction`; when it is late, it is expected now,
//!   until `stop_after_periods` periods have passed without one: then the
//!   person is taken to stand still and no hop is predicted;
//! - an early onset is not the safe error it looks: the tendon force's peak
//!   comes from the landing and the push-off together, and an onset
//!   expected too early can predict a lower peak than a later one brings.
//!   So [`ExcitationPredictor::predict_with_late_onset`] also gives the
//!   forecast of an onset a fraction of a period later, and the controller
//!   plans for whichever predicts the higher peak
//!   (docs/excitation-prediction.md, "The next onset");
//! - before any period is seen (the first hop of a start), the configured
//!   pace and amplitude stand in; before any onset, nothing is predicted,
//!   since a person at rest gives no sign of when they will start.

mod activation;
mod belief;
mod oscillator;
mod template;

pub use activation::MeasuredActivation;
pub use belief::ExcitationBelief;
pub use oscillator::OscillatorPredictor;
pub use template::TemplatePredictor;

use crate::config::ExcitationPredictorKind;

/// Samples of the onset detector's moving average.
const SMOOTHING_SAMPLES: usize = 8;
/// Hops remembered for the amplitude and the period.
const HISTORY: usize = 4;
/// A cycle longer than this is not a hop (the person stood still in between).
const MAX_PERIOD_S: f64 = 2.0;

/// The numbers of the policy above, and the prior of a start.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Policy {
    /// Envelope level (smoothed) that marks a hop's onset; 5 noise standard
    /// deviations of the smoothed envelope at `emg_noise` 0.05.
    pub onset_threshold: f64,
    /// The envelope must fall below this before the next onset counts.
    pub release_threshold: f64,
    pub amplitude_margin: f64,
    pub early_fraction: f64,
    pub stop_after_periods: f64,
    pub max_period_s: f64,
    /// The configured pace, until the person's own is seen.
    pub prior_amplitude: f64,
    pub prior_period_s: f64,
}

impl Policy {
    pub fn new(prior: model::HalfSine) -> Self {
        Self {
            onset_threshold: 0.08,
            release_threshold: 0.05,
            amplitude_margin: 0.05,
            early_fraction: 0.05,
            stop_after_periods: 2.0,
            max_period_s: MAX_PERIOD_S,
            prior_amplitude: prior.amplitude.clamp(0.0, 1.0),
            prior_period_s: prior.period_s.clamp(0.1, MAX_PERIOD_S),
        }
    }

    fn amplitude_with_margin(&self, amplitude: f64) -> f64 {
        (amplitude * (1.0 + self.amplitude_margin)).min(1.0)
    }

    /// When the next onset is expected, seen from `now_s`; None once the
    /// person is taken to stand still.
    fn next_onset_s(&self, history: &CycleHistory, onset_s: f64, now_s: f64) -> Option<f64> {
        let typical_s = history.period_s();
        if now_s - onset_s > self.stop_after_periods * typical_s {
            return None;
        }
        let expected_s = onset_s + history.shortest_period_s() * (1.0 - self.early_fraction);
        Some(expected_s.max(now_s))
    }
}

/// Onsets of the smoothed envelope, with hysteresis.
#[derive(Debug, Clone, Copy, Default)]
struct Onsets {
    window: [(f64, f64); SMOOTHING_SAMPLES],
    filled: usize,
    next: usize,
    sum: f64,
    /// Cleared by an onset, set again once the envelope falls below release.
    disarmed: bool,
    last_onset_s: Option<f64>,
}

impl Onsets {
    /// One sample; the onset time if this sample completes one.
    fn observe(&mut self, t_s: f64, m: f64, policy: &Policy) -> Option<f64> {
        if self.filled == SMOOTHING_SAMPLES {
            self.sum -= self.window[self.next].1;
        }
        self.window[self.next] = (t_s, m);
        self.sum += m;
        self.next = (self.next + 1) % SMOOTHING_SAMPLES;
        self.filled = (self.filled + 1).min(SMOOTHING_SAMPLES);
        let smoothed = self.smoothed();
        if self.disarmed {
            if smoothed < policy.release_threshold {
                self.disarmed = false;
            }
            return None;
        }
        if self.filled < SMOOTHING_SAMPLES || smoothed <= policy.onset_threshold {
            return None;
        }
        self.disarmed = true;
        // The moving average lags by half its window.
        let oldest_s = self.window[self.next % SMOOTHING_SAMPLES].0;
        let onset_s = 0.5 * (oldest_s + t_s);
        self.last_onset_s = Some(onset_s);
        Some(onset_s)
    }

    fn smoothed(&self) -> f64 {
        if self.filled == 0 {
            0.0
        } else {
            self.sum / self.filled as f64
        }
    }

    fn last_onset_s(&self) -> Option<f64> {
        self.last_onset_s
    }

    /// The time of the newest sample (None before the first).
    fn newest_s(&self) -> Option<f64> {
        (self.filled > 0)
            .then(|| self.window[(self.next + SMOOTHING_SAMPLES - 1) % SMOOTHING_SAMPLES].0)
    }
}

/// The last few hops' peaks and periods.
#[derive(Debug, Clone, Copy)]
struct CycleHistory {
    peaks: [f64; HISTORY],
    periods_s: [f64; HISTORY],
    count: usize,
    prior_amplitude: f64,
    prior_period_s: f64,
}

impl CycleHistory {
    fn new(prior_amplitude: f64, prior_period_s: f64) -> Self {
        Self {
            peaks: [0.0; HISTORY],
            periods_s: [0.0; HISTORY],
            count: 0,
            prior_amplitude,
            prior_period_s,
        }
    }

    fn push(&mut self, peak: f64, period_s: f64) {
        let i = self.count % HISTORY;
        self.peaks[i] = peak;
        self.periods_s[i] = period_s;
        self.count += 1;
    }

    fn kept(&self) -> usize {
        self.count.min(HISTORY)
    }

    /// Largest recent peak (the prior before any).
    fn amplitude(&self) -> f64 {
        match self.kept() {
            0 => self.prior_amplitude,
            n => self.peaks[..n].iter().copied().fold(0.0, f64::max),
        }
    }

    /// Mean recent period (the prior before any).
    fn period_s(&self) -> f64 {
        match self.kept() {
            0 => self.prior_period_s,
            n => self.periods_s[..n].iter().sum::<f64>() / n as f64,
        }
    }

    fn shortest_period_s(&self) -> f64 {
        match self.kept() {
            0 => self.prior_period_s,
            n => self.periods_s[..n]
                .iter()
                .copied()
                .fold(f64::INFINITY, f64::min),
        }
    }
}

/// The predictor the configuration chose.
#[derive(Debug, Clone)]
pub enum ExcitationPredictor {
    Template(Box<TemplatePredictor>),
    Oscillator(Box<OscillatorPredictor>),
}

impl ExcitationPredictor {
    pub fn new(kind: ExcitationPredictorKind, prior: model::HalfSine) -> Self {
        let policy = Policy::new(prior);
        match kind {
            ExcitationPredictorKind::Template => {
                Self::Template(Box::new(TemplatePredictor::new(policy)))
            }
            ExcitationPredictorKind::Oscillator => {
                Self::Oscillator(Box::new(OscillatorPredictor::new(policy)))
            }
        }
    }

    pub fn reset(&mut self) {
        match self {
            Self::Template(p) => p.reset(),
            Self::Oscillator(p) => p.reset(),
        }
    }

    /// One measured sample m(t).
    pub fn observe(&mut self, t_s: f64, measured_excitation: f64) {
        let m = measured_excitation.clamp(0.0, 1.0);
        match self {
            Self::Template(p) => p.observe(t_s, m),
            Self::Oscillator(p) => p.observe(t_s, m),
        }
    }

    /// û(t0 + i dt) for every i of `out`.
    pub fn predict(&self, t0_s: f64, dt_s: f64, out: &mut [f64]) {
        match self {
            Self::Template(p) => p.predict(t0_s, dt_s, out),
            Self::Oscillator(p) => p.predict(t0_s, dt_s, out),
        }
    }

    /// `predict` with the next hop's onset `late_s` later than expected;
    /// false where that changes nothing (no onset expected inside `out`'s
    /// span, or a predictor whose phase runs on without onsets).
    pub fn predict_with_late_onset(
        &self,
        t0_s: f64,
        dt_s: f64,
        out: &mut [f64],
        late_s: f64,
    ) -> bool {
        match self {
            Self::Template(p) => p.predict_with_late_onset(t0_s, dt_s, out, late_s),
            Self::Oscillator(_) => false,
        }
    }

    /// The person's typical period so far (the prior before any).
    pub fn period_s(&self) -> f64 {
        match self {
            Self::Template(p) => p.period_s(),
            Self::Oscillator(p) => p.period_s(),
        }
    }
}
