//! Faults the plant can inject into what it publishes, for the tests of the
//! controller's input validation, and a stall of the plant itself.
//!
//! A fault corrupts only the published message of one sample; the simulated
//! person is untouched. The plan is parsed once and walked with a cursor, so
//! the per-sample check allocates nothing.

use protocol::SensorSample;
use std::fmt;
use std::str::FromStr;

/// What is wrong with one published sample.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum FaultKind {
    /// The tendon force is NaN.
    Nan,
    /// The tendon force is +∞.
    Inf,
    /// The tendon force is far outside what a tendon can carry (1 MN).
    OutOfRange,
    /// The sequence number goes back by 100 (to 1 at least).
    SequenceJump,
    /// The publish stamp is 50 ms old, on CLOCK_MONOTONIC's timeline.
    Stale,
}

impl FaultKind {
    pub const ALL: [FaultKind; 5] = [
        FaultKind::Nan,
        FaultKind::Inf,
        FaultKind::OutOfRange,
        FaultKind::SequenceJump,
        FaultKind::Stale,
    ];

    pub fn as_str(&self) -> &'static str {
        match self {
            FaultKind::Nan => "nan",
            FaultKind::Inf => "inf",
            FaultKind::OutOfRange => "out-of-range",
            FaultKind::SequenceJump => "sequence-jump",
            FaultKind::Stale => "stale",
        }
    }

    /// Corrupts a sample that is about to be published.
    pub fn apply(&self, s: &mut SensorSample) {
        match self {
            FaultKind::Nan => s.tendon_force_n = f64::NAN,
            FaultKind::Inf => s.tendon_force_n = f64::INFINITY,
            FaultKind::OutOfRange => s.tendon_force_n = 1.0e6,
            FaultKind::SequenceJump => s.sequence = s.sequence.saturating_sub(100).max(1),
            // Old on the wall clock, and saying it is paced by it (a sample
            // on the device's own timeline is never stale).
            FaultKind::Stale => {
                s.publish_mono_ns = s.publish_mono_ns.saturating_sub(50_000_000);
                s.timeline = protocol::timeline::MONOTONIC;
            }
        }
    }
}

impl fmt::Display for FaultKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// Why a fault specification was refused.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum FaultParseError {
    #[error("`{0}`: expected KIND@SEQ, e.g. nan@120")]
    Shape(String),
    #[error("`{0}`: unknown fault kind (use nan, inf, out-of-range, sequence-jump or stale)")]
    Kind(String),
    #[error("`{0}`: the sequence number must be an integer >= 1")]
    Sequence(String),
}

impl FromStr for FaultKind {
    type Err = FaultParseError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        FaultKind::ALL
            .into_iter()
            .find(|k| k.as_str() == s.trim())
            .ok_or_else(|| FaultParseError::Kind(s.to_owned()))
    }
}

/// One fault: corrupt the sample with sequence number `sequence`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Fault {
    pub kind: FaultKind,
    pub sequence: u64,
}

impl FromStr for Fault {
    type Err = FaultParseError;
    /// `KIND@SEQ`.
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let (kind, seq) = s
            .split_once('@')
            .ok_or_else(|| FaultParseError::Shape(s.to_owned()))?;
        let sequence = seq
            .trim()
            .parse::<u64>()
            .ok()
            .filter(|n| *n >= 1)
            .ok_or_else(|| FaultParseError::Sequence(s.to_owned()))?;
        Ok(Fault {
            kind: kind
                .parse()
                .map_err(|_| FaultParseError::Kind(s.to_owned()))?,
            sequence,
        })
    }
}

/// Parses a comma-separated `KIND@SEQ,KIND@SEQ` list.
pub fn parse_list(s: &str) -> Result<Vec<Fault>, FaultParseError> {
    s.split(',')
        .filter(|part| !part.trim().is_empty())
        .map(str::parse)
        .collect()
}

/// The faults of a run, in sequence order, walked once.
#[derive(Debug, Clone, Default)]
pub struct FaultPlan {
    faults: Vec<Fault>,
    next: usize,
    injected: u64,
}

impl FaultPlan {
    /// One fault per sequence number (the first given wins).
    pub fn new(mut faults: Vec<Fault>) -> Self {
        faults.sort_by_key(|f| f.sequence);
        faults.dedup_by_key(|f| f.sequence);
        Self {
            faults,
            next: 0,
            injected: 0,
        }
    }

    pub fn faults(&self) -> &[Fault] {
        &self.faults
    }

    /// Faults applied so far.
    pub fn injected(&self) -> u64 {
        self.injected
    }

    /// The fault planned for `sequence`, if any (sequences must come in order).
    #[inline]
    pub fn take(&mut self, sequence: u64) -> Option<FaultKind> {
        while let Some(f) = self.faults.get(self.next) {
            if f.sequence > sequence {
                return None;
            }
            self.next += 1;
            if f.sequence == sequence {
                self.injected += 1;
                return Some(f.kind);
            }
        }
        None
    }
}

/// The plant thread freezes: nothing is published, integrated or received for
/// `duration_ns` from the first sample at or after `at_s` of plant time; then
/// realtime pacing catches up with its absolute deadlines.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Stall {
    pub at_s: f64,
    pub duration_ms: u64,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_kinds_and_lists() {
        assert_eq!(
            "nan@120".parse::<Fault>().unwrap(),
            Fault {
                kind: FaultKind::Nan,
                sequence: 120
            }
        );
        let list = parse_list("inf@3, out-of-range@7,sequence-jump@9,stale@11").unwrap();
        let kinds: Vec<_> = list.iter().map(|f| f.kind).collect();
        assert_eq!(
            kinds,
            [
                FaultKind::Inf,
                FaultKind::OutOfRange,
                FaultKind::SequenceJump,
                FaultKind::Stale
            ]
        );
        let refusal = |text: &str| match text.parse::<Fault>() {
            Err(FaultParseError::Shape(_)) => "shape",
            Err(FaultParseError::Kind(_)) => "kind",
            Err(FaultParseError::Sequence(_)) => "sequence",
            Ok(_) => "accepted",
        };
        assert_eq!(
            ["nan", "boom@3", "nan@0", "nan@x"].map(refusal),
            ["shape", "kind", "sequence", "sequence"]
        );
    }

    #[test]
    fn the_plan_fires_each_fault_once_in_order() {
        let mut plan = FaultPlan::new(parse_list("inf@5,nan@2,stale@5").unwrap());
        let fired: Vec<_> = (1..10)
            .filter_map(|s| plan.take(s).map(|k| (s, k)))
            .collect();
        assert_eq!(fired, [(2, FaultKind::Nan), (5, FaultKind::Inf)]);
        assert_eq!(plan.injected(), 2);
    }

    #[test]
    fn faults_corrupt_what_they_say() {
        let base = SensorSample {
            sequence: 500,
            publish_mono_ns: 1_000_000_000,
            tendon_force_n: 1000.0,
            ..SensorSample::default()
        };
        let corrupt = |k: FaultKind| {
            let mut s = base;
            k.apply(&mut s);
            s
        };
        assert!(corrupt(FaultKind::Nan).tendon_force_n.is_nan());
        assert_eq!(corrupt(FaultKind::Inf).tendon_force_n, f64::INFINITY);
        assert!(corrupt(FaultKind::OutOfRange).tendon_force_n > 50_000.0);
        assert_eq!(corrupt(FaultKind::SequenceJump).sequence, 400);
        assert_eq!(corrupt(FaultKind::Stale).publish_mono_ns, 950_000_000);
    }
}
