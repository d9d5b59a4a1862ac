//! Whether a [`LinkConfig`] is one the link can run with: the one rule that
//! the C and the Python bindings both apply to what their callers fill in
//! (each adds only how its own language names a field).
#![forbid(unsafe_code)]

use crate::core::LinkConfig;

/// The longest hold period, ramp or command age a config may ask for [ns]
/// (1 min): far beyond a device loop, and small enough that no deadline
/// sum can overflow.
pub const MAX_CONFIG_SPAN_NS: u64 = 60_000_000_000;

/// The first field of a [`LinkConfig`] the link cannot run with, and why.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("`{field}` {rule}")]
pub struct LinkConfigError {
    /// The field's path in [`LinkConfig`], e.g. `command_limits.actuator_max_n`.
    pub field: &'static str,
    /// What it must be, e.g. "must be > 0".
    pub rule: &'static str,
}

const fn broken(field: &'static str, rule: &'static str) -> Result<(), LinkConfigError> {
    Err(LinkConfigError { field, rule })
}

impl LinkConfig {
    /// Periods and counts positive, every span at most
    /// [`MAX_CONFIG_SPAN_NS`], the actuator limits finite and ordered, the
    /// slew limit a positive rate or infinite. The
    /// first broken rule, in declaration order, is named.
    pub fn check(&self) -> Result<(), LinkConfigError> {
        let l = &self.command_limits;
        if self.sample_period_ns == 0 {
            return broken("sample_period_ns", "must be > 0");
        }
        if self.samples_per_tick == 0 {
            return broken("samples_per_tick", "must be > 0");
        }
        match self.sample_period_ns.checked_mul(self.samples_per_tick) {
            Some(zoh_ns) if zoh_ns <= MAX_CONFIG_SPAN_NS => {}
            _ => {
                return broken(
                    "samples_per_tick",
                    "sample_period_ns * samples_per_tick must be at most 60 s",
                );
            }
        }
        if self.lost_after_misses == 0 {
            return broken("lost_after_misses", "must be > 0");
        }
        if self.ramp_ns > MAX_CONFIG_SPAN_NS {
            return broken("ramp_ns", "must be at most 60 s");
        }
        if !l.actuator_min_n.is_finite() {
            return broken("command_limits.actuator_min_n", "must be finite");
        }
        if !(l.actuator_max_n.is_finite() && l.actuator_max_n > l.actuator_min_n) {
            return broken(
                "command_limits.actuator_max_n",
                "must be finite and greater than actuator_min_n",
            );
        }
        if l.max_age_ns > MAX_CONFIG_SPAN_NS || l.max_future_ns > MAX_CONFIG_SPAN_NS {
            return broken("command_limits.max_age_ns", "ages must be at most 60 s");
        }
        // +inf is "off"; anything else must be a rate.
        if self.slew_limit_n_per_s.is_nan() || self.slew_limit_n_per_s <= 0.0 {
            return broken("slew_limit_n_per_s", "must be > 0 N/s (infinity: no limit)");
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_default_config_passes() {
        assert_eq!(LinkConfig::default().check(), Ok(()));
        let unlimited = LinkConfig {
            slew_limit_n_per_s: f64::INFINITY,
            ..LinkConfig::default()
        };
        assert_eq!(unlimited.check(), Ok(()));
    }

    #[test]
    fn each_broken_rule_names_its_field() {
        let d = LinkConfig::default();
        let cases: [(LinkConfig, &str); 8] = [
            (
                LinkConfig {
                    slew_limit_n_per_s: 0.0,
                    ..d
                },
                "slew_limit_n_per_s",
            ),
            (
                LinkConfig {
                    slew_limit_n_per_s: f64::NAN,
                    ..d
                },
                "slew_limit_n_per_s",
            ),
            (
                LinkConfig {
                    sample_period_ns: 0,
                    ..d
                },
                "sample_period_ns",
            ),
            (
                LinkConfig {
                    samples_per_tick: u64::MAX,
                    ..d
                },
                "samples_per_tick",
            ),
            (
                LinkConfig {
                    lost_after_misses: 0,
                    ..d
                },
                "lost_after_misses",
            ),
            (
                LinkConfig {
                    ramp_ns: MAX_CONFIG_SPAN_NS + 1,
                    ..d
                },
                "ramp_ns",
            ),
            (
                LinkConfig {
                    command_limits: protocol::CommandLimits {
                        actuator_min_n: f64::NAN,
                        ..d.command_limits
                    },
                    ..d
                },
                "command_limits.actuator_min_n",
            ),
            (
                LinkConfig {
                    command_limits: protocol::CommandLimits {
                        actuator_max_n: d.command_limits.actuator_min_n,
                        ..d.command_limits
                    },
                    ..d
                },
                "command_limits.actuator_max_n",
            ),
        ];
        for (config, field) in cases {
            assert_eq!(
                config.check().map_err(|e| e.field),
                Err(field),
                "{config:?}"
            );
        }
    }
}
