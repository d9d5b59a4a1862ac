//! What one run of the bridge moved, per service: printed every
//! `--log-every-s` and at exit, and written as JSON with `--json-summary`.

use std::time::{Duration, Instant};

use serde::Serialize;

use crate::crossing::Crossing;

/// The counts of one crossing service.
#[derive(Debug, Clone, Default, Serialize, PartialEq, Eq)]
pub struct ServiceCounts {
    /// The iceoryx2 service, `{instance}/tendon/{suffix}`.
    pub service: String,
    /// The Zenoh key it crosses on.
    pub key: String,
    /// Device: messages put to Zenoh. Remote: messages published locally.
    pub forwarded: u64,
    /// Remote: payloads refused (wrong size, too large, or a message that
    /// fails the reader's checks).
    pub rejected: u64,
    /// Remote: payloads lost because this side fell behind (queue full).
    pub dropped: u64,
    /// Failed puts or reads (device), failed local publishes (remote).
    pub errors: u64,
}

impl ServiceCounts {
    /// Nothing moved yet on `crossing` of `instance`.
    pub fn new(crossing: &Crossing, instance: &str) -> Self {
        Self {
            service: crossing.service_name(instance),
            key: crossing.key(instance),
            ..Self::default()
        }
    }
}

/// The whole run.
#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    pub side: &'static str,
    pub instance: String,
    pub services: Vec<ServiceCounts>,
}

impl Summary {
    /// The counts of one side's services.
    pub fn new(side: &'static str, instance: &str, services: Vec<ServiceCounts>) -> Self {
        Self {
            side,
            instance: instance.to_owned(),
            services,
        }
    }

    /// One line per service, for the log.
    pub fn lines(&self) -> String {
        self.services
            .iter()
            .map(|s| {
                format!(
                    "tendon-bridge {}: {} -> {}: forwarded {}, rejected {}, dropped {}, errors {}\n",
                    self.side, s.service, s.key, s.forwarded, s.rejected, s.dropped, s.errors
                )
            })
            .collect()
    }
}

/// When the counts are next printed while the bridge runs.
pub struct LogClock {
    every: Option<Duration>,
    last: Instant,
}

impl LogClock {
    /// Every `every`, or never.
    pub fn new(every: Option<Duration>) -> Self {
        Self {
            every,
            last: Instant::now(),
        }
    }

    /// Prints `summary()` if it is time to.
    pub fn tick(&mut self, summary: impl FnOnce() -> Summary) {
        if self.every.is_some_and(|every| self.last.elapsed() >= every) {
            self.last = Instant::now();
            eprint!("{}", summary().lines());
        }
    }
}
