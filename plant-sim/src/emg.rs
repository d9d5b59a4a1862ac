//! The simulated device's EMG channel (DEVICE.md): either PERSON.md's
//! envelope m(t) as it is (`envelope`, the default), or the amplifier's raw
//! EMG at 2 kHz made into the sample's excitation by the device library's
//! envelope chain (`raw`): the same `device::emg::Envelope` a driver runs,
//! so a simulated session meets the chain's lag exactly as a lab does.

use device::{Envelope, EnvelopeError, EnvelopeSettings};
use model::person::Person;
use model::raw_emg::RAW_EMG_RATE_HZ;
use model::stepper::EmgReading;
use model::{HoppingPlant, RawEmg, RawEmgConfig, RawEmgError};
use serde::Serialize;

/// Where the sample's excitation comes from.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, serde::Deserialize, clap::ValueEnum,
)]
#[serde(rename_all = "lowercase")]
pub enum EmgSource {
    /// PERSON.md's m(t), made ready by the sensor.
    #[default]
    Envelope,
    /// Raw EMG through the device library's envelope chain.
    Raw,
}

/// The EMG channel of one simulated device.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EmgSettings {
    pub source: EmgSource,
    /// The amplifier (raw mode only).
    pub amplifier: RawEmgConfig,
    /// The envelope chain (raw mode only).
    pub envelope: EnvelopeSettings,
}

impl Default for EmgSettings {
    fn default() -> Self {
        Self::with_amplifier(EmgSource::Envelope, RawEmgConfig::default(), None)
    }
}

impl EmgSettings {
    /// The chain of DEVICE.md on `amplifier`, normalised by `mvc_mv`, or
    /// where not given by the envelope of a maximal contraction on this
    /// amplifier (gain · √(2/π): the mean of |gain · n|), as a lab's MVC
    /// trial would measure it.
    pub fn with_amplifier(source: EmgSource, amplifier: RawEmgConfig, mvc_mv: Option<f64>) -> Self {
        let mvc_mv = mvc_mv.unwrap_or(amplifier.gain_mv * std::f64::consts::FRAC_2_PI.sqrt());
        Self {
            source,
            amplifier,
            envelope: EnvelopeSettings {
                mvc_mv,
                ..EnvelopeSettings::default()
            },
        }
    }
}

/// The EMG channel as a report shows it (the amplifier and the chain are
/// left out in envelope mode, where they play no part).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, serde::Deserialize)]
pub struct EmgReport {
    pub source: EmgSource,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gain_mv: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub floor_mv: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mvc_mv: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub high_pass_hz: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub low_pass_hz: Option<f64>,
}

impl EmgSettings {
    /// Every setting checked, in either mode (a raw-mode option given in
    /// envelope mode is still a mistake worth reporting).
    pub fn check(&self) -> Result<(), EmgError> {
        self.amplifier.validate()?;
        Envelope::new(RAW_EMG_RATE_HZ, self.envelope)?;
        Ok(())
    }

    /// How late the channel's excitation is against the muscle's by its
    /// own making [ms]: the envelope chain's lag in raw mode, none for
    /// PERSON.md's envelope (whose own `emg_delay_ms` is the person's).
    pub fn chain_lag_ms(&self) -> f64 {
        match self.source {
            EmgSource::Envelope => 0.0,
            EmgSource::Raw => control::ENVELOPE_CHAIN_LAG_MS,
        }
    }

    pub fn report(&self) -> EmgReport {
        let raw = |v: f64| (self.source == EmgSource::Raw).then_some(v);
        EmgReport {
            source: self.source,
            gain_mv: raw(self.amplifier.gain_mv),
            floor_mv: raw(self.amplifier.floor_mv),
            mvc_mv: raw(self.envelope.mvc_mv),
            high_pass_hz: raw(self.envelope.high_pass_hz),
            low_pass_hz: raw(self.envelope.low_pass_hz),
        }
    }
}

/// Why an EMG channel cannot be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EmgError {
    #[error(transparent)]
    Amplifier(#[from] RawEmgError),
    #[error("envelope chain: {0}")]
    Envelope(#[from] EnvelopeError),
}

/// The channel's state between sensor samples.
#[derive(Debug, Clone)]
pub enum EmgChannel {
    Envelope,
    Raw {
        amplifier: Box<RawEmg>,
        envelope: Box<Envelope>,
        reading: EmgReading,
    },
}

impl EmgChannel {
    /// The channel `settings` on `person` (its seed and EMG delay), from a
    /// zero filter state.
    pub fn new(settings: &EmgSettings, person: &Person) -> Result<Self, EmgError> {
        Ok(match settings.source {
            EmgSource::Envelope => Self::Envelope,
            EmgSource::Raw => Self::Raw {
                amplifier: Box::new(RawEmg::new(&settings.amplifier, person)?),
                envelope: Box::new(Envelope::new(RAW_EMG_RATE_HZ, settings.envelope)?),
                reading: EmgReading {
                    excitation: 0.0,
                    raw_emg_mv: None,
                },
            },
        })
    }

    /// Every raw sample up to `until_s` that this channel, from its state
    /// now, would deliver on `person`, handed to `sink` (s_j, raw_j); none
    /// for an envelope channel. Leaves the channel as it is.
    pub fn raw_through(&self, person: &Person, until_s: f64, sink: impl FnMut(f64, f64)) {
        if let Self::Raw { amplifier, .. } = self {
            let mut amplifier = amplifier.clone();
            amplifier.run_through(&mut person.clone(), until_s, sink);
        }
    }

    /// The sample's excitation at the plant's current time: the envelope of
    /// the newest raw sample at or before it in raw mode. Once per sample.
    #[inline]
    pub fn measure(&mut self, plant: &mut HoppingPlant) -> f64 {
        match self {
            Self::Envelope => plant.measure(),
            Self::Raw {
                amplifier,
                envelope,
                reading,
            } => plant.measure_with(|person, t_s| {
                amplifier.run_through(person, t_s, |_, raw_mv| {
                    *reading = EmgReading {
                        excitation: envelope.push(raw_mv),
                        raw_emg_mv: Some(raw_mv),
                    };
                });
                *reading
            }),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::simulate::{Condition, Simulation, Timing};
    use model::{Model, Params};

    /// (t, u, measured) of every step of an open-loop run with `settings`.
    fn open_loop(settings: &EmgSettings) -> Vec<(f64, f64, f64)> {
        let model = Model::new(&Params::default());
        let timing = Timing {
            dt_s: model.dt_s(),
            zoh_s: 0.01,
        };
        let sim = Simulation::new(&model, Condition::new(1.0, 0.5, 6), timing)
            .unwrap()
            .with_emg(settings)
            .unwrap();
        let mut out = Vec::new();
        sim.run_open_loop(|s| out.push((s.t_s, s.excitation, s.measured_excitation)));
        out
    }

    /// The first time after `from_s` a series rises through `level`.
    fn rise_s(series: &[(f64, f64)], from_s: f64, level: f64) -> f64 {
        series
            .windows(2)
            .find(|w| w[0].0 >= from_s && w[0].1 < level && w[1].1 >= level)
            .map_or(f64::NAN, |w| w[1].0)
    }

    #[test]
    fn the_device_chain_makes_an_envelope_that_lags_the_muscle_by_tens_of_ms() {
        let raw = EmgSettings::with_amplifier(EmgSource::Raw, RawEmgConfig::default(), None);
        let run = open_loop(&raw);
        let u: Vec<(f64, f64)> = run.iter().map(|r| (r.0, r.1)).collect();
        let m: Vec<(f64, f64)> = run.iter().map(|r| (r.0, r.2)).collect();
        // From the third hop on, when the filters have settled.
        for hop in 2..5 {
            let start_s = hop as f64 * 0.5 - 0.01;
            let lag_s = rise_s(&m, start_s, 0.5) - rise_s(&u, start_s, 0.5);
            assert!((0.02..=0.06).contains(&lag_s), "hop {hop}: lag {lag_s} s");
            let peak = m
                .iter()
                .filter(|s| s.0 >= start_s && s.0 < start_s + 0.5)
                .map(|s| s.1)
                .fold(0.0, f64::max);
            // The calibrated MVC makes a full excitation read about 1.
            assert!((0.75..=1.1).contains(&peak), "hop {hop}: peak {peak}");
        }
    }

    #[test]
    fn the_envelope_source_reports_the_persons_envelope_as_it_is() {
        let run = open_loop(&EmgSettings::default());
        // A noiseless person without delay: each 1 kHz sample reads u.
        assert!(run.iter().step_by(4).all(|r| r.2 == r.1));
        assert!(run.iter().any(|r| r.1 > 0.9));
        let raw = EmgSettings::with_amplifier(EmgSource::Raw, RawEmgConfig::default(), None);
        assert_ne!(open_loop(&raw), run);
    }

    #[test]
    fn a_setting_the_device_cannot_build_is_refused() {
        let amplifier = RawEmgConfig {
            gain_mv: -1.0,
            ..RawEmgConfig::default()
        };
        let bad = EmgSettings::with_amplifier(EmgSource::Raw, amplifier, None);
        assert!(matches!(bad.check(), Err(EmgError::Amplifier(_))));
        let bad_mvc =
            EmgSettings::with_amplifier(EmgSource::Raw, RawEmgConfig::default(), Some(0.0));
        assert!(matches!(bad_mvc.check(), Err(EmgError::Envelope(_))));
    }
}
