//! Taylor expansions of the fibre's force-length curves within one RK4 step.
//!
//! Within a 0.25 ms step the normalised fibre length l moves by about 1e-3,
//! so the curves at the step's later three RK4 stages follow from their value
//! and four derivatives at its start: no exp and no division on the step's
//! critical path, which runs through f_L into the fibre velocity. The
//! remainder of the degree-4 expansion, f⁽⁵⁾ Δl⁵ / 5!, stays below 2e-10
//! (relative) for |Δl| ≤ 1.5e-3, all that the 0.25 ms plant reaches, and
//! below 3e-7 (6e-8 of f_L's unit scale) for |Δl| ≤ MAX_OFFSET, which the
//! predictor's and the NMPC rollout's 1.25 ms steps reach (the steepest
//! Gaussian of f_L at l = 0.6 gives both bounds): 6e-8 of F0 is a
//! thousandth of a newton, against the predictor's 0.5 N budget. Beyond
//! MAX_OFFSET, or across the passive curve's kink at l = 1, the exact curves
//! are evaluated instead.

use crate::curves::{ACTIVE_FORCE_LENGTH_TERMS, PassiveCurve, active_force_length};

/// Largest |l − l0| served by the expansion: hopping reaches 1.1e-3 in a
/// 0.25 ms step and about 5.5e-3 in a 1.25 ms one. Up to 1.5e-3 the
/// remainder is 2e-10, up to this 3e-7 (relative); 1.5e-3 was the bound
/// until the coarse steps of the predictor and the rollout came to use it,
/// and left them three exps per stage.
pub(crate) const MAX_OFFSET: f64 = 6e-3;

/// c |Δl| up to which the passive curve's expansion, e^{c Δl} to degree 4,
/// is served: remainder (c Δl)⁵ / 5! ≤ 5e-10 relative. It caps the offset
/// for steep passive curves (c = k_PE / ε₀ is 5.7 by default, where
/// MAX_OFFSET gives c Δl = 0.034).
const PASSIVE_EXPONENT_OFFSET: f64 = 0.035;

/// The offset up to which the remainder is 2e-10.
#[cfg(test)]
const PLANT_STEP_OFFSET: f64 = 1.5e-3;

/// f_L and f_PE around l0 as Taylor coefficients f⁽ⁿ⁾(l0)/n!, n = 0..4.
#[derive(Debug, Clone, Copy)]
pub(crate) struct FiberCurves {
    l0: f64,
    active: [f64; 5],
    passive: [f64; 5],
    /// Whether l0 > 1, where the passive curve is engaged.
    stretched: bool,
    /// Largest |l − l0| served: MAX_OFFSET, less for a steep passive curve.
    max_offset: f64,
    /// False when l0 is outside the range the expansion is made for.
    usable: bool,
}

/// c0 + c1 x + … + c4 x⁴ in Estrin's scheme (shorter dependency chain than Horner).
#[inline(always)]
fn polynomial(c: &[f64; 5], x: f64) -> f64 {
    let x2 = x * x;
    (c[0] + c[1] * x) + x2 * ((c[2] + c[3] * x) + c[4] * x2)
}

impl FiberCurves {
    /// The expansions at l0, from one exp per Gaussian and one for f_PE.
    #[inline(always)]
    pub(crate) fn at(l0: f64, passive: &PassiveCurve) -> Self {
        let stretched = l0 > 1.0;
        if !(0.3..=3.0).contains(&l0) {
            // Far outside any fibre length the plant reaches (and near the
            // zero of the second Gaussian's width at l ≈ 0.15): exact curves.
            return Self {
                l0,
                active: [active_force_length(l0), f64::NAN, 0.0, 0.0, 0.0],
                passive: [passive.force(l0), f64::NAN, 0.0, 0.0, 0.0],
                stretched,
                max_offset: 0.0,
                usable: false,
            };
        }
        let mut active = [0.0; 5];
        for (b1, b2, b3, b4) in ACTIVE_FORCE_LENGTH_TERMS {
            // z = (l − b2)/(b3 + b4 l) has dz/dl = K/w² with K = b3 + b4 b2,
            // and z⁽ⁿ⁺¹⁾ = −(n + 1) b4 z⁽ⁿ⁾ / w.
            let p = 1.0 / (b3 + b4 * l0);
            let z = (l0 - b2) * p;
            let d1 = (b3 + b4 * b2) * p * p;
            let d2 = -2.0 * b4 * p * d1;
            let d3 = -3.0 * b4 * p * d2;
            let d4 = -4.0 * b4 * p * d3;
            // Derivatives of g = −z²/2, then of exp(g) over exp(g).
            let g1 = -z * d1;
            let g2 = -(d1 * d1 + z * d2);
            let g3 = -(3.0 * d1 * d2 + z * d3);
            let g4 = -(3.0 * d2 * d2 + 4.0 * d1 * d3 + z * d4);
            let h2 = g2 + g1 * g1;
            let h3 = g3 + 3.0 * g1 * g2 + g1 * g1 * g1;
            let h4 = g4 + 4.0 * g1 * g3 + 3.0 * g2 * g2 + 6.0 * g1 * g1 * g2 + g1 * g1 * g1 * g1;
            let e = b1 * (-0.5 * z * z).exp();
            active[0] += e;
            active[1] += e * g1;
            active[2] += e * h2 * (1.0 / 2.0);
            active[3] += e * h3 * (1.0 / 6.0);
            active[4] += e * h4 * (1.0 / 24.0);
        }
        let max_offset = if stretched {
            MAX_OFFSET.min(PASSIVE_EXPONENT_OFFSET / passive.exponent_per_length)
        } else {
            MAX_OFFSET
        };
        let passive = if stretched {
            let c = passive.exponent_per_length;
            let x_pe = (l0 - 1.0) * c;
            let exp_pe = x_pe.exp();
            let e = exp_pe * passive.per_scale;
            // As `PassiveCurve::force`: exp_m1 only where exp − 1 loses digits.
            let value = if x_pe.abs() > 1e-2 {
                (exp_pe - 1.0) * passive.per_scale
            } else {
                x_pe.exp_m1() * passive.per_scale
            };
            [
                value,
                e * c,
                e * c * c * (1.0 / 2.0),
                e * c * c * c * (1.0 / 6.0),
                e * c * c * c * c * (1.0 / 24.0),
            ]
        } else {
            [0.0; 5]
        };
        Self {
            l0,
            active,
            passive,
            stretched,
            max_offset,
            usable: true,
        }
    }

    /// (f_L, f_PE) at l0.
    #[inline(always)]
    pub(crate) fn at_origin(&self) -> (f64, f64) {
        (self.active[0], self.passive[0])
    }

    /// (f_L, f_PE) at l: the expansions near l0, the exact curves elsewhere.
    #[inline(always)]
    pub(crate) fn near(&self, l: f64, passive: &PassiveCurve) -> (f64, f64) {
        let dl = l - self.l0;
        if self.usable && dl.abs() <= self.max_offset && (l > 1.0) == self.stretched {
            (polynomial(&self.active, dl), polynomial(&self.passive, dl))
        } else {
            (active_force_length(l), passive.force(l))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Model, Params};

    #[test]
    fn expansions_match_the_exact_curves_within_their_range() {
        let passive = Model::new(&Params::default()).passive();
        for (offset, bound) in [(PLANT_STEP_OFFSET, 2e-10), (MAX_OFFSET, 3e-7)] {
            let mut worst = 0.0f64;
            for i in 0..=400 {
                let l0 = 0.6 + i as f64 * 0.002;
                let curves = FiberCurves::at(l0, &passive);
                let (fl0, fpe0) = curves.at_origin();
                assert!((fl0 - active_force_length(l0)).abs() < 1e-15);
                assert!((fpe0 - passive.force(l0)).abs() < 1e-15);
                for j in -10..=10 {
                    let l = l0 + j as f64 * offset / 10.0;
                    let (fl, fpe) = curves.near(l, &passive);
                    let exact_fl: f64 = active_force_length(l);
                    let exact_fpe: f64 = passive.force(l);
                    worst = worst
                        .max((fl - exact_fl).abs() / exact_fl)
                        .max((fpe - exact_fpe).abs() / exact_fpe.max(1e-3));
                }
            }
            assert!(
                worst < bound,
                "|Δl| ≤ {offset}: worst relative error {worst:e}"
            );
        }
    }

    #[test]
    fn a_steep_passive_curve_narrows_the_expansion() {
        // c = k_PE / ε₀ = 57: the expansion serves |Δl| ≤ 0.035 / 57 = 6.2e-4.
        let passive = PassiveCurve::new(3.4, 0.06);
        let curves = FiberCurves::at(1.05, &passive);
        let l = 1.05 + 1e-3;
        assert_eq!(
            curves.near(l, &passive),
            (active_force_length(l), passive.force(l))
        );
        let l = 1.05 + 5e-4;
        let (_, fpe) = curves.near(l, &passive);
        let exact = passive.force(l);
        assert!((fpe - exact).abs() <= 1e-9 * exact, "{fpe} against {exact}");
    }

    #[test]
    fn odd_fibre_lengths_fall_back_to_the_exact_curves() {
        let passive = Model::new(&Params::default()).passive();
        for l0 in [0.1495, 0.2, 3.5, f64::NAN] {
            let curves = FiberCurves::at(l0, &passive);
            let (fl, fpe) = curves.near(l0 + 1e-4, &passive);
            let exact: f64 = active_force_length(l0 + 1e-4);
            assert!(fl == exact || (fl.is_nan() && exact.is_nan()), "l0 = {l0}");
            assert!(fpe == passive.force(l0 + 1e-4) || fpe.is_nan());
        }
    }

    #[test]
    fn far_points_and_the_passive_kink_use_the_exact_curves() {
        let passive = Model::new(&Params::default()).passive();
        let curves = FiberCurves::at(0.9995, &passive);
        let l = 1.0005;
        assert_eq!(
            curves.near(l, &passive),
            (active_force_length(l), passive.force(l))
        );
        let far = 0.9995 + 2.0 * MAX_OFFSET;
        assert_eq!(curves.near(far, &passive).0, active_force_length(far));
    }
}
