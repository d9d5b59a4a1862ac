//! The varying person of PERSON.md as a condition of the plant: how the
//! hops differ from the condition's steady (A, T), and where they end.
//!
//! The generator itself is `model::person`; this is what a run adds to it.

pub use model::person::Variation;
use model::person::{Hop, Person};

/// t_n, the end of the person's first `hops` hops (the start of hop `hops`).
pub fn end_of_hops_s(person: &Person, hops: usize) -> f64 {
    // A copy: the hops do not depend on who else asks the generator.
    let mut person = person.clone();
    let mut t_s = person.config().variation.start_s;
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
        let mut person = Person::new(&model::PersonConfig {
            amplitude: 1.0,
            period_s: 0.4,
            variation: v,
        })
        .unwrap();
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
