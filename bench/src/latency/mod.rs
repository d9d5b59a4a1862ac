//! The multi-process latency benchmark (`tendon-latency`): `plant-sim run`
//! and `tendond` on their two cores, the bare transport floor between the
//! same cores, and the host-stall attribution of tails and misses.

pub mod floor;
pub mod plot;
pub mod record;
pub mod recorder;
pub mod watch;

/// One stage's figures in µs, the DESIGN's columns (and the mean): the
/// plant's and tendond's own percentile reading.
pub use rt::histograms::Percentiles as Stage;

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
