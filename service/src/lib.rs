//! The parts of tendond that other programs and the fuzz targets reach
//! without a daemon: its configuration file and the checks of it, the
//! live-parameter service's clients (`live`), and how the controller's mode
//! goes on the wire.

pub mod config;
#[doc(hidden)]
pub mod fuzzing;
pub mod live;
pub mod wire_mode;
