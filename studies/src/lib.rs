//! The lab work on the plant, apart from the plant process: the unassisted
//! grid sweep (the paper's Fig. 5a), the model validation, the paper's whole
//! reproduction with its tables, the figures and their font, and the
//! `tendon-demo` supervisor. Everything here runs `plant-sim`'s offline loop
//! many times; none of it is linked into the real-time processes.
//!
//! `cli` is the thin shell of the `tendon-study` binary.

pub mod cli;
/// The figures' font and plot primitives, from the `figure` crate.
pub use figure::{font, plot};
pub mod markdown;
pub mod reproduce;
pub mod sweep;
pub mod validate;
