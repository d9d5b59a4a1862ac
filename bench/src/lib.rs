//! Benchmarks of the project beyond the criterion micro-benchmarks: the
//! side-by-side comparison with CasADi + IPOPT (`tendon-peer`) and the
//! multi-process latency benchmark (`tendon-latency`).

pub mod latency;
pub mod peer;
pub mod timed;
