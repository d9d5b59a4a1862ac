//! A bad configuration or command line: exit code 2, a message that names
//! the file, the key and the line, and nothing started.

use integration_tests::{Rig, bins};
use std::process::Command;

fn run(cmd: &mut Command) -> (Option<i32>, String) {
    let out = cmd.output().expect("runs");
    let text =
        String::from_utf8_lossy(&out.stderr).into_owned() + &String::from_utf8_lossy(&out.stdout);
    (out.status.code(), text)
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
    assert!(
        rig.sandbox.shm_files().is_empty(),
        "a refused configuration started something"
    );
    rig.finish();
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
