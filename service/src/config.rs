//! tendond's configuration file: every key optional, defaults equal to the
//! spec, and any mistake reported with the file, the key and the line.

use std::path::{Path, PathBuf};

use control::{ControllerConfig, ControllerKind};
use model::rules::{Rule, count_within, first_broken, relation, to_report, within};
use serde::{Deserialize, Serialize};

mod calibrated;
mod spelling;

pub use spelling::{
    CPU_FLAG_DEPRECATED, CpuFlag, CpuLatency, Deprecated, deprecated_spellings, parse_cpu_flag,
};

/// The whole file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(default, deny_unknown_fields)]
pub struct TendondConfig {
    pub service: ServiceConfig,
    /// What the controller expects until the plant publishes a profile.
    pub expected_excitation: ExpectedExcitation,
    /// The controller (`control::ControllerConfig`; its `limits` are the actuator bounds).
    pub controller: ControllerConfig,
}

/// The daemon's own settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ServiceConfig {
    /// Service-name prefix: `{instance}/tendon/...`.
    pub instance: String,
    /// nmpc, pd or none (pd-unconstrained has no actuator bound and is refused).
    pub controller: ControllerKind,
    /// Core of the control thread; `"none"` = do not pin.
    #[serde(with = "spelling::cpu")]
    pub cpu: Option<usize>,
    /// SCHED_FIFO priority of the control thread (1..=99); 0 = normal scheduling.
    pub realtime_priority: i32,
    /// mlockall(MCL_CURRENT | MCL_FUTURE) before the loop starts.
    pub lock_memory: bool,
    /// PM QoS CPU latency request held while tendond runs: a number of µs
    /// keeps idle cores in states that wake within it, `"poll"` keeps them
    /// polling, `"none"` asks for nothing.
    pub cpu_latency_limit_us: CpuLatency,
    /// Timer slack of the control thread (ns); 0 = leave the default (50 µs).
    pub timer_slack_ns: u64,
    /// Stack of the control thread, and how much of it to touch before the loop.
    pub stack_bytes: usize,
    pub prefault_stack_bytes: usize,
    /// No sample for this long: "plant lost".
    pub sensor_deadline_ms: f64,
    /// Older samples are stale and rejected.
    pub max_sample_age_ms: f64,
    /// Status publication and histogram hand-off period.
    pub status_period_ms: f64,
    /// Largest latency the histograms resolve; larger values saturate.
    pub histogram_max_ms: f64,
    /// Cycles kept by `--record` (oldest dropped).
    pub record_capacity: usize,
    /// The controller's belief of the person: the physics of a model
    /// parameter file (`model::Params`); absent = the reference parameters
    /// (spec/params.toml).
    #[serde(
        deserialize_with = "spelling::model_params",
        skip_serializing_if = "Option::is_none"
    )]
    pub model_params: Option<String>,
    /// iceoryx2 root folder and file prefix; empty = TENDON_IOX2_ROOT /
    /// TENDON_IOX2_PREFIX if set, else the iceoryx2 defaults.
    pub iox2_root: String,
    pub iox2_prefix: String,
}

impl Default for ServiceConfig {
    fn default() -> Self {
        Self {
            instance: protocol::DEFAULT_INSTANCE.to_owned(),
            controller: ControllerKind::Nmpc,
            cpu: Some(1),
            realtime_priority: 80,
            lock_memory: true,
            cpu_latency_limit_us: CpuLatency::Poll,
            timer_slack_ns: 1,
            stack_bytes: 1 << 20,
            prefault_stack_bytes: 256 << 10,
            sensor_deadline_ms: 100.0,
            max_sample_age_ms: 5.0,
            status_period_ms: 1000.0,
            histogram_max_ms: 10_000.0,
            record_capacity: 60_000,
            model_params: None,
            iox2_root: String::new(),
            iox2_prefix: String::new(),
        }
    }
}

/// The half-sine excitation the controller expects: u = A · max(0, sin(2π t / T)).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ExpectedExcitation {
    pub amplitude: f64,
    pub period_s: f64,
}

impl Default for ExpectedExcitation {
    fn default() -> Self {
        // The validation protocol's reference condition (A = 1.0, T = 0.4 s).
        Self {
            amplitude: 1.0,
            period_s: 0.4,
        }
    }
}

/// A configuration that cannot be used; always names the file and, when it
/// can, the key and the line.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    #[error("{file}: cannot read: {source}")]
    Read {
        file: String,
        source: std::io::Error,
    },
    #[error("{file}:{line}: `{key}`: {message}")]
    Parse {
        file: String,
        key: String,
        line: usize,
        message: String,
    },
    #[error("{file}{}: `{key}` = {value}: {rule}", line.map(|l| format!(":{l}")).unwrap_or_default())]
    Invalid {
        file: String,
        key: String,
        line: Option<usize>,
        value: String,
        rule: String,
    },
    #[error("{file}: model parameters: {message}")]
    Model { file: String, message: String },
}

/// The header of `--print-default-config` and of deploy/tendond.toml.
pub const HEADER: &str = "\
# tendond configuration: every key is optional and these are the defaults
# (`tendond --print-default-config`). Units are in the key names.
";

impl TendondConfig {
    /// The defaults as a TOML file.
    pub fn default_toml() -> String {
        let body = toml::to_string(&TendondConfig::default())
            .unwrap_or_else(|e| format!("# cannot serialise the defaults: {e}\n"));
        format!("{HEADER}\n{body}")
    }

    /// Parses `text` (read from `file`) and checks every value.
    pub fn from_toml_str(text: &str, file: &str) -> Result<Self, ConfigError> {
        let config: TendondConfig = toml::from_str(text).map_err(|e| {
            let start = e.span().map(|s| s.start).unwrap_or(0);
            let (line, key) = model::params::error_place(text, start);
            ConfigError::Parse {
                file: file.to_owned(),
                key,
                line,
                message: e.message().to_owned(),
            }
        })?;
        config.check(text, file)?;
        Ok(config)
    }

    /// Reads and checks `path`.
    pub fn load(path: &Path) -> Result<Self, ConfigError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| ConfigError::Read {
            file: file.clone(),
            source,
        })?;
        Self::from_toml_str(&text, &file)
    }

    /// The reference parameters, or those of `service.model_params` (relative to `base`).
    pub fn model_params(
        &self,
        base: Option<&Path>,
        file: &str,
    ) -> Result<model::Params, ConfigError> {
        let Some(path) = self.model_params_path(base) else {
            return Ok(model::Params::default());
        };
        let shown = path.display().to_string();
        let text = std::fs::read_to_string(&path).map_err(|source| ConfigError::Read {
            file: shown.clone(),
            source,
        })?;
        model::Params::from_toml_str(&text, &shown).map_err(|e| ConfigError::Model {
            file: file.to_owned(),
            message: e.to_string(),
        })
    }

    /// The file `service.model_params` names, relative to `base`'s folder.
    fn model_params_path(&self, base: Option<&Path>) -> Option<PathBuf> {
        let mut path = PathBuf::from(self.service.model_params.as_ref()?);
        if path.is_relative()
            && let Some(dir) = base.and_then(Path::parent)
        {
            path = dir.join(path);
        }
        Some(path)
    }

    /// Range checks of the service's own keys and of the controller's
    /// (`ControllerConfig::broken_rules`); the relations that need the model
    /// parameters are checked when the controller is built.
    pub fn check(&self, text: &str, file: &str) -> Result<(), ConfigError> {
        let s = &self.service;
        let invalid = |key: &str, value: String, rule: &str| ConfigError::Invalid {
            file: file.to_owned(),
            key: key.to_owned(),
            line: find_key_line(text, key),
            value,
            rule: rule.to_owned(),
        };
        if let Err(e) = protocol::validate_instance(&s.instance) {
            return Err(invalid(
                "service.instance",
                format!("{:?}", s.instance),
                &e.to_string(),
            ));
        }
        if !s.controller.is_bounded() {
            return Err(invalid(
                "service.controller",
                format!("{:?}", s.controller.as_str()),
                "has no actuator bound; use nmpc, pd or none",
            ));
        }
        let (service, excitation) = (self.service_rules(), self.expected_excitation_rules());
        if let Some(r) = first_broken(&service).or_else(|| first_broken(&excitation)) {
            return Err(invalid(r.key, r.value.to_string(), r.rule));
        }
        let broken = self.controller.broken_rules();
        let placed = |key: &str| find_key_line(text, &format!("controller.{key}")).is_some();
        if let Some(b) = to_report(&broken, placed) {
            let key = format!("controller.{}", b.key());
            return Err(invalid(&key, b.rule.value.to_string(), b.rule.rule));
        }
        Ok(())
    }

    /// The `[service]` numbers, keys as written in the file; a new key is one line.
    fn service_rules(&self) -> [Rule; 10] {
        let s = &self.service;
        // A core this host lacks is not a configuration error: pinning
        // reports it and the daemon runs unpinned (one file, several hosts).
        // So `service.cpu` has no rule beyond its type.
        let latency_us = s.cpu_latency_limit_us.limit_us().unwrap_or(0);
        [
            within(
                "service.realtime_priority",
                s.realtime_priority.into(),
                0.0,
                99.0,
                "must be 0 (normal scheduling) or 1..=99",
            ),
            count_within(
                "service.cpu_latency_limit_us",
                latency_us.into(),
                0,
                1_000_000,
                "must be \"none\" (no request), \"poll\" or 1..=1000000 µs",
            ),
            count_within(
                "service.timer_slack_ns",
                s.timer_slack_ns,
                0,
                1_000_000_000,
                "must be in 0..=1000000000 ns",
            ),
            count_within(
                "service.stack_bytes",
                s.stack_bytes as u64,
                64 << 10,
                1 << 30,
                "must be in 64 KiB..=1 GiB",
            ),
            relation(
                "service.prefault_stack_bytes",
                s.prefault_stack_bytes as f64,
                s.prefault_stack_bytes.saturating_add(32 << 10) <= s.stack_bytes,
                "must be at least 32 KiB below stack_bytes",
            ),
            within(
                "service.sensor_deadline_ms",
                s.sensor_deadline_ms,
                1.0,
                60_000.0,
                "must be in [1, 60000] ms",
            ),
            within(
                "service.max_sample_age_ms",
                s.max_sample_age_ms,
                0.1,
                10_000.0,
                "must be in [0.1, 10000] ms",
            ),
            within(
                "service.status_period_ms",
                s.status_period_ms,
                10.0,
                60_000.0,
                "must be in [10, 60000] ms",
            ),
            within(
                "service.histogram_max_ms",
                s.histogram_max_ms,
                1.0,
                3_600_000.0,
                "must be in [1, 3600000] ms",
            ),
            count_within(
                "service.record_capacity",
                s.record_capacity as u64,
                1,
                10_000_000,
                "must be in 1..=10000000",
            ),
        ]
    }

    /// The `[expected_excitation]` numbers, checked after the service's.
    fn expected_excitation_rules(&self) -> [Rule; 2] {
        let e = &self.expected_excitation;
        [
            within(
                "expected_excitation.amplitude",
                e.amplitude,
                0.0,
                2.0,
                "must be in [0, 2]",
            ),
            within(
                "expected_excitation.period_s",
                e.period_s,
                0.05,
                10.0,
                "must be in [0.05, 10] s",
            ),
        ]
    }

    /// A controller configuration error, placed in this file.
    pub fn controller_error(text: &str, file: &str, e: &control::ConfigError) -> ConfigError {
        match e {
            control::ConfigError::Invalid { key, value, rule } => {
                let key = format!("controller.{key}");
                ConfigError::Invalid {
                    file: file.to_owned(),
                    line: find_key_line(text, &key),
                    key,
                    value: value.to_string(),
                    rule: (*rule).to_owned(),
                }
            }
            other => ConfigError::Model {
                file: file.to_owned(),
                message: other.to_string(),
            },
        }
    }
}

/// The 1-based line where the dotted key `a.b.c` is set, if it is.
pub fn find_key_line(text: &str, dotted: &str) -> Option<usize> {
    model::params::key_line(text, dotted)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The key and line of a file that does not parse.
    fn parse_error(text: &str) -> (String, usize) {
        match TendondConfig::from_toml_str(text, "t.toml").unwrap_err() {
            ConfigError::Parse { key, line, .. } => (key, line),
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn the_defaults_round_trip() {
        let text = TendondConfig::default_toml();
        let parsed = TendondConfig::from_toml_str(&text, "default.toml").unwrap();
        assert_eq!(parsed, TendondConfig::default());
    }

    #[test]
    fn an_empty_file_is_the_defaults() {
        assert_eq!(
            TendondConfig::from_toml_str("", "e.toml").unwrap(),
            TendondConfig::default()
        );
    }

    #[test]
    fn an_unknown_key_is_named_with_its_line() {
        let text = "[service]\ninstance = \"x\"\ncpus = 3\n";
        let e = TendondConfig::from_toml_str(text, "t.toml").unwrap_err();
        match &e {
            ConfigError::Parse {
                file, key, line, ..
            } => {
                assert_eq!(file, "t.toml");
                assert_eq!(key, "service.cpus");
                assert_eq!(*line, 3);
            }
            other => panic!("{other:?}"),
        }
        let msg = e.to_string();
        assert!(msg.starts_with("t.toml:3: `service.cpus`"), "{msg}");
    }

    #[test]
    fn a_wrong_type_is_named_with_its_line() {
        let text = "# c\n[service]\n\nsensor_deadline_ms = \"soon\"\n";
        assert_eq!(
            parse_error(text),
            ("service.sensor_deadline_ms".to_owned(), 4)
        );
    }

    #[test]
    fn a_nested_controller_key_is_named() {
        let text = "[controller.limits]\nzoh = 0.01\nthreshold = \"high\"\n";
        assert_eq!(
            parse_error(text),
            ("controller.limits.threshold".to_owned(), 3)
        );
    }

    #[test]
    fn out_of_range_values_are_named_with_their_line() {
        let text = "[service]\nrealtime_priority = 120\n";
        match TendondConfig::from_toml_str(text, "t.toml").unwrap_err() {
            ConfigError::Invalid { key, line, .. } => {
                assert_eq!(key, "service.realtime_priority");
                assert_eq!(line, Some(2));
            }
            other => panic!("{other:?}"),
        }
        let text = "[service]\ncontroller = \"pd-unconstrained\"\n";
        let e = TendondConfig::from_toml_str(text, "t.toml").unwrap_err();
        assert!(
            e.to_string().contains("t.toml:2: `service.controller`"),
            "{e}"
        );
        let text = "[service]\ncpu = 1\ncpu_latency_limit_us = -5\n";
        let e = TendondConfig::from_toml_str(text, "t.toml").unwrap_err();
        assert!(
            e.to_string()
                .contains("t.toml:3: `service.cpu_latency_limit_us`"),
            "{e}"
        );
        let text = "[expected_excitation]\nperiod_s = 0.0\n";
        let e = TendondConfig::from_toml_str(text, "t.toml").unwrap_err();
        assert!(
            e.to_string().contains("`expected_excitation.period_s`"),
            "{e}"
        );
    }

    #[test]
    fn a_syntax_error_has_a_line() {
        let text = "[service]\ninstance = \n";
        match TendondConfig::from_toml_str(text, "t.toml").unwrap_err() {
            ConfigError::Parse { line, .. } => assert_eq!(line, 2),
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn controller_errors_are_placed_in_the_file() {
        let text = "[controller]\nexcitation_belief = 3.0\n";
        let e = TendondConfig::from_toml_str(text, "t.toml").unwrap_err();
        assert!(
            e.to_string()
                .starts_with("t.toml:2: `controller.excitation_belief`"),
            "{e}"
        );
        // A relation to the model's step is checked when the controller is built.
        let text = "[controller]\npredictor_dt_s = 0.0003\n";
        let cfg = TendondConfig::from_toml_str(text, "t.toml").unwrap();
        let e = control::Controller::new(
            cfg.service.controller,
            &cfg.controller,
            &model::Params::default(),
            model::HalfSine::new(1.0, 0.4),
        )
        .unwrap_err();
        let e = TendondConfig::controller_error(text, "t.toml", &e);
        assert!(e.to_string().starts_with("t.toml: `controller."), "{e}");
    }

    #[test]
    fn the_reported_bounds_are_refused_at_load_with_their_line() {
        for (text, key) in [
            (
                "[controller.limits]\nactuator_min = 2000.0\n",
                "actuator_min",
            ),
            ("[controller.limits]\nactuator_max = nan\n", "actuator_max"),
        ] {
            let e = TendondConfig::from_toml_str(text, "t.toml").unwrap_err();
            let want = format!("t.toml:2: `controller.limits.{key}`");
            assert!(e.to_string().starts_with(&want), "{e}");
        }
    }

    #[test]
    fn keys_are_found_in_nested_tables() {
        let text = "[service]\ncpu = 0\n[controller.limits]\nzoh = 0.01\n";
        assert_eq!(find_key_line(text, "controller.limits.zoh"), Some(4));
        assert_eq!(find_key_line(text, "service.cpu"), Some(2));
        assert_eq!(find_key_line(text, "service.instance"), None);
    }
}
