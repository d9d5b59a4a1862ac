//! Whatever configuration passes validation and whatever arrives, an update
//! never panics and always answers a finite force inside the actuator limits.

mod common;

use control::{
    ActivationSource, Controller, ControllerConfig, ControllerKind, DesiredStrategy,
    ExcitationPredictorKind, ExcitationSource, MassSource, Measurement, PdForm, QpSolver,
};
use model::{HalfSine, Model, Params};
use proptest::prelude::*;

/// A value of a field: mostly plausible, sometimes at or past an edge, NaN or infinite.
fn field(plausible: std::ops::Range<f64>) -> impl Strategy<Value = f64> {
    prop_oneof![
        6 => plausible,
        1 => -1e5..1e5f64,
        1 => Just(f64::NAN),
        1 => Just(f64::INFINITY),
        1 => Just(f64::NEG_INFINITY),
        1 => Just(-1.0),
        1 => Just(0.0),
    ]
}

fn observation() -> impl Strategy<Value = Measurement> {
    (
        field(0.0..3.0),
        field(-2.0..6000.0),
        field(0.30..0.40),
        field(-1.0..1.0),
        field(0.0..1.01),
        field(0.0..1.0),
        field(0.0..2000.0),
    )
        .prop_map(|(t, f, l, v, a, e, u)| Measurement {
            time_s: t,
            tendon_force_n: f,
            mtu_length_m: l,
            mtu_velocity_mps: v,
            activation: a,
            excitation: e,
            applied_actuator_force_n: u,
        })
}

/// Configurations across (and at the edges of) every validated range; the
/// few the rules refuse are skipped.
fn config() -> impl Strategy<Value = ControllerConfig> {
    let limits = (
        prop::sample::select(vec![0.005, 0.01, 0.02]),
        0.0..1.0f64,
        0.0..1.0f64,
        prop_oneof![Just(0.0), 0.0..800.0f64],
        prop_oneof![Just(1.0), 1.0..3000.0f64],
        500.0..5000.0f64,
        (0.0..5.0f64, 0.0..1.0f64),
    );
    let rest = (
        prop::sample::select(vec![0.0, 0.00025, 0.0005, 0.001]),
        prop::sample::select(vec![1usize, 2, 5]),
        1usize..=2,
        (1e-6..1e-2f64, 1u32..60),
        (0.0..1.0f64, 0.0..0.01f64, 0.01..10.0f64, 0.01..100.0f64),
        (-0.9..0.9f64, 0.0..1e5f64),
        (any::<bool>(), any::<bool>(), any::<bool>()),
        (
            prop::sample::select(ExcitationSource::ALL.to_vec()),
            prop::sample::select(MassSource::ALL.to_vec()),
            prop::sample::select(ExcitationPredictorKind::ALL.to_vec()),
            prop::sample::select(QpSolver::ALL.to_vec()),
        ),
    );
    (limits, rest).prop_map(|(l, r)| {
        let (zoh, h_min, h_span, a_min, a_span, threshold, (kp, kd)) = l;
        let (
            dt,
            m,
            qp_iterations,
            (tol, ipm),
            (w1, w2, w3, slack),
            (belief, release),
            flags,
            sources,
        ) = r;
        let mut c = ControllerConfig::default();
        c.limits.zoh_s = zoh;
        c.limits.horizon_min_s = zoh * (1.0 + (h_min * 15.0).floor());
        c.limits.horizon_max_s = c.limits.horizon_min_s + zoh * (h_span * 15.0).floor();
        c.limits.actuator_min_n = a_min;
        c.limits.actuator_max_n = a_min + a_span;
        c.limits.threshold_n = threshold;
        c.limits.pd_kp = kp;
        c.limits.pd_kd = kd;
        c.predictor_dt_s = dt;
        c.nmpc.collocation_per_zoh = m;
        c.nmpc.qp_iterations = qp_iterations;
        c.nmpc.qp_tolerance = tol;
        c.nmpc.max_interior_point_iterations = ipm;
        c.weights.actuator = w1;
        c.weights.actuator_rate = w2;
        c.weights.tracking = w3;
        c.nmpc.slack_penalty_per_n = slack;
        c.excitation_belief = belief;
        c.release_rate_n_per_s = release;
        c.excitation_source = sources.0;
        c.mass_source = sources.1;
        c.excitation_predictor = sources.2;
        c.nmpc.qp_solver = sources.3;
        c.desired = if flags.0 {
            DesiredStrategy::Scaled
        } else {
            DesiredStrategy::Clipped
        };
        c.pd_form = if flags.1 {
            PdForm::Incremental
        } else {
            PdForm::Positional
        };
        c.activation_source = if flags.2 {
            ActivationSource::Observed
        } else {
            ActivationSource::Believed
        };
        c
    })
}

/// States along a hop of the reference person, so that some updates trigger.
fn hop_states() -> Vec<Measurement> {
    let plant = Model::new(&Params::default());
    let excitation = HalfSine::new(1.0, 0.4);
    let mut s = plant.static_equilibrium();
    let mut out = Vec::new();
    let steps_per_zoh = (0.01 / plant.dt_s()).round() as usize;
    for k in 0..(0.8 / plant.dt_s()) as usize {
        if k % steps_per_zoh == 0 && k as f64 * plant.dt_s() > 0.55 {
            out.push(control::measure_state(
                k as f64 * plant.dt_s(),
                &s,
                plant.tendon_force_of(&s),
                excitation.at(k as f64 * plant.dt_s()),
                0.0,
            ));
        }
        s = plant.rk4_step(
            &s,
            excitation.at(k as f64 * plant.dt_s()),
            0.0,
            plant.dt_s(),
        );
    }
    out
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]
    #[test]
    fn any_valid_configuration_answers_every_observation_within_its_limits(
        kind in prop::sample::select(ControllerKind::ALL.to_vec()),
        config in config(),
        noise in prop::collection::vec(observation(), 1..6),
    ) {
        prop_assume!(config.validate().is_ok());
        let controller = Controller::new(kind, &config, &Params::default(), HalfSine::new(1.0, 0.4));
        // A rule beyond the table (a ZOH that is not a whole number of
        // predictor steps) may still refuse it: that is the load's job.
        prop_assume!(controller.is_ok());
        let mut controller = controller.unwrap();
        let (lo, hi) = (config.limits.actuator_min_n, config.limits.actuator_max_n);
        let hop = hop_states();
        let arrivals = hop.iter().step_by(3).copied().chain(noise.iter().copied());
        for o in arrivals.chain(hop.iter().skip(1).step_by(3).copied()) {
            let command = controller.update(&o);
            prop_assert!(command.actuator_force_n.is_finite(), "{o:?} -> {command:?}");
            if kind.is_bounded() {
                prop_assert!(
                    (lo..=hi).contains(&command.actuator_force_n),
                    "{o:?} -> {command:?} outside [{lo}, {hi}]"
                );
            }
        }
    }
}

#[test]
fn the_reported_finding_is_refused_at_construction() {
    let mut c = ControllerConfig::default();
    c.limits.actuator_min_n = 2000.0;
    let e = Controller::new(
        ControllerKind::Nmpc,
        &c,
        &Params::default(),
        HalfSine::new(1.0, 0.4),
    )
    .unwrap_err();
    assert!(e.to_string().contains("limits.actuator_max"), "{e}");
    let mut c = ControllerConfig::default();
    c.limits.actuator_max_n = f64::NAN;
    let e = c.validate().unwrap_err();
    assert!(e.to_string().contains("limits.actuator_max"), "{e}");
}

#[test]
fn a_slack_tendon_reading_a_little_below_zero_is_not_rejected() {
    let mut controller =
        common::reference_controller(ControllerKind::Nmpc, &ControllerConfig::default());
    let mut o = hop_states()[0];
    o.tendon_force_n = -0.5;
    let command = controller.update(&o);
    assert_eq!(
        controller.counters().rejected_observations,
        0,
        "{command:?}"
    );
    o.tendon_force_n = -1.5;
    controller.update(&o);
    assert_eq!(controller.counters().rejected_observations, 1);
}
