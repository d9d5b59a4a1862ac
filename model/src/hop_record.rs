//! What a run keeps of each hop: its start t_k and its peak tendon force
//! over [t_k, t_{k+1}), and the mean actuator force while the person stood.

use crate::person::Person;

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
    fn the_standing_mean_is_over_the_standing_steps_only() {
        let mut s = StandingForce::default();
        assert_eq!(s.mean_n(), None);
        s.record(true, 2.0);
        s.record(true, 4.0);
        s.record(false, 100.0);
        assert_eq!(s.mean_n(), Some(3.0));
    }
}
