//! The controller's own activation, integrated from the measured excitation
//! with the model's activation dynamics (Thelen 2003, MODEL.md): a device
//! never measures the true activation.

use model::Model;

/// Sub-step of the integration: RK4 is stable and within 1e-6 of the
/// plant's 0.25 ms at the fastest time constant (τ_deact / 2 = 7.5 ms).
const MAX_STEP_S: f64 = 0.0005;
/// A gap longer than this, or time going back, is a new run.
const MAX_GAP_S: f64 = 1.0;

/// a(t) from the measured m(t), held between samples.
#[derive(Debug, Clone, Copy, Default)]
pub struct MeasuredActivation {
    /// (time, activation, the excitation measured then).
    last: Option<(f64, f64, f64)>,
}

impl MeasuredActivation {
    pub fn reset(&mut self) {
        self.last = None;
    }

    /// Advances to a sample at `t_s` with measured excitation `m`; returns a(t).
    pub fn observe(&mut self, model: &Model, t_s: f64, measured_excitation: f64) -> f64 {
        let m = measured_excitation.clamp(0.0, 1.0);
        let a = match self.last {
            Some((t, a, m_held)) if t_s >= t && t_s - t <= MAX_GAP_S => {
                advance(model, a, m_held, t_s - t)
            }
            // The person is taken at rest at the first sample: a = 0 there is
            // the static equilibrium of MODEL.md, and a wrong guess decays
            // within τ_act.
            _ => 0.0,
        };
        self.last = Some((t_s, a, m));
        a
    }

    /// a at `t_s` without consuming a sample (the excitation held since the last one).
    pub fn at(&self, model: &Model, t_s: f64) -> f64 {
        match self.last {
            Some((t, a, m_held)) if t_s >= t && t_s - t <= MAX_GAP_S => {
                advance(model, a, m_held, t_s - t)
            }
            Some((_, a, _)) => a,
            None => 0.0,
        }
    }
}

fn advance(model: &Model, mut a: f64, u: f64, duration_s: f64) -> f64 {
    let steps = (duration_s / MAX_STEP_S).ceil().max(1.0) as usize;
    let h = duration_s / steps as f64;
    if h <= 0.0 {
        return a;
    }
    for _ in 0..steps {
        a = rk4_step(model, u, a, h);
    }
    a.clamp(0.0, 1.0)
}

/// One RK4 step of the activation dynamics over `h` with `u` held.
#[inline]
pub(super) fn rk4_step(model: &Model, u: f64, a: f64, h: f64) -> f64 {
    let k1 = model.activation_rate(u, a);
    let k2 = model.activation_rate(u, a + 0.5 * h * k1);
    let k3 = model.activation_rate(u, a + 0.5 * h * k2);
    let k4 = model.activation_rate(u, a + h * k3);
    a + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
}
