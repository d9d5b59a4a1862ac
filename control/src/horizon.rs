//! Adaptive horizon, the paper's eq. (9).

/// N = ⌊clamp(t*, horizon_min, horizon_max) / ZOH⌋ with t* the time of the predicted peak.
pub fn choose_horizon(
    peak_after_s: f64,
    horizon_min_s: f64,
    horizon_max_s: f64,
    zoh_s: f64,
) -> usize {
    let horizon = crate::bounded(peak_after_s, horizon_min_s, horizon_max_s);
    // The small tolerance keeps 0.1 / 0.01 from flooring to 9.
    ((horizon / zoh_s) + 1e-9).floor() as usize
}
