//! The real-time shell that `tendond`, `plant-sim run` and the benchmarks
//! share: no physics, no IPC, only what a periodic thread needs from Linux.
//!
//! | module | what |
//! |---|---|
//! | [`clock`] | CLOCK_MONOTONIC, absolute sleeps, waits with a deadline |
//! | [`os`] | the syscalls: pinning, SCHED_FIFO, timer slack, memory locking, the signal mask, a prefaulted stack |
//! | [`thread`] | the same steps as reported outcomes, for a thread's setup report |
//! | [`cpu_latency`] | the PM QoS request that keeps idle cores awake |
//! | [`signals`] | SIGINT/SIGTERM/SIGUSR1 as flags |
//! | [`histograms`] | latency histograms per stage and their `.hgrm` files |
//! | [`monitor`] | the stall monitor: a thread that sees its own wake-up lateness |

pub mod clock;
pub mod cpu_latency;
pub mod histograms;
pub mod monitor;
pub mod os;
pub mod signals;
pub mod thread;

pub use cpu_latency::{CpuLatencyRequest, request_cpu_latency};
pub use thread::{
    Outcome, RtReport, ThreadSetup, block_process_signals, lock_all_memory, pin_current_thread,
    prefault_stack, set_fifo, set_timer_slack, sleep_ns,
};
