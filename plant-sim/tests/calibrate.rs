//! `plant-sim calibrate` as a user runs it: a session simulated from a known
//! subject gives that subject back, and a broken trace gets a clear refusal.

mod common;

use common::{A_T, EPS_TOE, F0, K_T, L_TS, MASS_KG, R};
use std::process::Output;
use testkit::{Scratch, stderr, words};

fn plant_sim(args: &[&str]) -> Output {
    testkit::run(env!("CARGO_BIN_EXE_plant-sim"), args)
}

fn json(o: &Output) -> serde_json::Value {
    assert!(o.status.success(), "{}", stderr(o));
    serde_json::from_slice(&o.stdout).expect("one JSON object")
}

/// A subject as factors on the reference parameters.
struct Subject {
    mass: f64,
    lever_ratio: f64,
    max_isometric_force: f64,
    tendon_slack_length: f64,
    /// Of the tendon's linear stiffness (k_T × s, ε_toe / s).
    tendon_stiffness: f64,
}

/// 8–20 % off the reference in every parameter: the subject of the sessions
/// that are not about the range of subjects.
const OFF_THE_REFERENCE: [f64; 5] = [1.2, 1.08, 0.875, 1.055, 1.10];

impl Subject {
    /// The factors in the order of the fields.
    fn of(
        [
            mass,
            lever_ratio,
            max_isometric_force,
            tendon_slack_length,
            tendon_stiffness,
        ]: [f64; 5],
    ) -> Self {
        Subject {
            mass,
            lever_ratio,
            max_isometric_force,
            tendon_slack_length,
            tendon_stiffness,
        }
    }

    fn toml(&self) -> String {
        format!(
            "[muscle]\nmax_isometric_force = {}\ntendon_slack_length = {}\n\n[muscle.tendon]\ntoe_exponent = {}\ntoe_strain = {}\n\n[body]\nmass = {}\nlever_ratio = {}\n",
            F0 * self.max_isometric_force,
            L_TS * self.tendon_slack_length,
            K_T * self.tendon_stiffness,
            EPS_TOE / self.tendon_stiffness,
            MASS_KG * self.mass,
            R * self.lever_ratio,
        )
    }

    /// The true values under the names of the JSON report.
    fn truth(&self) -> [(&'static str, f64); 5] {
        let k_t = K_T * self.tendon_stiffness;
        let toe_strain = EPS_TOE / self.tendon_stiffness;
        [
            ("mass_kg", MASS_KG * self.mass),
            ("lever_ratio", R * self.lever_ratio),
            ("max_isometric_force_n", F0 * self.max_isometric_force),
            ("tendon_slack_length_m", L_TS * self.tendon_slack_length),
            (
                "tendon_normalized_stiffness",
                A_T * k_t * (k_t * toe_strain).exp(),
            ),
        ]
    }
}

fn peaks(o: &Output) -> Vec<f64> {
    json(o)["hop_peaks_n"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p.as_f64().unwrap())
        .collect()
}

#[test]
fn calibrate_has_help_naming_its_options() {
    let o = plant_sim(&["calibrate", "--help"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let help = String::from_utf8_lossy(&o.stdout);
    for option in [
        "--trace",
        "--json",
        "--out",
        "--params",
        "--force",
        "--max-iterations",
    ] {
        assert!(help.contains(option), "{option} missing from:\n{help}");
    }
}

#[test]
fn a_simulated_subject_comes_back_within_two_percent_from_the_defaults() {
    let scratch = Scratch::new("plant-sim-calib", "recover");
    // Mass 20 % off, the lever ratio and the muscle 5–15 % off, in both
    // directions; open loop and with an actuator in the loop (which the mass
    // fit must account for). Factors on mass, lever ratio, F0, slack length
    // and stiffness, in the order of `Subject::of`.
    #[rustfmt::skip]
    let cases = [
        (OFF_THE_REFERENCE, "--amplitude 1 --period 0.4 --controller none"),
        ([0.8, 1.10, 1.125, 0.92, 0.87], "--amplitude 1 --period 0.4 --controller none"),
        ([1.2, 1.12, 1.10, 0.93, 1.15], "--amplitude 0.7 --period 0.5 --controller pd"),
        ([0.8, 0.94, 0.90, 1.08, 0.90], "--amplitude 0.9 --period 0.35 --controller nmpc"),
    ];
    for (i, (factors, condition)) in cases.into_iter().enumerate() {
        let subject = Subject::of(factors);
        let truth_file = scratch.path(&format!("subject-{i}.toml"));
        let trace = scratch.path(&format!("session-{i}.csv"));
        let fitted = scratch.path(&format!("fitted-{i}.toml"));
        std::fs::write(&truth_file, subject.toml()).unwrap();
        let mut simulate = vec!["simulate", "--params", &truth_file, "--hops", "3", "--json"];
        simulate.extend(words(condition));
        let truth_peaks = peaks(&plant_sim(&[&simulate[..], &["--trace", &trace]].concat()));

        let report = json(&plant_sim(&[
            "calibrate",
            "--trace",
            &trace,
            "--json",
            "--out",
            &fitted,
        ]));
        for (name, truth) in subject.truth() {
            let estimate = report[name]["estimate"].as_f64().unwrap();
            let error = estimate / truth - 1.0;
            eprintln!(
                "case {i}: {name} truth {truth:.6} estimate {estimate:.6} ({:+.2e})",
                error
            );
            assert!(
                error.abs() < 0.02,
                "case {i}: {name} = {estimate}, truth {truth}"
            );
            let (low, high) = (
                report[name]["ci95_low"].as_f64().unwrap(),
                report[name]["ci95_high"].as_f64().unwrap(),
            );
            assert!(
                low <= estimate && estimate <= high,
                "case {i}: {name} interval"
            );
        }
        assert_eq!(report["converged"], true, "case {i}");
        for fit in ["body_fit", "muscle_fit"] {
            assert_eq!(
                report[fit]["converged"], true,
                "case {i}: {fit}: {}",
                report[fit]
            );
        }
        // The written file loads in `simulate --params` and is the subject.
        simulate[2] = &fitted;
        let fitted_peaks = peaks(&plant_sim(&simulate));
        assert_eq!(fitted_peaks.len(), truth_peaks.len());
        for (f, t) in fitted_peaks.iter().zip(&truth_peaks) {
            assert!(
                (f - t).abs() < 1.0,
                "case {i}: peaks {fitted_peaks:?} vs {truth_peaks:?}"
            );
        }
    }
}

fn refused(scratch: &Scratch, name: &str, text: &str, expected: &str) {
    let path = scratch.path(name);
    std::fs::write(&path, text).unwrap();
    let o = plant_sim(&["calibrate", "--trace", &path, "--json"]);
    let message = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{name}: {message}");
    assert!(!message.contains("panicked"), "{name}: {message}");
    assert!(
        message.contains(name),
        "{name}: the file is not named: {message}"
    );
    assert!(
        message.contains(expected),
        "{name}: `{expected}` not in: {message}"
    );
    assert!(o.stdout.is_empty(), "{name}: printed a result");
}

#[test]
fn a_corrupt_or_too_short_trace_is_refused_with_the_reason_and_exit_2() {
    let scratch = Scratch::new("plant-sim-calib", "refuse");
    let session = scratch.path("session.csv");
    let o = plant_sim(
        &[
            &words("simulate --amplitude 1 --period 0.4 --hops 2 --trace")[..],
            &[&session],
        ]
        .concat(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let good = std::fs::read_to_string(&session).unwrap();
    let lines: Vec<&str> = good.lines().collect();
    let with_line = |n: usize, replacement: &str| {
        let mut copy = lines.clone();
        copy[n - 1] = replacement;
        copy.join("\n")
    };
    // Line `n` with field `column` replaced by `value`.
    let with_field = |n: usize, column: usize, value: &str| {
        let mut fields: Vec<&str> = lines[n - 1].split(',').collect();
        fields[column] = value;
        with_line(n, &fields.join(","))
    };
    let refuse = |name: &str, text: &str, expected: &str| refused(&scratch, name, text, expected);
    let without_force = lines[0].replace("tendon_force_n", "force");
    refuse(
        "no-force.csv",
        &with_line(1, &without_force),
        "no column `tendon_force_n`",
    );
    refuse(
        "not-a-number.csv",
        &with_field(100, 3, "12o4.5"),
        "line 100: column `tendon_force_n`: `12o4.5`",
    );
    refuse(
        "nan.csv",
        &with_field(100, 3, "NaN"),
        "line 100: column `tendon_force_n`: `NaN`",
    );
    refuse(
        "time-back.csv",
        &with_field(500, 0, "0.001"),
        "line 500: time 0.001 s",
    );
    let last = lines.len();
    refuse(
        "span-1e300.csv",
        &with_field(last, 0, "1e300"),
        &format!(
            "line {last}: column `t_s`: time 1e300 s is 1e300 s after the first row's 0 s; a recording spans at most 14400 s (4 h)"
        ),
    );
    refuse(
        "short-row.csv",
        &with_line(7, "0.1,0.2"),
        "line 7: 2 fields",
    );
    refuse("empty.csv", "", "empty");
    // One hop: the session cut at 0.35 s, before the second burst.
    let one_hop: Vec<&str> = lines.iter().take(1 + 1400).copied().collect();
    refuse("one-hop.csv", &one_hop.join("\n"), "1 hop(s)");
    // No tendon force at all: the muscle parameters are not excited.
    let slack: Vec<String> = lines
        .iter()
        .enumerate()
        .map(|(i, l)| {
            if i == 0 {
                return (*l).to_owned();
            }
            let mut f: Vec<&str> = l.split(',').collect();
            f[3] = "0.0";
            f.join(",")
        })
        .collect();
    refuse("slack.csv", &slack.join("\n"), "not excited");
    let missing = scratch.path("missing.csv");
    let o = plant_sim(&["calibrate", "--trace", &missing]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("missing.csv"), "{}", stderr(&o));
}

/// A subject's session, simulated (3 hops, A 1, T 0.4 s).
fn subject_session(scratch: &Scratch) -> String {
    let subject = Subject::of(OFF_THE_REFERENCE);
    let truth_file = scratch.path("subject.toml");
    let trace = scratch.path("session.csv");
    std::fs::write(&truth_file, subject.toml()).unwrap();
    let o = plant_sim(
        &[
            &words("simulate --amplitude 1 --period 0.4 --hops 3")[..],
            &["--params", &truth_file, "--trace", &trace],
        ]
        .concat(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    trace
}

#[test]
fn a_fit_that_does_not_converge_exits_3_and_writes_no_file_unless_forced() {
    let scratch = Scratch::new("plant-sim-calib", "unconverged");
    let trace = subject_session(&scratch);
    let out = scratch.path("fitted.toml");
    // One iteration from the defaults cannot land on a subject 8–20 % off them.
    let o = plant_sim(&[
        "calibrate",
        "--trace",
        &trace,
        "--json",
        "--out",
        &out,
        "--max-iterations",
        "1",
    ]);
    let message = stderr(&o);
    assert_eq!(o.status.code(), Some(3), "{message}");
    assert!(message.contains("did not converge"), "{message}");
    assert!(message.contains("--out not written"), "{message}");
    assert!(!message.contains("panicked"), "{message}");
    let report: serde_json::Value = serde_json::from_slice(&o.stdout).expect("the report");
    assert_eq!(report["converged"], false);
    assert_eq!(report["out"], serde_json::Value::Null);
    assert!(!std::path::Path::new(&out).exists(), "--out was written");

    let forced = plant_sim(&[
        "calibrate",
        "--trace",
        &trace,
        "--out",
        &out,
        "--max-iterations",
        "1",
        "--force",
    ]);
    assert_eq!(forced.status.code(), Some(3), "{}", stderr(&forced));
    assert!(String::from_utf8_lossy(&forced.stdout).contains("NOT converged"));
    let written = std::fs::read_to_string(&out).expect("--force writes --out");
    assert!(written.contains("lever_ratio"), "{written}");

    let o = plant_sim(&["calibrate", "--trace", &trace, "--max-iterations", "0"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
}

#[test]
fn a_bowden_session_gives_back_its_actuator_within_five_percent() {
    let scratch = Scratch::new("plant-sim-calibrate", "bowden");
    let trace = scratch.path("bowden.csv");
    let o = plant_sim(
        &[
            &words(
                "simulate --amplitude 1 --period 0.4 --hops 4 --controller pd --actuator bowden",
            )[..],
            &["--trace", &trace],
        ]
        .concat(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let report = json(&plant_sim(&["calibrate", "--trace", &trace, "--json"]));
    let actuator = &report["actuator"];
    for (key, truth) in [
        ("tau_ms", 20.0),
        ("delay_ms", 5.0),
        ("rate_n_per_s", 10_000.0),
    ] {
        let estimate = actuator[key]["estimate"].as_f64().unwrap_or(f64::NAN);
        assert!(
            (estimate - truth).abs() <= 0.05 * truth,
            "{key}: {estimate} against {truth}: {actuator}"
        );
        let (low, high) = (&actuator[key]["ci95_low"], &actuator[key]["ci95_high"]);
        assert!(low.as_f64().unwrap() <= high.as_f64().unwrap(), "{key}");
    }
    // A trace without the column still calibrates the subject, and says so.
    let ideal = scratch.path("ideal.csv");
    let o = plant_sim(
        &[
            &words("simulate --amplitude 1 --period 0.4 --hops 3")[..],
            &["--trace", &ideal],
        ]
        .concat(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let report = json(&plant_sim(&["calibrate", "--trace", &ideal, "--json"]));
    assert!(report["actuator"].is_null(), "{}", report["actuator"]);
}
