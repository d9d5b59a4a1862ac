//! Cyclic muscle excitation of the hopping task.

/// u(t) = A · max(0, sin(2π t / T)); hop k is [kT, (k+1)T).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HalfSine {
    pub amplitude: f64,
    pub period_s: f64,
}

impl HalfSine {
    pub fn new(amplitude: f64, period_s: f64) -> Self {
        Self {
            amplitude,
            period_s,
        }
    }

    /// u(t).
    #[inline]
    pub fn at(&self, t_s: f64) -> f64 {
        self.amplitude * (std::f64::consts::TAU * t_s / self.period_s).sin().max(0.0)
    }

    /// Index of the hop that contains t.
    #[inline]
    pub fn hop_index(&self, t_s: f64) -> usize {
        (t_s / self.period_s + 1e-9).floor().max(0.0) as usize
    }
}

/// Tracks the peak tendon force of every hop.
#[derive(Debug, Clone, PartialEq)]
pub struct HopPeaks {
    peaks_n: Vec<f64>,
}

impl HopPeaks {
    /// Room for `hops` peaks, all at zero.
    pub fn new(hops: usize) -> Self {
        Self {
            peaks_n: vec![0.0; hops],
        }
    }

    /// Records F_T at a time inside hop `hop`; hops past the end are ignored.
    #[inline]
    pub fn record(&mut self, hop: usize, tendon_force_n: f64) {
        if let Some(p) = self.peaks_n.get_mut(hop) {
            *p = p.max(tendon_force_n);
        }
    }

    /// Peak of every hop, in order.
    pub fn peaks_n(&self) -> &[f64] {
        &self.peaks_n
    }

    /// Largest peak over all hops.
    pub fn max_n(&self) -> f64 {
        self.peaks_n.iter().copied().fold(0.0, f64::max)
    }
}
