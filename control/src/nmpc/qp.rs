//! The sparse QP of one horizon length, built once and updated in place.
//!
//! Variables (scaled): ξ_i = S⁻¹ x_i for the collocation points i = 1..K
//! (x_0 is the observed state), u_j = F_ac,j / F0 for j = 0..N−1, and one
//! slack σ ≥ 0 (in units of F0) shared by the tendon-force bounds. Rows:
//!
//! - 3K Hermite–Simpson defects (compressed form), linearised at the nominal
//!   trajectory x̄:
//!   x_{i+1} − x_i − h/6 (f_i + 4 f(x_mid) + f_{i+1}) − h B F_ac,j = 0,
//!   x_mid = (x_i + x_{i+1})/2 + h/8 (f_i − f_{i+1});
//! - K bounds at the points and K at the midpoints, F_T / F0 − σ ≤ F_th / F0;
//! - 2N actuator bounds, and σ ≥ 0.
//!
//! Hermite–Simpson is fourth order and A-stable, so 5 ms intervals follow the
//! stiff fibre as closely as the plant's 0.25 ms RK4 needs, with the bound
//! checked every 2.5 ms.

use super::NmpcError;
use super::trajectory::Linearisation;
use crate::ControllerConfig;
use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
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
    /// nzval index of (midpoint bound i−1, ξ_i) and (midpoint bound i, ξ_i) per component.
    into_midpoint: Vec<[usize; 3]>,
    out_of_midpoint: Vec<[usize; 3]>,
    forces_n: Vec<f64>,
    /// nzval index of every actuator entry, −h S_V⁻¹ B F0, whose B depends on the mass.
    input_positions: Vec<usize>,
    /// That entry times the mass.
    input_gain_kg: f64,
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
        let row_mid_bound = |i: usize| 4 * k + i;
        let row_u_max = |j: usize| 5 * k + j;
        let row_u_min = |j: usize| 5 * k + steps + j;
        let row_slack = 5 * k + 2 * steps;
        let n_rows = row_slack + 1;

        // A, column by column with rows ascending.
        let mut colptr = Vec::with_capacity(n_vars + 1);
        let mut rowval = Vec::new();
        let mut into_point = vec![[0usize; 9]; k + 1];
        let mut out_of_point = vec![[0usize; 9]; k + 1];
        let mut into_midpoint = vec![[0usize; 3]; k + 1];
        let mut out_of_midpoint = vec![[0usize; 3]; k + 1];
        let mut node_bound_positions = Vec::with_capacity(k);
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
                    node_bound_positions.push(rowval.len());
                    rowval.push(row_bound(i));
                }
                into_midpoint[i][c] = rowval.len();
                rowval.push(row_mid_bound(i - 1));
                if i < k {
                    out_of_midpoint[i][c] = rowval.len();
                    rowval.push(row_mid_bound(i));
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
        for i in 0..k {
            rowval.push(row_mid_bound(i));
        }
        rowval.push(row_slack);
        colptr.push(rowval.len());
        debug_assert_eq!(colptr.len(), n_vars + 1);

        // Constant entries: bounds, the actuator's effect, the slack.
        let mut a_values = vec![0.0; rowval.len()];
        for p in node_bound_positions {
            a_values[p] = 1.0;
        }
        let r = model.lever_ratio;
        // −h S_V⁻¹ B F0 with B = ∂L̈_MT/∂F_ac = −r²/m.
        let input_gain_kg = h_s * r * r * f0 / scale[2];
        let input_gain = input_gain_kg / model.mass_kg;
        let mut input_positions = Vec::with_capacity(steps * m);
        let mut p = input_positions_start;
        for _ in 0..steps {
            for _ in 0..m {
                a_values[p] = input_gain;
                input_positions.push(p);
                p += 1;
            }
            a_values[p] = 1.0;
            a_values[p + 1] = -1.0;
            p += 2;
        }
        for _ in 0..2 * k {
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
        // The midpoint bounds' right sides depend on the linearisation.
        for j in 0..steps {
            b[row_u_max(j)] = limits.actuator_max_n / f0;
            b[row_u_min(j)] = -limits.actuator_min_n / f0;
        }
        let cones = [
            SupportedConeT::ZeroConeT(3 * k),
            SupportedConeT::NonnegativeConeT(2 * k + 2 * steps + 1),
        ];
        let settings: DefaultSettings<f64> = DefaultSettingsBuilder::default()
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
            .expect("static solver settings are valid");
        let solver = DefaultSolver::new(&p_matrix, &q, &a, &b, &cones, settings)?;
        Ok(Self {
            steps,
            intervals: k,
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
            into_midpoint,
            out_of_midpoint,
            forces_n: vec![0.0; steps],
            input_positions,
            input_gain_kg,
        })
    }

    /// Changes the body mass of the actuator's effect; the next solve uses it.
    pub fn set_mass_kg(&mut self, mass_kg: f64) {
        for &p in &self.input_positions {
            self.a_values[p] = self.input_gain_kg / mass_kg;
        }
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
        let h = self.h_s;
        let x0a = x0.to_array();
        for i in 0..k {
            let (left, right, mid) = (&lin.nodes[i], &lin.nodes[i + 1], &lin.midpoints[i]);
            // ∂x_mid/∂x_i = I/2 + h/8 A_i, ∂x_mid/∂x_{i+1} = I/2 − h/8 A_{i+1}.
            let dmid_left = block(|r, c| identity(r, c) * 0.5 + h / 8.0 * left.jacobian[r][c]);
            let dmid_right = block(|r, c| identity(r, c) * 0.5 - h / 8.0 * right.jacobian[r][c]);
            let a_mid_left = product(&mid.jacobian, &dmid_left);
            let a_mid_right = product(&mid.jacobian, &dmid_right);
            // Defect Jacobians J_i and J_{i+1}.
            let j_left = block(|r, c| {
                -identity(r, c) - h / 6.0 * (left.jacobian[r][c] + 4.0 * a_mid_left[r][c])
            });
            let j_right = block(|r, c| {
                identity(r, c) - h / 6.0 * (right.jacobian[r][c] + 4.0 * a_mid_right[r][c])
            });
            for r in 0..3 {
                // RHS = x̄_i − x̄_{i+1} + h/6 (f̄_i + 4 f̄_mid + f̄_{i+1}) + J_i x̄_i + J_{i+1} x̄_{i+1}
                let mut rhs = left.state[r] - right.state[r]
                    + h / 6.0 * (left.rate[r] + 4.0 * mid.rate[r] + right.rate[r]);
                for c in 0..3 {
                    rhs += j_left[r][c] * left.state[c] + j_right[r][c] * right.state[c];
                    // Scaled coefficient S_r⁻¹ J S_c.
                    self.a_values[self.into_point[i + 1][r * 3 + c]] = j_right[r][c] * s[c] / s[r];
                    if i == 0 {
                        rhs -= j_left[r][c] * x0a[c];
                    } else {
                        self.a_values[self.out_of_point[i][r * 3 + c]] = j_left[r][c] * s[c] / s[r];
                    }
                }
                self.b[3 * i + r] = rhs / s[r];
            }
            // Midpoint bound: G_i x_i + G_{i+1} x_{i+1} − σ ≤ F_th − F̄_mid + G_i x̄_i + G_{i+1} x̄_{i+1}.
            let mut rhs = self.threshold_n - mid.state[0];
            for c in 0..3 {
                rhs += dmid_left[0][c] * left.state[c] + dmid_right[0][c] * right.state[c];
                self.a_values[self.into_midpoint[i + 1][c]] = dmid_right[0][c] * s[c] / self.f0_n;
                if i == 0 {
                    rhs -= dmid_left[0][c] * x0a[c];
                } else {
                    self.a_values[self.out_of_midpoint[i][c]] = dmid_left[0][c] * s[c] / self.f0_n;
                }
            }
            self.b[4 * k + i] = rhs / self.f0_n;
        }
        for (i, d) in desired_n.iter().enumerate().skip(1) {
            self.q[3 * (i - 1)] = -2.0 * self.tracking_weight * d / self.f0_n;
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
        Ok(QpResult {
            iterations: sol.iterations,
            slack_n: slack_n.max(0.0),
        })
    }
}

fn identity(r: usize, c: usize) -> f64 {
    if r == c { 1.0 } else { 0.0 }
}

fn block(f: impl Fn(usize, usize) -> f64) -> [[f64; 3]; 3] {
    std::array::from_fn(|r| std::array::from_fn(|c| f(r, c)))
}

fn product(a: &[[f64; 3]; 3], b: &[[f64; 3]; 3]) -> [[f64; 3]; 3] {
    block(|r, c| (0..3).map(|k| a[r][k] * b[k][c]).sum())
}
