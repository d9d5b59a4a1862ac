//! How the plant advances its clock, and the clock and thread knobs it paces
//! with (they live in `rt`, shared with tendond and the benchmarks).

pub use rt::clock::{Readiness, Woke, now_ns, sleep_until_ns, wait_readable_until};
pub use rt::os::{allowed_cpus, lock_memory, pin_to_cpu, set_fifo, set_timer_slack_ns};

/// How the plant advances its clock.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "lowercase")]
pub enum Pacing {
    /// One sample every sample period of CLOCK_MONOTONIC, absolute deadlines.
    Realtime,
    /// As fast as the CPU allows; every decision tick waits for its command.
    Lockstep,
}
