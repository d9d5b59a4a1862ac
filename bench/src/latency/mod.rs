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
pub use rt::histograms::{read_hgrm, write_hgrm};

/// (percentile in [0, 1), value µs) pairs of a histogram recorded in ns.
pub fn percentile_curve(h: &Histogram<u64>) -> Vec<(f64, f64)> {
    if h.is_empty() {
        return Vec::new();
    }
    h.iter_quantiles(5)
        .map(|v| {
            (
                v.quantile_iterated_to(),
                v.value_iterated_to() as f64 / 1_000.0,
            )
        })
        .filter(|(q, _)| *q < 1.0)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_curve_of_a_histogram_ends_where_its_hgrm_file_does() {
        let mut h = histogram();
        for v in 1..=10_000u64 {
            h.record(v * 1_000).unwrap();
        }
        let mut text = Vec::new();
        write_hgrm(&h, &mut text).unwrap();
        let from_file = read_hgrm(&String::from_utf8(text).unwrap());
        let curve = percentile_curve(&h);
        assert!((curve.last().unwrap().1 - from_file.last().unwrap().1).abs() < 10.0);
        let stage = Stage::of(&h);
        assert_eq!(stage.count, 10_000);
        assert!((stage.max - 10_000.0).abs() < 10.0 && stage.p50 <= stage.p90);
    }
}
