//! Latency histograms of the run, one per stage, in nanoseconds.
//!
//! HDR histograms are allocated once with a fixed range (1 ns .. 100 s, three
//! significant digits) and recorded with `saturating_record`, which never
//! allocates: safe on the per-sample path.

use serde::{Deserialize, Serialize};
use std::io::{self, Write};
use std::path::Path;

pub type Histogram = hdrhistogram::Histogram<u64>;

const HIGHEST_NS: u64 = 100_000_000_000;

/// An empty histogram of the project's range.
pub fn new_histogram() -> Histogram {
    Histogram::new_with_bounds(1, HIGHEST_NS, 3).expect("constant, valid bounds")
}

/// The stages of one decision tick, in the order a tick goes through them.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(usize)]
pub enum Stage {
    /// Intended sample time → the plant published it (the plant's own wake-up).
    SamplePublish,
    /// Sample published → the controller took it (from the command's stamps).
    SensorToController,
    /// The controller took the sample → it published the command.
    ControlUpdate,
    /// Command published → the plant has it.
    CommandToPlant,
    /// Intended tick time → the plant has the command answering it.
    EndToEnd,
}

impl Stage {
    pub const ALL: [Stage; 5] = [
        Stage::SamplePublish,
        Stage::SensorToController,
        Stage::ControlUpdate,
        Stage::CommandToPlant,
        Stage::EndToEnd,
    ];

    /// The key of the stage in summaries and the name of its .hgrm file.
    pub fn key(&self) -> &'static str {
        match self {
            Stage::SamplePublish => "sample_publish",
            Stage::SensorToController => "sensor_to_controller",
            Stage::ControlUpdate => "control_update",
            Stage::CommandToPlant => "command_to_plant",
            Stage::EndToEnd => "end_to_end",
        }
    }

    /// What the stage measures, for tables.
    pub fn label(&self) -> &'static str {
        match self {
            Stage::SamplePublish => "tick due → sample published",
            Stage::SensorToController => "sample published → controller has it",
            Stage::ControlUpdate => "controller has it → command published",
            Stage::CommandToPlant => "command published → plant has it",
            Stage::EndToEnd => "tick due → plant has the command",
        }
    }
}

/// One histogram per stage.
#[derive(Debug, Clone)]
pub struct StageHistograms {
    histograms: [Histogram; 5],
}

impl Default for StageHistograms {
    fn default() -> Self {
        Self {
            histograms: std::array::from_fn(|_| new_histogram()),
        }
    }
}

impl StageHistograms {
    /// The histogram of a stage: the variants are numbered in `Stage::ALL` order.
    fn index(stage: Stage) -> usize {
        stage as usize
    }

    /// Records a duration; never allocates.
    #[inline]
    pub fn record(&mut self, stage: Stage, duration_ns: u64) {
        self.histograms[Self::index(stage)].saturating_record(duration_ns.max(1));
    }

    pub fn get(&self, stage: Stage) -> &Histogram {
        &self.histograms[Self::index(stage)]
    }
}

/// Percentiles of one histogram in µs.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Percentiles {
    pub count: u64,
    pub p50: f64,
    pub p90: f64,
    pub p99: f64,
    pub p999: f64,
    pub p9999: f64,
    pub max: f64,
    pub mean: f64,
}

impl Percentiles {
    /// Of a histogram recorded in ns.
    pub fn of(h: &Histogram) -> Self {
        if h.is_empty() {
            return Self::default();
        }
        let us = |ns: u64| ns as f64 / 1_000.0;
        Self {
            count: h.len(),
            p50: us(h.value_at_quantile(0.5)),
            p90: us(h.value_at_quantile(0.9)),
            p99: us(h.value_at_quantile(0.99)),
            p999: us(h.value_at_quantile(0.999)),
            p9999: us(h.value_at_quantile(0.9999)),
            max: us(h.max()),
            mean: h.mean() / 1_000.0,
        }
    }
}

/// Writes a histogram (recorded in ns) in the classic HdrHistogram percentile
/// format, values in µs, readable by the usual .hgrm plotters.
pub fn write_hgrm(h: &Histogram, mut out: impl Write) -> io::Result<()> {
    writeln!(
        out,
        "{:>12} {:>14} {:>10} {:>14}\n",
        "Value", "Percentile", "TotalCount", "1/(1-Percentile)"
    )?;
    if !h.is_empty() {
        // TotalCount is cumulative, as HdrHistogram's own percentile output.
        let mut total = 0u64;
        for v in h.iter_quantiles(5) {
            total += v.count_since_last_iteration();
            let q = v.quantile_iterated_to();
            let inverse = if q < 1.0 {
                1.0 / (1.0 - q)
            } else {
                f64::INFINITY
            };
            writeln!(
                out,
                "{:>12.3} {:>14.12} {:>10} {:>14.2}",
                v.value_iterated_to() as f64 / 1_000.0,
                q,
                total,
                inverse
            )?;
        }
    }
    writeln!(
        out,
        "#[Mean    = {:>12.3}, StdDeviation   = {:>12.3}]",
        h.mean() / 1_000.0,
        h.stdev() / 1_000.0
    )?;
    writeln!(
        out,
        "#[Max     = {:>12.3}, Total count    = {:>12}]",
        h.max() as f64 / 1_000.0,
        h.len()
    )?;
    writeln!(
        out,
        "#[Buckets = {:>12}, SubBuckets     = {:>12}]",
        h.buckets(),
        h.distinct_values()
    )?;
    Ok(())
}

/// Writes `name.hgrm` in `dir`.
pub fn write_hgrm_file(dir: &Path, name: &str, h: &Histogram) -> io::Result<()> {
    std::fs::create_dir_all(dir)?;
    let file = std::fs::File::create(dir.join(format!("{name}.hgrm")))?;
    let mut out = io::BufWriter::new(file);
    write_hgrm(h, &mut out)?;
    out.flush()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_stage_has_its_own_histogram_in_all_order() {
        for (i, stage) in Stage::ALL.iter().enumerate() {
            assert_eq!(StageHistograms::index(*stage), i);
        }
    }

    #[test]
    fn percentiles_are_in_microseconds() {
        let mut h = StageHistograms::default();
        for v in 1..=1000u64 {
            h.record(Stage::CommandToPlant, v * 1_000);
        }
        let p = Percentiles::of(h.get(Stage::CommandToPlant));
        assert_eq!(p.count, 1000);
        assert!((p.p50 - 500.0).abs() < 1.0, "{}", p.p50);
        assert!((p.max - 1000.0).abs() < 1.0, "{}", p.max);
        assert_eq!(Percentiles::of(h.get(Stage::EndToEnd)).count, 0);
    }

    #[test]
    fn huge_values_saturate_instead_of_failing() {
        let mut h = StageHistograms::default();
        h.record(Stage::EndToEnd, u64::MAX);
        assert_eq!(h.get(Stage::EndToEnd).len(), 1);
    }

    #[test]
    fn hgrm_output_has_the_usual_header_and_footer() {
        let mut h = new_histogram();
        for v in [10_000u64, 20_000, 30_000] {
            h.record(v).unwrap();
        }
        let mut text = Vec::new();
        write_hgrm(&h, &mut text).unwrap();
        let text = String::from_utf8(text).unwrap();
        assert!(text.starts_with("       Value"));
        assert!(text.contains("Total count"));
        assert!(text.contains("1.000000000000"));
    }

    #[test]
    fn hgrm_total_count_is_cumulative() {
        let mut h = new_histogram();
        for v in 1..=1000u64 {
            h.record(v * 1_000).unwrap();
        }
        let mut text = Vec::new();
        write_hgrm(&h, &mut text).unwrap();
        let totals: Vec<u64> = String::from_utf8(text)
            .unwrap()
            .lines()
            .filter_map(|l| l.split_whitespace().nth(2)?.parse().ok())
            .collect();
        assert!(totals.len() > 10);
        assert!(totals.windows(2).all(|w| w[0] <= w[1]), "{totals:?}");
        assert_eq!(*totals.last().unwrap(), 1000);
    }
}
