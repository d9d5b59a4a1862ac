// Each test file takes the constants it needs.
#![allow(dead_code)]
//! The reference subject of spec/MODEL.md, transcribed from the spec and not
//! read from `model`: the replay drives its own plant with it, and the
//! calibration tests scale it into the subjects they must recover, so both
//! judge the program against the spec's numbers.

/// Body mass (kg), lever ratio r and gravity (m/s²).
pub const MASS_KG: f64 = 35.0;
pub const R: f64 = 1.0 / 3.0;
pub const G: f64 = 9.81;
/// Peak isometric force (N) and tendon slack length (m).
pub const F0: f64 = 4000.0;
pub const L_TS: f64 = 0.2937;
/// The tendon's toe region: scale, exponent and the strain where it ends.
pub const A_T: f64 = 0.05821;
pub const K_T: f64 = 129.0;
pub const EPS_TOE: f64 = 0.0123;
