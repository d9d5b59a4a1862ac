//! What the controller believes the person's excitation will be over its
//! horizon: one of the three sources of PERSON.md's table, holding only
//! that source's state. The shell feeds it what is new (a sample, the
//! oracle's hops, a profile); `expected` turns it into the excitation at
//! every predictor step and the activation the prediction starts from.

use model::person::{Hop, MAX_COMING_HOPS};
use model::{HalfSine, Model};

use super::{ExcitationPredictor, MeasuredActivation};
use crate::config::{ActivationSource, ExcitationSource};
use crate::{ControllerConfig, ExpectedExcitation, Measurement};

/// The excitation belief: the half sine expected (the configured one, or
/// the newest profile the shell told) scaled by 1 + d, and the live
/// source's own state.
#[derive(Debug, Clone)]
pub struct ExcitationBelief {
    /// For `configured`, the excitation expected; for the others, the
    /// profile reported and the scale applied to what they expect.
    expected: ExpectedExcitation,
    source: Source,
}

#[derive(Debug, Clone)]
enum Source {
    /// The true coming hops, as the shell told them.
    Oracle {
        hops: [Hop; MAX_COMING_HOPS],
        count: usize,
        believed: BelievedActivation,
    },
    /// The fixed half sine.
    Configured { believed: BelievedActivation },
    /// Predicted from the measured excitation, the activation integrated from it.
    Predicted {
        predictor: ExcitationPredictor,
        activation: MeasuredActivation,
    },
}

/// (time, activation) of the controller's own activation, integrated from
/// the excitation it expects (`activation_source = believed`).
type BelievedActivation = Option<(f64, f64)>;

impl ExcitationBelief {
    /// The belief of `config.excitation_source`, expecting `profile`.
    pub fn new(config: &ControllerConfig, profile: HalfSine) -> Self {
        let source = match config.excitation_source {
            ExcitationSource::Oracle => Source::Oracle {
                hops: [Hop::default(); MAX_COMING_HOPS],
                count: 0,
                believed: None,
            },
            ExcitationSource::Configured => Source::Configured { believed: None },
            ExcitationSource::Predicted => Source::Predicted {
                predictor: ExcitationPredictor::new(config.excitation_predictor, profile),
                activation: MeasuredActivation::default(),
            },
        };
        Self {
            expected: ExpectedExcitation {
                profile,
                excitation_belief_scale: 1.0 + config.excitation_belief,
            },
            source,
        }
    }

    /// The half sine expected (configured, or the newest profile told).
    pub fn profile(&self) -> HalfSine {
        self.expected.profile
    }

    /// A profile the shell told.
    pub fn set_profile(&mut self, profile: HalfSine) {
        self.expected.profile = profile;
    }

    /// The coming hops, for the `oracle` source (at most MAX_COMING_HOPS
    /// are kept); the other sources do not listen to them.
    pub fn set_oracle_hops(&mut self, told: &[Hop]) {
        if let Source::Oracle { hops, count, .. } = &mut self.source {
            *count = told.len().min(MAX_COMING_HOPS);
            hops[..*count].copy_from_slice(&told[..*count]);
        }
    }

    /// One measured sample, for the `predicted` source.
    pub fn observe(&mut self, model: &Model, t_s: f64, measured_excitation: f64) {
        if let Source::Predicted {
            predictor,
            activation,
        } = &mut self.source
        {
            predictor.observe(t_s, measured_excitation);
            activation.observe(model, t_s, measured_excitation);
        }
    }

    /// Forgets what the samples taught (a new plant, a restart); the
    /// oracle's hops and the profile stay until the shell tells others.
    pub fn reset(&mut self) {
        match &mut self.source {
            Source::Oracle { believed, .. } | Source::Configured { believed } => *believed = None,
            Source::Predicted {
                predictor,
                activation,
            } => {
                predictor.reset();
                activation.reset();
            }
        }
    }

    /// Takes over what `old` learnt of the person, where both hold the
    /// same kind of state (`same_predictor`: both predict by one method).
    pub fn take_over_from(&mut self, old: &mut ExcitationBelief, same_predictor: bool) {
        self.expected.profile = old.expected.profile;
        match (&mut self.source, &mut old.source) {
            (
                Source::Predicted {
                    predictor,
                    activation,
                },
                Source::Predicted {
                    predictor: old_predictor,
                    activation: old_activation,
                },
            ) => {
                if same_predictor {
                    std::mem::swap(predictor, old_predictor);
                }
                std::mem::swap(activation, old_activation);
            }
            (
                Source::Oracle {
                    hops,
                    count,
                    believed,
                },
                Source::Oracle {
                    hops: old_hops,
                    count: old_count,
                    believed: old_believed,
                },
            ) => {
                (*hops, *count, *believed) = (*old_hops, *old_count, *old_believed);
            }
            (Source::Oracle { believed, .. }, Source::Configured { believed: old })
            | (Source::Configured { believed }, Source::Oracle { believed: old, .. })
            | (Source::Configured { believed }, Source::Configured { believed: old }) => {
                *believed = *old;
            }
            _ => {}
        }
    }

    /// Fills `out[i]` with the excitation expected at t0 + i·dt (t0 the
    /// observation's time) and returns the activation the prediction
    /// starts from.
    pub fn expected(
        &mut self,
        model: &Model,
        observation: &Measurement,
        activation_source: ActivationSource,
        dt_s: f64,
        out: &mut [f64],
    ) -> f64 {
        let t0 = observation.time_s;
        let scale = self.expected.excitation_belief_scale;
        if let Source::Predicted {
            predictor,
            activation,
        } = &self.source
        {
            predictor.predict(t0, dt_s, out);
            out.iter_mut().for_each(|u| *u *= scale);
            return activation.at(model, t0);
        }
        for (i, u) in out.iter_mut().enumerate() {
            *u = self.at(t0 + i as f64 * dt_s);
        }
        match activation_source {
            ActivationSource::Observed => observation.activation,
            ActivationSource::Believed => self.believed_activation_at(model, observation, dt_s),
        }
    }

    /// u the `oracle` or `configured` source expects at `t_s`.
    fn at(&self, t_s: f64) -> f64 {
        match &self.source {
            Source::Oracle { hops, count, .. } => {
                self.expected.excitation_belief_scale
                    * hops[..*count]
                        .iter()
                        .map(|h| h.excitation_at(t_s))
                        .sum::<f64>()
            }
            _ => self.expected.at(t_s),
        }
    }

    /// Advances the controller's own activation to the observation's time with
    /// the excitation it expects (RK4 at the predictor's step, as the plant does).
    fn believed_activation_at(
        &mut self,
        model: &Model,
        observation: &Measurement,
        dt_s: f64,
    ) -> f64 {
        let last = match &self.source {
            Source::Oracle { believed, .. } | Source::Configured { believed } => *believed,
            Source::Predicted { .. } => return observation.activation,
        };
        let (t_last, mut a) = match last {
            // A time going back or a gap of over a second is a new run: start from the sample.
            Some((t, a)) if observation.time_s >= t - 1e-9 && observation.time_s - t <= 1.0 => {
                (t, a)
            }
            _ => (observation.time_s, observation.activation.clamp(0.0, 1.0)),
        };
        let dt = dt_s;
        let steps = ((observation.time_s - t_last) / dt).round() as usize;
        for k in 0..steps {
            let u = self.at(t_last + k as f64 * dt);
            let k1 = model.activation_rate(u, a);
            let k2 = model.activation_rate(u, a + 0.5 * dt * k1);
            let k3 = model.activation_rate(u, a + 0.5 * dt * k2);
            let k4 = model.activation_rate(u, a + dt * k3);
            a = a + dt / 6.0 * k1 + dt / 3.0 * k2 + dt / 3.0 * k3 + dt / 6.0 * k4;
        }
        if let Source::Oracle { believed, .. } | Source::Configured { believed } = &mut self.source
        {
            *believed = Some((t_last + steps as f64 * dt, a));
        }
        a
    }
}
