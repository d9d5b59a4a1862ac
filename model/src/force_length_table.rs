//! The active force-length curve f_L tabulated for the f64 hot paths.
//!
//! f_L is a sum of three Gaussians whose coefficients are fixed (De Groote
//! et al. 2016), not parameters of a subject, so one table serves every
//! model. Over l ∈ [L_MIN, L_MAX] it is a degree-7 polynomial on each of
//! the intervals of width 1/INTERVALS_PER_UNIT, interpolated at the
//! interval's Chebyshev nodes from the closed form itself: within 3.1e-15
//! of it (absolute, on a scale of 1: a few ulp of the closed form's own
//! rounding), and its slope within 3e-11. A lookup is a bounds test, one
//! cache line of eight coefficients and seven multiply-adds, instead of
//! three exps and a division; the linearisation takes one per point, and
//! an RK4 step one at its start and `ActiveNear` reads at its later stages.
//!
//! The dual-number paths keep the closed form (`curves::active_force_length`),
//! and so does any l outside the table (or NaN).

use crate::curves::active_force_length;
use std::sync::LazyLock;

/// The table's range of normalised fibre length, wide around the 0.6–1.4
/// that hopping reaches; below it the second Gaussian's width nears zero
/// (at l ≈ 0.15), and the closed form answers outside it.
const L_MIN: f64 = 0.25;
const L_MAX: f64 = 3.0;
const INTERVALS_PER_UNIT: f64 = 128.0;
const INTERVALS: usize = ((L_MAX - L_MIN) * INTERVALS_PER_UNIT) as usize;
const DEGREE: usize = 7;
const COEFFICIENTS: usize = DEGREE + 1;

/// 1.5 · 2⁵²: adding it to a number of magnitude below 2⁵¹ rounds that
/// number to an integer, which the sum's low mantissa bits then hold.
const ROUNDING: f64 = 6_755_399_441_055_744.0;

/// Monomial coefficients in r ∈ [−1, 1] of one interval's polynomial: one
/// cache line.
#[derive(Clone, Copy)]
#[repr(align(64))]
struct Interval([f64; COEFFICIENTS]);

struct Table {
    coefficients: [Interval; INTERVALS],
}

/// Built once, on the first model made (`prepare`): 2816 closed-form
/// evaluations (about half a million instructions) and no heap.
static TABLE: LazyLock<Table> = LazyLock::new(Table::fit);

/// Builds the table now, so that no update on the real-time path pays for it.
pub(crate) fn prepare() {
    LazyLock::force(&TABLE);
}

impl Table {
    fn fit() -> Self {
        let chebyshev = chebyshev_monomials();
        let nodes: [f64; COEFFICIENTS] = std::array::from_fn(|j| {
            (std::f64::consts::PI * (j as f64 + 0.5) / COEFFICIENTS as f64).cos()
        });
        let half_width = 0.5 / INTERVALS_PER_UNIT;
        let mut coefficients = [Interval([0.0; COEFFICIENTS]); INTERVALS];
        for (i, monomial) in coefficients.iter_mut().enumerate() {
            let centre = L_MIN + (i as f64 + 0.5) / INTERVALS_PER_UNIT;
            let values = nodes.map(|r| active_force_length(centre + half_width * r));
            // Chebyshev coefficients a_k = (2/n) Σ_j f(r_j) T_k(r_j), a_0 halved,
            // then Σ_k a_k T_k written out in powers of r.
            for (k, t_k) in chebyshev.iter().enumerate() {
                let weight = if k == 0 { 1.0 } else { 2.0 } / COEFFICIENTS as f64;
                let a_k = weight
                    * nodes
                        .iter()
                        .zip(values)
                        .map(|(&r, f)| f * evaluate(t_k, r))
                        .sum::<f64>();
                for (m, &t) in monomial.0.iter_mut().zip(t_k) {
                    *m += a_k * t;
                }
            }
        }
        Self { coefficients }
    }

    /// The interval holding l and r ∈ [−1, 1] within it; None outside the table.
    #[inline(always)]
    fn locate(&self, l: f64) -> Option<(&[f64; COEFFICIENTS], f64)> {
        let t = (l - L_MIN) * INTERVALS_PER_UNIT;
        // Also false for NaN.
        if !(t >= 0.0 && t < INTERVALS as f64) {
            return None;
        }
        // The interval's index by rounding t − ½ to an integer in the
        // mantissa of ROUNDING + (t − ½): `t as usize` is a saturating
        // conversion of fifteen instructions. The tie t − ½ = n + ½ rounds
        // to either neighbour, which only puts r at ±1, still inside.
        let rounded = ROUNDING + (t - 0.5);
        let i = rounded.to_bits().wrapping_sub(ROUNDING.to_bits()) as usize;
        let r = 2.0 * (t - (rounded - ROUNDING)) - 1.0;
        self.coefficients.get(i).map(|c| (&c.0, r))
    }
}

/// dr/dl: an interval's r ∈ [−1, 1] spans 1/INTERVALS_PER_UNIT of l.
pub(crate) const R_PER_LENGTH: f64 = 2.0 * INTERVALS_PER_UNIT;

/// How far beyond its interval (|r| ≤ REACH) an interval's polynomial is
/// still read by `ActiveNear`: the interpolation error grows as T_8(r),
/// 128 times its size inside at r = 1.25, and stays below 2e-13 (absolute,
/// on f_L's scale of 1: 6e-10 N of a 3 kN muscle).
const REACH: f64 = 1.25;

/// f_L near one fibre length l0, for the later stages of an RK4 step that
/// starts there: the polynomial of l0's interval, located once, serves
/// every l within REACH of its centre. Reading it is a subtraction, a
/// multiplication and the polynomial, where a lookup also rounds l to an
/// interval and loads it: on the step's critical path, which runs through
/// f_L into the fibre velocity, that is about half the latency.
#[derive(Debug, Clone, Copy)]
pub(crate) struct ActiveNear {
    /// None when l0 is outside the table (or NaN).
    coefficients: Option<&'static [f64; COEFFICIENTS]>,
    centre: f64,
    /// Where l0 lies in its interval, r ∈ [−1, 1].
    r0: f64,
}

impl ActiveNear {
    /// The polynomial around l0, and f_L(l0).
    #[inline(always)]
    pub(crate) fn at(l0: f64) -> (Self, f64) {
        let table: &'static Table = &TABLE;
        match table.locate(l0) {
            Some((c, r)) => {
                let centre = l0 - r * (0.5 / INTERVALS_PER_UNIT);
                let near = Self {
                    coefficients: Some(c),
                    centre,
                    r0: r,
                };
                (near, evaluate(c, r))
            }
            None => {
                let near = Self {
                    coefficients: None,
                    centre: l0,
                    r0: 0.0,
                };
                (near, active_force_length(l0))
            }
        }
    }

    /// f_L(l) at l = l0 + dl, from dr = dl · R_PER_LENGTH: the offset
    /// reaches the polynomial with one addition, where l itself is a further
    /// multiplication and subtraction away from the step's previous stage
    /// (l serves the lookup beyond the reach).
    #[inline(always)]
    pub(crate) fn at_offset(&self, dr: f64, l: f64) -> f64 {
        if let Some(c) = self.coefficients {
            let r = self.r0 + dr;
            if r.abs() <= REACH {
                return evaluate(c, r);
            }
        }
        active_force_length_tabulated(l)
    }

    /// f_L(l): l0's polynomial within its reach, a lookup elsewhere.
    #[inline(always)]
    pub(crate) fn value(&self, l: f64) -> f64 {
        if let Some(c) = self.coefficients {
            let r = (l - self.centre) * (2.0 * INTERVALS_PER_UNIT);
            if r.abs() <= REACH {
                return evaluate(c, r);
            }
        }
        active_force_length_tabulated(l)
    }
}

/// T_0 … T_DEGREE as monomial coefficients, by T_{k+1} = 2r T_k − T_{k−1}.
fn chebyshev_monomials() -> [[f64; COEFFICIENTS]; COEFFICIENTS] {
    let mut t = [[0.0; COEFFICIENTS]; COEFFICIENTS];
    t[0][0] = 1.0;
    t[1][1] = 1.0;
    for k in 1..DEGREE {
        for m in 0..COEFFICIENTS {
            let shifted = if m > 0 { 2.0 * t[k][m - 1] } else { 0.0 };
            t[k + 1][m] = shifted - t[k - 1][m];
        }
    }
    t
}

/// Σ c_m r^m in Estrin's scheme: a dependency chain of three multiply-adds
/// instead of Horner's seven.
#[inline(always)]
fn evaluate(c: &[f64; COEFFICIENTS], r: f64) -> f64 {
    let r2 = r * r;
    let r4 = r2 * r2;
    (c[0] + c[1] * r) + r2 * (c[2] + c[3] * r) + r4 * ((c[4] + c[5] * r) + r2 * (c[6] + c[7] * r))
}

/// d/dr of the same polynomial.
#[inline(always)]
fn evaluate_slope(c: &[f64; COEFFICIENTS], r: f64) -> f64 {
    let r2 = r * r;
    let r4 = r2 * r2;
    (c[1] + 2.0 * c[2] * r)
        + r2 * (3.0 * c[3] + 4.0 * c[4] * r)
        + r4 * ((5.0 * c[5] + 6.0 * c[6] * r) + r2 * (7.0 * c[7]))
}

/// f_L(l), from the table inside its range.
#[inline(always)]
pub(crate) fn active_force_length_tabulated(l: f64) -> f64 {
    match TABLE.locate(l) {
        Some((c, r)) => evaluate(c, r),
        None => active_force_length(l),
    }
}

/// f_L(l) and df_L/dl, from the table inside its range.
#[inline(always)]
pub(crate) fn active_force_length_and_slope_tabulated(l: f64) -> (f64, f64) {
    match TABLE.locate(l) {
        Some((c, r)) => (
            evaluate(c, r),
            evaluate_slope(c, r) * (2.0 * INTERVALS_PER_UNIT),
        ),
        None => crate::curves::active_force_length_and_slope(l),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::curves::active_force_length_and_slope;

    #[test]
    fn the_table_matches_the_closed_form_across_its_range() {
        let (mut worst_value, mut worst_slope) = (0.0f64, 0.0f64);
        let samples = 200_000;
        for k in 0..samples {
            let l = L_MIN + (L_MAX - L_MIN) * k as f64 / samples as f64;
            let (exact, exact_slope) = active_force_length_and_slope(l);
            let (value, slope) = active_force_length_and_slope_tabulated(l);
            assert_eq!(value, active_force_length_tabulated(l));
            worst_value = worst_value.max((value - exact).abs());
            worst_slope = worst_slope.max((slope - exact_slope).abs());
        }
        assert!(worst_value < 5e-15, "worst |Δf_L| {worst_value:e}");
        assert!(worst_slope < 1e-10, "worst |Δ df_L/dl| {worst_slope:e}");
    }

    #[test]
    fn an_interval_read_within_its_reach_matches_the_closed_form() {
        let mut worst = 0.0f64;
        for i in 0..=4000 {
            let l0 = 0.5 + i as f64 * 2.5e-4;
            let (near, at_l0) = ActiveNear::at(l0);
            assert_eq!(at_l0, active_force_length_tabulated(l0));
            for j in -40..=40 {
                let l = l0 + j as f64 * 2.5e-4;
                let value = near.value(l);
                worst = worst.max((value - active_force_length(l)).abs());
            }
        }
        assert!(worst < 2e-13, "worst |Δf_L| {worst:e}");
    }

    #[test]
    fn outside_the_table_the_closed_form_answers() {
        let (near, at) = ActiveNear::at(0.2);
        assert_eq!(at, active_force_length(0.2));
        assert_eq!(near.value(0.2001), active_force_length(0.2001));
        for l in [0.1, 0.2499, 3.0, 4.0, -1.0] {
            assert_eq!(active_force_length_tabulated(l), active_force_length(l));
        }
        assert!(active_force_length_tabulated(f64::NAN).is_nan());
    }
}
