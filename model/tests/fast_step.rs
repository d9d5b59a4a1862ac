//! `rk4_step` takes its later stages' fibre curves, fibre projection and
//! tendon toe from expansions at the step's start (see `expansion.rs` and
//! `stage_near.rs`) for speed; it must stay the classic RK4 of
//! `plant_derivative` to far better than the reference tolerance.

use model::{ForceVelocity, HalfSine, Model, Params, PlantState};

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

fn worst_relative_force_difference(
    m: &Model,
    (amplitude, period_s, f_ac): (f64, f64, f64),
    h: f64,
) -> f64 {
    let excitation = HalfSine::new(amplitude, period_s);
    let (mut fast, mut plain) = (m.static_equilibrium(), m.static_equilibrium());
    let mut worst = 0.0f64;
    for k in 0..(10.0 * period_s / h) as usize {
        let u = excitation.at(k as f64 * h);
        fast = m.rk4_step(&fast, u, f_ac, h);
        plain = plain_rk4(m, &plain, u, f_ac, h);
        let (a, b) = (m.tendon_force_of(&fast), m.tendon_force_of(&plain));
        // Relative to the force scale, so that a slack tendon (0 N) compares too.
        worst = worst.max((a - b).abs() / b.abs().max(100.0));
    }
    worst
}

/// The predictor's and the NMPC rollout's step, and its bound: there f_PE's
/// expansion (5e-10 of the exponential per stage) reaches 1.5e-9 over ten
/// slow hops, the same with or without the projection and toe series.
const COARSE_STEP_S: f64 = 1.25e-3;
const COARSE_STEP_BOUND: f64 = 5e-9;

#[test]
fn the_fast_step_is_the_classic_rk4_to_1e9() {
    let linear = Model::new(&Params::default());
    let models = [
        linear.clone(),
        linear.clone().with_mass(25.0),
        linear.clone().with_force_velocity(ForceVelocity::DeGroote),
    ];
    for m in &models {
        for (a, t, f) in [
            (1.0, 0.4, 0.0),
            (0.05, 0.25, 0.0),
            (0.7, 0.9, 0.0),
            (1.0, 0.25, 1500.0),
        ] {
            for (h, bound) in [(m.dt_s(), 1e-9), (COARSE_STEP_S, COARSE_STEP_BOUND)] {
                let worst = worst_relative_force_difference(m, (a, t, f), h);
                assert!(
                    worst < bound,
                    "h = {h} s, A = {a}, T = {t}, F_ac = {f}: {worst:e}"
                );
            }
        }
    }
}
