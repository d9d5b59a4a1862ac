//! The varying person of PERSON.md as a condition of the plant: how the
//! hops differ from the condition's steady (A, T), and where they end.
//!
//! The generator itself is `model::person`; this is what a run adds to it.

use model::person::{Hop, Person, PersonConfig};
use serde::Serialize;

/// How the person departs from the steady half sine; all zero (the
/// default) is MODEL.md's excitation from t = 0, measured exactly.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Default)]
pub struct Variation {
    pub amplitude_cv: f64,
    pub period_cv: f64,
    /// A₂ after the change of pace.
    pub amplitude_to: Option<f64>,
    /// T₂ after the change of pace.
    pub period_to_s: Option<f64>,
    pub change_start_s: f64,
    pub change_end_s: f64,
    /// The person stands at the static equilibrium (u = 0) until then.
    pub start_s: f64,
    pub emg_noise: f64,
    pub emg_delay_ms: f64,
    pub seed: u64,
}

impl Variation {
    /// The generator's configuration for hopping at (A, T) with this variation.
    pub fn person_config(&self, amplitude: f64, period_s: f64) -> PersonConfig {
        PersonConfig {
            amplitude,
            period_s,
            amplitude_cv: self.amplitude_cv,
            period_cv: self.period_cv,
            amplitude_to: self.amplitude_to,
            period_to_s: self.period_to_s,
            change_start_s: self.change_start_s,
            change_end_s: self.change_end_s,
            start_s: self.start_s,
            emg_noise: self.emg_noise,
            emg_delay_ms: self.emg_delay_ms,
            seed: self.seed,
        }
    }

    /// The shortest hop the person can make (T_k ≥ T_n / 2).
    pub fn shortest_period_s(&self, period_s: f64) -> f64 {
        0.5 * period_s.min(self.period_to_s.unwrap_or(period_s))
    }
}

/// t_n, the end of the person's first `hops` hops (the start of hop `hops`).
pub fn end_of_hops_s(person: &Person, hops: usize) -> f64 {
    // A copy: the hops do not depend on who else asks the generator.
    let mut person = person.clone();
    let mut t_s = person.config().start_s;
    let mut hop = [Hop::default()];
    for _ in 0..hops {
        t_s = person.coming_hops(t_s, &mut hop)[0].end_s();
    }
    t_s
}

#[cfg(test)]
mod tests {
    use super::*;
    use model::hop_record::HopRecord;

    #[test]
    fn the_record_has_one_peak_and_one_start_per_hop() {
        let v = Variation {
            start_s: 0.5,
            period_cv: 0.05,
            seed: 3,
            ..Variation::default()
        };
        let mut person = Person::new(&v.person_config(1.0, 0.4)).unwrap();
        let end_s = end_of_hops_s(&person, 3);
        let mut record = HopRecord::new(3);
        let mut t_s = 0.0;
        while t_s < end_s + 0.5 {
            let k = person.hop_index_at(t_s);
            record.record(&person, k, t_s);
            t_s += 0.001;
        }
        assert_eq!(record.peaks_n().len(), 3);
        assert_eq!(record.start_s()[0], 0.5);
        for k in 0..3 {
            let hop = person.hop(k).unwrap();
            assert_eq!(record.start_s()[k], hop.start_s);
            // The largest F_T (here: t itself) of [t_k, t_{k+1}).
            assert!((record.peaks_n()[k] - hop.end_s()).abs() < 0.0011);
        }
        assert!((end_s - person.hop(2).unwrap().end_s()).abs() < 1e-12);
    }
}
