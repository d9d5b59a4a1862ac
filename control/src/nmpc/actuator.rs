//! The actuator the NMPC believes in (DEVICE.md's law without its clamps):
//! through stage j the applied force a(s), s ∈ [0, T] after the stage's
//! start, is affine in the stage's a_j (the applied force at its start), the
//! previous command u_{j−1} and the stage's own u_j. The target is u_{j−1}
//! until the delay d has passed and u_j after it, and a follows the target
//! with the time constant τ:
//!
//! ```text
//! s <  d:  a(s) = u_{j−1} + (a_j − u_{j−1}) e^{−s/τ}
//! s >= d:  a(s) = u_j + (a(d) − u_j) e^{−(s−d)/τ}
//! ```
//!
//! With τ = 0 and d = 0 every coefficient is (0, 0, 1) exactly: a = u_j, the
//! ideal actuator, and the QP is the one without an actuator state.
//!
//! The rate limit R holds wherever the law is linear if the step of the
//! target at s = d is at most R·max(τ, T): the rate (target − a)/τ is
//! largest right after the step and decays. With τ < T the law saturates
//! for less than a period instead.

use model::ActuatorParams;

/// The coefficients (a_j, u_{j−1}, u_j) of a(s).
pub type ActuatorCoefficients = [f64; 3];

/// a(s) at the points a stage needs, the same for every stage.
#[derive(Debug, Clone)]
pub struct StageActuator {
    /// a at s = q·h/2, q = 0..=2M: the collocation points (q even) and the
    /// Hermite–Simpson midpoints (q odd) of the stage's M intervals.
    points: Vec<ActuatorCoefficients>,
    /// a at the midpoints of the rollout's steps of `rollout_step_s`.
    rollout: Vec<ActuatorCoefficients>,
    /// a(T): the next stage's a_{j+1}.
    end: ActuatorCoefficients,
    /// a(d), where the target steps from u_{j−1} to u_j.
    at_step: ActuatorCoefficients,
    /// R·max(τ, T) [N]: the largest step of the target; `None` is unlimited.
    max_target_step_n: Option<f64>,
    ideal: bool,
}

impl StageActuator {
    /// The stage of `zoh_s` with `collocation_per_zoh` intervals and a
    /// rollout of `rollout_steps` equal steps per stage. `params` must be
    /// valid with d < T (`ControllerConfig::validate`).
    pub fn new(
        params: &ActuatorParams,
        zoh_s: f64,
        collocation_per_zoh: usize,
        rollout_steps: usize,
    ) -> Self {
        let tau_s = params.tau_ms * 1e-3;
        let delay_s = params.delay_ms * 1e-3;
        let at = |s: f64| coefficients(tau_s, delay_s, s);
        let h = zoh_s / collocation_per_zoh as f64;
        let step = zoh_s / rollout_steps as f64;
        Self {
            points: (0..=2 * collocation_per_zoh)
                .map(|q| at(0.5 * h * q as f64))
                .collect(),
            rollout: (0..rollout_steps)
                .map(|k| at(step * (k as f64 + 0.5)))
                .collect(),
            end: at(zoh_s),
            at_step: at(delay_s),
            max_target_step_n: params.rate_n_per_s.map(|r| r * tau_s.max(zoh_s)),
            ideal: params.is_ideal(),
        }
    }

    pub fn is_ideal(&self) -> bool {
        self.ideal
    }

    /// a at the left point, midpoint and right point of the stage's interval `q`.
    pub fn interval(&self, q: usize) -> [ActuatorCoefficients; 3] {
        [
            self.points[2 * q],
            self.points[2 * q + 1],
            self.points[2 * q + 2],
        ]
    }

    /// a over rollout step `k` of the stage (at its midpoint).
    pub fn rollout(&self, k: usize) -> ActuatorCoefficients {
        self.rollout[k]
    }

    pub fn end(&self) -> ActuatorCoefficients {
        self.end
    }

    pub fn at_step(&self) -> ActuatorCoefficients {
        self.at_step
    }

    pub fn max_target_step_n(&self) -> Option<f64> {
        self.max_target_step_n
    }
}

/// The force of `c` for (a_j, u_{j−1}, u_j) = `stage`.
pub fn force_n(c: &ActuatorCoefficients, stage: [f64; 3]) -> f64 {
    c[0] * stage[0] + c[1] * stage[1] + c[2] * stage[2]
}

/// a(s) of the module's law as coefficients of (a_j, u_{j−1}, u_j).
fn coefficients(tau_s: f64, delay_s: f64, s: f64) -> ActuatorCoefficients {
    let decay = |t: f64| if tau_s > 0.0 { (-t / tau_s).exp() } else { 0.0 };
    if s < delay_s {
        let e = decay(s);
        [e, 1.0 - e, 0.0]
    } else {
        let (e_d, e) = (decay(delay_s), decay(s - delay_s));
        [e_d * e, (1.0 - e_d) * e, 1.0 - e]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use model::Actuator;

    const DT_S: f64 = 0.25e-3;

    #[test]
    fn the_ideal_actuator_is_the_stage_command_exactly() {
        let stage = StageActuator::new(&ActuatorParams::IDEAL, 0.01, 2, 8);
        assert!(stage.is_ideal());
        for q in 0..2 {
            assert_eq!(stage.interval(q), [[0.0, 0.0, 1.0]; 3]);
        }
        assert_eq!(stage.end(), [0.0, 0.0, 1.0]);
        assert_eq!(stage.rollout(3), [0.0, 0.0, 1.0]);
        assert_eq!(stage.max_target_step_n(), None);
    }

    /// The coefficients reproduce the simulated device's actuator stepped
    /// at the plant step through three stages of held commands.
    #[test]
    fn the_stage_law_is_the_devices_actuator() {
        for preset in [model::ActuatorPreset::Bowden, model::ActuatorPreset::Slow] {
            let params = ActuatorParams {
                rate_n_per_s: None,
                ..preset.params()
            };
            let zoh_s = 0.01;
            let stage = StageActuator::new(&params, zoh_s, 2, 8);
            let mut device = Actuator::new(&params, DT_S, 0.0, 1500.0).unwrap();
            let commands = [300.0, 120.0, 800.0, 500.0];
            let per_stage = (zoh_s / DT_S).round() as usize;
            // Before the first stage the device has been commanded 300 N.
            for _ in 0..per_stage {
                device.step(commands[0]);
            }
            for j in 1..commands.len() {
                let (a_j, previous) = (device.applied_n(), commands[j - 1]);
                let vars = [a_j, previous, commands[j]];
                for n in 1..=per_stage {
                    let applied = device.step(commands[j]);
                    let s = n as f64 * DT_S;
                    let c = coefficients(params.tau_ms * 1e-3, params.delay_ms * 1e-3, s);
                    assert!(
                        (force_n(&c, vars) - applied).abs() < 1e-9,
                        "{preset:?} stage {j} at {s} s: {} against {applied}",
                        force_n(&c, vars)
                    );
                }
                assert!((force_n(&stage.end(), vars) - device.applied_n()).abs() < 1e-9);
            }
        }
    }
}
