//! The tendon force predictor (the paper's Fig. 2c): the inner model run
//! forward from the observed state over horizon_max with the expected
//! excitation and no actuator force. The question it answers is "would the
//! tendon exceed the threshold unaided?".

use crate::Observation;
use model::{HalfSine, Model};

/// The excitation the controller expects: (1 + d)·u of the paper's eq. (11).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ExpectedExcitation {
    pub profile: HalfSine,
    /// 1 + d.
    pub scale: f64,
}

impl ExpectedExcitation {
    #[inline]
    pub fn at(&self, t_s: f64) -> f64 {
        self.scale * self.profile.at(t_s)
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
    pub fn peak_n(&self) -> f64 {
        self.tendon_force_n[self.peak_index]
    }

    pub fn peak_after_s(&self) -> f64 {
        self.peak_index as f64 * self.dt_s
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
}

impl TendonForcePredictor {
    /// A predictor over `horizon_s` with RK4 steps of `dt_s`.
    pub fn new(model: Model, horizon_s: f64, dt_s: f64) -> Self {
        let steps = (horizon_s / dt_s).round() as usize;
        Self {
            model,
            prediction: Prediction {
                dt_s,
                tendon_force_n: vec![0.0; steps + 1],
                activation: vec![0.0; steps + 1],
                peak_index: 0,
            },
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
        observation: &Observation,
        excitation: &ExpectedExcitation,
    ) -> &Prediction {
        let (t0, dt) = (observation.t_s, self.prediction.dt_s);
        self.predict_with(observation, |k| excitation.at(t0 + k as f64 * dt))
    }

    /// Predicts F_T and a from the observation, unassisted, with the
    /// excitation given at every predictor step from now (`excitation[k]`
    /// holds over step k; at least as many values as steps).
    pub fn predict_tendon_force_from(
        &mut self,
        observation: &Observation,
        excitation: &[f64],
    ) -> &Prediction {
        self.predict_with(observation, |k| excitation[k])
    }

    /// Changes the model's body mass (the running estimate).
    pub fn set_mass_kg(&mut self, mass_kg: f64) {
        self.model.set_mass_kg(mass_kg);
    }

    /// Steps of the prediction (values of `tendon_force_n` less one).
    pub fn steps(&self) -> usize {
        self.prediction.tendon_force_n.len() - 1
    }

    fn predict_with(
        &mut self,
        observation: &Observation,
        excitation_at_step: impl Fn(usize) -> f64,
    ) -> &Prediction {
        let m = &self.model;
        let p = &mut self.prediction;
        let mut state = m.plant_state_of(
            &model::ForceState {
                tendon_force_n: observation.tendon_force_n,
                mtu_length_m: observation.mtu_length_m,
                mtu_velocity_mps: observation.mtu_velocity_mps,
            },
            observation.activation.clamp(0.0, 1.0),
        );
        p.tendon_force_n[0] = observation.tendon_force_n.max(0.0);
        p.activation[0] = state.activation;
        p.peak_index = 0;
        for k in 1..p.tendon_force_n.len() {
            state = m.rk4_step(&state, excitation_at_step(k - 1), 0.0, p.dt_s);
            let force = m.tendon_force_of(&state);
            p.tendon_force_n[k] = force;
            p.activation[k] = state.activation;
            if force > p.tendon_force_n[p.peak_index] {
                p.peak_index = k;
            }
        }
        p
    }
}
