//! The plant side of the project: the hopping person and the exoskeleton,
//! simulated with the `model` crate.
//!
//! The library holds what later runs reuse (the lockstep simulation loop, the
//! grid sweep, the model validation, figures); `cli` is the thin shell of the
//! `plant-sim` binary.

pub mod cli;
pub mod closed_loop;
pub mod font;
pub mod person;
pub mod plot;
pub mod reproduce;
pub mod run;
pub mod simulate;
pub mod supervise;
pub mod sweep;
pub mod trace;
pub mod validate;
