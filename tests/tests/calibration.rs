//! The calibration workflow across processes: a subject's session is
//! calibrated, and tendond controls that subject with the parameter file the
//! calibration wrote, loaded through `service.model_params` as it is.

use integration_tests::{Rig, describe};
use std::time::Duration;
use testkit::words;

/// Mass 20 % up, F0 12.5 % down, the tendon 5 % longer and 10 % stiffer.
const SUBJECT: &str = "[muscle]\nmax_isometric_force = 3500.0\ntendon_slack_length = 0.308\n\n[muscle.tendon]\ntoe_exponent = 141.9\ntoe_strain = 0.011181818181818182\n\n[body]\nmass = 42.0\n";

fn plant_sim(rig: &Rig, args: &[&str]) -> String {
    let out = testkit::run(&rig.bins.plant, args);
    assert!(
        out.status.success(),
        "plant-sim {args:?}: {}",
        testkit::stderr(&out)
    );
    testkit::stdout(&out)
}

#[test]
fn tendond_controls_a_subject_with_its_calibrated_parameters() {
    let rig = Rig::new("calib");
    let subject = rig.path("subject.toml");
    let session = rig.path("session.csv");
    let fitted = rig.path("fitted.toml");
    std::fs::write(&subject, SUBJECT).unwrap();
    let (subject_s, session_s, fitted_s) = (
        subject.to_str().unwrap(),
        session.to_str().unwrap(),
        fitted.to_str().unwrap(),
    );
    plant_sim(
        &rig,
        &[
            &words("simulate --amplitude 1 --period 0.4 --hops 3")[..],
            &["--params", subject_s, "--trace", session_s],
        ]
        .concat(),
    );
    plant_sim(
        &rig,
        &["calibrate", "--trace", session_s, "--out", fitted_s],
    );

    // A config beside the parameter file, naming it relative to itself.
    let config = rig.path("tendond.toml");
    std::fs::write(&config, "[service]\nmodel_params = \"fitted.toml\"\n").unwrap();
    let mut tendond = rig.tendond_shared(&["--config", config.to_str().unwrap()]);
    let mut plant = rig.plant(
        "p",
        &[
            &words("--pacing lockstep --amplitude 1 --period 0.4 --duration-s 2.4")[..],
            &["--params", subject_s],
        ]
        .concat(),
    );
    rig.expect_success(&mut plant, Duration::from_secs(120));
    let s = rig.plant_summary("p");
    eprintln!("calibrated subject under tendond: {}", describe(&s));
    // Unassisted, this subject peaks near 3490 N; a controller that believes
    // the reference subject instead holds it near 1400 N, far more assistance
    // than the bound needs. With the calibrated model the peaks sit at the bound.
    for (hop, peak) in s.hop_peaks_n.iter().enumerate().skip(2) {
        assert!(
            (2900.0..3050.0).contains(peak),
            "hop {}: {peak} N\n{}",
            hop + 1,
            rig.logs()
        );
    }
    assert!(s.max_actuator_force_n > 0.0, "the controller assisted");
    rig.stop_ok(&mut tendond);
    rig.finish();
}
