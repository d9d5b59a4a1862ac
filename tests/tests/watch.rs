//! `tendond watch`: the telemetry stream of a running tendond, read by a
//! separate process. `--json` must see (almost) every cycle; without a
//! tendond it says so instead of failing obscurely.

use integration_tests::{Rig, Supervised};
use std::fs::File;
use std::path::PathBuf;
use std::process::Command;
use std::time::Duration;
use testkit::json::{counter_span, json_lines};
use testkit::watch::assert_watch_stream;

/// `tendond watch ARGS` on the rig's instance, stdout and stderr to files.
fn watch(rig: &Rig, args: &[&str]) -> (Supervised, PathBuf, PathBuf) {
    let out = rig.path("watch.out");
    let err = rig.path("watch.err");
    let mut cmd = Command::new(&rig.bins.tendond);
    cmd.arg("watch")
        .args(["--instance", &rig.instance])
        .args(args)
        .stdout(File::create(&out).expect("stdout file"))
        .stderr(File::create(&err).expect("stderr file"));
    rig.sandbox.apply(&mut cmd);
    (
        Supervised::spawn("watch", &mut cmd).expect("spawn watch"),
        out,
        err,
    )
}

#[test]
fn watch_json_receives_at_least_95_percent_of_the_cycles() {
    let rig = Rig::exclusive("watch");
    let (mut tendond, mut plant) =
        rig.serving_realtime("--duration-s 8 --amplitude 1 --period 0.4");
    let (mut w, out, err) = watch(&rig, &["--json", "--duration-s", "3"]);
    let status = w.wait_timeout(Duration::from_secs(20));
    let stderr = std::fs::read_to_string(&err).unwrap_or_default();
    assert!(
        status.is_some_and(|s| s.success()),
        "watch: {status:?}\n{stderr}"
    );
    rig.expect_success(&mut plant, Duration::from_secs(60));
    rig.stop_ok(&mut tendond);

    let lines = json_lines(&std::fs::read_to_string(&out).expect("watch output"));
    let n = lines.len();
    assert!(n > 0, "no lines\n{stderr}\n{}", rig.logs());
    let (cycles, ticks) = (counter_span(&lines, "cycles"), counter_span(&lines, "tick"));
    let s = rig.plant_summary("p");
    eprintln!(
        "watch: {n} lines over {cycles} cycles and {ticks} ticks; plant host stalls {}",
        s.host_stalls
    );
    // The stream loses nothing of what tendond answered.
    assert_watch_stream(&lines, 3000.0, s.host_stalls);
    // 3 s of 10 ms ticks, every one answered unless the host stalled.
    assert!(n >= 250, "{n} lines in 3 s");
    for v in &lines {
        assert!(v["tendon_force_n"].as_f64().is_some(), "{v}");
        assert!(
            v["mass_estimate_kg"].as_f64().is_some_and(|m| m > 0.0),
            "{v}"
        );
    }
    rig.finish();
}

#[test]
fn watch_without_a_tendond_says_so() {
    let rig = Rig::new("nowatch");
    let (mut w, out, err) = watch(&rig, &["--json", "--duration-s", "2"]);
    let status = w.wait_timeout(Duration::from_secs(20)).expect("watch ends");
    let stderr = std::fs::read_to_string(&err).unwrap_or_default();
    assert_eq!(status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains(&format!("no tendond on instance {}", rig.instance)),
        "{stderr}"
    );
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert_eq!(std::fs::read_to_string(&out).unwrap_or_default(), "");
    rig.finish();
}

#[test]
fn watch_refuses_a_bad_duration_and_a_dashboard_without_a_terminal() {
    let rig = Rig::new("badwatch");
    for (args, wanted) in [
        (&["--json", "--duration-s", "0"][..], "--duration-s"),
        (&["--json", "--duration-s", "nan"][..], "--duration-s"),
        (&["--duration-s", "1"][..], "needs a terminal"),
    ] {
        let (mut w, _, err) = watch(&rig, args);
        let status = w.wait_timeout(Duration::from_secs(20)).expect("watch ends");
        let stderr = std::fs::read_to_string(&err).unwrap_or_default();
        assert_eq!(status.code(), Some(2), "{args:?}: {stderr}");
        assert!(stderr.contains(wanted), "{args:?}: {stderr}");
    }
    rig.finish();
}
