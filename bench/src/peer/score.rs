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
    let f0 = model.max_isometric_force_n();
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

#[cfg(test)]
mod tests {
    use super::super::problem::{Instance, OcpSettings};
    use super::*;
    use model::Params;

    /// A hopping instance: rest, then activation rising to 0.6 over 150 ms.
    fn instance(model: &Model, steps: usize) -> (OcpSettings, Instance) {
        let x0 = model.force_state_of(&model.static_equilibrium()).to_array();
        let activation_fine: Vec<f64> = (0..=300).map(|k| 0.6 * k as f64 / 300.0).collect();
        let ocp = OcpSettings {
            zoh_s: 0.01,
            collocation_per_zoh: 2,
            interval_s: 0.005,
            fine_dt_s: 0.0005,
            threshold_n: 3000.0,
            actuator_min_n: 0.0,
            actuator_max_n: 1500.0,
            w_actuator: 1e-3,
            w_actuator_rate: 1e-4,
            w_tracking: 1.0,
            slack_penalty_per_n: 1.0,
        };
        let k = steps * 2;
        let inst = Instance {
            id: 0,
            amplitude: 1.0,
            period_s: 0.75,
            t_s: 0.0,
            steps,
            x0,
            activation_fine,
            activation_nodes: Vec::new(),
            activation_midpoints: Vec::new(),
            desired_n: vec![x0[0]; k + 1],
            applied_force_n: 400.0,
            warm_start_n: Vec::new(),
            warm_start_states: Vec::new(),
            unassisted_states: Vec::new(),
            model_check: Vec::new(),
        };
        (ocp, inst)
    }

    #[test]
    fn effort_and_rate_terms_are_eq_8() {
        let model = Model::new(&Params::default());
        let (ocp, inst) = instance(&model, 10);
        let s = score(&model, &ocp, &inst, &[400.0; 10]);
        assert!((s.effort - 10.0 * 1e-3 * 0.01).abs() < 1e-15);
        assert_eq!(s.rate, 0.0);
        // Out-of-box controls are clamped before scoring.
        let clamped = score(&model, &ocp, &inst, &[2000.0; 10]);
        let at_max = score(&model, &ocp, &inst, &[1500.0; 10]);
        assert_eq!(clamped, at_max);
        assert!((s.cost - (s.effort + s.rate + s.tracking)).abs() < 1e-15);
    }

    #[test]
    fn the_scoring_rollout_agrees_with_the_guess_rollout_at_the_nodes() {
        let model = Model::new(&Params::default());
        let (ocp, inst) = instance(&model, 15);
        let controls = [
            0.0, 100.0, 300.0, 500.0, 500.0, 400.0, 300.0, 200.0, 100.0, 0.0, 0.0, 0.0, 0.0, 0.0,
            0.0,
        ];
        let x0 = ForceState::from_array(inst.x0);
        let fine = fine_tendon_force(
            &model,
            &x0,
            &inst.activation_fine,
            ocp.fine_dt_s,
            SUBSTEPS,
            &controls,
            20,
        );
        let coarse = super::super::rollout::states_at(
            &model,
            &x0,
            &inst.activation_fine,
            0.0005,
            &controls,
            2,
            10,
        );
        for (i, (x, _)) in coarse.iter().enumerate() {
            let f = fine[i * 10 * SUBSTEPS];
            assert!(
                (f - x.tendon_force_n).abs() < 1.0,
                "node {i}: {f} vs {}",
                x.tendon_force_n
            );
        }
    }
}
