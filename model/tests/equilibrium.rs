//! The static equilibrium is a rest state of the integrated model, not only of
//! the equations: with no excitation the plant must not creep away from it.

use model::{Model, Params};

#[test]
fn equilibrium_stays_at_rest_for_ten_seconds_without_excitation() {
    let model = Model::new(&Params::default());
    let rest = model.static_equilibrium();
    let mut state = rest;
    let steps = (10.0 / model.dt_s()).round() as usize;
    let mut worst_m = 0.0f64;
    for _ in 0..steps {
        state = model.rk4_step(&state, 0.0, 0.0, model.dt_s());
        worst_m = worst_m
            .max((state.fiber_length_m - rest.fiber_length_m).abs())
            .max((state.mtu_length_m - rest.mtu_length_m).abs());
    }
    assert!(worst_m < 1e-6, "drifted {worst_m:e} m from rest");
    assert!(state.activation.abs() < 1e-12);
    assert!(state.mtu_velocity_mps.abs() < 1e-6);
}

#[test]
fn a_lighter_plant_rests_at_its_own_equilibrium() {
    let model = Model::new(&Params::default()).with_mass(28.0);
    let rest = model.static_equilibrium();
    let expected_n = 28.0 * 9.81 * 3.0;
    let f = model.tendon_force_of(&rest);
    assert!((f - expected_n).abs() < 1e-6 * expected_n, "F_T = {f} N");
    let mut state = rest;
    for _ in 0..4000 {
        state = model.rk4_step(&state, 0.0, 0.0, model.dt_s());
    }
    assert!((state.mtu_length_m - rest.mtu_length_m).abs() < 1e-6);
}
