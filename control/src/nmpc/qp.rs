//! The sparse QP of one horizon length, built once and updated in place.
//!
//! Variables (scaled): ξ_i = S⁻¹ x_i for the collocation points i = 1..K
//! (x_0 is the observed state), u_j = F_ac,j / F0 for j = 0..N−1, one
//! slack σ ≥ 0 (in units of F0) shared by the tendon-force bounds, and with
//! a lagging actuator the applied forces a_1..a_{N−1} (a_0 is measured).
//! Rows ([`super::qp_pattern`] lists them):
//!
//! - 3K Hermite–Simpson defects (compressed form), linearised at the nominal
//!   trajectory x̄:
//!   x_{i+1} − x_i − h/6 (f_i + 4 f(x_mid) + f_{i+1}) = 0,
//!   x_mid = (x_i + x_{i+1})/2 + h/8 (f_i − f_{i+1}), the applied force
//!   entering through [`IntervalDefect::input`](super::defects::IntervalDefect::input)
//!   (for the ideal actuator its (V, u_j) entry alone);
//! - with a lagging actuator, the N − 1 transitions of a_j;
//! - K bounds at the points and K at the midpoints, F_T / F0 − σ ≤ F_th / F0;
//! - 2N actuator bounds, σ ≥ 0 and, with a rate limit, 2N rate rows.
//!
//! Hermite–Simpson is fourth order and A-stable, so 5 ms intervals follow the
//! stiff fibre as closely as the plant's 0.25 ms RK4 needs, with the bound
//! checked every 2.5 ms.

use super::NmpcError;
use super::actuator::StageActuator;
use super::defects::Transcription;
use super::qp_pattern::{self, NONE, Pattern, Shape};
use super::trajectory::Linearisation;
use crate::ControllerConfig;
use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};
use model::ForceState;

/// What one QP solve returned.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QpResult {
    pub iterations: u32,
    pub slack_n: f64,
    /// Eq. (8)'s cost of the solution, constants included, so that backends compare.
    pub cost: f64,
}

/// The Clarabel backend: the whole QP as one sparse problem.
pub struct HorizonQp {
    steps: usize,
    intervals: usize,
    transcription: Transcription,
    tracking_weight: f64,
    rate_weight: f64,
    solver: DefaultSolver<f64>,
    a_values: Vec<f64>,
    q: Vec<f64>,
    b: Vec<f64>,
    shape: Shape,
    pattern: Pattern,
    /// R·max(τ, T) / F0, the rate rows' right side before a_0 and u_{−1}.
    rate_bound: f64,
    forces_n: Vec<f64>,
}

impl std::fmt::Debug for HorizonQp {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("HorizonQp")
            .field("steps", &self.steps)
            .field("intervals", &self.intervals)
            .finish_non_exhaustive()
    }
}

fn status_name(s: SolverStatus) -> &'static str {
    match s {
        SolverStatus::Unsolved => "unsolved",
        SolverStatus::Solved => "solved",
        SolverStatus::PrimalInfeasible => "primal infeasible",
        SolverStatus::DualInfeasible => "dual infeasible",
        SolverStatus::AlmostSolved => "almost solved",
        SolverStatus::AlmostPrimalInfeasible => "almost primal infeasible",
        SolverStatus::AlmostDualInfeasible => "almost dual infeasible",
        SolverStatus::MaxIterations => "max iterations",
        SolverStatus::MaxTime => "max time",
        SolverStatus::NumericalError => "numerical error",
        SolverStatus::InsufficientProgress => "insufficient progress",
        SolverStatus::CallbackTerminated => "callback terminated",
    }
}

/// P (upper triangle): tracking on ξ_F, w1 and w2 on the forces; σ and
/// the a_j carry no quadratic cost.
fn cost_hessian(shape: Shape, tracking_weight: f64, w: &crate::CostWeights) -> CscMatrix<f64> {
    let (k, steps) = (shape.k, shape.steps);
    let n_vars = shape.variables();
    let mut p_colptr = vec![0];
    let mut p_rowval = Vec::new();
    let mut p_values = Vec::new();
    for i in 1..=k {
        for c in 0..3 {
            if c == 0 {
                p_rowval.push(shape.state(i, 0));
                p_values.push(2.0 * tracking_weight);
            }
            p_colptr.push(p_rowval.len());
        }
    }
    for j in 0..steps {
        if j > 0 {
            p_rowval.push(shape.input(j - 1));
            p_values.push(-2.0 * w.actuator_rate);
        }
        let next = if j + 1 < steps { w.actuator_rate } else { 0.0 };
        p_rowval.push(shape.input(j));
        p_values.push(2.0 * (w.actuator + w.actuator_rate + next));
        p_colptr.push(p_rowval.len());
    }
    while p_colptr.len() <= n_vars {
        p_colptr.push(p_rowval.len());
    }
    CscMatrix::new(n_vars, n_vars, p_colptr, p_rowval, p_values)
}

fn solver_settings(config: &ControllerConfig) -> DefaultSettings<f64> {
    // Named, never "auto": with faer-sparse compiled in (feature unification
    // in a workspace build), "auto" would silently switch the product's KKT
    // backend.
    #[cfg(feature = "faer-sparse")]
    let kkt = if config.nmpc.qp_solver == crate::QpSolver::ClarabelFaer {
        "faer"
    } else {
        "qdldl"
    };
    #[cfg(not(feature = "faer-sparse"))]
    let kkt = "qdldl";
    DefaultSettingsBuilder::default()
        .direct_solve_method(kkt.to_owned())
        .verbose(false)
        .presolve_enable(false)
        .input_sparse_dropzeros(false)
        .iterative_refinement_enable(false)
        .max_iter(config.nmpc.max_interior_point_iterations)
        .tol_gap_abs(config.nmpc.qp_tolerance)
        .tol_gap_rel(config.nmpc.qp_tolerance)
        .tol_feas(config.nmpc.qp_tolerance)
        .tol_ktratio(config.nmpc.qp_tolerance.sqrt())
        .build()
        .expect("static solver settings are valid")
}

impl HorizonQp {
    pub fn new(
        transcription: Transcription,
        config: &ControllerConfig,
        actuator: &StageActuator,
        steps: usize,
    ) -> Result<Self, clarabel::solver::SolverError> {
        let m = config.nmpc.collocation_per_zoh;
        let f0 = transcription.f0_n();
        let limits = &config.limits;
        let tracking_weight = config.weights.tracking / m as f64;
        let shape = Shape {
            k: steps * m,
            m,
            steps,
            actuated: !actuator.is_ideal(),
            rate_limited: actuator.max_target_step_n().is_some(),
        };
        let pattern = qp_pattern::pattern(shape, actuator);
        let mut a_values = vec![0.0; pattern.rowval.len()];
        for &(p, value) in &pattern.constants {
            a_values[p] = value;
        }
        let a = CscMatrix::new(
            shape.rows(),
            shape.variables(),
            pattern.colptr.clone(),
            pattern.rowval.clone(),
            a_values.clone(),
        );
        let p_matrix = cost_hessian(shape, tracking_weight, &config.weights);

        let mut q = vec![0.0; shape.variables()];
        q[shape.sigma()] = config.nmpc.slack_penalty_per_n * f0;
        let mut b = vec![0.0; shape.rows()];
        for i in 1..=shape.k {
            b[shape.bound(i)] = transcription.threshold_n / f0;
        }
        // The midpoint bounds' right sides depend on the linearisation.
        for j in 0..steps {
            b[shape.u_max(j)] = limits.actuator_max_n / f0;
            b[shape.u_min(j)] = -limits.actuator_min_n / f0;
        }
        let rate_bound = actuator.max_target_step_n().unwrap_or(0.0) / f0;
        if shape.rate_limited {
            for j in 0..steps {
                b[shape.rate(j, 0)] = rate_bound;
                b[shape.rate(j, 1)] = rate_bound;
            }
        }
        let cones = [
            SupportedConeT::ZeroConeT(shape.equalities()),
            SupportedConeT::NonnegativeConeT(shape.inequalities()),
        ];
        let solver = DefaultSolver::new(&p_matrix, &q, &a, &b, &cones, solver_settings(config))?;
        Ok(Self {
            steps,
            intervals: shape.k,
            transcription,
            tracking_weight,
            rate_weight: config.weights.actuator_rate,
            solver,
            a_values,
            q,
            b,
            shape,
            pattern,
            rate_bound,
            forces_n: vec![0.0; steps],
        })
    }

    /// Changes the actuator's effect −h S_V⁻¹ B F0 (B = −r²/m depends on the
    /// body mass); the next solve uses it. Allocates nothing.
    pub fn set_input_gain(&mut self, gain: f64) {
        self.transcription.input_gain = gain;
    }

    /// The actuator forces of the last solution.
    pub fn actuator_forces_n(&self) -> &[f64] {
        &self.forces_n
    }

    /// The scaled state ξ_i (1 ≤ i ≤ K) of the last solution.
    pub fn point(&self, i: usize) -> [f64; 3] {
        let x = &self.solver.solution.x;
        std::array::from_fn(|c| x[3 * (i - 1) + c])
    }

    /// Updates the defects at the linearisation, the tracking targets and
    /// the actuator's start (a_0, u_{−1}) [N], and solves.
    pub fn solve(
        &mut self,
        lin: &Linearisation,
        x0: &ForceState<f64>,
        desired_n: &[f64],
        (applied_force_n, last_command_n): (f64, f64),
    ) -> Result<QpResult, NmpcError> {
        let k = self.intervals;
        let f0 = self.transcription.f0_n();
        let start = [applied_force_n / f0, last_command_n / f0];
        for i in 0..k {
            self.update_interval(lin, x0, i, start);
        }
        for (i, d) in desired_n.iter().enumerate().skip(1) {
            self.q[self.shape.state(i, 0)] = -2.0 * self.tracking_weight * d / f0;
        }
        self.q[self.shape.input(0)] = -2.0 * self.rate_weight * start[1];
        self.update_actuator_start(lin.actuator(), start);

        let solver = &mut self.solver;
        let updated = solver
            .update_A(&self.a_values)
            .and_then(|_| solver.update_b(&self.b))
            .and_then(|_| solver.update_q(&self.q));
        if updated.is_err() {
            return Err(NmpcError::Solver("data update refused"));
        }
        solver.solve();
        let sol = &solver.solution;
        match sol.status {
            SolverStatus::Solved | SolverStatus::AlmostSolved => {}
            other => return Err(NmpcError::Solver(status_name(other))),
        }
        for j in 0..self.steps {
            self.forces_n[j] = sol.x[self.shape.input(j)] * f0;
        }
        let slack_n = sol.x[self.shape.sigma()] * f0;
        if !(slack_n.is_finite() && self.forces_n.iter().all(|f| f.is_finite())) {
            return Err(NmpcError::NonFinite);
        }
        let target: f64 = desired_n[1..].iter().map(|d| (d / f0).powi(2)).sum();
        Ok(QpResult {
            iterations: sol.iterations,
            slack_n: slack_n.max(0.0),
            cost: sol.obj_val
                + self.tracking_weight * target
                + self.rate_weight * start[1] * start[1],
        })
    }

    /// Defect i and its midpoint bound at `lin`; x_0, a_0 and u_{−1}
    /// (`start`, units of F0) are data and move to the right side.
    fn update_interval(
        &mut self,
        lin: &Linearisation,
        x0: &ForceState<f64>,
        i: usize,
        start: [f64; 2],
    ) {
        let s = self.transcription.scale;
        let x0a = x0.to_array();
        let (m, pat) = (self.shape.m, &self.pattern);
        let d = self
            .transcription
            .interval(lin, i, &lin.actuator().interval(i % m));
        for r in 0..3 {
            let mut rhs = d.rhs[r];
            for c in 0..3 {
                self.a_values[pat.into_point[i + 1][r * 3 + c]] = d.right[r][c];
                if i == 0 {
                    rhs -= d.left[r][c] * x0a[c] / s[c];
                } else {
                    self.a_values[pat.out_of_point[i][r * 3 + c]] = d.left[r][c];
                }
                let p = pat.into_input[i][r][c];
                if p != NONE {
                    self.a_values[p] = d.input[r][c];
                }
            }
            if i < m && self.shape.actuated {
                rhs -= d.input[r][0] * start[0] + d.input[r][1] * start[1];
            }
            self.b[3 * i + r] = rhs;
        }
        let mut rhs = d.mid_rhs;
        for c in 0..3 {
            self.a_values[pat.into_midpoint[i + 1][c]] = d.mid_right[c];
            if i == 0 {
                rhs -= d.mid_left[c] * x0a[c] / s[c];
            } else {
                self.a_values[pat.out_of_midpoint[i][c]] = d.mid_left[c];
            }
        }
        self.b[self.shape.mid_bound(i)] = rhs;
    }

    /// The first transition's and the first rate rows' right sides, which
    /// hold a_0 and u_{−1} (`start`, units of F0).
    fn update_actuator_start(&mut self, actuator: &StageActuator, start: [f64; 2]) {
        let shape = self.shape;
        if shape.actuated && shape.steps > 1 {
            let [alpha, beta, _] = actuator.end();
            self.b[shape.transition(0)] = alpha * start[0] + beta * start[1];
        }
        if shape.rate_limited {
            let [at_a, at_previous, _] = actuator.at_step();
            let before = at_a * start[0] + at_previous * start[1];
            self.b[shape.rate(0, 0)] = self.rate_bound + before;
            self.b[shape.rate(0, 1)] = self.rate_bound - before;
        }
    }
}
