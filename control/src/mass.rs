//! The body-mass estimate, from the samples alone.
//!
//! The body's equation of motion (MODEL.md, the paper's eq. 6b),
//! L̈_MT = −(r²/m)(F_T + F_ac) + g r, is linear in θ = 1/m:
//!
//! ```text
//! y = L̈_MT − g r,   x = −r² (F_T + F_ac),   y = θ x
//! ```
//!
//! Over a window of `WINDOW` sample intervals, y is the difference of the
//! MTU velocity samples over the window's length and x the trapezoidal mean
//! of the forces over the same window: both are averages of the same
//! equation, so the difference introduces no lag between them, and the
//! window divides the effect of velocity noise. θ is found by weighted least
//! squares with exponential forgetting (a scalar recursive least squares),
//! starting from the configured mass with the weight of `PRIOR_SAMPLES`
//! samples.
//!
//! Robustness: only stance windows (every tendon force sample above
//! `STANCE_FRACTION` of the body weight on the tendon) enter, since in
//! flight x vanishes and carries no information; windows whose sample
//! interval exceeds `MAX_SAMPLE_INTERVAL_S` are skipped (a 10 ms difference
//! of a hopping body's velocity is too coarse); each window's residual is
//! Huber-weighted, so a single bad sample moves the estimate little; and
//! the estimate is bounded to [1/2, 2] times the configured mass.

/// Sample intervals per difference window.
const WINDOW: usize = 5;
/// Longest sample interval used: the 1 kHz stream with some jitter.
const MAX_SAMPLE_INTERVAL_S: f64 = 0.0025;
/// A window is stance when every tendon force is above this fraction of m g / r.
const STANCE_FRACTION: f64 = 0.3;
/// Forgetting factor per accepted window: a memory of about 2000 stance
/// windows, several hops, so that the estimate follows a load that changes.
const FORGETTING: f64 = 0.9995;
/// Weight of the configured mass, in windows.
const PRIOR_SAMPLES: f64 = 20.0;
/// Residuals beyond this (m/s²) are down-weighted (Huber).
const HUBER_MPS2: f64 = 1.0;
/// Bounds of the estimate relative to the configured mass.
const BOUNDS: (f64, f64) = (0.5, 2.0);

#[derive(Debug, Clone, Copy, Default)]
struct MassSample {
    t_s: f64,
    velocity_mps: f64,
    /// F_T + F_ac over the interval that ends at this sample.
    tendon_force_n: f64,
    actuator_force_n: f64,
}

/// Running estimate of the body mass carried by the leg.
#[derive(Debug, Clone)]
pub struct MassEstimator {
    configured_kg: f64,
    lever_ratio: f64,
    gravity_mps2: f64,
    stance_force_n: f64,
    /// Forgetting-weighted Σ w x² and Σ w x y.
    sxx: f64,
    sxy: f64,
    ring: [MassSample; WINDOW + 1],
    /// Samples in the ring (consecutive, each within the interval bound).
    filled: usize,
    next: usize,
    estimate_kg: f64,
    accepted: u64,
}

impl MassEstimator {
    /// Starts from `model`'s mass.
    pub fn new(model: &model::Model) -> Self {
        let mut e = Self {
            configured_kg: model.mass_kg(),
            lever_ratio: model.lever_ratio(),
            gravity_mps2: model.gravity_mps2(),
            stance_force_n: STANCE_FRACTION * model.body_weight_on_tendon_n(),
            sxx: 0.0,
            sxy: 0.0,
            ring: [MassSample::default(); WINDOW + 1],
            filled: 0,
            next: 0,
            estimate_kg: model.mass_kg(),
            accepted: 0,
        };
        e.reset();
        e
    }

    /// Back to the configured mass, no history.
    pub fn reset(&mut self) {
        // x at the stance threshold, so that the prior weighs like that many windows.
        let x = self.lever_ratio * self.lever_ratio * self.stance_force_n / STANCE_FRACTION;
        self.sxx = PRIOR_SAMPLES * x * x;
        self.sxy = self.sxx / self.configured_kg;
        self.filled = 0;
        self.estimate_kg = self.configured_kg;
        self.accepted = 0;
    }

    /// The current estimate (kg), always within its bounds.
    pub fn estimate_kg(&self) -> f64 {
        self.estimate_kg
    }

    /// Windows that entered the estimate.
    pub fn accepted_windows(&self) -> u64 {
        self.accepted
    }

    /// One sample: t, L̇_MT, F_T and the actuator force applied over the
    /// interval that ends at it. Non-finite samples break the window.
    pub fn observe(
        &mut self,
        t_s: f64,
        velocity_mps: f64,
        tendon_force_n: f64,
        actuator_force_n: f64,
    ) {
        let sample = MassSample {
            t_s,
            velocity_mps,
            tendon_force_n,
            actuator_force_n,
        };
        if ![t_s, velocity_mps, tendon_force_n, actuator_force_n]
            .iter()
            .all(|v| v.is_finite())
        {
            self.filled = 0;
            return;
        }
        if self.filled > 0 {
            let last = self.ring[(self.next + WINDOW) % (WINDOW + 1)];
            let dt = t_s - last.t_s;
            if dt <= 0.0 {
                return;
            }
            if dt > MAX_SAMPLE_INTERVAL_S {
                self.filled = 0;
            }
        }
        self.ring[self.next] = sample;
        self.next = (self.next + 1) % (WINDOW + 1);
        self.filled = (self.filled + 1).min(WINDOW + 1);
        if self.filled == WINDOW + 1 {
            self.fit_window();
        }
    }

    /// Adds the window that ends at the newest sample.
    fn fit_window(&mut self) {
        let at = |i: usize| self.ring[(self.next + i) % (WINDOW + 1)];
        let (first, newest) = (at(0), at(WINDOW));
        let duration_s = newest.t_s - first.t_s;
        let mut force_time = 0.0;
        for i in 1..=WINDOW {
            let (a, b) = (at(i - 1), at(i));
            if a.tendon_force_n < self.stance_force_n || b.tendon_force_n < self.stance_force_n {
                return;
            }
            let tendon = 0.5 * (a.tendon_force_n + b.tendon_force_n);
            force_time += (tendon + b.actuator_force_n) * (b.t_s - a.t_s);
        }
        let r2 = self.lever_ratio * self.lever_ratio;
        let x = -r2 * force_time / duration_s;
        let y = (newest.velocity_mps - first.velocity_mps) / duration_s
            - self.gravity_mps2 * self.lever_ratio;
        let residual = y - x * self.sxy / self.sxx;
        let weight = if residual.abs() <= HUBER_MPS2 {
            1.0
        } else {
            HUBER_MPS2 / residual.abs()
        };
        self.sxx = FORGETTING * self.sxx + weight * x * x;
        self.sxy = FORGETTING * self.sxy + weight * x * y;
        self.accepted += 1;
        let (lo, hi) = BOUNDS;
        let mass_kg = self.sxx / self.sxy;
        self.estimate_kg = if mass_kg.is_finite() && mass_kg > 0.0 {
            mass_kg.clamp(lo * self.configured_kg, hi * self.configured_kg)
        } else {
            self.estimate_kg
        };
    }
}
