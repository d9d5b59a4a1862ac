//! The sparse QP of one horizon length, built once and updated in place.
//!
//! Variables (scaled): ξ_i = S⁻¹ x_i for the collocation points i = 1..K
//! (x_0 is the observed state), u_j = F_ac,j / F0 for j = 0..N−1, and one
//! slack σ ≥ 0 (in units of F0) shared by the tendon-force bounds. Rows:
//!
//! - 3K Hermite–Simpson defects (compressed form), linearised at the nominal
//!   trajectory x̄:
//!   x_{i+1} − x_i − h/6 (f_i + 4 f(x_mid) + f_{i+1}) − h B F_ac,j = 0,
//!   x_mid = (x_i + x_{i+1})/2 + h/8 (f_i − f_{i+1}), the actuator's term
//!   the (V, u_j) entry of [`IntervalDefect::input`](super::defects::IntervalDefect::input)
//!   for an ideal actuator (this QP has no applied-force variables a_j yet);
//! - K bounds at the points and K at the midpoints, F_T / F0 − σ ≤ F_th / F0;
//! - 2N actuator bounds, and σ ≥ 0.
//!
//! Hermite–Simpson is fourth order and A-stable, so 5 ms intervals follow the
//! stiff fibre as closely as the plant's 0.25 ms RK4 needs, with the bound
//! checked every 2.5 ms.

use super::NmpcError;
use super::defects::{IDEAL_ACTUATOR, Transcription};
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
    pattern: Pattern,
    forces_n: Vec<f64>,
}

/// Where the linearisation-dependent entries of A sit in its nzval.
struct Pattern {
    /// (defect i−1, ξ_i) and (defect i, ξ_i), row-major 3×3, for i = 1..=K.
    into_point: Vec<[usize; 9]>,
    out_of_point: Vec<[usize; 9]>,
    /// (midpoint bound i−1, ξ_i) and (midpoint bound i, ξ_i) per component.
    into_midpoint: Vec<[usize; 3]>,
    out_of_midpoint: Vec<[usize; 3]>,
    node_bounds: Vec<usize>,
    /// (defect i, u_j) on the V row, i = j M + q, for i = 0..K.
    into_input: Vec<usize>,
    /// The first entry of the input columns.
    inputs_start: usize,
}

/// Row numbers of A.
#[derive(Clone, Copy)]
struct Rows {
    k: usize,
    steps: usize,
}

impl Rows {
    fn bound(self, i: usize) -> usize {
        3 * self.k + (i - 1)
    }
    fn mid_bound(self, i: usize) -> usize {
        4 * self.k + i
    }
    fn u_max(self, j: usize) -> usize {
        5 * self.k + j
    }
    fn u_min(self, j: usize) -> usize {
        5 * self.k + self.steps + j
    }
    fn slack(self) -> usize {
        5 * self.k + 2 * self.steps
    }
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

/// The sparsity pattern of A, column by column with rows ascending.
fn constraint_pattern(k: usize, m: usize, steps: usize) -> (Vec<usize>, Vec<usize>, Pattern) {
    let rows = Rows { k, steps };
    let mut colptr = Vec::with_capacity(3 * k + steps + 2);
    let mut rowval = Vec::new();
    let mut pat = Pattern {
        into_point: vec![[0usize; 9]; k + 1],
        out_of_point: vec![[0usize; 9]; k + 1],
        into_midpoint: vec![[0usize; 3]; k + 1],
        out_of_midpoint: vec![[0usize; 3]; k + 1],
        node_bounds: Vec::with_capacity(k),
        into_input: Vec::with_capacity(k),
        inputs_start: 0,
    };
    colptr.push(0);
    for i in 1..=k {
        for c in 0..3 {
            for r in 0..3 {
                pat.into_point[i][r * 3 + c] = rowval.len();
                rowval.push(3 * (i - 1) + r);
            }
            if i < k {
                for r in 0..3 {
                    pat.out_of_point[i][r * 3 + c] = rowval.len();
                    rowval.push(3 * i + r);
                }
            }
            if c == 0 {
                pat.node_bounds.push(rowval.len());
                rowval.push(rows.bound(i));
            }
            pat.into_midpoint[i][c] = rowval.len();
            rowval.push(rows.mid_bound(i - 1));
            if i < k {
                pat.out_of_midpoint[i][c] = rowval.len();
                rowval.push(rows.mid_bound(i));
            }
            colptr.push(rowval.len());
        }
    }
    pat.inputs_start = rowval.len();
    for j in 0..steps {
        for i in j * m..(j + 1) * m {
            pat.into_input.push(rowval.len());
            rowval.push(3 * i + 2);
        }
        rowval.push(rows.u_max(j));
        rowval.push(rows.u_min(j));
        colptr.push(rowval.len());
    }
    for i in 1..=k {
        rowval.push(rows.bound(i));
    }
    for i in 0..k {
        rowval.push(rows.mid_bound(i));
    }
    rowval.push(rows.slack());
    colptr.push(rowval.len());
    (colptr, rowval, pat)
}

/// The constant entries of A: bounds, the actuator box, the slack. The
/// actuator's effect on the defects is the solve's (`Pattern::into_input`).
fn constant_values(pat: &Pattern, len: usize, k: usize, m: usize, steps: usize) -> Vec<f64> {
    let mut a_values = vec![0.0; len];
    for &p in &pat.node_bounds {
        a_values[p] = 1.0;
    }
    let mut p = pat.inputs_start;
    for _ in 0..steps {
        p += m;
        a_values[p] = 1.0;
        a_values[p + 1] = -1.0;
        p += 2;
    }
    for _ in 0..2 * k {
        a_values[p] = -1.0;
        p += 1;
    }
    a_values[p] = -1.0;
    a_values
}

/// P (upper triangle): tracking on ξ_F, w1 and w2 on the forces.
fn cost_hessian(
    k: usize,
    steps: usize,
    tracking_weight: f64,
    w: &crate::CostWeights,
) -> CscMatrix<f64> {
    let n_vars = 3 * k + steps + 1;
    let mut p_colptr = vec![0];
    let mut p_rowval = Vec::new();
    let mut p_values = Vec::new();
    for i in 1..=k {
        for c in 0..3 {
            if c == 0 {
                p_rowval.push(3 * (i - 1));
                p_values.push(2.0 * tracking_weight);
            }
            p_colptr.push(p_rowval.len());
        }
    }
    for j in 0..steps {
        if j > 0 {
            p_rowval.push(3 * k + j - 1);
            p_values.push(-2.0 * w.actuator_rate);
        }
        let next = if j + 1 < steps { w.actuator_rate } else { 0.0 };
        p_rowval.push(3 * k + j);
        p_values.push(2.0 * (w.actuator + w.actuator_rate + next));
        p_colptr.push(p_rowval.len());
    }
    p_colptr.push(p_rowval.len());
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
        steps: usize,
    ) -> Result<Self, clarabel::solver::SolverError> {
        let m = config.nmpc.collocation_per_zoh;
        let k = steps * m;
        let f0 = transcription.f0_n();
        let limits = &config.limits;
        let tracking_weight = config.weights.tracking / m as f64;
        let rows = Rows { k, steps };
        let n_vars = 3 * k + steps + 1;

        let (colptr, rowval, pattern) = constraint_pattern(k, m, steps);
        let a_values = constant_values(&pattern, rowval.len(), k, m, steps);
        let a = CscMatrix::new(rows.slack() + 1, n_vars, colptr, rowval, a_values.clone());
        let p_matrix = cost_hessian(k, steps, tracking_weight, &config.weights);

        let mut q = vec![0.0; n_vars];
        q[3 * k + steps] = config.nmpc.slack_penalty_per_n * f0;
        let mut b = vec![0.0; rows.slack() + 1];
        for i in 1..=k {
            b[rows.bound(i)] = transcription.threshold_n / f0;
        }
        // The midpoint bounds' right sides depend on the linearisation.
        for j in 0..steps {
            b[rows.u_max(j)] = limits.actuator_max_n / f0;
            b[rows.u_min(j)] = -limits.actuator_min_n / f0;
        }
        let cones = [
            SupportedConeT::ZeroConeT(3 * k),
            SupportedConeT::NonnegativeConeT(2 * k + 2 * steps + 1),
        ];
        let solver = DefaultSolver::new(&p_matrix, &q, &a, &b, &cones, solver_settings(config))?;
        Ok(Self {
            steps,
            intervals: k,
            transcription,
            tracking_weight,
            rate_weight: config.weights.actuator_rate,
            solver,
            a_values,
            q,
            b,
            pattern,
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

    /// Updates the defects at the linearisation, the tracking targets, and solves.
    pub fn solve(
        &mut self,
        lin: &Linearisation,
        x0: &ForceState<f64>,
        desired_n: &[f64],
        applied_force_n: f64,
    ) -> Result<QpResult, NmpcError> {
        let k = self.intervals;
        let s = self.transcription.scale;
        let f0 = self.transcription.f0_n();
        let x0a = x0.to_array();
        for i in 0..k {
            let d = self.transcription.interval(lin, i, &IDEAL_ACTUATOR);
            // The actuator ideal, the defect reads u_j alone, on V: the QP's
            // variables have no a_j, and u_{j−1} is not in defect i.
            debug_assert!((0..3).all(|r| (0..3).all(|c| (r, c) == (2, 2) || d.input[r][c] == 0.0)));
            self.a_values[self.pattern.into_input[i]] = d.input[2][2];
            for r in 0..3 {
                let mut rhs = d.rhs[r];
                for c in 0..3 {
                    self.a_values[self.pattern.into_point[i + 1][r * 3 + c]] = d.right[r][c];
                    if i == 0 {
                        rhs -= d.left[r][c] * x0a[c] / s[c];
                    } else {
                        self.a_values[self.pattern.out_of_point[i][r * 3 + c]] = d.left[r][c];
                    }
                }
                self.b[3 * i + r] = rhs;
            }
            let mut rhs = d.mid_rhs;
            for c in 0..3 {
                self.a_values[self.pattern.into_midpoint[i + 1][c]] = d.mid_right[c];
                if i == 0 {
                    rhs -= d.mid_left[c] * x0a[c] / s[c];
                } else {
                    self.a_values[self.pattern.out_of_midpoint[i][c]] = d.mid_left[c];
                }
            }
            self.b[4 * k + i] = rhs;
        }
        for (i, d) in desired_n.iter().enumerate().skip(1) {
            self.q[3 * (i - 1)] = -2.0 * self.tracking_weight * d / f0;
        }
        self.q[3 * k] = -2.0 * self.rate_weight * applied_force_n / f0;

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
            self.forces_n[j] = sol.x[3 * k + j] * f0;
        }
        let slack_n = sol.x[3 * k + self.steps] * f0;
        if !(slack_n.is_finite() && self.forces_n.iter().all(|f| f.is_finite())) {
            return Err(NmpcError::NonFinite);
        }
        let target: f64 = desired_n[1..].iter().map(|d| (d / f0).powi(2)).sum();
        let applied = applied_force_n / f0;
        Ok(QpResult {
            iterations: sol.iterations,
            slack_n: slack_n.max(0.0),
            cost: sol.obj_val
                + self.tracking_weight * target
                + self.rate_weight * applied * applied,
        })
    }
}
