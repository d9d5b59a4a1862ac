//! Whatever excitation in [0, 1] and actuator force in [0, 1500] N arrive, the
//! plant state stays finite: the simulator and the controller's predictor never
//! have to guard against the model itself.

use model::{HalfSine, Model, Params};
use proptest::prelude::*;

/// Piecewise-constant inputs: each segment is (duration in 10 ms units, excitation, actuator force).
fn segments() -> impl Strategy<Value = Vec<(u32, f64, f64)>> {
    prop::collection::vec((1u32..=40, 0.0f64..=1.0, 0.0f64..=1500.0), 1..60)
}

proptest! {
    // Each case integrates 10 hops of 0.4 s (16 000 RK4 steps).
    #![proptest_config(ProptestConfig::with_cases(128))]

    #[test]
    fn state_stays_finite_for_ten_hops(segments in segments(), ends_at_extremes in any::<bool>()) {
        let model = Model::new(&Params::default());
        let period_s = 0.4;
        let steps = (10.0 * period_s / model.dt_s()).round() as usize;
        let hold_steps = (0.010 / model.dt_s()).round() as usize;
        let mut state = model.static_equilibrium();
        // The inputs repeat cyclically over the 10 hops.
        let mut schedule = segments.iter().cycle().flat_map(|&(n, u, f)| {
            std::iter::repeat_n((u, f), n as usize * hold_steps)
        });
        for k in 0..steps {
            let (mut u, mut f) = schedule.next().unwrap();
            if ends_at_extremes {
                // The corners of the input box, where stiffness and launch are worst.
                u = u.round();
                f = if f > 750.0 { 1500.0 } else { 0.0 };
            }
            state = model.rk4_step(&state, u, f, model.dt_s());
            prop_assert!(state.is_finite(), "step {k}: {state:?}");
            prop_assert!(model.tendon_force_of(&state).is_finite());
            prop_assert!((0.0..=1.0).contains(&state.activation), "{state:?}");
        }
    }
}

#[test]
fn hopping_with_the_full_actuator_force_stays_finite() {
    // 1500 N on the lever launches the body (more than m g / r = 1030 N):
    // the tendon goes slack and the fibre meets its pennation limit.
    let model = Model::new(&Params::default());
    let excitation = HalfSine::new(1.0, 0.25);
    let mut state = model.static_equilibrium();
    for k in 0..(2.5 / model.dt_s()) as usize {
        state = model.rk4_step(
            &state,
            excitation.at(k as f64 * model.dt_s()),
            1500.0,
            model.dt_s(),
        );
        assert!(state.is_finite(), "step {k}: {state:?}");
    }
}
