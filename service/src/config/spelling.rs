//! How three keys of `[service]` are written: typed values in place of the
//! sentinels they once were (`cpu = -1`, `cpu_latency_limit_us = -1` or `0`,
//! `model_params = ""`). The old spellings still load, each named by
//! [`deprecated_spellings`] with the spelling that replaces it.

use serde::de::{self, Deserializer, Visitor};
use serde::{Deserialize, Serialize, Serializer};

/// The word that means "nothing" in `cpu` and `cpu_latency_limit_us`.
const NONE: &str = "none";
/// The word for a latency request of 0 µs.
const POLL: &str = "poll";

/// The PM QoS CPU latency request tendond holds while it runs
/// (`/dev/cpu_dma_latency`): how deep idle cores may sleep.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum CpuLatency {
    /// No request (`"none"`): idle cores sleep as the kernel decides.
    None,
    /// Idle cores poll (`"poll"`, a limit of 0 µs): no idle-state exit on a wake-up.
    #[default]
    Poll,
    /// Idle cores stay in states that wake within this many µs (a number).
    LimitUs(u32),
}

impl CpuLatency {
    /// The limit to request (0 = poll), or `None` for no request.
    pub fn limit_us(self) -> Option<u32> {
        match self {
            CpuLatency::None => None,
            CpuLatency::Poll => Some(0),
            CpuLatency::LimitUs(us) => Some(us),
        }
    }
}

impl Serialize for CpuLatency {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            CpuLatency::None => s.serialize_str(NONE),
            CpuLatency::Poll => s.serialize_str(POLL),
            CpuLatency::LimitUs(us) => s.serialize_u32(*us),
        }
    }
}

const LATENCY_RULE: &str = "must be \"none\" (no request), \"poll\" or 1..=1000000 µs";

impl<'de> Deserialize<'de> for CpuLatency {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl Visitor<'_> for V {
            type Value = CpuLatency;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str(LATENCY_RULE)
            }
            fn visit_str<E: de::Error>(self, v: &str) -> Result<CpuLatency, E> {
                match v {
                    NONE => Ok(CpuLatency::None),
                    POLL => Ok(CpuLatency::Poll),
                    _ => Err(E::custom(format!("`{v}`: {LATENCY_RULE}"))),
                }
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> Result<CpuLatency, E> {
                // -1 and 0 are the deprecated spellings of "none" and "poll".
                match v {
                    -1 => Ok(CpuLatency::None),
                    0 => Ok(CpuLatency::Poll),
                    _ => u32::try_from(v)
                        .map(CpuLatency::LimitUs)
                        .map_err(|_| E::custom(format!("{v}: {LATENCY_RULE}"))),
                }
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> Result<CpuLatency, E> {
                i64::try_from(v)
                    .map_err(|_| E::custom(format!("{v}: {LATENCY_RULE}")))
                    .and_then(|v| self.visit_i64(v))
            }
        }
        d.deserialize_any(V)
    }
}

/// `service.cpu`: a core number, or `"none"` for no pinning.
pub mod cpu {
    use super::*;

    const RULE: &str = "must be \"none\" (no pinning) or a core number";

    pub fn serialize<S: Serializer>(cpu: &Option<usize>, s: S) -> Result<S::Ok, S::Error> {
        match cpu {
            Some(core) => s.serialize_u64(*core as u64),
            None => s.serialize_str(NONE),
        }
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Option<usize>, D::Error> {
        struct V;
        impl Visitor<'_> for V {
            type Value = Option<usize>;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str(RULE)
            }
            fn visit_str<E: de::Error>(self, v: &str) -> Result<Option<usize>, E> {
                if v == NONE {
                    Ok(None)
                } else {
                    Err(E::custom(format!("`{v}`: {RULE}")))
                }
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> Result<Option<usize>, E> {
                // -1 is the deprecated spelling of "none".
                if v == -1 {
                    return Ok(None);
                }
                usize::try_from(v)
                    .map(Some)
                    .map_err(|_| E::custom(format!("{v}: {RULE}")))
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> Result<Option<usize>, E> {
                usize::try_from(v)
                    .map(Some)
                    .map_err(|_| E::custom(format!("{v}: {RULE}")))
            }
        }
        d.deserialize_any(V)
    }
}

/// `service.model_params`: a file, or absent for the reference parameters.
/// The deprecated `""` reads as absent.
pub fn model_params<'de, D: Deserializer<'de>>(d: D) -> Result<Option<String>, D::Error> {
    let path = String::deserialize(d)?;
    Ok((!path.is_empty()).then_some(path))
}

/// What `--cpu` says: a core number, or `none`; the deprecated `-1` reads
/// as `none`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CpuFlag {
    pub cpu: Option<usize>,
    /// Written as `-1`.
    pub deprecated: bool,
}

/// The old spelling of `--cpu none`.
pub const CPU_FLAG_DEPRECATED: Deprecated = Deprecated {
    key: "--cpu",
    line: None,
    old: "--cpu -1",
    new: "`--cpu none` (do not pin)",
};

/// Parses `--cpu`'s value.
pub fn parse_cpu_flag(v: &str) -> Result<CpuFlag, String> {
    match v {
        NONE => Ok(CpuFlag {
            cpu: None,
            deprecated: false,
        }),
        "-1" => Ok(CpuFlag {
            cpu: None,
            deprecated: true,
        }),
        _ => v
            .parse::<usize>()
            .map(|core| CpuFlag {
                cpu: Some(core),
                deprecated: false,
            })
            .map_err(|_| format!("`{v}`: must be `none` (no pinning) or a core number")),
    }
}

/// An old spelling a configuration used, and the one that replaces it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Deprecated {
    /// The dotted key, e.g. `service.cpu`.
    pub key: &'static str,
    /// Where it is set (1-based), if in a file.
    pub line: Option<usize>,
    /// What was written, e.g. `cpu = -1`.
    pub old: &'static str,
    /// What to write instead.
    pub new: &'static str,
}

impl std::fmt::Display for Deprecated {
    fn fmt(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        write!(
            f,
            "`{}`: `{}` is deprecated and will stop working; write {}",
            self.key, self.old, self.new
        )
    }
}

/// The old spellings of the cpu, latency and parameter-file keys.
const OLD_SPELLINGS: [(&str, OldValue, &str, &str); 4] = [
    (
        "cpu",
        OldValue::Int(-1),
        "cpu = -1",
        "`cpu = \"none\"` (do not pin)",
    ),
    (
        "cpu_latency_limit_us",
        OldValue::Int(-1),
        "cpu_latency_limit_us = -1",
        "`cpu_latency_limit_us = \"none\"` (no request)",
    ),
    (
        "cpu_latency_limit_us",
        OldValue::Int(0),
        "cpu_latency_limit_us = 0",
        "`cpu_latency_limit_us = \"poll\"` (idle cores poll)",
    ),
    (
        "model_params",
        OldValue::Empty,
        "model_params = \"\"",
        "nothing: leave `model_params` out for the reference parameters",
    ),
];

#[derive(Debug, Clone, Copy)]
enum OldValue {
    Int(i64),
    Empty,
}

/// Every old spelling that `text` (a tendond.toml that parses) uses in
/// `[service]`, in the order of [`OLD_SPELLINGS`].
pub fn deprecated_spellings(text: &str) -> Vec<Deprecated> {
    let Ok(table) = text.parse::<toml::Table>() else {
        return Vec::new();
    };
    let Some(service) = table.get("service").and_then(toml::Value::as_table) else {
        return Vec::new();
    };
    OLD_SPELLINGS
        .iter()
        .filter(|(key, old, _, _)| match (service.get(*key), old) {
            (Some(toml::Value::Integer(v)), OldValue::Int(want)) => v == want,
            (Some(toml::Value::String(s)), OldValue::Empty) => s.is_empty(),
            _ => false,
        })
        .map(|&(key, _, old, new)| {
            let dotted = match key {
                "cpu" => "service.cpu",
                "cpu_latency_limit_us" => "service.cpu_latency_limit_us",
                _ => "service.model_params",
            };
            Deprecated {
                key: dotted,
                line: super::find_key_line(text, dotted),
                old,
                new,
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::TendondConfig;

    fn service(text: &str) -> crate::config::ServiceConfig {
        TendondConfig::from_toml_str(text, "t.toml")
            .unwrap()
            .service
    }

    #[test]
    fn the_new_spellings_load_and_name_nothing_deprecated() {
        let text = "[service]\ncpu = \"none\"\ncpu_latency_limit_us = \"poll\"\n";
        let s = service(text);
        assert_eq!((s.cpu, s.cpu_latency_limit_us), (None, CpuLatency::Poll));
        assert_eq!(s.model_params, None);
        assert!(deprecated_spellings(text).is_empty());
        let text =
            "[service]\ncpu = 3\ncpu_latency_limit_us = \"none\"\nmodel_params = \"p.toml\"\n";
        let s = service(text);
        assert_eq!(s.cpu, Some(3));
        assert_eq!(s.cpu_latency_limit_us, CpuLatency::None);
        assert_eq!(s.model_params.as_deref(), Some("p.toml"));
        assert!(deprecated_spellings(text).is_empty());
        let s = service("[service]\ncpu_latency_limit_us = 50\n");
        assert_eq!(s.cpu_latency_limit_us, CpuLatency::LimitUs(50));
        assert_eq!(s.cpu_latency_limit_us.limit_us(), Some(50));
    }

    #[test]
    fn the_old_spellings_load_as_the_same_values_and_are_named_with_their_line() {
        let old = "[service]\ncpu = -1\ncpu_latency_limit_us = -1\nmodel_params = \"\"\n";
        let new = "[service]\ncpu = \"none\"\ncpu_latency_limit_us = \"none\"\n";
        assert_eq!(service(old), service(new));
        let found = deprecated_spellings(old);
        let keys: Vec<_> = found.iter().map(|d| (d.key, d.line)).collect();
        assert_eq!(
            keys,
            [
                ("service.cpu", Some(2)),
                ("service.cpu_latency_limit_us", Some(3)),
                ("service.model_params", Some(4)),
            ]
        );
        assert!(
            found[0].to_string().contains("cpu = \"none\""),
            "{}",
            found[0]
        );
        assert!(found[2].to_string().contains("leave `model_params` out"));

        let old = "[service]\ncpu_latency_limit_us = 0\n";
        assert_eq!(service(old).cpu_latency_limit_us, CpuLatency::Poll);
        let found = deprecated_spellings(old);
        assert_eq!(found.len(), 1);
        assert!(found[0].to_string().contains("\"poll\""), "{}", found[0]);
    }

    #[test]
    fn the_cpu_flag_takes_a_core_none_and_the_old_minus_one() {
        assert_eq!(parse_cpu_flag("2").map(|f| f.cpu), Ok(Some(2)));
        assert_eq!(
            parse_cpu_flag("none"),
            Ok(CpuFlag {
                cpu: None,
                deprecated: false
            })
        );
        assert_eq!(
            parse_cpu_flag("-1"),
            Ok(CpuFlag {
                cpu: None,
                deprecated: true
            })
        );
        assert!(parse_cpu_flag("-2").is_err());
        assert!(parse_cpu_flag("one").is_err());
        assert!(CPU_FLAG_DEPRECATED.to_string().contains("--cpu none"));
    }

    #[test]
    fn other_values_are_refused_with_their_key_and_line() {
        for (text, key) in [
            ("[service]\ncpu = -2\n", "service.cpu"),
            ("[service]\ncpu = \"all\"\n", "service.cpu"),
            (
                "[service]\ncpu_latency_limit_us = \"deep\"\n",
                "service.cpu_latency_limit_us",
            ),
            (
                "[service]\ncpu_latency_limit_us = 2000000\n",
                "service.cpu_latency_limit_us",
            ),
        ] {
            let e = TendondConfig::from_toml_str(text, "t.toml").unwrap_err();
            let want = format!("t.toml:2: `{key}`");
            assert!(e.to_string().starts_with(&want), "{text}: {e}");
        }
    }
}
