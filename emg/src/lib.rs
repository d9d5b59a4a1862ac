//! Raw EMG to the sample's `excitation`: the chain of spec DEVICE.md, "The
//! envelope", sample by sample at the amplifier's rate f_s:
//!
//! 1. high-pass, Butterworth order 4 at `high_pass_hz` (removes motion
//!    artefacts and the electrode offset);
//! 2. full-wave rectification |x|;
//! 3. low-pass, Butterworth order 2 at `low_pass_hz` (the envelope);
//! 4. divided by `mvc_mv` and clamped to [0, 1].
//!
//! Each Butterworth filter is the bilinear-transform design with the cut-off
//! prewarped, pole for pole and section for section what
//! `scipy.signal.butter(order, cutoff, btype, fs=f_s, output='sos')` gives,
//! and runs as second-order sections in direct form II transposed from a
//! zero state, with the operations in the order of `scipy.signal.sosfilt`,
//! so that the envelope matches SciPy's chain to rounding. Nothing is
//! allocated after [`Envelope::new`].
//!
//! A raw sample that is not finite, or larger in magnitude than
//! [`MAX_RAW_MV`], is no EMG (a dropped frame, a saturated or unplugged
//! amplifier). Fed to a recursive filter it would poison the state for good
//! (NaN) or overflow it, so [`Envelope::try_push`] refuses it and leaves the
//! state as it was, and [`Envelope::push`] filters a 0 in its place and counts
//! it ([`Envelope::rejected_samples`]).
#![forbid(unsafe_code)]

use std::f64::consts::PI;

/// The largest raw sample taken as EMG [mV]: surface EMG is a few mV and an
/// amplifier saturates at a few V. Bounding the input bounds the filter
/// state (the filters are stable), so no finite input can overflow it.
pub const MAX_RAW_MV: f64 = 1.0e6;

/// The chain's settings; the defaults are DEVICE.md's.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EnvelopeSettings {
    /// Cut-off of the order-4 Butterworth high-pass [Hz] (20).
    pub high_pass_hz: f64,
    /// Cut-off of the order-2 Butterworth low-pass of the rectified signal [Hz] (6).
    pub low_pass_hz: f64,
    /// Envelope of a maximal voluntary contraction [mV] (0.798, which makes
    /// the mean of |n| for a standard normal n, √(2/π), read about 1).
    pub mvc_mv: f64,
}

impl Default for EnvelopeSettings {
    fn default() -> Self {
        Self {
            high_pass_hz: 20.0,
            low_pass_hz: 6.0,
            mvc_mv: 0.798,
        }
    }
}

/// Why an envelope cannot be made, or a raw sample was refused.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum EnvelopeError {
    #[error("sample_rate_hz = {0} must be finite and > 0")]
    SampleRate(f64),
    #[error("`{field}` = {hz} Hz must be finite and in (0, {nyquist_hz}) (half the sample rate)")]
    CutOff {
        field: &'static str,
        hz: f64,
        nyquist_hz: f64,
    },
    #[error("mvc_mv = {0} must be finite and > 0")]
    Mvc(f64),
    #[error("raw_mv = {0} is not finite or outside ±{MAX_RAW_MV} mV")]
    RawSample(f64),
}

/// One second-order section, a0 = 1, direct form II transposed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Section {
    /// b0, b1, b2, a1, a2 (SciPy's sos row without its a0 = 1).
    pub coefficients: [f64; 5],
    state: [f64; 2],
}

impl Section {
    fn new(b: [f64; 3], a1: f64, a2: f64) -> Self {
        Self {
            coefficients: [b[0], b[1], b[2], a1, a2],
            state: [0.0; 2],
        }
    }

    /// One step, in `sosfilt`'s order of operations.
    #[inline]
    fn step(&mut self, x: f64) -> f64 {
        let [b0, b1, b2, a1, a2] = self.coefficients;
        let y = b0 * x + self.state[0];
        self.state[0] = b1 * x - a1 * y + self.state[1];
        self.state[1] = b2 * x - a2 * y;
        y
    }
}

/// Which side of the cut-off a Butterworth filter passes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Pass {
    Low,
    High,
}

/// The smallest complex arithmetic the design needs.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Complex {
    re: f64,
    im: f64,
}

impl Complex {
    fn new(re: f64, im: f64) -> Self {
        Self { re, im }
    }
    fn add(self, o: Self) -> Self {
        Self::new(self.re + o.re, self.im + o.im)
    }
    fn sub(self, o: Self) -> Self {
        Self::new(self.re - o.re, self.im - o.im)
    }
    fn mul(self, o: Self) -> Self {
        Self::new(
            self.re * o.re - self.im * o.im,
            self.re * o.im + self.im * o.re,
        )
    }
    fn div(self, o: Self) -> Self {
        let d = o.re * o.re + o.im * o.im;
        Self::new(
            (self.re * o.re + self.im * o.im) / d,
            (self.im * o.re - self.re * o.im) / d,
        )
    }
    fn scale(self, k: f64) -> Self {
        Self::new(self.re * k, self.im * k)
    }
    fn abs(self) -> f64 {
        self.re.hypot(self.im)
    }
}

/// The second-order sections of a digital Butterworth filter of order
/// 2·`S`, in SciPy's order (the pole pair farthest from the unit circle
/// first, the gain in the first section's numerator).
///
/// The steps are SciPy's `butter`: the analog prototype's poles
/// p_m = −exp(iπm/(2N)), m = −N+1, −N+3, …, N−1; the cut-off prewarped to
/// ω = 2·f_s'·tan(π·W/f_s') with W = 2·cutoff/f_s and f_s' = 2; the
/// low-pass (p·ω) or high-pass (ω/p, N zeros at 0) transform; the bilinear
/// transform z = (2f_s' + s)/(2f_s' − s), which puts the zeros at z = −1
/// (low-pass) or z = 1 (high-pass).
pub fn butterworth_sections<const S: usize>(
    pass: Pass,
    cutoff_hz: f64,
    sample_rate_hz: f64,
) -> [[f64; 5]; S] {
    let n = 2 * S;
    let fs2 = 4.0; // 2 · f_s' with SciPy's normalised f_s' = 2
    let wn = 2.0 * cutoff_hz / sample_rate_hz;
    let warped = 2.0 * 2.0 * (PI * wn / 2.0).tan();
    // Poles of the upper half plane of the prototype: m = 1, 3, …, N − 1
    // (each with its conjugate, m < 0).
    let mut digital = [Complex::new(0.0, 0.0); S];
    let mut gain = 1.0;
    let mut prototype_product = Complex::new(1.0, 0.0);
    let mut analog_product = Complex::new(1.0, 0.0);
    for (i, d) in digital.iter_mut().enumerate() {
        let m = (2 * i + 1) as f64;
        let angle = PI * m / (2.0 * n as f64);
        let p = Complex::new(-angle.cos(), -angle.sin());
        let pc = Complex::new(p.re, -p.im);
        prototype_product = prototype_product.mul(p.scale(-1.0)).mul(pc.scale(-1.0));
        let s = match pass {
            Pass::Low => p.scale(warped),
            Pass::High => Complex::new(warped, 0.0).div(p),
        };
        let sc = Complex::new(s.re, -s.im);
        let four = Complex::new(fs2, 0.0);
        analog_product = analog_product.mul(four.sub(s)).mul(four.sub(sc));
        *d = four.add(s).div(four.sub(s));
    }
    // lp2lp: k·ω^N; lp2hp: k·Re(Π(−z)/Π(−p)) with no prototype zeros.
    // bilinear: k·Re(Π(2f_s' − z)/Π(2f_s' − p)), the zeros at 0 giving (2f_s')^N.
    match pass {
        Pass::Low => {
            gain *= warped.powi(n as i32);
        }
        Pass::High => {
            gain *= Complex::new(1.0, 0.0).div(prototype_product).re;
            gain *= fs2.powi(n as i32);
        }
    }
    gain *= Complex::new(1.0, 0.0).div(analog_product).re;
    // SciPy fills its sections from the last with the pole nearest the unit
    // circle, so the first section holds the pole farthest from it.
    digital.sort_by(|a, b| {
        (1.0 - a.abs())
            .abs()
            .total_cmp(&(1.0 - b.abs()).abs())
            .reverse()
    });
    let zeros: [f64; 3] = match pass {
        Pass::Low => [1.0, 2.0, 1.0],
        Pass::High => [1.0, -2.0, 1.0],
    };
    let mut sections = [[0.0; 5]; S];
    for (i, (row, p)) in sections.iter_mut().zip(digital).enumerate() {
        let k = if i == 0 { gain } else { 1.0 };
        *row = [
            k * zeros[0],
            k * zeros[1],
            k * zeros[2],
            -2.0 * p.re,
            p.re * p.re + p.im * p.im,
        ];
    }
    sections
}

fn cascade<const S: usize>(rows: [[f64; 5]; S]) -> [Section; S] {
    rows.map(|[b0, b1, b2, a1, a2]| Section::new([b0, b1, b2], a1, a2))
}

/// The envelope of one EMG channel at one sample rate.
#[derive(Debug, Clone, PartialEq)]
pub struct Envelope {
    settings: EnvelopeSettings,
    sample_rate_hz: f64,
    high_pass: [Section; 2],
    low_pass: [Section; 1],
    rejected_samples: u64,
}

impl Envelope {
    /// Designs both filters for `sample_rate_hz` (the raw EMG's rate) and
    /// starts from a zero state.
    pub fn new(sample_rate_hz: f64, settings: EnvelopeSettings) -> Result<Self, EnvelopeError> {
        if !(sample_rate_hz.is_finite() && sample_rate_hz > 0.0) {
            return Err(EnvelopeError::SampleRate(sample_rate_hz));
        }
        let nyquist_hz = sample_rate_hz / 2.0;
        for (field, hz) in [
            ("high_pass_hz", settings.high_pass_hz),
            ("low_pass_hz", settings.low_pass_hz),
        ] {
            if !(hz.is_finite() && hz > 0.0 && hz < nyquist_hz) {
                return Err(EnvelopeError::CutOff {
                    field,
                    hz,
                    nyquist_hz,
                });
            }
        }
        if !(settings.mvc_mv.is_finite() && settings.mvc_mv > 0.0) {
            return Err(EnvelopeError::Mvc(settings.mvc_mv));
        }
        Ok(Self {
            settings,
            sample_rate_hz,
            high_pass: cascade(butterworth_sections::<2>(
                Pass::High,
                settings.high_pass_hz,
                sample_rate_hz,
            )),
            low_pass: cascade(butterworth_sections::<1>(
                Pass::Low,
                settings.low_pass_hz,
                sample_rate_hz,
            )),
            rejected_samples: 0,
        })
    }

    pub fn settings(&self) -> &EnvelopeSettings {
        &self.settings
    }

    pub fn sample_rate_hz(&self) -> f64 {
        self.sample_rate_hz
    }

    /// The high-pass sections (b0, b1, b2, a1, a2 each), as SciPy's sos rows.
    pub fn high_pass_sections(&self) -> [[f64; 5]; 2] {
        self.high_pass.map(|s| s.coefficients)
    }

    /// The low-pass section (b0, b1, b2, a1, a2), as SciPy's sos row.
    pub fn low_pass_sections(&self) -> [[f64; 5]; 1] {
        self.low_pass.map(|s| s.coefficients)
    }

    /// Raw samples [`Envelope::push`] replaced by 0 since the last reset.
    pub fn rejected_samples(&self) -> u64 {
        self.rejected_samples
    }

    /// The normalised envelope in [0, 1] after the raw sample `raw_mv`; a
    /// sample [`Envelope::try_push`] would refuse is filtered as 0 and counted.
    pub fn push(&mut self, raw_mv: f64) -> f64 {
        match self.try_push(raw_mv) {
            Ok(e) => e,
            Err(_) => {
                self.rejected_samples += 1;
                self.filter(0.0)
            }
        }
    }

    /// The normalised envelope in [0, 1] after the raw sample `raw_mv`, or
    /// an error (and the state untouched) if it is not finite or larger in
    /// magnitude than [`MAX_RAW_MV`].
    pub fn try_push(&mut self, raw_mv: f64) -> Result<f64, EnvelopeError> {
        if !raw_mv.is_finite() || raw_mv.abs() > MAX_RAW_MV {
            return Err(EnvelopeError::RawSample(raw_mv));
        }
        Ok(self.filter(raw_mv))
    }

    /// Back to the zero state of [`Envelope::new`] (a new session, an
    /// electrode replaced), with the counter of rejected samples cleared.
    pub fn reset(&mut self) {
        for s in self.high_pass.iter_mut().chain(self.low_pass.iter_mut()) {
            s.state = [0.0; 2];
        }
        self.rejected_samples = 0;
    }

    #[inline]
    fn filter(&mut self, raw_mv: f64) -> f64 {
        let mut x = raw_mv;
        for s in &mut self.high_pass {
            x = s.step(x);
        }
        x = x.abs();
        for s in &mut self.low_pass {
            x = s.step(x);
        }
        (x / self.settings.mvc_mv).clamp(0.0, 1.0)
    }
}

#[cfg(test)]
mod tests;
