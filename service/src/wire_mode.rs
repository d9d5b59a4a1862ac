//! The controller's mode on the wire: the `wire` crate's one mapping, which
//! the simulator's recorded runs share.

pub use wire::{command_mode, status_byte};
