//! The controller's bounds and the PD baseline gains: the `[control]` table
//! of the parameter file, and `[controller.limits]` of tendond's file.

use model::Params;
use model::params::{ParamError, check_placed, parse_placed};
use model::rules::{Rule, broken, relation, within};
use serde::{Deserialize, Serialize};

/// The controller's bounds and the PD baseline gains of the protocol.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ControlLimits {
    /// F_th, the tendon force bound.
    #[serde(rename = "threshold")]
    pub threshold_n: f64,
    /// Controller update and hold period.
    #[serde(rename = "zoh")]
    pub zoh_s: f64,
    #[serde(rename = "horizon_max")]
    pub horizon_max_s: f64,
    #[serde(rename = "horizon_min")]
    pub horizon_min_s: f64,
    #[serde(rename = "actuator_min")]
    pub actuator_min_n: f64,
    /// Along the Achilles line of action.
    #[serde(rename = "actuator_max")]
    pub actuator_max_n: f64,
    pub pd_kp: f64,
    pub pd_kd: f64,
}

impl Default for ControlLimits {
    fn default() -> Self {
        Self {
            threshold_n: 3000.0,
            zoh_s: 0.010,
            horizon_max_s: 0.150,
            horizon_min_s: 0.100,
            actuator_min_n: measurement::REFERENCE_ACTUATOR_LIMITS.min_n,
            actuator_max_n: measurement::REFERENCE_ACTUATOR_LIMITS.max_n,
            pd_kp: 0.5,
            pd_kd: 0.05,
        }
    }
}

impl ControlLimits {
    /// The rules of the bounds, keys as written inside their table; shared
    /// by the parameter file's `[control]` and tendond's `[controller.limits]`.
    /// A relation breaks on both of its keys: the later rule names the key a
    /// file sets alone.
    pub fn rules(&self) -> [Rule; 9] {
        let actuator_max = measurement::PHYSICAL_RANGES.applied_actuator_force_n.1;
        [
            within(
                "threshold",
                self.threshold_n,
                1.0,
                measurement::PHYSICAL_RANGES.tendon_force_n.1,
                "must be in [1, 50000] N",
            ),
            within("zoh", self.zoh_s, 1e-4, 1.0, "must be in [0.0001, 1] s"),
            relation(
                "horizon_max",
                self.horizon_max_s,
                self.horizon_max_s >= self.horizon_min_s && self.horizon_max_s <= 1.0,
                "must be in [horizon_min, 1] s",
            ),
            relation(
                "horizon_min",
                self.horizon_min_s,
                self.horizon_min_s >= self.zoh_s && self.horizon_min_s <= self.horizon_max_s,
                "must be in [zoh, horizon_max] s",
            ),
            within(
                "actuator_min",
                self.actuator_min_n,
                0.0,
                actuator_max,
                "must be in [0, 20000] N",
            ),
            relation(
                "actuator_max",
                self.actuator_max_n,
                self.actuator_max_n > self.actuator_min_n && self.actuator_max_n <= actuator_max,
                "must be greater than actuator_min and at most 20000 N",
            ),
            relation(
                "actuator_min",
                self.actuator_min_n,
                self.actuator_min_n < self.actuator_max_n,
                "must be below actuator_max",
            ),
            within("pd_kp", self.pd_kp, 0.0, 1e3, "must be in [0, 1000]"),
            within("pd_kd", self.pd_kd, 0.0, 1e3, "must be in [0, 1000] s"),
        ]
    }
}

/// What control reads of a parameter file: its `[control]` table (the
/// physics reads the others).
#[derive(Deserialize, Default)]
#[serde(default)]
struct ControlTable {
    control: ControlLimits,
}

impl ControlLimits {
    /// The `[control]` table of a parameter file whose physics is
    /// `physics`, checked against it; errors name the key and its line.
    pub fn from_toml_str(text: &str, path: &str, physics: &Params) -> Result<Self, ParamError> {
        let limits = parse_placed::<ControlTable>(text, path)?.control;
        check_placed(text, path, &limits.broken_rules_in_file(physics))?;
        Ok(limits)
    }

    /// The rules of the `[control]` table of a parameter file, keys as
    /// written there.
    pub fn broken_rules_in_file(&self, physics: &Params) -> Vec<model::rules::Broken> {
        let zoh = [relation(
            "control.zoh",
            self.zoh_s,
            self.zoh_s >= physics.integration.dt_s,
            "must be at least integration.dt",
        )];
        broken(&[("control.", &self.rules()), ("", &zoh)])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const DEPLOYED: &str = include_str!("../../deploy/params.toml");

    fn error_with(line: &str, replacement: &str) -> String {
        assert!(DEPLOYED.contains(line), "no line {line:?}");
        let text = DEPLOYED.replacen(line, replacement, 1);
        match ControlLimits::from_toml_str(&text, "edited.toml", &Params::default()) {
            Ok(_) => panic!("{replacement:?} was accepted"),
            Err(e) => e.to_string(),
        }
    }

    #[test]
    fn the_deployed_control_table_is_the_default() {
        let limits = ControlLimits::from_toml_str(DEPLOYED, "p.toml", &Params::default());
        assert_eq!(limits.unwrap(), ControlLimits::default());
        let empty = ControlLimits::from_toml_str("", "empty", &Params::default());
        assert_eq!(empty.unwrap(), ControlLimits::default());
    }

    #[test]
    fn bad_values_are_rejected_naming_the_key_and_its_line() {
        let cases = [
            (
                "actuator_max = 1500.0",
                "actuator_max = -1.0",
                "control.actuator_max",
            ),
            (
                "horizon_min = 0.100",
                "horizon_min = 0.2",
                "control.horizon_max",
            ),
            ("zoh = 0.010", "zoh = 0.0001", "control.zoh"),
            ("pd_kp = 0.5", "pd_kp = \"high\"", "control.pd_kp"),
            ("pd_kp = 0.5", "pd_gain = 0.5", "pd_gain"),
        ];
        for (line, replacement, key) in cases {
            let message = error_with(line, replacement);
            let at = 1 + DEPLOYED[..DEPLOYED.find(line).unwrap()]
                .matches('\n')
                .count();
            assert!(
                message.contains(key) && message.contains(&format!("line {at}")),
                "{replacement:?}: {message:?} does not name {key} on line {at}"
            );
        }
    }
}
