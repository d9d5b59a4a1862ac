//! The RK4 step's cost on the bench's hopping trajectory, and its distance to
//! the textbook RK4 of `plant_derivative`, without the bench's long build.
//!
//! `cargo run --release -p model --example rk4_timing [-- --dump FILE | --compare FILE]`
//!
//! `--dump` writes the states of a set of trajectories (bit patterns, one
//! line per step) and `--compare` reports the largest relative difference of
//! the current build's states to such a file, so that two builds of the step
//! can be compared state by state.

use model::{ForceVelocity, HalfSine, Model, Params, PlantState};
use std::hint::black_box;
use std::time::Instant;

/// Textbook RK4 on the exact derivative.
fn plain_rk4(m: &Model, s: &PlantState, u: f64, f: f64, h: f64) -> PlantState {
    let add = |s: &PlantState, k: &PlantState, c: f64| PlantState {
        activation: s.activation + c * k.activation,
        fiber_length_m: s.fiber_length_m + c * k.fiber_length_m,
        mtu_length_m: s.mtu_length_m + c * k.mtu_length_m,
        mtu_velocity_mps: s.mtu_velocity_mps + c * k.mtu_velocity_mps,
    };
    let k1 = m.plant_derivative(s, u, f);
    let k2 = m.plant_derivative(&add(s, &k1, 0.5 * h), u, f);
    let k3 = m.plant_derivative(&add(s, &k2, 0.5 * h), u, f);
    let k4 = m.plant_derivative(&add(s, &k3, h), u, f);
    let mut next = add(s, &k1, h / 6.0);
    next = add(&next, &k2, h / 3.0);
    next = add(&next, &k3, h / 3.0);
    next = add(&next, &k4, h / 6.0);
    next.fiber_length_m = next.fiber_length_m.max(m.min_fiber_length_m());
    next
}

/// As the bench's `ns_per_step_on_a_trajectory`: best of 500 runs of one hop.
fn ns_per_step(model: &Model, excitation: &HalfSine) -> f64 {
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

fn components(s: &PlantState) -> [f64; 4] {
    [
        s.activation,
        s.fiber_length_m,
        s.mtu_length_m,
        s.mtu_velocity_mps,
    ]
}

/// |a − b| relative to the component's scale over the run (a velocity crosses zero).
fn relative(a: f64, b: f64, scale: f64) -> f64 {
    (a - b).abs() / b.abs().max(scale)
}

/// The models and inputs of the check: the fast-step test's set, and a heavy
/// hopper whose tendon goes slack.
fn cases() -> Vec<(Model, f64, f64, f64)> {
    let linear = Model::new(&Params::default());
    let models = [
        linear.clone(),
        linear.clone().with_mass(25.0),
        linear.clone().with_mass(60.0),
        linear.clone().with_force_velocity(ForceVelocity::DeGroote),
    ];
    let mut cases = Vec::new();
    for m in &models {
        for (a, t, f) in [
            (1.0, 0.4, 0.0),
            (0.05, 0.25, 0.0),
            (0.7, 0.9, 0.0),
            (1.0, 0.25, 1500.0),
            (1.0, 0.4, -800.0),
        ] {
            cases.push((m.clone(), a, t, f));
        }
    }
    cases
}

/// Every state of every case's trajectory (ten periods), and the worst
/// one-step difference to the textbook RK4 from the same state.
fn trajectories() -> (Vec<[f64; 4]>, f64) {
    let mut states = Vec::new();
    let mut worst_step = 0.0f64;
    for (m, a, t, f) in cases() {
        let excitation = HalfSine::new(a, t);
        let mut s = m.static_equilibrium();
        for k in 0..(10.0 * t / m.dt_s()) as usize {
            let u = excitation.at(k as f64 * m.dt_s());
            let plain = plain_rk4(&m, &s, u, f, m.dt_s());
            let next = m.rk4_step(&s, u, f, m.dt_s());
            let scales = [1e-3, 1e-3, 1e-3, 1e-3];
            for ((x, y), scale) in components(&next)
                .into_iter()
                .zip(components(&plain))
                .zip(scales)
            {
                worst_step = worst_step.max(relative(x, y, scale));
            }
            s = next;
            states.push(components(&s));
        }
    }
    (states, worst_step)
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let (states, worst_step) = trajectories();
    println!("worst one-step relative difference to textbook RK4: {worst_step:e}");
    match args.get(1).map(String::as_str) {
        Some("--dump") => {
            let text: String = states
                .iter()
                .map(|s| {
                    s.iter()
                        .map(|x| format!("{:016x}", x.to_bits()))
                        .collect::<Vec<_>>()
                        .join(" ")
                        + "\n"
                })
                .collect();
            if let Err(e) = std::fs::write(&args[2], text) {
                eprintln!("cannot write {}: {e}", args[2]);
            }
        }
        Some("--compare") => {
            let text = std::fs::read_to_string(&args[2]).unwrap_or_default();
            let old: Vec<[f64; 4]> = text
                .lines()
                .map(|line| {
                    let mut out = [f64::NAN; 4];
                    for (o, word) in out.iter_mut().zip(line.split(' ')) {
                        *o = u64::from_str_radix(word, 16).map_or(f64::NAN, f64::from_bits);
                    }
                    out
                })
                .collect();
            let mut worst = [0.0f64; 4];
            for (new, old) in states.iter().zip(&old) {
                for i in 0..4 {
                    worst[i] = worst[i].max(relative(new[i], old[i], 1e-3));
                }
            }
            println!(
                "{} of {} states compared; worst relative difference per component {worst:?}",
                old.len().min(states.len()),
                states.len()
            );
        }
        _ => {}
    }
    let model = Model::new(&Params::default());
    let excitation = HalfSine::new(1.0, 0.4);
    let mut runs: Vec<f64> = (0..7).map(|_| ns_per_step(&model, &excitation)).collect();
    runs.sort_by(f64::total_cmp);
    println!(
        "ns per RK4 step (best of 500 hops, 7 runs): median {:.1}, min {:.1}, max {:.1}",
        runs[3], runs[0], runs[6]
    );
}
