//! The device's actuator identified from a session's commanded and applied
//! forces: DEVICE.md's τ (lag), d (transport delay) and R (rate limit).
//!
//! The model is `model::Actuator` itself, stepped at the recording's own
//! sample period (uniform, 0.05–10 ms), so what is fitted is what the
//! simulated device runs; at most 2 min at 4 kHz from the command's first
//! move are fitted.
//! - d is a whole number of samples. It is first read off the recording
//!   with τ (least squares on the lag's difference equation at every d),
//!   then profiled: τ and R are fitted at each d near
//!   it, and the d of the least squared error is kept. Its 95 % interval
//!   is every d whose error the profile does not reject (F test).
//! - τ and R are fitted by Levenberg–Marquardt at that d. R is reported
//!   only where the recording shows it: when fitting it does not lower
//!   the error significantly (the applied force never changed as fast as
//!   the motor allows), the rate is reported as not reached, with the
//!   fastest change the recording shows as its lower bound.

use crate::levenberg::{self, Settings, Solution};
use crate::{CalibrationError, Estimate, Recording, Z_95};
use model::{Actuator, ActuatorParams};
use serde::Serialize;

/// Samples either side of the read-off delay that the profile tries.
const PROFILE_HALF_WIDTH: usize = 4;
/// A command whose largest change is below this [N] never moved.
const MIN_COMMAND_CHANGE_N: f64 = 1.0;
/// The sample periods the actuator model steps at [s] (model::Actuator's).
const MIN_SAMPLE_PERIOD_S: f64 = 0.05e-3;
const MAX_SAMPLE_PERIOD_S: f64 = 10e-3;
/// The most samples fitted, from the command's first move: 2 min at 4 kHz.
const MAX_SAMPLES: usize = 480_000;
/// The window a rate of change is read over [s]: long enough to average
/// a force sensor's noise, short against the lag.
const SLOPE_WINDOW_S: f64 = 0.005;
/// A sample changing at this fraction of the fastest change may be rate
/// limited: the read-off leaves it out.
const RATE_LIMITED_FRACTION: f64 = 0.9;
/// An RMS misfit below this is no misfit [N].
const NOISE_FLOOR_N: f64 = 1e-3;
/// The F test's 95 % quantile for one added parameter over many residuals.
const F_95_ONE: f64 = 3.841;

/// The actuator as identified.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ActuatorCalibration {
    pub tau_ms: Estimate,
    pub delay_ms: Estimate,
    /// None: the rate limit was never reached in this recording.
    pub rate_n_per_s: Option<Estimate>,
    /// The fastest change of the applied force in the recording [N/s]: R's
    /// lower bound when the limit was not reached.
    pub fastest_change_n_per_s: f64,
    /// RMS of applied force − model [N].
    pub residual_rms_n: f64,
    pub samples: usize,
}

impl ActuatorCalibration {
    /// τ, d and R as the `[controller.actuator]` table takes them.
    pub fn params(&self) -> ActuatorParams {
        ActuatorParams {
            tau_ms: self.tau_ms.estimate,
            delay_ms: self.delay_ms.estimate,
            rate_n_per_s: self.rate_n_per_s.map(|r| r.estimate),
        }
    }
}

/// The commanded and applied forces of a recording at its sample period.
struct Session<'a> {
    commanded_n: &'a [f64],
    applied_n: &'a [f64],
    dt_s: f64,
}

impl Session<'_> {
    /// applied − model for τ = `p[0]` ms and R = `p[1]` N/s (none: ∞) at
    /// `delay_samples`; false where the model cannot be built.
    fn residuals(
        &self,
        tau_ms: f64,
        rate: Option<f64>,
        delay_samples: usize,
        r: &mut [f64],
    ) -> bool {
        let params = ActuatorParams {
            tau_ms,
            delay_ms: delay_samples as f64 * self.dt_s * 1e3,
            rate_n_per_s: rate,
        };
        let Ok(mut actuator) = Actuator::new(&params, self.dt_s, f64::MIN, f64::MAX) else {
            return false;
        };
        for ((r, &c), &a) in r.iter_mut().zip(self.commanded_n).zip(self.applied_n) {
            *r = a - actuator.step(c);
        }
        true
    }

    /// τ (and R where `fit_rate`) fitted at `delay_samples`.
    fn fit(&self, delay_samples: usize, start: &[f64], fit_rate: bool) -> Option<Solution> {
        let settings = Settings::default();
        let n = self.applied_n.len();
        let p0 = if fit_rate { start } else { &start[..1] };
        levenberg::minimise(p0, n, &settings, |p, r| {
            let rate = fit_rate.then(|| p[1]);
            p[0] >= 0.0
                && rate.is_none_or(|v| v > 0.0)
                && self.residuals(p[0], rate, delay_samples, r)
        })
    }

    /// d and τ read off the recording by least squares on the lag's
    /// difference equation, a_n = α a_{n−1} + (1 − α) c_{n−d} (the ARX form
    /// of a first-order lag), at every d up to `max_delay`: the d of the
    /// smallest error and τ = −dt / ln α. Samples where the applied force
    /// changes at the fastest rate the recording shows are left out: the
    /// rate limit, not the lag, made them. None when the command never moves.
    fn read_off(&self, max_delay: usize) -> Option<(usize, f64)> {
        let largest = self
            .commanded_n
            .windows(2)
            .fold(0.0f64, |m, w| m.max((w[1] - w[0]).abs()));
        if largest <= MIN_COMMAND_CHANGE_N {
            return None;
        }
        let limited_n_per_s = RATE_LIMITED_FRACTION * self.fastest_change_n_per_s();
        let w = self.slope_window();
        let limited: Vec<bool> = (0..self.applied_n.len())
            .map(|n| self.slope_at(n.saturating_sub(w / 2)) >= limited_n_per_s)
            .collect();
        let (a, c) = (self.applied_n, self.commanded_n);
        let mut best: Option<(usize, f64, f64)> = None;
        for d in 0..=max_delay.min(a.len().saturating_sub(2)) {
            // Σ of x1², x1 x2, x2², x1 y, x2 y, y² with x1 = a_{n−1}, x2 = c_{n−d}, y = a_n.
            let mut s = [0.0; 6];
            for n in (d + 1).max(1)..a.len() {
                let (x1, x2, y) = (a[n - 1], c[n - d], a[n]);
                if limited[n] {
                    continue;
                }
                s = [
                    s[0] + x1 * x1,
                    s[1] + x1 * x2,
                    s[2] + x2 * x2,
                    s[3] + x1 * y,
                    s[4] + x2 * y,
                    s[5] + y * y,
                ];
            }
            let det = s[0] * s[2] - s[1] * s[1];
            if det.abs() <= f64::EPSILON * s[0] * s[2] {
                continue;
            }
            let alpha = (s[2] * s[3] - s[1] * s[4]) / det;
            let gain = (s[0] * s[4] - s[1] * s[3]) / det;
            let error = s[5] - alpha * s[3] - gain * s[4];
            if best.is_none_or(|b| error < b.1) {
                best = Some((d, error, alpha));
            }
        }
        best.map(|(d, _, alpha)| {
            let tau_ms = if alpha > 0.0 && alpha < 1.0 {
                -self.dt_s / alpha.ln() * 1e3
            } else {
                0.0
            };
            (d, tau_ms)
        })
    }

    /// Samples of the window a rate is read over.
    fn slope_window(&self) -> usize {
        ((SLOPE_WINDOW_S / self.dt_s).round() as usize).max(1)
    }

    /// |ȧ| over the window that starts at each sample [N/s] (0 at the end).
    fn slope_at(&self, n: usize) -> f64 {
        let w = self.slope_window();
        self.applied_n.get(n + w).map_or(0.0, |later| {
            (later - self.applied_n[n]).abs() / (w as f64 * self.dt_s)
        })
    }

    /// The fastest change of the applied force, over the slope window so
    /// that sensor noise does not pass for speed [N/s].
    fn fastest_change_n_per_s(&self) -> f64 {
        (0..self.applied_n.len())
            .map(|n| self.slope_at(n))
            .fold(0.0, f64::max)
    }
}

fn sse(solution: &Solution) -> f64 {
    solution.residuals.iter().map(|r| r * r).sum()
}

/// The commanded and applied forces of `recording`, checked, from the
/// command's first move: the fit's cost grows with the samples times the
/// delays tried.
fn session_of(recording: &Recording) -> Result<Session<'_>, CalibrationError> {
    let n = recording.len();
    if recording.commanded_actuator_force_n.len() != n || n < 100 {
        return Err(CalibrationError::NoCommandedForce);
    }
    let dt_s = recording.duration_s() / (n - 1) as f64;
    if !(MIN_SAMPLE_PERIOD_S..=MAX_SAMPLE_PERIOD_S).contains(&dt_s) {
        return Err(CalibrationError::ActuatorSamplePeriod { dt_s });
    }
    let commanded = &recording.commanded_actuator_force_n;
    let first = commanded
        .iter()
        .position(|&c| c != commanded[0])
        .unwrap_or(0)
        .saturating_sub(1);
    let end = (first + MAX_SAMPLES).min(n);
    Ok(Session {
        commanded_n: &commanded[first..end],
        applied_n: &recording.actuator_force_n[first..end],
        dt_s,
    })
}

/// d as the profile gives it: the best, and every d whose squared error
/// is within `accepted` as its interval.
fn delay_estimate(
    profile: &[(usize, Solution)],
    best_d: usize,
    read_off: usize,
    accepted: f64,
    dt_s: f64,
) -> Estimate {
    let delays: Vec<usize> = profile
        .iter()
        .filter(|(_, s)| sse(s) <= accepted)
        .map(|(d, _)| *d)
        .collect();
    let to_ms = |d: usize| d as f64 * dt_s * 1e3;
    Estimate {
        key: "controller.actuator.delay_ms",
        start: to_ms(read_off),
        estimate: to_ms(best_d),
        // Half a sample: the resolution of a delay in whole samples.
        std_error: 0.5 * dt_s * 1e3,
        ci95_low: to_ms(delays.iter().copied().min().unwrap_or(best_d)),
        ci95_high: to_ms(delays.iter().copied().max().unwrap_or(best_d)),
    }
}

/// τ, d and R of the recording's actuator.
pub fn identify(recording: &Recording) -> Result<ActuatorCalibration, CalibrationError> {
    let session = session_of(recording)?;
    let (n, dt_s) = (session.applied_n.len(), session.dt_s);
    let max_delay = (model::actuator::MAX_DELAY_MS * 1e-3 / dt_s).floor() as usize;
    let (read_off, tau0_ms) = session
        .read_off(max_delay)
        .ok_or(CalibrationError::ActuatorNotExcited)?;
    let fastest = session.fastest_change_n_per_s();
    let start = [tau0_ms, fastest];
    let candidates = read_off.saturating_sub(PROFILE_HALF_WIDTH)
        ..=(read_off + PROFILE_HALF_WIDTH).min(max_delay);
    let profile: Vec<(usize, Solution)> = candidates
        .filter_map(|d| session.fit(d, &start, true).map(|s| (d, s)))
        .collect();
    let (best_d, best) = profile
        .iter()
        .min_by(|a, b| sse(&a.1).total_cmp(&sse(&b.1)))
        .ok_or(CalibrationError::Diverged { fit: "actuator" })?;
    let dof = (n - 3) as f64;
    // The floor: 1 mN RMS, below any force sensor, so that a noiseless
    // recording's rounding is not taken for evidence.
    let accepted =
        (sse(best) * (1.0 + F_95_ONE / dof)).max(n as f64 * NOISE_FLOOR_N * NOISE_FLOOR_N);
    let delay_ms = delay_estimate(&profile, *best_d, read_off, accepted, dt_s);
    let without_rate = session
        .fit(*best_d, &start, false)
        .ok_or(CalibrationError::Diverged { fit: "actuator" })?;
    let (solution, keys): (&Solution, &[&'static str]) = if sse(&without_rate) > accepted {
        (best, &[TAU_KEY, RATE_KEY])
    } else {
        (&without_rate, &[TAU_KEY])
    };
    let estimates = estimates(solution, &start, keys);
    Ok(ActuatorCalibration {
        tau_ms: estimates[0],
        delay_ms,
        rate_n_per_s: estimates.get(1).copied(),
        fastest_change_n_per_s: fastest,
        residual_rms_n: solution.residual_rms(),
        samples: n,
    })
}

const TAU_KEY: &str = "controller.actuator.tau_ms";
const RATE_KEY: &str = "controller.actuator.rate_n_per_s";

/// The estimates of a fit with their 95 % intervals (zero width where the
/// covariance is singular: a noiseless recording).
fn estimates(solution: &Solution, start: &[f64], keys: &[&'static str]) -> Vec<Estimate> {
    let covariance = solution.covariance();
    keys.iter()
        .enumerate()
        .map(|(i, &key)| {
            let estimate = solution.parameters[i];
            let std_error = covariance
                .as_ref()
                .map_or(0.0, |c| c[(i, i)].max(0.0).sqrt());
            Estimate {
                key,
                start: start[i],
                estimate,
                std_error,
                ci95_low: estimate - Z_95 * std_error,
                ci95_high: estimate + Z_95 * std_error,
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use model::ActuatorPreset;

    const DT_S: f64 = 0.25e-3;

    /// A recording of `seconds` of ZOH commands (hop-like bursts to
    /// `peak_n`, held 10 ms each) through the actuator `params`.
    fn session(params: &ActuatorParams, peak_n: f64, seconds: f64) -> Recording {
        let mut actuator = Actuator::new(params, DT_S, 0.0, 1500.0).unwrap();
        let mut recording = Recording::default();
        let steps = (seconds / DT_S) as usize;
        for n in 0..steps {
            let t_s = n as f64 * DT_S;
            let tick = (t_s / 0.01).floor() * 0.01;
            let phase = (tick / 0.4).fract();
            let c = if phase < 0.25 {
                peak_n * (std::f64::consts::TAU * phase * 2.0).sin().max(0.0)
            } else {
                0.0
            };
            recording.t_s.push(t_s);
            recording.commanded_actuator_force_n.push(c);
            recording.actuator_force_n.push(actuator.step(c));
        }
        recording
    }

    fn within(e: &Estimate, truth: f64, fraction: f64) -> bool {
        (e.estimate - truth).abs() <= fraction * truth
    }

    #[test]
    fn a_bowden_session_gives_back_its_lag_delay_and_rate() {
        let truth = ActuatorPreset::Bowden.params();
        let a = identify(&session(&truth, 600.0, 2.0)).unwrap();
        assert!(within(&a.tau_ms, 20.0, 0.01), "{a:?}");
        assert!(within(&a.delay_ms, 5.0, 0.01), "{a:?}");
        let rate = a
            .rate_n_per_s
            .expect("600 N in 50 ms needs more than 10 kN/s");
        assert!(within(&rate, 10_000.0, 0.01), "{a:?}");
        assert!(a.delay_ms.ci95_low <= 5.0 && 5.0 <= a.delay_ms.ci95_high);
    }

    #[test]
    fn a_noisy_force_sensor_still_gives_them_within_five_percent_inside_the_intervals() {
        let truth = ActuatorPreset::Slow.params();
        let mut recording = session(&truth, 600.0, 4.0);
        // 2 N of uniform sensor noise (a deterministic xorshift).
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        for a in &mut recording.actuator_force_n {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            *a += 2.0 * 3f64.sqrt() * ((state >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 2.0;
        }
        let a = identify(&recording).unwrap();
        let rate = a.rate_n_per_s.unwrap();
        for (e, truth) in [(&a.tau_ms, 30.0), (&a.delay_ms, 8.0), (&rate, 6000.0)] {
            assert!(within(e, truth, 0.05), "{e:?}");
        }
        assert!(
            a.tau_ms.ci95_low < 30.0 && 30.0 < a.tau_ms.ci95_high,
            "{a:?}"
        );
        assert!(a.residual_rms_n > 1.0, "{a:?}");
    }

    #[test]
    fn a_rate_limit_never_reached_is_reported_as_such() {
        let truth = ActuatorParams {
            tau_ms: 30.0,
            delay_ms: 8.0,
            rate_n_per_s: Some(50_000.0),
        };
        let a = identify(&session(&truth, 300.0, 2.0)).unwrap();
        assert!(within(&a.tau_ms, 30.0, 0.01), "{a:?}");
        assert!(within(&a.delay_ms, 8.0, 0.01), "{a:?}");
        assert_eq!(a.rate_n_per_s, None, "{a:?}");
        assert!(a.fastest_change_n_per_s < 50_000.0);
    }

    #[test]
    fn a_trace_without_commands_or_without_a_moving_command_is_refused() {
        let mut none = session(&ActuatorParams::IDEAL, 300.0, 0.5);
        none.commanded_actuator_force_n.clear();
        assert_eq!(identify(&none), Err(CalibrationError::NoCommandedForce));
        let still = session(&ActuatorParams::IDEAL, 0.0, 0.5);
        assert_eq!(identify(&still), Err(CalibrationError::ActuatorNotExcited));
    }
}
