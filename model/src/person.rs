//! The varying person of PERSON.md: hops that differ in height and tempo,
//! a change of pace, standing still before a start, and the EMG envelope a
//! device measures instead of the true excitation.
//!
//! Hop k starts at t_k (t_0 = `start_s`). Its nominal amplitude and period
//! are (A, T) up to the change window, (A₂, T₂) after it and linear in t_k
//! inside it; then
//!
//! ```text
//! A_k = clamp(A_n (1 + amplitude_cv z_k), 0, 1)
//! T_k = T_n clamp(1 + period_cv w_k, 0.5, 1.5)
//! u(t) = A_k sin(2π (t − t_k) / T_k)  for 0 ≤ t − t_k < T_k / 2, else 0
//! m(t) = clamp(u(t − emg_delay) + emg_noise n(t), 0, 1)
//! ```
//!
//! Determinism: the seed starts two PCG-64 streams (`rand_pcg`, pinned in
//! the workspace). The hop stream draws z_k then w_k for every hop, in hop
//! order, whether or not the cv is zero; the noise stream draws one n per
//! call of [`Person::measured_excitation_at`], again whether or not the noise
//! is zero. Normal draws are `rand_distr`'s `StandardNormal`. The same seed
//! therefore gives the same hops and the same noise on every machine, and
//! the hops do not depend on how often the EMG is sampled.

use rand_distr::{Distribution, StandardNormal};
use rand_pcg::Pcg64;
use rand_pcg::rand_core::SeedableRng;
use serde::{Deserialize, Serialize};

/// Hops an oracle is told at most (the hop under way and the next ones):
/// 4 hops of the fastest admissible pace cover more than a 150 ms horizon.
pub const MAX_COMING_HOPS: usize = 4;

/// Hops kept in memory: the EMG delay looks back, the oracle looks ahead.
const KEPT_HOPS: usize = 64;

/// Xor with the seed that starts the noise stream, so that it is independent
/// of the hop stream for every seed (the first 64 bits of SHA-256's IV).
const NOISE_STREAM_KEY: u64 = 0x6a09_e667_f3bc_c908;

/// One hop: the half sine of u over its first half, rest over its second.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Hop {
    /// t_k.
    pub start_s: f64,
    /// A_k in [0, 1].
    pub amplitude: f64,
    /// T_k.
    pub period_s: f64,
}

impl Hop {
    /// t_{k+1} = t_k + T_k.
    #[inline]
    pub fn end_s(&self) -> f64 {
        self.start_s + self.period_s
    }

    /// u(t) of this hop; 0 outside [t_k, t_k + T_k / 2).
    #[inline]
    pub fn excitation_at(&self, t_s: f64) -> f64 {
        let since_s = t_s - self.start_s;
        if since_s < 0.0 || since_s >= 0.5 * self.period_s {
            0.0
        } else {
            self.amplitude * (std::f64::consts::TAU * since_s / self.period_s).sin()
        }
    }
}

/// How a person hops, per PERSON.md: the steady half sine (A, T) and how
/// the hops depart from it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PersonConfig {
    /// A.
    pub amplitude: f64,
    /// T.
    pub period_s: f64,
    pub variation: Variation,
}

impl Default for PersonConfig {
    fn default() -> Self {
        Self::steady(1.0, 0.4)
    }
}

/// How the hops depart from the steady (A, T), and what the sensors add;
/// all zero (the default) is MODEL.md's excitation from t = 0, measured
/// exactly.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Variation {
    pub amplitude_cv: f64,
    pub period_cv: f64,
    /// A₂ after the change of pace; None keeps A.
    pub amplitude_to: Option<f64>,
    /// T₂ after the change of pace; None keeps T.
    pub period_to_s: Option<f64>,
    pub change_start_s: f64,
    pub change_end_s: f64,
    /// t_0: the person stands still (u = 0) until then.
    pub start_s: f64,
    /// Standard deviation of the EMG noise, in units of excitation.
    pub emg_noise: f64,
    pub emg_delay_ms: f64,
    pub seed: u64,
}

impl Variation {
    /// The hard varying person of the excitation-source comparison: hops
    /// that differ by 10 % in height and 5 % in tempo, and an EMG envelope
    /// with noise of 0.05.
    pub fn hard(seed: u64) -> Self {
        Self {
            amplitude_cv: 0.1,
            period_cv: 0.05,
            emg_noise: 0.05,
            seed,
            ..Self::default()
        }
    }

    /// The shortest hop the person can make at a steady period of
    /// `period_s` (T_k ≥ T_n / 2).
    pub fn shortest_period_s(&self, period_s: f64) -> f64 {
        0.5 * period_s.min(self.period_to_s.unwrap_or(period_s))
    }
}

/// A person configuration that cannot be simulated.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("person setting `{key}` = {value}: {rule}")]
pub struct PersonError {
    pub key: &'static str,
    pub value: f64,
    pub rule: &'static str,
}

impl PersonConfig {
    /// The paper's person: every hop alike, from t = 0, measured exactly.
    pub fn steady(amplitude: f64, period_s: f64) -> Self {
        Self::varying(amplitude, period_s, Variation::default())
    }

    /// Hopping at (A, T) with this variation.
    pub fn varying(amplitude: f64, period_s: f64, variation: Variation) -> Self {
        Self {
            amplitude,
            period_s,
            variation,
        }
    }

    /// A₂ (A when there is no change).
    pub fn amplitude_after(&self) -> f64 {
        self.variation.amplitude_to.unwrap_or(self.amplitude)
    }

    /// T₂ (T when there is no change).
    pub fn period_after_s(&self) -> f64 {
        self.variation.period_to_s.unwrap_or(self.period_s)
    }

    /// Every setting finite and inside what the generator is defined for.
    pub fn validate(&self) -> Result<(), PersonError> {
        type Rule = (&'static str, f64, bool, &'static str);
        let unit = |key, value: f64| -> Rule {
            (
                key,
                value,
                (0.0..=1.0).contains(&value),
                "must be in [0, 1]",
            )
        };
        let period = |key, value: f64| -> Rule {
            let ok = (0.05..=10.0).contains(&value);
            (key, value, ok, "must be in [0.05, 10] s")
        };
        let v = &self.variation;
        let rules: [Rule; 11] = [
            unit("amplitude", self.amplitude),
            period("period_s", self.period_s),
            unit("amplitude_cv", v.amplitude_cv),
            unit("period_cv", v.period_cv),
            unit("amplitude_to", self.amplitude_after()),
            period("period_to_s", self.period_after_s()),
            (
                "change_start_s",
                v.change_start_s,
                v.change_start_s >= 0.0,
                "must be >= 0",
            ),
            (
                "change_end_s",
                v.change_end_s,
                v.change_end_s >= v.change_start_s,
                "must be >= change_start_s",
            ),
            ("start_s", v.start_s, v.start_s >= 0.0, "must be >= 0"),
            unit("emg_noise", v.emg_noise),
            (
                "emg_delay_ms",
                v.emg_delay_ms,
                (0.0..=500.0).contains(&v.emg_delay_ms),
                "must be in [0, 500] ms",
            ),
        ];
        for (key, value, ok, rule) in rules {
            if !(value.is_finite() && ok) {
                return Err(PersonError { key, value, rule });
            }
        }
        Ok(())
    }

    /// (A_n, T_n) of a hop that starts at `t_s`.
    pub fn nominal_at(&self, t_s: f64) -> (f64, f64) {
        let (a2, t2) = (self.amplitude_after(), self.period_after_s());
        if t_s <= self.variation.change_start_s {
            (self.amplitude, self.period_s)
        } else if t_s >= self.variation.change_end_s {
            (a2, t2)
        } else {
            let f = (t_s - self.variation.change_start_s)
                / (self.variation.change_end_s - self.variation.change_start_s);
            (
                self.amplitude + f * (a2 - self.amplitude),
                self.period_s + f * (t2 - self.period_s),
            )
        }
    }
}

/// A person hopping: hops drawn as time goes on, u(t) and the measured m(t).
/// Queries may go back by the EMG delay and a few hops, not further.
#[derive(Debug, Clone)]
pub struct Person {
    config: PersonConfig,
    hop_rng: Pcg64,
    noise_rng: Pcg64,
    /// Hop k at k % KEPT_HOPS, for k < drawn.
    hops: [Hop; KEPT_HOPS],
    drawn: usize,
    emg_delay_s: f64,
}

impl Person {
    pub fn new(config: &PersonConfig) -> Result<Self, PersonError> {
        config.validate()?;
        Ok(Self {
            config: config.clone(),
            hop_rng: Pcg64::seed_from_u64(config.variation.seed),
            noise_rng: Pcg64::seed_from_u64(config.variation.seed ^ NOISE_STREAM_KEY),
            hops: [Hop::default(); KEPT_HOPS],
            drawn: 0,
            emg_delay_s: config.variation.emg_delay_ms * 1e-3,
        })
    }

    pub fn config(&self) -> &PersonConfig {
        &self.config
    }

    /// Draws hop `drawn` from the end of the previous one.
    fn draw_hop(&mut self) {
        let start_s = match self.drawn {
            0 => self.config.variation.start_s,
            k => self.hops[(k - 1) % KEPT_HOPS].end_s(),
        };
        let z: f64 = StandardNormal.sample(&mut self.hop_rng);
        let w: f64 = StandardNormal.sample(&mut self.hop_rng);
        let (a_n, t_n) = self.config.nominal_at(start_s);
        let c = &self.config;
        self.hops[self.drawn % KEPT_HOPS] = Hop {
            start_s,
            amplitude: (a_n * (1.0 + c.variation.amplitude_cv * z)).clamp(0.0, 1.0),
            period_s: t_n * (1.0 + c.variation.period_cv * w).clamp(0.5, 1.5),
        };
        self.drawn += 1;
    }

    /// Draws hops until the one that contains `t_s` and MAX_COMING_HOPS after it exist.
    fn draw_through(&mut self, t_s: f64) {
        while self.drawn < MAX_COMING_HOPS + 1
            || self.hops[(self.drawn - MAX_COMING_HOPS - 1) % KEPT_HOPS].end_s() <= t_s
        {
            self.draw_hop();
        }
    }

    /// Hop k, if it has been drawn and is still kept.
    pub fn hop(&self, k: usize) -> Option<Hop> {
        (k < self.drawn && k + KEPT_HOPS >= self.drawn).then(|| self.hops[k % KEPT_HOPS])
    }

    /// k of the hop that contains `t_s`; None before the start (or too far back).
    pub fn hop_index_at(&mut self, t_s: f64) -> Option<usize> {
        if t_s.is_nan() || t_s < self.config.variation.start_s {
            return None;
        }
        self.draw_through(t_s);
        let oldest = self.drawn.saturating_sub(KEPT_HOPS);
        (oldest..self.drawn)
            .rev()
            .find(|&k| self.hops[k % KEPT_HOPS].start_s <= t_s)
    }

    /// The true excitation u(t) that drives the plant.
    pub fn excitation_at(&mut self, t_s: f64) -> f64 {
        match self.hop_index_at(t_s) {
            Some(k) => self.hops[k % KEPT_HOPS].excitation_at(t_s),
            None => 0.0,
        }
    }

    /// The EMG envelope m(t) of one published sample; draws one noise value.
    pub fn measured_excitation_at(&mut self, t_s: f64) -> f64 {
        let n: f64 = StandardNormal.sample(&mut self.noise_rng);
        let u = self.excitation_at(t_s - self.emg_delay_s);
        (u + self.config.variation.emg_noise * n).clamp(0.0, 1.0)
    }

    /// The hop under way at `t_s` (the first hop before the start) and the
    /// ones after it, up to `out.len()` (at most MAX_COMING_HOPS): what an
    /// oracle is told.
    pub fn coming_hops<'a>(&mut self, t_s: f64, out: &'a mut [Hop]) -> &'a [Hop] {
        let first = self.hop_index_at(t_s).unwrap_or(0);
        self.draw_through(t_s.max(self.config.variation.start_s));
        let n = out.len().min(MAX_COMING_HOPS);
        for (i, slot) in out[..n].iter_mut().enumerate() {
            *slot = self.hops[(first + i) % KEPT_HOPS];
        }
        &out[..n]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::HalfSine;

    fn varying(seed: u64) -> PersonConfig {
        PersonConfig::varying(1.0, 0.4, Variation::hard(seed))
    }

    #[test]
    fn a_steady_person_is_model_md_half_sine() {
        for (a, t) in [(1.0, 0.4), (0.05, 0.25), (0.55, 0.75)] {
            let mut person = Person::new(&PersonConfig::steady(a, t)).unwrap();
            let half_sine = HalfSine::new(a, t);
            for k in 0..10_000 {
                let t_s = k as f64 * 1e-3;
                let u = person.excitation_at(t_s);
                assert!((u - half_sine.at(t_s)).abs() < 1e-9, "t {t_s}: {u}");
                assert_eq!(person.measured_excitation_at(t_s), u.clamp(0.0, 1.0));
            }
        }
    }

    #[test]
    fn hops_follow_the_draws_and_their_clamps() {
        let config = PersonConfig {
            variation: Variation {
                amplitude_cv: 1.0,
                period_cv: 1.0,
                ..varying(3).variation
            },
            ..varying(3)
        };
        let mut person = Person::new(&config).unwrap();
        person.excitation_at(100.0);
        let mut clamped_amplitude = 0;
        let mut clamped_period = 0;
        let mut previous_end_s = 0.0;
        for k in person.drawn - KEPT_HOPS..person.drawn {
            let hop = person.hop(k).unwrap();
            assert!((0.0..=1.0).contains(&hop.amplitude));
            assert!(hop.period_s >= 0.2 - 1e-12 && hop.period_s <= 0.6 + 1e-12);
            if previous_end_s > 0.0 {
                assert_eq!(hop.start_s, previous_end_s);
            }
            previous_end_s = hop.end_s();
            clamped_amplitude += usize::from(hop.amplitude == 0.0 || hop.amplitude == 1.0);
            clamped_period += usize::from((hop.period_s - 0.2).abs() < 1e-12);
        }
        assert!(clamped_amplitude > 5 && clamped_period > 5);
    }

    #[test]
    fn a_change_of_pace_interpolates_in_the_hop_start() {
        let config = PersonConfig {
            variation: Variation {
                amplitude_to: Some(0.6),
                period_to_s: Some(0.3),
                change_start_s: 2.0,
                change_end_s: 4.0,
                ..Variation::default()
            },
            ..PersonConfig::steady(1.0, 0.5)
        };
        assert_eq!(config.nominal_at(1.0), (1.0, 0.5));
        assert_eq!(config.nominal_at(2.0), (1.0, 0.5));
        let (a, t) = config.nominal_at(3.0);
        assert!((a - 0.8).abs() < 1e-12 && (t - 0.4).abs() < 1e-12);
        assert_eq!(config.nominal_at(4.0), (0.6, 0.3));
        let mut person = Person::new(&config).unwrap();
        person.excitation_at(10.0);
        for k in 0..person.drawn {
            if let Some(hop) = person.hop(k) {
                let (a_n, t_n) = config.nominal_at(hop.start_s);
                assert!((hop.amplitude - a_n).abs() < 1e-12);
                assert!((hop.period_s - t_n).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn the_person_stands_still_until_the_start() {
        let config = PersonConfig {
            variation: Variation {
                start_s: 1.5,
                ..varying(1).variation
            },
            ..varying(1)
        };
        let mut person = Person::new(&config).unwrap();
        for k in 0..1500 {
            assert_eq!(person.excitation_at(k as f64 * 1e-3), 0.0);
        }
        assert_eq!(person.hop_index_at(1.4999), None);
        assert_eq!(person.hop_index_at(1.5), Some(0));
        assert!(person.excitation_at(1.55) > 0.0);
        let mut out = [Hop::default(); MAX_COMING_HOPS];
        assert_eq!(person.coming_hops(0.2, &mut out)[0].start_s, 1.5);
    }

    #[test]
    fn the_same_seed_gives_the_same_run() {
        let run = |seed| {
            let mut person = Person::new(&varying(seed)).unwrap();
            (0..5000)
                .map(|k| {
                    let t = k as f64 * 1e-3;
                    (person.excitation_at(t), person.measured_excitation_at(t))
                })
                .collect::<Vec<_>>()
        };
        assert_eq!(run(7), run(7));
        assert_ne!(run(7), run(8));
    }

    #[test]
    fn the_hops_do_not_depend_on_the_emg_sampling() {
        let mut sampled = Person::new(&varying(5)).unwrap();
        let mut unsampled = Person::new(&varying(5)).unwrap();
        for k in 0..3000 {
            let t = k as f64 * 1e-3;
            sampled.measured_excitation_at(t);
            assert_eq!(sampled.excitation_at(t), unsampled.excitation_at(t));
        }
    }

    #[test]
    fn the_emg_is_late_noisy_and_clamped() {
        let config = PersonConfig {
            variation: Variation {
                emg_noise: 0.05,
                emg_delay_ms: 20.0,
                ..Variation::default()
            },
            ..PersonConfig::steady(1.0, 0.4)
        };
        let mut person = Person::new(&config).unwrap();
        let mut residuals = Vec::new();
        for k in 0..20_000 {
            let t = k as f64 * 1e-3;
            let m = person.measured_excitation_at(t);
            assert!((0.0..=1.0).contains(&m));
            let u = person.excitation_at(t - 0.02);
            if u > 0.2 && u < 0.8 {
                residuals.push(m - u);
            }
        }
        let n = residuals.len() as f64;
        let mean = residuals.iter().sum::<f64>() / n;
        let sd = (residuals.iter().map(|r| (r - mean).powi(2)).sum::<f64>() / n).sqrt();
        assert!(
            mean.abs() < 0.003 && (sd - 0.05).abs() < 0.003,
            "{mean} {sd}"
        );
    }

    #[test]
    fn the_oracle_sees_the_hop_under_way_and_the_next_ones() {
        let mut person = Person::new(&varying(2)).unwrap();
        let mut out = [Hop::default(); MAX_COMING_HOPS];
        let k = person.hop_index_at(3.0).unwrap();
        let hops = person.coming_hops(3.0, &mut out).to_vec();
        assert_eq!(hops.len(), MAX_COMING_HOPS);
        assert_eq!(Some(hops[0]), person.hop(k));
        assert!(hops[0].start_s <= 3.0 && hops[0].end_s() > 3.0);
        for pair in hops.windows(2) {
            assert_eq!(pair[0].end_s(), pair[1].start_s);
        }
    }

    #[test]
    fn settings_outside_the_model_are_refused() {
        for bad in [
            PersonConfig {
                amplitude: 1.5,
                ..PersonConfig::default()
            },
            PersonConfig {
                period_s: f64::NAN,
                ..PersonConfig::default()
            },
            PersonConfig {
                variation: Variation {
                    amplitude_cv: -0.1,
                    ..Variation::default()
                },
                ..PersonConfig::default()
            },
            PersonConfig {
                variation: Variation {
                    change_start_s: 2.0,
                    change_end_s: 1.0,
                    ..Variation::default()
                },
                ..PersonConfig::default()
            },
            PersonConfig {
                variation: Variation {
                    emg_delay_ms: 1e9,
                    ..Variation::default()
                },
                ..PersonConfig::default()
            },
            PersonConfig {
                variation: Variation {
                    period_to_s: Some(0.0),
                    ..Variation::default()
                },
                ..PersonConfig::default()
            },
        ] {
            assert!(Person::new(&bad).is_err(), "{bad:?}");
        }
    }
}
