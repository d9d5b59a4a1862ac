//! The cost of predicting the excitation from the measured envelope alone:
//! one ZOH period of work, i.e. ten 1 kHz samples observed and one
//! prediction of u over `horizon_max` (150 ms) at the controller's
//! `predictor_dt_s` (1.25 ms by default: 121 values), for each predictor, on a varying, noisy person
//! (amplitude_cv 0.1, period_cv 0.05, emg_noise 0.05). Target: at most 20 µs
//! per update. The mass estimate's cost per sample is measured beside it.
//!
//! `cargo bench -p bench --bench excitation`

use control::{ExcitationPredictor, ExcitationPredictorKind, MassEstimator};
use criterion::{Criterion, criterion_group, criterion_main};
use model::person::{Person, PersonConfig, Variation};
use model::{HalfSine, Model, Params};
use std::hint::black_box;
use std::time::{Duration, Instant};

const SAMPLE_S: f64 = 0.001;
const SAMPLES_PER_ZOH: usize = 10;
const HORIZON_S: f64 = 0.15;
const STREAM_S: f64 = 120.0;

fn varying_person() -> PersonConfig {
    PersonConfig::varying(1.0, 0.4, Variation::hard(7))
}

/// (t, m(t)) at 1 kHz over the whole stream, drawn once beforehand.
fn measured_stream() -> Vec<(f64, f64)> {
    let mut person = Person::new(&varying_person()).expect("a valid person");
    (0..(STREAM_S / SAMPLE_S) as usize)
        .map(|k| {
            let t = k as f64 * SAMPLE_S;
            (t, person.measured_excitation_at(t))
        })
        .collect()
}

/// Per ZOH period: observe its ten samples, then predict the horizon.
fn one_period_per_iteration(
    kind: ExcitationPredictorKind,
    stream: &[(f64, f64)],
    iters: u64,
) -> Duration {
    let prior = HalfSine::new(1.0, 0.4);
    let mut predictor = ExcitationPredictor::new(kind, prior);
    let predictor_dt_s = control::ControllerConfig::default().predictor_dt_s;
    let mut predicted = vec![0.0; (HORIZON_S / predictor_dt_s).round() as usize + 1];
    // Three seconds of history first, so every iteration sees a hopping person.
    let warm_up = (3.0 / SAMPLE_S) as usize;
    for &(t, m) in &stream[..warm_up] {
        predictor.observe(t, m);
    }
    let mut at = warm_up;
    let mut elapsed = Duration::ZERO;
    for _ in 0..iters {
        if at + SAMPLES_PER_ZOH > stream.len() {
            predictor.reset();
            for &(t, m) in &stream[..warm_up] {
                predictor.observe(t, m);
            }
            at = warm_up;
        }
        let started = Instant::now();
        for &(t, m) in &stream[at..at + SAMPLES_PER_ZOH] {
            predictor.observe(t, black_box(m));
        }
        let t0 = stream[at + SAMPLES_PER_ZOH - 1].0;
        predictor.predict(t0, predictor_dt_s, &mut predicted);
        elapsed += started.elapsed();
        black_box(&predicted);
        at += SAMPLES_PER_ZOH;
    }
    elapsed
}

/// One stance sample of the mass estimate (eq. 6b), along a hopping trajectory.
fn mass_estimate_per_sample(c: &mut Criterion) {
    let model = Model::new(&Params::default());
    let excitation = HalfSine::new(1.0, 0.4);
    let mut s = model.static_equilibrium();
    let steps_per_sample = (SAMPLE_S / model.dt_s()).round() as usize;
    let samples: Vec<(f64, f64, f64)> = (0..4000)
        .map(|k| {
            for i in 0..steps_per_sample {
                let t = (k * steps_per_sample + i) as f64 * model.dt_s();
                s = model.rk4_step(&s, excitation.at(t), 0.0, model.dt_s());
            }
            (
                k as f64 * SAMPLE_S,
                s.mtu_velocity_mps,
                model.tendon_force_of(&s),
            )
        })
        .collect();
    c.bench_function("mass_estimate/observe_one_sample", |b| {
        b.iter_custom(|iters| {
            let mut estimator = MassEstimator::new(&model);
            let mut elapsed = Duration::ZERO;
            for i in 0..iters as usize {
                let (t, v, f) = samples[i % samples.len()];
                let t = t + (i / samples.len()) as f64 * 4.0;
                let started = Instant::now();
                estimator.observe(t, black_box(v), black_box(f), 0.0);
                elapsed += started.elapsed();
            }
            black_box(estimator.estimate_kg());
            elapsed
        })
    });
}

fn bench_excitation(c: &mut Criterion) {
    let stream = measured_stream();
    for kind in ExcitationPredictorKind::ALL.iter().copied() {
        c.bench_function(
            &format!("excitation_predictor/{}/one_zoh_period", kind.as_str()),
            |b| b.iter_custom(|iters| one_period_per_iteration(kind, &stream, iters)),
        );
    }
    mass_estimate_per_sample(c);
}

criterion_group!(benches, bench_excitation);
criterion_main!(benches);
