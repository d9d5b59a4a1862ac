//! The fibre's projection x and the tendon toe's exponential within one RK4
//! step, from the step's first stage.
//!
//! A later stage's fibre length is L_M = L0 + δ with δ = c h L̇_M of the
//! previous stage: the plant's 0.25 ms step moves it by at most 1.3e-3 of
//! x0 and the toe's exponent y = k_T ε by at most 0.0103 (hops at
//! A = 0.6–1.2, T = 0.3–0.5 s; the cubic serves every such stage, the
//! series all but a few). In the toe each stage's square root and exp are
//! on the step's critical path one after the other; here x comes from its
//! cubic in δ and e^y from e^{y1} times the degree-4 series in
//! y − y1 = K ΔL_T, both in Estrin's scheme. Each serves only where its
//! remainder stays below 1e-12 of the value; the exact function answers
//! elsewhere (much of the predictor's 1.25 ms steps, a tendon entering the
//! toe mid-step).

/// Relative remainder each series is allowed.
const RELATIVE_REMAINDER: f64 = 1e-12;

/// |y − y1| up to which e^{y − y1} is its degree-4 series:
/// (0.01)⁵ / 5! e^{0.01} = 8.4e-13. A degree-5 series reaching 0.03 serves
/// more of the predictor's stages but costs the plant's step a level of
/// its chain (1 ns; docs/lab/2026-12-18-b12-rk4-step.md).
const TOE_EXPONENT_REACH: f64 = 0.01;

/// x = √(L_M² − w²) near L0 as x0 + δ (c1 + c2 δ + c3 δ²).
#[derive(Debug, Clone, Copy)]
pub(crate) struct ProjectionNear {
    x0: f64,
    c: [f64; 3],
    /// δ⁴ up to which the cubic serves.
    max_offset_pow4: f64,
}

impl ProjectionNear {
    /// From x0 = √(L0² − w²): x' = L/x, x''/2 = −w²/(2x³),
    /// x'''/6 = L w²/(2x⁵); the next term is
    /// x0 · t (4 + 5t) (δ/x0)⁴ / 8 with t = w²/x0².
    #[inline(always)]
    pub(crate) fn at(fiber_length_m: f64, x0: f64, width_squared: f64) -> Self {
        let per_x = 1.0 / x0;
        let per_x2 = per_x * per_x;
        let c1 = fiber_length_m * per_x;
        let c2 = -0.5 * width_squared * per_x2 * per_x;
        let c3 = -c2 * fiber_length_m * per_x2;
        let t = width_squared * per_x2;
        let x2 = x0 * x0;
        // NaN (x0 not finite) compares false below: the exact root answers.
        let max_offset_pow4 = 8.0 * RELATIVE_REMAINDER * x2 * x2 / (t * (4.0 + 5.0 * t));
        Self {
            x0,
            c: [c1, c2, c3],
            max_offset_pow4,
        }
    }

    /// x0.
    #[inline(always)]
    pub(crate) fn origin_m(&self) -> f64 {
        self.x0
    }

    /// x − x0 at L0 + δ, or None beyond the cubic's reach.
    #[inline(always)]
    pub(crate) fn offset_at(&self, offset_m: f64) -> Option<f64> {
        let d2 = offset_m * offset_m;
        if d2 * d2 <= self.max_offset_pow4 {
            let [c1, c2, c3] = self.c;
            Some(offset_m * c1 + d2 * (c2 + c3 * offset_m))
        } else {
            None
        }
    }
}

/// The toe's exponent y = K L_T − k_T moves by K ΔL_T, so e^{y1 + K ΔL_T}
/// = e^{y1} Σ Kⁿ ΔL_Tⁿ / n!: with Kⁿ / n! in the coefficients a stage feeds
/// the series ΔL_T itself.
///
/// The coefficients and the reach are the model's, built once.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub(crate) struct ToeSeries {
    /// Kⁿ / n!, n = 0..4.
    per_length_pow: [f64; 5],
    /// |ΔL_T| up to which the series serves: TOE_EXPONENT_REACH / K.
    reach_m: f64,
}

impl ToeSeries {
    /// For K = k_T / L_ts, the toe's exponent per tendon length.
    pub(crate) fn new(exponent_per_length: f64) -> Self {
        let k = exponent_per_length;
        let mut per_length_pow = [1.0; 5];
        for n in 1..5 {
            per_length_pow[n] = per_length_pow[n - 1] * k / n as f64;
        }
        Self {
            per_length_pow,
            // A K that is not a positive number serves nothing.
            reach_m: if k > 0.0 {
                TOE_EXPONENT_REACH / k
            } else {
                f64::NAN
            },
        }
    }
}

/// e^y near the first stage's y1 = K L_T1 − k_T, from `ToeSeries`.
#[derive(Debug, Clone, Copy)]
pub(crate) struct ToeNear {
    /// |ΔL_T| up to which the series serves, NaN (nothing) when the first
    /// stage is not in the toe.
    reach_m: f64,
    /// e^{y1} Kⁿ / n!, n = 0..4.
    scaled: [f64; 5],
}

impl ToeNear {
    /// Nothing to expand from: every later stage takes the exp.
    pub(crate) const NONE: Self = Self {
        reach_m: f64::NAN,
        scaled: [0.0; 5],
    };

    /// From e^{y1}.
    #[inline(always)]
    pub(crate) fn at(exponential: f64, series: &ToeSeries) -> Self {
        Self {
            reach_m: series.reach_m,
            scaled: {
                let (e, c) = (exponential, &series.per_length_pow);
                [e, e * c[1], e * c[2], e * c[3], e * c[4]]
            },
        }
    }

    /// e^y with ΔL_T from the first stage's state given: the series within
    /// its reach, the exp elsewhere. ΔL_T comes from a stage's offsets, a
    /// step shorter on its critical path than y − y1.
    #[inline(always)]
    pub(crate) fn exp(&self, exponent: f64, tendon_offset_m: f64) -> f64 {
        let d = tendon_offset_m;
        if d.abs() <= self.reach_m {
            let c = &self.scaled;
            let d2 = d * d;
            (c[0] + c[1] * d) + d2 * ((c[2] + c[3] * d) + d2 * c[4])
        } else {
            exponent.exp()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_projection_cubic_holds_x_within_its_remainder() {
        for (length, width) in [(0.05, 0.015), (0.04, 0.02), (0.06, 0.005)] {
            let w2: f64 = width * width;
            let x0 = (length * length - w2).sqrt();
            let near = ProjectionNear::at(length, x0, w2);
            assert_eq!(near.origin_m(), x0);
            let mut served = 0;
            for i in -200..=200 {
                let delta = i as f64 * 5e-7;
                let exact = ((length + delta) * (length + delta) - w2).sqrt();
                if let Some(dx) = near.offset_at(delta) {
                    let x = x0 + dx;
                    served += 1;
                    assert!(
                        (x - exact).abs() <= 2.0 * RELATIVE_REMAINDER * exact + 1e-17,
                        "L0 {length} w {width} δ {delta}: {x} against {exact}"
                    );
                }
            }
            assert!(served > 10, "the cubic must serve near L0 ({served})");
        }
    }

    #[test]
    fn the_toe_series_holds_the_exponential_within_its_remainder() {
        // K = 129 / 0.2937 m, the default tendon's.
        let k = 129.0 / 0.2937;
        let series = ToeSeries::new(k);
        let mut served = 0;
        for y1 in [-4.0, -1.0, 0.0, 1.5] {
            let near = ToeNear::at(f64::exp(y1), &series);
            for i in -60..=60 {
                let dl = i as f64 * 5e-7;
                let y = y1 + k * dl;
                let exact = y.exp();
                let e = near.exp(y, dl);
                served += usize::from(dl.abs() * k <= TOE_EXPONENT_REACH);
                assert!(
                    (e - exact).abs() <= 2e-12 * exact,
                    "y1 {y1} ΔL_T {dl}: {e} against {exact}"
                );
            }
        }
        // Both sides of the reach are checked.
        assert!(
            served > 300 && served < 4 * 121,
            "the series must serve near y1 and only there ({served})"
        );
        // Beyond the reach, and from NONE at any offset, the exp answers.
        assert!(ToeNear::at(1.0, &series).exp(0.3, 1e-3) == 0.3f64.exp());
        assert!(ToeNear::at(1.0, &ToeSeries::new(0.0)).exp(0.3, 0.0) == 0.3f64.exp());
        assert!(ToeNear::NONE.exp(0.3, 1e-3) == 0.3f64.exp());
        assert!(ToeNear::NONE.exp(0.3, f64::NAN) == 0.3f64.exp());
    }
}
