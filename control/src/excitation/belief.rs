//! What the controller believes the person's excitation will be over its
//! horizon: one of the three sources of PERSON.md's table, holding only
//! that source's state. The shell feeds it what is new (a sample, the
//! oracle's hops, a profile); `expected` turns it into the excitation at
//! every predictor step and the activation the prediction starts from.

use model::person::{Hop, MAX_COMING_HOPS};
use model::{HalfSine, Model};

use super::activation::rk4_step;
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
    /// Predicted from the measured excitation, the activation integrated
    /// from it; both see each sample at the time the muscle had it.
    Predicted {
        predictor: ExcitationPredictor,
        activation: MeasuredActivation,
        emg_delay_s: f64,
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
                emg_delay_s: config.emg_delay_ms * 1e-3,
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
            emg_delay_s,
        } = &mut self.source
        {
            let muscle_s = t_s - *emg_delay_s;
            predictor.observe(muscle_s, measured_excitation);
            activation.observe(model, muscle_s, measured_excitation);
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
                ..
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
                    ..
                },
                Source::Predicted {
                    predictor: old_predictor,
                    activation: old_activation,
                    ..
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
            emg_delay_s,
        } = &self.source
        {
            predictor.predict(t0, dt_s, out);
            out.iter_mut().for_each(|u| *u *= scale);
            let delay = Delay {
                emg_delay_s: *emg_delay_s,
                dt_s,
                scale,
            };
            return delay.activation_at(model, predictor, activation, t0);
        }
        for (i, u) in out.iter_mut().enumerate() {
            *u = self.at(t0 + i as f64 * dt_s);
        }
        match activation_source {
            ActivationSource::Observed => observation.activation,
            ActivationSource::Believed => self.believed_activation_at(model, observation, dt_s),
        }
    }

    /// For the `predicted` source, fills `out` as `expected` does but with
    /// the next hop's onset `late_fraction` of a period later than
    /// expected; false (and `out` unspecified) where no such onset lies in
    /// the span, or for the other sources, which know when hops begin.
    pub fn expected_late_onset(
        &self,
        t0_s: f64,
        dt_s: f64,
        late_fraction: f64,
        out: &mut [f64],
    ) -> bool {
        let Source::Predicted { predictor, .. } = &self.source else {
            return false;
        };
        let late_s = late_fraction * predictor.period_s();
        if !predictor.predict_with_late_onset(t0_s, dt_s, out, late_s) {
            return false;
        }
        let scale = self.expected.excitation_belief_scale;
        out.iter_mut().for_each(|u| *u *= scale);
        true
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

/// Predictor steps handed to the predictor at once while the activation is
/// run over the EMG delay (a stack buffer: no allocation per update).
const DELAY_CHUNK: usize = 32;

/// The run of the `predicted` source's activation over the EMG delay, on
/// the excitation predicted (scaled by the belief) at the predictor's step.
struct Delay {
    emg_delay_s: f64,
    dt_s: f64,
    scale: f64,
}

impl Delay {
    /// a(t0): the activation integrated from the samples, which reach
    /// t0 − delay, then run forward to t0 on the excitation predicted over
    /// the delay (RK4, the excitation held over each step as the plant
    /// holds it).
    fn activation_at(
        &self,
        model: &Model,
        predictor: &ExcitationPredictor,
        activation: &MeasuredActivation,
        t0_s: f64,
    ) -> f64 {
        if self.emg_delay_s <= 0.0 || self.dt_s <= 0.0 {
            return activation.at(model, t0_s);
        }
        let start_s = t0_s - self.emg_delay_s;
        let mut a = activation.at(model, start_s);
        let steps = ((self.emg_delay_s / self.dt_s).round() as usize).max(1);
        let h = self.emg_delay_s / steps as f64;
        let mut chunk = [0.0; DELAY_CHUNK];
        let mut done = 0;
        while done < steps {
            let n = (steps - done).min(DELAY_CHUNK);
            predictor.predict(start_s + done as f64 * h, h, &mut chunk[..n]);
            for &predicted in &chunk[..n] {
                let u = (predicted * self.scale).clamp(0.0, 1.0);
                a = rk4_step(model, u, a, h).clamp(0.0, 1.0);
            }
            done += n;
        }
        a
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use model::Params;

    const DT_S: f64 = 0.00125;
    const DELAY_S: f64 = 0.04;

    /// u(t) of a person hopping at A 1, T 0.5 s.
    fn u(t_s: f64) -> f64 {
        HalfSine::new(1.0, 0.5).at(t_s)
    }

    /// The predicted belief after 3 s of samples that report u 40 ms late,
    /// with `emg_delay_ms` configured: the RMS error of the expected
    /// excitation over the next 150 ms and the largest error of the
    /// activation, against the true ones, at every 10 ms of the last 0.5 s.
    fn errors(emg_delay_ms: f64) -> (f64, f64) {
        let model = Model::new(&Params::default());
        let config = ControllerConfig {
            excitation_source: ExcitationSource::Predicted,
            emg_delay_ms,
            ..ControllerConfig::default()
        };
        let mut belief = ExcitationBelief::new(&config, HalfSine::new(1.0, 0.5));
        let (mut a_true, mut activation_error) = (0.0, 0.0f64);
        let (mut squares, mut count) = (0.0, 0);
        let mut out = [0.0; 120];
        for k in 0..3000 {
            let t_s = k as f64 * 1e-3;
            for j in 0..4 {
                // The true activation at the plant's 0.25 ms (Euler is ample here).
                a_true += 0.25e-3 * model.activation_rate(u(t_s + j as f64 * 0.25e-3), a_true);
            }
            belief.observe(&model, t_s, u(t_s - DELAY_S));
            if k >= 2500 && k % 10 == 0 {
                let observation = Measurement {
                    time_s: t_s,
                    ..Measurement::default()
                };
                let a = belief.expected(
                    &model,
                    &observation,
                    ActivationSource::Observed,
                    DT_S,
                    &mut out,
                );
                for (i, expected) in out.iter().enumerate() {
                    squares += (expected - u(t_s + i as f64 * DT_S)).powi(2);
                    count += 1;
                }
                activation_error = activation_error.max((a - a_true).abs());
            }
        }
        ((squares / count as f64).sqrt(), activation_error)
    }

    #[test]
    fn a_configured_emg_delay_is_compensated_in_the_forecast_and_the_activation() {
        let (u_late, a_late) = errors(0.0);
        let (u_on_time, a_on_time) = errors(DELAY_S * 1e3);
        // Ignoring 40 ms of a 0.5 s hop misplaces the forecast (RMS 0.20)
        // and the activation (by up to 0.40); compensated, 0.10 and 0.11.
        assert!(u_late > 0.15 && a_late > 0.3, "{u_late} {a_late}");
        assert!(u_on_time < 0.6 * u_late, "{u_on_time} vs {u_late}");
        assert!(a_on_time < 0.35 * a_late, "{a_on_time} vs {a_late}");
    }
}
