//! A short soak (tendon-soak, 15 s) under injected faults reports no
//! invariant violation, faults of several kinds and no leftovers.

use std::process::Command;

#[test]
fn a_short_soak_under_faults_violates_nothing() {
    let _turn = integration_tests::exclusive();
    let bins = integration_tests::bins();
    let out = Command::new(env!("CARGO_BIN_EXE_tendon-soak"))
        .args(["--duration-s", "15", "--seed", "7", "--json"])
        .env("TENDON_BIN_DIR", bins.tendond.parent().unwrap())
        .output()
        .expect("tendon-soak runs");
    let text = String::from_utf8_lossy(&out.stdout);
    let report: serde_json::Value = serde_json::from_str(&text).expect("one JSON report");
    let violations = report["invariant_violations"].as_array().unwrap();
    assert!(violations.is_empty(), "{text}");
    let faults = report["faults_injected"].as_object().unwrap();
    assert!(faults.len() >= 3, "faults of several kinds: {text}");
    assert!(
        report["leftover_files"].as_array().unwrap().is_empty(),
        "{text}"
    );
    assert!(
        report["max_controller_loss_to_zero_ms"].as_f64().unwrap() <= 51.0,
        "{text}"
    );
    assert!(out.status.success(), "{text}");
}
