//! The NMPC's QP as a chain of stages, one per ZOH period, for the
//! structure-exploiting solver ([`super::riccati`]).
//!
//! The QP has three couplings that a plain stage chain x_{j+1} = A x_j + B u_j
//! does not: the actuator force is held over M collocation intervals, its rate
//! w2 (u_j − u_{j−1})² links neighbouring inputs, and one slack σ is shared by
//! every bound. Each stage is therefore one ZOH period, with
//!
//! - the stage state z_j = (ξ_F, ξ_L, ξ_V at point jM, u_{j−1}, σ) and input u_j;
//! - the M − 1 inner points eliminated through the (implicit, 3×3) defects,
//!   so each inner point, its tracking term and its bounds are affine in (z_j, u_j);
//! - z_{j+1} = A_j z_j + B_j u_j + c_j with u_{j−1} ← u_j and σ ← σ;
//! - z_0 = (ξ(x_0), F_ac,applied / F0, σ) with σ the one free entry.
//!
//! The solver's work per interior-point iteration is in products with these
//! blocks, so their known zeros are kept out of them: the actuator box and
//! σ ≥ 0 are [`UnitRow`]s (a diagonal entry of C_jᵀ Λ S⁻¹ C_j, not a rank-one
//! update), a tendon-force row is stored as the four coefficients it can have
//! ([`DENSE_VARIABLES`], column by column over the rows, so the solver's sums
//! run down contiguous memory), and [`Transition`] holds only the three rows
//! of A_j that are not the shifts u_{j−1} ← u_j and σ ← σ.
//!
//! This is the same QP as Clarabel's (same variables after elimination, same
//! constraints, same cost); the elimination is exact up to rounding.

use super::defects::Transcription;
use super::trajectory::Linearisation;
use crate::ControllerConfig;
use model::ForceState;
use nalgebra::{Matrix3, Matrix4, SMatrix, SVector, Vector3, Vector4};

/// Stage state size: ξ (3), u_{j−1}, σ.
pub const NZ: usize = 5;
/// Stage variables y_j = (z_j, u_j).
pub const NY: usize = 6;
/// Index of u_{j−1}, σ and u_j in y_j.
pub const PREVIOUS_INPUT: usize = 3;
pub const SLACK: usize = 4;
pub const INPUT: usize = 5;

/// The variables a tendon-force row reads: ξ_F, ξ_L, ξ_V and u_j. Its σ
/// coefficient is −1 (the bound is softened by σ) and its u_{j−1}
/// coefficient 0 (no inner point depends on the force held over the
/// previous period), so these four are all it stores.
pub const DENSE_VARIABLES: [usize; 4] = [0, 1, 2, INPUT];

pub type StageVector = SVector<f64, NY>;
pub type StageMatrix = SMatrix<f64, NY, NY>;
pub type StateVector = SVector<f64, NZ>;
pub type StateMatrix = SMatrix<f64, NZ, NZ>;
/// An inner point ξ_i as a function of y_j, whole (for the tests' references).
#[cfg(test)]
type PointMap = SMatrix<f64, 3, NY>;
/// An inner point ξ_i as a function of the entries of y_j it depends on, its
/// [`DENSE_VARIABLES`] (it depends on neither u_{j−1} nor σ).
type DenseMap = SMatrix<f64, 3, 4>;

/// The entries of y of [`DENSE_VARIABLES`].
#[inline]
fn dense_part(y: &StageVector) -> Vector4<f64> {
    Vector4::new(y[0], y[1], y[2], y[INPUT])
}

/// The stage vector with `v` at [`DENSE_VARIABLES`], `slack` at σ and 0 at u_{j−1}.
#[inline]
fn stage_vector(v: &Vector4<f64>, slack: f64) -> StageVector {
    StageVector::from([v[0], v[1], v[2], 0.0, slack, v[3]])
}

/// [A_j B_j]: ξ_{j+1} = Q_j y_j (+ c_j), u_j ← u_j as the next stage's
/// u_{j−1}, σ ← σ. Only Q_j is stored; the products skip the shifts' zeros.
#[derive(Debug, Clone, Copy)]
pub struct Transition {
    /// Q_j's columns of [`DENSE_VARIABLES`]: its u_{j−1} and σ columns are
    /// zero, as for every inner point.
    columns: [Vector3<f64>; 4],
}

impl Transition {
    /// From Q_j's columns of [`DENSE_VARIABLES`].
    fn new(point: &DenseMap) -> Self {
        Self {
            columns: std::array::from_fn(|k| point.column(k).into_owned()),
        }
    }

    /// Q_j, whole.
    #[cfg(test)]
    fn point(&self) -> PointMap {
        let mut q = PointMap::zeros();
        for (column, &k) in self.columns.iter().zip(&DENSE_VARIABLES) {
            q.set_column(k, column);
        }
        q
    }

    /// [A_j B_j] y.
    #[inline]
    pub fn apply(&self, y: &StageVector) -> StateVector {
        let [c0, c1, c2, cu] = &self.columns;
        let xi = c0 * y[0] + c1 * y[1] + c2 * y[2] + cu * y[INPUT];
        StateVector::from([xi[0], xi[1], xi[2], y[INPUT], y[SLACK]])
    }

    /// [A_j B_j]ᵀ p.
    #[inline]
    pub fn tr_mul(&self, p: &StateVector) -> StageVector {
        let xi = p.fixed_rows::<3>(0);
        let mut v = StageVector::zeros();
        for (column, &k) in self.columns.iter().zip(&DENSE_VARIABLES) {
            v[k] = column.dot(&xi);
        }
        v[INPUT] += p[PREVIOUS_INPUT];
        v[SLACK] += p[SLACK];
        v
    }

    /// [A_j B_j]ᵀ P [A_j B_j] for a symmetric P, whole: the reference of
    /// [`Self::add_congruence_upper`].
    #[cfg(test)]
    pub fn congruence(&self, p: &StateMatrix) -> StageMatrix {
        let q = &self.point();
        let mut m = q.tr_mul(&(p.fixed_view::<3, 3>(0, 0) * q));
        let to_input = q.tr_mul(&p.fixed_view::<3, 1>(0, PREVIOUS_INPUT));
        let to_slack = q.tr_mul(&p.fixed_view::<3, 1>(0, SLACK));
        for k in 0..NY {
            m[(k, INPUT)] += to_input[k];
            m[(INPUT, k)] += to_input[k];
            m[(k, SLACK)] += to_slack[k];
            m[(SLACK, k)] += to_slack[k];
        }
        m[(INPUT, INPUT)] += p[(PREVIOUS_INPUT, PREVIOUS_INPUT)];
        m[(INPUT, SLACK)] += p[(PREVIOUS_INPUT, SLACK)];
        m[(SLACK, INPUT)] += p[(SLACK, PREVIOUS_INPUT)];
        m[(SLACK, SLACK)] += p[(SLACK, SLACK)];
        m
    }

    /// m += [A_j B_j]ᵀ P [A_j B_j] for a symmetric P, on m's upper triangle
    /// only (a ≤ b): the factorisation mirrors it once per stage.
    #[inline]
    pub fn add_congruence_upper(&self, p: &StateMatrix, m: &mut StageMatrix) {
        let q = &self.columns;
        // Qᵀ P_ξξ Q over Q's four non-zero columns (indices in DENSE_VARIABLES
        // ascend, so a ≤ b is k_a ≤ k_b).
        let p_xi = p.fixed_view::<3, 3>(0, 0);
        let t: [Vector3<f64>; 4] = std::array::from_fn(|k| p_xi * q[k]);
        for (kb, &b) in DENSE_VARIABLES.iter().enumerate() {
            for (ka, &a) in DENSE_VARIABLES[..=kb].iter().enumerate() {
                m[(a, b)] += q[ka].dot(&t[kb]);
            }
        }
        // The shifts u_{j−1} ← u_j and σ ← σ: rows INPUT and SLACK of [A B]
        // are unit rows, coupled to ξ through P's columns PREVIOUS_INPUT and SLACK.
        let p_input = p.fixed_view::<3, 1>(0, PREVIOUS_INPUT);
        let p_slack = p.fixed_view::<3, 1>(0, SLACK);
        for (column, &a) in q.iter().zip(&DENSE_VARIABLES) {
            m[(a, INPUT)] += column.dot(&p_input);
        }
        let [.., q_input] = q;
        m[(INPUT, INPUT)] += q_input.dot(&p_input);
        for (column, &a) in q[..3].iter().zip(&DENSE_VARIABLES) {
            m[(a, SLACK)] += column.dot(&p_slack);
        }
        m[(SLACK, INPUT)] += q_input.dot(&p_slack);
        m[(INPUT, INPUT)] += p[(PREVIOUS_INPUT, PREVIOUS_INPUT)];
        m[(SLACK, INPUT)] += p[(PREVIOUS_INPUT, SLACK)];
        m[(SLACK, SLACK)] += p[(SLACK, SLACK)];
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
    dense: [Vec<f64>; 4],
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
        let rows = max_steps * (2 * m + 2) + 1;
        Self {
            stages: 0,
            hessian: vec![StageMatrix::zeros(); max_steps],
            gradient: vec![StageVector::zeros(); max_steps],
            transitions: vec![Transition::new(&DenseMap::zeros()); max_steps],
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
        applied_force_n: f64,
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
    /// [`DENSE_VARIABLES`]: c[u_{j−1}] = 0 and c[σ] = −1.
    fn push_row(&mut self, row: usize, c: StageVector, d: f64) -> usize {
        debug_assert!(c[PREVIOUS_INPUT] == 0.0 && c[SLACK] == -1.0);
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

    /// The tendon-force rows of stage j: their four coefficient columns and
    /// the row range, to index a per-row vector with.
    #[inline]
    fn dense_rows(&self, j: usize) -> ([&[f64]; 4], std::ops::Range<usize>) {
        let rows = self.row_start[j]..self.unit_start[j];
        (std::array::from_fn(|k| &self.dense[k][rows.clone()]), rows)
    }

    /// out_r = (C_j y)_r for every row r of stage j (`out` indexed by row number).
    #[inline]
    pub fn rows_mul(&self, j: usize, y: &StageVector, out: &mut [f64]) {
        let ([c0, c1, c2, cu], rows) = self.dense_rows(j);
        let (y0, y1, y2, yu, sigma) = (y[0], y[1], y[2], y[INPUT], y[SLACK]);
        for ((((o, x0), x1), x2), xu) in out[rows].iter_mut().zip(c0).zip(c1).zip(c2).zip(cu) {
            *o = x0 * y0 + x1 * y1 + x2 * y2 + xu * yu - sigma;
        }
        let units = self.unit_start[j]..self.row_start[j + 1];
        for (o, u) in out[units.clone()].iter_mut().zip(&self.unit_rows[units]) {
            *o = u.sign * y[u.index];
        }
    }

    /// g += C_jᵀ w over the rows of stage j (`w` indexed by row number).
    #[inline]
    pub fn add_rows_tr_mul(&self, j: usize, g: &mut StageVector, w: &[f64]) {
        let ([c0, c1, c2, cu], rows) = self.dense_rows(j);
        let mut sum = [0.0f64; 5];
        for ((((w, x0), x1), x2), xu) in w[rows].iter().zip(c0).zip(c1).zip(c2).zip(cu) {
            sum[0] += w * x0;
            sum[1] += w * x1;
            sum[2] += w * x2;
            sum[3] += w * xu;
            sum[4] += w;
        }
        for (k, &a) in DENSE_VARIABLES.iter().enumerate() {
            g[a] += sum[k];
        }
        g[SLACK] -= sum[4];
        let units = self.unit_start[j]..self.row_start[j + 1];
        for (w, u) in w[units.clone()].iter().zip(&self.unit_rows[units]) {
            g[u.index] += u.sign * w;
        }
    }

    /// m += C_jᵀ diag(w) C_j on m's upper triangle only (a ≤ b), over the
    /// rows of stage j (`w` indexed by row number).
    #[inline]
    pub fn add_rows_congruence_upper(&self, j: usize, m: &mut StageMatrix, w: &[f64]) {
        let ([c0, c1, c2, cu], rows) = self.dense_rows(j);
        // Σ w cₐ c_b over the ten pairs of the four stored coefficients, then
        // Σ w cₐ (the σ column, coefficient −1) and Σ w (σ with itself).
        let mut pair = [0.0f64; 10];
        let mut single = [0.0f64; 5];
        for ((((&w, &x0), &x1), &x2), &xu) in w[rows].iter().zip(c0).zip(c1).zip(c2).zip(cu) {
            let (w0, w1, w2, wu) = (w * x0, w * x1, w * x2, w * xu);
            pair[0] += w0 * x0;
            pair[1] += w0 * x1;
            pair[2] += w0 * x2;
            pair[3] += w0 * xu;
            pair[4] += w1 * x1;
            pair[5] += w1 * x2;
            pair[6] += w1 * xu;
            pair[7] += w2 * x2;
            pair[8] += w2 * xu;
            pair[9] += wu * xu;
            single[0] += w0;
            single[1] += w1;
            single[2] += w2;
            single[3] += wu;
            single[4] += w;
        }
        let mut k = 0;
        for (i, &a) in DENSE_VARIABLES.iter().enumerate() {
            for &b in &DENSE_VARIABLES[i..] {
                m[(a, b)] += pair[k];
                k += 1;
            }
        }
        // SLACK lies between ξ_V and u_j: above the diagonal it is the
        // column of ξ's entries and the row of u_j's.
        for (a, sum) in [0, 1, 2].into_iter().zip(single) {
            m[(a, SLACK)] -= sum;
        }
        m[(SLACK, INPUT)] -= single[3];
        m[(SLACK, SLACK)] += single[4];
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
        let mut tracking_h = Matrix4::zeros();
        let mut tracking_g = Vector4::zeros();
        let mut point = DenseMap::zeros();
        point.fixed_view_mut::<3, 3>(0, 0).fill_with_identity();
        let mut offset = Vector3::zeros();
        for q in 0..m {
            let i = j * m + q;
            let d = tr.interval(lin, i);
            let left = Matrix3::from_fn(|r, c| d.left[r][c]);
            let right_inv = Matrix3::from_fn(|r, c| d.right[r][c])
                .try_inverse()
                .ok_or(SingularDefect)?;
            // ξ_{i+1} = J_{i+1}⁻¹ (rhs − J_i ξ_i − g e_V u).
            let mut driven = -left * point;
            driven[(2, 3)] -= tr.input_gain;
            let next = right_inv * driven;
            let next_offset = right_inv * (Vector3::from(d.rhs) - left * offset);
            let (gl, gr) = (Vector3::from(d.mid_left), Vector3::from(d.mid_right));
            let mid = point.tr_mul(&gl) + next.tr_mul(&gr);
            let mid_bound = d.mid_rhs - gl.dot(&offset) - gr.dot(&next_offset);
            row = self.push_row(row, stage_vector(&mid, -1.0), mid_bound);
            let force: Vector4<f64> = next.row(0).transpose();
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
        self.unit_start[j] = row;
        row = self.push_unit_row(row, INPUT, 1.0, self.actuator_max);
        row = self.push_unit_row(row, INPUT, -1.0, -self.actuator_min);
        if j == 0 {
            g[SLACK] += self.slack_penalty;
            row = self.push_unit_row(row, SLACK, -1.0, 0.0);
        }
        self.hessian[j] = h;
        self.gradient[j] = g;
        self.transitions[j] = Transition::new(&point);
        self.offset[j] = StateVector::from([offset[0], offset[1], offset[2], 0.0, 0.0]);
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
            let transition = Transition::new(&DenseMap::from_fn(|_, _| next()));
            let point = transition.point();
            let y = StageVector::from_fn(|_, _| next());
            let xi = point * y;
            let applied = StateVector::from([xi[0], xi[1], xi[2], y[INPUT], y[SLACK]]);
            assert!((transition.apply(&y) - applied).amax() < 1e-13);
            let z = StateVector::from_fn(|_, _| next());
            let mut shifted = point.tr_mul(&z.fixed_rows::<3>(0));
            shifted[INPUT] += z[PREVIOUS_INPUT];
            shifted[SLACK] += z[SLACK];
            assert!((transition.tr_mul(&z) - shifted).amax() < 1e-13);
            let half = StateMatrix::from_fn(|_, _| next());
            let p = half + half.transpose();
            let h = StageMatrix::from_fn(|_, _| next());
            let h = h + h.transpose();
            let mut upper = h;
            transition.add_congruence_upper(&p, &mut upper);
            assert!(upper_differs(&upper, &(h + transition.congruence(&p))) < 1e-13);

            let mut qp = StageQp::new(&ControllerConfig::default(), 3000.0, 2);
            qp.row_start[0] = 0;
            let mut row = 0;
            for _ in 0..5 {
                let mut c = StageVector::from_fn(|_, _| next());
                c[PREVIOUS_INPUT] = 0.0;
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
