//! The plant side of the project: the hopping person and the exoskeleton,
//! simulated with the `model` crate.
//!
//! The library holds the plant process (`run`, `plant-sim run`) and the
//! one-condition offline loop (`simulate`, `closed_loop`) that the studies
//! crate runs many times; `cli` is the thin shell of the `plant-sim` binary.

pub mod cli;
pub mod closed_loop;
pub mod emg;
#[doc(hidden)]
pub mod fuzzing;
pub mod person;
pub mod run;
pub mod session;
pub mod simulate;
pub mod trace;
