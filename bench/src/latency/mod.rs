//! The multi-process latency benchmark (`tendon-latency`): `plant-sim run`
//! and `tendond` on their two cores, the bare transport floor between the
//! same cores, and the host-stall attribution of tails and misses.

pub mod floor;
pub mod plot;
pub mod record;
pub mod watch;

use hdrhistogram::Histogram;
use serde::Serialize;

/// One stage's figures in µs, the DESIGN's columns.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct Stage {
    pub count: u64,
    pub p50: f64,
    pub p90: f64,
    pub p99: f64,
    pub p999: f64,
    pub p9999: f64,
    pub max: f64,
}

impl Stage {
    /// Of a histogram recorded in ns (the plant's own percentile reading).
    pub fn of(h: &Histogram<u64>) -> Self {
        Self::of_plant(&rt::histograms::Percentiles::of(h))
    }

    /// Of the plant's own summary of a stage.
    pub fn of_plant(p: &rt::histograms::Percentiles) -> Self {
        Self {
            count: p.count,
            p50: p.p50,
            p90: p.p90,
            p99: p.p99,
            p999: p.p999,
            p9999: p.p9999,
            max: p.max,
        }
    }
}

/// An empty histogram of 1 ns .. 100 s, three significant digits: the plant's.
pub use rt::histograms::new_histogram as histogram;
pub use rt::histograms::{percentile_curve, read_hgrm, write_hgrm};

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_stage_is_the_count_and_the_percentiles_of_its_histogram_in_us() {
        let mut h = histogram();
        (1..=10_000u64).for_each(|v| h.record(v * 1_000).unwrap());
        let stage = Stage::of(&h);
        assert_eq!(stage.count, 10_000);
        assert!((stage.max - 10_000.0).abs() < 10.0 && stage.p50 <= stage.p90);
    }
}
