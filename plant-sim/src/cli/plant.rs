//! Options every command shares: which parameters, and what of the plant differs from them.

use crate::simulate::{ConditionError, Timing};
use clap::Args;
use control::ControlLimits;
use model::{Model, Params};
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
}

/// The parameters as configured, and the plant built from them with the overrides.
#[derive(Debug, Clone)]
pub struct Plant {
    pub params: Params,
    /// The `[control]` table of the same file.
    pub limits: ControlLimits,
    pub model: Model,
    pub timing: Timing,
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
        Ok(Plant {
            params,
            limits,
            model,
            timing,
        })
    }
}
