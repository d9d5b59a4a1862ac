//! The desired tendon force over the horizon (the paper's eq. 10 and Fig. 3).

use crate::DesiredStrategy;

/// Fills `desired` from the predicted profile `predicted` (index 0 = now, so
/// `predicted[0]` is F_k). With the scaled strategy, the profile up to its
/// peak j* is scaled about F_k so that the peak meets the threshold, and is
/// the threshold after it; with the clipped one it is min(F_fut, F_th).
pub fn desired_force_profile(
    predicted: &[f64],
    threshold_n: f64,
    strategy: DesiredStrategy,
    desired: &mut [f64],
) {
    debug_assert_eq!(predicted.len(), desired.len());
    if predicted.is_empty() {
        return;
    }
    match strategy {
        DesiredStrategy::Clipped => {
            for (d, p) in desired.iter_mut().zip(predicted) {
                *d = p.min(threshold_n);
            }
        }
        DesiredStrategy::Scaled => {
            let current = predicted[0];
            let (peak_index, peak) = predicted.iter().copied().enumerate().fold(
                (0, f64::NEG_INFINITY),
                |best, (j, f)| {
                    if f > best.1 { (j, f) } else { best }
                },
            );
            let rise = peak - current;
            for (j, (d, p)) in desired.iter_mut().zip(predicted).enumerate() {
                *d = if j > peak_index || rise <= 1e-9 {
                    threshold_n
                } else {
                    // eq. (10)
                    current + (threshold_n - current) / rise * (p - current)
                };
            }
        }
    }
}
