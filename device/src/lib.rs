//! The device side of the tendon protocol: what an exoskeleton driver embeds
//! to talk to `tendond`. It knows no physics: the driver measures, the link
//! stamps, sequences and marks the decision ticks, and it answers "what force
//! now?" with the held command (ZOH), the deadline of every tick, the ramp to
//! zero after `lost_after_misses` consecutive misses, and command validation
//! (a non-finite or out-of-range command is refused and zero applied).
//!
//! [`DeviceCore`] decides, with time injected (no clock, no IPC: unit-tested
//! without processes); [`DeviceLink`] wraps it with CLOCK_MONOTONIC and
//! iceoryx2. Nothing is allocated per sample.
//!
//! ```no_run
//! use device::{DeviceLink, LinkConfig, LinkStatus, Measurement};
//! use protocol::IpcOptions;
//! # fn read_bus() -> Measurement { Measurement::default() }
//! # fn write_bus(_force_n: f64) {}
//! # fn sleep_to_next_millisecond() {}
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let mut link = DeviceLink::open("my-driver", "default", &IpcOptions::from_env(),
//!                                 LinkConfig::default())?;
//! for _ in 0..10_000 {
//!     link.publish(&read_bus())?;        // every millisecond
//!     write_bus(link.force_now());       // held command, ramp or zero
//!     while let Some(event) = link.next_event() {
//!         eprintln!("{event:?}");        // controller lost, at zero, resumed
//!     }
//!     sleep_to_next_millisecond();
//! }
//! assert!(matches!(link.status(), LinkStatus::Active | LinkStatus::Lost { .. }
//!                                 | LinkStatus::WaitingForController));
//! println!("{} misses", link.counters().misses);
//! # Ok(()) }
//! ```
#![deny(unsafe_code)]

pub mod check;
pub mod config_check;
pub mod core;
pub mod counters;
/// The raw EMG envelope chain (DEVICE.md), a crate of its own so that the
/// recording reader runs it without this crate's IPC.
pub use emg_envelope as emg;
pub mod gate;
pub mod link;
pub mod slew;
pub mod watchdog;

pub use crate::core::{
    CommandOutcome, DEFAULT_SLEW_LIMIT_N_PER_S, DeviceCore, Ignored, LinkConfig, LinkCounters,
    LinkStatus, Measurement, REJECT_REASONS,
};
pub use check::{CheckMeasurement, MeasurementError};
pub use config_check::{LinkConfigError, MAX_CONFIG_SPAN_NS};
pub use emg::{Envelope, EnvelopeError, EnvelopeSettings};
pub use gate::{PUBLISHER_REFUSAL_REASONS, PublisherGate, Refusal, Verdict};
pub use link::{DeviceLink, TickStamp};
pub use slew::SlewLimiter;
pub use watchdog::{Event, Miss, Resolution, Tick, WatchConfig, Watchdog};
