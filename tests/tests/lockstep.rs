//! A lockstep run through shared memory is the offline closed loop, bit for
//! bit: same plant steps, same controller, same observations, same commands.
//!
//! tendond reads every sample in order and a lockstep plant is on its own
//! timeline, so this holds on the oracle (the plant's profile of the true
//! hops) with the configured mass, and on measurements alone (the predicted
//! excitation and the estimated mass, which learn from every sample).

use control::{ControllerKind, ExcitationSource, MassSource};
use integration_tests::{Rig, describe};
use model::{Model, Params};
use plant_sim::closed_loop::{ControllerSetup, run_closed_loop};
use plant_sim::simulate::{Condition, Timing};
use plant_sim::trace::TraceWriter;
use std::time::Duration;

/// What the controller works from in both runs.
#[derive(Clone, Copy)]
enum Sources {
    /// The plant's profile of the true hops, the configured mass.
    Oracle,
    /// The samples alone: predicted excitation, estimated mass.
    Measured,
}

fn offline_trace(
    sources: Sources,
    amplitude: f64,
    period_s: f64,
    hops: usize,
) -> (String, Vec<f64>) {
    let params = Params::default();
    let model = Model::new(&params);
    let timing = Timing {
        dt_s: model.dt_s(),
        zoh_s: control::ControlLimits::default().zoh_s,
    };
    let mut csv = Vec::new();
    let mut trace = TraceWriter::new(&mut csv, 1).unwrap();
    let mut setup = ControllerSetup::reference(ControllerKind::Nmpc);
    if let Sources::Oracle = sources {
        setup.config.excitation_source = ExcitationSource::Oracle;
        setup.config.mass_source = MassSource::Configured;
    } else {
        setup.config.excitation_source = ExcitationSource::Predicted;
        setup.config.mass_source = MassSource::Estimated;
    }
    let run = run_closed_loop(
        &model,
        Condition::new(amplitude, period_s, hops),
        timing,
        &setup,
        |s| trace.record(s),
        |_| {},
    )
    .unwrap();
    trace.finish().unwrap();
    (String::from_utf8(csv).unwrap(), run.summary.hop_peaks_n)
}

fn lockstep_equals_offline(
    tag: &str,
    sources: Sources,
    amplitude: f64,
    period_s: f64,
    hops: usize,
) {
    let rig = Rig::new(tag);
    let config = rig.path("tendond.toml");
    // No freshness limit is relaxed: a lockstep plant's samples are on its
    // own timeline, which tendond never judges by the wall clock.
    let (excitation, mass, plant_source) = match sources {
        Sources::Oracle => ("oracle", "configured", "oracle"),
        Sources::Measured => ("predicted", "estimated", "predicted"),
    };
    std::fs::write(
        &config,
        format!("[controller]\nexcitation_source = \"{excitation}\"\nmass_source = \"{mass}\"\n"),
    )
    .unwrap();
    let mut tendond = rig.tendond_shared(&["--config", config.to_str().unwrap()]);
    let trace = rig.path("lockstep.csv");
    let duration = format!("{}", period_s * hops as f64);
    let mut plant = rig.plant(
        "p",
        &[
            "--pacing",
            "lockstep",
            "--amplitude",
            &amplitude.to_string(),
            "--period",
            &period_s.to_string(),
            "--duration-s",
            &duration,
            "--trace",
            trace.to_str().unwrap(),
            "--excitation-source",
            plant_source,
        ],
    );
    rig.expect_success(&mut plant, Duration::from_secs(120));
    let s = rig.plant_summary("p");
    eprintln!("lockstep A={amplitude} T={period_s}: {}", describe(&s));
    rig.stop_ok(&mut tendond);
    let counters = rig.tendond_summary("c")["counters"].clone();
    assert_eq!(
        counters["rejected_samples"],
        0,
        "{counters}\n{}",
        rig.logs()
    );
    assert_eq!(counters["fallbacks"], 0, "{counters}\n{}", rig.logs());

    let (offline_csv, offline_peaks) = offline_trace(sources, amplitude, period_s, hops);
    assert_eq!(
        s.hop_peaks_n,
        offline_peaks,
        "per-hop peaks differ\n{}",
        rig.logs()
    );
    let online_csv = std::fs::read_to_string(&trace).unwrap();
    let first_difference = online_csv
        .lines()
        .zip(offline_csv.lines())
        .position(|(a, b)| a != b);
    assert_eq!(
        first_difference, None,
        "traces differ from line {first_difference:?}"
    );
    assert_eq!(online_csv.lines().count(), offline_csv.lines().count());
    assert_eq!(s.decision_ticks, s.ticks_on_time, "lockstep never misses");
    assert!(s.max_actuator_force_n > 0.0, "the controller assisted");
    rig.finish();
}

#[test]
fn lockstep_through_shared_memory_equals_the_offline_closed_loop() {
    lockstep_equals_offline("lockref", Sources::Oracle, 1.0, 0.4, 5);
}

#[test]
fn lockstep_takes_the_excitation_profile_of_the_plant() {
    // Not tendond's configured default (A = 1, T = 0.4): only the profile
    // published by the plant makes the two runs agree.
    lockstep_equals_offline("lockprof", Sources::Oracle, 0.95, 0.45, 4);
}

#[test]
fn lockstep_on_measurements_alone_equals_the_offline_closed_loop() {
    // The predictor, the integrated activation and the mass estimate see
    // every sample in order, as offline: the commands agree bit for bit.
    lockstep_equals_offline("lockmeas", Sources::Measured, 1.0, 0.4, 5);
}
