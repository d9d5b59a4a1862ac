//! The fibre's force-length curves within one RK4 step.
//!
//! f_L comes from its table (`force_length_table`): at the step's start by
//! a lookup, at the later stages from the same interval's polynomial. The
//! passive curve f_PE depends on the subject's k_PE and ε₀, so it cannot be
//! tabulated once; within a step the normalised fibre length l moves by
//! about 1e-3 (0.25 ms, the plant) to 5.5e-3 (1.25 ms, the predictor and
//! the NMPC rollout), and f_PE at the later three stages follows from its
//! value and four derivatives at the step's start, all from one exp: the
//! remainder of the degree-4 expansion, (c Δl)⁵ / 5!, stays below 5e-10
//! (relative) while c |Δl| ≤ PASSIVE_EXPONENT_OFFSET. Beyond that, or across
//! the curve's kink at l = 1, the exact curve is evaluated instead.

use crate::curves::PassiveCurve;
use crate::force_length_table::ActiveNear;
#[cfg(test)]
use crate::force_length_table::R_PER_LENGTH;

/// c |Δl| up to which the passive curve's expansion, e^{c Δl} to degree 4,
/// is served: remainder (c Δl)⁵ / 5! ≤ 5e-10 relative. With the default
/// c = k_PE / ε₀ = 5.7 that is |Δl| ≤ 6.1e-3, more than a 1.25 ms step reaches.
const PASSIVE_EXPONENT_OFFSET: f64 = 0.035;

/// f_L at l0 and f_PE around it as Taylor coefficients f⁽ⁿ⁾(l0)/n!, n = 0..4.
#[derive(Debug, Clone, Copy)]
pub(crate) struct FiberCurves {
    l0: f64,
    active: ActiveNear,
    active_at_origin: f64,
    passive: [f64; 5],
    /// Whether l0 > 1, where the passive curve is engaged (and expanded).
    stretched: bool,
    /// Largest |l − l0| the passive expansion serves.
    max_offset: f64,
}

/// c0 + c1 x + … + c4 x⁴ in Estrin's scheme (shorter dependency chain than Horner).
#[inline(always)]
fn polynomial(c: &[f64; 5], x: f64) -> f64 {
    let x2 = x * x;
    (c[0] + c[1] * x) + x2 * ((c[2] + c[3] * x) + c[4] * x2)
}

impl FiberCurves {
    /// f_L at l0 with its interval, and the passive expansion there, from one exp.
    #[inline(always)]
    pub(crate) fn at(l0: f64, passive: &PassiveCurve) -> Self {
        // NaN is not stretched: `near` then evaluates the exact curve.
        let stretched = l0 > 1.0;
        let c = passive.exponent_per_length;
        let passive_coefficients = if stretched {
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
        let (active, active_at_origin) = ActiveNear::at(l0);
        Self {
            l0,
            active,
            active_at_origin,
            passive: passive_coefficients,
            stretched,
            max_offset: PASSIVE_EXPONENT_OFFSET / c,
        }
    }

    /// (f_L, f_PE) at l0.
    #[inline(always)]
    pub(crate) fn at_origin(&self) -> (f64, f64) {
        (self.active_at_origin, self.passive[0])
    }

    /// `near` at l = l0 + dl, with dl and dr = dl · R_PER_LENGTH given: a
    /// stage takes both straight from the previous stage's fibre velocity,
    /// a step shorter on the critical path than l − l0.
    #[inline(always)]
    pub(crate) fn near_offset(
        &self,
        (dl, dr): (f64, f64),
        l: f64,
        passive: &PassiveCurve,
    ) -> (f64, f64) {
        (
            self.active.at_offset(dr, l),
            self.passive_near(dl, l, passive),
        )
    }

    /// (f_L, f_PE) at l: f_PE from the expansion near l0 on the same side
    /// of the kink, the exact curve elsewhere.
    #[inline(always)]
    pub(crate) fn near(&self, l: f64, passive: &PassiveCurve) -> (f64, f64) {
        (
            self.active.value(l),
            self.passive_near(l - self.l0, l, passive),
        )
    }

    /// f_PE at l = l0 + dl: the expansion on l0's side of the kink and
    /// within its reach, the exact curve elsewhere.
    #[inline(always)]
    fn passive_near(&self, dl: f64, l: f64, passive: &PassiveCurve) -> f64 {
        if self.stretched && l > 1.0 && dl.abs() <= self.max_offset {
            polynomial(&self.passive, dl)
        } else {
            passive.force(l)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::curves::active_force_length;
    use crate::{Model, Params};

    /// The largest |Δl| of a 1.25 ms step of hopping, with margin.
    const COARSE_STEP_OFFSET: f64 = 6e-3;

    #[test]
    fn expansions_match_the_exact_curves_within_their_range() {
        let passive = Model::new(&Params::default()).passive();
        let (mut worst_active, mut worst_passive) = (0.0f64, 0.0f64);
        for i in 0..=400 {
            let l0 = 0.6 + i as f64 * 0.002;
            let curves = FiberCurves::at(l0, &passive);
            let (fl0, fpe0) = curves.at_origin();
            assert!((fl0 - active_force_length(l0)).abs() < 5e-15);
            assert!((fpe0 - passive.force(l0)).abs() < 1e-15);
            for j in -10..=10 {
                let l = l0 + j as f64 * COARSE_STEP_OFFSET / 10.0;
                let (fl, fpe) = curves.near(l, &passive);
                let exact_fl: f64 = active_force_length(l);
                let exact_fpe: f64 = passive.force(l);
                worst_active = worst_active.max((fl - exact_fl).abs());
                // The remainder is relative to the exponential, e^x / scale
                // = f_PE + 1 / scale, not to f_PE, which vanishes at l = 1.
                let exponential = exact_fpe + passive.per_scale;
                worst_passive = worst_passive.max((fpe - exact_fpe).abs() / exponential);
            }
        }
        assert!(worst_active < 2e-13, "worst |Δf_L| {worst_active:e}");
        assert!(
            worst_passive < 5e-10,
            "worst relative Δf_PE {worst_passive:e}"
        );
    }

    #[test]
    fn an_offset_reads_the_same_curves_as_its_fibre_length() {
        // The plant's stages pass Δl from the fibre velocity and l from the
        // stage state; the two agree to rounding, and so must the curves.
        let passive = Model::new(&Params::default()).passive();
        let mut worst = 0.0f64;
        for i in 0..=400 {
            let l0 = 0.6 + i as f64 * 0.002;
            let curves = FiberCurves::at(l0, &passive);
            for j in -10..=10 {
                let dl = j as f64 * COARSE_STEP_OFFSET / 10.0;
                let l = l0 + dl;
                let (fl, fpe) = curves.near_offset((dl, dl * R_PER_LENGTH), l, &passive);
                let (fl_at_l, fpe_at_l) = curves.near(l, &passive);
                worst = worst.max((fl - fl_at_l).abs()).max((fpe - fpe_at_l).abs());
                let exact_fl: f64 = active_force_length(l);
                assert!((fl - exact_fl).abs() < 2e-13, "l0 {l0} dl {dl}");
            }
        }
        assert!(worst < 1e-13, "worst offset against length {worst:e}");
    }

    #[test]
    fn a_steep_passive_curve_narrows_the_expansion() {
        // c = k_PE / ε₀ = 57: the expansion serves |Δl| ≤ 0.035 / 57 = 6.2e-4.
        let passive = PassiveCurve::new(3.4, 0.06);
        let curves = FiberCurves::at(1.05, &passive);
        let l = 1.05 + 1e-3;
        assert_eq!(curves.near(l, &passive).1, passive.force(l));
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
            let exact_fpe: f64 = passive.force(l0 + 1e-4);
            assert!(
                (fpe - exact_fpe).abs() <= 5e-10 * exact_fpe || fpe.is_nan(),
                "l0 = {l0}"
            );
        }
    }

    #[test]
    fn across_the_passive_kink_the_exact_curve_answers() {
        let passive = Model::new(&Params::default()).passive();
        let curves = FiberCurves::at(0.9995, &passive);
        let l = 1.0005;
        assert_eq!(curves.near(l, &passive).1, passive.force(l));
        let curves = FiberCurves::at(1.0005, &passive);
        assert_eq!(curves.near(0.9995, &passive).1, 0.0);
    }
}
