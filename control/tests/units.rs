//! Eq. (9), eq. (10) and the predictor, on hand-made inputs.

mod common;

use control::{
    DesiredStrategy, ExpectedExcitation, TendonForcePredictor, choose_horizon,
    desired_force_profile,
};
use model::{HalfSine, Model, Params};

#[test]
fn horizon_is_the_peak_time_clamped_and_floored_to_whole_periods() {
    // eq. (9): ⌊clamp(t*, 100 ms, 150 ms) / 10 ms⌋
    assert_eq!(choose_horizon(0.020, 0.1, 0.15, 0.01), 10);
    assert_eq!(choose_horizon(0.100, 0.1, 0.15, 0.01), 10);
    assert_eq!(choose_horizon(0.1299, 0.1, 0.15, 0.01), 12);
    assert_eq!(choose_horizon(0.130, 0.1, 0.15, 0.01), 13);
    assert_eq!(choose_horizon(0.150, 0.1, 0.15, 0.01), 15);
    assert_eq!(choose_horizon(0.400, 0.1, 0.15, 0.01), 15);
}

#[test]
fn scaled_desired_force_meets_the_threshold_at_the_predicted_peak() {
    // A rise from 2000 N to a 3500 N peak at j = 4, then a fall.
    let predicted = [2000.0, 2500.0, 3000.0, 3300.0, 3500.0, 3200.0, 2800.0];
    let mut desired = [0.0; 7];
    desired_force_profile(&predicted, 3000.0, DesiredStrategy::Scaled, &mut desired);
    // eq. (10): F_k + (F_th − F_k)/(F_max − F_k)·(F_fut − F_k), scale 1000/1500.
    let expected = [
        2000.0,
        2000.0 + 500.0 * 2.0 / 3.0,
        2000.0 + 1000.0 * 2.0 / 3.0,
        2000.0 + 1300.0 * 2.0 / 3.0,
        3000.0,
        3000.0,
        3000.0,
    ];
    for (d, e) in desired.iter().zip(expected) {
        assert!((d - e).abs() < 1e-9, "{desired:?}");
    }
}

#[test]
fn clipped_desired_force_is_the_prediction_capped_at_the_threshold() {
    let predicted = [2000.0, 2900.0, 3100.0, 2950.0];
    let mut desired = [0.0; 4];
    desired_force_profile(&predicted, 3000.0, DesiredStrategy::Clipped, &mut desired);
    assert_eq!(desired, [2000.0, 2900.0, 3000.0, 2950.0]);
}

#[test]
fn a_flat_prediction_asks_for_the_threshold() {
    let predicted = [3100.0, 3100.0, 3100.0];
    let mut desired = [0.0; 3];
    desired_force_profile(&predicted, 3000.0, DesiredStrategy::Scaled, &mut desired);
    assert_eq!(desired, [3000.0; 3]);
}

#[test]
fn the_predictor_equals_an_open_loop_plant_run() {
    let params = Params::default();
    let plant = Model::new(&params);
    let excitation = HalfSine::new(1.0, 0.4);
    // Run the plant to t = 0.5 s, then predict 150 ms and compare with the plant's own future.
    let dt = plant.dt_s();
    let start = (0.5 / dt).round() as usize;
    let state = common::open_loop(&plant, &excitation, start);
    let t0 = start as f64 * dt;
    let mut predictor = TendonForcePredictor::new(plant.clone(), 0.15, dt);
    let prediction = predictor.predict_tendon_force(
        &control::measure_state(
            t0,
            &state,
            plant.tendon_force_of(&state),
            excitation.at(t0),
            0.0,
        ),
        &ExpectedExcitation {
            profile: excitation,
            excitation_belief_scale: 1.0,
        },
    );
    let mut future = state;
    for k in 0..600 {
        future = plant.rk4_step(&future, excitation.at(t0 + k as f64 * dt), 0.0, dt);
        let expected = plant.tendon_force_of(&future);
        let got = prediction.tendon_force_n[k + 1];
        assert!(
            (got - expected).abs() <= 1e-6 * expected.max(1.0),
            "step {k}: predicted {got}, plant {expected}"
        );
    }
}

#[test]
fn the_default_predictor_step_agrees_with_the_plant_at_the_peak() {
    let params = Params::default();
    let plant = Model::new(&params);
    let config = control::ControllerConfig::default();
    assert!(
        config.predictor_dt_s > plant.dt_s(),
        "the default is the coarser step"
    );
    for (amplitude, period_s, t0) in [(1.0, 0.4, 0.5), (1.0, 0.75, 0.8), (0.3, 0.25, 0.3)] {
        let excitation = HalfSine::new(amplitude, period_s);
        let dt = plant.dt_s();
        let mut state = plant.static_equilibrium();
        let start = (t0 / dt).round() as usize;
        for k in 0..start {
            state = plant.rk4_step(&state, excitation.at(k as f64 * dt), 0.0, dt);
        }
        let t_s = start as f64 * dt;
        let observation = control::measure_state(
            t_s,
            &state,
            plant.tendon_force_of(&state),
            excitation.at(t_s),
            0.0,
        );
        let mut predictor = TendonForcePredictor::new(plant.clone(), 0.15, config.predictor_dt_s);
        let expected = ExpectedExcitation {
            profile: excitation,
            excitation_belief_scale: 1.0,
        };
        let coarse = predictor
            .predict_tendon_force(&observation, &expected)
            .clone();
        let mut fine = TendonForcePredictor::new(plant.clone(), 0.15, dt);
        let fine = fine.predict_tendon_force(&observation, &expected);
        let ratio = (config.predictor_dt_s / dt).round() as usize;
        let mut worst = 0.0f64;
        for (j, f) in coarse.tendon_force_n.iter().enumerate() {
            let reference = fine.tendon_force_n[j * ratio];
            worst = worst.max((f - reference).abs() / reference.max(100.0));
        }
        // Largest differences are in fast low-force transients; the peak, which
        // decides the trigger and the horizon, agrees to a tenth of a newton.
        assert!(worst < 0.01, "A={amplitude} T={period_s}: relative {worst}");
        assert!((coarse.peak_n() - fine.peak_n()).abs() < 0.1);
    }
}
