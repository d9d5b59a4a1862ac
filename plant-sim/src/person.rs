//! The varying person of PERSON.md as a condition of the plant: how the
//! hops differ from the condition's steady (A, T), and the per-hop record a
//! run keeps (each hop's start t_k and its peak over [t_k, t_{k+1})).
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

/// Each hop's start and peak tendon force, in hop order. Room is reserved
/// up front, so recording never allocates.
#[derive(Debug, Clone, PartialEq)]
pub struct HopRecord {
    start_s: Vec<f64>,
    peaks_n: Vec<f64>,
    capacity: usize,
}

impl HopRecord {
    /// Room for the first `capacity` hops; later ones are not recorded.
    pub fn new(capacity: usize) -> Self {
        Self {
            start_s: Vec::with_capacity(capacity),
            peaks_n: Vec::with_capacity(capacity),
            capacity,
        }
    }

    /// Records F_T at a time inside hop `k` (None: before the start).
    #[inline]
    pub fn record(&mut self, person: &Person, k: Option<usize>, tendon_force_n: f64) {
        let Some(k) = k else { return };
        if k >= self.capacity {
            return;
        }
        while self.peaks_n.len() <= k {
            let j = self.peaks_n.len();
            self.start_s
                .push(person.hop(j).map_or(f64::NAN, |h| h.start_s));
            self.peaks_n.push(0.0);
        }
        self.peaks_n[k] = self.peaks_n[k].max(tendon_force_n);
    }

    /// Peak of every hop begun, in order.
    pub fn peaks_n(&self) -> &[f64] {
        &self.peaks_n
    }

    /// t_k of every hop begun.
    pub fn start_s(&self) -> &[f64] {
        &self.start_s
    }

    /// Largest peak over all hops.
    pub fn max_n(&self) -> f64 {
        self.peaks_n.iter().copied().fold(0.0, f64::max)
    }
}

/// Mean of the actuator force over the standing phase before the start.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StandingForce {
    sum_n: f64,
    steps: u64,
}

impl StandingForce {
    #[inline]
    pub fn record(&mut self, standing: bool, actuator_force_n: f64) {
        if standing {
            self.sum_n += actuator_force_n;
            self.steps += 1;
        }
    }

    /// None when the person never stood (start 0).
    pub fn mean_n(&self) -> Option<f64> {
        (self.steps > 0).then(|| self.sum_n / self.steps as f64)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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

    #[test]
    fn the_standing_mean_is_over_the_standing_steps_only() {
        let mut s = StandingForce::default();
        assert_eq!(s.mean_n(), None);
        s.record(true, 2.0);
        s.record(true, 4.0);
        s.record(false, 100.0);
        assert_eq!(s.mean_n(), Some(3.0));
    }
}
