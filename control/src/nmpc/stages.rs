//! The NMPC's QP as a chain of stages, one per ZOH period, for the
//! structure-exploiting solver ([`super::riccati`]).
//!
//! The QP has four couplings that a plain stage chain x_{j+1} = A x_j + B u_j
//! does not: the actuator's target is held over M collocation intervals, the
//! force it applies within a period depends on the force it applied at the
//! period's start a_j and on the previous target u_{j−1} (a lagging actuator,
//! [`Transcription::interval`]'s coefficients), its rate w2 (u_j − u_{j−1})²
//! links neighbouring inputs, and one slack σ is shared by every bound. Each
//! stage is therefore one ZOH period, with
//!
//! - the stage state z_j = (ξ_F, ξ_L, ξ_V at point jM, a_j, u_{j−1}, σ) and
//!   input u_j, so y_j = (z_j, u_j) ([`ACTUATOR`], [`PREVIOUS_INPUT`],
//!   [`SLACK`], [`INPUT`]);
//! - the M − 1 inner points eliminated through the (implicit, 3×3) defects,
//!   so each inner point, its tracking term and its bounds are affine in
//!   (ξ_{jM}, a_j, u_{j−1}, u_j);
//! - z_{j+1} = A_j z_j + B_j u_j + c_j with a_{j+1} = α_j a_j + β_j u_{j−1} +
//!   γ_j u_j, u_{j−1} ← u_j and σ ← σ;
//! - z_0 = (ξ(x_0), a_0 / F0, u_{−1} / F0, σ): a_0 the measured applied
//!   force, u_{−1} the command sent last (the measured force under the ideal
//!   belief), σ the one free entry;
//! - with a rate limit, two rows per stage, |u_j − a(d)| − σ ≤ R·max(τ, T)
//!   ([`super::actuator`]), stored as tendon-force rows are.
//!
//! The actuator's coefficients come from [`StageActuator`]. The ideal one
//! applies u_j throughout (every coefficient (0, 0, 1)) and a_{j+1} = u_j, so
//! the a_j and u_{j−1} coefficients of every inner point are zero and the QP
//! is the one without a_j, solved in a wider stage.
//!
//! The solver's work per interior-point iteration is in products with these
//! blocks, so their known zeros are kept out of them: the actuator box and
//! σ ≥ 0 are [`UnitRow`]s (a diagonal entry of C_jᵀ Λ S⁻¹ C_j, not a rank-one
//! update), a tendon-force row is stored as the six coefficients it can have
//! ([`DENSE_VARIABLES`], column by column over the rows, so the solver's sums
//! run down contiguous memory), and [`Transition`] holds only the three rows
//! of A_j for ξ and the actuator step (α_j, β_j, γ_j): its other rows are the
//! shifts u_{j−1} ← u_j and σ ← σ.
//!
//! This is the same QP as Clarabel's (same variables after elimination, same
//! constraints, same cost); the elimination is exact up to rounding.

use super::actuator::StageActuator;
use super::defects::Transcription;
use super::trajectory::Linearisation;
use crate::ControllerConfig;
use model::ForceState;
use nalgebra::{Matrix3, Matrix6, SMatrix, SVector, Vector3, Vector6};

/// Stage state size: ξ (3), a_j, u_{j−1}, σ.
pub const NZ: usize = 6;
/// Stage variables y_j = (z_j, u_j).
pub const NY: usize = 7;
/// Index of a_j (the actuator force applied at the stage's start, in units
/// of F0), u_{j−1}, σ and u_j in y_j.
pub const ACTUATOR: usize = 3;
pub const PREVIOUS_INPUT: usize = 4;
pub const SLACK: usize = 5;
pub const INPUT: usize = 6;

/// The variables a tendon-force row reads: ξ_F, ξ_L, ξ_V, a_j, u_{j−1} and
/// u_j. Its σ coefficient is −1 (the bound is softened by σ), so these six
/// are all it stores.
pub const DENSE_VARIABLES: [usize; 6] = [0, 1, 2, ACTUATOR, PREVIOUS_INPUT, INPUT];

/// (α, β, γ) of a_{j+1} = α a_j + β u_{j−1} + γ u_j for an ideal actuator:
/// it has applied u_j by the end of the period.
pub const IDEAL_ACTUATOR_STEP: [f64; 3] = [0.0, 0.0, 1.0];

pub type StageVector = SVector<f64, NY>;
pub type StageMatrix = SMatrix<f64, NY, NY>;
pub type StateVector = SVector<f64, NZ>;
pub type StateMatrix = SMatrix<f64, NZ, NZ>;
/// An inner point ξ_i as a function of the entries of y_j it depends on, its
/// [`DENSE_VARIABLES`] (it does not depend on σ).
type DenseMap = SMatrix<f64, 3, 6>;
type DenseVector = Vector6<f64>;

/// The entries of y of [`DENSE_VARIABLES`].
#[inline]
fn dense_part(y: &StageVector) -> DenseVector {
    DenseVector::new(y[0], y[1], y[2], y[ACTUATOR], y[PREVIOUS_INPUT], y[INPUT])
}

/// The stage vector with `v` at [`DENSE_VARIABLES`] and `slack` at σ.
#[inline]
fn stage_vector(v: &DenseVector, slack: f64) -> StageVector {
    StageVector::from([v[0], v[1], v[2], v[3], v[4], slack, v[5]])
}

/// m[(a, b)] += pair[k] over the 21 pairs a ≤ b of [`DENSE_VARIABLES`], in
/// the order (0, 0), (0, 1), …, (0, u_j), (1, 1), …, (u_j, u_j).
#[inline(always)]
fn add_pairs_upper(m: &mut StageMatrix, pair: &[f64; 21]) {
    let mut k = 0;
    for (i, &a) in DENSE_VARIABLES.iter().enumerate() {
        for &b in &DENSE_VARIABLES[i..] {
            m[(a, b)] += pair[k];
            k += 1;
        }
    }
}

/// [A_j B_j]: ξ_{j+1} = Q_j y_j (+ c_j), a_{j+1} = α a_j + β u_{j−1} + γ u_j,
/// u_j ← u_j as the next stage's u_{j−1}, σ ← σ. Only Q_j and (α, β, γ) are
/// stored; the products skip the shifts' zeros.
#[derive(Debug, Clone, Copy)]
pub struct Transition {
    /// Q_j's columns of [`DENSE_VARIABLES`]: its σ column is zero, as for
    /// every inner point.
    columns: [Vector3<f64>; 6],
    /// (α, β, γ).
    actuator: [f64; 3],
}

impl Transition {
    /// From Q_j's columns of [`DENSE_VARIABLES`] and the actuator step (α, β, γ).
    fn new(point: &DenseMap, actuator: [f64; 3]) -> Self {
        Self {
            columns: std::array::from_fn(|k| point.column(k).into_owned()),
            actuator,
        }
    }

    /// [A_j B_j], whole.
    #[cfg(test)]
    fn matrix(&self) -> SMatrix<f64, NZ, NY> {
        let mut r = SMatrix::<f64, NZ, NY>::zeros();
        for (column, &k) in self.columns.iter().zip(&DENSE_VARIABLES) {
            r.fixed_view_mut::<3, 1>(0, k).copy_from(column);
        }
        let [alpha, beta, gamma] = self.actuator;
        r[(ACTUATOR, ACTUATOR)] = alpha;
        r[(ACTUATOR, PREVIOUS_INPUT)] = beta;
        r[(ACTUATOR, INPUT)] = gamma;
        r[(PREVIOUS_INPUT, INPUT)] = 1.0;
        r[(SLACK, SLACK)] = 1.0;
        r
    }

    /// [A_j B_j] y.
    #[inline]
    pub fn apply(&self, y: &StageVector) -> StateVector {
        let [c0, c1, c2, ca, cp, cu] = &self.columns;
        let (ya, yp, yu) = (y[ACTUATOR], y[PREVIOUS_INPUT], y[INPUT]);
        let xi = c0 * y[0] + c1 * y[1] + c2 * y[2] + ca * ya + cp * yp + cu * yu;
        let [alpha, beta, gamma] = self.actuator;
        let next = alpha * ya + beta * yp + gamma * yu;
        StateVector::from([xi[0], xi[1], xi[2], next, yu, y[SLACK]])
    }

    /// [A_j B_j]ᵀ p.
    #[inline]
    pub fn tr_mul(&self, p: &StateVector) -> StageVector {
        let xi = p.fixed_rows::<3>(0);
        let mut v = StageVector::zeros();
        for (column, &k) in self.columns.iter().zip(&DENSE_VARIABLES) {
            v[k] = column.dot(&xi);
        }
        let [alpha, beta, gamma] = self.actuator;
        let next = p[ACTUATOR];
        v[ACTUATOR] += alpha * next;
        v[PREVIOUS_INPUT] += beta * next;
        v[INPUT] += gamma * next + p[PREVIOUS_INPUT];
        v[SLACK] += p[SLACK];
        v
    }

    /// [A_j B_j]ᵀ P [A_j B_j] for a symmetric P, whole: the reference of
    /// [`Self::add_congruence_upper`].
    #[cfg(test)]
    pub fn congruence(&self, p: &StateMatrix) -> StageMatrix {
        let r = self.matrix();
        r.tr_mul(&(p * r))
    }

    /// m += [A_j B_j]ᵀ P [A_j B_j] for a symmetric P, on m's upper triangle
    /// only (a ≤ b): the factorisation mirrors it once per stage.
    ///
    /// With [A_j B_j] = [Q; E], E the rows ACTUATOR..=SLACK (the actuator
    /// step and the shifts), this is Qᵀ P_ξξ Q + (C + Cᵀ) + Eᵀ P_EE E with
    /// C = Qᵀ P_ξE E.
    #[inline]
    pub fn add_congruence_upper(&self, p: &StateMatrix, m: &mut StageMatrix) {
        let q = &self.columns;
        // Qᵀ P_ξξ Q over Q's six non-zero columns (indices in DENSE_VARIABLES
        // ascend, so a ≤ b is k_a ≤ k_b).
        let p_xi = p.fixed_view::<3, 3>(0, 0);
        let t: [Vector3<f64>; 6] = std::array::from_fn(|k| p_xi * q[k]);
        for (kb, &b) in DENSE_VARIABLES.iter().enumerate() {
            for (ka, &a) in DENSE_VARIABLES[..=kb].iter().enumerate() {
                m[(a, b)] += q[ka].dot(&t[kb]);
            }
        }
        let [alpha, beta, gamma] = self.actuator;
        // C: row a of Qᵀ P_ξE at E's rows a_{j+1}, u_{j−1} ← u_j and σ ← σ,
        // spread over their columns (a_j, u_{j−1}, u_j), u_j and σ.
        let p_next = p.fixed_view::<3, 1>(0, ACTUATOR);
        let p_input = p.fixed_view::<3, 1>(0, PREVIOUS_INPUT);
        let p_slack = p.fixed_view::<3, 1>(0, SLACK);
        let next: [f64; 6] = std::array::from_fn(|k| q[k].dot(&p_next));
        let input: [f64; 6] = std::array::from_fn(|k| q[k].dot(&p_input));
        let slack: [f64; 6] = std::array::from_fn(|k| q[k].dot(&p_slack));
        // C's entries at (a, b) and (b, a) for a = ξ_F, ξ_L, ξ_V (b > a),
        // then a_j, u_{j−1}, u_j, whose diagonal entries C adds twice.
        for a in 0..3 {
            m[(a, ACTUATOR)] += alpha * next[a];
            m[(a, PREVIOUS_INPUT)] += beta * next[a];
            m[(a, SLACK)] += slack[a];
            m[(a, INPUT)] += gamma * next[a] + input[a];
        }
        let (ka, kp, ku) = (3, 4, 5);
        m[(ACTUATOR, ACTUATOR)] += 2.0 * alpha * next[ka];
        m[(ACTUATOR, PREVIOUS_INPUT)] += beta * next[ka] + alpha * next[kp];
        m[(ACTUATOR, SLACK)] += slack[ka];
        m[(ACTUATOR, INPUT)] += gamma * next[ka] + input[ka] + alpha * next[ku];
        m[(PREVIOUS_INPUT, PREVIOUS_INPUT)] += 2.0 * beta * next[kp];
        m[(PREVIOUS_INPUT, SLACK)] += slack[kp];
        m[(PREVIOUS_INPUT, INPUT)] += gamma * next[kp] + input[kp] + beta * next[ku];
        m[(SLACK, INPUT)] += slack[ku];
        m[(INPUT, INPUT)] += 2.0 * (gamma * next[ku] + input[ku]);
        // Eᵀ P_EE E, E's columns (α, 0, 0), (β, 0, 0), (0, 0, 1), (γ, 1, 0)
        // at a_j, u_{j−1}, σ, u_j.
        let (nn, ni, ns) = (
            p[(ACTUATOR, ACTUATOR)],
            p[(ACTUATOR, PREVIOUS_INPUT)],
            p[(ACTUATOR, SLACK)],
        );
        let (ii, is, ss) = (
            p[(PREVIOUS_INPUT, PREVIOUS_INPUT)],
            p[(PREVIOUS_INPUT, SLACK)],
            p[(SLACK, SLACK)],
        );
        let to_input = gamma * nn + ni;
        m[(ACTUATOR, ACTUATOR)] += alpha * alpha * nn;
        m[(ACTUATOR, PREVIOUS_INPUT)] += alpha * beta * nn;
        m[(ACTUATOR, SLACK)] += alpha * ns;
        m[(ACTUATOR, INPUT)] += alpha * to_input;
        m[(PREVIOUS_INPUT, PREVIOUS_INPUT)] += beta * beta * nn;
        m[(PREVIOUS_INPUT, SLACK)] += beta * ns;
        m[(PREVIOUS_INPUT, INPUT)] += beta * to_input;
        m[(INPUT, INPUT)] += gamma * to_input + (gamma * ni + ii);
        m[(SLACK, INPUT)] += gamma * ns + is;
        m[(SLACK, SLACK)] += ss;
    }
}

/// A row that bounds one variable alone: sign · y_j[index] ≤ d.
#[derive(Debug, Clone, Copy, Default)]
pub struct UnitRow {
    pub index: usize,
    pub sign: f64,
}

/// Why the stage form could not be built.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SingularDefect;

/// The stage QP: min Σ_j ½ y_jᵀ H_j y_j + h_jᵀ y_j + constant subject to the
/// dynamics and C y ≤ d, rows grouped by stage.
#[derive(Debug, Clone)]
pub struct StageQp {
    pub stages: usize,
    pub hessian: Vec<StageMatrix>,
    pub gradient: Vec<StageVector>,
    pub transitions: Vec<Transition>,
    pub offset: Vec<StateVector>,
    /// Every row as a dense vector, for the tests' reference kernels: the
    /// solver reads the tendon-force rows from `dense` and the unit rows
    /// from `unit_rows`, and an update does not write these.
    #[cfg(test)]
    pub rows: Vec<StageVector>,
    /// dense[k][r]: row r's coefficient of y[DENSE_VARIABLES[k]], for the
    /// tendon-force rows.
    dense: [Vec<f64>; 6],
    /// The unit rows' variable and sign, at their row numbers.
    pub unit_rows: Vec<UnitRow>,
    pub bounds: Vec<f64>,
    /// Rows of stage j: row_start[j]..row_start[j + 1], of which the unit
    /// rows are unit_start[j]..row_start[j + 1].
    pub row_start: Vec<usize>,
    pub unit_start: Vec<usize>,
    /// z_0 with σ = 0.
    pub initial: StateVector,
    /// The cost's constant, so that [`StageQp`] and Clarabel report the same cost.
    pub constant: f64,
    /// ξ_i = P_i y_j + p_i for the points i = 1..=K (index i), j = (i − 1) / M.
    points: Vec<(DenseMap, Vector3<f64>)>,
    collocation_per_zoh: usize,
    tracking_weight: f64,
    actuator_weight: f64,
    rate_weight: f64,
    slack_penalty: f64,
    actuator_min: f64,
    actuator_max: f64,
}

impl StageQp {
    /// Storage for horizons of up to `max_steps` ZOH periods.
    pub fn new(config: &ControllerConfig, f0_n: f64, max_steps: usize) -> Self {
        let m = config.nmpc.collocation_per_zoh;
        // Per stage: 2M tendon-force rows, two of the rate limit, the box.
        let rows = max_steps * (2 * m + 4) + 1;
        Self {
            stages: 0,
            hessian: vec![StageMatrix::zeros(); max_steps],
            gradient: vec![StageVector::zeros(); max_steps],
            transitions: vec![Transition::new(&DenseMap::zeros(), IDEAL_ACTUATOR_STEP); max_steps],
            offset: vec![StateVector::zeros(); max_steps],
            #[cfg(test)]
            rows: vec![StageVector::zeros(); rows],
            dense: std::array::from_fn(|_| vec![0.0; rows]),
            unit_rows: vec![UnitRow::default(); rows],
            bounds: vec![0.0; rows],
            row_start: vec![0; max_steps + 1],
            unit_start: vec![0; max_steps],
            initial: StateVector::zeros(),
            constant: 0.0,
            points: vec![(DenseMap::zeros(), Vector3::zeros()); max_steps * m + 1],
            collocation_per_zoh: m,
            tracking_weight: config.weights.tracking / m as f64,
            actuator_weight: config.weights.actuator,
            rate_weight: config.weights.actuator_rate,
            slack_penalty: config.nmpc.slack_penalty_per_n * f0_n,
            actuator_min: config.limits.actuator_min_n / f0_n,
            actuator_max: config.limits.actuator_max_n / f0_n,
        }
    }

    pub fn max_steps(&self) -> usize {
        self.hessian.len()
    }

    /// Rows the storage holds: the solver's size.
    pub fn max_rows(&self) -> usize {
        self.bounds.len()
    }

    /// The scaled state ξ_i (1 ≤ i ≤ K) of the stage variables `y`.
    pub fn point(&self, i: usize, y: &[StageVector]) -> Vector3<f64> {
        let (map, offset) = &self.points[i];
        map * dense_part(&y[(i - 1) / self.collocation_per_zoh]) + offset
    }

    /// Condenses the transcription at `lin` into `steps` stages.
    pub fn build(
        &mut self,
        tr: &Transcription,
        lin: &Linearisation,
        x0: &ForceState<f64>,
        desired_n: &[f64],
        (applied_force_n, last_command_n): (f64, f64),
        steps: usize,
    ) -> Result<(), SingularDefect> {
        let f0 = tr.f0_n();
        let x0a = x0.to_array();
        self.stages = steps;
        self.constant = 0.0;
        self.initial = StateVector::from([
            x0a[0] / tr.scale[0],
            x0a[1] / tr.scale[1],
            x0a[2] / tr.scale[2],
            applied_force_n / f0,
            last_command_n / f0,
            0.0,
        ]);
        let mut row = 0;
        for j in 0..steps {
            self.row_start[j] = row;
            row = self.build_stage(tr, lin, desired_n, j, row)?;
        }
        self.row_start[steps] = row;
        Ok(())
    }

    /// A tendon-force row c y ≤ d, which must have the shape of
    /// [`DENSE_VARIABLES`]: c[σ] = −1.
    fn push_row(&mut self, row: usize, c: StageVector, d: f64) -> usize {
        debug_assert!(c[SLACK] == -1.0);
        for (column, &k) in self.dense.iter_mut().zip(&DENSE_VARIABLES) {
            column[row] = c[k];
        }
        #[cfg(test)]
        {
            self.rows[row] = c;
        }
        self.bounds[row] = d;
        row + 1
    }

    /// sign · y[index] ≤ d; pushed after the stage's dense rows.
    fn push_unit_row(&mut self, row: usize, index: usize, sign: f64, d: f64) -> usize {
        self.unit_rows[row] = UnitRow { index, sign };
        #[cfg(test)]
        {
            self.rows[row] = StageVector::ith(index, sign);
        }
        self.bounds[row] = d;
        row + 1
    }

    /// The tendon-force rows of stage j: their six coefficient columns and
    /// the row range, to index a per-row vector with.
    #[inline]
    fn dense_rows(&self, j: usize) -> ([&[f64]; 6], std::ops::Range<usize>) {
        let rows = self.row_start[j]..self.unit_start[j];
        (std::array::from_fn(|k| &self.dense[k][rows.clone()]), rows)
    }

    /// out_r = (C_j y)_r for every row r of stage j (`out` indexed by row number).
    #[inline]
    pub fn rows_mul(&self, j: usize, y: &StageVector, out: &mut [f64]) {
        let ([c0, c1, c2, ca, cp, cu], rows) = self.dense_rows(j);
        let (y0, y1, y2, sigma) = (y[0], y[1], y[2], y[SLACK]);
        let (ya, yp, yu) = (y[ACTUATOR], y[PREVIOUS_INPUT], y[INPUT]);
        let columns = c0.iter().zip(c1).zip(c2).zip(ca).zip(cp).zip(cu);
        for (o, (((((x0, x1), x2), xa), xp), xu)) in out[rows].iter_mut().zip(columns) {
            *o = x0 * y0 + x1 * y1 + x2 * y2 + xa * ya + xp * yp + xu * yu - sigma;
        }
        let units = self.unit_start[j]..self.row_start[j + 1];
        for (o, u) in out[units.clone()].iter_mut().zip(&self.unit_rows[units]) {
            *o = u.sign * y[u.index];
        }
    }

    /// g += C_jᵀ w over the rows of stage j (`w` indexed by row number).
    #[inline]
    pub fn add_rows_tr_mul(&self, j: usize, g: &mut StageVector, w: &[f64]) {
        let ([c0, c1, c2, ca, cp, cu], rows) = self.dense_rows(j);
        let mut sum = [0.0f64; 7];
        let columns = c0.iter().zip(c1).zip(c2).zip(ca).zip(cp).zip(cu);
        for (w, (((((x0, x1), x2), xa), xp), xu)) in w[rows].iter().zip(columns) {
            sum[0] += w * x0;
            sum[1] += w * x1;
            sum[2] += w * x2;
            sum[3] += w * xa;
            sum[4] += w * xp;
            sum[5] += w * xu;
            sum[6] += w;
        }
        g[0] += sum[0];
        g[1] += sum[1];
        g[2] += sum[2];
        g[ACTUATOR] += sum[3];
        g[PREVIOUS_INPUT] += sum[4];
        g[INPUT] += sum[5];
        g[SLACK] -= sum[6];
        let units = self.unit_start[j]..self.row_start[j + 1];
        for (w, u) in w[units.clone()].iter().zip(&self.unit_rows[units]) {
            g[u.index] += u.sign * w;
        }
    }

    /// m += C_jᵀ diag(w) C_j on m's upper triangle only (a ≤ b), over the
    /// rows of stage j (`w` indexed by row number).
    #[inline]
    pub fn add_rows_congruence_upper(&self, j: usize, m: &mut StageMatrix, w: &[f64]) {
        let ([c0, c1, c2, ca, cp, cu], rows) = self.dense_rows(j);
        // Σ w cₐ c_b over the 21 pairs of the six stored coefficients, then
        // Σ w cₐ (the σ column, coefficient −1) and Σ w (σ with itself).
        let mut pair = [0.0f64; 21];
        let mut single = [0.0f64; 7];
        let columns = c0.iter().zip(c1).zip(c2).zip(ca).zip(cp).zip(cu);
        for (&w, (((((&x0, &x1), &x2), &xa), &xp), &xu)) in w[rows].iter().zip(columns) {
            let (w0, w1, w2, wa, wp, wu) = (w * x0, w * x1, w * x2, w * xa, w * xp, w * xu);
            pair[0] += w0 * x0;
            pair[1] += w0 * x1;
            pair[2] += w0 * x2;
            pair[3] += w0 * xa;
            pair[4] += w0 * xp;
            pair[5] += w0 * xu;
            pair[6] += w1 * x1;
            pair[7] += w1 * x2;
            pair[8] += w1 * xa;
            pair[9] += w1 * xp;
            pair[10] += w1 * xu;
            pair[11] += w2 * x2;
            pair[12] += w2 * xa;
            pair[13] += w2 * xp;
            pair[14] += w2 * xu;
            pair[15] += wa * xa;
            pair[16] += wa * xp;
            pair[17] += wa * xu;
            pair[18] += wp * xp;
            pair[19] += wp * xu;
            pair[20] += wu * xu;
            single[0] += w0;
            single[1] += w1;
            single[2] += w2;
            single[3] += wa;
            single[4] += wp;
            single[5] += wu;
            single[6] += w;
        }
        add_pairs_upper(m, &pair);
        // SLACK lies between u_{j−1} and u_j: above the diagonal it is the
        // column of the entries before it and the row of u_j's.
        m[(0, SLACK)] -= single[0];
        m[(1, SLACK)] -= single[1];
        m[(2, SLACK)] -= single[2];
        m[(ACTUATOR, SLACK)] -= single[3];
        m[(PREVIOUS_INPUT, SLACK)] -= single[4];
        m[(SLACK, INPUT)] -= single[5];
        m[(SLACK, SLACK)] += single[6];
        let units = self.unit_start[j]..self.row_start[j + 1];
        for (w, u) in w[units.clone()].iter().zip(&self.unit_rows[units]) {
            m[(u.index, u.index)] += w;
        }
    }

    /// m += C_jᵀ diag(w) C_j from the dense rows, whole: the reference of
    /// [`Self::add_rows_congruence_upper`].
    #[cfg(test)]
    pub fn add_rows_congruence(&self, j: usize, m: &mut StageMatrix, w: &[f64]) {
        let rows = self.row_start[j]..self.row_start[j + 1];
        for (w, c) in w[rows.clone()].iter().zip(&self.rows[rows]) {
            m.ger(*w, c, c, 1.0);
        }
    }

    /// The actuator's rate limit, |u_j − a(d)| − σ ≤ R·max(τ, T) (module
    /// [`super::actuator`]), as two dense rows; none when the rate is
    /// unlimited. They share the bound's slack, so that no plan is ever
    /// infeasible.
    fn push_rate_rows(&mut self, actuator: &StageActuator, per_f0: f64, mut row: usize) -> usize {
        let Some(step_n) = actuator.max_target_step_n() else {
            return row;
        };
        let [at_a, at_previous, _] = actuator.at_step();
        for sign in [1.0, -1.0] {
            let mut c = StageVector::zeros();
            c[INPUT] = sign;
            c[ACTUATOR] = -sign * at_a;
            c[PREVIOUS_INPUT] = -sign * at_previous;
            c[SLACK] = -1.0;
            row = self.push_row(row, c, step_n * per_f0);
        }
        row
    }

    /// Stage j: its M intervals, cost, bounds and the map to z_{j+1}.
    fn build_stage(
        &mut self,
        tr: &Transcription,
        lin: &Linearisation,
        desired_n: &[f64],
        j: usize,
        mut row: usize,
    ) -> Result<usize, SingularDefect> {
        let per_f0 = 1.0 / tr.f0_n();
        let threshold = tr.threshold_n * per_f0;
        let m = self.collocation_per_zoh;
        let tw = self.tracking_weight;
        // The tracking terms' Hessian and gradient over DENSE_VARIABLES.
        let mut tracking_h = Matrix6::zeros();
        let mut tracking_g = DenseVector::zeros();
        let mut point = DenseMap::zeros();
        point.fixed_view_mut::<3, 3>(0, 0).fill_with_identity();
        let mut offset = Vector3::zeros();
        for q in 0..m {
            let i = j * m + q;
            let d = tr.interval(lin, i, &lin.actuator().interval(q));
            let left = Matrix3::from_fn(|r, c| d.left[r][c]);
            let right_inv = Matrix3::from_fn(|r, c| d.right[r][c])
                .try_inverse()
                .ok_or(SingularDefect)?;
            // ξ_{i+1} = J_{i+1}⁻¹ (rhs − J_i ξ_i − G (a_j, u_{j−1}, u_j)).
            let mut driven = -left * point;
            for (r, gains) in d.input.iter().enumerate() {
                for (k, gain) in gains.iter().enumerate() {
                    driven[(r, 3 + k)] -= gain;
                }
            }
            let next = right_inv * driven;
            let next_offset = right_inv * (Vector3::from(d.rhs) - left * offset);
            let (gl, gr) = (Vector3::from(d.mid_left), Vector3::from(d.mid_right));
            let mid = point.tr_mul(&gl) + next.tr_mul(&gr);
            let mid_bound = d.mid_rhs - gl.dot(&offset) - gr.dot(&next_offset);
            row = self.push_row(row, stage_vector(&mid, -1.0), mid_bound);
            let force: DenseVector = next.row(0).transpose();
            row = self.push_row(row, stage_vector(&force, -1.0), threshold - next_offset[0]);
            // tw (ξ_F − F_des/F0)², eq. (8)'s tracking term.
            let miss = next_offset[0] - desired_n[i + 1] * per_f0;
            tracking_h.ger(2.0 * tw, &force, &force, 1.0);
            tracking_g.axpy(2.0 * tw * miss, &force, 1.0);
            self.constant += tw * miss * miss;
            self.points[i + 1] = (next, next_offset);
            point = next;
            offset = next_offset;
        }
        let mut h = StageMatrix::zeros();
        let mut g = StageVector::zeros();
        for (a, &ya) in DENSE_VARIABLES.iter().enumerate() {
            g[ya] = tracking_g[a];
            for (b, &yb) in DENSE_VARIABLES.iter().enumerate() {
                h[(ya, yb)] = tracking_h[(a, b)];
            }
        }
        let (w1, w2) = (self.actuator_weight, self.rate_weight);
        h[(INPUT, INPUT)] += 2.0 * (w1 + w2);
        h[(PREVIOUS_INPUT, PREVIOUS_INPUT)] += 2.0 * w2;
        h[(INPUT, PREVIOUS_INPUT)] -= 2.0 * w2;
        h[(PREVIOUS_INPUT, INPUT)] -= 2.0 * w2;
        row = self.push_rate_rows(lin.actuator(), per_f0, row);
        self.unit_start[j] = row;
        row = self.push_unit_row(row, INPUT, 1.0, self.actuator_max);
        row = self.push_unit_row(row, INPUT, -1.0, -self.actuator_min);
        if j == 0 {
            g[SLACK] += self.slack_penalty;
            row = self.push_unit_row(row, SLACK, -1.0, 0.0);
        }
        self.hessian[j] = h;
        self.gradient[j] = g;
        self.transitions[j] = Transition::new(&point, lin.actuator().end());
        self.offset[j] = StateVector::from([offset[0], offset[1], offset[2], 0.0, 0.0, 0.0]);
        Ok(row)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A deterministic, irregular fill in [-1, 1).
    fn fill(seed: usize) -> impl FnMut() -> f64 {
        let mut k = seed as f64;
        move || {
            k += 1.0;
            (k * 12.9898).sin() * 43_758.545_3 % 1.0
        }
    }

    fn upper_differs(a: &StageMatrix, b: &StageMatrix) -> f64 {
        let mut worst = 0.0f64;
        for col in 0..NY {
            for row in 0..=col {
                worst = worst.max((a[(row, col)] - b[(row, col)]).abs());
            }
        }
        worst
    }

    #[test]
    fn the_stage_kernels_match_the_whole_rows() {
        for seed in 0..20 {
            let mut next = fill(seed * 100);
            let step = [next(), next(), next()];
            let transition = Transition::new(&DenseMap::from_fn(|_, _| next()), step);
            let matrix = transition.matrix();
            let y = StageVector::from_fn(|_, _| next());
            assert!((transition.apply(&y) - matrix * y).amax() < 1e-13);
            let z = StateVector::from_fn(|_, _| next());
            assert!((transition.tr_mul(&z) - matrix.tr_mul(&z)).amax() < 1e-13);
            let half = StateMatrix::from_fn(|_, _| next());
            let p = half + half.transpose();
            let h = StageMatrix::from_fn(|_, _| next());
            let h = h + h.transpose();
            let mut upper = h;
            transition.add_congruence_upper(&p, &mut upper);
            assert!(upper_differs(&upper, &(h + transition.congruence(&p))) < 1e-13);
            // The ideal step: a_{j+1} = u_j.
            let ideal = Transition::new(&DenseMap::from_fn(|_, _| next()), IDEAL_ACTUATOR_STEP);
            let shifted = ideal.apply(&y);
            assert!(shifted[ACTUATOR] == y[INPUT] && shifted[PREVIOUS_INPUT] == y[INPUT]);

            let mut qp = StageQp::new(&ControllerConfig::default(), 3000.0, 2);
            qp.row_start[0] = 0;
            let mut row = 0;
            for _ in 0..5 {
                let mut c = StageVector::from_fn(|_, _| next());
                c[SLACK] = -1.0;
                row = qp.push_row(row, c, next());
            }
            qp.unit_start[0] = row;
            row = qp.push_unit_row(row, INPUT, 1.0, next());
            row = qp.push_unit_row(row, SLACK, -1.0, 0.0);
            qp.row_start[1] = row;
            let weights: Vec<f64> = (0..row).map(|_| next().abs() + 0.1).collect();
            let (mut upper, mut whole) = (h, h);
            qp.add_rows_congruence_upper(0, &mut upper, &weights);
            qp.add_rows_congruence(0, &mut whole, &weights);
            assert!(upper_differs(&upper, &whole) < 1e-13);

            let y = StageVector::from_fn(|_, _| next());
            let mut product = vec![0.0; row];
            qp.rows_mul(0, &y, &mut product);
            let mut transposed = y;
            qp.add_rows_tr_mul(0, &mut transposed, &weights);
            let mut reference = y;
            for r in 0..row {
                assert!((product[r] - qp.rows[r].dot(&y)).abs() < 1e-13);
                reference += qp.rows[r] * weights[r];
            }
            assert!((transposed - reference).amax() < 1e-13);
            assert!(upper_differs(&upper, &whole) < 1e-13);
        }
    }
}
