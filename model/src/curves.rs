//! Normalised muscle and tendon curves of MODEL.md.
//!
//! Written once, generic over the scalar, so that the plant (f64) and the
//! controller's Jacobians (dual numbers) evaluate the very same expressions.

use crate::Scalar;

/// Three-Gaussian active force-length curve of De Groote et al. (2016): (b1, b2, b3, b4) per term.
pub const ACTIVE_FORCE_LENGTH_TERMS: [(f64, f64, f64, f64); 3] = [
    (
        0.815_067_113_424_354_2,
        1.055_033_428_970_575,
        0.162_384_573_599_574,
        0.063_303_448_465_465,
    ),
    (
        0.433_004_984_392_647,
        0.716_775_413_397_760,
        -0.029_947_116_970_696,
        0.200_356_847_296_188,
    ),
    (0.1, 1.0, 0.353_553_390_593_274, 0.0),
];

/// f_L(l): active force-length, l = L_M / L_opt.
///
/// Written for speed on the control path: the third Gaussian has a constant
/// width (b4 = 0), so its exponent needs no division, and the other two share
/// one division. Same values as the plain sum to a few ulp.
#[inline]
pub fn active_force_length<D: Scalar>(l: D) -> D {
    let [
        (b1_1, b2_1, b3_1, b4_1),
        (b1_2, b2_2, b3_2, b4_2),
        (b1_3, b2_3, _, _),
    ] = ACTIVE_FORCE_LENGTH_TERMS;
    let (o1, o2, o3) = (l - b2_1, l - b2_2, l - b2_3);
    let (w1, w2) = (l * b4_1 + b3_1, l * b4_2 + b3_2);
    let (w1_sq, w2_sq) = (w1 * w1, w2 * w2);
    let product = w1_sq * w2_sq;
    let (q1, q2) = if product.re() > 1e-30 {
        let inverse = product.recip();
        (o1 * o1 * w2_sq * inverse, o2 * o2 * w1_sq * inverse)
    } else {
        // A width near zero (l ≈ 0.15, far below any reachable fibre
        // length): separate divisions keep exp(−∞) = 0 instead of 0·∞.
        (o1 * o1 / w1_sq, o2 * o2 / w2_sq)
    };
    (q1 * -0.5).exp() * b1_1
        + (q2 * -0.5).exp() * b1_2
        + (o3 * o3 * THIRD_TERM_EXPONENT).exp() * b1_3
}

/// f_L(l) and df_L/dl from one exp per Gaussian: the controller's
/// hand-derived Jacobian needs both at every linearisation point.
#[inline]
pub fn active_force_length_and_slope(l: f64) -> (f64, f64) {
    let mut value = 0.0;
    let mut slope = 0.0;
    for (b1, b2, b3, b4) in ACTIVE_FORCE_LENGTH_TERMS {
        // z = (l − b2)/w, w = b3 + b4 l: dz/dl = (b3 + b4 b2)/w².
        let per_width = 1.0 / (b3 + b4 * l);
        let z = (l - b2) * per_width;
        let term = b1 * (-0.5 * z * z).exp();
        value += term;
        slope -= term * z * (b3 + b4 * b2) * per_width * per_width;
    }
    (value, slope)
}

/// −½ / b3² of the constant-width third Gaussian.
const THIRD_TERM_EXPONENT: f64 =
    -0.5 / (ACTIVE_FORCE_LENGTH_TERMS[2].2 * ACTIVE_FORCE_LENGTH_TERMS[2].2);

/// exp(x) − 1. `exp_m1` is several times slower than `exp` in glibc, and
/// only needed where x is small enough for exp(x) − 1 to lose digits.
#[inline]
fn exp_minus_one<D: Scalar>(x: D) -> D {
    if x.re().abs() > 1e-2 {
        // Relative error of the subtraction stays below 1e-13 here.
        x.exp() - 1.0
    } else {
        x.exp_m1()
    }
}

/// Passive force-length curve: f_PE(l) = (exp(kPE (l − 1)/e0) − 1)/(exp(kPE) − 1) above l = 1.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PassiveCurve {
    pub k_pe: f64,
    pub e0: f64,
    /// exp(kPE) − 1, the normaliser.
    pub scale: f64,
    /// kPE / e0 and 1 / scale, so that an evaluation needs no division.
    pub exponent_per_length: f64,
    pub per_scale: f64,
}

impl PassiveCurve {
    pub fn new(k_pe: f64, e0: f64) -> Self {
        let scale = k_pe.exp_m1();
        Self {
            k_pe,
            e0,
            scale,
            exponent_per_length: k_pe / e0,
            per_scale: 1.0 / scale,
        }
    }

    /// f_PE(l).
    #[inline]
    pub fn force<D: Scalar>(&self, l: D) -> D {
        if l.re() > 1.0 {
            exp_minus_one((l - 1.0) * self.exponent_per_length) * self.per_scale
        } else {
            D::from(0.0)
        }
    }
}

impl PassiveCurve {
    /// f_PE(l) and df_PE/dl.
    #[inline]
    pub fn force_and_slope(&self, l: f64) -> (f64, f64) {
        if l <= 1.0 {
            return (0.0, 0.0);
        }
        let x = (l - 1.0) * self.exponent_per_length;
        let e = x.exp();
        // As `force`: exp_m1 only where exp − 1 loses digits.
        let value = if x.abs() > 1e-2 { e - 1.0 } else { x.exp_m1() };
        (
            value * self.per_scale,
            e * self.exponent_per_length * self.per_scale,
        )
    }
}

/// Tendon force-strain curve: exponential toe, then linear, C¹ at ε_toe.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TendonCurve {
    /// A_T.
    pub toe_scale: f64,
    /// k_T.
    pub toe_exponent: f64,
    /// ε_toe.
    pub toe_strain: f64,
    /// f_toe = A_T (exp(k_T ε_toe) − 1).
    pub toe_force: f64,
    /// k_lin = A_T k_T exp(k_T ε_toe).
    pub linear_stiffness: f64,
}

impl TendonCurve {
    pub fn new(toe_scale: f64, toe_exponent: f64, toe_strain: f64) -> Self {
        Self {
            toe_scale,
            toe_exponent,
            toe_strain,
            toe_force: toe_scale * (toe_exponent * toe_strain).exp_m1(),
            linear_stiffness: toe_scale * toe_exponent * (toe_exponent * toe_strain).exp(),
        }
    }

    /// f_T(ε), normalised tendon force.
    #[inline]
    pub fn force<D: Scalar>(&self, strain: D) -> D {
        let e = strain.re();
        if e <= 0.0 {
            D::from(0.0)
        } else if e < self.toe_strain {
            exp_minus_one(strain * self.toe_exponent) * self.toe_scale
        } else {
            (strain - self.toe_strain) * self.linear_stiffness + self.toe_force
        }
    }

    /// df_T/dε, normalised tendon stiffness; at and below zero strain the toe's
    /// slope at zero, so that the force form of the model stays well defined.
    #[inline]
    pub fn stiffness<D: Scalar>(&self, strain: D) -> D {
        let e = strain.re();
        if e <= 0.0 {
            D::from(self.toe_scale * self.toe_exponent)
        } else if e < self.toe_strain {
            (strain * self.toe_exponent).exp() * (self.toe_scale * self.toe_exponent)
        } else {
            D::from(self.linear_stiffness)
        }
    }

    /// df_T/dε and d²f_T/dε², as `stiffness`.
    #[inline]
    pub fn stiffness_and_slope(&self, strain: f64) -> (f64, f64) {
        if strain <= 0.0 {
            (self.toe_scale * self.toe_exponent, 0.0)
        } else if strain < self.toe_strain {
            let k = (strain * self.toe_exponent).exp() * (self.toe_scale * self.toe_exponent);
            (k, k * self.toe_exponent)
        } else {
            (self.linear_stiffness, 0.0)
        }
    }

    /// `stiffness_and_slope` at the strain f_T⁻¹(force), from the force
    /// itself: f_T = A (e^{kε} − 1) gives df_T/dε = k (A + f_T) in the toe,
    /// with no exp.
    #[inline]
    pub fn stiffness_and_slope_at_force(&self, force: f64) -> (f64, f64) {
        if force <= 0.0 {
            (self.toe_scale * self.toe_exponent, 0.0)
        } else if force < self.toe_force {
            let k = self.toe_exponent * (self.toe_scale + force);
            (k, k * self.toe_exponent)
        } else {
            (self.linear_stiffness, 0.0)
        }
    }

    /// f_T⁻¹(f) and its derivative dε/df, as `strain`.
    #[inline]
    pub fn strain_and_slope(&self, force: f64) -> (f64, f64) {
        if force <= 0.0 {
            let per_slope = 1.0 / (self.toe_scale * self.toe_exponent);
            (force * per_slope, per_slope)
        } else if force < self.toe_force {
            let per_exponent = 1.0 / self.toe_exponent;
            (
                (force * (1.0 / self.toe_scale)).ln_1p() * per_exponent,
                per_exponent / (self.toe_scale + force),
            )
        } else {
            let per_slope = 1.0 / self.linear_stiffness;
            (
                (force - self.toe_force) * per_slope + self.toe_strain,
                per_slope,
            )
        }
    }

    /// f_T⁻¹(f), closed form. Below zero force the toe's tangent at zero is
    /// continued, which keeps the force form smooth for an optimiser; the
    /// plant never asks for it.
    #[inline]
    pub fn strain<D: Scalar>(&self, force: D) -> D {
        let f = force.re();
        if f <= 0.0 {
            force * (1.0 / (self.toe_scale * self.toe_exponent))
        } else if f < self.toe_force {
            (force * (1.0 / self.toe_scale)).ln_1p() * (1.0 / self.toe_exponent)
        } else {
            (force - self.toe_force) * (1.0 / self.linear_stiffness) + self.toe_strain
        }
    }
}

/// The force-velocity relation, f_V(ṽ) with ṽ = L̇_M / V_max, lengthening positive.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ForceVelocity {
    /// The paper's linearisation f_V = k1 ṽ + k2: fibre velocity in closed form (eq. 5).
    Linear { slope: f64, offset: f64 },
    /// Piecewise-linear through the default CEINMS points.
    CeinmsPoints,
    /// De Groote et al. (2016) smooth closed form.
    DeGroote,
}

/// Default CEINMS force-velocity points (ṽ, f_V).
pub const CEINMS_FORCE_VELOCITY: [(f64, f64); 10] = [
    (-1.0, 0.0),
    (-0.6, 0.08),
    (-0.3, 0.2),
    (-0.1, 0.55),
    (0.0, 1.0),
    (0.1, 1.4),
    (0.3, 1.6),
    (0.6, 1.7),
    (0.8, 1.75),
    (1.0, 1.75),
];

/// De Groote et al. (2016) force-velocity coefficients d1..d4.
pub const DE_GROOTE_FORCE_VELOCITY: [f64; 4] = [
    -0.321_134_612_798_980_8,
    -8.149,
    -0.374,
    0.882_532_773_324_991_2,
];

impl ForceVelocity {
    /// f_V(ṽ) and its derivative.
    pub fn value_and_slope(&self, v: f64) -> (f64, f64) {
        match *self {
            ForceVelocity::Linear { slope, offset } => (slope * v + offset, slope),
            ForceVelocity::CeinmsPoints => {
                let pts = &CEINMS_FORCE_VELOCITY;
                if v <= pts[0].0 {
                    // Faster shortening than V_max produces no active force.
                    return (0.0, 0.0);
                }
                if v >= pts[pts.len() - 1].0 {
                    return (pts[pts.len() - 1].1, 0.0);
                }
                let i = pts.iter().rposition(|p| p.0 <= v).unwrap_or(0);
                let (v0, f0) = pts[i];
                let (v1, f1) = pts[i + 1];
                let slope = (f1 - f0) / (v1 - v0);
                (f0 + slope * (v - v0), slope)
            }
            ForceVelocity::DeGroote => {
                let [d1, d2, d3, d4] = DE_GROOTE_FORCE_VELOCITY;
                let y = d2 * v + d3;
                let root = (y * y + 1.0).sqrt();
                (d1 * (y + root).ln() + d4, d1 * d2 / root)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Params;
    use crate::musculotendon::Model;

    fn tendon() -> TendonCurve {
        Model::new(&Params::default()).tendon()
    }

    #[test]
    fn tendon_toe_constants_match_model_md() {
        let t = tendon();
        assert!((t.toe_force - 0.226297).abs() < 1e-6, "{}", t.toe_force);
        assert!(
            (t.linear_stiffness - 36.7014).abs() < 1e-4,
            "{}",
            t.linear_stiffness
        );
    }

    #[test]
    fn tendon_curve_is_continuous_and_c1_at_the_toe_and_at_zero() {
        let t = tendon();
        let h = 1e-9;
        let e = t.toe_strain;
        let (below, above) = (t.force(e - h), t.force(e + h));
        assert!(
            (above - below).abs() < 1e-6,
            "jump {} at the toe",
            above - below
        );
        let slope_below = (t.force(e - h) - t.force(e - 2.0 * h)) / h;
        let slope_above = (t.force(e + 2.0 * h) - t.force(e + h)) / h;
        assert!((slope_below - slope_above).abs() < 1e-3 * slope_above);
        assert!((t.stiffness(e - 1e-12) - t.stiffness(e)).abs() < 1e-6 * t.stiffness(e));
        assert_eq!(t.force(0.0_f64), 0.0);
        assert!(t.force(1e-12_f64).abs() < 1e-10);
    }

    #[test]
    fn tendon_stiffness_is_the_derivative_of_the_force() {
        let t = tendon();
        for i in 1..60 {
            let e = i as f64 * 0.0005;
            let h = 1e-7;
            let numeric = (t.force(e + h) - t.force(e - h)) / (2.0 * h);
            let analytic: f64 = t.stiffness(e);
            assert!((numeric - analytic).abs() < 1e-5 * analytic, "ε = {e}");
        }
    }

    #[test]
    fn tendon_inverse_round_trips() {
        let t = tendon();
        for i in 1..400 {
            let e = i as f64 * 0.0001;
            let back: f64 = t.strain(t.force(e));
            assert!((back - e).abs() < 1e-12, "ε = {e}: back {back}");
        }
        for i in 1..200 {
            let f = i as f64 * 0.01;
            let back: f64 = t.force(t.strain(f));
            assert!(
                (back - f).abs() < 1e-12 * f.max(1.0),
                "f = {f}: back {back}"
            );
        }
    }

    #[test]
    fn active_force_length_peaks_near_optimal_length() {
        let at_optimum: f64 = active_force_length(1.0);
        // The De Groote coefficients are fitted so that f_L(1) = 1 (1 + 2e-16 here).
        assert!((at_optimum - 1.0).abs() < 1e-12, "f_L(1) = {at_optimum}");
        let mut best = (0.0, 0.0);
        for i in 0..=1000 {
            let l = 0.5 + i as f64 * 0.001;
            let f: f64 = active_force_length(l);
            if f > best.1 {
                best = (l, f);
            }
        }
        assert!((best.0 - 1.0).abs() < 0.06, "f_L peaks at l = {}", best.0);
        // The third, wide Gaussian keeps a floor of active force away from the optimum.
        let far: f64 = active_force_length(1.8);
        assert!(far > 0.0 && far < 0.2);
    }

    #[test]
    fn passive_curve_is_zero_below_optimal_and_one_at_strain_e0() {
        let p = Model::new(&Params::default()).passive();
        assert_eq!(p.force(0.9_f64), 0.0);
        assert_eq!(p.force(1.0_f64), 0.0);
        let at_e0: f64 = p.force(1.0 + p.e0);
        assert!((at_e0 - 1.0).abs() < 1e-12, "f_PE(1 + e0) = {at_e0}");
    }

    #[test]
    fn force_velocity_curves_pass_through_isometric_and_max_shortening() {
        for fv in [ForceVelocity::CeinmsPoints, ForceVelocity::DeGroote] {
            let (f, _) = fv.value_and_slope(0.0);
            assert!((f - 1.0).abs() < 1e-3, "{fv:?}: f_V(0) = {f}");
            let (f, _) = fv.value_and_slope(-1.0);
            assert!(f.abs() < 1e-3, "{fv:?}: f_V(-1) = {f}");
            let mut previous = f64::MIN;
            for i in 0..=180 {
                let (f, slope) = fv.value_and_slope(-1.0 + i as f64 * 0.01);
                assert!(f >= previous - 1e-12 && slope >= 0.0, "{fv:?} decreases");
                previous = f;
            }
        }
    }
}
