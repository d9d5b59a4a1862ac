//! The sparse QP of one horizon length, built once and updated in place.
//!
//! Variables (scaled): ξ_i = S⁻¹ x_i for the collocation points i = 1..K
//! (x_0 is the observed state), u_j = F_ac,j / F0 for j = 0..N−1, and one
//! slack σ ≥ 0 (in units of F0) shared by the tendon-force bounds. Rows:
//!
//! - 3K trapezoidal defects, linearised at the nominal trajectory:
//!   (I − h/2 A_{i+1}) x_{i+1} − (I + h/2 A_i) x_i − h B F_ac,j
//!       = h/2 (f̄_i − A_i x̄_i + f̄_{i+1} − A_{i+1} x̄_{i+1}),
//! - K bounds F_T,i / F0 − σ ≤ F_th / F0,
//! - 2N actuator bounds, and σ ≥ 0.

use super::NmpcError;
use super::trajectory::Linearisation;
use crate::ControllerConfig;
use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus,
    SupportedConeT,
};
use model::{ForceState, Model};

/// What one QP solve returned.
pub struct QpResult {
    pub iterations: u32,
    pub slack_n: f64,
}

pub struct HorizonQp {
    steps: usize,
    intervals: usize,
    collocation_per_zoh: usize,
    h_s: f64,
    /// S = (F0, L_opt, V_max): the state scales.
    scale: [f64; 3],
    f0_n: f64,
    threshold_n: f64,
    tracking_weight: f64,
    rate_weight: f64,
    solver: DefaultSolver<f64>,
    a_values: Vec<f64>,
    q: Vec<f64>,
    b: Vec<f64>,
    /// nzval index of (defect i−1, ξ_i) and (defect i, ξ_i), row-major 3×3, for i = 1..=K.
    into_point: Vec<[usize; 9]>,
    out_of_point: Vec<[usize; 9]>,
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

impl HorizonQp {
    pub fn new(
        model: &Model,
        config: &ControllerConfig,
        steps: usize,
        h_s: f64,
    ) -> Result<Self, clarabel::solver::SolverError> {
        let m = config.nmpc.collocation_per_zoh;
        let k = steps * m;
        let f0 = model.max_isometric_force_n;
        let scale = [f0, model.optimal_fiber_length_m, model.max_velocity_mps];
        let w = &config.weights;
        let limits = &config.limits;
        let tracking_weight = w.tracking / m as f64;

        let n_vars = 3 * k + steps + 1;
        let col_u = |j: usize| 3 * k + j;
        let col_slack = 3 * k + steps;
        let row_bound = |i: usize| 3 * k + (i - 1);
        let row_u_max = |j: usize| 4 * k + j;
        let row_u_min = |j: usize| 4 * k + steps + j;
        let row_slack = 4 * k + 2 * steps;
        let n_rows = row_slack + 1;

        // A, column by column with rows ascending.
        let mut colptr = Vec::with_capacity(n_vars + 1);
        let mut rowval = Vec::new();
        let mut into_point = vec![[0usize; 9]; k + 1];
        let mut out_of_point = vec![[0usize; 9]; k + 1];
        colptr.push(0);
        for i in 1..=k {
            for c in 0..3 {
                for r in 0..3 {
                    into_point[i][r * 3 + c] = rowval.len();
                    rowval.push(3 * (i - 1) + r);
                }
                if i < k {
                    for r in 0..3 {
                        out_of_point[i][r * 3 + c] = rowval.len();
                        rowval.push(3 * i + r);
                    }
                }
                if c == 0 {
                    rowval.push(row_bound(i));
                }
                colptr.push(rowval.len());
            }
        }
        let input_positions_start = rowval.len();
        for j in 0..steps {
            for i in j * m..(j + 1) * m {
                rowval.push(3 * i + 2);
            }
            rowval.push(row_u_max(j));
            rowval.push(row_u_min(j));
            colptr.push(rowval.len());
        }
        for i in 1..=k {
            rowval.push(row_bound(i));
        }
        rowval.push(row_slack);
        colptr.push(rowval.len());
        debug_assert_eq!(colptr.len(), n_vars + 1);

        // Constant entries: bounds, the actuator's effect, the slack.
        let mut a_values = vec![0.0; rowval.len()];
        for i in 1..=k {
            a_values[colptr[3 * (i - 1)] + if i < k { 6 } else { 3 }] = 1.0;
        }
        let r = model.lever_ratio;
        // −h S_V⁻¹ B F0 with B = ∂L̈_MT/∂F_ac = −r²/m.
        let input_gain = h_s * r * r / model.mass_kg * f0 / scale[2];
        let mut p = input_positions_start;
        for _ in 0..steps {
            for _ in 0..m {
                a_values[p] = input_gain;
                p += 1;
            }
            a_values[p] = 1.0;
            a_values[p + 1] = -1.0;
            p += 2;
        }
        for _ in 1..=k {
            a_values[p] = -1.0;
            p += 1;
        }
        a_values[p] = -1.0;
        let a = CscMatrix::new(n_rows, n_vars, colptr, rowval, a_values.clone());

        // P (upper triangle): tracking on ξ_F, w1 and w2 on the forces.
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
                p_rowval.push(col_u(j - 1));
                p_values.push(-2.0 * w.actuator_rate);
            }
            let next = if j + 1 < steps { w.actuator_rate } else { 0.0 };
            p_rowval.push(col_u(j));
            p_values.push(2.0 * (w.actuator + w.actuator_rate + next));
            p_colptr.push(p_rowval.len());
        }
        p_colptr.push(p_rowval.len());
        let p_matrix = CscMatrix::new(n_vars, n_vars, p_colptr, p_rowval, p_values);

        let mut q = vec![0.0; n_vars];
        q[col_slack] = config.nmpc.slack_penalty_per_n * f0;
        let mut b = vec![0.0; n_rows];
        for i in 1..=k {
            b[row_bound(i)] = limits.threshold_n / f0;
        }
        for j in 0..steps {
            b[row_u_max(j)] = limits.actuator_max_n / f0;
            b[row_u_min(j)] = -limits.actuator_min_n / f0;
        }
        let cones = [
            SupportedConeT::ZeroConeT(3 * k),
            SupportedConeT::NonnegativeConeT(k + 2 * steps + 1),
        ];
        let settings: DefaultSettings<f64> = DefaultSettingsBuilder::default()
            .verbose(false)
            .presolve_enable(false)
            .input_sparse_dropzeros(false)
            .iterative_refinement_enable(false)
            .max_iter(config.nmpc.max_interior_point_iterations)
            .build()
            .expect("static solver settings are valid");
        let solver = DefaultSolver::new(&p_matrix, &q, &a, &b, &cones, settings)?;
        Ok(Self {
            steps,
            intervals: k,
            collocation_per_zoh: m,
            h_s,
            scale,
            f0_n: f0,
            threshold_n: limits.threshold_n,
            tracking_weight,
            rate_weight: w.actuator_rate,
            solver,
            a_values,
            q,
            b,
            into_point,
            out_of_point,
            forces_n: vec![0.0; steps],
        })
    }

    /// The actuator forces of the last solution.
    pub fn actuator_forces_n(&self) -> &[f64] {
        &self.forces_n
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
        let s = self.scale;
        let half_h = 0.5 * self.h_s;
        // Scaled Jacobian Â = S⁻¹ A S.
        let scaled = |i: usize, r: usize, c: usize| lin.jacobians[i][r][c] * s[c] / s[r];
        for i in 1..=k {
            for r in 0..3 {
                for c in 0..3 {
                    let id = if r == c { 1.0 } else { 0.0 };
                    let a = scaled(i, r, c);
                    self.a_values[self.into_point[i][r * 3 + c]] = id - half_h * a;
                    if i < k {
                        self.a_values[self.out_of_point[i][r * 3 + c]] = -(id + half_h * a);
                    }
                }
            }
        }
        // Right-hand sides of the defects.
        let x0a = x0.to_array();
        let affine = |i: usize, r: usize| {
            let ax: f64 = (0..3).map(|c| lin.jacobians[i][r][c] * lin.states[i][c]).sum();
            lin.rates[i][r] - ax
        };
        for i in 0..k {
            for r in 0..3 {
                let mut rhs = half_h * (affine(i, r) + affine(i + 1, r)) / s[r];
                if i == 0 {
                    // x_0 is data: (I + h/2 Â_0) ξ_0 moves to the right.
                    for (c, x0c) in x0a.iter().enumerate() {
                        let id = if r == c { 1.0 } else { 0.0 };
                        rhs += (id + half_h * scaled(0, r, c)) * x0c / s[c];
                    }
                }
                self.b[3 * i + r] = rhs;
            }
        }
        for i in 1..=k {
            self.q[3 * (i - 1)] = -2.0 * self.tracking_weight * desired_n[i] / self.f0_n;
        }
        self.q[3 * k] = -2.0 * self.rate_weight * applied_force_n / self.f0_n;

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
            self.forces_n[j] = sol.x[3 * k + j] * self.f0_n;
        }
        let slack_n = sol.x[3 * k + self.steps] * self.f0_n;
        if !(slack_n.is_finite() && self.forces_n.iter().all(|f| f.is_finite())) {
            return Err(NmpcError::NonFinite);
        }
        let _ = (self.collocation_per_zoh, self.threshold_n);
        Ok(QpResult {
            iterations: sol.iterations,
            slack_n: slack_n.max(0.0),
        })
    }
}
