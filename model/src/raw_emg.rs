//! Raw surface EMG of the varying person (spec DEVICE.md, "Raw EMG"): what
//! an amplifier delivers at f_s before any envelope is made,
//!
//! ```text
//! raw_j = gain · u(s_j − emg_delay) · n_j + floor · n'_j     [mV],  s_j = j / f_s
//! ```
//!
//! with n_j and n'_j independent standard normal draws. Determinism: one
//! PCG-64 stream of its own, seeded from the person's seed, draws n_j then
//! n'_j for every sample in order; it is independent of the person's hop
//! and envelope-noise streams, so switching a run from envelope to raw EMG
//! leaves its hops as they were.

use crate::person::Person;
use rand_distr::{Distribution, StandardNormal};
use rand_pcg::Pcg64;
use rand_pcg::rand_core::SeedableRng;
use serde::{Deserialize, Serialize};

/// Xor with the person's seed that starts the raw-EMG stream (the second
/// 64 bits of SHA-256's IV; the envelope noise uses the first).
const RAW_EMG_STREAM_KEY: u64 = 0xbb67_ae85_84ca_a73b;

/// The amplifier's rate, f_s [Hz].
pub const RAW_EMG_RATE_HZ: f64 = 2000.0;

/// The amplifier's settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RawEmgConfig {
    /// gain: the raw EMG's scale at full excitation [mV].
    pub gain_mv: f64,
    /// floor: the amplifier's own noise [mV].
    pub floor_mv: f64,
}

impl Default for RawEmgConfig {
    fn default() -> Self {
        Self {
            gain_mv: 1.0,
            floor_mv: 0.01,
        }
    }
}

/// A raw-EMG setting that cannot be simulated.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("raw EMG setting `{key}` = {value}: {rule}")]
pub struct RawEmgError {
    pub key: &'static str,
    pub value: f64,
    pub rule: &'static str,
}

impl RawEmgConfig {
    pub fn validate(&self) -> Result<(), RawEmgError> {
        let rules = [
            ("emg_gain_mv", self.gain_mv, "must be in (0, 100] mV"),
            ("emg_floor_mv", self.floor_mv, "must be in [0, 100] mV"),
        ];
        for (i, (key, value, rule)) in rules.into_iter().enumerate() {
            let ok =
                value.is_finite() && value <= 100.0 && (value > 0.0 || (i == 1 && value == 0.0));
            if !ok {
                return Err(RawEmgError { key, value, rule });
            }
        }
        Ok(())
    }
}

/// The amplifier of one run: sample j of the raw EMG, in order.
#[derive(Debug, Clone)]
pub struct RawEmg {
    config: RawEmgConfig,
    rng: Pcg64,
    /// The index of the next sample.
    next_j: u64,
    emg_delay_s: f64,
}

impl RawEmg {
    /// The amplifier on `person` (its seed and EMG delay).
    pub fn new(config: &RawEmgConfig, person: &Person) -> Result<Self, RawEmgError> {
        config.validate()?;
        let person_config = person.config();
        Ok(Self {
            config: *config,
            rng: Pcg64::seed_from_u64(person_config.variation.seed ^ RAW_EMG_STREAM_KEY),
            next_j: 0,
            emg_delay_s: person_config.variation.emg_delay_ms * 1e-3,
        })
    }

    /// s_j of the next sample [s].
    pub fn next_time_s(&self) -> f64 {
        self.next_j as f64 / RAW_EMG_RATE_HZ
    }

    /// raw_j of the next sample [mV]; draws n_j then n'_j.
    pub fn next_mv(&mut self, person: &mut Person) -> f64 {
        let s_j = self.next_time_s();
        self.next_j += 1;
        let n: f64 = StandardNormal.sample(&mut self.rng);
        let n_floor: f64 = StandardNormal.sample(&mut self.rng);
        let u = person.excitation_at(s_j - self.emg_delay_s);
        self.config.gain_mv * u * n + self.config.floor_mv * n_floor
    }

    /// Every sample up to and including `t_s`, each handed to `sink`
    /// (s_j, raw_j); what a device's amplifier has delivered by then.
    pub fn run_through(&mut self, person: &mut Person, t_s: f64, mut sink: impl FnMut(f64, f64)) {
        while self.next_time_s() <= t_s {
            let s_j = self.next_time_s();
            let raw_mv = self.next_mv(person);
            sink(s_j, raw_mv);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::person::{PersonConfig, Variation};

    fn person(amplitude: f64, seed: u64) -> Person {
        Person::new(&PersonConfig {
            variation: Variation {
                seed,
                ..Variation::default()
            },
            ..PersonConfig::steady(amplitude, 0.4)
        })
        .unwrap()
    }

    #[test]
    fn full_excitation_reads_gain_times_the_mean_of_a_rectified_normal() {
        // u = 1 only at the hop's crest; take the mean of |raw|/u over the
        // samples where u is near 1.
        let mut p = person(1.0, 7);
        let mut emg = RawEmg::new(&RawEmgConfig::default(), &p).unwrap();
        let (mut sum, mut count) = (0.0, 0);
        for _ in 0..400_000 {
            let s = emg.next_time_s();
            let raw = emg.next_mv(&mut p);
            let u = p.excitation_at(s);
            if u > 0.99 {
                sum += raw.abs() / u;
                count += 1;
            }
        }
        let mean = sum / count as f64;
        let want = (2.0 / std::f64::consts::PI).sqrt();
        assert!(count > 5000, "{count}");
        assert!((mean - want).abs() < 0.02, "{mean} vs {want}");
    }

    #[test]
    fn at_rest_only_the_floor_is_heard() {
        let mut p = Person::new(&PersonConfig {
            variation: Variation {
                start_s: 100.0,
                ..Variation::default()
            },
            ..PersonConfig::steady(1.0, 0.4)
        })
        .unwrap();
        let mut emg = RawEmg::new(&RawEmgConfig::default(), &p).unwrap();
        let n = 20_000;
        let var: f64 = (0..n).map(|_| emg.next_mv(&mut p).powi(2)).sum::<f64>() / n as f64;
        assert!((var.sqrt() - 0.01).abs() < 0.0005, "{}", var.sqrt());
    }

    #[test]
    fn the_same_seed_gives_the_same_raw_emg_and_another_does_not() {
        let run = |seed| {
            let mut p = person(0.8, seed);
            let mut emg = RawEmg::new(&RawEmgConfig::default(), &p).unwrap();
            let mut out = Vec::new();
            emg.run_through(&mut p, 0.5, |_, raw| out.push(raw));
            out
        };
        assert_eq!(run(3), run(3));
        assert_ne!(run(3), run(4));
        assert_eq!(run(3).len(), 1001);
    }

    #[test]
    fn bad_settings_are_refused_naming_the_key() {
        for (config, key) in [
            (
                RawEmgConfig {
                    gain_mv: 0.0,
                    ..Default::default()
                },
                "emg_gain_mv",
            ),
            (
                RawEmgConfig {
                    gain_mv: f64::NAN,
                    ..Default::default()
                },
                "emg_gain_mv",
            ),
            (
                RawEmgConfig {
                    floor_mv: -0.1,
                    ..Default::default()
                },
                "emg_floor_mv",
            ),
            (
                RawEmgConfig {
                    floor_mv: 1e9,
                    ..Default::default()
                },
                "emg_floor_mv",
            ),
        ] {
            assert_eq!(config.validate().unwrap_err().key, key, "{config:?}");
        }
        assert!(
            RawEmgConfig {
                floor_mv: 0.0,
                ..Default::default()
            }
            .validate()
            .is_ok()
        );
    }
}
