//! The `plant-sim` binary as a user runs it: outputs, files, and refusals.

use std::path::PathBuf;
use std::process::{Command, Output};

fn plant_sim(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_plant-sim"))
        .args(args)
        .output()
        .expect("the binary starts")
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// A fresh folder per test, removed at the end.
struct Scratch(PathBuf);

impl Scratch {
    fn new(name: &str) -> Self {
        let dir = std::env::temp_dir().join(format!("plant-sim-cli-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        Scratch(dir)
    }

    fn path(&self, name: &str) -> String {
        self.0.join(name).display().to_string()
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

#[test]
fn every_command_has_help() {
    for args in [&["--help"][..], &["simulate", "--help"], &["run", "--help"]] {
        let o = plant_sim(args);
        assert!(o.status.success(), "{args:?}: {}", stderr(&o));
        assert!(stdout(&o).contains("Usage: plant-sim"), "{args:?}");
    }
}

#[test]
fn simulate_json_reports_the_reference_peaks() {
    let o = plant_sim(&[
        "simulate",
        "--amplitude",
        "1",
        "--period",
        "0.4",
        "--hops",
        "4",
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = stdout(&o);
    assert_eq!(text.lines().count(), 1, "one JSON object: {text}");
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    let peaks: Vec<f64> = v["hop_peaks_n"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p.as_f64().unwrap())
        .collect();
    let expected = [1902.7, 3094.2, 3356.5, 3395.5];
    for (p, e) in peaks.iter().zip(expected) {
        assert!((p - e).abs() < 1e-3 * e, "{p} vs {e}");
    }
    assert!((v["max_peak_n"].as_f64().unwrap() - 3395.5).abs() < 3.4);
    assert_eq!(v["amplitude"], 1.0);
    assert_eq!(v["period_s"], 0.4);
    assert_eq!(v["above_threshold"], true);
}

#[test]
fn simulate_summary_is_readable() {
    let o = plant_sim(&[
        "simulate",
        "--amplitude",
        "0.05",
        "--period",
        "0.25",
        "--hops",
        "10",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = stdout(&o);
    assert!(text.contains("max peak 1136.0 N"), "{text}");
    assert!(text.contains("below the 3000 N threshold"), "{text}");
}

#[test]
fn a_lighter_plant_hops_lower() {
    let run = |mass: &str| {
        let o = plant_sim(&[
            "simulate",
            "--amplitude",
            "1",
            "--period",
            "0.4",
            "--hops",
            "3",
            "--json",
            "--mass",
            mass,
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
        (
            v["mass_kg"].as_f64().unwrap(),
            v["max_peak_n"].as_f64().unwrap(),
        )
    };
    let (light_kg, light_n) = run("28");
    let (heavy_kg, heavy_n) = run("35");
    assert_eq!((light_kg, heavy_kg), (28.0, 35.0));
    assert!(light_n < heavy_n, "{light_n} vs {heavy_n}");
}

#[test]
fn simulate_writes_a_trace_every_k_steps() {
    let dir = Scratch::new("trace");
    let trace = dir.path("trace.csv");
    let o = plant_sim(&[
        "simulate",
        "--amplitude",
        "1",
        "--period",
        "0.4",
        "--hops",
        "2",
        "--trace",
        &trace,
        "--trace-every",
        "4",
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(&trace).unwrap();
    let mut lines = text.lines();
    assert_eq!(
        lines.next(),
        Some(
            "t_s,excitation,activation,tendon_force_n,mtu_length_m,mtu_velocity_mps,actuator_force_n"
        )
    );
    // 0.8 s at 1 ms.
    assert_eq!(lines.count(), 800);
}

#[test]
fn bad_input_is_refused_with_exit_code_2_and_no_panic() {
    let dir = Scratch::new("bad");
    let broken = dir.path("broken.toml");
    std::fs::write(&broken, "[body]\nmass = -35.0\n").unwrap();
    let cases: [(&[&str], &str); 8] = [
        (
            &["simulate", "--amplitude", "1", "--period", "-0.4"],
            "period",
        ),
        (
            &["simulate", "--amplitude", "1.5", "--period", "0.4"],
            "amplitude",
        ),
        (
            &["simulate", "--amplitude", "nan", "--period", "0.4"],
            "amplitude",
        ),
        (
            &[
                "simulate",
                "--amplitude",
                "1",
                "--period",
                "0.4",
                "--params",
                "/nonexistent.toml",
            ],
            "/nonexistent.toml",
        ),
        (
            &[
                "simulate",
                "--amplitude",
                "1",
                "--period",
                "0.4",
                "--params",
                &broken,
            ],
            "body.mass",
        ),
        (
            &[
                "simulate",
                "--amplitude",
                "1",
                "--period",
                "0.4",
                "--mass",
                "0",
            ],
            "--mass",
        ),
        (
            &[
                "simulate",
                "--amplitude",
                "1",
                "--period",
                "0.4",
                "--trace",
                "/nonexistent/dir/t.csv",
            ],
            "/nonexistent/dir/t.csv",
        ),
        (
            &["simulate", "--amplitude", "x", "--period", "0.4"],
            "amplitude",
        ),
    ];
    for (args, mentions) in cases {
        let o = plant_sim(args);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(
            err.contains(mentions),
            "{args:?}: {err:?} does not mention {mentions}"
        );
        assert!(!err.contains("panicked"), "{args:?}: {err}");
        assert!(stdout(&o).is_empty(), "{args:?}");
    }
}

#[test]
fn the_studies_name_their_new_command_and_exit_2() {
    for (command, args) in [
        ("sweep", &["--out", "x"][..]),
        ("validate-model", &["--help"]),
        ("reproduce", &[]),
    ] {
        let o = plant_sim(&[&[command][..], args].concat());
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{command}: {err}");
        assert_eq!(err.lines().count(), 1, "{err}");
        assert!(
            err.contains(&format!("tendon-study {command}")),
            "{command}: {err}"
        );
        assert!(stdout(&o).is_empty());
    }
}
