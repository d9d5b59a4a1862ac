//! The linearised Hermite–Simpson transcription of one collocation interval,
//! in the scaled variables ξ = S⁻¹ x: written once, read by both QP backends.

use super::trajectory::Linearisation;

/// The applied actuator force at an interval's left point, midpoint and
/// right point (rows) as coefficients of (a_j, u_{j−1}, u_j) (columns): an
/// ideal actuator applies the period's target u_j throughout.
#[cfg(test)]
pub const IDEAL_ACTUATOR: [[f64; 3]; 3] = [[0.0, 0.0, 1.0]; 3];

/// Defect and midpoint bound of interval i, linearised at the nominal trajectory:
/// `left ξ_i + right ξ_{i+1} + input (a_j, u_{j−1}, u_j) = rhs` (three rows) and
/// `mid_left·ξ_i + mid_right·ξ_{i+1} − σ ≤ mid_rhs` (forces in units of F0).
#[derive(Debug, Clone, Copy, Default)]
pub struct IntervalDefect {
    pub left: [[f64; 3]; 3],
    pub right: [[f64; 3]; 3],
    /// Rows F, L, V of the defect, columns a_j, u_{j−1}, u_j (scaled: the
    /// forces in units of F0). For an ideal actuator, `input_gain` at (V, u_j)
    /// and zero elsewhere.
    pub input: [[f64; 3]; 3],
    pub rhs: [f64; 3],
    pub mid_left: [f64; 3],
    pub mid_right: [f64; 3],
    pub mid_rhs: f64,
}

/// The scales S = (F0, L_opt, V_max), the interval h and the bound, shared by the backends.
#[derive(Debug, Clone, Copy)]
pub struct Transcription {
    pub scale: [f64; 3],
    pub h_s: f64,
    pub threshold_n: f64,
    /// −h S_V⁻¹ B F0 with B = ∂L̈_MT/∂F_ac = −r²/m: the (V, u_j) entry of
    /// an ideal actuator's [`IntervalDefect::input`].
    pub input_gain: f64,
}

impl Transcription {
    pub fn f0_n(&self) -> f64 {
        self.scale[0]
    }

    /// Interval i of `lin`, with x_i kept as a variable (the caller moves x_0
    /// to the right side if it wants). `coefficients` are the applied
    /// actuator force's at the interval's left point, midpoint and right
    /// point ([`super::actuator::StageActuator::interval`]).
    pub fn interval(
        &self,
        lin: &Linearisation,
        i: usize,
        coefficients: &[[f64; 3]; 3],
    ) -> IntervalDefect {
        let s = self.scale;
        let h = self.h_s;
        let (left, right, mid) = (&lin.nodes[i], &lin.nodes[i + 1], &lin.midpoints[i]);
        // ∂x_mid/∂x_i = I/2 + h/8 A_i, ∂x_mid/∂x_{i+1} = I/2 − h/8 A_{i+1}.
        let dmid_left = block(|r, c| identity(r, c) * 0.5 + h / 8.0 * left.jacobian[r][c]);
        let dmid_right = block(|r, c| identity(r, c) * 0.5 - h / 8.0 * right.jacobian[r][c]);
        let a_mid_left = product(&mid.jacobian, &dmid_left);
        let a_mid_right = product(&mid.jacobian, &dmid_right);
        let j_left = block(|r, c| {
            -identity(r, c) - h / 6.0 * (left.jacobian[r][c] + 4.0 * a_mid_left[r][c])
        });
        let j_right = block(|r, c| {
            identity(r, c) - h / 6.0 * (right.jacobian[r][c] + 4.0 * a_mid_right[r][c])
        });
        // Three divisions, not one per coefficient: an update builds about
        // 240 intervals, and a division costs several multiplications.
        let per_scale = s.map(|s| 1.0 / s);
        let mut d = IntervalDefect::default();
        for r in 0..3 {
            // RHS = x̄_i − x̄_{i+1} + h/6 (f̄_i + 4 f̄_mid + f̄_{i+1}) + J_i x̄_i + J_{i+1} x̄_{i+1}
            let mut rhs = left.state[r] - right.state[r]
                + h / 6.0 * (left.rate[r] + 4.0 * mid.rate[r] + right.rate[r]);
            for c in 0..3 {
                rhs += j_left[r][c] * left.state[c] + j_right[r][c] * right.state[c];
                // Scaled coefficient S_r⁻¹ J S_c.
                let ratio = s[c] * per_scale[r];
                d.left[r][c] = j_left[r][c] * ratio;
                d.right[r][c] = j_right[r][c] * ratio;
            }
            d.rhs[r] = rhs * per_scale[r];
        }
        // G_i x_i + G_{i+1} x_{i+1} − σ ≤ F_th − F̄_mid + G_i x̄_i + G_{i+1} x̄_{i+1}.
        let per_f0 = per_scale[0];
        let mut rhs = self.threshold_n - mid.state[0];
        for c in 0..3 {
            rhs += dmid_left[0][c] * left.state[c] + dmid_right[0][c] * right.state[c];
            d.mid_left[c] = dmid_left[0][c] * s[c] * per_f0;
            d.mid_right[c] = dmid_right[0][c] * s[c] * per_f0;
        }
        d.mid_rhs = rhs * per_f0;
        d.input = self.input_block(&mid.jacobian, coefficients, &per_scale);
        d
    }

    /// [`IntervalDefect::input`] of the applied forces a_L, a_M, a_R with
    /// `coefficients` (rows L, M, R) at an interval whose midpoint Jacobian is
    /// `a_mid` (`per_scale` = S⁻¹).
    ///
    /// The defect x_{i+1} − x_i − h/6 (f_i + 4 f_mid + f_{i+1}) has
    /// −h/6 B (a_L + 4 a_M + a_R) on V, and, through x_mid's h/8 (f_i −
    /// f_{i+1}) = h/8 B (a_L − a_R) on V, −(4h/6) A_mid[:, V] h/8 B (a_L − a_R)
    /// on every row. Scaled, S_r⁻¹ · · F0, with B F0 = −S_V input_gain / h:
    /// input_gain (a_L + 4 a_M + a_R) / 6 on V and
    /// h/12 S_V S_r⁻¹ A_mid[r][V] input_gain (a_L − a_R) on row r. For a_L = a_M
    /// = a_R = u_j that is input_gain at (V, u_j), exactly: (1 + 4 + 1) / 6 = 1
    /// and 1 − 1 = 0.
    fn input_block(
        &self,
        a_mid: &[[f64; 3]; 3],
        coefficients: &[[f64; 3]; 3],
        per_scale: &[f64; 3],
    ) -> [[f64; 3]; 3] {
        let [l, m, r] = coefficients;
        let g = self.input_gain;
        let through_mid = self.h_s / 12.0 * g * self.scale[2];
        block(|row, col| {
            let difference = through_mid * a_mid[row][2] * per_scale[row] * (l[col] - r[col]);
            let direct = if row == 2 {
                g * ((l[col] + 4.0 * m[col] + r[col]) / 6.0)
            } else {
                0.0
            };
            direct + difference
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nmpc::trajectory::PointLinearisation;
    use model::{ForceState, Model, Params};

    /// x_{i+1} − x_i − h/6 (f_i + 4 f_mid + f_{i+1}) with the applied forces
    /// `forces_n` at the left point, midpoint and right point, nonlinear.
    fn defect(
        model: &Model,
        x: [[f64; 3]; 2],
        activation: f64,
        h: f64,
        forces_n: [f64; 3],
    ) -> [f64; 3] {
        let f = |x: [f64; 3], force: f64| {
            model
                .force_derivative(&ForceState::from_array(x), activation, force)
                .to_array()
        };
        let (left, right) = (f(x[0], forces_n[0]), f(x[1], forces_n[2]));
        let mid_state =
            std::array::from_fn(|r| 0.5 * (x[0][r] + x[1][r]) + h / 8.0 * (left[r] - right[r]));
        let mid = f(mid_state, forces_n[1]);
        std::array::from_fn(|r| x[1][r] - x[0][r] - h / 6.0 * (left[r] + 4.0 * mid[r] + right[r]))
    }

    /// The input block is the defect's derivative in (a_j, u_{j−1}, u_j)
    /// for a varying applied force (central differences of the nonlinear
    /// defect), and exactly `input_gain` at (V, u_j) for an ideal actuator.
    #[test]
    fn the_input_block_is_the_defects_derivative_in_the_applied_forces() {
        let model = Model::new(&Params::default());
        let (h, activation) = (0.005, 0.4);
        let f0 = model.max_isometric_force_n();
        let r = model.lever_ratio();
        let tr = Transcription {
            scale: [f0, model.optimal_fiber_length_m(), model.max_velocity_mps()],
            h_s: h,
            threshold_n: 3000.0,
            input_gain: h * r * r / model.mass_kg() * f0 / model.max_velocity_mps(),
        };
        let x0 = model.force_state_of(&model.static_equilibrium());
        let x1 = model.force_rk4_step(&x0, (activation, activation, activation), 300.0, h);
        let point = |x: [f64; 3]| {
            let (rate, jacobian) =
                model.force_linearisation(&ForceState::from_array(x), activation);
            PointLinearisation {
                state: x,
                rate,
                jacobian,
            }
        };
        let mut lin = Linearisation::new(
            model.clone(),
            1,
            h,
            h / 4.0,
            1,
            &model::ActuatorParams::IDEAL,
        );
        let x = [x0.to_array(), x1.to_array()];
        lin.nodes[0] = point(x[0]);
        lin.nodes[1] = point(x[1]);
        // The nominal forces are zero, so x̄_mid is f(x, a, 0)'s.
        let (fl, fr) = (lin.nodes[0].rate, lin.nodes[1].rate);
        lin.midpoints[0] = point(std::array::from_fn(|c| {
            0.5 * (x[0][c] + x[1][c]) + h / 8.0 * (fl[c] - fr[c])
        }));
        let coefficients = [[0.3, 0.5, 0.2], [0.1, 0.6, 0.3], [0.05, 0.15, 0.8]];
        let d = tr.interval(&lin, 0, &coefficients);
        let largest = d.input.iter().flatten().fold(0.0f64, |a, b| a.max(b.abs()));
        let eps = 1e-3;
        for col in 0..3 {
            let at = |sign: f64| {
                let forces = std::array::from_fn(|p| sign * eps * f0 * coefficients[p][col]);
                defect(&model, x, activation, h, forces)
            };
            let (plus, minus) = (at(1.0), at(-1.0));
            for (row, gains) in d.input.iter().enumerate() {
                let numeric = (plus[row] - minus[row]) / (2.0 * eps) / tr.scale[row];
                let error = (numeric - gains[col]).abs();
                assert!(
                    error <= 1e-6 * largest,
                    "({row}, {col}): {} against {numeric}",
                    gains[col]
                );
            }
        }
        // The F and L rows see the force through x_mid (A_mid[:, V] ≠ 0).
        assert!(d.input[0][2].abs() > 1e-6 * largest && d.input[1][2].abs() > 1e-9 * largest);
        let ideal = tr.interval(&lin, 0, &IDEAL_ACTUATOR).input;
        let mut expected = [[0.0; 3]; 3];
        expected[2][2] = tr.input_gain;
        assert_eq!(ideal, expected);
    }
}
