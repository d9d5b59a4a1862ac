//! Adaptive frequency oscillator (Righetti et al. 2006; Ronsse et al. 2011):
//! a phase oscillator whose phase and frequency are pulled by the error
//! between the measured envelope and a Fourier series of the phase, whose
//! coefficients are learned at the same time. The coming excitation is the
//! series at the phase run forward at the learned frequency.
//!
//! ŷ(φ) = α0 + b1 sin φ + Σ_{i=2..H} (a_i cos iφ + b_i sin iφ) (no cos φ
//! term, which pins the phase to the fundamental's sine), e = m − ŷ, and
//!
//! ```text
//! φ̇ = ω + ν_φ e cos φ / b1,   ω̇ = ν_ω e cos φ / b1,   ċ = η e ∂ŷ/∂c
//! ```
//!
//! Onsets gate it: before the first onset and once none has come for a
//! while, no hop is predicted; the first onset after standing sets φ = 0.

use super::{Onsets, Policy};

/// Harmonics of the series.
const HARMONICS: usize = 6;
const PHASE_GAIN: f64 = 8.0;
const FREQUENCY_GAIN: f64 = 6.0;
const LEARNING_GAIN: f64 = 4.0;
/// Frequencies the oscillator may take (rad/s): periods of 0.15 s to 2 s.
const OMEGA_RANGE: (f64, f64) = (std::f64::consts::PI, 42.0);

#[derive(Debug, Clone)]
pub struct OscillatorPredictor {
    onsets: Onsets,
    phase: f64,
    omega: f64,
    offset: f64,
    cos_coeffs: [f64; HARMONICS + 1],
    sin_coeffs: [f64; HARMONICS + 1],
    last_t_s: Option<f64>,
    /// The envelope's peak over the current and the previous onset cycle.
    recent_peak: f64,
    cycle_peak: f64,
    policy: Policy,
}

impl OscillatorPredictor {
    pub fn new(policy: Policy) -> Self {
        let mut p = Self {
            onsets: Onsets::default(),
            phase: 0.0,
            omega: 0.0,
            offset: 0.0,
            cos_coeffs: [0.0; HARMONICS + 1],
            sin_coeffs: [0.0; HARMONICS + 1],
            last_t_s: None,
            recent_peak: 0.0,
            cycle_peak: 0.0,
            policy,
        };
        p.reset();
        p
    }

    /// The half sine of the configured pace, as its Fourier series.
    pub fn reset(&mut self) {
        let a = self.policy.prior_amplitude;
        self.onsets = Onsets::default();
        self.phase = 0.0;
        self.omega = std::f64::consts::TAU / self.policy.prior_period_s;
        self.offset = a / std::f64::consts::PI;
        self.cos_coeffs = [0.0; HARMONICS + 1];
        self.sin_coeffs = [0.0; HARMONICS + 1];
        self.sin_coeffs[1] = 0.5 * a;
        for i in (2..=HARMONICS).step_by(2) {
            self.cos_coeffs[i] = -2.0 * a / (std::f64::consts::PI * (i * i - 1) as f64);
        }
        self.last_t_s = None;
        self.recent_peak = a;
        self.cycle_peak = 0.0;
    }

    fn series(&self, phase: f64) -> f64 {
        let (s1, c1) = phase.sin_cos();
        let (mut s, mut c) = (s1, c1);
        let mut y = self.offset + self.sin_coeffs[1] * s1;
        for i in 2..=HARMONICS {
            (s, c) = (s * c1 + c * s1, c * c1 - s * s1);
            y += self.cos_coeffs[i] * c + self.sin_coeffs[i] * s;
        }
        y
    }

    pub fn observe(&mut self, t_s: f64, m: f64) {
        let previous_onset = self.onsets.last_onset_s();
        if let Some(onset_s) = self.onsets.observe(t_s, m, &self.policy) {
            let after_standing =
                previous_onset.is_none_or(|p| onset_s - p > self.policy.max_period_s);
            if after_standing {
                self.phase = self.omega * (t_s - onset_s);
            }
            self.recent_peak = self.cycle_peak.max(self.onsets.smoothed());
            self.cycle_peak = 0.0;
        }
        self.cycle_peak = self.cycle_peak.max(self.onsets.smoothed());
        let dt = match self.last_t_s {
            Some(last) if t_s > last && t_s - last <= 0.05 => t_s - last,
            _ => 0.0,
        };
        self.last_t_s = Some(t_s);
        if dt == 0.0 || self.onsets.last_onset_s().is_none() {
            return;
        }
        let e = m - self.series(self.phase);
        let (s1, c1) = self.phase.sin_cos();
        let pull = e * c1 / self.sin_coeffs[1].max(0.05);
        self.phase += dt * (self.omega + PHASE_GAIN * pull);
        self.omega = (self.omega + dt * FREQUENCY_GAIN * pull).clamp(OMEGA_RANGE.0, OMEGA_RANGE.1);
        self.phase = self.phase.rem_euclid(std::f64::consts::TAU);
        let learn = dt * LEARNING_GAIN * e;
        self.offset += learn;
        self.sin_coeffs[1] += learn * s1;
        let (mut s, mut c) = (s1, c1);
        for i in 2..=HARMONICS {
            (s, c) = (s * c1 + c * s1, c * c1 - s * s1);
            self.cos_coeffs[i] += learn * c;
            self.sin_coeffs[i] += learn * s;
        }
    }

    /// The oscillator's period now.
    pub fn period_s(&self) -> f64 {
        std::f64::consts::TAU / self.omega
    }

    /// û(t0 + i dt) into `out`.
    pub fn predict(&self, t0_s: f64, dt_s: f64, out: &mut [f64]) {
        out.fill(0.0);
        let Some(onset_s) = self.onsets.last_onset_s() else {
            return;
        };
        let period_s = std::f64::consts::TAU / self.omega;
        if t0_s - onset_s > self.policy.stop_after_periods * period_s {
            return;
        }
        // The series peaks at about the amplitude it learned; scale it to the
        // recent peaks when those are higher (the policy's high side).
        let learned_peak = (0..32)
            .map(|k| self.series(std::f64::consts::TAU * k as f64 / 32.0))
            .fold(0.0, f64::max);
        let target = self
            .policy
            .amplitude_with_margin(self.recent_peak.max(learned_peak));
        let scale = if learned_peak > 1e-3 {
            target / learned_peak
        } else {
            1.0
        };
        let elapsed_s = self.last_t_s.map_or(0.0, |t| (t0_s - t).max(0.0));
        for (i, u) in out.iter_mut().enumerate() {
            let phase = self.phase + self.omega * (elapsed_s + i as f64 * dt_s);
            *u = (scale * self.series(phase)).clamp(0.0, 1.0);
        }
    }
}
