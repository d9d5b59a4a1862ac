//! The model's cost on the control path: one RK4 step of the plant form, and
//! a 150 ms rollout of it at the plant's step (600 steps of 0.25 ms). The
//! controller's predictor takes 1.25 ms steps (120, `predictor_dt_s`); its
//! cost is the control bench's "prediction" phase.
//! Target: at most 100 ns per RK4 step.
//!
//! Besides criterion's step of one mid-hop state (its tendon in the linear
//! region), it prints the mean step along a hopping trajectory, that mean by
//! the tendon's region at each step's start (the toe puts an exp on the
//! first stage's critical path; the later stages take a series from it),
//! and one step from each of the hop's states taken independently.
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
fn ns_per_step_on_a_trajectory(model: &Model, hop: &[f64]) -> f64 {
    let mut s = model.static_equilibrium();
    let mut best = f64::MAX;
    for _ in 0..500 {
        let started = Instant::now();
        for &u in hop {
            s = model.rk4_step(black_box(&s), u, 0.0, model.dt_s());
        }
        best = best.min(started.elapsed().as_secs_f64() * 1e9 / hop.len() as f64);
    }
    black_box(s);
    best
}

/// Where a state's tendon is on its force-strain curve: the toe's exp is on
/// the first stage's critical path, the linear region's multiply-add is not.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum TendonRegion {
    Slack,
    Toe,
    Linear,
}

impl TendonRegion {
    fn of(model: &Model, s: &PlantState) -> Self {
        let strain = model.outputs(s).tendon_strain;
        if strain <= 0.0 {
            Self::Slack
        } else if strain < model.tendon().toe_strain {
            Self::Toe
        } else {
            Self::Linear
        }
    }
}

/// The states of one settled hop, each with its excitation.
fn states_of_one_hop(model: &Model, hop: &[f64]) -> Vec<(PlantState, f64)> {
    let mut s = model.static_equilibrium();
    for _ in 0..5 {
        for &u in hop {
            s = model.rk4_step(&s, u, 0.0, model.dt_s());
        }
    }
    hop.iter()
        .map(|&u| {
            let state = (s, u);
            s = model.rk4_step(&s, u, 0.0, model.dt_s());
            state
        })
        .collect()
}

/// The same trajectory by the tendon's region at each step's start: every
/// run of steps in one region timed from its first state (best of many),
/// then (ns per step, steps) per region.
fn ns_per_step_by_region(
    model: &Model,
    states: &[(PlantState, f64)],
) -> Vec<(TendonRegion, f64, usize)> {
    let mut totals: Vec<(TendonRegion, f64, usize)> = Vec::new();
    let mut start = 0;
    while start < states.len() {
        let region = TendonRegion::of(model, &states[start].0);
        let mut end = start + 1;
        while end < states.len() && TendonRegion::of(model, &states[end].0) == region {
            end += 1;
        }
        let run = &states[start..end];
        let mut best = f64::MAX;
        for _ in 0..500 {
            let mut s = run[0].0;
            let started = Instant::now();
            for &(_, u) in run {
                s = model.rk4_step(black_box(&s), u, 0.0, model.dt_s());
            }
            best = best.min(started.elapsed().as_secs_f64() * 1e9);
            black_box(s);
        }
        match totals.iter_mut().find(|(r, _, _)| *r == region) {
            Some(total) => {
                total.1 += best;
                total.2 += run.len();
            }
            None => totals.push((region, best, run.len())),
        }
        start = end;
    }
    totals
        .into_iter()
        .map(|(region, ns, steps)| (region, ns / steps as f64, steps))
        .collect()
}

/// One step from each of the hop's states, the steps independent of each
/// other (the processor may overlap them, as criterion's one-state bench).
fn ns_per_independent_step(model: &Model, states: &[(PlantState, f64)]) -> f64 {
    let mut best = f64::MAX;
    for _ in 0..500 {
        let started = Instant::now();
        for (s, u) in states {
            black_box(model.rk4_step(black_box(s), *u, 0.0, model.dt_s()));
        }
        best = best.min(started.elapsed().as_secs_f64() * 1e9 / states.len() as f64);
    }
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
    let hop: Vec<f64> = (0..(excitation.period_s / model.dt_s()).round() as usize)
        .map(|k| excitation.at(k as f64 * model.dt_s()))
        .collect();
    let ns = ns_per_step_on_a_trajectory(&model, &hop);
    println!("ns per RK4 step: {ns:.1} (hopping trajectory A = 1, T = 0.4 s; target <= 100)");
    let states = states_of_one_hop(&model, &hop);
    for (region, ns, steps) in ns_per_step_by_region(&model, &states) {
        println!(
            "  tendon {region:?} at the step's start: {ns:.1} ns per step ({steps} of the hop's {} steps)",
            states.len()
        );
    }
    let ns = ns_per_independent_step(&model, &states);
    println!("  one step from each of the hop's states, independent steps: {ns:.1} ns");
}

criterion_group!(benches, bench_model);
criterion_main!(benches);
