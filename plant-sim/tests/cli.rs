//! The `plant-sim` binary as a user runs it: outputs, files, and refusals.

use std::process::Output;
use testkit::{Scratch, assert_refused, assert_success, stderr, stdout, words};

fn plant_sim(args: &[&str]) -> Output {
    testkit::run(env!("CARGO_BIN_EXE_plant-sim"), args)
}

/// `plant-sim simulate --amplitude 1 --period 0.4` with `more` after it.
fn simulate_reference(more: &[&str]) -> Output {
    plant_sim(&[&words("simulate --amplitude 1 --period 0.4")[..], more].concat())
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
    let text = assert_success(&simulate_reference(&words("--hops 4 --json")));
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
    let o = plant_sim(&words("simulate --amplitude 0.05 --period 0.25 --hops 10"));
    let text = assert_success(&o);
    assert!(text.contains("max peak 1136.0 N"), "{text}");
    assert!(text.contains("below the 3000 N threshold"), "{text}");
}

#[test]
fn a_lighter_plant_hops_lower() {
    let run = |mass: &str| {
        let o = simulate_reference(&[&words("--hops 3 --json --mass")[..], &[mass]].concat());
        let v: serde_json::Value = serde_json::from_str(&assert_success(&o)).unwrap();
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
    let dir = Scratch::new("plant-sim-cli", "trace");
    let trace = dir.path("trace.csv");
    let o = simulate_reference(&[
        "--hops",
        "2",
        "--trace",
        &trace,
        "--trace-every",
        "4",
        "--json",
    ]);
    assert_success(&o);
    let text = std::fs::read_to_string(&trace).unwrap();
    let mut lines = text.lines();
    assert_eq!(
        lines.next(),
        Some(
            "t_s,excitation,activation,tendon_force_n,mtu_length_m,mtu_velocity_mps,actuator_force_n,measured_excitation,commanded_actuator_force_n,raw_emg_mv"
        )
    );
    // 0.8 s at 1 ms.
    assert_eq!(lines.count(), 800);
}

#[test]
fn bad_input_is_refused_with_exit_code_2_and_no_panic() {
    let dir = Scratch::new("plant-sim-cli", "bad");
    let broken = dir.path("broken.toml");
    std::fs::write(&broken, "[body]\nmass = -35.0\n").unwrap();
    let missing_params = words("simulate --amplitude 1 --period 0.4 --params /nonexistent.toml");
    let broken_params = [
        &words("simulate --amplitude 1 --period 0.4 --params")[..],
        &[&broken],
    ]
    .concat();
    let no_mass = words("simulate --amplitude 1 --period 0.4 --mass 0");
    let bad_trace = words("simulate --amplitude 1 --period 0.4 --trace /nonexistent/dir/t.csv");
    let cases: [(&[&str], &str); 8] = [
        (&words("simulate --amplitude 1 --period -0.4"), "period"),
        (&words("simulate --amplitude 1.5 --period 0.4"), "amplitude"),
        (&words("simulate --amplitude nan --period 0.4"), "amplitude"),
        (&missing_params, "/nonexistent.toml"),
        (&broken_params, "body.mass"),
        (&no_mass, "--mass"),
        (&bad_trace, "/nonexistent/dir/t.csv"),
        (&words("simulate --amplitude x --period 0.4"), "amplitude"),
    ];
    for (args, mentions) in cases {
        let o = plant_sim(args);
        assert_refused(&o, &format!("{args:?}"), mentions);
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

#[test]
fn simulate_json_carries_the_person_and_the_controller_estimates() {
    let dir = Scratch::new("plant-sim-cli", "person");
    let trace = dir.path("trace.csv");
    let person = words(
        "--hops 5 --controller nmpc --amplitude-cv 0.1 --period-cv 0.05 --emg-noise 0.05 --start-s 0.5 --seed 3",
    );
    let o = simulate_reference(&[&person[..], &["--trace", &trace, "--json"]].concat());
    let v: serde_json::Value = serde_json::from_str(&assert_success(&o)).unwrap();
    let list = |key: &str| -> Vec<f64> {
        v[key]
            .as_array()
            .unwrap_or_else(|| panic!("{key}"))
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect()
    };
    let (peaks, starts) = (list("hop_peaks_n"), list("hop_start_s"));
    assert_eq!((peaks.len(), starts.len()), (5, 5));
    assert_eq!(starts[0], 0.5);
    assert_eq!(v["excitation_source"], "predicted");
    assert_eq!(v["mass_source"], "estimated");
    assert!(v["mean_actuator_force_before_start_n"].as_f64().unwrap() <= 1.0);
    let mass_kg = v["mass_estimate_kg"].as_f64().unwrap();
    assert!((20.0..=60.0).contains(&mass_kg), "{mass_kg}");
    assert!(v["excitation_prediction_rmse"].as_f64().unwrap() >= 0.0);
    // Hop k's peak is the largest tendon force over [t_k, t_{k+1}) of the trace.
    let rows = testkit::trace::csv_rows(&std::fs::read_to_string(&trace).unwrap());
    let mut ends = starts[1..].to_vec();
    ends.push(f64::INFINITY);
    for k in 0..5 {
        let peak = rows
            .iter()
            .filter(|r| r[0] >= starts[k] - 1e-7 && r[0] < ends[k] - 1e-7)
            .map(|r| r[3])
            .fold(0.0, f64::max);
        assert!(
            (peak - peaks[k]).abs() < 1e-3,
            "hop {k}: {peak} vs {}",
            peaks[k]
        );
    }
    // Standing until the start: no excitation, but a noisy measured one.
    let standing: Vec<&Vec<f64>> = rows.iter().filter(|r| r[0] < 0.5).collect();
    assert!(standing.iter().all(|r| r[1] == 0.0));
    assert!(standing.iter().any(|r| r[7] > 0.0));
    // Without --start-s the field is absent.
    let o = simulate_reference(&words("--hops 2 --json"));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert!(v.get("mean_actuator_force_before_start_n").is_none());
    assert_eq!(v["excitation_prediction_rmse"], serde_json::Value::Null);
}

#[test]
fn bad_person_and_source_options_are_refused_with_exit_code_2() {
    for (extra, mentions) in [
        ("--amplitude-cv -0.1", "amplitude_cv"),
        ("--period-cv nan", "period_cv"),
        (
            "--period-to 0.3 --change-start-s 2 --change-end-s 1",
            "change_end_s",
        ),
        ("--period-to 0.3", "change"),
        ("--start-s -1", "start_s"),
        ("--emg-noise -0.05", "emg_noise"),
        ("--emg-delay-ms inf", "emg_delay_ms"),
        ("--excitation-source psychic", "excitation"),
    ] {
        let o = simulate_reference(&words(extra));
        assert_refused(&o, extra, mentions);
    }
    let o = plant_sim(&["run", "--amplitude-cv", "-1", "--pacing", "lockstep"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("amplitude_cv"), "{}", stderr(&o));
}

#[test]
fn bad_device_options_are_refused_with_exit_code_2() {
    for (extra, mentions) in [
        ("--actuator hydraulic", "hydraulic"),
        ("--actuator-tau-ms -1", "--actuator-tau-ms"),
        ("--actuator-delay-ms nan", "--actuator-delay-ms"),
        ("--actuator-rate-n-per-s 0", "--actuator-rate-n-per-s"),
        ("--emg-source telepathy", "telepathy"),
        ("--emg-source raw --emg-gain-mv 0", "emg_gain_mv"),
        ("--emg-source raw --emg-floor-mv -0.1", "emg_floor_mv"),
        ("--emg-source raw --emg-mvc-mv inf", "mvc_mv"),
    ] {
        let o = simulate_reference(&words(extra));
        assert_refused(&o, extra, mentions);
        assert!(stdout(&o).is_empty(), "{extra}");
    }
}

/// One column of a trace by name.
fn column(text: &str, name: &str) -> Vec<String> {
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let i = header.iter().position(|h| *h == name).unwrap();
    lines
        .map(|l| l.split(',').nth(i).unwrap_or("").to_owned())
        .collect()
}

#[test]
fn a_lagging_actuator_and_raw_emg_show_in_the_trace_and_the_json() {
    let dir = Scratch::new("plant-sim-cli", "device");
    let trace = dir.path("trace.csv");
    let o = simulate_reference(
        &[
            &words("--hops 3 --controller pd --actuator bowden --actuator-rate-n-per-s 8000")[..],
            &words("--emg-source raw --emg-gain-mv 2 --json --trace")[..],
            &[&trace],
        ]
        .concat(),
    );
    assert_success(&o);
    let json: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(json["actuator"]["preset"], "bowden");
    assert_eq!(json["actuator"]["tau_ms"], 20.0);
    assert_eq!(json["actuator"]["rate_n_per_s"], 8000.0);
    assert_eq!(json["emg"]["source"], "raw");
    assert_eq!(json["emg"]["gain_mv"], 2.0);
    // A calibrated MVC on the doubled amplifier: 2 · √(2/π).
    let mvc_mv = json["emg"]["mvc_mv"].as_f64().unwrap();
    assert!((mvc_mv - 1.5958).abs() < 1e-3, "{mvc_mv}");
    let text = std::fs::read_to_string(&trace).unwrap();
    let number = |v: &String| v.parse::<f64>().unwrap();
    let applied: Vec<f64> = column(&text, "actuator_force_n")
        .iter()
        .map(number)
        .collect();
    let commanded: Vec<f64> = column(&text, "commanded_actuator_force_n")
        .iter()
        .map(number)
        .collect();
    assert!(commanded.iter().any(|&c| c > 100.0), "PD assisted");
    // The lag and the delay: the applied force is not the command, and
    // never changes by more than R·dt = 2 N in one step.
    assert!(
        applied
            .iter()
            .zip(&commanded)
            .any(|(a, c)| (a - c).abs() > 10.0)
    );
    assert!(
        applied
            .windows(2)
            .all(|w| (w[1] - w[0]).abs() <= 2.0 + 1e-6)
    );
    let raw = column(&text, "raw_emg_mv");
    assert!(
        raw.iter()
            .all(|v| v.parse::<f64>().is_ok_and(f64::is_finite) || v.is_empty())
    );
    assert!(raw.iter().filter(|v| !v.is_empty()).count() > raw.len() / 2);
}

#[test]
fn the_ideal_actuator_applies_every_command_and_an_envelope_has_no_raw_emg() {
    let dir = Scratch::new("plant-sim-cli", "ideal");
    let trace = dir.path("trace.csv");
    let o =
        simulate_reference(&[&words("--hops 2 --controller pd --trace")[..], &[&trace]].concat());
    assert_success(&o);
    let text = std::fs::read_to_string(&trace).unwrap();
    assert_eq!(
        column(&text, "actuator_force_n"),
        column(&text, "commanded_actuator_force_n")
    );
    assert!(column(&text, "raw_emg_mv").iter().all(|v| v == "nan"));
}

#[test]
fn the_raw_emg_trace_holds_every_2_khz_sample_the_chain_filtered() {
    let dir = Scratch::new("plant-sim-cli", "raw-emg");
    let (trace, raw) = (dir.path("trace.csv"), dir.path("raw.csv"));
    let o = simulate_reference(
        &[
            &words("--hops 2 --controller pd --emg-source raw --trace-every 4 --trace")[..],
            &[&trace, "--raw-emg-trace", &raw],
        ]
        .concat(),
    );
    assert_success(&o);
    let raw_text = std::fs::read_to_string(&raw).unwrap();
    let trace_text = std::fs::read_to_string(&trace).unwrap();
    let numbers = |text: &str, name: &str| -> Vec<f64> {
        column(text, name)
            .iter()
            .map(|v| v.parse().unwrap())
            .collect()
    };
    let (raw_t, raw_mv) = (numbers(&raw_text, "t_s"), numbers(&raw_text, "raw_emg_mv"));
    let sample_t = numbers(&trace_text, "t_s");
    // 2 kHz over the run's 0.8 s: one raw sample more than twice the
    // samples, less the half step after the last.
    assert_eq!(raw_t.len(), 2 * sample_t.len() - 1);
    assert!(
        raw_t
            .iter()
            .enumerate()
            .all(|(j, &t)| (t - j as f64 / 2000.0).abs() < 1e-9)
    );
    // The trace's raw_emg_mv is the newest raw sample at each sensor
    // sample: every even one, to the trace's 6 decimals.
    for (n, held) in numbers(&trace_text, "raw_emg_mv").iter().enumerate() {
        assert!(
            (held - raw_mv[2 * n]).abs() <= 5e-7,
            "{n}: {held} vs {}",
            raw_mv[2 * n]
        );
    }
    let refused = simulate_reference(&[&words("--hops 2 --raw-emg-trace")[..], &[&raw]].concat());
    assert_refused(
        &refused,
        "--raw-emg-trace without raw EMG",
        "needs --emg-source raw",
    );
}
