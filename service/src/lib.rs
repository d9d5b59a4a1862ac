//! The parts of tendond that other programs and the fuzz targets reach
//! without a daemon: its configuration file and the checks of it.

pub mod config;
#[doc(hidden)]
pub mod fuzzing;
