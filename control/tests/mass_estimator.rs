//! The body-mass estimate from the samples alone: exact and noisy samples,
//! flight phases, sparse samples, and its bounds.

use control::MassEstimator;
use model::{HalfSine, Model, Params};

/// (t, L̇_MT, F_T, F_ac) every millisecond of an open-loop hopping run of
/// a plant of `mass_kg`, with a steady actuator force during stance.
fn hopping_samples(mass_kg: f64, duration_s: f64) -> Vec<(f64, f64, f64, f64)> {
    let plant = Model::new(&Params::default()).with_mass(mass_kg);
    let excitation = HalfSine::new(1.0, 0.4);
    let mut s = plant.static_equilibrium();
    let dt = plant.dt_s();
    let mut samples = Vec::new();
    let mut actuator_n = 0.0;
    for k in 0..(duration_s / dt).round() as usize {
        let t = k as f64 * dt;
        let tendon_n = plant.tendon_force_of(&s);
        if k % 4 == 0 {
            samples.push((t, s.mtu_velocity_mps, tendon_n, actuator_n));
            // The next interval's force: some assistance in stance, changed every 10 ms.
            if k % 40 == 0 {
                actuator_n = if tendon_n > 2000.0 { 300.0 } else { 0.0 };
            }
        }
        s = plant.rk4_step(&s, excitation.at(t), actuator_n, dt);
    }
    // A sample reports the force applied over the interval that ends at it.
    for i in (1..samples.len()).rev() {
        samples[i].3 = samples[i - 1].3;
    }
    samples
}

fn estimator(configured_kg: f64) -> MassEstimator {
    MassEstimator::new(&Model::new(&Params::default()).with_mass(configured_kg))
}

/// A reproducible standard normal draw from an index (Box–Muller on a hash).
fn normal(i: usize, stream: u64) -> f64 {
    let hash = |x: u64| {
        let mut z = x.wrapping_add(0x9e37_79b9_7f4a_7c15);
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    };
    let u1 = hash(2 * i as u64 + (stream << 40)).max(1e-300);
    let u2 = hash(2 * i as u64 + 1 + (stream << 40));
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

#[test]
fn exact_samples_give_the_plant_mass() {
    for plant_kg in [21.0, 35.0, 49.0] {
        let mut e = estimator(35.0);
        for (t, v, f, a) in hopping_samples(plant_kg, 3.0) {
            e.observe(t, v, f, a);
        }
        let error = (e.estimate_kg() - plant_kg).abs() / plant_kg;
        assert!(error < 0.01, "{plant_kg} kg: {}", e.estimate_kg());
        assert!(e.accepted_windows() > 500);
    }
}

#[test]
fn noisy_samples_give_the_plant_mass_within_five_percent() {
    let plant_kg = 49.0;
    let mut e = estimator(35.0);
    for (i, (t, v, f, a)) in hopping_samples(plant_kg, 6.0).into_iter().enumerate() {
        e.observe(t, v + 2e-4 * normal(i, 1), f + 10.0 * normal(i, 2), a);
    }
    let error = (e.estimate_kg() - plant_kg).abs() / plant_kg;
    assert!(error < 0.05, "{}", e.estimate_kg());
}

#[test]
fn flight_and_decision_only_samples_leave_the_configured_mass() {
    // Flight: a slack tendon and no actuator carry no information on the mass.
    let mut e = estimator(35.0);
    for k in 0..2000 {
        let t = k as f64 * 1e-3;
        e.observe(t, -9.81 / 3.0 * t, 0.0, 0.0);
    }
    assert_eq!(e.estimate_kg(), 35.0);
    assert_eq!(e.accepted_windows(), 0);
    // Samples 10 ms apart are too coarse to difference.
    let mut e = estimator(35.0);
    for (t, v, f, a) in hopping_samples(49.0, 3.0).into_iter().step_by(10) {
        e.observe(t, v, f, a);
    }
    assert_eq!(e.estimate_kg(), 35.0);
}

#[test]
fn the_estimate_is_bounded_and_survives_bad_samples() {
    let mut e = estimator(35.0);
    // A body that accelerates against gravity with no force would be massless;
    // one that does not move under a large force would be infinitely heavy.
    for k in 0..3000 {
        let t = k as f64 * 1e-3;
        e.observe(t, 50.0 * t, 3000.0, 0.0);
    }
    assert!(e.estimate_kg() >= 17.5 && e.estimate_kg() <= 70.0);
    let mut e = estimator(35.0);
    for k in 0..3000 {
        let t = k as f64 * 1e-3;
        e.observe(t, 3.27 * t, 3000.0, 0.0);
    }
    assert!(e.estimate_kg() >= 17.5 && e.estimate_kg() <= 70.0);
    // Non-finite samples break the window and change nothing.
    let mut e = estimator(35.0);
    for (i, (t, v, f, a)) in hopping_samples(35.0, 2.0).into_iter().enumerate() {
        let v = if i % 7 == 0 { f64::NAN } else { v };
        e.observe(t, v, f, a);
    }
    assert!((e.estimate_kg() - 35.0).abs() < 0.5 && e.estimate_kg().is_finite());
}
