//! A primal-dual interior-point QP solver over the stage chain of
//! [`StageQp`]: Mehrotra's predictor-corrector, each Newton step by a
//! Riccati recursion (Rao, Wright & Rawlings 1998), O(N) per iteration on
//! fixed-size stage matrices. All storage is allocated at construction.
//!
//! The iterates satisfy the (linear) dynamics from the start, so every Newton
//! step has homogeneous dynamics Δz_{j+1} = A_j Δz_j + B_j Δu_j and the
//! dynamics' multipliers never enter; they are recovered by a backward sweep
//! only to measure the dual residual. With s = d − C y ≥ 0 and the
//! inequality multipliers λ, one Newton step minimises
//! ½ Δyᵀ (H + Cᵀ Λ S⁻¹ C) Δy + gᵀ Δy with g = H y + h + Cᵀ ((t + λ∘r_p) / s),
//! r_p = C y + s − d, and t = σμ − Δs_aff∘Δλ_aff for the corrector.

use super::stages::{
    INPUT, NY, NZ, SLACK, StageMatrix, StageQp, StageVector, StateMatrix, StateVector,
};
use nalgebra::SMatrix;

/// Why the structured solve gave no answer.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RiccatiError {
    /// A pivot of the recursion was not positive and finite.
    NotPositive,
    MaxIterations,
}

/// The solution and its diagnostics.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RiccatiResult {
    pub iterations: u32,
    pub cost: f64,
}

type Gain = SMatrix<f64, 1, NZ>;

/// The start's smallest s and its λ (forces in units of F0, so 0.1 is a
/// tenth of the bound's scale): μ₀ = 0.01 starts near the bounds' own scale.
/// A start at s ≥ 1, λ = 1 is far from the solution and costs two
/// more iterations at the median on the recorded closed-loop QPs (docs/qp-solver.md).
const START_SLACK: f64 = 0.1;
const START_MULTIPLIER: f64 = 0.1;

/// Solver workspace for up to `max_steps` stages.
#[derive(Debug, Clone)]
pub struct RiccatiSolver {
    max_iterations: u32,
    tolerance: f64,
    /// y_j (z_j, u_j), the primal iterate.
    pub y: Vec<StageVector>,
    s: Vec<f64>,
    lambda: Vec<f64>,
    residual: Vec<f64>,
    dy: Vec<StageVector>,
    ds: Vec<f64>,
    dlambda: Vec<f64>,
    /// Affine step, kept for the corrector's second-order term.
    ds_aff: Vec<f64>,
    dlambda_aff: Vec<f64>,
    target: Vec<f64>,
    /// 1 / s and 1 / λ, once per iteration: the rows' only divisions.
    inverse_s: Vec<f64>,
    inverse_lambda: Vec<f64>,
    /// λ / s, the weights of C_jᵀ Λ S⁻¹ C_j.
    weight: Vec<f64>,
    /// A per-row scratch: C y, or the weights of a right side's Cᵀ w.
    scratch: Vec<f64>,
    /// H y + h + Cᵀ (λ∘r_p / s): the Newton right side without the target,
    /// the same for the predictor and the corrector.
    g: Vec<StageVector>,
    /// H_j y_j + h_j at the current y: the cost's, the dual residual's and
    /// the Newton right side's common part.
    cost_gradient: Vec<StageVector>,
    gain: Vec<Gain>,
    pivot: Vec<f64>,
    feedforward: Vec<f64>,
    initial_pivot: f64,
    /// The mean complementarity s·λ the last successful solve ended with.
    final_complementarity: f64,
}

impl RiccatiSolver {
    pub fn new(max_steps: usize, max_rows: usize, max_iterations: u32, tolerance: f64) -> Self {
        Self {
            max_iterations,
            tolerance,
            y: vec![StageVector::zeros(); max_steps],
            s: vec![0.0; max_rows],
            lambda: vec![0.0; max_rows],
            residual: vec![0.0; max_rows],
            dy: vec![StageVector::zeros(); max_steps],
            ds: vec![0.0; max_rows],
            dlambda: vec![0.0; max_rows],
            ds_aff: vec![0.0; max_rows],
            dlambda_aff: vec![0.0; max_rows],
            target: vec![0.0; max_rows],
            inverse_s: vec![0.0; max_rows],
            inverse_lambda: vec![0.0; max_rows],
            weight: vec![0.0; max_rows],
            scratch: vec![0.0; max_rows],
            g: vec![StageVector::zeros(); max_steps],
            cost_gradient: vec![StageVector::zeros(); max_steps],
            gain: vec![Gain::zeros(); max_steps],
            pivot: vec![0.0; max_steps],
            feedforward: vec![0.0; max_steps],
            initial_pivot: 0.0,
            final_complementarity: 0.0,
        }
    }

    /// The stopping tolerance of the next solves.
    pub fn set_tolerance(&mut self, tolerance: f64) {
        self.tolerance = tolerance;
    }

    /// The input u_j of the last solution, in units of F0.
    pub fn input(&self, j: usize) -> f64 {
        self.y[j][INPUT]
    }

    /// The mean complementarity s·λ the last successful solve ended with
    /// (units of F0); 0 before the first.
    pub fn final_complementarity(&self) -> f64 {
        self.final_complementarity
    }

    /// σ of the last solution, in units of F0.
    pub fn slack(&self) -> f64 {
        self.y[0][SLACK]
    }

    /// Solves `qp` from the inputs `initial_inputs` (units of F0). With
    /// `warm = Some(floor)`, s and λ start from the last solve's, lifted to
    /// `floor`: for a QP with the same rows as the last one (the next QP of
    /// the same update).
    pub fn solve(
        &mut self,
        qp: &StageQp,
        initial_inputs: impl Fn(usize) -> f64,
        warm: Option<f64>,
    ) -> Result<RiccatiResult, RiccatiError> {
        let n = qp.stages;
        let rows = qp.row_start[n];
        match warm {
            Some(floor) => self.warm_start(qp, initial_inputs, floor),
            None => self.start(qp, initial_inputs),
        }
        let scale = 1.0 + qp.bounds[..rows].iter().fold(0.0f64, |a, b| a.max(b.abs()));
        for iteration in 0..self.max_iterations {
            let mu = self.primal_residual(qp) / rows as f64;
            for j in 0..n {
                self.cost_gradient[j] = qp.hessian[j] * self.y[j] + qp.gradient[j];
            }
            let primal = self.residual[..rows]
                .iter()
                .fold(0.0f64, |a, r| a.max(r.abs()));
            // Cheapest test first: the dual residual costs a backward sweep.
            if primal <= self.tolerance * scale
                && mu * rows as f64 <= self.tolerance * (1.0 + self.cost(qp).abs())
                && self.dual_residual(qp) <= self.tolerance * scale
            {
                self.final_complementarity = mu;
                return Ok(RiccatiResult {
                    iterations: iteration,
                    cost: self.cost(qp),
                });
            }
            for r in 0..rows {
                // One division for both reciprocals.
                let inverse_product = 1.0 / (self.s[r] * self.lambda[r]);
                self.inverse_s[r] = self.lambda[r] * inverse_product;
                self.inverse_lambda[r] = self.s[r] * inverse_product;
                self.weight[r] = self.lambda[r] * self.inverse_s[r];
            }
            self.factor(qp)?;
            self.base_gradient(qp);
            // Predictor: the affine-scaling direction.
            self.target[..rows].fill(0.0);
            self.newton_step(qp, false);
            let alpha_aff = self.step_length(rows, 1.0);
            let mu_aff = (0..rows)
                .map(|r| {
                    (self.s[r] + alpha_aff * self.ds[r])
                        * (self.lambda[r] + alpha_aff * self.dlambda[r])
                })
                .sum::<f64>()
                / rows as f64;
            let centering = (mu_aff / mu).powi(3).min(1.0);
            // Corrector: centring and the second-order term.
            for r in 0..rows {
                self.ds_aff[r] = self.ds[r];
                self.dlambda_aff[r] = self.dlambda[r];
                self.target[r] = centering * mu - self.ds_aff[r] * self.dlambda_aff[r];
                self.scratch[r] = self.target[r] * self.inverse_s[r];
            }
            self.newton_step(qp, true);
            let alpha = self.step_length(rows, 0.99);
            for j in 0..n {
                self.y[j] += self.dy[j] * alpha;
            }
            for r in 0..rows {
                self.s[r] += alpha * self.ds[r];
                self.lambda[r] += alpha * self.dlambda[r];
            }
        }
        Err(RiccatiError::MaxIterations)
    }

    /// A dynamically consistent primal start and a well-centred s, λ.
    fn start(&mut self, qp: &StageQp, initial_inputs: impl Fn(usize) -> f64) {
        self.consistent_primal(qp, initial_inputs);
        self.rows_mul_y(qp);
        for r in 0..qp.row_start[qp.stages] {
            self.s[r] = (qp.bounds[r] - self.scratch[r]).max(START_SLACK);
            self.lambda[r] = START_MULTIPLIER;
        }
        // The slack's own bound carries the slack's penalty at the solution
        // whenever the tendon-force bounds can be met: start it there.
        let last = qp.row_start[1] - 1;
        let penalty = qp.gradient[0][SLACK].max(1.0);
        self.lambda[last] = penalty;
        self.s[last] = 1.0 / penalty;
    }

    /// y from z_0 and the inputs through the dynamics, σ = 0.
    fn consistent_primal(&mut self, qp: &StageQp, initial_inputs: impl Fn(usize) -> f64) {
        let mut z = qp.initial;
        for j in 0..qp.stages {
            let mut y = StageVector::zeros();
            y.fixed_rows_mut::<NZ>(0).copy_from(&z);
            y[INPUT] = initial_inputs(j);
            self.y[j] = y;
            z = qp.transitions[j].apply(&y) + qp.offset[j];
        }
    }

    /// The primal start of [`Self::start`], s and λ of the last solve lifted to `floor`.
    fn warm_start(&mut self, qp: &StageQp, initial_inputs: impl Fn(usize) -> f64, floor: f64) {
        self.consistent_primal(qp, initial_inputs);
        self.rows_mul_y(qp);
        for r in 0..qp.row_start[qp.stages] {
            self.s[r] = (qp.bounds[r] - self.scratch[r]).max(floor);
            self.lambda[r] = self.lambda[r].max(floor);
        }
    }

    /// scratch = C y.
    fn rows_mul_y(&mut self, qp: &StageQp) {
        for j in 0..qp.stages {
            qp.rows_mul(j, &self.y[j], &mut self.scratch);
        }
    }

    /// r_p = C y + s − d; returns sᵀλ.
    fn primal_residual(&mut self, qp: &StageQp) -> f64 {
        self.rows_mul_y(qp);
        let rows = qp.row_start[qp.stages];
        for r in 0..rows {
            self.residual[r] = self.scratch[r] + self.s[r] - qp.bounds[r];
        }
        self.s[..rows]
            .iter()
            .zip(&self.lambda[..rows])
            .map(|(s, l)| s * l)
            .sum()
    }

    /// The largest stationarity residual, with the dynamics' multipliers π
    /// from the backward sweep π_j = ∇_z L_j + A_jᵀ π_{j+1}, π_N = 0.
    fn dual_residual(&self, qp: &StageQp) -> f64 {
        let mut pi = StateVector::zeros();
        let mut worst = 0.0f64;
        for j in (0..qp.stages).rev() {
            let mut grad = self.cost_gradient[j];
            qp.add_rows_tr_mul(j, &mut grad, &self.lambda);
            let full = grad + qp.transitions[j].tr_mul(&pi);
            worst = worst.max(full[INPUT].abs());
            pi = full.fixed_rows::<NZ>(0).into_owned();
        }
        worst.max(pi[SLACK].abs())
    }

    /// Eq. (8)'s cost at y, ½ yᵀ H y + hᵀ y = ½ yᵀ ((H y + h) + h).
    fn cost(&self, qp: &StageQp) -> f64 {
        (0..qp.stages)
            .map(|j| 0.5 * self.y[j].dot(&(self.cost_gradient[j] + qp.gradient[j])))
            .sum::<f64>()
            + qp.constant
    }

    /// The backward Riccati recursion of H + Cᵀ Λ S⁻¹ C: gains and pivots.
    fn factor(&mut self, qp: &StageQp) -> Result<(), RiccatiError> {
        let mut p = StateMatrix::zeros();
        for j in (0..qp.stages).rev() {
            // Symmetric: the upper triangle (a ≤ b) is formed, and read.
            let mut m: StageMatrix = qp.hessian[j];
            qp.add_rows_congruence_upper(j, &mut m, &self.weight);
            qp.transitions[j].add_congruence_upper(&p, &mut m);
            let pivot = m[(INPUT, INPUT)];
            if !(pivot > 0.0 && pivot.is_finite()) {
                return Err(RiccatiError::NotPositive);
            }
            let coupling = m.fixed_view::<NZ, 1>(0, INPUT).into_owned();
            let gain: Gain = coupling.transpose() * (-1.0 / pivot);
            for b in 0..NZ {
                for a in 0..=b {
                    p[(a, b)] = m[(a, b)] + coupling[a] * gain[b];
                    p[(b, a)] = p[(a, b)];
                }
            }
            self.gain[j] = gain;
            self.pivot[j] = pivot;
        }
        self.initial_pivot = p[(SLACK, SLACK)];
        if !(self.initial_pivot > 0.0 && self.initial_pivot.is_finite()) {
            return Err(RiccatiError::NotPositive);
        }
        Ok(())
    }

    /// The Newton right side without the target, H y + h + Cᵀ (λ∘r_p / s).
    fn base_gradient(&mut self, qp: &StageQp) {
        let rows = qp.row_start[qp.stages];
        for r in 0..rows {
            self.scratch[r] = self.weight[r] * self.residual[r];
        }
        for j in 0..qp.stages {
            let mut g = self.cost_gradient[j];
            qp.add_rows_tr_mul(j, &mut g, &self.scratch);
            self.g[j] = g;
        }
    }

    /// One Newton direction (dy, ds, dλ) for the complementarity target t
    /// (zero unless `corrector`, whose t / s is in `scratch`).
    fn newton_step(&mut self, qp: &StageQp, corrector: bool) {
        let n = qp.stages;
        let mut p = StateVector::zeros();
        for j in (0..n).rev() {
            let mut m = self.g[j] + qp.transitions[j].tr_mul(&p);
            if corrector {
                qp.add_rows_tr_mul(j, &mut m, &self.scratch);
            }
            self.feedforward[j] = -m[INPUT] / self.pivot[j];
            p = m.fixed_rows::<NZ>(0) + self.gain[j].transpose() * m[INPUT];
        }
        let mut dz = StateVector::zeros();
        dz[SLACK] = -p[SLACK] / self.initial_pivot;
        for j in 0..n {
            let du = (self.gain[j] * dz)[0] + self.feedforward[j];
            let mut dy = StageVector::zeros();
            dy.fixed_rows_mut::<NZ>(0).copy_from(&dz);
            dy[INPUT] = du;
            self.dy[j] = dy;
            dz = qp.transitions[j].apply(&dy);
            qp.rows_mul(j, &dy, &mut self.ds);
        }
        // Δs = −r_p − C Δy, Δλ = −λ + (t − λ∘Δs) / s.
        for r in 0..qp.row_start[n] {
            let ds = -self.residual[r] - self.ds[r];
            self.ds[r] = ds;
            self.dlambda[r] =
                -self.lambda[r] + self.target[r] * self.inverse_s[r] - self.weight[r] * ds;
        }
    }

    /// The largest α ≤ 1 with s + α Δs ≥ (1 − fraction) s, likewise λ:
    /// fraction over the fastest relative decrease −Δs/s or −Δλ/λ.
    fn step_length(&self, rows: usize, fraction: f64) -> f64 {
        let mut fastest = 0.0f64;
        for r in 0..rows {
            fastest = fastest
                .max(-self.ds[r] * self.inverse_s[r])
                .max(-self.dlambda[r] * self.inverse_lambda[r]);
        }
        if fastest > fraction {
            fraction / fastest
        } else {
            1.0
        }
    }
}

const _: () = assert!(NY == NZ + 1);
