//! Latency histograms per stage: allocated once with a fixed range, recorded
//! without allocation on the real-time thread (`saturating_record`), exported
//! off it in HdrHistogram's percentile (`.hgrm`) format and as tables.
//!
//! The stages are the caller's: an enum that implements [`Stage`].

use serde::{Deserialize, Serialize};
use std::io::{self, Write};
use std::marker::PhantomData;
use std::path::{Path, PathBuf};

pub type Histogram = hdrhistogram::Histogram<u64>;

/// The default range: 1 ns ..= 100 s, three significant digits.
pub const HIGHEST_NS: u64 = 100_000_000_000;

/// An empty histogram of the default range.
pub fn new_histogram() -> Histogram {
    Histogram::new_with_bounds(1, HIGHEST_NS, 3).expect("constant, valid bounds")
}

/// The stages a process measures: an enum numbered 0.. in [`Stage::ALL`] order.
pub trait Stage: Copy + 'static {
    /// Every stage, in the order tables list them.
    const ALL: &'static [Self];
    /// The position of the stage in [`Stage::ALL`].
    fn index(self) -> usize;
    /// The key of the stage in summaries and the name of its `.hgrm` file.
    fn key(self) -> &'static str;
}

/// One histogram per stage, in nanoseconds.
#[derive(Debug, Clone)]
pub struct StageHistograms<S: Stage> {
    histograms: Box<[Histogram]>,
    stages: PhantomData<S>,
}

impl<S: Stage> Default for StageHistograms<S> {
    fn default() -> Self {
        Self {
            histograms: S::ALL.iter().map(|_| new_histogram()).collect(),
            stages: PhantomData,
        }
    }
}

impl<S: Stage> StageHistograms<S> {
    /// Preallocates one histogram per stage covering 1 ns ..= `max_ns`.
    pub fn new(max_ns: u64) -> Result<Self, hdrhistogram::CreationError> {
        let histograms = S::ALL
            .iter()
            .map(|_| Histogram::new_with_bounds(1, max_ns.max(2), 3))
            .collect::<Result<_, _>>()?;
        Ok(Self {
            histograms,
            stages: PhantomData,
        })
    }

    /// Records `ns`; values above the bound saturate. Never allocates.
    #[inline]
    pub fn record(&mut self, stage: S, ns: u64) {
        self.histograms[stage.index()].saturating_record(ns);
    }

    pub fn get(&self, stage: S) -> &Histogram {
        &self.histograms[stage.index()]
    }

    /// Adds `other` into these (same bounds, so no resize).
    pub fn add(&mut self, other: &Self) {
        for (a, b) in self.histograms.iter_mut().zip(other.histograms.iter()) {
            // Same bounds by construction; a mismatch would only lose one hand-off.
            let _ = a.add(b);
        }
    }

    pub fn reset(&mut self) {
        for h in self.histograms.iter_mut() {
            h.reset();
        }
    }

    /// Every stage's summary, in [`Stage::ALL`] order.
    pub fn summaries(&self) -> Vec<(S, StageSummary)> {
        S::ALL
            .iter()
            .map(|s| (*s, StageSummary::of(self.get(*s))))
            .collect()
    }
}

/// Percentiles of one histogram recorded in ns, in µs.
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
    /// Of a histogram recorded in ns; all zero when it is empty.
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

/// The DESIGN's report of one stage, in microseconds (tendond's JSON names).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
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
    pub fn of(h: &Histogram) -> Self {
        let p = Percentiles::of(h);
        Self {
            count: p.count,
            p50_us: p.p50,
            p90_us: p.p90,
            p99_us: p.p99,
            p99_9_us: p.p999,
            p99_99_us: p.p9999,
            max_us: p.max,
        }
    }
}

/// The summary table of all stages (µs).
pub fn summary_table<S: Stage>(set: &StageHistograms<S>) -> String {
    let mut out = format!(
        "{:<18} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9}\n",
        "stage [us]", "count", "p50", "p90", "p99", "p99.9", "p99.99", "max"
    );
    for (stage, s) in set.summaries() {
        out.push_str(&format!(
            "{:<18} {:>9} {:>9.1} {:>9.1} {:>9.1} {:>9.1} {:>9.1} {:>9.1}\n",
            stage.key(),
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
/// microseconds: the `.hgrm` text that HdrHistogram's plotter reads. As
/// HdrHistogram's own output: TotalCount is cumulative, each value is the
/// highest equivalent value of its bucket, and the last row (percentile 1)
/// has no 1/(1-Percentile) column.
pub fn write_hgrm(h: &Histogram, mut out: impl Write) -> io::Result<()> {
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

/// (percentile, value µs) rows of a `.hgrm` file, the last row (percentile
/// 1) left out: what a percentile plot draws.
pub fn read_hgrm(text: &str) -> Vec<(f64, f64)> {
    text.lines()
        .filter_map(|line| {
            let mut fields = line.split_whitespace();
            let value: f64 = fields.next()?.parse().ok()?;
            let q: f64 = fields.next()?.parse().ok()?;
            (q < 1.0).then_some((q, value))
        })
        .collect()
}

/// Writes `name.hgrm` in `dir` (created if missing); returns its path.
pub fn write_hgrm_file(dir: &Path, name: &str, h: &Histogram) -> io::Result<PathBuf> {
    std::fs::create_dir_all(dir)?;
    let path = dir.join(format!("{name}.hgrm"));
    let mut out = io::BufWriter::new(std::fs::File::create(&path)?);
    write_hgrm(h, &mut out)?;
    out.flush()?;
    Ok(path)
}

/// Writes one `{prefix}{stage}.hgrm` per stage into `dir`; returns the paths.
pub fn export_hgrm_files<S: Stage>(
    set: &StageHistograms<S>,
    dir: &Path,
    prefix: &str,
) -> io::Result<Vec<PathBuf>> {
    S::ALL
        .iter()
        .map(|&stage| write_hgrm_file(dir, &format!("{prefix}{}", stage.key()), set.get(stage)))
        .collect()
}

/// (percentile in [0, 1), value µs) pairs of a histogram recorded in ns,
/// for plotting: the points of its .hgrm export but the final 100 %.
pub fn percentile_curve(h: &Histogram) -> Vec<(f64, f64)> {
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

    /// The .hgrm text of a histogram.
    fn exported(h: &Histogram) -> String {
        let mut out = Vec::new();
        write_hgrm(h, &mut out).unwrap();
        String::from_utf8(out).unwrap()
    }

    #[derive(Debug, Clone, Copy, PartialEq, Eq)]
    enum Two {
        Wakeup,
        Update,
    }

    impl Stage for Two {
        const ALL: &'static [Self] = &[Two::Wakeup, Two::Update];
        fn index(self) -> usize {
            self as usize
        }
        fn key(self) -> &'static str {
            match self {
                Two::Wakeup => "wakeup",
                Two::Update => "update",
            }
        }
    }

    fn filled() -> StageHistograms<Two> {
        let mut s = StageHistograms::new(10_000_000_000).unwrap();
        for i in 1..=1000u64 {
            s.record(Two::Wakeup, i * 1000); // 1..1000 µs
        }
        s
    }

    fn rows(text: &str) -> Vec<Vec<&str>> {
        text.lines()
            .skip(2)
            .filter(|l| !l.starts_with('#'))
            .map(|l| l.split_whitespace().collect())
            .collect()
    }

    #[test]
    fn hgrm_has_the_header_rows_and_footer() {
        let s = filled();
        let text = exported(s.get(Two::Wakeup));
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(
            lines[0].split_whitespace().collect::<Vec<_>>(),
            ["Value", "Percentile", "TotalCount", "1/(1-Percentile)"]
        );
        assert_eq!(lines[1], "");
        let rows = rows(&text);
        // First row: the smallest value at percentile 0.
        assert_eq!(rows[0].len(), 4);
        assert!((rows[0][0].parse::<f64>().unwrap() - 1.0).abs() < 0.01);
        assert_eq!(rows[0][1], "0.000000000000");
        // Last row: percentile 1, the whole count, no 1/(1-p) column.
        let last = rows.last().unwrap();
        assert_eq!(last.len(), 3, "{last:?}");
        assert_eq!(last[1], "1.000000000000");
        assert_eq!(last[2], "1000");
        assert!(text.contains("#[Mean    ="));
        assert!(text.contains("Total count    =         1000]"));
        assert!(text.contains("SubBuckets     =         2048]"));
    }

    #[test]
    fn hgrm_values_percentiles_and_total_count_never_decrease() {
        let s = filled();
        let text = exported(s.get(Two::Wakeup));
        let rows: Vec<(f64, f64, u64)> = rows(&text)
            .iter()
            .map(|f| {
                (
                    f[0].parse().unwrap(),
                    f[1].parse().unwrap(),
                    f[2].parse().unwrap(),
                )
            })
            .collect();
        assert!(rows.len() > 10);
        assert!(
            rows.windows(2)
                .all(|w| w[0].0 <= w[1].0 && w[0].1 <= w[1].1 && w[0].2 <= w[1].2)
        );
    }

    #[test]
    fn a_written_hgrm_reads_back_as_the_same_percentiles() {
        let mut h = new_histogram();
        for v in 1..=10_000u64 {
            h.record(v * 1_000).unwrap();
        }
        let mut text = Vec::new();
        write_hgrm(&h, &mut text).unwrap();
        let back = read_hgrm(&String::from_utf8(text).unwrap());
        let median = back.iter().find(|(q, _)| *q >= 0.5).unwrap().1;
        assert!((median - 5_000.0).abs() < 10.0, "median {median} µs");
        let last_q = back.last().unwrap().0;
        assert!(last_q > 0.999 && last_q < 1.0);
        // The plotted curve ends where the file does.
        let curve = percentile_curve(&h);
        assert!((curve.last().unwrap().1 - back.last().unwrap().1).abs() < 10.0);
    }

    #[test]
    fn an_empty_histogram_still_exports() {
        let s = StageHistograms::<Two>::new(1_000_000).unwrap();
        let text = exported(s.get(Two::Update));
        assert!(text.contains("Total count    =            0]"));
        assert_eq!(Percentiles::of(s.get(Two::Update)), Percentiles::default());
    }

    #[test]
    fn values_above_the_bound_saturate() {
        let mut s = StageHistograms::<Two>::new(1_000_000).unwrap();
        s.record(Two::Update, u64::MAX);
        assert_eq!(s.get(Two::Update).len(), 1);
        let mut d = StageHistograms::<Two>::default();
        d.record(Two::Update, u64::MAX);
        assert_eq!(d.get(Two::Update).len(), 1);
    }

    #[test]
    fn summaries_adding_and_the_table() {
        let mut a = filled();
        let b = filled();
        a.add(&b);
        let (stage, w) = a.summaries()[0];
        assert_eq!(stage, Two::Wakeup);
        assert_eq!(w.count, 2000);
        assert!((w.p50_us - 500.0).abs() < 1.0, "{w:?}");
        assert!((w.max_us - 1000.0).abs() < 1.0);
        let p = Percentiles::of(a.get(Two::Wakeup));
        assert!((p.mean - 500.5).abs() < 1.0, "{p:?}");
        let t = summary_table(&a);
        assert!(t.lines().nth(1).unwrap().starts_with("wakeup"));
        a.reset();
        assert_eq!(a.get(Two::Wakeup).len(), 0);
    }

    #[test]
    fn every_stage_gets_its_own_file() {
        let dir = std::env::temp_dir().join(format!("rt-hgrm-{}", std::process::id()));
        let paths = export_hgrm_files(&filled(), &dir, "svc_").unwrap();
        let names: Vec<String> = paths
            .iter()
            .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
            .collect();
        assert_eq!(names, ["svc_wakeup.hgrm", "svc_update.hgrm"]);
        let _ = std::fs::remove_dir_all(&dir);
    }
}
