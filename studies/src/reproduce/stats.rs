//! The statistics of the paper's Table I and II over pooled per-hop peaks.

use serde::Serialize;

/// Max, median, standard deviation and NRMSE against the threshold of a pool of hop peaks.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PeakStats {
    pub hops: usize,
    pub max_n: f64,
    pub median_n: f64,
    pub std_n: f64,
    /// sqrt(mean((peak − F_th)²)) / F_th.
    pub nrmse: f64,
}

impl PeakStats {
    /// `None` for an empty pool.
    pub fn of(peaks_n: &[f64], threshold_n: f64) -> Option<Self> {
        if peaks_n.is_empty() {
            return None;
        }
        let mut sorted = peaks_n.to_vec();
        sorted.sort_by(f64::total_cmp);
        let n = sorted.len();
        let median_n = if n % 2 == 1 {
            sorted[n / 2]
        } else {
            0.5 * (sorted[n / 2 - 1] + sorted[n / 2])
        };
        let mean = sorted.iter().sum::<f64>() / n as f64;
        let std_n = (sorted.iter().map(|p| (p - mean).powi(2)).sum::<f64>() / n as f64).sqrt();
        let rms = (sorted
            .iter()
            .map(|p| (p - threshold_n).powi(2))
            .sum::<f64>()
            / n as f64)
            .sqrt();
        Some(Self {
            hops: n,
            max_n: sorted[n - 1],
            median_n,
            std_n,
            nrmse: rms / threshold_n,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn statistics_of_a_small_pool() {
        let s = PeakStats::of(&[2900.0, 3000.0, 3100.0, 3000.0], 3000.0).unwrap();
        assert_eq!(s.max_n, 3100.0);
        assert_eq!(s.median_n, 3000.0);
        assert!((s.std_n - (5000.0f64).sqrt()).abs() < 1e-9);
        assert!((s.nrmse - (5000.0f64).sqrt() / 3000.0).abs() < 1e-12);
        assert!(PeakStats::of(&[], 3000.0).is_none());
    }
}
