//! Options every command shares: which parameters, and what of the plant differs from them.

use super::CliError;
use crate::simulate::Timing;
use clap::Args;
use control::ControlLimits;
use model::{Model, Params};
use std::path::PathBuf;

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
    pub fn load(&self) -> Result<Plant, CliError> {
        let (params, limits) = match &self.params {
            Some(path) => {
                let text = std::fs::read_to_string(path).map_err(CliError::io(path))?;
                let shown = path.display().to_string();
                let params = Params::from_toml_str(&text, &shown)?;
                let limits = ControlLimits::from_toml_str(&text, &shown, &params)?;
                (params, limits)
            }
            None => (Params::default(), ControlLimits::default()),
        };
        // Overrides go through the parameter validation so that an option is
        // held to exactly the rules of the file key it replaces.
        let mut plant = params.clone();
        if let Some(mass_kg) = self.mass {
            plant.body.mass_kg = mass_kg;
            plant.validate().map_err(|source| CliError::Override {
                option: "--mass",
                source,
            })?;
        }
        if let Some(dt_s) = self.dt {
            plant.integration.dt_s = dt_s;
            plant.validate().map_err(|source| CliError::Override {
                option: "--dt",
                source,
            })?;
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
