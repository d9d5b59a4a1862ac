//! The side-by-side comparison with CasADi + IPOPT (`tendon-peer`, `bench/peer/`).
//!
//! `export` runs closed loops with the NMPC, writes every triggered problem
//! (x0, activation, desired force, applied force, horizon, warm start, all
//! weights, bounds and model constants) for the peer script, and times our
//! `Nmpc::solve` on each with the warm start it had in the loop. `report`
//! scores every solver's controls with one cost ([`score`]) and tabulates
//! costs, gaps, times and ratios.

pub mod capture;
pub mod problem;
pub mod report;
pub mod rollout;
pub mod score;
