//! The excitation predictors on the measured envelope alone: noise, a change
//! of pace, standing still, a start.

mod common;

use common::{speeding_up, varying as noisy};

use control::{ExcitationPredictor, ExcitationPredictorKind};
use model::{HalfSine, Person, PersonConfig, Variation};

const DT_S: f64 = 0.0005;
const STEPS: usize = 300;
const KINDS: [ExcitationPredictorKind; 2] = [
    ExcitationPredictorKind::Template,
    ExcitationPredictorKind::Oscillator,
];

/// The noisy person (A = 1, T = 0.4 s) who starts hopping at `start_s`.
fn starting_at(start_s: f64, seed: u64) -> PersonConfig {
    PersonConfig::varying(
        1.0,
        0.4,
        Variation {
            start_s,
            ..Variation::hard(seed)
        },
    )
}

/// Per decision (every 10 ms from `from_s`): (t, predicted horizon, true horizon).
fn replay(
    kind: ExcitationPredictorKind,
    person: &PersonConfig,
    prior: HalfSine,
    from_s: f64,
    to_s: f64,
) -> Vec<(f64, Vec<f64>, Vec<f64>)> {
    let mut truth = Person::new(person).unwrap();
    let mut predictor = ExcitationPredictor::new(kind, prior);
    let mut out = vec![0.0; STEPS + 1];
    let mut decisions = Vec::new();
    for k in 0..(to_s * 1000.0).round() as usize {
        let t = k as f64 * 1e-3;
        predictor.observe(t, truth.measured_excitation_at(t));
        if k % 10 == 0 && t >= from_s {
            predictor.predict(t, DT_S, &mut out);
            let u = (0..=STEPS)
                .map(|i| truth.excitation_at(t + i as f64 * DT_S))
                .collect();
            decisions.push((t, out.clone(), u));
        }
    }
    decisions
}

fn rmse(decisions: &[(f64, Vec<f64>, Vec<f64>)]) -> f64 {
    let (mut sum, mut n) = (0.0, 0);
    for (_, p, u) in decisions {
        sum += p.iter().zip(u).map(|(p, u)| (p - u).powi(2)).sum::<f64>();
        n += p.len();
    }
    (sum / n as f64).sqrt()
}

#[test]
fn a_person_standing_still_is_predicted_no_hop() {
    for kind in KINDS {
        let person = starting_at(100.0, 1);
        for (t, p, _) in replay(kind, &person, HalfSine::new(1.0, 0.4), 0.0, 5.0) {
            let most = p.iter().copied().fold(0.0, f64::max);
            assert!(most < 0.05, "{kind:?} at {t}: {most}");
        }
    }
}

#[test]
fn the_first_hop_of_a_start_is_predicted_from_its_onset() {
    for kind in KINDS {
        let person = starting_at(2.0, 2);
        let decisions = replay(kind, &person, HalfSine::new(0.8, 0.5), 1.5, 2.2);
        for (t, p, _) in &decisions {
            let most = p.iter().copied().fold(0.0, f64::max);
            if *t < 2.0 {
                assert!(most < 0.05, "{kind:?} before the start at {t}: {most}");
            }
        }
        // 30 ms after the start the hop under way is predicted, on the high side.
        let (_, p, u) = decisions.iter().find(|(t, ..)| *t >= 2.03).unwrap();
        let predicted = p.iter().copied().fold(0.0, f64::max);
        let actual = u.iter().copied().fold(0.0, f64::max);
        assert!(
            predicted >= 0.9 * actual,
            "{kind:?}: {predicted} against {actual}"
        );
    }
}

#[test]
fn noisy_varying_hops_are_predicted_on_the_high_side() {
    for kind in KINDS {
        for seed in [3, 4] {
            let person = noisy(0.8, 0.4, seed);
            let decisions = replay(kind, &person, HalfSine::new(0.8, 0.4), 2.0, 8.0);
            let error = rmse(&decisions);
            assert!(error < 0.25, "{kind:?} seed {seed}: rmse {error}");
            // Where a hop peaks within the horizon, its peak is not under-predicted by much.
            let (mut under, mut hops) = (0, 0);
            for (_, p, u) in &decisions {
                let actual = u.iter().copied().fold(0.0, f64::max);
                if actual > 0.3 {
                    hops += 1;
                    let predicted = p.iter().copied().fold(0.0, f64::max);
                    under += usize::from(predicted < actual - 0.05);
                }
            }
            let share = under as f64 / hops as f64;
            eprintln!("{kind:?} seed {seed}: rmse {error:.3}, under-predicted {share:.3}");
            if kind == ExcitationPredictorKind::Template {
                assert!(share < 0.05, "seed {seed}: {share}");
            }
        }
    }
}

#[test]
fn the_template_follows_a_change_of_pace() {
    let person = speeding_up(noisy(1.0, 0.7, 5));
    let steady = PersonConfig {
        period_s: 0.4,
        variation: Variation {
            change_start_s: 0.0,
            change_end_s: 0.0,
            ..person.variation
        },
        ..person.clone()
    };
    let kind = ExcitationPredictorKind::Template;
    let prior = HalfSine::new(1.0, 0.7);
    let after = rmse(&replay(kind, &person, prior, 5.0, 8.0));
    let reference = rmse(&replay(kind, &steady, HalfSine::new(1.0, 0.4), 5.0, 8.0));
    assert!(
        after < reference + 0.03,
        "{after} after the change, {reference} steady"
    );
}

#[test]
fn a_person_who_stops_is_soon_predicted_no_hop() {
    for kind in KINDS {
        let mut truth = Person::new(&noisy(1.0, 0.4, 6)).unwrap();
        let mut predictor = ExcitationPredictor::new(kind, HalfSine::new(1.0, 0.4));
        let mut out = vec![0.0; STEPS + 1];
        for k in 0..3000 {
            let t = k as f64 * 1e-3;
            predictor.observe(t, truth.measured_excitation_at(t));
        }
        // Then only noise: the last hop ended before 3 s at the latest.
        for k in 3000..5000 {
            let t = k as f64 * 1e-3;
            predictor.observe(t, (0.02 * ((k * 7919) % 13) as f64 / 13.0).max(0.0));
        }
        predictor.predict(5.0, DT_S, &mut out);
        let most = out.iter().copied().fold(0.0, f64::max);
        assert!(most < 0.05, "{kind:?}: {most}");
    }
}

/// Where the next hop rises through 0.05 in `forecast` (sampled at DT_S
/// from `t0_s`), after the hop under way has fallen below 0.01; and the
/// index of that fall.
fn next_onset_in(forecast: &[f64], t0_s: f64) -> Option<(f64, usize)> {
    let quiet = forecast.iter().position(|u| *u < 0.01)?;
    forecast[quiet..]
        .iter()
        .position(|u| *u > 0.05)
        .map(|i| (t0_s + (quiet + i) as f64 * DT_S, quiet))
}

#[test]
fn a_late_onset_forecast_is_the_expected_one_moved_later() {
    let person = PersonConfig::varying(1.0, 0.4, Variation::hard(4));
    let mut truth = Person::new(&person).unwrap();
    let mut predictor =
        ExcitationPredictor::new(ExcitationPredictorKind::Template, HalfSine::new(1.0, 0.4));
    let (mut expected, mut late) = (vec![0.0; STEPS + 1], vec![0.0; STEPS + 1]);
    let mut compared = 0;
    for k in 0..8000 {
        let t = k as f64 * 1e-3;
        predictor.observe(t, truth.measured_excitation_at(t));
        if k % 10 != 0 || t < 1.5 {
            continue;
        }
        predictor.predict(t, DT_S, &mut expected);
        let late_s = 0.1 * predictor.period_s();
        let inside = predictor.predict_with_late_onset(t, DT_S, &mut late, late_s);
        let (Some((onset_s, quiet)), true) = (next_onset_in(&expected, t), inside) else {
            continue;
        };
        // The hop under way is the same in both.
        assert_eq!(expected[..quiet], late[..quiet], "at {t}");
        if let Some((late_onset_s, _)) = next_onset_in(&late, t) {
            assert!(
                (late_onset_s - onset_s - late_s).abs() <= 2.0 * DT_S,
                "at {t}: onset {onset_s} s, late {late_onset_s} s, by {late_s} s"
            );
            compared += 1;
        }
    }
    assert!(compared >= 6, "only {compared} forecasts had a next onset");
    let oscillator =
        ExcitationPredictor::new(ExcitationPredictorKind::Oscillator, HalfSine::new(1.0, 0.4));
    assert!(!oscillator.predict_with_late_onset(0.0, DT_S, &mut late, 0.04));
}
