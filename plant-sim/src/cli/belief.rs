//! What the controller of `simulate` believes of the device's actuator
//! (`[controller.actuator]`), so that belief and plant can differ.

use clap::Args;
use model::{ActuatorParams, ActuatorPreset};

#[derive(Debug, Clone, Args)]
pub struct ControllerActuatorArgs {
    /// The actuator the controller plans with: a preset of --actuator's
    /// (ideal, bowden, slow). Defaults to the device's own actuator, the
    /// options over it included: an informed controller. `ideal` is one
    /// that believes every command applied at once.
    #[arg(long, value_name = "PRESET")]
    pub controller_actuator: Option<ActuatorPreset>,
    /// τ the controller believes [ms], over its preset.
    #[arg(long, value_name = "MS", allow_negative_numbers = true)]
    pub controller_actuator_tau_ms: Option<f64>,
    /// d the controller believes [ms], over its preset; shorter than the
    /// 10 ms command period.
    #[arg(long, value_name = "MS", allow_negative_numbers = true)]
    pub controller_actuator_delay_ms: Option<f64>,
    /// R the controller believes [N/s], over its preset.
    #[arg(long, value_name = "N_PER_S", allow_negative_numbers = true)]
    pub controller_actuator_rate_n_per_s: Option<f64>,
}

impl ControllerActuatorArgs {
    /// The belief: the preset (else `device`) with the options over it.
    /// The controller's configuration checks it.
    pub fn params(&self, device: &ActuatorParams) -> ActuatorParams {
        let base = self.controller_actuator.map_or(*device, |p| p.params());
        ActuatorParams {
            tau_ms: self.controller_actuator_tau_ms.unwrap_or(base.tau_ms),
            delay_ms: self.controller_actuator_delay_ms.unwrap_or(base.delay_ms),
            rate_n_per_s: self.controller_actuator_rate_n_per_s.or(base.rate_n_per_s),
        }
    }
}
