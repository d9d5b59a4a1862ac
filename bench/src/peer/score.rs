//! The one cost every solver's controls are scored with: eq. (8) on a fine
//! RK4 rollout of the nonlinear force-form model (0.25 ms, the plant's step,
//! activation interpolated linearly between its 0.5 ms samples), with the
//! tendon force read at the collocation points, plus the largest excess over
//! the threshold anywhere on the rollout.
//!
//! A rollout rather than the collocation equations: it is what the plant
//! would do under the controls, it needs no solver of its own, and it favours
//! neither transcription (IPOPT's states satisfy the collocation equations
//! exactly, ours only to first order; both are judged by the same ODE).

use super::problem::{Instance, OcpSettings};
use super::rollout::fine_tendon_force;
use model::{ForceState, Model};

/// RK4 steps per activation sample of the scoring rollout.
pub const SUBSTEPS: usize = 2;

/// The cost of one control sequence on one instance.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Score {
    /// eq. (8): effort + rate + tracking.
    pub cost: f64,
    pub effort: f64,
    pub rate: f64,
    pub tracking: f64,
    /// Largest F_T on the rollout (every 0.25 ms).
    pub max_force_n: f64,
    /// max(0, max F_T − F_th).
    pub violation_n: f64,
}

/// Scores `controls_n` (clamped to the actuator box first) on `instance`.
pub fn score(model: &Model, ocp: &OcpSettings, instance: &Instance, controls_n: &[f64]) -> Score {
    let f0 = model.max_isometric_force_n;
    let m = ocp.collocation_per_zoh;
    let fine_per_zoh = (ocp.zoh_s / ocp.fine_dt_s).round() as usize;
    let fine_per_interval = fine_per_zoh / m;
    let controls: Vec<f64> = controls_n
        .iter()
        .map(|u| u.clamp(ocp.actuator_min_n, ocp.actuator_max_n))
        .collect();
    let forces = fine_tendon_force(
        model,
        &ForceState::from_array(instance.x0),
        &instance.activation_fine,
        ocp.fine_dt_s,
        SUBSTEPS,
        &controls,
        fine_per_zoh,
    );
    let mut effort = 0.0;
    let mut rate = 0.0;
    let mut previous = instance.applied_force_n;
    for &u in &controls {
        effort += ocp.w_actuator * (u / f0).powi(2);
        rate += ocp.w_actuator_rate * ((u - previous) / f0).powi(2);
        previous = u;
    }
    let intervals = controls.len() * m;
    let tracking = (1..=intervals)
        .map(|i| {
            let f = forces[i * fine_per_interval * SUBSTEPS];
            ocp.w_tracking / m as f64 * ((f - instance.desired_n[i]) / f0).powi(2)
        })
        .sum::<f64>();
    let max_force_n = forces[1..]
        .iter()
        .copied()
        .fold(f64::NEG_INFINITY, f64::max);
    Score {
        cost: effort + rate + tracking,
        effort,
        rate,
        tracking,
        max_force_n,
        violation_n: (max_force_n - ocp.threshold_n).max(0.0),
    }
}
