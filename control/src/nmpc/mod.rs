//! The NMPC of the paper's section II.B.2: eq. (8) over the adaptive horizon,
//! dynamics by Hermite–Simpson direct collocation as equality constraints,
//! the tendon-force bound at every collocation point and midpoint (softened
//! by one exactly penalised slack), the actuator force boxed; solved as a
//! sequential-QP real-time iteration, each QP by the structure-exploiting
//! interior point of [`riccati`] (Clarabel as the fallback) or by Clarabel.
//!
//! Each QP iteration re-simulates the inner model under the current control
//! guess (so the linearisation point is a dynamically consistent trajectory),
//! linearises the collocation defects there with exact, hand-derived
//! Jacobians of the force form (tested against dual numbers), and solves the sparse QP whose pattern was built once per horizon
//! length. The first guess is the previous plan shifted by one period.

pub mod actuator;
#[cfg(test)]
mod agreement;
mod defects;
mod qp;
mod qp_pattern;
pub mod riccati;
mod stages;
mod trajectory;

use crate::{ConfigError, ControllerConfig, QpSolver, UpdatePhase};
use defects::Transcription;
use model::{ForceState, Model};
use qp::{HorizonQp, QpResult};
use riccati::RiccatiSolver;
use stages::StageQp;
use trajectory::Linearisation;

/// The answer of one NMPC solve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NmpcSolution {
    /// F_ac,0, the first move.
    pub actuator_force_n: f64,
    pub qp_iterations: u32,
    pub interior_point_iterations: u32,
    /// How far above the QP's bound, F_th − [`BOUND_BACKOFF_N`], the plan
    /// predicts the tendon force (slack × F0).
    pub max_violation_n: f64,
    /// QP solves of this update that the structured solver failed and Clarabel answered.
    pub qp_fallbacks: u32,
}

/// The data of one NMPC solve: eq. (8) from `x0` over `steps` ZOH periods.
#[derive(Debug, Clone, Copy)]
pub struct NmpcProblem<'a> {
    pub x0: &'a ForceState<f64>,
    /// Sampled every `fine_dt_s` from now over the horizon.
    pub activation: &'a [f64],
    /// At the steps·M + 1 collocation points (index 0 = now).
    pub desired_n: &'a [f64],
    /// a_0, the actuator force the plant applies now (measured).
    pub applied_force_n: f64,
    /// u_{−1}, the command the controller sent last: the actuator's target
    /// until its delay has passed.
    pub last_command_n: f64,
    pub steps: usize,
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

/// The interior-point tolerance of every QP but the last (unless `qp_tolerance`
/// is looser): its answer is only the next linearisation point, and the
/// last QP corrects what this one leaves. 1e-3 (was 1e-5) saves two of the
/// first QP's six interior-point iterations at the median and leaves the
/// cost gap to the NLP's optimum where it was (docs/lab/2026-12-17-b6-warm-second-qp.md).
const LINEARISATION_POINT_TOLERANCE: f64 = 1e-3;

/// A QP after the first starts its interior point from the previous QP's
/// slacks and multipliers, each lifted to at least this fraction of the
/// mean complementarity s·λ the previous QP ended with: the two QPs of an
/// update differ by one relinearisation, so the previous active set is
/// nearly right, and μ starts a little above where the first QP stopped.
/// A fixed floor (10⁻⁴ of F0) sat above that μ and cost the second QP one
/// to two more iterations, most with a lagging actuator, whose rate rows
/// are active (docs/qp-solver.md, "The structured solver").
const WARM_START_CENTRING: f64 = 0.1;

/// The least a warm-started slack or multiplier starts at (units of F0),
/// so that none starts at zero.
const WARM_START_MIN: f64 = 1e-9;

/// The QP bounds the tendon force at F_th minus this: the bound holds at the
/// collocation points and midpoints (every 2.5 ms), and the plant's force,
/// integrated every 0.25 ms, rises up to 1.1 N above them between the points
/// on Table I's grid and between its conditions (docs/qp-solver.md, "The
/// bound between the collocation points").
pub const BOUND_BACKOFF_N: f64 = 1.5;

/// (a_0, u_{−1}): the applied force now and the command the actuator
/// follows until its delay has passed. Under the ideal belief the applied
/// force is the last command, and the measured one is taken for both.
type ActuatorStart = (f64, f64);

/// Which backend answered a QP: its solution is where the next one linearises.
#[derive(Debug, Clone, Copy)]
enum Backend {
    Structured,
    Clarabel(usize),
}

/// The NMPC with its preallocated workspace.
#[derive(Debug)]
pub struct Nmpc {
    collocation_per_zoh: usize,
    qp_iterations: usize,
    /// The last QP's interior-point tolerance.
    qp_tolerance: f64,
    actuator_min_n: f64,
    actuator_max_n: f64,
    min_steps: usize,
    transcription: Transcription,
    /// One Clarabel QP per horizon length, index N − min_steps.
    qps: Vec<HorizonQp>,
    /// The structured backend, when selected: the stage QP and its solver.
    structured: Option<(StageQp, RiccatiSolver)>,
    linearisation: Linearisation,
    /// Current control guess (N), then the plan.
    guess_n: Vec<f64>,
    plan_n: Vec<f64>,
    plan_len: usize,
    /// Index of the plan entry that applies at the current update.
    plan_now: usize,
    /// The last QP's data (x0, F_des, actuator start, steps), for the backends' agreement test.
    #[cfg(test)]
    last_problem: Option<(ForceState<f64>, Vec<f64>, ActuatorStart, usize)>,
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
        let f0 = model.max_isometric_force_n();
        let r = model.lever_ratio();
        let transcription = Transcription {
            scale: [f0, model.optimal_fiber_length_m(), model.max_velocity_mps()],
            h_s: h,
            threshold_n: limits.threshold_n - BOUND_BACKOFF_N,
            input_gain: h * r * r / model.mass_kg() * f0 / model.max_velocity_mps(),
        };
        let linearisation = Linearisation::new(
            model.clone(),
            max_steps * m,
            h,
            fine_dt_s,
            m,
            &config.actuator,
        );
        let mut qps = Vec::new();
        for steps in min_steps..=max_steps {
            let actuator = linearisation.actuator();
            qps.push(
                HorizonQp::new(transcription, config, actuator, steps).map_err(|_| {
                    ConfigError::Invalid {
                        key: "nmpc".to_owned(),
                        value: steps as f64,
                        rule: "the QP solver rejected the problem setup",
                    }
                })?,
            );
        }
        Ok(Self {
            collocation_per_zoh: m,
            qp_iterations: config.nmpc.qp_iterations,
            qp_tolerance: config.nmpc.qp_tolerance,
            actuator_min_n: limits.actuator_min_n,
            actuator_max_n: limits.actuator_max_n,
            min_steps,
            transcription,
            qps,
            structured: (config.nmpc.qp_solver == QpSolver::Riccati).then(|| {
                let stages = StageQp::new(config, f0, max_steps);
                let solver = RiccatiSolver::new(
                    max_steps,
                    stages.max_rows(),
                    config.nmpc.max_interior_point_iterations,
                    config.nmpc.qp_tolerance,
                );
                (stages, solver)
            }),
            linearisation,
            guess_n: vec![0.0; max_steps],
            plan_n: vec![0.0; max_steps],
            plan_len: 0,
            plan_now: 0,
            #[cfg(test)]
            last_problem: None,
        })
    }

    /// Changes the body mass of the inner model and of every QP; allocates nothing.
    pub fn set_mass_kg(&mut self, mass_kg: f64) {
        let model = &mut self.linearisation.model;
        model.set_mass_kg(mass_kg);
        let h = self.transcription.h_s;
        let r = model.lever_ratio();
        let gain =
            h * r * r / model.mass_kg() * model.max_isometric_force_n() / model.max_velocity_mps();
        self.transcription.input_gain = gain;
        for qp in &mut self.qps {
            qp.set_input_gain(gain);
        }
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
        let problem = NmpcProblem {
            x0,
            activation,
            desired_n,
            applied_force_n,
            last_command_n: applied_force_n,
            steps,
        };
        self.solve_probed(&problem, &mut crate::phase::no_probe)
    }

    /// `solve`, calling `probe` as each linearisation and QP solve begins.
    pub fn solve_probed(
        &mut self,
        problem: &NmpcProblem,
        probe: &mut dyn FnMut(UpdatePhase),
    ) -> Result<NmpcSolution, NmpcError> {
        let &NmpcProblem {
            x0,
            activation,
            desired_n,
            applied_force_n,
            last_command_n,
            steps,
        } = problem;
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

        let start = if self.linearisation.actuator().is_ideal() {
            (applied_force_n, applied_force_n)
        } else {
            (applied_force_n, last_command_n)
        };
        self.warm_start(steps);
        let mut interior_point_iterations = 0;
        let mut max_violation_n = 0.0;
        let mut qp_fallbacks = 0;
        let mut answered_by = None;
        let mut qp_iterations = 0;
        for iteration in 0..self.qp_iterations {
            if let Some((_, solver)) = &mut self.structured {
                solver.set_tolerance(if iteration + 1 == self.qp_iterations {
                    self.qp_tolerance
                } else {
                    self.qp_tolerance.max(LINEARISATION_POINT_TOLERANCE)
                });
            }
            probe(UpdatePhase::Linearisation);
            match answered_by {
                Some(backend) => self.linearise_at_solution(backend, activation, steps),
                _ => self.linearisation.linearise(
                    x0,
                    activation,
                    &self.guess_n[..steps],
                    start,
                    self.collocation_per_zoh,
                ),
            }
            // A later iteration that fails keeps the earlier QP's answer.
            if !self.linearisation.is_finite(intervals) {
                if answered_by.is_some() {
                    break;
                }
                return Err(NmpcError::NonFinite);
            }
            probe(UpdatePhase::QpSolve);
            // Only the structured solver's own last answer is a warm start.
            let warm = matches!(answered_by, Some(Backend::Structured));
            let result = match self.solve_structured(x0, desired_n, start, steps, warm) {
                Some(result) => {
                    answered_by = Some(Backend::Structured);
                    result
                }
                None => {
                    qp_fallbacks += u32::from(self.structured.is_some());
                    match self.solve_clarabel(qp_index, x0, desired_n, start) {
                        Ok(result) => {
                            answered_by = Some(Backend::Clarabel(qp_index));
                            result
                        }
                        Err(_) if answered_by.is_some() => break,
                        Err(e) => return Err(e),
                    }
                }
            };
            qp_iterations += 1;
            interior_point_iterations += result.iterations;
            max_violation_n = result.slack_n;
        }
        probe(UpdatePhase::Finished);
        #[cfg(test)]
        {
            self.last_problem = Some((*x0, desired_n.to_vec(), start, steps));
        }
        self.plan_n[..steps].copy_from_slice(&self.guess_n[..steps]);
        self.plan_len = steps;
        self.plan_now = 0;
        Ok(NmpcSolution {
            actuator_force_n: self.plan_n[0],
            qp_iterations,
            interior_point_iterations,
            max_violation_n,
            qp_fallbacks,
        })
    }

    /// Linearises at the collocation states of the QP `backend` answered last.
    fn linearise_at_solution(&mut self, backend: Backend, activation: &[f64], steps: usize) {
        let scale = self.transcription.scale;
        let intervals = steps * self.collocation_per_zoh;
        let unscaled = |xi: [f64; 3]| std::array::from_fn(|c| xi[c] * scale[c]);
        match (backend, &self.structured) {
            (Backend::Structured, Some((stages, solver))) => {
                self.linearisation
                    .linearise_at_states(activation, intervals, |i| {
                        unscaled(stages.point(i, &solver.y).into())
                    });
            }
            (Backend::Clarabel(q), _) => {
                let qp = &self.qps[q];
                self.linearisation
                    .linearise_at_states(activation, intervals, |i| unscaled(qp.point(i)));
            }
            (Backend::Structured, None) => {}
        }
    }

    /// Warm start: the previous plan shifted by one period, its last move held.
    fn warm_start(&mut self, steps: usize) {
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
    }

    /// The structured backend on the current linearisation, warm-started from
    /// its previous solve if `warm`; the new guess on success.
    fn solve_structured(
        &mut self,
        x0: &ForceState<f64>,
        desired_n: &[f64],
        start: ActuatorStart,
        steps: usize,
        warm: bool,
    ) -> Option<QpResult> {
        let (stages, solver) = self.structured.as_mut()?;
        let tr = &self.transcription;
        stages
            .build(tr, &self.linearisation, x0, desired_n, start, steps)
            .ok()?;
        let f0 = tr.f0_n();
        // Start strictly inside the actuator box, near the linearisation's controls.
        let (lo, hi) = (self.actuator_min_n / f0, self.actuator_max_n / f0);
        let margin = 0.05 * (hi - lo);
        let guess = &self.guess_n;
        let result = solver
            .solve(
                stages,
                |j| crate::bounded(guess[j] / f0, lo + margin, hi - margin),
                warm.then_some(
                    (WARM_START_CENTRING * solver.final_complementarity()).max(WARM_START_MIN),
                ),
            )
            .ok()?;
        let slack_n = solver.slack() * f0;
        let finite = slack_n.is_finite() && (0..steps).all(|j| solver.input(j).is_finite());
        if !finite {
            return None;
        }
        for j in 0..steps {
            self.guess_n[j] = crate::bounded(
                solver.input(j) * f0,
                self.actuator_min_n,
                self.actuator_max_n,
            );
        }
        Some(QpResult {
            iterations: result.iterations,
            slack_n: slack_n.max(0.0),
            cost: result.cost,
        })
    }

    /// Clarabel on the current linearisation; the new guess on success.
    fn solve_clarabel(
        &mut self,
        qp_index: usize,
        x0: &ForceState<f64>,
        desired_n: &[f64],
        start: ActuatorStart,
    ) -> Result<QpResult, NmpcError> {
        let qp = &mut self.qps[qp_index];
        let result = qp.solve(&self.linearisation, x0, desired_n, start)?;
        for (g, u) in self.guess_n.iter_mut().zip(qp.actuator_forces_n()) {
            *g = crate::bounded(*u, self.actuator_min_n, self.actuator_max_n);
        }
        Ok(result)
    }
}
