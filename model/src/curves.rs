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
#[inline]
pub fn active_force_length<D: Scalar>(l: D) -> D {
    let mut sum = D::from(0.0);
    for (b1, b2, b3, b4) in ACTIVE_FORCE_LENGTH_TERMS {
        let width = l * b4 + b3;
        let offset = l - b2;
        sum += (offset * offset / (width * width) * -0.5).exp() * b1;
    }
    sum
}

/// Passive force-length curve: f_PE(l) = (exp(kPE (l − 1)/e0) − 1)/(exp(kPE) − 1) above l = 1.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PassiveCurve {
    pub k_pe: f64,
    pub e0: f64,
    /// exp(kPE) − 1, the normaliser.
    pub scale: f64,
}

impl PassiveCurve {
    pub fn new(k_pe: f64, e0: f64) -> Self {
        Self {
            k_pe,
            e0,
            scale: k_pe.exp_m1(),
        }
    }

    /// f_PE(l).
    #[inline]
    pub fn force<D: Scalar>(&self, l: D) -> D {
        if l.re() > 1.0 {
            ((l - 1.0) * (self.k_pe / self.e0)).exp_m1() * (1.0 / self.scale)
        } else {
            D::from(0.0)
        }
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
            (strain * self.toe_exponent).exp_m1() * self.toe_scale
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
