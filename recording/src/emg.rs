//! A raw EMG channel of a recording made into the measured excitation
//! (`--emg-column NAME --mvc-mv V`), with the device library's envelope
//! chain (`device::emg::Envelope`, DEVICE.md: high-pass 20 Hz order 4,
//! rectification, low-pass 6 Hz order 2, divided by the MVC): the very
//! code a driver runs, at the channel's own rate, from a zero state.

use emg_envelope::{Envelope, EnvelopeSettings};

use crate::series::Series;

/// The column holding the excitation the chain makes.
pub const ENVELOPE_COLUMN: &str = "measured_excitation";
/// How far a step of the channel's time may stray from its mean period and
/// the channel still count as sampled at one rate (timestamps rounded in a
/// text file stray this much; a channel with dropped samples strays more).
const RATE_TOLERANCE: f64 = 0.01;

/// `--emg-column NAME --mvc-mv V`: the raw EMG channel and the envelope of
/// a maximal voluntary contraction [mV] that normalises it.
#[derive(Debug, Clone, PartialEq)]
pub struct EmgColumn {
    pub name: String,
    pub mvc_mv: f64,
}

impl EmgColumn {
    /// The options as given on a command line: both or neither.
    pub fn from_options(name: Option<&str>, mvc_mv: Option<f64>) -> Result<Option<Self>, String> {
        match (name, mvc_mv) {
            (None, None) => Ok(None),
            (Some(name), Some(mvc_mv)) if mvc_mv.is_finite() && mvc_mv > 0.0 => Ok(Some(Self {
                name: name.to_owned(),
                mvc_mv,
            })),
            (Some(_), Some(mvc_mv)) => {
                Err(format!("--mvc-mv {mvc_mv}: must be finite and > 0 (mV)"))
            }
            (Some(_), None) => {
                Err("--emg-column needs --mvc-mv V, the subject's MVC envelope in mV".to_owned())
            }
            (None, Some(_)) => {
                Err("--mvc-mv needs --emg-column NAME, the raw EMG channel".to_owned())
            }
        }
    }
}

/// Millivolts per unit of a channel in `unit`; an empty unit (a text
/// file's column) is taken as mV.
pub fn millivolts_per(unit: &str) -> Option<f64> {
    match unit.trim() {
        "" | "mV" => Some(1.0),
        "V" => Some(1e3),
        "uV" | "µV" | "μV" => Some(1e-3),
        _ => None,
    }
}

/// The excitation of the raw channel `raw` (in `unit`) over `time`: a
/// table of `time` and [`ENVELOPE_COLUMN`].
pub fn envelope_of(
    time: &[f64],
    raw: &[f64],
    unit: &str,
    emg: &EmgColumn,
) -> Result<Series, String> {
    let name = &emg.name;
    let per_unit = millivolts_per(unit)
        .ok_or_else(|| format!("EMG channel `{name}` is in `{unit}`: expected V, mV or µV"))?;
    let rate_hz = uniform_rate_hz(time).ok_or_else(|| {
        format!(
            "EMG channel `{name}` is not sampled at one rate (every step within {}% of the mean)",
            RATE_TOLERANCE * 100.0
        )
    })?;
    let settings = EnvelopeSettings {
        mvc_mv: emg.mvc_mv,
        ..EnvelopeSettings::default()
    };
    let mut envelope = Envelope::new(rate_hz, settings)
        .map_err(|e| format!("EMG channel `{name}` at {rate_hz} Hz: {e}"))?;
    let mut series = Series::new(vec!["time".to_owned(), ENVELOPE_COLUMN.to_owned()], 0);
    for (j, (&t, &v)) in time.iter().zip(raw).enumerate() {
        let excitation = envelope
            .try_push(v * per_unit)
            .map_err(|e| format!("EMG channel `{name}`, sample {}: {e}", j + 1))?;
        series
            .push(j + 1, &[t, excitation])
            .map_err(|e| e.to_string())?;
    }
    Ok(series)
}

/// The rate of `time` if every step is within [`RATE_TOLERANCE`] of the
/// mean period.
fn uniform_rate_hz(time: &[f64]) -> Option<f64> {
    let (&first, &last) = (time.first()?, time.last()?);
    let period = (last - first) / (time.len().checked_sub(1)? as f64);
    if !(period.is_finite() && period > 0.0) {
        return None;
    }
    time.windows(2)
        .all(|p| ((p[1] - p[0]) - period).abs() <= RATE_TOLERANCE * period)
        .then_some(1.0 / period)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_reader_runs_the_device_chain_in_millivolts() {
        let time: Vec<f64> = (0..4000).map(|j| j as f64 / 2000.0).collect();
        let raw_mv: Vec<f64> = (0..4000)
            .map(|j| ((j * 7919) % 13) as f64 / 6.0 - 1.0)
            .collect();
        let emg = EmgColumn {
            name: "EMG".to_owned(),
            mvc_mv: 0.5,
        };
        let mut chain = Envelope::new(
            2000.0,
            EnvelopeSettings {
                mvc_mv: 0.5,
                ..EnvelopeSettings::default()
            },
        )
        .unwrap();
        let want: Vec<f64> = raw_mv.iter().map(|&v| chain.push(v)).collect();
        let in_mv = envelope_of(&time, &raw_mv, "mV", &emg).unwrap();
        assert_eq!(in_mv.column(ENVELOPE_COLUMN).unwrap(), want.as_slice());
        let raw_v: Vec<f64> = raw_mv.iter().map(|v| v / 1e3).collect();
        let in_v = envelope_of(&time, &raw_v, "V", &emg).unwrap();
        let worst = in_v
            .column(ENVELOPE_COLUMN)
            .unwrap()
            .iter()
            .zip(&want)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(worst < 1e-12, "{worst}");
    }

    #[test]
    fn a_channel_the_chain_cannot_read_is_refused_with_its_reason() {
        let emg = EmgColumn {
            name: "EMG".to_owned(),
            mvc_mv: 0.8,
        };
        let time: Vec<f64> = (0..100).map(|j| j as f64 / 2000.0).collect();
        let raw = vec![0.1; 100];
        let e = envelope_of(&time, &raw, "N", &emg).unwrap_err();
        assert!(e.contains("is in `N`"), "{e}");
        let mut gappy = time.clone();
        gappy[50..].iter_mut().for_each(|t| *t += 0.01);
        let e = envelope_of(&gappy, &raw, "V", &emg).unwrap_err();
        assert!(e.contains("not sampled at one rate"), "{e}");
        let slow: Vec<f64> = (0..100).map(|j| j as f64 / 30.0).collect();
        let e = envelope_of(&slow, &raw, "V", &emg).unwrap_err();
        assert!(e.contains("at 30"), "{e}");
        let mut bad = raw.clone();
        bad[7] = f64::INFINITY;
        let e = envelope_of(&time, &bad, "mV", &emg).unwrap_err();
        assert!(e.contains("sample 8"), "{e}");
        assert!(EmgColumn::from_options(Some("EMG"), None).is_err());
        assert!(EmgColumn::from_options(None, Some(0.8)).is_err());
        assert!(EmgColumn::from_options(Some("EMG"), Some(-1.0)).is_err());
        assert_eq!(EmgColumn::from_options(None, None), Ok(None));
    }
}
