//! The fallback chain and the invariant that every command is usable.

mod common;

use control::{Controller, ControllerConfig, ControllerKind, Measurement, Mode};
use model::{HalfSine, Model, Params};
use proptest::prelude::*;

/// An observation on the rise to a peak above the threshold (A = 1, T = 0.4 s, t = 0.68 s).
fn rising_observation() -> Measurement {
    let plant = Model::new(&Params::default());
    let excitation = HalfSine::new(1.0, 0.4);
    let dt = plant.dt_s();
    let n = (0.68 / dt).round() as usize;
    let s = common::open_loop(&plant, &excitation, n);
    control::measure_state(
        n as f64 * dt,
        &s,
        plant.tendon_force_of(&s),
        excitation.at(n as f64 * dt),
        0.0,
    )
}

fn nmpc(config: &ControllerConfig) -> Controller {
    common::reference_controller(ControllerKind::Nmpc, config)
}

#[test]
fn a_failing_solver_falls_back_to_the_predictive_pd_then_to_the_shifted_plan() {
    // One interior-point iteration never converges: every solve fails.
    let mut config = ControllerConfig::default().with_configured_sources();
    config.nmpc.max_interior_point_iterations = 1;
    let mut controller = nmpc(&config);
    let obs = rising_observation();
    let command = controller.update(&obs);
    assert!(command.triggered);
    assert_eq!(
        command.mode,
        Mode::FallbackPd,
        "no plan yet: the PD answers"
    );
    assert!(command.actuator_force_n.is_finite());
    assert!((0.0..=1500.0).contains(&command.actuator_force_n));
    assert_eq!(controller.counters().solver_failures, 1);
    assert_eq!(controller.counters().fallback_pd, 1);

    // With a plan from a working solver, a failure uses the plan's next move.
    let mut good = nmpc(&ControllerConfig::default().with_configured_sources());
    let first = good.update(&obs);
    assert_eq!(first.mode, Mode::Assisting);
    let bad = Measurement {
        tendon_force_n: f64::NAN,
        ..obs
    };
    let second = good.update(&bad);
    assert_eq!(second.mode, Mode::FallbackShiftedPlan);
    assert!(second.actuator_force_n.is_finite());
    assert_eq!(good.counters().rejected_observations, 1);
    assert_eq!(good.counters().fallback_shifted_plan, 1);
}

#[test]
fn a_non_finite_observation_without_a_plan_gives_zero() {
    for kind in ControllerKind::ALL {
        let mut controller = common::reference_controller(
            kind,
            &ControllerConfig::default().with_configured_sources(),
        );
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            let command = controller.update(&Measurement {
                mtu_velocity_mps: bad,
                ..rising_observation()
            });
            assert_eq!(command.actuator_force_n, 0.0, "{kind:?}");
        }
    }
}

#[test]
fn constrained_pd_exceeds_the_bound_where_the_nmpc_with_the_same_limit_does_not() {
    // The paper's qualitative result: the PD reacts to next-step errors and
    // reaches the actuator limit too late, the NMPC uses its whole horizon.
    // On this plant ~1000 N suffices, so the 1500 N limit never binds; with a
    // 700 N actuator it does, at high amplitude and a long period.
    let mut config = ControllerConfig::default().with_configured_sources();
    config.limits.actuator_max_n = 700.0;
    let pd = common::closed_loop(ControllerKind::Pd, &config, 1.0, 1.0, 10);
    let free = common::closed_loop(ControllerKind::PdUnconstrained, &config, 1.0, 1.0, 10);
    let nmpc = common::closed_loop(ControllerKind::Nmpc, &config, 1.0, 1.0, 10);
    let max = |v: &[f64]| v[1..].iter().copied().fold(0.0, f64::max);
    eprintln!(
        "pd {:.0} N (F_ac ≤ {:.0}), unconstrained {:.0} N (F_ac ≤ {:.0}), nmpc {:.0} N (F_ac ≤ {:.0})",
        max(&pd.hop_peaks_n),
        pd.max_actuator_n,
        max(&free.hop_peaks_n),
        free.max_actuator_n,
        max(&nmpc.hop_peaks_n),
        nmpc.max_actuator_n
    );
    assert!(
        max(&pd.hop_peaks_n) > 3000.0 * 1.01,
        "constrained PD should exceed"
    );
    assert!(pd.max_actuator_n <= 700.0 && pd.min_actuator_n >= 0.0);
    assert!(
        max(&free.hop_peaks_n) <= 3000.0 * 1.005,
        "unconstrained PD holds the bound"
    );
    assert!(
        free.max_actuator_n > 700.0,
        "by exceeding the actuator limit"
    );
    assert!(max(&nmpc.hop_peaks_n) <= 3000.0 * 1.002);
    assert!(nmpc.max_actuator_n <= 700.0 && nmpc.min_actuator_n >= 0.0);
}

fn any_value() -> impl Strategy<Value = f64> {
    prop_oneof![
        4 => -1e4..1e4f64,
        1 => Just(f64::NAN),
        1 => Just(f64::INFINITY),
        1 => Just(f64::NEG_INFINITY),
        1 => Just(0.0),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]
    #[test]
    fn every_command_is_finite_and_inside_the_limits(
        kind in prop::sample::select(vec![ControllerKind::Nmpc, ControllerKind::Pd, ControllerKind::None]),
        t in any_value(),
        force in prop_oneof![3 => 0.0..6000.0f64, 1 => any_value()],
        length in prop_oneof![3 => 0.30..0.40f64, 1 => any_value()],
        velocity in prop_oneof![3 => -1.0..1.0f64, 1 => any_value()],
        activation in prop_oneof![3 => 0.0..1.0f64, 1 => any_value()],
        measured in prop_oneof![3 => 0.0..1.0f64, 1 => any_value()],
        applied in prop_oneof![3 => 0.0..1500.0f64, 1 => any_value()],
    ) {
        let mut controller = common::reference_controller(
            kind, &ControllerConfig::default().with_configured_sources(),
        );
        let base = rising_observation();
        // A good update first, so that a plan exists for the fallbacks.
        let _ = controller.update(&base);
        let command = controller.update(&Measurement {
            time_s: t,
            tendon_force_n: force,
            mtu_length_m: length,
            mtu_velocity_mps: velocity,
            activation,
            excitation: measured,
            applied_actuator_force_n: applied,
        });
        prop_assert!(command.actuator_force_n.is_finite());
        prop_assert!((0.0..=1500.0).contains(&command.actuator_force_n), "{:?}", command);
    }
}
