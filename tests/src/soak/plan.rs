//! The seeded schedule of the soak: which fault comes when.

/// SplitMix64: a seed gives the same run of faults every time; statistical
/// quality beyond that does not matter here.
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Self(seed)
    }

    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [lo, hi).
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    pub fn below(&mut self, n: usize) -> usize {
        (self.next_u64() % n as u64) as usize
    }
}

/// A fault the soak injects into a process.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ProcessFault {
    KillTendond,
    KillPlant,
    StallTendond,
    StallPlant,
}

impl ProcessFault {
    pub const ALL: [ProcessFault; 4] = [
        ProcessFault::KillTendond,
        ProcessFault::KillPlant,
        ProcessFault::StallTendond,
        ProcessFault::StallPlant,
    ];

    /// The key in `faults_injected`.
    pub fn name(self) -> &'static str {
        match self {
            ProcessFault::KillTendond => "kill_tendond",
            ProcessFault::KillPlant => "kill_plant",
            ProcessFault::StallTendond => "stall_tendond",
            ProcessFault::StallPlant => "stall_plant",
        }
    }
}

/// Kinds of bad sample `plant-sim run --faults` publishes.
pub const SAMPLE_FAULTS: [&str; 5] = ["nan", "inf", "out-of-range", "sequence-jump", "stale"];

/// `KIND@SEQ,...` for one plant run of `duration_s` at `sample_hz`: `n`
/// bad samples at random sequence numbers after the first second.
pub fn sample_faults(
    rng: &mut Rng,
    duration_s: f64,
    sample_hz: f64,
    n: usize,
) -> Vec<(String, u64)> {
    let first = sample_hz as u64;
    let last = ((duration_s - 0.5) * sample_hz).max(first as f64 + 1.0) as u64;
    (0..n)
        .map(|_| {
            let kind = SAMPLE_FAULTS[rng.below(SAMPLE_FAULTS.len())];
            let seq = first + rng.next_u64() % (last - first);
            (kind.to_owned(), seq)
        })
        .collect()
}
