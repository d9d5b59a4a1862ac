//! Live parameters: `tendond set KEY=VALUE…` and `tendond get [KEY…]` change
//! and read the settings of a running daemon over the iceoryx2
//! request-response service `{instance}/tendon/params`.
//!
//! A change is checked against a copy of the settings in force by the
//! configuration file's own rules ([`keys`]), its controller is built on the
//! housekeeping thread ([`server`]) and handed to the control thread, which
//! swaps it in before the update of the next decision tick ([`handoff`]);
//! the old controller comes back to be dropped off the control thread, and
//! that return is the acknowledgement, with the tick.

pub mod handoff;
pub mod server;

pub use handoff::LoopEnd;
pub use server::{Server, ServerSetup};
pub use service::live::{InForce, LiveError, client, keys, messages, open_service};
