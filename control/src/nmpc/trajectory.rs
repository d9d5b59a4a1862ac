//! The linearisation point of a QP iteration: the inner model simulated under
//! the current control guess, with f(x̄, a, 0) and ∂f/∂x at every collocation
//! point and at every Hermite–Simpson midpoint.

use super::actuator::{self, StageActuator};
use model::{ActuatorParams, ForceState, Model};

/// The rollout integrates with RK4 steps no longer than this: the fibre's
/// time constant near zero activation is about 1.5 ms, and explicit RK4 is
/// only stable up to about 2.8 time constants.
pub const MAX_ROLLOUT_STEP_S: f64 = 0.00125;

/// f(x, a, 0) and ∂f/∂x at one point.
#[derive(Debug, Clone, Copy, Default)]
pub struct PointLinearisation {
    pub state: [f64; 3],
    pub rate: [f64; 3],
    /// Row-major ∂f/∂x.
    pub jacobian: [[f64; 3]; 3],
}

/// Nominal trajectory and its Jacobians at the collocation points.
#[derive(Debug, Clone)]
pub struct Linearisation {
    pub model: Model,
    /// Collocation interval h.
    pub h_s: f64,
    /// Predictor steps per collocation interval, and per rollout step.
    fine_per_interval: usize,
    fine_per_rollout_step: usize,
    fine_dt_s: f64,
    /// The actuator the rollout steps and the defects read a(t) from.
    actuator: StageActuator,
    /// Points i = 0..=K.
    pub nodes: Vec<PointLinearisation>,
    /// Hermite–Simpson midpoints i + ½, i = 0..K−1.
    pub midpoints: Vec<PointLinearisation>,
}

impl Linearisation {
    /// `fine_dt_s` is the step of the activation trajectory given to
    /// `linearise`; `collocation_per_zoh` intervals make one stage.
    pub fn new(
        model: Model,
        max_intervals: usize,
        h_s: f64,
        fine_dt_s: f64,
        collocation_per_zoh: usize,
        actuator: &ActuatorParams,
    ) -> Self {
        let fine_per_interval = (h_s / fine_dt_s).round() as usize;
        let fine_per_rollout_step = (1..=fine_per_interval)
            .rev()
            .find(|d| {
                fine_per_interval.is_multiple_of(*d)
                    && *d as f64 * fine_dt_s <= MAX_ROLLOUT_STEP_S + 1e-12
            })
            .unwrap_or(1);
        let rollout_per_stage = collocation_per_zoh * fine_per_interval / fine_per_rollout_step;
        Self {
            model,
            h_s,
            fine_per_interval,
            fine_per_rollout_step,
            fine_dt_s,
            actuator: StageActuator::new(
                actuator,
                h_s * collocation_per_zoh as f64,
                collocation_per_zoh,
                rollout_per_stage,
            ),
            nodes: vec![PointLinearisation::default(); max_intervals + 1],
            midpoints: vec![PointLinearisation::default(); max_intervals],
        }
    }

    /// Predictor steps per collocation interval.
    pub fn fine_per_interval(&self) -> usize {
        self.fine_per_interval
    }

    pub fn actuator(&self) -> &StageActuator {
        &self.actuator
    }

    /// Simulates from x0 with the ZOH commands `controls_n` (M intervals
    /// each) through the actuator, from the applied force `applied_n` and
    /// the command `last_command_n` held before the first, by RK4, and
    /// linearises at every collocation point and midpoint. `activation` is
    /// sampled every `fine_dt_s` from now.
    pub fn linearise(
        &mut self,
        x0: &ForceState<f64>,
        activation: &[f64],
        controls_n: &[f64],
        (applied_n, last_command_n): (f64, f64),
        collocation_per_zoh: usize,
    ) {
        let intervals = controls_n.len() * collocation_per_zoh;
        let m = &self.model;
        let step = self.fine_per_rollout_step;
        let per_interval = self.fine_per_interval / step;
        let dt = step as f64 * self.fine_dt_s;
        let ideal = self.actuator.is_ideal();
        let mut x = *x0;
        let mut stage = [applied_n, last_command_n, 0.0];
        for i in 0..=intervals {
            let fine = i * self.fine_per_interval;
            self.nodes[i] = linearise_at(m, &x, activation[fine]);
            if i == intervals {
                break;
            }
            let (j, q) = (i / collocation_per_zoh, i % collocation_per_zoh);
            stage[2] = controls_n[j];
            for (n, k) in (fine..fine + self.fine_per_interval)
                .step_by(step)
                .enumerate()
            {
                let force = if ideal {
                    controls_n[j]
                } else {
                    actuator::force_n(&self.actuator.rollout(q * per_interval + n), stage)
                };
                let (a0, a1) = (activation[k], activation[k + step]);
                x = m.force_rk4_step(&x, (a0, 0.5 * (a0 + a1), a1), force, dt);
            }
            if q + 1 == collocation_per_zoh {
                stage = [
                    actuator::force_n(&self.actuator.end(), stage),
                    controls_n[j],
                    0.0,
                ];
            }
        }
        self.linearise_midpoints(activation, intervals);
    }

    /// Linearises at `state_at(i)` for the points i = 1..=`intervals` (x_0 stays
    /// where [`Self::linearise`] put it): a QP's collocation states, so that the
    /// next QP is a Newton step on the Hermite–Simpson NLP itself rather than
    /// on a rollout that the collocation defects do not reproduce exactly.
    pub fn linearise_at_states(
        &mut self,
        activation: &[f64],
        intervals: usize,
        state_at: impl Fn(usize) -> [f64; 3],
    ) {
        for i in 1..=intervals {
            let fine = i * self.fine_per_interval;
            let x = ForceState::from_array(state_at(i));
            self.nodes[i] = linearise_at(&self.model, &x, activation[fine]);
        }
        self.linearise_midpoints(activation, intervals);
    }

    /// Hermite–Simpson midpoints: x_mid = (x_i + x_{i+1})/2 + h/8 (f_i − f_{i+1}).
    fn linearise_midpoints(&mut self, activation: &[f64], intervals: usize) {
        let m = &self.model;
        let h = self.h_s;
        for i in 0..intervals {
            let (a, b) = (&self.nodes[i], &self.nodes[i + 1]);
            let mid: [f64; 3] = std::array::from_fn(|r| {
                0.5 * (a.state[r] + b.state[r]) + h / 8.0 * (a.rate[r] - b.rate[r])
            });
            let fine = i * self.fine_per_interval + self.fine_per_interval / 2;
            self.midpoints[i] = linearise_at(m, &ForceState::from_array(mid), activation[fine]);
        }
    }

    pub fn is_finite(&self, intervals: usize) -> bool {
        let ok = |p: &PointLinearisation| {
            p.state
                .iter()
                .chain(&p.rate)
                .chain(p.jacobian.iter().flatten())
                .all(|v| v.is_finite())
        };
        self.nodes[..=intervals].iter().all(ok) && self.midpoints[..intervals].iter().all(ok)
    }
}

/// f(x, a, 0) and ∂f/∂x, in one hand-derived pass of the model.
fn linearise_at(m: &Model, x: &ForceState<f64>, activation: f64) -> PointLinearisation {
    let (rate, jacobian) = m.force_linearisation(x, activation);
    PointLinearisation {
        state: x.to_array(),
        rate,
        jacobian,
    }
}
