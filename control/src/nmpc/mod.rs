//! The NMPC of the paper's section II.B.2: eq. (8) over the adaptive horizon,
//! dynamics by Hermite–Simpson direct collocation as equality constraints,
//! the tendon-force bound at every collocation point and midpoint (softened
//! by one exactly penalised slack), the actuator force boxed; solved as a
//! sequential-QP real-time iteration with Clarabel.
//!
//! Each QP iteration re-simulates the inner model under the current control
//! guess (so the linearisation point is a dynamically consistent trajectory),
//! linearises the collocation defects there with exact Jacobians (dual
//! numbers), and solves the sparse QP whose pattern was built once per horizon
//! length. The first guess is the previous plan shifted by one period.

mod qp;
mod trajectory;

use crate::{ConfigError, ControllerConfig};
use model::{ForceState, Model};
use qp::HorizonQp;
use trajectory::Linearisation;

/// The answer of one NMPC solve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NmpcSolution {
    /// F_ac,0, the first move.
    pub actuator_force_n: f64,
    pub qp_iterations: u32,
    pub interior_point_iterations: u32,
    /// How far above the threshold the plan predicts the tendon force (slack × F0).
    pub max_violation_n: f64,
}

/// Why an NMPC solve gave no usable answer.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum NmpcError {
    #[error("QP solver ended with status {0}")]
    Solver(&'static str),
    #[error("the linearisation is not finite")]
    NonFinite,
    #[error("no QP for a horizon of {0} steps")]
    Horizon(usize),
}

/// The NMPC with its preallocated workspace.
#[derive(Debug)]
pub struct Nmpc {
    collocation_per_zoh: usize,
    qp_iterations: usize,
    actuator_min_n: f64,
    actuator_max_n: f64,
    min_steps: usize,
    /// One QP per horizon length, index N − min_steps.
    qps: Vec<HorizonQp>,
    linearisation: Linearisation,
    /// Current control guess (N), then the plan.
    guess_n: Vec<f64>,
    plan_n: Vec<f64>,
    plan_len: usize,
    /// Index of the plan entry that applies at the current update.
    plan_now: usize,
}

impl Nmpc {
    /// Builds the QPs of every horizon from `horizon_min` to `max_steps` periods.
    /// `fine_dt_s` is the step of the activation trajectories `solve` is given.
    pub fn new(
        model: &Model,
        config: &ControllerConfig,
        max_steps: usize,
        fine_dt_s: f64,
    ) -> Result<Self, ConfigError> {
        let limits = &config.limits;
        let m = config.nmpc.collocation_per_zoh;
        let min_steps = crate::choose_horizon(
            limits.horizon_min_s,
            limits.horizon_min_s,
            limits.horizon_max_s,
            limits.zoh_s,
        );
        config.validate()?;
        let h = limits.zoh_s / m as f64;
        let mut qps = Vec::new();
        for steps in min_steps..=max_steps {
            qps.push(HorizonQp::new(model, config, steps, h).map_err(|_| {
                ConfigError::Invalid {
                    key: "nmpc".to_owned(),
                    value: steps as f64,
                    rule: "the QP solver rejected the problem setup",
                }
            })?);
        }
        Ok(Self {
            collocation_per_zoh: m,
            qp_iterations: config.nmpc.qp_iterations,
            actuator_min_n: limits.actuator_min_n,
            actuator_max_n: limits.actuator_max_n,
            min_steps,
            qps,
            linearisation: Linearisation::new(model.clone(), max_steps * m, h, fine_dt_s),
            guess_n: vec![0.0; max_steps],
            plan_n: vec![0.0; max_steps],
            plan_len: 0,
            plan_now: 0,
        })
    }

    /// Drops the plan: the next solve starts from zero assistance.
    pub fn forget_plan(&mut self) {
        self.plan_len = 0;
        self.plan_now = 0;
    }

    /// The previous plan shifted by one more period, while it lasts.
    pub fn next_planned_force_n(&mut self) -> Option<f64> {
        if self.plan_len == 0 {
            return None;
        }
        self.plan_now += 1;
        (self.plan_now < self.plan_len).then(|| self.plan_n[self.plan_now])
    }

    /// The last plan, from the entry that applies now.
    pub fn plan_n(&self) -> &[f64] {
        &self.plan_n[self.plan_now.min(self.plan_len)..self.plan_len]
    }

    /// Solves eq. (8) from `x0` over `steps` ZOH periods. `activation` is
    /// sampled every `fine_dt_s` from now over the horizon; `desired_n` is
    /// given at the steps·M + 1 collocation points (index 0 = now).
    pub fn solve(
        &mut self,
        x0: &ForceState<f64>,
        activation: &[f64],
        desired_n: &[f64],
        applied_force_n: f64,
        steps: usize,
    ) -> Result<NmpcSolution, NmpcError> {
        let qp_index = steps
            .checked_sub(self.min_steps)
            .filter(|i| *i < self.qps.len())
            .ok_or(NmpcError::Horizon(steps))?;
        let intervals = steps * self.collocation_per_zoh;
        if desired_n.len() != intervals + 1
            || activation.len() < intervals * self.linearisation.fine_per_interval() + 1
        {
            return Err(NmpcError::Horizon(steps));
        }

        // Warm start: the previous plan shifted by one period, its last move held.
        let shifted_from = if self.plan_len > 0 {
            self.plan_now + 1
        } else {
            usize::MAX
        };
        for j in 0..steps {
            self.guess_n[j] = if shifted_from < self.plan_len {
                self.plan_n[(shifted_from + j).min(self.plan_len - 1)]
            } else if self.plan_len > 0 {
                self.plan_n[self.plan_len - 1]
            } else {
                0.0
            };
        }

        let qp = &mut self.qps[qp_index];
        let mut interior_point_iterations = 0;
        let mut max_violation_n = 0.0;
        for _ in 0..self.qp_iterations {
            self.linearisation.linearise(
                x0,
                activation,
                &self.guess_n[..steps],
                self.collocation_per_zoh,
            );
            if !self.linearisation.is_finite(intervals) {
                return Err(NmpcError::NonFinite);
            }
            let result = qp.solve(&self.linearisation, x0, desired_n, applied_force_n)?;
            interior_point_iterations += result.iterations;
            max_violation_n = result.slack_n;
            for (g, u) in self.guess_n[..steps].iter_mut().zip(qp.actuator_forces_n()) {
                *g = crate::bounded(*u, self.actuator_min_n, self.actuator_max_n);
            }
        }
        self.plan_n[..steps].copy_from_slice(&self.guess_n[..steps]);
        self.plan_len = steps;
        self.plan_now = 0;
        Ok(NmpcSolution {
            actuator_force_n: self.plan_n[0],
            qp_iterations: self.qp_iterations as u32,
            interior_point_iterations,
            max_violation_n,
        })
    }
}
