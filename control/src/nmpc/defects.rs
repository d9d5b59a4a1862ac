//! The linearised Hermite–Simpson transcription of one collocation interval,
//! in the scaled variables ξ = S⁻¹ x: written once, read by both QP backends.

use super::trajectory::Linearisation;

/// Defect and midpoint bound of interval i, linearised at the nominal trajectory:
/// `left ξ_i + right ξ_{i+1} + input_gain·e_V u = rhs` (three rows) and
/// `mid_left·ξ_i + mid_right·ξ_{i+1} − σ ≤ mid_rhs` (forces in units of F0).
#[derive(Debug, Clone, Copy, Default)]
pub struct IntervalDefect {
    pub left: [[f64; 3]; 3],
    pub right: [[f64; 3]; 3],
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
    /// −h S_V⁻¹ B F0 with B = ∂L̈_MT/∂F_ac = −r²/m: the actuator's column in a defect.
    pub input_gain: f64,
}

impl Transcription {
    pub fn f0_n(&self) -> f64 {
        self.scale[0]
    }

    /// Interval i of `lin`, with x_i kept as a variable (the caller moves x_0 to the right side if it wants).
    pub fn interval(&self, lin: &Linearisation, i: usize) -> IntervalDefect {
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
        d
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
