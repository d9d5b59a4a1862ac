//! A bad configuration or command line: exit code 2, a message that names
//! the file, the key and the line, and nothing started.

use integration_tests::{Rig, bins};
use std::process::Command;
use std::time::{Duration, Instant};

fn run(cmd: &mut Command) -> (Option<i32>, String) {
    let out = cmd.output().expect("runs");
    let text =
        String::from_utf8_lossy(&out.stderr).into_owned() + &String::from_utf8_lossy(&out.stdout);
    (out.status.code(), text)
}

/// Nothing of a refused configuration may have started: no file in
/// /dev/shm of the rig's prefix.
fn finish_unstarted(rig: Rig) {
    assert!(
        rig.sandbox.shm_files().is_empty(),
        "a refused configuration started something"
    );
    rig.finish();
}

#[test]
fn tendond_with_a_bad_configuration_exits_2_naming_the_key_and_line() {
    let rig = Rig::new("cfg");
    let cases = [
        // A value of the wrong type: a parse error with its line.
        (
            "[service]\ncpu = 1\nsensor_deadline_ms = \"soon\"\n",
            "sensor_deadline_ms",
            ":3",
        ),
        // A value outside its range.
        (
            "[service]\n\nsensor_deadline_ms = -5.0\n",
            "sensor_deadline_ms",
            ":3",
        ),
        // A key that does not exist.
        ("[service]\ninstance = \"x\"\ncpuu = 1\n", "cpuu", ":3"),
    ];
    for (i, (text, key, line)) in cases.iter().enumerate() {
        let path = rig.path(&format!("bad-{i}.toml"));
        std::fs::write(&path, text).unwrap();
        let mut cmd = Command::new(&bins().tendond);
        cmd.arg("--config")
            .arg(&path)
            .args(["--instance", &rig.instance]);
        rig.sandbox.apply(&mut cmd);
        let (code, message) = run(&mut cmd);
        assert_eq!(code, Some(2), "{text}\n{message}");
        assert!(message.contains(key), "key {key} not named: {message}");
        assert!(
            message.contains(&format!("bad-{i}.toml{line}")),
            "file:line not named: {message}"
        );
    }
    finish_unstarted(rig);
}

#[test]
fn plant_sim_run_with_bad_options_exits_2_and_says_which() {
    let rig = Rig::new("args");
    let cases: [(&[&str], &str); 5] = [
        (&["--amplitude", "3"], "amplitude"),
        (&["--sample-hz", "300"], "sample-hz"),
        (&["--inject", "boom@3"], "boom@3"),
        (&["--instance", "a/b"], "instance"),
        (&["--pacing", "sometimes"], "pacing"),
    ];
    for (args, named) in cases {
        let mut cmd = Command::new(&bins().plant);
        cmd.arg("run").args(args).args(["--wait-controller-s", "0"]);
        rig.sandbox.apply(&mut cmd);
        let (code, message) = run(&mut cmd);
        assert_eq!(code, Some(2), "{args:?}: {message}");
        assert!(message.contains(named), "{args:?}: {message}");
    }
    let params = rig.path("params.toml");
    std::fs::write(&params, "[body]\nmass = 35.0\nwings = 2\n").unwrap();
    let mut cmd = Command::new(&bins().plant);
    cmd.args(["run", "--params"]).arg(&params);
    rig.sandbox.apply(&mut cmd);
    let (code, message) = run(&mut cmd);
    assert_eq!(code, Some(2), "{message}");
    assert!(
        message.contains("wings") && message.contains("params.toml"),
        "{message}"
    );
    assert!(rig.sandbox.shm_files().is_empty());
    rig.finish();
}

/// Malformed files of every kind, each with the key its message must name.
/// `--check-config` and a start refuse them alike, within 2 s, never by a panic.
const MALFORMED: [(&str, &str, &str); 12] = [
    ("wrong-type", "[service]\ncpu = \"one\"\n", "service.cpu"),
    (
        "unknown-key",
        "[controller.nmpc]\nqp_tolerence = 1e-5\n",
        "controller.nmpc.qp_tolerence",
    ),
    (
        "nan",
        "[controller.limits]\nactuator_max = nan\n",
        "controller.limits.actuator_max",
    ),
    (
        "min-above-max",
        "[controller.limits]\nactuator_min = 2000.0\n",
        "controller.limits.actuator_min",
    ),
    (
        "horizon-min-above-max",
        "[controller.limits]\nhorizon_min = 0.2\n",
        "controller.limits.horizon_min",
    ),
    (
        "negative-period",
        "[expected_excitation]\nperiod_s = -0.4\n",
        "expected_excitation.period_s",
    ),
    (
        "unknown-enum",
        "[controller]\ndesired = \"sometimes\"\n",
        "controller.desired",
    ),
    (
        "zero-tolerance",
        "[controller.nmpc]\nqp_tolerance = 0.0\n",
        "controller.nmpc.qp_tolerance",
    ),
    (
        "infinite-gain",
        "[controller.limits]\npd_kp = inf\n",
        "controller.limits.pd_kp",
    ),
    (
        "truncated",
        "[controller.limits\nthreshold = 30",
        "controller.limits",
    ),
    ("empty-key", "[service]\n= 3\n", "service"),
    (
        "bad-parameter-file",
        "[service]\nmodel_params = \"params-bad.toml\"\n",
        "body.mass",
    ),
];

fn assert_refused(rig: &Rig, args: &[&str], name: &str, key: &str) -> String {
    let mut cmd = Command::new(&bins().tendond);
    cmd.args(args)
        .args(["--instance", &rig.instance, "--no-realtime"]);
    rig.sandbox.apply(&mut cmd);
    let started = Instant::now();
    let (code, message) = run(&mut cmd);
    let took = started.elapsed();
    assert_eq!(code, Some(2), "{name}: {message}");
    assert!(took < Duration::from_secs(2), "{name}: took {took:?}");
    assert!(
        message.contains(key),
        "{name}: key {key} not named: {message}"
    );
    assert!(
        message.contains(".toml"),
        "{name}: no file named: {message}"
    );
    assert!(!message.contains("panicked"), "{name}: {message}");
    message
}

#[test]
fn every_malformed_configuration_exits_2_within_2_s_naming_its_key() {
    let rig = Rig::new("malformed");
    std::fs::write(rig.path("params-bad.toml"), "[body]\nmass = -35.0\n").unwrap();
    for (name, text, key) in MALFORMED {
        let path = rig.path(&format!("{name}.toml"));
        std::fs::write(&path, text).unwrap();
        let file = path.to_str().unwrap();
        let message = assert_refused(&rig, &["--check-config", file], name, key);
        eprintln!("{name}: {}", message.trim());
        assert_refused(&rig, &["--config", file, "--duration-s", "1"], name, key);
    }
    let empty = rig.path("empty.toml");
    std::fs::write(&empty, "").unwrap();
    let mut cmd = Command::new(&bins().tendond);
    cmd.arg("--check-config").arg(&empty);
    let (code, message) = run(&mut cmd);
    assert_eq!(code, Some(0), "an empty file is the defaults: {message}");
    assert_eq!(message.trim().lines().count(), 1, "{message}");
    assert!(message.contains("configuration OK"), "{message}");
    finish_unstarted(rig);
}

#[test]
fn the_deployed_configuration_checks_ok_and_logs_carry_no_colour_codes() {
    let deployed = concat!(env!("CARGO_MANIFEST_DIR"), "/../deploy/tendond.toml");
    let out = Command::new(&bins().tendond)
        .args(["--check-config", deployed])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(0));
    assert!(String::from_utf8_lossy(&out.stdout).contains("configuration OK"));
    // A start that fails after logging (no plant, a 0.3 s run) logs to a pipe.
    let rig = Rig::new("nocolour");
    let mut cmd = Command::new(&bins().tendond);
    cmd.args(["--instance", &rig.instance, "--no-realtime", "--cpu", "-1"])
        .args(["--duration-s", "0.3"]);
    rig.sandbox.apply(&mut cmd);
    let out = cmd.output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("tendond running"), "{stderr}");
    assert!(
        !stderr.contains('\u{1b}'),
        "ANSI escape in piped logs: {stderr:?}"
    );
    rig.finish();
}
