//! Options every command shares: which parameters, and what of the plant differs from them.

pub use super::device::DeviceArgs;
use crate::emg::{EmgError, EmgSettings};
use crate::simulate::{ConditionError, Timing};
use clap::Args;
use control::ControlLimits;
use model::{ActuatorError, ActuatorParams, ActuatorPreset, Model, Params};
use std::path::PathBuf;

/// Why the plant of `PlantArgs` cannot be built; all are the caller's to fix.
#[derive(Debug, thiserror::Error)]
pub enum PlantError {
    #[error(transparent)]
    Params(#[from] model::ParamError),
    #[error("{option}: {source}")]
    Override {
        option: &'static str,
        source: model::ParamError,
    },
    #[error(transparent)]
    Condition(#[from] ConditionError),
    #[error("--actuator-{}: {source}", source.key.replace('_', "-"))]
    Actuator { source: ActuatorError },
    #[error("--emg-*: {0}")]
    Emg(#[from] EmgError),
    #[error("--slew-limit-n-per-s = {0}: must be a rate > 0 N/s, or off")]
    SlewLimit(String),
    #[error("{path}: {source}")]
    Io {
        path: String,
        source: std::io::Error,
    },
}

#[derive(Debug, Clone, Args)]
pub struct PlantArgs {
    /// Parameter file (TOML, the shape of deploy/params.toml); it overrides the built-in defaults, which equal the reference set.
    #[arg(long, value_name = "FILE")]
    pub params: Option<PathBuf>,
    /// Body mass of the simulated person [kg] (the plant only; defaults to body.mass).
    #[arg(long, value_name = "KG", allow_negative_numbers = true)]
    pub mass: Option<f64>,
    /// RK4 step [s]; must divide the 10 ms command period (defaults to integration.dt).
    #[arg(long, value_name = "S", allow_negative_numbers = true)]
    pub dt: Option<f64>,
    /// The device: its actuator and its EMG channel.
    #[command(flatten)]
    pub device: DeviceArgs,
}

/// The parameters as configured, and the plant built from them with the overrides.
#[derive(Debug, Clone)]
pub struct Plant {
    pub params: Params,
    /// The `[control]` table of the same file.
    pub limits: ControlLimits,
    pub model: Model,
    pub timing: Timing,
    /// The device's actuator: the preset with the options over it.
    pub actuator: ActuatorParams,
    pub actuator_preset: ActuatorPreset,
    /// The device's EMG channel.
    pub emg: EmgSettings,
    /// The device link's slew limit [N/s] (`f64::INFINITY`: off).
    pub slew_limit_n_per_s: f64,
}

/// The actuator as a report shows it: the preset named and the τ, d and R
/// in force (`rate_n_per_s` null where the rate is unlimited).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ActuatorReport {
    pub preset: ActuatorPreset,
    pub tau_ms: f64,
    pub delay_ms: f64,
    pub rate_n_per_s: Option<f64>,
}

impl Plant {
    pub fn actuator_report(&self) -> ActuatorReport {
        ActuatorReport {
            preset: self.actuator_preset,
            tau_ms: self.actuator.tau_ms,
            delay_ms: self.actuator.delay_ms,
            rate_n_per_s: self.actuator.rate_n_per_s,
        }
    }
}

impl PlantArgs {
    pub fn load(&self) -> Result<Plant, PlantError> {
        let (params, limits) = match &self.params {
            Some(path) => {
                let text = std::fs::read_to_string(path).map_err(|source| PlantError::Io {
                    path: path.display().to_string(),
                    source,
                })?;
                let shown = path.display().to_string();
                let params = Params::from_toml_str(&text, &shown)?;
                let limits = ControlLimits::from_toml_str(&text, &shown, &params)?;
                (params, limits)
            }
            None => (Params::default(), ControlLimits::default()),
        };
        let overridden = |plant: &Params, option, change: &dyn Fn(&mut Params)| {
            plant
                .overridden(change)
                .map_err(|source| PlantError::Override { option, source })
        };
        let mut plant = params.clone();
        if let Some(mass_kg) = self.mass {
            plant = overridden(&plant, "--mass", &|p| p.body.mass_kg = mass_kg)?;
        }
        if let Some(dt_s) = self.dt {
            plant = overridden(&plant, "--dt", &|p| p.integration.dt_s = dt_s)?;
        }
        let model = Model::new(&plant);
        let timing = Timing {
            dt_s: model.dt_s(),
            zoh_s: limits.zoh_s,
        };
        timing.steps_per_zoh()?;
        let actuator = self.device.actuator()?;
        let emg = self.device.emg()?;
        let slew_limit_n_per_s = self.device.slew_limit_n_per_s()?;
        Ok(Plant {
            params,
            limits,
            model,
            timing,
            actuator,
            actuator_preset: self.device.actuator,
            emg,
            slew_limit_n_per_s,
        })
    }
}
