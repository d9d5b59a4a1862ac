//! The tendon force predictor (the paper's Fig. 2c): the inner model run
//! forward from the observed state over horizon_max with the expected
//! excitation and no actuator force. The question it answers is "would the
//! tendon exceed the threshold unaided?".

use crate::Measurement;
use model::{HalfSine, Model};

/// The excitation the controller expects: (1 + d)·u of the paper's eq. (11).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ExpectedExcitation {
    pub profile: HalfSine,
    /// 1 + d.
    pub excitation_belief_scale: f64,
}

impl ExpectedExcitation {
    #[inline]
    pub fn at(&self, t_s: f64) -> f64 {
        self.excitation_belief_scale * self.profile.at(t_s)
    }
}

/// An unassisted prediction, sampled at every predictor step (index 0 = now).
#[derive(Debug, Clone)]
pub struct Prediction {
    pub dt_s: f64,
    pub tendon_force_n: Vec<f64>,
    pub activation: Vec<f64>,
    /// Index of the largest predicted tendon force.
    pub peak_index: usize,
}

impl Prediction {
    /// The largest predicted tendon force, between the samples: the parabola
    /// through the largest sample and its neighbours. A coarse step samples
    /// the peak's top up to half a step away from it; the parabola's vertex
    /// recovers it to the step's own accuracy.
    pub fn peak_n(&self) -> f64 {
        let f = &self.tendon_force_n;
        let i = self.peak_index;
        let sampled = f[i];
        if i == 0 || i + 1 >= f.len() {
            return sampled;
        }
        let (before, after) = (f[i - 1], f[i + 1]);
        let curvature = before - 2.0 * sampled + after;
        if curvature < 0.0 {
            let slope = 0.5 * (after - before);
            sampled - slope * slope / (2.0 * curvature)
        } else {
            sampled
        }
    }

    pub fn peak_after_s(&self) -> f64 {
        self.peak_index as f64 * self.dt_s
    }

    /// F_T of step k, which moves the peak when it is the largest yet.
    #[inline]
    fn record_force(&mut self, k: usize, force_n: f64) {
        self.tendon_force_n[k] = force_n;
        if force_n > self.tendon_force_n[self.peak_index] {
            self.peak_index = k;
        }
    }

    /// Whether every predicted value is finite.
    pub fn is_finite(&self) -> bool {
        self.tendon_force_n.iter().all(|f| f.is_finite())
            && self.activation.iter().all(|a| a.is_finite())
    }
}

/// Integrates the controller's model of the person; its buffers are allocated once.
#[derive(Debug, Clone)]
pub struct TendonForcePredictor {
    model: Model,
    prediction: Prediction,
    /// A second buffer, for a prediction under another forecast that is
    /// kept only if it is the worse one ([`Self::keep_alternative`]).
    alternative: Prediction,
}

impl TendonForcePredictor {
    /// A predictor over `horizon_s` with RK4 steps of `dt_s`.
    pub fn new(model: Model, horizon_s: f64, dt_s: f64) -> Self {
        let steps = (horizon_s / dt_s).round() as usize;
        let prediction = Prediction {
            dt_s,
            tendon_force_n: vec![0.0; steps + 1],
            activation: vec![0.0; steps + 1],
            peak_index: 0,
        };
        Self {
            model,
            alternative: prediction.clone(),
            prediction,
        }
    }

    pub fn model(&self) -> &Model {
        &self.model
    }

    /// The last prediction made.
    pub fn prediction(&self) -> &Prediction {
        &self.prediction
    }

    /// Predicts F_T and a from the observation, unassisted.
    pub fn predict_tendon_force(
        &mut self,
        observation: &Measurement,
        excitation: &ExpectedExcitation,
    ) -> &Prediction {
        let (t0, dt) = (observation.time_s, self.prediction.dt_s);
        let steps = self.steps();
        predict_with(&self.model, &mut self.prediction, observation, |k| {
            (k <= steps).then(|| excitation.at(t0 + k as f64 * dt))
        })
    }

    /// Predicts F_T and a from the observation, unassisted, with the
    /// excitation given at every predictor step from now (`excitation[k]`
    /// holds over step k; at least as many values as steps).
    pub fn predict_tendon_force_from(
        &mut self,
        observation: &Measurement,
        excitation: &[f64],
    ) -> &Prediction {
        predict_with(&self.model, &mut self.prediction, observation, |k| {
            excitation.get(k).copied()
        })
    }

    /// [`Self::predict_tendon_force_from`] into the second buffer: the last
    /// prediction stays the one [`Self::prediction`] returns.
    pub fn predict_alternative_from(
        &mut self,
        observation: &Measurement,
        excitation: &[f64],
    ) -> &Prediction {
        predict_with(&self.model, &mut self.alternative, observation, |k| {
            excitation.get(k).copied()
        })
    }

    /// Makes the last alternative prediction the prediction.
    pub fn keep_alternative(&mut self) {
        std::mem::swap(&mut self.prediction, &mut self.alternative);
    }

    /// Changes the model's body mass (the running estimate).
    pub fn set_mass_kg(&mut self, mass_kg: f64) {
        self.model.set_mass_kg(mass_kg);
    }

    /// Steps of the prediction (values of `tendon_force_n` less one).
    pub fn steps(&self) -> usize {
        self.prediction.tendon_force_n.len() - 1
    }
}

/// The person's excitation reaches the plant held over each of its own
/// steps h; a predictor step of Δt holds one value in their place. The
/// plant's steps start at t, t + h, …, t + Δt − h, so their mean
/// excitation lies (Δt − h)/(2Δt) of the way from u(t) to u(t + Δt) when
/// u is locally linear: holding that value instead of u(t) removes the
/// error of first order in Δt, which is most of a coarse step's error at
/// the peak.
fn held_excitation_weight(m: &Model, dt_s: f64) -> f64 {
    ((dt_s - m.dt_s()) / (2.0 * dt_s)).max(0.0)
}

/// F_T and a from the observation, unassisted, into `p`.
fn predict_with<'p>(
    m: &Model,
    p: &'p mut Prediction,
    observation: &Measurement,
    excitation_at_step: impl Fn(usize) -> Option<f64>,
) -> &'p Prediction {
    let held = held_excitation_weight(m, p.dt_s);
    let mut state = m.plant_state_of(
        &crate::force_state(observation),
        observation.activation.clamp(0.0, 1.0),
    );
    p.tendon_force_n[0] = observation.tendon_force_n.max(0.0);
    p.activation[0] = state.activation;
    p.peak_index = 0;
    let mut u_next = excitation_at_step(0).unwrap_or(0.0);
    let last = p.tendon_force_n.len() - 1;
    for k in 1..=last {
        let u = u_next;
        u_next = excitation_at_step(k).unwrap_or(u);
        // The step from state k − 1 gives F_T of that state on the way.
        let (next, force_before) =
            m.rk4_step_and_tendon_force(&state, u + held * (u_next - u), 0.0, p.dt_s);
        if k >= 2 {
            p.record_force(k - 1, force_before);
        }
        state = next;
        p.activation[k] = state.activation;
    }
    if last >= 1 {
        p.record_force(last, m.tendon_force_of(&state));
    }
    p
}
