//! `tendon-study calibrate` is `plant-sim calibrate`: the same library call
//! on a session recorded in the trace format.

use model::{Model, Params};
use plant_sim::simulate::{Condition, Simulation, Timing};
use plant_sim::trace::TraceWriter;
use std::process::Command;

#[test]
fn calibrates_a_reference_session_back_to_the_reference() {
    let dir = std::env::temp_dir().join(format!("tendon-study-calib-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let trace = dir.join("session.csv");
    let params = Params::default();
    let model = Model::new(&params);
    let timing = Timing {
        dt_s: model.dt_s(),
        zoh_s: control::ControlLimits::default().zoh_s,
    };
    let sim = Simulation::new(&model, Condition::new(1.0, 0.4, 3), timing).unwrap();
    let mut writer = TraceWriter::new(std::fs::File::create(&trace).unwrap(), 1).unwrap();
    sim.run_open_loop(|s| writer.record(s));
    writer.finish().unwrap();

    let out = Command::new(env!("CARGO_BIN_EXE_tendon-study"))
        .args(["calibrate", "--json", "--trace"])
        .arg(&trace)
        .output()
        .expect("the binary starts");
    let _ = std::fs::remove_dir_all(&dir);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for (name, truth) in [
        ("mass_kg", params.body.mass_kg),
        ("max_isometric_force_n", params.muscle.max_isometric_force_n),
        ("tendon_slack_length_m", params.muscle.tendon_slack_length_m),
    ] {
        let estimate = report[name]["estimate"].as_f64().unwrap();
        assert!(
            (estimate / truth - 1.0).abs() < 0.02,
            "{name}: {estimate} vs {truth}"
        );
    }
    assert_eq!(report["muscle_fit"]["converged"], true);
}
