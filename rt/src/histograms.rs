//! Per-stage latency histograms: allocated once, recorded without allocation
//! on the control thread, exported off it in HdrHistogram's percentile
//! (`.hgrm`) format and as a summary table.

use std::io::Write;

use hdrhistogram::Histogram;

/// The stages the service measures itself (the plant measures command receipt).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(usize)]
pub enum Stage {
    /// Sample publish stamp → control thread awake.
    Wakeup = 0,
    /// Around `Controller::update`, on the service's clock.
    Update = 1,
    /// Sample publish stamp → command about to be published.
    SampleToCommand = 2,
    /// Intended tick time → command about to be published (no coordinated omission).
    TickToCommand = 3,
}

impl Stage {
    pub const ALL: [Stage; 4] = [
        Stage::Wakeup,
        Stage::Update,
        Stage::SampleToCommand,
        Stage::TickToCommand,
    ];

    pub fn name(&self) -> &'static str {
        match self {
            Stage::Wakeup => "wakeup",
            Stage::Update => "update",
            Stage::SampleToCommand => "sample_to_command",
            Stage::TickToCommand => "tick_to_command",
        }
    }
}

/// One histogram per [`Stage`], in nanoseconds, 3 significant figures.
#[derive(Debug, Clone)]
pub struct StageHistograms {
    h: [Histogram<u64>; 4],
}

impl StageHistograms {
    /// Preallocates four histograms covering 1 ns ..= `max_ns`.
    pub fn new(max_ns: u64) -> Result<Self, hdrhistogram::CreationError> {
        let one = || Histogram::<u64>::new_with_bounds(1, max_ns.max(2), 3);
        Ok(Self {
            h: [one()?, one()?, one()?, one()?],
        })
    }

    /// Records `ns`; values above the bound saturate. Never allocates.
    #[inline]
    pub fn record(&mut self, stage: Stage, ns: u64) {
        self.h[stage as usize].saturating_record(ns);
    }

    pub fn get(&self, stage: Stage) -> &Histogram<u64> {
        &self.h[stage as usize]
    }

    /// Adds `other` into these (same bounds, so no resize).
    pub fn add(&mut self, other: &StageHistograms) {
        for (a, b) in self.h.iter_mut().zip(other.h.iter()) {
            // Same bounds by construction; a mismatch would only lose one hand-off.
            let _ = a.add(b);
        }
    }

    pub fn reset(&mut self) {
        for h in self.h.iter_mut() {
            h.reset();
        }
    }

    pub fn summaries(&self) -> Vec<(Stage, StageSummary)> {
        Stage::ALL
            .iter()
            .map(|s| (*s, StageSummary::of(self.get(*s))))
            .collect()
    }
}

/// The DESIGN's report of one stage, in microseconds.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct StageSummary {
    pub count: u64,
    pub p50_us: f64,
    pub p90_us: f64,
    pub p99_us: f64,
    pub p99_9_us: f64,
    pub p99_99_us: f64,
    pub max_us: f64,
}

impl StageSummary {
    pub fn of(h: &Histogram<u64>) -> Self {
        let us = |q: f64| {
            if h.is_empty() {
                0.0
            } else {
                h.value_at_quantile(q) as f64 / 1000.0
            }
        };
        Self {
            count: h.len(),
            p50_us: us(0.5),
            p90_us: us(0.9),
            p99_us: us(0.99),
            p99_9_us: us(0.999),
            p99_99_us: us(0.9999),
            max_us: if h.is_empty() {
                0.0
            } else {
                h.max() as f64 / 1000.0
            },
        }
    }
}

/// The summary table of all stages (µs).
pub fn summary_table(set: &StageHistograms) -> String {
    let mut out = format!(
        "{:<18} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9}\n",
        "stage [us]", "count", "p50", "p90", "p99", "p99.9", "p99.99", "max"
    );
    for (stage, s) in set.summaries() {
        out.push_str(&format!(
            "{:<18} {:>9} {:>9.1} {:>9.1} {:>9.1} {:>9.1} {:>9.1} {:>9.1}\n",
            stage.name(),
            s.count,
            s.p50_us,
            s.p90_us,
            s.p99_us,
            s.p99_9_us,
            s.p99_99_us,
            s.max_us
        ));
    }
    out
}

/// Writes `h` (recorded in ns) as HdrHistogram's percentile distribution in
/// microseconds: the `.hgrm` text that HdrHistogram's plotter reads.
pub fn write_hgrm(h: &Histogram<u64>, out: &mut impl Write) -> std::io::Result<()> {
    const SCALE: f64 = 1000.0;
    writeln!(
        out,
        "{:>12} {:>14} {:>10} {:>14}\n",
        "Value", "Percentile", "TotalCount", "1/(1-Percentile)"
    )?;
    let mut total = 0u64;
    if !h.is_empty() {
        for v in h.iter_quantiles(5) {
            total += v.count_since_last_iteration();
            let value = h.highest_equivalent(v.value_iterated_to()) as f64 / SCALE;
            let q = v.quantile_iterated_to();
            if q < 1.0 {
                writeln!(
                    out,
                    "{value:12.3} {q:2.12} {total:10} {:14.2}",
                    1.0 / (1.0 - q)
                )?;
            } else {
                writeln!(out, "{value:12.3} {q:2.12} {total:10}")?;
            }
        }
    }
    let (mean, stdev, max) = if h.is_empty() {
        (0.0, 0.0, 0.0)
    } else {
        (h.mean() / SCALE, h.stdev() / SCALE, h.max() as f64 / SCALE)
    };
    // 3 significant figures → 2048 sub-buckets.
    let sub_buckets = 1u64 << (2.0 * 10f64.powi(i32::from(h.sigfig()))).log2().ceil() as u32;
    writeln!(
        out,
        "#[Mean    = {mean:12.3}, StdDeviation   = {stdev:12.3}]"
    )?;
    writeln!(
        out,
        "#[Max     = {max:12.3}, Total count    = {:12}]",
        h.len()
    )?;
    writeln!(
        out,
        "#[Buckets = {:12}, SubBuckets     = {sub_buckets:12}]",
        h.buckets()
    )?;
    Ok(())
}

/// Writes one `{prefix}{stage}.hgrm` per stage into `dir`; returns the paths.
pub fn export_hgrm_files(
    set: &StageHistograms,
    dir: &std::path::Path,
    prefix: &str,
) -> std::io::Result<Vec<std::path::PathBuf>> {
    std::fs::create_dir_all(dir)?;
    let mut paths = Vec::new();
    for stage in Stage::ALL {
        let path = dir.join(format!("{prefix}{}.hgrm", stage.name()));
        let mut f = std::io::BufWriter::new(std::fs::File::create(&path)?);
        write_hgrm(set.get(stage), &mut f)?;
        f.flush()?;
        paths.push(path);
    }
    Ok(paths)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn filled() -> StageHistograms {
        let mut s = StageHistograms::new(10_000_000_000).unwrap();
        for i in 1..=1000u64 {
            s.record(Stage::Wakeup, i * 1000); // 1..1000 µs
        }
        s
    }

    #[test]
    fn hgrm_has_the_header_rows_and_footer() {
        let s = filled();
        let mut out = Vec::new();
        write_hgrm(s.get(Stage::Wakeup), &mut out).unwrap();
        let text = String::from_utf8(out).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(
            lines[0].split_whitespace().collect::<Vec<_>>(),
            ["Value", "Percentile", "TotalCount", "1/(1-Percentile)"]
        );
        assert_eq!(lines[1], "");
        // First row: the smallest value at percentile 0.
        let first: Vec<&str> = lines[2].split_whitespace().collect();
        assert_eq!(first.len(), 4);
        assert!(
            (first[0].parse::<f64>().unwrap() - 1.0).abs() < 0.01,
            "{}",
            lines[2]
        );
        assert_eq!(first[1], "0.000000000000");
        // Last data row: percentile 1, the whole count, no 1/(1-p) column.
        let last_row = lines.iter().rev().find(|l| !l.starts_with('#')).unwrap();
        let last: Vec<&str> = last_row.split_whitespace().collect();
        assert_eq!(last.len(), 3, "{last_row}");
        assert_eq!(last[1], "1.000000000000");
        assert_eq!(last[2], "1000");
        assert!(text.contains("#[Mean    ="));
        assert!(text.contains("Total count    =         1000]"));
        assert!(text.contains("SubBuckets     =         2048]"));
        // Percentiles and counts never decrease.
        let rows: Vec<(f64, f64, u64)> = lines[2..]
            .iter()
            .filter(|l| !l.starts_with('#'))
            .map(|l| {
                let f: Vec<&str> = l.split_whitespace().collect();
                (
                    f[0].parse().unwrap(),
                    f[1].parse().unwrap(),
                    f[2].parse().unwrap(),
                )
            })
            .collect();
        assert!(
            rows.windows(2)
                .all(|w| w[0].0 <= w[1].0 && w[0].1 <= w[1].1 && w[0].2 <= w[1].2)
        );
    }

    #[test]
    fn an_empty_histogram_still_exports() {
        let s = StageHistograms::new(1_000_000).unwrap();
        let mut out = Vec::new();
        write_hgrm(s.get(Stage::Update), &mut out).unwrap();
        let text = String::from_utf8(out).unwrap();
        assert!(text.contains("Total count    =            0]"));
    }

    #[test]
    fn values_above_the_bound_saturate() {
        let mut s = StageHistograms::new(1_000_000).unwrap();
        s.record(Stage::Update, u64::MAX);
        assert_eq!(s.get(Stage::Update).len(), 1);
    }

    #[test]
    fn summaries_and_adding() {
        let mut a = filled();
        let b = filled();
        a.add(&b);
        let (_, w) = a.summaries()[0];
        assert_eq!(w.count, 2000);
        assert!((w.p50_us - 500.0).abs() < 1.0, "{w:?}");
        assert!((w.max_us - 1000.0).abs() < 1.0);
        let t = summary_table(&a);
        assert!(t.lines().nth(1).unwrap().starts_with("wakeup"));
        a.reset();
        assert_eq!(a.get(Stage::Wakeup).len(), 0);
    }
}
