//! The shape of the Clarabel QP ([`super::qp`]): its variables and rows,
//! which variable enters which row, and where each entry the linearisation
//! sets sits in A's nzval. The entries are listed row by row and sorted
//! into columns once, at construction.
//!
//! Variables: ξ_1..ξ_K, u_0..u_{N−1}, σ, and with a lagging actuator
//! a_1..a_{N−1} (a_0 is measured). Rows: the 3K defects and, with a lagging
//! actuator, the N − 1 transitions a_{j+1} = α a_j + β u_{j−1} + γ u_j (the
//! zero cone); then the K point and K midpoint bounds, the 2N actuator
//! bounds, σ ≥ 0 and, with a rate limit, 2N rate rows (the nonnegative cone).

use super::actuator::StageActuator;

/// An entry that does not exist: its variable is data (a_0, u_{−1}) or the
/// ideal actuator has none there.
pub const NONE: usize = usize::MAX;

/// The QP's variables and rows.
#[derive(Debug, Clone, Copy)]
pub struct Shape {
    /// Collocation intervals K, M per stage, N stages.
    pub k: usize,
    pub m: usize,
    pub steps: usize,
    /// Whether the actuator lags: a_1..a_{N−1} and their transitions.
    pub actuated: bool,
    /// Whether the actuator's rate limit has rows.
    pub rate_limited: bool,
}

impl Shape {
    fn transitions(self) -> usize {
        if self.actuated { self.steps - 1 } else { 0 }
    }
    pub fn equalities(self) -> usize {
        3 * self.k + self.transitions()
    }
    /// The row that defines a_{j+1}, j = 0..N−2.
    pub fn transition(self, j: usize) -> usize {
        3 * self.k + j
    }
    /// Point i's bound, i = 1..=K.
    pub fn bound(self, i: usize) -> usize {
        self.equalities() + i - 1
    }
    /// Midpoint i + ½'s bound, i = 0..K−1.
    pub fn mid_bound(self, i: usize) -> usize {
        self.equalities() + self.k + i
    }
    pub fn u_max(self, j: usize) -> usize {
        self.equalities() + 2 * self.k + j
    }
    pub fn u_min(self, j: usize) -> usize {
        self.equalities() + 2 * self.k + self.steps + j
    }
    pub fn slack(self) -> usize {
        self.equalities() + 2 * self.k + 2 * self.steps
    }
    /// Stage j's rate row of `sign` index s (0: +, 1: −).
    pub fn rate(self, j: usize, s: usize) -> usize {
        self.slack() + 1 + 2 * j + s
    }
    pub fn rows(self) -> usize {
        self.slack() + 1 + if self.rate_limited { 2 * self.steps } else { 0 }
    }
    pub fn inequalities(self) -> usize {
        self.rows() - self.equalities()
    }
    pub fn state(self, i: usize, c: usize) -> usize {
        3 * (i - 1) + c
    }
    pub fn input(self, j: usize) -> usize {
        3 * self.k + j
    }
    pub fn sigma(self) -> usize {
        3 * self.k + self.steps
    }
    /// a_j, j = 1..N−1.
    pub fn actuator(self, j: usize) -> usize {
        self.sigma() + j
    }
    pub fn variables(self) -> usize {
        self.sigma() + 1 + self.transitions()
    }
    /// The variables (a_j, u_{j−1}, u_j) of stage j, [`NONE`] where data.
    pub fn stage_variables(self, j: usize) -> [usize; 3] {
        if j == 0 {
            [NONE, NONE, self.input(0)]
        } else {
            [self.actuator(j), self.input(j - 1), self.input(j)]
        }
    }
}

/// A's pattern and where its entries sit.
#[derive(Debug, Clone)]
pub struct Pattern {
    pub colptr: Vec<usize>,
    pub rowval: Vec<usize>,
    /// (defect i−1, ξ_i) and (defect i, ξ_i), row-major 3×3, for i = 1..=K.
    pub into_point: Vec<[usize; 9]>,
    pub out_of_point: Vec<[usize; 9]>,
    /// (midpoint bound i−1, ξ_i) and (midpoint bound i, ξ_i) per component.
    pub into_midpoint: Vec<[usize; 3]>,
    pub out_of_midpoint: Vec<[usize; 3]>,
    /// (defect i row r, stage variable c of (a_j, u_{j−1}, u_j)), i = 0..K−1.
    pub into_input: Vec<[[usize; 3]; 3]>,
    /// The entries that never change, with their values.
    pub constants: Vec<(usize, f64)>,
}

/// A's entries as (row, column), and what each becomes once sorted.
struct Entries {
    list: Vec<(usize, usize)>,
}

impl Entries {
    fn add(&mut self, row: usize, col: usize) -> usize {
        self.list.push((row, col));
        self.list.len() - 1
    }
}

/// The pattern of `shape`, the actuator's constant entries from `actuator`.
pub fn pattern(shape: Shape, actuator: &StageActuator) -> Pattern {
    let s = shape;
    let mut e = Entries { list: Vec::new() };
    let mut constants = Vec::new();
    let mut into_point = vec![[NONE; 9]; s.k + 1];
    let mut out_of_point = vec![[NONE; 9]; s.k + 1];
    let mut into_midpoint = vec![[NONE; 3]; s.k + 1];
    let mut out_of_midpoint = vec![[NONE; 3]; s.k + 1];
    let mut into_input = vec![[[NONE; 3]; 3]; s.k];
    for i in 1..=s.k {
        for c in 0..3 {
            let col = s.state(i, c);
            for r in 0..3 {
                into_point[i][r * 3 + c] = e.add(3 * (i - 1) + r, col);
                if i < s.k {
                    out_of_point[i][r * 3 + c] = e.add(3 * i + r, col);
                }
            }
            into_midpoint[i][c] = e.add(s.mid_bound(i - 1), col);
            if i < s.k {
                out_of_midpoint[i][c] = e.add(s.mid_bound(i), col);
            }
        }
        constants.push((e.add(s.bound(i), s.state(i, 0)), 1.0));
    }
    for (i, entries) in into_input.iter_mut().enumerate() {
        let variables = s.stage_variables(i / s.m);
        for (r, row) in entries.iter_mut().enumerate() {
            for (c, &col) in variables.iter().enumerate() {
                // The ideal actuator's defect reads u_j alone, on V.
                if col != NONE && (s.actuated || (r, c) == (2, 2)) {
                    row[c] = e.add(3 * i + r, col);
                }
            }
        }
    }
    for j in 0..s.steps {
        constants.push((e.add(s.u_max(j), s.input(j)), 1.0));
        constants.push((e.add(s.u_min(j), s.input(j)), -1.0));
    }
    for i in 1..=s.k {
        constants.push((e.add(s.bound(i), s.sigma()), -1.0));
    }
    for i in 0..s.k {
        constants.push((e.add(s.mid_bound(i), s.sigma()), -1.0));
    }
    constants.push((e.add(s.slack(), s.sigma()), -1.0));
    actuator_rows(s, actuator, &mut e, &mut constants);
    sorted(
        s,
        e,
        constants,
        into_point,
        out_of_point,
        into_midpoint,
        out_of_midpoint,
        into_input,
    )
}

/// The transitions of a_j and the rate rows, all constant.
fn actuator_rows(
    s: Shape,
    actuator: &StageActuator,
    e: &mut Entries,
    constants: &mut Vec<(usize, f64)>,
) {
    if s.actuated {
        let [alpha, beta, gamma] = actuator.end();
        for j in 0..s.steps - 1 {
            let row = s.transition(j);
            constants.push((e.add(row, s.actuator(j + 1)), 1.0));
            let [a, previous, input] = s.stage_variables(j);
            for (col, value) in [(a, -alpha), (previous, -beta), (input, -gamma)] {
                if col != NONE {
                    constants.push((e.add(row, col), value));
                }
            }
        }
    }
    if s.rate_limited {
        let [at_a, at_previous, _] = actuator.at_step();
        for j in 0..s.steps {
            let [a, previous, input] = s.stage_variables(j);
            for (k, sign) in [1.0, -1.0].into_iter().enumerate() {
                let row = s.rate(j, k);
                let entries = [
                    (input, sign),
                    (a, -sign * at_a),
                    (previous, -sign * at_previous),
                ];
                for (col, value) in entries {
                    if col != NONE {
                        constants.push((e.add(row, col), value));
                    }
                }
                constants.push((e.add(row, s.sigma()), -1.0));
            }
        }
    }
}

/// The entries sorted into columns (rows ascending), every recorded
/// entry renamed to its place in nzval.
#[allow(clippy::too_many_arguments)]
fn sorted(
    s: Shape,
    e: Entries,
    constants: Vec<(usize, f64)>,
    mut into_point: Vec<[usize; 9]>,
    mut out_of_point: Vec<[usize; 9]>,
    mut into_midpoint: Vec<[usize; 3]>,
    mut out_of_midpoint: Vec<[usize; 3]>,
    mut into_input: Vec<[[usize; 3]; 3]>,
) -> Pattern {
    let mut order: Vec<usize> = (0..e.list.len()).collect();
    order.sort_by_key(|&id| (e.list[id].1, e.list[id].0));
    let mut place = vec![0; e.list.len()];
    let mut rowval = Vec::with_capacity(order.len());
    let mut colptr = vec![0; s.variables() + 1];
    for (p, &id) in order.iter().enumerate() {
        place[id] = p;
        rowval.push(e.list[id].0);
        colptr[e.list[id].1 + 1] += 1;
    }
    for c in 0..s.variables() {
        colptr[c + 1] += colptr[c];
    }
    let rename = |id: &mut usize| {
        if *id != NONE {
            *id = place[*id];
        }
    };
    into_point.iter_mut().flatten().for_each(rename);
    out_of_point.iter_mut().flatten().for_each(rename);
    into_midpoint.iter_mut().flatten().for_each(rename);
    out_of_midpoint.iter_mut().flatten().for_each(rename);
    into_input.iter_mut().flatten().flatten().for_each(rename);
    let constants = constants
        .into_iter()
        .map(|(id, v)| (place[id], v))
        .collect();
    Pattern {
        colptr,
        rowval,
        into_point,
        out_of_point,
        into_midpoint,
        out_of_midpoint,
        into_input,
        constants,
    }
}
