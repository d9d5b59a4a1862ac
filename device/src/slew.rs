//! The device's limit on how fast the force it hands the actuator may grow:
//! a safety layer of its own, below tendond, so that no command (a
//! controller fault's step from 0 to the limit, the first command after a
//! loss) reaches the person faster than `rate_n_per_s` (COVR's "limit
//! physical interaction energy").
//!
//! Only growth away from zero is limited. A force falls to any smaller
//! magnitude at once, so zero, the safe state, is never delayed: a refused
//! command still applies zero in the same sample, and the ramp after a
//! loss keeps its own pace. A change of sign passes through zero and grows
//! from there.
//!
//! The limit is judged between distinct times: asked twice at one time (a
//! lockstep device asks before and after its tick's answer), it grows from
//! the force it handed at the time before, so the second answer is what
//! one answer at that time would have been.
#![forbid(unsafe_code)]

/// The growth limit and the force it handed last.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SlewLimiter {
    rate_n_per_s: f64,
    /// The force handed at the last time before the newest one, and that time.
    base: (f64, u64),
    /// The force handed at the newest time, and that time.
    newest: (f64, u64),
    limited: bool,
    /// Whether it was asked yet: the first ask starts from zero force at
    /// its own time, whenever that is on the device's clock.
    started: bool,
}

impl SlewLimiter {
    /// A limiter of `rate_n_per_s` (`f64::INFINITY`: no limit), starting at
    /// zero force.
    pub fn new(rate_n_per_s: f64) -> Self {
        Self {
            rate_n_per_s,
            base: (0.0, 0),
            newest: (0.0, 0),
            limited: false,
            started: false,
        }
    }

    pub fn rate_n_per_s(&self) -> f64 {
        self.rate_n_per_s
    }

    /// Whether the newest force handed was less than its target.
    pub fn limited(&self) -> bool {
        self.limited
    }

    /// The force to hand the actuator at `device_ns` for `target_n`.
    /// A target that is not a number gives zero.
    pub fn limit(&mut self, target_n: f64, device_ns: u64) -> f64 {
        let target_n = if target_n.is_finite() { target_n } else { 0.0 };
        if !self.started {
            self.started = true;
            self.base = (0.0, device_ns);
            self.newest = (0.0, device_ns);
        }
        if device_ns > self.newest.1 {
            self.base = self.newest;
        }
        let (from_n, from_ns) = self.base;
        let dt_s = device_ns.saturating_sub(from_ns) as f64 * 1e-9;
        let grown = if target_n.signum() == from_n.signum() {
            from_n.abs()
        } else {
            0.0
        };
        // rate × dt is +inf for an unlimited rate: `min` then takes the
        // target (and 0 · inf, at dt 0, is not asked).
        let room = if self.rate_n_per_s.is_infinite() {
            f64::INFINITY
        } else {
            grown + self.rate_n_per_s * dt_s
        };
        let out = if target_n.abs() <= room {
            target_n
        } else {
            room.copysign(target_n)
        };
        self.limited = out != target_n;
        self.newest = (out, device_ns);
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MS: u64 = 1_000_000;

    #[test]
    fn a_step_grows_at_the_rate_and_falls_at_once() {
        let mut s = SlewLimiter::new(10_000.0);
        assert_eq!(s.limit(0.0, 0), 0.0);
        // 0 → 1500 N: 10 N a millisecond.
        let grown: Vec<f64> = (1..=3).map(|n| s.limit(1500.0, n * MS)).collect();
        for (n, f) in grown.iter().enumerate() {
            assert!((f - 10.0 * (n + 1) as f64).abs() < 1e-9, "{grown:?}");
        }
        assert!(s.limited());
        // Reaching it takes 150 ms, then it holds.
        let at = (4..=200)
            .map(|n| s.limit(1500.0, n * MS))
            .collect::<Vec<_>>();
        assert_eq!(at.iter().position(|&f| f == 1500.0), Some(150 - 4));
        assert!(!s.limited());
        // Zero at once.
        assert_eq!(s.limit(0.0, 201 * MS), 0.0);
        assert!(!s.limited());
    }

    #[test]
    fn the_first_ask_starts_from_zero_at_its_own_time() {
        // A live link's clock is CLOCK_MONOTONIC, far from zero: a command
        // that arrived before the first ask still starts from zero.
        let mut s = SlewLimiter::new(10_000.0);
        let t0 = 5_000_000 * MS;
        assert_eq!(s.limit(1500.0, t0), 0.0);
        assert!((s.limit(1500.0, t0 + MS) - 10.0).abs() < 1e-9);
    }

    #[test]
    fn asked_twice_at_one_time_it_grows_from_the_time_before() {
        let mut s = SlewLimiter::new(10_000.0);
        s.limit(0.0, 0);
        assert_eq!(s.limit(0.0, MS), 0.0);
        // A lockstep device: before its tick's answer, then after it.
        assert!((s.limit(1500.0, MS) - 10.0).abs() < 1e-9);
        assert!((s.limit(1500.0, MS) - 10.0).abs() < 1e-9);
        assert!((s.limit(1500.0, 2 * MS) - 20.0).abs() < 1e-9);
    }

    #[test]
    fn a_change_of_sign_passes_through_zero_and_no_limit_is_none() {
        let mut s = SlewLimiter::new(10_000.0);
        s.limit(0.0, 0);
        for n in 1..=100 {
            s.limit(500.0, n * MS);
        }
        assert_eq!(s.limit(500.0, 101 * MS), 500.0);
        assert!((s.limit(-500.0, 102 * MS) + 10.0).abs() < 1e-9);
        let mut free = SlewLimiter::new(f64::INFINITY);
        assert_eq!(free.limit(1500.0, 0), 1500.0);
        assert!(!free.limited());
    }
}
