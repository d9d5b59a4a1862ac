//! The actuator of a real device (spec DEVICE.md, "The actuator"): the
//! applied force a follows the commanded force c late (transport delay d),
//! smoothed (first-order lag τ) and no faster than the motor allows (rate
//! limit R), inside the actuator limits:
//!
//! ```text
//! target_n = c at t_n − d           (0 before the first command)
//! a*_n     = target_n + (a_{n−1} − target_n) · exp(−dt / τ)    (τ > 0; a*_n = target_n when τ = 0)
//! a_n      = clamp(a_{n−1} + clamp(a*_n − a_{n−1}, −R·dt, +R·dt), F_min, F_max),   a_{−1} = 0
//! ```
//!
//! The `ideal` preset (τ = 0, d = 0, R = ∞) gives a_n = clamp(c_n) exactly,
//! the plant of MODEL.md. The simulated device and the controller's belief
//! of its actuator both step this one law.

use serde::{Deserialize, Serialize};

/// The longest transport delay the actuator accepts: a Bowden cable, a bus
/// and a drive add some 5–10 ms; 100 ms is far beyond any ankle device.
pub const MAX_DELAY_MS: f64 = 100.0;

/// The longest force-tracking time constant accepted.
pub const MAX_TAU_MS: f64 = 1000.0;

/// Plant steps the delay line holds: [`MAX_DELAY_MS`] at the finest plant
/// step the integration accepts (0.05 ms), plus the current step.
const DELAY_LINE_LEN: usize = 2001;

/// The named actuators of DEVICE.md.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ActuatorPreset {
    /// τ 0, d 0, R ∞: the force is applied as commanded, at once.
    Ideal,
    /// τ 20 ms, d 5 ms, R 10 kN/s: a tethered Bowden-cable ankle emulator.
    Bowden,
    /// τ 30 ms, d 8 ms, R 6 kN/s: a small series-elastic drive near its limits.
    Slow,
}

impl ActuatorPreset {
    pub const ALL: [ActuatorPreset; 3] = [Self::Ideal, Self::Bowden, Self::Slow];

    pub fn as_str(self) -> &'static str {
        match self {
            Self::Ideal => "ideal",
            Self::Bowden => "bowden",
            Self::Slow => "slow",
        }
    }

    /// The preset's τ, d and R.
    pub fn params(self) -> ActuatorParams {
        match self {
            Self::Ideal => ActuatorParams::IDEAL,
            Self::Bowden => ActuatorParams {
                tau_ms: 20.0,
                delay_ms: 5.0,
                rate_n_per_s: Some(10_000.0),
            },
            Self::Slow => ActuatorParams {
                tau_ms: 30.0,
                delay_ms: 8.0,
                rate_n_per_s: Some(6_000.0),
            },
        }
    }
}

impl std::str::FromStr for ActuatorPreset {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Self::ALL
            .into_iter()
            .find(|p| p.as_str() == s)
            .ok_or_else(|| format!("unknown actuator `{s}` (ideal, bowden, slow)"))
    }
}

/// τ, d and R of one actuator, in the units its settings are written in.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ActuatorParams {
    /// τ, the force-tracking time constant [ms]; 0 tracks at once.
    pub tau_ms: f64,
    /// d, the transport delay of bus, drive and cable [ms].
    pub delay_ms: f64,
    /// R, the largest rate of change of the applied force [N/s]; `None`
    /// is unlimited.
    pub rate_n_per_s: Option<f64>,
}

impl Default for ActuatorParams {
    fn default() -> Self {
        Self::IDEAL
    }
}

/// An actuator setting that cannot be simulated.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("actuator setting `{key}` = {value}: {rule}")]
pub struct ActuatorError {
    pub key: &'static str,
    pub value: f64,
    pub rule: &'static str,
}

impl ActuatorParams {
    /// The actuator of MODEL.md.
    pub const IDEAL: ActuatorParams = ActuatorParams {
        tau_ms: 0.0,
        delay_ms: 0.0,
        rate_n_per_s: None,
    };

    /// Whether the force is applied as commanded, at once.
    pub fn is_ideal(&self) -> bool {
        self.tau_ms == 0.0 && self.delay_ms == 0.0 && self.rate_n_per_s.is_none()
    }

    /// Every setting finite and inside what the law is defined for.
    pub fn validate(&self) -> Result<(), ActuatorError> {
        let rate = self.rate_n_per_s.unwrap_or(f64::MAX);
        let rules = [
            (
                "tau_ms",
                self.tau_ms,
                (0.0..=MAX_TAU_MS).contains(&self.tau_ms),
                "must be in [0, 1000] ms",
            ),
            (
                "delay_ms",
                self.delay_ms,
                (0.0..=MAX_DELAY_MS).contains(&self.delay_ms),
                "must be in [0, 100] ms",
            ),
            (
                "rate_n_per_s",
                rate,
                rate > 0.0,
                "must be > 0 N/s (leave it out for no limit)",
            ),
        ];
        for (key, value, ok, rule) in rules {
            if !(value.is_finite() && ok) {
                return Err(ActuatorError { key, value, rule });
            }
        }
        Ok(())
    }
}

/// One actuator stepped at the plant's step: commanded force in, applied
/// force out. Holds its delay line inline, so a step never allocates.
#[derive(Debug, Clone)]
pub struct Actuator {
    /// exp(−dt/τ); 0 when τ = 0.
    lag: f64,
    /// d in whole plant steps.
    delay_steps: usize,
    /// R·dt, the largest change of one step [N]; `None` is unlimited.
    max_step_n: Option<f64>,
    min_n: f64,
    max_n: f64,
    /// The commands of the last [`DELAY_LINE_LEN`] steps, c_{n−1} at `next - 1`.
    line: Box<[f64; DELAY_LINE_LEN]>,
    next: usize,
    /// Steps taken, n: the commands before the first are 0.
    steps: u64,
    applied_n: f64,
}

impl Actuator {
    /// The actuator `params` at plant step `dt_s`, inside [`min_n`, `max_n`].
    pub fn new(
        params: &ActuatorParams,
        dt_s: f64,
        min_n: f64,
        max_n: f64,
    ) -> Result<Self, ActuatorError> {
        params.validate()?;
        if !(dt_s.is_finite() && (0.05e-3..=10e-3).contains(&dt_s)) {
            return Err(ActuatorError {
                key: "dt_s",
                value: dt_s,
                rule: "the plant step must be in [0.05, 10] ms",
            });
        }
        if !(min_n.is_finite() && max_n.is_finite() && min_n <= max_n) {
            return Err(ActuatorError {
                key: "actuator_max",
                value: max_n,
                rule: "the limits must be finite, min <= max",
            });
        }
        let tau_s = params.tau_ms * 1e-3;
        let lag = if tau_s > 0.0 {
            (-dt_s / tau_s).exp()
        } else {
            0.0
        };
        let delay_steps = (params.delay_ms * 1e-3 / dt_s).round() as usize;
        Ok(Self {
            lag,
            delay_steps: delay_steps.min(DELAY_LINE_LEN - 1),
            max_step_n: params.rate_n_per_s.map(|r| r * dt_s),
            min_n,
            max_n,
            line: Box::new([0.0; DELAY_LINE_LEN]),
            next: 0,
            steps: 0,
            applied_n: 0.0,
        })
    }

    /// The ideal actuator without limits: a_n = c_n for every finite
    /// command.
    pub fn ideal() -> Self {
        Self {
            lag: 0.0,
            delay_steps: 0,
            max_step_n: None,
            min_n: f64::MIN,
            max_n: f64::MAX,
            line: Box::new([0.0; DELAY_LINE_LEN]),
            next: 0,
            steps: 0,
            applied_n: 0.0,
        }
    }

    /// d as the whole plant steps it is applied in.
    pub fn delay_steps(&self) -> usize {
        self.delay_steps
    }

    /// a of the last step (0 before the first).
    pub fn applied_n(&self) -> f64 {
        self.applied_n
    }

    /// a_n if `commanded_n` were c_n, without taking the step: the force a
    /// sample at t_n reports while the command of its step may still change
    /// (a lockstep device waits for the answer to the sample).
    pub fn peek(&self, commanded_n: f64) -> f64 {
        self.applied_after(self.target_n(commanded_n))
    }

    /// One plant step: the command c_n of this step in, a_n out.
    pub fn step(&mut self, commanded_n: f64) -> f64 {
        let applied_n = self.peek(commanded_n);
        self.line[self.next] = commanded_n;
        self.next = (self.next + 1) % DELAY_LINE_LEN;
        self.steps += 1;
        self.applied_n = applied_n;
        applied_n
    }

    /// c at t_n − d: `commanded_n` itself without delay, 0 before the first
    /// command.
    fn target_n(&self, commanded_n: f64) -> f64 {
        let d = self.delay_steps;
        if d == 0 {
            commanded_n
        } else if self.steps >= d as u64 {
            self.line[(self.next + DELAY_LINE_LEN - d) % DELAY_LINE_LEN]
        } else {
            0.0
        }
    }

    /// The lag, the rate limit and the limits from a_{n−1} towards `target_n`.
    fn applied_after(&self, target_n: f64) -> f64 {
        let previous_n = self.applied_n;
        let lagged_n = if self.lag > 0.0 {
            target_n + (previous_n - target_n) * self.lag
        } else {
            target_n
        };
        // With no rate limit the lagged force is taken as it is: the plant
        // of the ideal actuator feels clamp(c_n) to the last bit.
        let limited_n = match self.max_step_n {
            Some(max_step_n) => previous_n + (lagged_n - previous_n).clamp(-max_step_n, max_step_n),
            None => lagged_n,
        };
        // A NaN command is no force: the device never hands one on, and
        // the lag must not carry it into every later step.
        if limited_n.is_nan() {
            0.0f64.clamp(self.min_n, self.max_n)
        } else {
            limited_n.clamp(self.min_n, self.max_n)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const DT_S: f64 = 0.25e-3;

    fn actuator(preset: ActuatorPreset) -> Actuator {
        Actuator::new(&preset.params(), DT_S, 0.0, 1500.0).unwrap()
    }

    #[test]
    fn the_ideal_actuator_applies_the_clamped_command_of_its_own_step() {
        let mut a = actuator(ActuatorPreset::Ideal);
        for (i, c) in [0.1, 0.3, 1499.9, 2000.0, -5.0, 731.123456789, 0.7]
            .into_iter()
            .enumerate()
        {
            assert_eq!(
                a.step(c).to_bits(),
                c.clamp(0.0, 1500.0).to_bits(),
                "step {i}"
            );
        }
    }

    #[test]
    fn the_delay_holds_the_force_back_by_whole_plant_steps() {
        let params = ActuatorParams {
            delay_ms: 5.0,
            ..ActuatorParams::IDEAL
        };
        let mut a = Actuator::new(&params, DT_S, 0.0, 1500.0).unwrap();
        assert_eq!(a.delay_steps(), 20);
        let applied: Vec<f64> = (0..40).map(|n| a.step(n as f64)).collect();
        for (n, a_n) in applied.iter().enumerate() {
            let want = if n >= 20 { (n - 20) as f64 } else { 0.0 };
            assert_eq!(*a_n, want, "step {n}");
        }
    }

    #[test]
    fn a_peek_is_the_step_it_would_take() {
        let mut a = actuator(ActuatorPreset::Slow);
        for n in 0..2000 {
            let commanded_n = if n % 300 < 150 { 1200.0 } else { 100.0 };
            let peeked_n = a.peek(commanded_n);
            assert_eq!(a.peek(commanded_n).to_bits(), peeked_n.to_bits());
            assert_eq!(
                a.step(commanded_n).to_bits(),
                peeked_n.to_bits(),
                "step {n}"
            );
        }
    }

    #[test]
    fn the_lag_rises_as_a_first_order_step_response() {
        let params = ActuatorParams {
            tau_ms: 20.0,
            ..ActuatorParams::IDEAL
        };
        let mut a = Actuator::new(&params, DT_S, 0.0, 1500.0).unwrap();
        let steps_per_tau = (20e-3 / DT_S) as usize;
        let mut applied_n = 0.0;
        for _ in 0..steps_per_tau {
            applied_n = a.step(1000.0);
        }
        // One time constant: 1 − e⁻¹ of the step.
        let want_n = 1000.0 * (1.0 - (-1.0f64).exp());
        assert!((applied_n - want_n).abs() < 1e-9, "{applied_n} vs {want_n}");
    }

    #[test]
    fn the_rate_limit_bounds_every_step() {
        for preset in [ActuatorPreset::Bowden, ActuatorPreset::Slow] {
            let rate = preset.params().rate_n_per_s.unwrap();
            let mut a = actuator(preset);
            let mut previous_n = 0.0;
            for n in 0..4000 {
                let commanded_n = if (n / 400) % 2 == 0 { 1500.0 } else { 0.0 };
                let applied_n = a.step(commanded_n);
                assert!(
                    (applied_n - previous_n).abs() <= rate * DT_S * (1.0 + 1e-12),
                    "{preset:?} step {n}: {previous_n} -> {applied_n}"
                );
                assert!((0.0..=1500.0).contains(&applied_n));
                previous_n = applied_n;
            }
        }
    }

    #[test]
    fn a_command_that_is_not_a_number_applies_no_force_and_leaves_no_trace() {
        let mut a = actuator(ActuatorPreset::Bowden);
        for _ in 0..100 {
            a.step(f64::NAN);
        }
        assert_eq!(a.applied_n(), 0.0);
        for _ in 0..4000 {
            a.step(500.0);
        }
        assert!((a.applied_n() - 500.0).abs() < 1e-6, "{}", a.applied_n());
    }

    #[test]
    fn settings_outside_the_law_are_refused_naming_the_key() {
        let cases = [
            (
                "tau_ms",
                ActuatorParams {
                    tau_ms: -1.0,
                    ..ActuatorParams::IDEAL
                },
            ),
            (
                "tau_ms",
                ActuatorParams {
                    tau_ms: f64::NAN,
                    ..ActuatorParams::IDEAL
                },
            ),
            (
                "delay_ms",
                ActuatorParams {
                    delay_ms: 101.0,
                    ..ActuatorParams::IDEAL
                },
            ),
            (
                "rate_n_per_s",
                ActuatorParams {
                    rate_n_per_s: Some(0.0),
                    ..ActuatorParams::IDEAL
                },
            ),
            (
                "rate_n_per_s",
                ActuatorParams {
                    rate_n_per_s: Some(f64::INFINITY),
                    ..ActuatorParams::IDEAL
                },
            ),
        ];
        for (key, params) in cases {
            let error = Actuator::new(&params, DT_S, 0.0, 1500.0).unwrap_err();
            assert_eq!(error.key, key, "{params:?}");
        }
        assert_eq!(
            Actuator::new(&ActuatorParams::IDEAL, 0.0, 0.0, 1500.0)
                .unwrap_err()
                .key,
            "dt_s"
        );
        assert_eq!(
            Actuator::new(&ActuatorParams::IDEAL, DT_S, 10.0, 0.0)
                .unwrap_err()
                .key,
            "actuator_max"
        );
    }

    #[test]
    fn presets_are_named_as_the_spec_names_them() {
        for preset in ActuatorPreset::ALL {
            assert_eq!(preset.as_str().parse::<ActuatorPreset>(), Ok(preset));
            assert!(preset.params().validate().is_ok());
        }
        assert!(ActuatorPreset::Ideal.params().is_ideal());
        assert!("fast".parse::<ActuatorPreset>().is_err());
    }
}
