//! The default predictor step is the coarsest that keeps the predicted peak
//! within 0.5 N of the plant's own 0.25 ms RK4: the peak decides the trigger,
//! the horizon (eq. 9) and the desired profile (eq. 10).

use control::{ControllerConfig, ExpectedExcitation, TendonForcePredictor};
use model::{HalfSine, Model, Params};

/// Largest |peak(coarse) − peak(plant step)| over predictions started every
/// 10 ms through the second hop of one condition (a body mass, an
/// amplitude, a period and the controller's belief (1 + d) in the excitation).
fn worst_peak_gap_n(plant: &Model, amplitude: f64, period_s: f64, belief: f64, dt_s: f64) -> f64 {
    let excitation = HalfSine::new(amplitude, period_s);
    let expected = ExpectedExcitation {
        profile: excitation,
        excitation_belief_scale: belief,
    };
    let fine_dt = plant.dt_s();
    let mut coarse = TendonForcePredictor::new(plant.clone(), 0.15, dt_s);
    let mut fine = TendonForcePredictor::new(plant.clone(), 0.15, fine_dt);
    let mut state = plant.static_equilibrium();
    let per_zoh = (0.01 / fine_dt).round() as usize;
    let end = ((2.0 * period_s) / fine_dt).round() as usize;
    let mut worst = 0.0f64;
    for k in 0..end {
        let t = k as f64 * fine_dt;
        if k % per_zoh == 0 && t >= period_s {
            let observation = control::measure_state(
                t,
                &state,
                plant.tendon_force_of(&state),
                excitation.at(t),
                0.0,
            );
            let c = coarse
                .predict_tendon_force(&observation, &expected)
                .peak_n();
            // The plant's own samples: the 0.25 ms predictor equals the plant.
            let fine = fine.predict_tendon_force(&observation, &expected);
            let f = fine.tendon_force_n[fine.peak_index];
            worst = worst.max((c - f).abs());
        }
        state = plant.rk4_step(&state, excitation.at(t), 0.0, fine_dt);
    }
    worst
}

#[test]
fn the_default_predictor_step_keeps_the_peak_within_half_a_newton() {
    let config = ControllerConfig::default();
    let mut worst = (0.0f64, 0.0, 0.0, 0.0, 0.0);
    for mass_kg in [55.0, 80.0, 110.0] {
        let mut params = Params::default();
        params.body.mass_kg = mass_kg;
        let plant = Model::new(&params);
        for amplitude in [0.4, 0.7, 1.0, 1.3] {
            for period_s in [0.25, 0.4, 0.6, 1.0] {
                for belief in [0.8, 1.0, 1.2] {
                    let gap = worst_peak_gap_n(
                        &plant,
                        amplitude,
                        period_s,
                        belief,
                        config.predictor_dt_s,
                    );
                    if gap > worst.0 {
                        worst = (gap, mass_kg, amplitude, period_s, belief);
                    }
                }
            }
        }
    }
    println!("worst peak gap (N, mass, A, T, belief): {worst:?}");
    assert!(worst.0 <= 0.5, "(N, mass, A, T, belief) = {worst:?}");
}
