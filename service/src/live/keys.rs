//! The settings that can change while tendond runs, named by the
//! configuration file's own dotted keys, and the change of a copy of the
//! configuration in force, checked by the same rules as the file.

use control::Controller;
use model::HalfSine;

use crate::config::TendondConfig;

/// The keys `tendond set` takes. The rest (the ZOH period, the horizon,
/// the predictor step, the service's own keys) fix buffers, threads or the
/// plant's timing at start-up and need a restart.
pub const SETTABLE: &[&str] = &[
    "controller.limits.threshold",
    "controller.limits.actuator_min",
    "controller.limits.actuator_max",
    "controller.limits.pd_kp",
    "controller.limits.pd_kd",
    "service.controller",
    "controller.excitation_source",
    "controller.mass_source",
    "controller.excitation_belief",
    "controller.release_rate_n_per_s",
    "controller.desired",
    MASS_KEY,
];

/// The controller's belief of the body mass: the key of the model parameter
/// file (`service.model_params`) that holds it.
pub const MASS_KEY: &str = "body.mass";

/// Whence the values of a change come, in error messages.
const SOURCE: &str = "live change";

/// One `KEY=VALUE` of a change.
#[derive(Debug, Clone, PartialEq)]
pub struct Assignment {
    pub key: String,
    pub value: String,
}

/// Why a change (or a request for values) is refused.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum Refusal {
    #[error("`{0}` is not KEY=VALUE")]
    NotAnAssignment(String),
    #[error("no KEY=VALUE given")]
    Empty,
    #[error("unknown key `{0}` (`tendond get` lists the keys that can be set)")]
    UnknownKey(String),
    #[error(
        "`{0}` cannot be changed while tendond runs: set it in the configuration file and restart"
    )]
    NotLive(String),
    #[error("`{0}` is set twice in one change")]
    Twice(String),
    #[error("{0}")]
    Invalid(String),
}

/// Parses one `KEY=VALUE` (spaces around either are ignored).
pub fn parse_assignment(text: &str) -> Result<Assignment, Refusal> {
    let not = || Refusal::NotAnAssignment(text.to_owned());
    let (key, value) = text.split_once('=').ok_or_else(not)?;
    let (key, value) = (key.trim(), value.trim());
    if key.is_empty() || value.is_empty() {
        return Err(not());
    }
    Ok(Assignment {
        key: key.to_owned(),
        value: value.to_owned(),
    })
}

/// Parses every `KEY=VALUE` of one change; duplicates are refused.
pub fn parse_change<'a>(
    items: impl IntoIterator<Item = &'a str>,
) -> Result<Vec<Assignment>, Refusal> {
    let mut change: Vec<Assignment> = Vec::new();
    for item in items {
        let a = parse_assignment(item)?;
        if change.iter().any(|b| b.key == a.key) {
            return Err(Refusal::Twice(a.key));
        }
        change.push(a);
    }
    if change.is_empty() {
        return Err(Refusal::Empty);
    }
    Ok(change)
}

/// A value as TOML reads it (`2800`, `0.5`, `"pd"`), or else as a bare
/// string (`pd`), so that `service.controller=pd` needs no quotes.
fn toml_value(text: &str) -> toml::Value {
    toml::from_str::<toml::Table>(&format!("v = {text}"))
        .ok()
        .and_then(|mut t| t.remove("v"))
        .unwrap_or_else(|| toml::Value::String(text.to_owned()))
}

/// The slot of dotted `key` in a table, if the table has it.
fn slot<'a>(table: &'a mut toml::Table, key: &str) -> Option<&'a mut toml::Value> {
    let mut parts = key.split('.');
    let mut value = table.get_mut(parts.next()?)?;
    for part in parts {
        value = value.as_table_mut()?.get_mut(part)?;
    }
    Some(value)
}

/// What the controller runs with: the configuration file's values (with the
/// command line's) and the model parameters the controller believes.
#[derive(Debug, Clone, PartialEq)]
pub struct InForce {
    pub cfg: TendondConfig,
    pub params: model::Params,
}

/// A change checked and ready: the settings after it and the controller built from them.
pub struct Prepared {
    pub next: InForce,
    pub controller: Box<Controller>,
    /// The change leaves the mass believed as it was: the running estimate carries over.
    pub keeps_mass: bool,
}

impl InForce {
    /// The configuration and the parameters as TOML texts.
    pub fn as_toml(&self) -> Result<(String, String), Refusal> {
        let invalid = |e: toml::ser::Error| Refusal::Invalid(e.to_string());
        Ok((
            toml::to_string(&self.cfg).map_err(invalid)?,
            toml::to_string(&self.params).map_err(invalid)?,
        ))
    }

    fn tables(&self) -> Result<(toml::Table, toml::Table), Refusal> {
        let invalid = |e: toml::ser::Error| Refusal::Invalid(e.to_string());
        Ok((
            toml::Table::try_from(&self.cfg).map_err(invalid)?,
            toml::Table::try_from(&self.params).map_err(invalid)?,
        ))
    }

    /// The value of dotted `key` in force, as TOML; None for an unknown key.
    pub fn value(&self, key: &str) -> Option<toml::Value> {
        let (mut cfg, mut params) = self.tables().ok()?;
        if key == MASS_KEY {
            return slot(&mut params, key).cloned();
        }
        slot(&mut cfg, key).cloned()
    }

    /// `change` applied to a copy of these settings, checked as a
    /// configuration file is (the file's rules, then the controller's
    /// relations to the model), and the controller built from the result.
    pub fn prepare(&self, change: &[Assignment]) -> Result<Prepared, Refusal> {
        let (mut cfg, mut params) = self.tables()?;
        for a in change {
            let table = if a.key == MASS_KEY {
                &mut params
            } else {
                &mut cfg
            };
            let Some(slot) = slot(table, &a.key).filter(|v| !v.is_table()) else {
                return Err(Refusal::UnknownKey(a.key.clone()));
            };
            if !SETTABLE.contains(&a.key.as_str()) {
                return Err(Refusal::NotLive(a.key.clone()));
            }
            *slot = toml_value(&a.value);
        }
        let typed = |e: toml::de::Error| Refusal::Invalid(format!("{SOURCE}: {}", e.message()));
        let next = InForce {
            cfg: cfg.try_into().map_err(typed)?,
            params: params.try_into().map_err(typed)?,
        };
        next.cfg
            .check("", SOURCE)
            .map_err(|e| Refusal::Invalid(e.to_string()))?;
        next.params
            .validate()
            .map_err(|e| Refusal::Invalid(format!("{SOURCE}: {e}")))?;
        let expected = HalfSine::new(
            next.cfg.expected_excitation.amplitude,
            next.cfg.expected_excitation.period_s,
        );
        let controller = Controller::new(
            next.cfg.service.controller,
            &next.cfg.controller,
            &next.params,
            expected,
        )
        .map_err(|e| {
            Refusal::Invalid(TendondConfig::controller_error("", SOURCE, &e).to_string())
        })?;
        Ok(Prepared {
            keeps_mass: next.params.body.mass_kg == self.params.body.mass_kg,
            next,
            controller: Box::new(controller),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn defaults() -> InForce {
        InForce {
            cfg: TendondConfig::default(),
            params: model::Params::default(),
        }
    }

    fn change(items: &[&str]) -> Result<Prepared, Refusal> {
        defaults().prepare(&parse_change(items.iter().copied())?)
    }

    #[test]
    fn assignments_are_parsed() {
        let a = parse_assignment(" controller.limits.threshold = 2800 ").unwrap();
        assert_eq!(a.key, "controller.limits.threshold");
        assert_eq!(a.value, "2800");
        for bad in ["threshold", "=2800", "controller.limits.threshold=", ""] {
            assert!(
                matches!(parse_assignment(bad), Err(Refusal::NotAnAssignment(_))),
                "{bad}"
            );
        }
        assert_eq!(parse_change([]), Err(Refusal::Empty));
        assert_eq!(
            parse_change(["service.controller=pd", "service.controller=nmpc"]),
            Err(Refusal::Twice("service.controller".to_owned()))
        );
    }

    #[test]
    fn values_take_every_settable_key() {
        let p = change(&[
            "controller.limits.threshold=2800",
            "controller.limits.actuator_max=900.5",
            "service.controller=pd",
            "controller.excitation_source=\"configured\"",
            "controller.mass_source=configured",
            "body.mass=40",
        ])
        .unwrap();
        let c = &p.next.cfg;
        assert_eq!(c.controller.limits.threshold_n, 2800.0);
        assert_eq!(c.controller.limits.actuator_max_n, 900.5);
        assert_eq!(c.service.controller, control::ControllerKind::Pd);
        assert_eq!(
            c.controller.excitation_source,
            control::ExcitationSource::Configured
        );
        assert_eq!(c.controller.mass_source, control::MassSource::Configured);
        assert_eq!(p.next.params.body.mass_kg, 40.0);
        assert!(!p.keeps_mass);
        assert_eq!(p.controller.kind(), control::ControllerKind::Pd);
        assert_eq!(p.controller.config().limits.threshold_n, 2800.0);
        assert_eq!(p.controller.mass_estimate_kg(), 40.0);
        for key in SETTABLE {
            assert!(defaults().value(key).is_some(), "{key}");
        }
    }

    #[test]
    fn invalid_changes_are_refused_with_the_files_rules() {
        let refused = |items: &[&str]| {
            change(items)
                .err()
                .map(|e| e.to_string())
                .unwrap_or_default()
        };
        let e = refused(&["controller.limits.threshold=-5"]);
        assert!(e.contains("`controller.limits.threshold` = -5"), "{e}");
        let e = refused(&[
            "controller.limits.actuator_min=1000",
            "controller.limits.actuator_max=900",
        ]);
        assert!(e.contains("controller.limits.actuator_"), "{e}");
        let e = refused(&["service.controller=pd-unconstrained"]);
        assert!(e.contains("no actuator bound"), "{e}");
        let e = refused(&["service.controller=fast"]);
        assert!(e.contains("unknown variant"), "{e}");
        let e = refused(&["controller.limits.threshold=high"]);
        assert!(e.contains("invalid type"), "{e}");
        let e = refused(&["body.mass=0.1"]);
        assert!(e.contains("body.mass"), "{e}");
        for (line, refusal, key) in [
            (
                "controller.limits.treshold=2800",
                Refusal::UnknownKey as fn(String) -> Refusal,
                "controller.limits.treshold",
            ),
            (
                "controller.limits",
                Refusal::NotAnAssignment,
                "controller.limits",
            ),
            (
                "controller.limits=3",
                Refusal::UnknownKey,
                "controller.limits",
            ),
            (
                "controller.limits.zoh=0.02",
                Refusal::NotLive,
                "controller.limits.zoh",
            ),
            ("service.cpu=0", Refusal::NotLive, "service.cpu"),
        ] {
            assert_eq!(
                change(&[line]).err(),
                Some(refusal(key.to_owned())),
                "{line}"
            );
        }
    }

    #[test]
    fn a_change_of_the_threshold_alone_keeps_the_mass() {
        let p = change(&["controller.limits.threshold=2800"]).unwrap();
        assert!(p.keeps_mass);
        assert_eq!(p.next.params, model::Params::default());
    }
}
