//! Live parameters: `tendond set` changes the threshold of a running daemon
//! at the decision tick it acknowledges, the plant's hop peaks follow, and
//! refused changes leave the daemon undisturbed.

use integration_tests::{Rig, assert_excused_share, describe, eventually};
use serde_json::Value;
use std::process::Command;
use std::time::Duration;

/// The plant's ZOH period: tick k starts at plant time k · ZOH_S.
const ZOH_S: f64 = 0.01;

struct Run {
    code: i32,
    stdout: String,
    stderr: String,
}

impl Run {
    fn json(&self) -> Value {
        serde_json::from_str(self.stdout.trim())
            .unwrap_or_else(|e| panic!("{e}: {}\n{}", self.stdout, self.stderr))
    }
}

/// `tendond ARGS --instance <the rig's>` in the rig's sandbox.
fn tendond(rig: &Rig, args: &[&str]) -> Run {
    let mut cmd = Command::new(&rig.bins.tendond);
    cmd.args(args).args(["--instance", &rig.instance]);
    rig.sandbox.apply(&mut cmd);
    let out = cmd.output().expect("tendond runs");
    let run = Run {
        code: out.status.code().unwrap_or(-1),
        stdout: String::from_utf8_lossy(&out.stdout).into_owned(),
        stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
    };
    eprintln!(
        "tendond {}: exit {}\n{}{}",
        args.join(" "),
        run.code,
        run.stdout,
        run.stderr
    );
    run
}

#[test]
fn a_lower_threshold_holds_from_the_second_hop_after_its_tick() {
    let rig = Rig::exclusive("live");
    let (mut daemon, mut plant) = rig.serving_realtime("--duration-s 7 --amplitude 1 --period 0.4");
    // A few hops under the configured threshold first.
    std::thread::sleep(Duration::from_millis(2200));

    for (bad, why) in [
        (
            "controller.limits.threshold=-5",
            "controller.limits.threshold",
        ),
        ("controller.limits.actuator_min=1600", "actuator_min"),
        ("controller.limits.treshold=2800", "unknown key"),
    ] {
        let r = tendond(&rig, &["set", bad]);
        assert_eq!(r.code, 2, "{bad} must be refused");
        assert!(r.stderr.contains(why), "{bad}: {}", r.stderr);
    }
    let refused = tendond(&rig, &["get", "--json"]).json();
    assert_eq!(refused["changes_applied"], 0, "{refused}");
    assert_eq!(refused["settings"]["controller.limits.threshold"], 3000.0);

    let ack = tendond(&rig, &["set", "--json", "controller.limits.threshold=2800"]);
    assert_eq!(ack.code, 0, "{}", ack.stderr);
    let ack = ack.json();
    let tick = ack["tick"]
        .as_u64()
        .unwrap_or_else(|| panic!("a tick: {ack}"));
    assert_eq!(ack["settings"]["controller.limits.threshold"], 2800.0);

    let got = tendond(&rig, &["get", "--json", "controller.limits.threshold"]).json();
    assert_eq!(
        got["settings"]["controller.limits.threshold"], 2800.0,
        "{got}"
    );
    assert_eq!(got["last_change_tick"].as_u64(), Some(tick));
    let status = tendond(&rig, &["status", "--json"]);
    assert_eq!(status.code, 0);
    let status = status.json();
    assert_eq!(
        status["settings"]["controller.limits.threshold"], 2800.0,
        "{status}"
    );
    assert_eq!(status["settings"]["service.controller"], "nmpc");
    assert_eq!(status["last_change_tick"].as_u64(), Some(tick));
    let text = tendond(&rig, &["status"]);
    assert!(
        text.stdout.contains("controller.limits.threshold = 2800.0"),
        "{}",
        text.stdout
    );

    let s = rig.plant_ends_then_stop(&mut plant, &mut daemon);
    eprintln!("live threshold: change at tick {tick}; {}", describe(&s));
    assert_eq!(
        s.deadline_misses_service, 0,
        "misses the host does not explain"
    );
    let change_s = tick as f64 * ZOH_S;
    let first_after = s
        .hop_start_s
        .iter()
        .position(|&t| t > change_s)
        .expect("hops after the change");
    // Before: the configured 3000 N was in force (the NMPC keeps the peaks near it).
    let before: Vec<f64> = s.hop_peaks_n[1..first_after.saturating_sub(1)].to_vec();
    assert!(
        before.iter().any(|&p| p > 2900.0),
        "no hop near 3000 N before the change: {before:?}"
    );
    let judged: Vec<usize> = (first_after + 1..s.hop_peaks_n.len()).collect();
    assert!(judged.len() >= 5, "hops judged: {judged:?}");
    let stalled = |h: &usize| s.hops_with_host_stall_misses.contains(h);
    let over: Vec<(usize, f64)> = judged
        .iter()
        .filter(|h| !stalled(h) && s.hop_peaks_n[**h] > 2805.0)
        .map(|&h| (h, s.hop_peaks_n[h]))
        .collect();
    assert!(
        over.is_empty(),
        "hops above 2805 N after the change: {over:?}"
    );
    let excused = judged.iter().filter(|h| stalled(h)).count();
    assert_excused_share(excused, judged.len(), 0.5, "hops under the new threshold");
    rig.finish();
}

#[test]
fn the_controller_kind_changes_live_and_back() {
    let rig = Rig::exclusive("livekind");
    let (mut daemon, mut plant) = rig.serving_realtime("--duration-s 4");
    std::thread::sleep(Duration::from_millis(1000));
    let to_pd = tendond(
        &rig,
        &[
            "set",
            "--json",
            "service.controller=pd",
            "controller.limits.actuator_max=900",
            "controller.mass_source=configured",
            "body.mass=36",
        ],
    );
    assert_eq!(to_pd.code, 0, "{}", to_pd.stderr);
    // The counters are published once a second; the settings are asked for.
    let status = eventually(Duration::from_secs(3), || {
        Some(tendond(&rig, &["status", "--json"]).json()).filter(|s| s["controller_kind"] == 2)
    })
    .expect("the status shows the PD controller");
    assert_eq!(status["settings"]["controller.limits.actuator_max"], 900.0);
    assert_eq!(status["settings"]["body.mass"], 36.0);
    std::thread::sleep(Duration::from_millis(1000));
    let back = tendond(&rig, &["set", "service.controller=nmpc"]);
    assert_eq!(back.code, 0, "{}", back.stderr);
    assert!(back.stdout.contains("applied at tick"), "{}", back.stdout);
    let s = rig.plant_ends_then_stop(&mut plant, &mut daemon);
    eprintln!("live kind: {}", describe(&s));
    assert_eq!(
        s.deadline_misses_service, 0,
        "misses the host does not explain"
    );
    assert!(
        s.command_force_max_n.unwrap_or(0.0) <= 1500.0,
        "{:?}",
        s.command_force_max_n
    );
    let summary = rig.tendond_summary("c");
    eprintln!("{summary}");
    rig.finish();
}

#[test]
fn without_a_daemon_set_and_get_say_so_and_exit_1() {
    let rig = Rig::new("livenone");
    for args in [
        &["set", "controller.limits.threshold=2800"][..],
        &["get"][..],
        &["get", "--json", "controller.limits.threshold"][..],
    ] {
        let r = tendond(&rig, args);
        assert_eq!(r.code, 1, "{args:?}");
        assert!(r.stderr.contains("no tendond"), "{}", r.stderr);
        assert!(!r.stderr.contains("panicked"), "{}", r.stderr);
    }
    for args in [
        &["set"][..],
        &["set", "threshold"][..],
        &["set", "=2800"][..],
    ] {
        let r = tendond(&rig, args);
        assert_eq!(r.code, 2, "{args:?}: a usage error");
    }
    rig.finish();
}
