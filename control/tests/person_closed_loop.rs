//! The bars on the controller with its defaults (`predicted`,
//! `estimated`): the varying person of PERSON.md, the plant of MODEL.md,
//! every 1 kHz sample observed and a decision every ZOH period.

mod common;

use common::{PersonRun, person_loop, speeding_up, varying};
use control::{ControllerConfig, ControllerKind, ExcitationSource};
use model::{PersonConfig, Variation};

const BOUND_N: f64 = 3030.0;
const ORACLE_GAP_N: f64 = 25.0;

fn run(config: &ControllerConfig, person: &PersonConfig, duration_s: f64) -> PersonRun {
    person_loop(ControllerKind::Nmpc, config, person, 35.0, 35.0, duration_s)
}

/// The person over 6 s without assistance.
fn unassisted(person: &PersonConfig) -> PersonRun {
    let none = ControllerConfig::default();
    person_loop(ControllerKind::None, &none, person, 35.0, 35.0, 6.0)
}

fn oracle() -> ControllerConfig {
    ControllerConfig {
        excitation_source: ExcitationSource::Oracle,
        ..ControllerConfig::default()
    }
}

fn assert_actuator_within_limits(run: &PersonRun) {
    let (lo, hi) = run.actuator_range_n();
    assert!(lo >= 0.0 && hi <= 1500.0, "actuator in [{lo}, {hi}] N");
}

#[test]
fn varying_hard_hopping_keeps_the_bound_near_the_oracle() {
    // Seeds other than those the predictor's margins were chosen on.
    for seed in [11, 12] {
        let person = varying(1.0, 0.4, seed);
        let unassisted = unassisted(&person);
        assert!(unassisted.max_peak_from(2) > 3000.0, "a hard condition");
        let predicted = run(&ControllerConfig::default(), &person, 6.0);
        let oracle = run(&oracle(), &person, 6.0);
        let (p, o) = (predicted.max_peak_from(2), oracle.max_peak_from(2));
        eprintln!(
            "seed {seed}: predicted {p:.1} N (mean F_ac {:.1} N, rmse {:.3}), oracle {o:.1} N",
            predicted.mean_actuator_between(0.0, 1e9),
            predicted.excitation_prediction_rmse
        );
        assert!(p <= BOUND_N, "seed {seed}: {p:.1} N");
        assert!(
            p <= o + ORACLE_GAP_N,
            "seed {seed}: {p:.1} N against {o:.1} N"
        );
        assert_actuator_within_limits(&predicted);
    }
}

#[test]
fn a_change_of_pace_from_slow_to_fast_keeps_the_bound() {
    let person = speeding_up(varying(1.0, 0.7, 21));
    let predicted = run(&ControllerConfig::default(), &person, 7.0);
    let oracle = run(&oracle(), &person, 7.0);
    let p = predicted.max_peak_after(person.variation.change_start_s, 1);
    let o = oracle.max_peak_after(person.variation.change_start_s, 1);
    eprintln!("change of pace: predicted {p:.1} N, oracle {o:.1} N");
    assert!(
        p <= BOUND_N && p <= o + ORACLE_GAP_N,
        "{p:.1} N against {o:.1} N"
    );
    assert!(predicted.max_peak_from(2) <= BOUND_N);
    assert_actuator_within_limits(&predicted);
}

#[test]
fn a_person_standing_before_the_start_gets_no_assistance() {
    let person = PersonConfig {
        variation: Variation {
            start_s: 2.0,
            ..varying(1.0, 0.4, 31).variation
        },
        ..varying(1.0, 0.4, 31)
    };
    let predicted = run(&ControllerConfig::default(), &person, 5.0);
    let before_n = predicted.mean_actuator_between(0.0, person.variation.start_s);
    assert!(before_n <= 1.0, "{before_n} N before the start");
    assert!(predicted.max_peak_from(2) <= BOUND_N);
}

#[test]
fn hopping_that_never_reaches_the_threshold_gets_little_assistance() {
    // The second is just under the threshold unassisted.
    for (amplitude, period_s, seed) in [(0.3, 0.5, 41), (0.4, 0.5, 42)] {
        let person = varying(amplitude, period_s, seed);
        let unassisted = unassisted(&person);
        let unassisted_n = unassisted.max_peak_from(0);
        assert!(unassisted_n < 3000.0, "{unassisted_n} N unassisted");
        let predicted = run(&ControllerConfig::default(), &person, 6.0);
        let mean_n = predicted.mean_actuator_between(0.0, 1e9);
        assert!(mean_n <= 25.0, "A = {amplitude}: {mean_n} N");
    }
}

#[test]
fn a_heavier_plant_is_found_and_held_under_the_bound() {
    let person = varying(1.0, 0.4, 51);
    let plant_kg = 35.0 * 1.4;
    let predicted = person_loop(
        ControllerKind::Nmpc,
        &ControllerConfig::default(),
        &person,
        plant_kg,
        35.0,
        6.0,
    );
    let peak = predicted.max_peak_from(3);
    let error = (predicted.mass_estimate_kg - plant_kg).abs() / plant_kg;
    eprintln!(
        "heavier plant: {peak:.1} N, mass {:.2} kg",
        predicted.mass_estimate_kg
    );
    assert!(peak <= BOUND_N, "{peak:.1} N");
    assert!(error <= 0.05, "{} kg", predicted.mass_estimate_kg);
    assert_actuator_within_limits(&predicted);
}

#[test]
fn the_prediction_margin_lowers_the_peaks_of_the_predicted_source_only() {
    let person = varying(1.0, 0.4, 11);
    let with_margin = |source: ExcitationSource, margin_n: f64| ControllerConfig {
        excitation_source: source,
        prediction_margin_n: margin_n,
        ..ControllerConfig::default()
    };
    let median = |run: &PersonRun| {
        let mut peaks: Vec<f64> = run.hop_peaks_n.iter().skip(2).copied().collect();
        peaks.sort_by(f64::total_cmp);
        peaks[peaks.len() / 2]
    };
    let none = median(&run(
        &with_margin(ExcitationSource::Predicted, 0.0),
        &person,
        6.0,
    ));
    let fifty = median(&run(
        &with_margin(ExcitationSource::Predicted, 50.0),
        &person,
        6.0,
    ));
    eprintln!("predicted median peak: margin 0 N {none:.1} N, 50 N {fifty:.1} N");
    assert!(
        fifty < none - 25.0,
        "a 50 N margin moved the median peak from {none:.1} to {fifty:.1} N"
    );
    let oracle_none = run(&with_margin(ExcitationSource::Oracle, 0.0), &person, 6.0);
    let oracle_fifty = run(&with_margin(ExcitationSource::Oracle, 50.0), &person, 6.0);
    assert_eq!(oracle_none.hop_peaks_n, oracle_fifty.hop_peaks_n);
    for bad in [-1.0, f64::NAN, 501.0] {
        let err = control::Controller::new(
            ControllerKind::Nmpc,
            &with_margin(ExcitationSource::Predicted, bad),
            &model::Params::default(),
            model::HalfSine::new(1.0, 0.4),
        )
        .err()
        .map(|e| e.to_string());
        assert!(
            err.as_deref()
                .is_some_and(|e| e.contains("prediction_margin_n")),
            "margin {bad}: {err:?}"
        );
    }
}
