//! The bridge across two iceoryx2 roots and two Zenoh sessions on loopback:
//! tendond and plant-sim run on root A with the device side of the bridge,
//! the remote side runs on root B. On B, `tendond status` works unchanged,
//! the status messages arrive bit-exactly, and sensor, command and profile
//! services do not exist (tests/telemetry.rs: the telemetry stream).
//!
//! tendond and plant-sim come from $TENDON_BIN_DIR, else target/release,
//! else target/debug (build them first: `cargo build --release -p plant-sim
//! -p service`); tendon-bridge is this package's own binary.

mod common;

use std::collections::HashMap;
use std::process::{Command, Stdio};
use std::thread;
use std::time::{Duration, Instant};

use common::{BRIDGE, Rig, bridge, free_port, services_on, summary};
use protocol::{ServiceNames, ServiceStatus, open_latest_subscriber};
use rt::clock::monotonic_ns;
use testkit::IpcSandbox;

/// Every distinct status seen on one root for `window`: its publish stamp and
/// how late it arrived [ns], in the order seen.
fn collect_status(
    options: protocol::IpcOptions,
    service: String,
    window: Duration,
) -> Vec<(u64, u64)> {
    let node = protocol::create_node("bridge-test-watch", &options).expect("node");
    let sub = open_latest_subscriber::<ServiceStatus>(&node, &service).expect("subscriber");
    let end = Instant::now() + window;
    let mut seen = Vec::new();
    while Instant::now() < end {
        if let Ok(Some(s)) = sub.wait_newest(end.saturating_duration_since(Instant::now())) {
            seen.push((
                s.publish_mono_ns,
                monotonic_ns().saturating_sub(s.publish_mono_ns),
            ));
        }
    }
    seen
}

fn percentile(sorted: &[u64], p: f64) -> u64 {
    sorted[((sorted.len() - 1) as f64 * p).round() as usize]
}

#[test]
fn status_crosses_to_another_root_and_commands_do_not() {
    let rig = Rig::new("bridge");
    let far = IpcSandbox::new("bridgeb");
    let names = ServiceNames::new(&rig.instance).expect("instance");
    let port = free_port();
    let listen = format!("tcp/127.0.0.1:{port}");

    let tendond_bin = rig.bins.join("tendond");
    let mut tendond = rig.tendond();
    let mut plant = rig.plant("16", &[]);
    let mut device = bridge(&rig, "device", &rig.sandbox, ["--listen", &listen]);
    let mut remote = bridge(&rig, "remote", &far, ["--connect", &listen]);

    // Both roots watched over the same window, side by side.
    let window = Duration::from_secs(10);
    let (near_opts, far_opts) = (rig.sandbox.options(), far.options());
    let (s1, s2) = (names.status.clone(), names.status.clone());
    let near = thread::spawn(move || collect_status(near_opts, s1, window));
    let farther = thread::spawn(move || collect_status(far_opts, s2, window));
    let near = near.join().expect("near watcher");
    let farther = farther.join().expect("far watcher");

    // `tendond status` on root B, unchanged, while everything still runs.
    let out = Command::new(&tendond_bin)
        .args([
            "status",
            "--json",
            "--timeout-s",
            "3",
            "--instance",
            &rig.instance,
        ])
        .args([
            "--iox2-root",
            &far.root.display().to_string(),
            "--iox2-prefix",
            &far.prefix,
        ])
        .stderr(Stdio::inherit())
        .output()
        .expect("tendond status");
    assert!(
        out.status.success(),
        "tendond status on B failed\n{}",
        rig.logs()
    );
    let status: serde_json::Value = serde_json::from_slice(&out.stdout).expect("status JSON");
    assert_eq!(
        status["pid"].as_u64(),
        tendond.pid().map(u64::from),
        "{status}"
    );
    assert!(status["cycles"].as_u64().unwrap_or(0) > 0, "{status}");
    assert!(
        status["samples_received"].as_u64().unwrap_or(0) > 0,
        "{status}"
    );

    // Only the status (its data and its wake-up event) and the telemetry
    // stream exist on root B, though sensor and command are busy on A now.
    let on_far = services_on(&far);
    let on_near = services_on(&rig.sandbox);
    for leaked in [&names.sensor, &names.command, &names.profile] {
        assert!(
            on_near.contains(leaked),
            "{leaked} should be busy on A: {on_near:?}"
        );
        assert!(!on_far.contains(leaked), "{leaked} reached B: {on_far:?}");
    }
    assert!(
        on_far
            .iter()
            .all(|n| *n == names.status || *n == names.telemetry),
        "{on_far:?}"
    );
    assert!(on_far.contains(&names.status), "{on_far:?}");

    rig.plant_ends_then_stop(&mut plant, &mut [&mut remote, &mut device, &mut tendond]);

    // Of the statuses A saw between the first and the last that reached B,
    // which B saw too. The two windows close a little apart, so a status
    // A saw after B's last may still have been on its way when B's closed.
    let far_stamps: HashMap<u64, u64> = farther.iter().copied().collect();
    let first_far = farther.first().map(|f| f.0).expect("no status reached B");
    let last_far = farther.last().map_or(first_far, |f| f.0);
    let sent: Vec<u64> = near
        .iter()
        .map(|n| n.0)
        .filter(|t| (first_far..=last_far).contains(t))
        .collect();
    let arrived = sent.iter().filter(|t| far_stamps.contains_key(t)).count();
    let mut late: Vec<u64> = farther.iter().map(|f| f.1).collect();
    late.sort_unstable();
    eprintln!(
        "bridge: {arrived}/{} statuses of A reached B; publish->B latency p50 {:.2} ms, max {:.2} ms (n {})",
        sent.len(),
        percentile(&late, 0.5) as f64 / 1e6,
        percentile(&late, 1.0) as f64 / 1e6,
        late.len()
    );
    assert!(sent.len() >= 5, "too few statuses on A: {near:?}");
    assert_eq!(arrived, sent.len(), "A {near:?}\nB {farther:?}");
    assert!(percentile(&late, 0.5) < 200_000_000, "{late:?}");

    let (dev, rem) = (summary(&rig, "device"), summary(&rig, "remote"));
    let forwarded = |v: &serde_json::Value| v["services"][0]["forwarded"].as_u64().unwrap_or(0);
    assert!(forwarded(&rem) >= farther.len() as u64, "{rem}");
    assert!(forwarded(&dev) >= forwarded(&rem), "{dev}\n{rem}");
    for service in rem["services"].as_array().expect("services") {
        assert_eq!(service["rejected"].as_u64(), Some(0), "{rem}");
    }
    for sandbox in [&far, &rig.sandbox] {
        sandbox.clean();
        assert!(
            sandbox.shm_files().is_empty(),
            "left: {:?}",
            sandbox.shm_files()
        );
    }
    let _ = std::fs::remove_dir_all(&rig.dir);
}

#[test]
fn bad_input_exits_2() {
    let cases: [&[&str]; 5] = [
        &[
            "--side",
            "device",
            "--instance",
            "a/b",
            "--listen",
            "tcp/127.0.0.1:7447",
        ],
        &["--side", "remote", "--connect", "udp/127.0.0.1:7447"],
        &["--side", "remote", "--connect", "tcp/127.0.0.1"],
        &["--side", "device"],
        &["--side", "sideways", "--listen", "tcp/127.0.0.1:7447"],
    ];
    for args in cases {
        let out = Command::new(BRIDGE)
            .args(args)
            .output()
            .expect("tendon-bridge");
        assert_eq!(
            out.status.code(),
            Some(2),
            "{args:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        assert!(!out.stderr.is_empty(), "{args:?}: no message");
    }
}
