//! A lockstep run through shared memory is the offline closed loop, bit for
//! bit: same plant steps, same controller, same observations, same commands.
//!
//! Both run on the oracle (the plant's profile of the true hops) with the
//! configured mass: lockstep makes tendond answer every decision tick, but
//! the samples between ticks are latest-value and it may not see each one,
//! so what it learns from them (the predicted excitation, the mass
//! estimate) is not bit for bit the offline loop's.

use control::{ControllerKind, ExcitationSource, MassSource};
use integration_tests::{Rig, describe};
use model::{Model, Params};
use plant_sim::closed_loop::{ControllerSetup, run_closed_loop};
use plant_sim::simulate::{Condition, Timing};
use plant_sim::trace::TraceWriter;
use std::time::Duration;

fn offline_trace(amplitude: f64, period_s: f64, hops: usize) -> (String, Vec<f64>) {
    let params = Params::default();
    let model = Model::new(&params);
    let timing = Timing {
        dt_s: model.dt_s(),
        zoh_s: params.control.zoh_s,
    };
    let mut csv = Vec::new();
    let mut trace = TraceWriter::new(&mut csv, 1).unwrap();
    let mut setup = ControllerSetup::reference(ControllerKind::Nmpc);
    setup.config.excitation_source = ExcitationSource::Oracle;
    setup.config.mass_source = MassSource::Configured;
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

fn lockstep_equals_offline(tag: &str, amplitude: f64, period_s: f64, hops: usize) {
    let rig = Rig::new(tag);
    let config = rig.path("tendond.toml");
    // Lockstep has no time: a sample is as fresh as the plant's wait for its
    // answer. The freshness limit of a device (5 ms) would reject a sample
    // whenever a loaded host wakes tendond late, and the fallback command
    // would then differ from the offline loop's for a reason that is not the
    // one under test.
    std::fs::write(
        &config,
        "[controller]\nexcitation_source = \"oracle\"\nmass_source = \"configured\"\n\
         [service]\nmax_sample_age_ms = 10000.0\n",
    )
    .unwrap();
    let mut tendond = rig.tendond(
        "c",
        &[
            "--no-realtime",
            "--cpu",
            "-1",
            "--config",
            config.to_str().unwrap(),
        ],
    );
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
            "oracle",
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

    let (offline_csv, offline_peaks) = offline_trace(amplitude, period_s, hops);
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
    lockstep_equals_offline("lockref", 1.0, 0.4, 5);
}

#[test]
fn lockstep_takes_the_excitation_profile_of_the_plant() {
    // Not tendond's configured default (A = 1, T = 0.4): only the profile
    // published by the plant makes the two runs agree.
    lockstep_equals_offline("lockprof", 0.95, 0.45, 4);
}
