//! The device's options every plant command shares (DEVICE.md): its
//! actuator and its EMG channel. tendon-demo passes them on to
//! `plant-sim run` as they were given.

use super::plant::PlantError;
use crate::emg::{EmgSettings, EmgSource};
use clap::Args;
use model::{ActuatorParams, ActuatorPreset, RawEmgConfig};

#[derive(Debug, Clone, Args)]
pub struct DeviceArgs {
    /// The device's actuator (DEVICE.md): ideal applies every command at
    /// once (MODEL.md); bowden is τ 20 ms, d 5 ms, 10 kN/s; slow is τ 30 ms,
    /// d 8 ms, 6 kN/s.
    #[arg(long, value_name = "PRESET", default_value = "ideal")]
    pub actuator: ActuatorPreset,
    /// τ, the actuator's force-tracking time constant [ms], over the preset.
    #[arg(long, value_name = "MS", allow_negative_numbers = true)]
    pub actuator_tau_ms: Option<f64>,
    /// d, the actuator's transport delay [ms], over the preset.
    #[arg(long, value_name = "MS", allow_negative_numbers = true)]
    pub actuator_delay_ms: Option<f64>,
    /// R, the actuator's largest rate of change of force [N/s], over the preset.
    #[arg(long, value_name = "N_PER_S", allow_negative_numbers = true)]
    pub actuator_rate_n_per_s: Option<f64>,
    /// Where the sample's excitation comes from (DEVICE.md): envelope is
    /// PERSON.md's m(t); raw is 2 kHz raw EMG made into the excitation by
    /// the device library's chain (20 Hz high-pass, rectify, 6 Hz low-pass,
    /// ÷ MVC), lagging the muscle by some 30–50 ms.
    #[arg(long, value_enum, value_name = "SOURCE", default_value = "envelope")]
    pub emg_source: EmgSource,
    /// The raw EMG's scale at full excitation [mV] (raw mode; default 1).
    #[arg(long, value_name = "MV", allow_negative_numbers = true)]
    pub emg_gain_mv: Option<f64>,
    /// The amplifier's own noise [mV] (raw mode; default 0.01).
    #[arg(long, value_name = "MV", allow_negative_numbers = true)]
    pub emg_floor_mv: Option<f64>,
    /// The envelope of a maximal voluntary contraction the chain divides by
    /// [mV] (raw mode; default gain · √(2/π), a calibrated MVC).
    #[arg(long, value_name = "MV", allow_negative_numbers = true)]
    pub emg_mvc_mv: Option<f64>,
    /// The device link's slew limit [N/s]: how fast the force it hands the
    /// actuator may grow away from zero (a fall is never limited), or off.
    /// Default: the device library's, 50000.
    #[arg(long, value_name = "N_PER_S|off", allow_negative_numbers = true)]
    pub slew_limit_n_per_s: Option<String>,
}

impl DeviceArgs {
    /// The EMG channel, checked as the device would build it.
    pub fn emg(&self) -> Result<EmgSettings, PlantError> {
        let defaults = RawEmgConfig::default();
        let amplifier = RawEmgConfig {
            gain_mv: self.emg_gain_mv.unwrap_or(defaults.gain_mv),
            floor_mv: self.emg_floor_mv.unwrap_or(defaults.floor_mv),
        };
        let settings = EmgSettings::with_amplifier(self.emg_source, amplifier, self.emg_mvc_mv);
        settings.check()?;
        Ok(settings)
    }

    /// The slew limit in force [N/s]: the device library's default, the
    /// option's rate, or `f64::INFINITY` for `off`.
    pub fn slew_limit_n_per_s(&self) -> Result<f64, PlantError> {
        let Some(text) = self.slew_limit_n_per_s.as_deref() else {
            return Ok(device::DEFAULT_SLEW_LIMIT_N_PER_S);
        };
        if text.trim().eq_ignore_ascii_case("off") {
            return Ok(f64::INFINITY);
        }
        text.trim()
            .parse::<f64>()
            .ok()
            .filter(|r| r.is_finite() && *r > 0.0)
            .ok_or_else(|| PlantError::SlewLimit(text.to_owned()))
    }

    /// The preset with the options that override its τ, d and R.
    pub fn actuator(&self) -> Result<ActuatorParams, PlantError> {
        let preset = self.actuator.params();
        let params = ActuatorParams {
            tau_ms: self.actuator_tau_ms.unwrap_or(preset.tau_ms),
            delay_ms: self.actuator_delay_ms.unwrap_or(preset.delay_ms),
            rate_n_per_s: self.actuator_rate_n_per_s.or(preset.rate_n_per_s),
        };
        params
            .validate()
            .map_err(|source| PlantError::Actuator { source })?;
        Ok(params)
    }

    /// The same options as command-line arguments (for a `plant-sim run`
    /// started by another program); the defaults are left out.
    pub fn to_args(&self) -> Vec<String> {
        let mut out = vec!["--actuator".to_owned(), self.actuator.as_str().to_owned()];
        let source = match self.emg_source {
            EmgSource::Envelope => "envelope",
            EmgSource::Raw => "raw",
        };
        out.extend(["--emg-source".to_owned(), source.to_owned()]);
        let options = [
            ("actuator-tau-ms", self.actuator_tau_ms),
            ("actuator-delay-ms", self.actuator_delay_ms),
            ("actuator-rate-n-per-s", self.actuator_rate_n_per_s),
            ("emg-gain-mv", self.emg_gain_mv),
            ("emg-floor-mv", self.emg_floor_mv),
            ("emg-mvc-mv", self.emg_mvc_mv),
        ];
        for (flag, value) in options {
            if let Some(v) = value {
                out.extend([format!("--{flag}"), v.to_string()]);
            }
        }
        if let Some(slew) = &self.slew_limit_n_per_s {
            out.extend(["--slew-limit-n-per-s".to_owned(), slew.clone()]);
        }
        out
    }
}
