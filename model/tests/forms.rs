//! The plant form [a, L_M, L_MT, L̇_MT] and the paper's force form
//! [F_T, L_MT, L̇_MT] are one model while the tendon is taut: integrated side by
//! side along a hop, they must give the same trajectory.

use model::{ForceState, HalfSine, Model, Params};

/// RK4 on the force form. Activation is an input of the force form; the plant
/// run supplies it at the start, middle and end of the step, where RK4 samples it.
fn force_rk4(model: &Model, x: &ForceState<f64>, activation: [f64; 3], h: f64) -> ForceState<f64> {
    let add = |x: &ForceState<f64>, k: &ForceState<f64>, c: f64| {
        ForceState::from_array(std::array::from_fn(|i| {
            x.to_array()[i] + c * k.to_array()[i]
        }))
    };
    let [start, middle, end] = activation;
    let k1 = model.force_derivative(x, start, 0.0);
    let k2 = model.force_derivative(&add(x, &k1, 0.5 * h), middle, 0.0);
    let k3 = model.force_derivative(&add(x, &k2, 0.5 * h), middle, 0.0);
    let k4 = model.force_derivative(&add(x, &k3, h), end, 0.0);
    ForceState::from_array(std::array::from_fn(|i| {
        x.to_array()[i]
            + h / 6.0
                * (k1.to_array()[i]
                    + 2.0 * k2.to_array()[i]
                    + 2.0 * k3.to_array()[i]
                    + k4.to_array()[i])
    }))
}

#[test]
fn plant_and_force_forms_agree_along_a_hop() {
    let model = Model::new(&Params::default());
    let excitation = HalfSine::new(1.0, 0.4);
    let dt = model.dt_s();
    let mut plant = model.static_equilibrium();
    let mut force = model.force_state_of(&plant);
    let (mut worst_force_n, mut worst_length_m, mut worst_velocity_mps) = (0.0f64, 0.0f64, 0.0f64);
    // Two hops: the second reaches the highest forces of the run.
    for k in 0..(0.8 / dt).round() as usize {
        let t = k as f64 * dt;
        let u = excitation.at(t);
        let next = model.rk4_step(&plant, u, 0.0, dt);
        let middle = model.rk4_step(&plant, u, 0.0, 0.5 * dt).activation;
        force = force_rk4(
            &model,
            &force,
            [plant.activation, middle, next.activation],
            dt,
        );
        plant = next;
        let tendon_force_n = model.tendon_force_of(&plant);
        assert!(tendon_force_n > 0.0, "the tendon went slack at t = {t} s");
        worst_force_n = worst_force_n.max((force.tendon_force_n - tendon_force_n).abs());
        worst_length_m = worst_length_m.max((force.mtu_length_m - plant.mtu_length_m).abs());
        worst_velocity_mps =
            worst_velocity_mps.max((force.mtu_velocity_mps - plant.mtu_velocity_mps).abs());
    }
    // Measured: 4e-4 N, 9e-10 m, 1.3e-8 m/s; the margins leave room for
    // rounding changes, not for a different model.
    assert!(
        worst_force_n < 1e-2,
        "F_T differs by up to {worst_force_n} N"
    );
    assert!(
        worst_length_m < 1e-8,
        "L_MT differs by up to {worst_length_m} m"
    );
    assert!(
        worst_velocity_mps < 1e-6,
        "V differs by up to {worst_velocity_mps} m/s"
    );
}

#[test]
fn force_state_round_trips_through_the_plant_state() {
    let model = Model::new(&Params::default());
    let excitation = HalfSine::new(0.8, 0.5);
    let mut plant = model.static_equilibrium();
    for k in 0..2000 {
        plant = model.rk4_step(
            &plant,
            excitation.at(k as f64 * model.dt_s()),
            0.0,
            model.dt_s(),
        );
        if k % 100 == 0 {
            let back = model.plant_state_of(&model.force_state_of(&plant), plant.activation);
            assert!(
                (back.fiber_length_m - plant.fiber_length_m).abs() < 1e-12,
                "{back:?} {plant:?}"
            );
        }
    }
}
