//! The varying person through the real processes: tendond on its defaults
//! (the excitation predicted from the measured samples, the mass estimated)
//! keeps the bound of a person whose hops vary and whose EMG is noisy, and on
//! the oracle it reads the true hops the plant publishes.
//!
//! Lockstep pacing, so that the host's stalls cannot decide the peaks.

use integration_tests::{Rig, describe};
use std::time::Duration;

const HARD_VARYING: &str =
    "--amplitude 1 --period 0.4 --amplitude-cv 0.1 --period-cv 0.05 --emg-noise 0.05 --seed 5";

/// One lockstep run; returns the plant's summary and tendond's.
fn run(
    tag: &str,
    tendond_config: &str,
    plant_extra: &[&str],
) -> (integration_tests::RunSummary, serde_json::Value) {
    let rig = Rig::new(tag);
    let config = rig.path("tendond.toml");
    std::fs::write(&config, tendond_config).unwrap();
    let mut tendond = rig.tendond_shared(&["--config", config.to_str().unwrap()]);
    let mut args = vec!["--pacing", "lockstep", "--duration-s", "6"];
    args.extend(testkit::words(HARD_VARYING));
    args.extend(plant_extra);
    let mut plant = rig.plant("p", &args);
    rig.expect_success(&mut plant, Duration::from_secs(180));
    rig.stop_ok(&mut tendond);
    let (s, t) = (rig.plant_summary("p"), rig.tendond_summary("c"));
    eprintln!("{tag}: {}", describe(&s));
    rig.finish();
    (s, t)
}

/// Runs of one configuration at most. Lockstep keeps the host's stalls out
/// of the peaks only while tendond answers within the deadline; a run in
/// which the processes were starved (a loaded CI host once gave 217 missed
/// ticks of 600, each a tick of the actuator's safe state) judges nothing
/// about the controller and is run again. Only the last run is final, so
/// misses that persist still fail the bound.
const ATTEMPTS: usize = 3;

/// `run` until a run has no deadline miss, at most `ATTEMPTS` times.
fn run_on_time(
    tag: &str,
    tendond_config: &str,
    plant_extra: &[&str],
) -> (integration_tests::RunSummary, serde_json::Value) {
    let mut attempt = 1;
    loop {
        let (s, t) = run(tag, tendond_config, plant_extra);
        if s.deadline_misses == 0 || attempt == ATTEMPTS {
            return (s, t);
        }
        eprintln!(
            "{tag}, run {attempt}: {} deadline misses; running again",
            s.deadline_misses
        );
        attempt += 1;
    }
}

fn max_from_third_hop_n(s: &integration_tests::RunSummary) -> f64 {
    s.hop_peaks_n[2..].iter().copied().fold(0.0, f64::max)
}

#[test]
fn predicted_and_oracle_keep_the_bound_of_a_varying_person() {
    // tendond's defaults: predicted, estimated. The plant publishes no profile.
    let (predicted, t) = run_on_time("ppred", "", &[]);
    assert_eq!(predicted.excitation_source, "predicted");
    assert!(predicted.hop_peaks_n.len() >= 12);
    assert_eq!(t["counters"]["profiles_applied"], 0);
    let mass_kg = t["counters"]["mass_estimate_kg"].as_f64().unwrap();
    assert!((25.0..=45.0).contains(&mass_kg), "{mass_kg}");
    assert!(
        t["counters"]["excitation_prediction_rmse"]
            .as_f64()
            .is_some()
    );
    let (min_n, max_n) = (
        predicted.command_force_min_n.unwrap(),
        predicted.command_force_max_n.unwrap(),
    );
    assert!(min_n >= 0.0 && max_n <= 1500.0, "{min_n}..{max_n}");
    assert!(max_n > 0.0, "the controller assisted");

    let (oracle, t) = run_on_time(
        "poracle",
        "[controller]\nexcitation_source = \"oracle\"\n",
        &["--excitation-source", "oracle"],
    );
    assert!(t["counters"]["profiles_applied"].as_u64().unwrap() > 0);
    assert_eq!(oracle.hop_start_s, predicted.hop_start_s, "the same hops");

    let (p, o) = (
        max_from_third_hop_n(&predicted),
        max_from_third_hop_n(&oracle),
    );
    eprintln!("largest peak from hop 3: predicted {p:.1} N, oracle {o:.1} N");
    assert!(o <= 3030.0, "oracle {o}");
    assert!(p <= 3030.0, "predicted {p}");
    assert!(p <= o + 25.0, "predicted {p} vs oracle {o}");
}
