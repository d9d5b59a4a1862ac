//! The model's cost on the control path: one RK4 step of the plant form, and
//! a 150 ms rollout of it at the plant's step (600 steps of 0.25 ms). The
//! controller's predictor takes 1.25 ms steps (120, `predictor_dt_s`); its
//! cost is the control bench's "prediction" phase.
//! Target: at most 100 ns per RK4 step.
//!
//! `cargo bench -p bench --bench model`

use criterion::{Criterion, criterion_group, criterion_main};
use model::{HalfSine, Model, Params, PlantState};
use std::hint::black_box;
use std::time::Instant;

/// A mid-hop state (A = 1, T = 0.4 s, t = 0.5 s): the tendon is taut and the
/// muscle active, so every curve and branch of a typical step is exercised.
fn mid_hop_state(model: &Model, excitation: &HalfSine) -> PlantState {
    let mut s = model.static_equilibrium();
    for k in 0..2000 {
        s = model.rk4_step(
            &s,
            excitation.at(k as f64 * model.dt_s()),
            0.0,
            model.dt_s(),
        );
    }
    s
}

/// 150 ms of the plant from `s` with the excitation the controller expects
/// (sampled once per step beforehand), returning the peak tendon force.
fn rollout_150ms(model: &Model, excitation: &[f64], s: &PlantState) -> f64 {
    let mut s = *s;
    let mut peak_n = 0.0f64;
    for &u in excitation {
        s = model.rk4_step(&s, u, 0.0, model.dt_s());
        peak_n = peak_n.max(model.tendon_force_of(&s));
    }
    peak_n
}

/// Nanoseconds per step along a hopping trajectory, each step from the last
/// one's result as the plant and the predictor run it: the best of many short
/// runs, so that other processes on a shared machine do not count.
fn ns_per_step_on_a_trajectory(model: &Model, excitation: &HalfSine) -> f64 {
    let hop: Vec<f64> = (0..1600)
        .map(|k| excitation.at(k as f64 * model.dt_s()))
        .collect();
    let mut s = model.static_equilibrium();
    let mut best = f64::MAX;
    for _ in 0..500 {
        let started = Instant::now();
        for &u in &hop {
            s = model.rk4_step(black_box(&s), u, 0.0, model.dt_s());
        }
        best = best.min(started.elapsed().as_secs_f64() * 1e9 / hop.len() as f64);
    }
    black_box(s);
    best
}

fn bench_model(c: &mut Criterion) {
    let model = Model::new(&Params::default());
    let excitation = HalfSine::new(1.0, 0.4);
    let state = mid_hop_state(&model, &excitation);
    let u = excitation.at(0.5);
    let horizon: Vec<f64> = (0..600)
        .map(|k| excitation.at(0.5 + k as f64 * model.dt_s()))
        .collect();

    c.bench_function("rk4_step", |b| {
        b.iter(|| {
            model.rk4_step(
                black_box(&state),
                black_box(u),
                black_box(0.0),
                model.dt_s(),
            )
        })
    });
    c.bench_function("plant_rollout_150ms_600_steps", |b| {
        b.iter(|| rollout_150ms(&model, black_box(&horizon), black_box(&state)))
    });
    let ns = ns_per_step_on_a_trajectory(&model, &excitation);
    println!("ns per RK4 step: {ns:.1} (hopping trajectory A = 1, T = 0.4 s; target <= 100)");
}

criterion_group!(benches, bench_model);
criterion_main!(benches);
