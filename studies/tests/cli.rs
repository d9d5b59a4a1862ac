//! The `tendon-study` binary as a user runs it: outputs, files, and refusals.

use clap::Parser;
use std::process::Output;
use testkit::{Scratch, stderr};

fn tendon_study(args: &[&str]) -> Output {
    testkit::run(env!("CARGO_BIN_EXE_tendon-study"), args)
}

#[test]
fn every_command_has_help() {
    for args in [
        &["--help"][..],
        &["sweep", "--help"],
        &["validate-model", "--help"],
        &["reproduce", "--help"],
    ] {
        let o = tendon_study(args);
        assert!(o.status.success(), "{args:?}: {}", stderr(&o));
        assert!(
            String::from_utf8_lossy(&o.stdout).contains("Usage: tendon-study"),
            "{args:?}"
        );
    }
}

#[test]
fn bad_input_is_refused_with_exit_code_2_and_no_panic() {
    for (args, mentions) in [
        (
            &["reproduce", "--out", "/tmp/x", "--grid-stride", "0"][..],
            "grid-stride",
        ),
        (
            &["sweep", "--out", "/tmp/x", "--params", "/nonexistent.toml"],
            "/nonexistent.toml",
        ),
        (
            &["validate-model", "--out", "/tmp/x", "--mass", "0"],
            "--mass",
        ),
    ] {
        let o = tendon_study(args);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(
            err.contains(mentions),
            "{args:?}: {err:?} does not mention {mentions}"
        );
        assert!(!err.contains("panicked"), "{args:?}: {err}");
    }
}

#[test]
fn sweep_writes_a_row_per_condition_and_the_heat_map() {
    let dir = Scratch::new("tendon-study-cli", "sweep");
    // A 3 × 2 grid of 2 hops keeps the test fast; the shape is the paper's.
    let params = dir.path("small.toml");
    std::fs::write(
        &params,
        "[excitation]\namplitudes = { start = 0.5, stop = 1.0, step = 0.25 }\n\
         periods = { start = 0.3, stop = 0.4, step = 0.1 }\nhops = 2\n",
    )
    .unwrap();
    let out = dir.path("out");
    let o = tendon_study(&["sweep", "--out", &out, "--params", &params]);
    assert!(o.status.success(), "{}", stderr(&o));
    let csv = std::fs::read_to_string(dir.dir().join("out/unassisted.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(
        lines[0],
        "amplitude,period_s,peak_hop_1_n,peak_hop_2_n,max_peak_n"
    );
    assert_eq!(lines.len(), 1 + 6);
    assert!(lines[6].starts_with("1,0.4,1902."), "{}", lines[6]);
    let png = std::fs::read(dir.dir().join("out/unassisted-max-peak.png")).unwrap();
    assert_eq!(&png[1..4], b"PNG");
}

#[test]
fn validate_model_writes_the_report_and_the_figure() {
    let dir = Scratch::new("tendon-study-cli", "validate");
    let out = dir.path("out");
    let o = tendon_study(&["validate-model", "--out", &out, "--hops", "2"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let md = std::fs::read_to_string(dir.dir().join("out/validation.md")).unwrap();
    assert!(md.contains("NRMSE") && md.contains("R²"));
    assert!(md.contains("| rest"), "{md}");
    let png = std::fs::read(dir.dir().join("out/validation.png")).unwrap();
    assert_eq!(&png[1..4], b"PNG");
}

/// An offline session of `hops` hops as MCAP, written by the simulator's
/// own writer (`plant-sim simulate --trace x.mcap`).
fn offline_session(s: &Scratch, name: &str) -> String {
    let path = s.path(name);
    let args = plant_sim::cli::Cli::try_parse_from([
        "plant-sim",
        "simulate",
        "--amplitude",
        "1",
        "--period",
        "0.4",
        "--hops",
        "2",
        "--controller",
        "nmpc",
        "--trace",
        &path,
    ])
    .unwrap();
    plant_sim::cli::run(args).unwrap();
    path
}

#[test]
fn a_session_is_plotted_from_mcap_with_every_panel_and_from_csv_with_its_columns() {
    let s = Scratch::new("tendon-study", "plot");
    let session = offline_session(&s, "run.mcap");
    let png = s.path("run.png");
    let o = tendon_study(&["plot", "--trace", &session, "--out", &png]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(String::from_utf8_lossy(&o.stdout).contains("(4 panels, 800 samples)"));
    assert!(std::fs::metadata(&png).unwrap().len() > 10_000);

    let csv = s.path("run.csv");
    std::fs::write(
        &csv,
        "t_s,excitation,tendon_force_n,mtu_length_m,mtu_velocity_mps,actuator_force_n\n\
         0,0,1000,0.36,0,0\n0.001,0.1,1010,0.36,0.01,0\n0.002,0.2,1030,0.361,0.02,5\n",
    )
    .unwrap();
    let o = tendon_study(&["plot", "--trace", &csv, "--out", &s.path("csv.png")]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(String::from_utf8_lossy(&o.stdout).contains("(3 panels, 3 samples)"));

    for (args, mentions) in [
        (
            vec!["plot", "--trace", &png, "--out", &s.path("x.png")],
            "unknown recording format",
        ),
        (
            vec![
                "plot",
                "--trace",
                &csv,
                "--out",
                &s.path("x.png"),
                "--threshold-n",
                "nan",
            ],
            "threshold-n",
        ),
    ] {
        testkit::assert_refused(&tendon_study(&args), mentions, mentions);
    }
}
