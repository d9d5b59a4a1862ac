//! A recorded session as the calibration sees it: read through the one
//! recording reader (the `recording` crate), then checked for what the fit
//! needs beyond it (time strictly increasing, excitation in [0, 1]) and held
//! as one column per signal.

use recording::{Field, Mapping, RecordingError, Row};
use std::fmt;

/// The measured signals, one entry per sample, time strictly increasing.
/// The recording's `activation` is not among them: a device cannot measure
/// it, so the fit rebuilds it from the excitation.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Recording {
    pub t_s: Vec<f64>,
    /// u, the muscle excitation in [0, 1].
    pub excitation: Vec<f64>,
    pub tendon_force_n: Vec<f64>,
    pub mtu_length_m: Vec<f64>,
    /// L̇_MT, lengthening positive.
    pub mtu_velocity_mps: Vec<f64>,
    /// F_ac, held from this sample to the next.
    pub actuator_force_n: Vec<f64>,
    /// What the device link handed the actuator at each sample; empty where
    /// the recording has no `commanded_actuator_force_n`.
    pub commanded_actuator_force_n: Vec<f64>,
}

/// Why a recording cannot be calibrated on; lines are 1-based, the header
/// is line 1.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TraceError {
    #[error(transparent)]
    Read(#[from] RecordingError),
    #[error(
        "line {line}: time {} s does not come after {} s of the line before",
        seconds(*.t_s), seconds(*.previous_s)
    )]
    TimeNotIncreasing {
        line: usize,
        t_s: f64,
        previous_s: f64,
    },
    #[error("line {line}: excitation {value} is outside [0, 1]")]
    ExcitationRange { line: usize, value: f64 },
}

/// A time for a message: plain when of human size, else in exponent form.
fn seconds(t_s: f64) -> String {
    if t_s.abs() < 1e9 {
        format!("{t_s}")
    } else {
        format!("{t_s:e}")
    }
}

/// The columns the fit reads: those of a device recording, except that the
/// excitation is the trace's `excitation` column, the u(t) that drove the
/// plant (a `plant-sim simulate --trace` also holds the EMG envelope
/// `measured_excitation`, which the fit does not take for u).
pub fn mapping() -> Mapping {
    Mapping::device().with(Field::Excitation, &["excitation"])
}

impl Recording {
    /// Reads the text of a recording (see [`mapping`]) and checks it.
    pub fn parse(text: &str) -> Result<Self, TraceError> {
        Self::of_rows(&recording::parse(text, &mapping())?)
    }

    /// The columns of `rows`, time strictly increasing and excitation in [0, 1].
    pub fn of_rows(rows: &[Row]) -> Result<Self, TraceError> {
        let mut recording = Recording::default();
        for row in rows {
            recording.push(row)?;
        }
        Ok(recording)
    }

    fn push(&mut self, row: &Row) -> Result<(), TraceError> {
        let (line, m) = (row.line, &row.measurement);
        if let Some(&previous_s) = self.t_s.last()
            && m.time_s <= previous_s
        {
            return Err(TraceError::TimeNotIncreasing {
                line,
                t_s: m.time_s,
                previous_s,
            });
        }
        if !(0.0..=1.0).contains(&m.excitation) {
            return Err(TraceError::ExcitationRange {
                line,
                value: m.excitation,
            });
        }
        self.t_s.push(m.time_s);
        self.excitation.push(m.excitation);
        self.tendon_force_n.push(m.tendon_force_n);
        self.mtu_length_m.push(m.mtu_length_m);
        self.mtu_velocity_mps.push(m.mtu_velocity_mps);
        self.actuator_force_n.push(m.applied_actuator_force_n);
        if let Some(c) = row.commanded_actuator_force_n {
            self.commanded_actuator_force_n.push(c);
        }
        Ok(())
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.t_s.len()
    }

    pub fn is_empty(&self) -> bool {
        self.t_s.is_empty()
    }

    /// Time from the first sample to the last.
    pub fn duration_s(&self) -> f64 {
        match (self.t_s.first(), self.t_s.last()) {
            (Some(first), Some(last)) => last - first,
            _ => 0.0,
        }
    }

    /// Number of excitation bursts (hops) that begin inside the recording:
    /// rises above a tenth of the peak excitation after being below it.
    pub fn hops(&self) -> usize {
        let peak = self.excitation.iter().copied().fold(0.0, f64::max);
        if peak <= 0.0 {
            return 0;
        }
        let on = 0.1 * peak;
        let mut active = self.excitation.first().is_some_and(|&u| u > on);
        let mut bursts = usize::from(active);
        for &u in &self.excitation {
            if !active && u > on {
                bursts += 1;
            }
            active = u > on;
        }
        bursts
    }
}

impl fmt::Display for Recording {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} samples over {:.3} s, {} hops",
            self.len(),
            self.duration_s(),
            self.hops()
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The header of `plant-sim simulate --trace`.
    const HEADER: &str = "t_s,excitation,activation,tendon_force_n,mtu_length_m,mtu_velocity_mps,actuator_force_n,measured_excitation";

    fn trace(rows: &[&str]) -> String {
        std::iter::once(HEADER)
            .chain(rows.iter().copied())
            .collect::<Vec<_>>()
            .join("\n")
    }

    #[test]
    fn reads_the_trace_format_and_ignores_other_columns() {
        let text = trace(&[
            "0.0,0.0,0.0,1030.05,0.366,0.0,0.0,0.0",
            "0.00025,0.01,0.0,1030.00,0.366,0.0001,5.0,0.5",
        ]);
        let r = Recording::parse(&text).unwrap();
        assert_eq!(r.len(), 2);
        assert_eq!(r.tendon_force_n[1], 1030.0);
        assert_eq!(r.actuator_force_n[1], 5.0);
        // The true drive, not the measured envelope.
        assert_eq!(r.excitation[1], 0.01);
        let reordered = "excitation,t_s,extra,tendon_force_n,mtu_length_m,mtu_velocity_mps,actuator_force_n\n0.5,1.0,x,1,2,3,4\n";
        let r = Recording::parse(reordered).unwrap();
        assert_eq!((r.t_s[0], r.excitation[0]), (1.0, 0.5));
    }

    #[test]
    fn names_the_line_of_what_is_wrong() {
        let cases = [
            (trace(&["0.0,0.0,0.0,1.0,0.3,0.0"]), "line 2: 6 fields"),
            (
                trace(&["0.0,0.0,0.0,abc,0.3,0.0,0.0,0.0"]),
                "line 2: column `tendon_force_n`: `abc`",
            ),
            (
                trace(&[
                    "0.0,0.0,0.0,1,0.3,0.0,0.0,0.0",
                    "0.0,0.0,0.0,NaN,0.3,0.0,0.0,0.0",
                ]),
                "line 3: column `tendon_force_n`: `NaN`",
            ),
            (
                trace(&[
                    "0.1,0.0,0.0,1,0.3,0.0,0.0,0.0",
                    "0.05,0.0,0.0,1,0.3,0.0,0.0,0.0",
                ]),
                "line 3: time 0.05 s",
            ),
            (
                trace(&[
                    "0.1,0.0,0.0,1,0.3,0.0,0.0,0.0",
                    "0.1,0.0,0.0,1,0.3,0.0,0.0,0.0",
                ]),
                "line 3: time 0.1 s does not come after 0.1 s",
            ),
            (trace(&["0.1,1.5,0.0,1,0.3,0.0,0.0,0.0"]), "excitation 1.5"),
            (
                "t_s,excitation\n0,0\n".to_owned(),
                "no column `tendon_force_n`",
            ),
            (String::new(), "empty"),
        ];
        for (text, expected) in cases {
            let e = Recording::parse(&text).unwrap_err().to_string();
            assert!(e.contains(expected), "{e} should contain {expected}");
        }
    }

    #[test]
    fn a_span_beyond_the_bound_is_refused_by_the_reader() {
        let row = |t: &str| format!("{t},0.0,0.0,1,0.3,0.0,0.0,0.0");
        let e = Recording::parse(&trace(&[&row("0"), &row("1"), &row("1e300")]))
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("line 4: column `t_s`: time 1e300 s"), "{e}");
        let r = Recording::parse(&trace(&[&row("0"), &row("14400")])).unwrap();
        assert_eq!(r.duration_s(), recording::MAX_SPAN_S);
    }

    #[test]
    fn counts_excitation_bursts() {
        let excitation: Vec<f64> = (0..1000)
            .map(|i| {
                (2.0 * std::f64::consts::PI * i as f64 / 400.0)
                    .sin()
                    .max(0.0)
            })
            .collect();
        let r = Recording {
            t_s: (0..1000).map(f64::from).collect(),
            excitation,
            ..Recording::default()
        };
        assert_eq!(r.hops(), 3);
    }
}
