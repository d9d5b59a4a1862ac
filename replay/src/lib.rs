//! The recording reader of `tendon-replay`, for the fuzz targets and tests:
//! the binary's daemon and session stay in the binary.

#![deny(unsafe_code)]

#[doc(hidden)]
pub mod fuzzing;
pub mod recording;
