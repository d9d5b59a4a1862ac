//! The actuator of a calibrated parameter file: `calibrate --out` writes
//! `[controller.actuator]` into the parameter file it makes, and tendond
//! plans with it when `service.model_params` names that file and its own
//! configuration sets no `[controller.actuator]` (its own table wins).

use super::{ConfigError, TendondConfig};
use model::ActuatorParams;
use serde::Deserialize;
use std::path::Path;

/// The tables of a parameter file this reads; the others are ignored.
#[derive(Deserialize)]
struct Calibrated {
    controller: Option<CalibratedController>,
}

#[derive(Deserialize)]
struct CalibratedController {
    actuator: Option<ActuatorParams>,
}

impl TendondConfig {
    /// Takes the actuator of the parameter file `service.model_params`
    /// names (relative to `base`) unless `text`, this configuration's own
    /// file, has `[controller.actuator]`. Returns the file it was taken
    /// from; the controller's rules check it when the controller is built.
    pub fn adopt_calibrated_actuator(
        &mut self,
        base: Option<&Path>,
        text: &str,
    ) -> Result<Option<String>, ConfigError> {
        let Some(path) = self.model_params_path(base) else {
            return Ok(None);
        };
        if sets_actuator(text) {
            return Ok(None);
        }
        let shown = path.display().to_string();
        let params_text = std::fs::read_to_string(&path).map_err(|source| ConfigError::Read {
            file: shown.clone(),
            source,
        })?;
        let file: Calibrated =
            model::params::parse_placed(&params_text, &shown).map_err(|e| ConfigError::Model {
                file: shown.clone(),
                message: e.to_string(),
            })?;
        match file.controller.and_then(|c| c.actuator) {
            Some(actuator) => {
                self.controller.actuator = actuator;
                // Its rules are checked here, so that a broken value is
                // placed in the file it came from.
                if let Err(control::ConfigError::Invalid { key, value, rule }) =
                    self.controller.validate()
                    && key.starts_with("actuator.")
                {
                    let key = format!("controller.{key}");
                    return Err(ConfigError::Invalid {
                        file: shown,
                        line: model::params::key_line(&params_text, &key),
                        key,
                        value: value.to_string(),
                        rule: rule.to_owned(),
                    });
                }
                Ok(Some(shown))
            }
            None => Ok(None),
        }
    }
}

/// Whether a configuration's text has a `[controller.actuator]` table (or
/// `controller.actuator` keys); text that does not parse has none, and
/// its own parse reports it.
fn sets_actuator(text: &str) -> bool {
    toml::from_str::<toml::Table>(text)
        .ok()
        .and_then(|t| t.get("controller")?.get("actuator").cloned())
        .is_some()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn written(dir: &Path, name: &str, text: &str) -> std::path::PathBuf {
        let path = dir.join(name);
        std::fs::write(&path, text).unwrap();
        path
    }

    #[test]
    fn the_calibrated_actuator_is_taken_unless_the_configuration_sets_one() {
        let dir = std::env::temp_dir().join(format!("tendond-calibrated-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let params = "[body]\nmass = 35.0\n\n[controller.actuator]\ntau_ms = 20.0\ndelay_ms = 5.0\nrate_n_per_s = 10000.0\n";
        written(&dir, "calibrated.toml", params);
        let own = "[service]\nmodel_params = \"calibrated.toml\"\n";
        let config_path = written(&dir, "tendond.toml", own);
        let mut cfg = TendondConfig::from_toml_str(own, "tendond.toml").unwrap();
        let from = cfg
            .adopt_calibrated_actuator(Some(&config_path), own)
            .unwrap();
        assert!(from.unwrap().ends_with("calibrated.toml"));
        assert_eq!(
            cfg.controller.actuator,
            ActuatorParams {
                tau_ms: 20.0,
                delay_ms: 5.0,
                rate_n_per_s: Some(10_000.0)
            }
        );

        let own =
            "[service]\nmodel_params = \"calibrated.toml\"\n[controller.actuator]\ntau_ms = 0.0\n";
        let mut cfg = TendondConfig::from_toml_str(own, "tendond.toml").unwrap();
        assert_eq!(
            cfg.adopt_calibrated_actuator(Some(&config_path), own)
                .unwrap(),
            None
        );
        assert_eq!(cfg.controller.actuator, ActuatorParams::IDEAL);

        written(
            &dir,
            "calibrated.toml",
            "[controller.actuator]\ndelay_ms = 12.0\n",
        );
        let own = "[service]\nmodel_params = \"calibrated.toml\"\n";
        let mut cfg = TendondConfig::from_toml_str(own, "tendond.toml").unwrap();
        let e = cfg
            .adopt_calibrated_actuator(Some(&config_path), own)
            .unwrap_err();
        assert!(
            e.to_string()
                .contains("calibrated.toml:2: `controller.actuator.delay_ms`"),
            "{e}"
        );

        written(
            &dir,
            "calibrated.toml",
            "[controller.actuator]\ntau = 20.0\n",
        );
        let mut cfg = TendondConfig::from_toml_str(own, "tendond.toml").unwrap();
        let e = cfg
            .adopt_calibrated_actuator(Some(&config_path), own)
            .unwrap_err();
        assert!(e.to_string().contains("calibrated.toml"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
