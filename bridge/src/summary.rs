//! What one run of the bridge moved, per service: printed at exit and
//! written as JSON with `--json-summary`.

use serde::Serialize;

/// The counts of one crossing service.
#[derive(Debug, Clone, Default, Serialize, PartialEq, Eq)]
pub struct ServiceCounts {
    /// The iceoryx2 service, `{instance}/tendon/{suffix}`.
    pub service: String,
    /// The Zenoh key it crosses on.
    pub key: String,
    /// Device: messages put to Zenoh. Remote: messages published locally.
    pub forwarded: u64,
    /// Remote: payloads refused (wrong size) or dropped (queue full).
    pub rejected: u64,
    /// Failed puts (device) or local publishes (remote).
    pub errors: u64,
}

/// The whole run.
#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    pub side: &'static str,
    pub instance: String,
    pub services: Vec<ServiceCounts>,
}

impl Summary {
    /// One line per service, for the log.
    pub fn lines(&self) -> String {
        self.services
            .iter()
            .map(|s| {
                format!(
                    "tendon-bridge {}: {} -> {}: forwarded {}, rejected {}, errors {}\n",
                    self.side, s.service, s.key, s.forwarded, s.rejected, s.errors
                )
            })
            .collect()
    }
}
