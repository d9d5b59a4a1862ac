//! The parts of tendond that other programs and the fuzz targets reach
//! without a daemon: its configuration file and the checks of it, and how
//! the controller's mode goes on the wire.

pub mod config;
#[doc(hidden)]
pub mod fuzzing;
pub mod wire_mode;
