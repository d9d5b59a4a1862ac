//! The targets of a triggered update: the horizon (eq. 9) and the desired
//! tendon force at the collocation points (eq. 10), in buffers sized once.

use crate::{Command, ControllerConfig, Prediction, choose_horizon, desired_force_profile};

#[derive(Debug)]
pub(super) struct Targets {
    /// Predictor steps per collocation interval.
    steps_per_node: usize,
    predicted_at_nodes_n: Vec<f64>,
    desired_n: Vec<f64>,
}

impl Targets {
    /// Room for `max_nodes` collocation points, `steps_per_node` predictor
    /// steps apart.
    pub(super) fn new(steps_per_node: usize, max_nodes: usize) -> Self {
        Self {
            steps_per_node,
            predicted_at_nodes_n: vec![0.0; max_nodes],
            desired_n: vec![0.0; max_nodes],
        }
    }

    /// The desired force at the points of the last `plan` (of `nodes` points).
    pub(super) fn desired_n(&self, nodes: usize) -> &[f64] {
        &self.desired_n[..nodes]
    }

    /// Horizon and desired profile of a triggered update; the command's
    /// common part and the PD's error one ZOH period ahead.
    pub(super) fn plan(
        &mut self,
        config: &ControllerConfig,
        prediction: &Prediction,
        peak_n: f64,
        peak_after_s: f64,
    ) -> (Command, f64) {
        let limits = &config.limits;
        let horizon_steps = choose_horizon(
            peak_after_s,
            limits.horizon_min_s,
            limits.horizon_max_s,
            limits.zoh_s,
        );
        let m = config.nmpc.collocation_per_zoh;
        let nodes = horizon_steps * m + 1;
        let predicted = &prediction.tendon_force_n;
        for j in 0..nodes {
            self.predicted_at_nodes_n[j] = predicted[j * self.steps_per_node];
        }
        desired_force_profile(
            &self.predicted_at_nodes_n[..nodes],
            config.planning_threshold_n(),
            config.desired,
            &mut self.desired_n[..nodes],
        );
        let base = Command {
            triggered: true,
            horizon_steps: horizon_steps as u32,
            predicted_peak_n: peak_n,
            predicted_peak_after_s: peak_after_s,
            ..Command::default()
        };
        (base, self.predicted_at_nodes_n[m] - self.desired_n[m])
    }
}
