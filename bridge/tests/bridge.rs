//! The bridge across two iceoryx2 roots and two Zenoh sessions on loopback:
//! tendond and plant-sim run on root A with the device side of the bridge,
//! the remote side runs on root B. On B, `tendond status` works unchanged,
//! the status messages arrive bit-exactly, and sensor, command and profile
//! services do not exist.
//!
//! tendond and plant-sim come from $TENDON_BIN_DIR, else target/release,
//! else target/debug (build them first: `cargo build --release -p plant-sim
//! -p service`); tendon-bridge is this package's own binary.

use std::collections::HashMap;
use std::net::TcpListener;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::thread;
use std::time::{Duration, Instant};

use iceoryx2::prelude::*;
use protocol::{IpcSandbox, ServiceNames, ServiceStatus, monotonic_ns, open_latest_subscriber};
use rt::supervise::Supervised;

const BRIDGE: &str = env!("CARGO_BIN_EXE_tendon-bridge");

/// The folder holding tendond and plant-sim.
fn bin_dir() -> PathBuf {
    let target = Path::new(BRIDGE)
        .parent()
        .and_then(Path::parent)
        .expect("target folder");
    let dirs = std::env::var_os("TENDON_BIN_DIR")
        .map(PathBuf::from)
        .into_iter()
        .chain([target.join("release"), target.join("debug")]);
    for dir in dirs {
        if dir.join("tendond").is_file() && dir.join("plant-sim").is_file() {
            return dir;
        }
    }
    panic!("tendond and plant-sim not found: run `cargo build --release -p plant-sim -p service`");
}

/// One test's folder, instance name and device-side iceoryx2 root.
struct Rig {
    dir: PathBuf,
    bins: PathBuf,
    instance: String,
    sandbox: IpcSandbox,
}

impl Rig {
    fn new(tag: &str) -> Self {
        let pid = std::process::id();
        let dir = std::env::temp_dir().join(format!("tendon-bridge-{tag}-{pid}"));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).expect("test folder");
        Self {
            dir,
            bins: bin_dir(),
            instance: format!("br-{tag}-{pid}"),
            sandbox: IpcSandbox::new(tag),
        }
    }

    fn path(&self, name: &str) -> PathBuf {
        self.dir.join(name)
    }

    fn spawn(&self, name: &str, bin: &Path, args: &[&str]) -> Supervised {
        let log = std::fs::File::create(self.path(&format!("{name}.log"))).expect("log");
        let mut cmd = Command::new(bin);
        cmd.args(args)
            .stdout(log.try_clone().expect("log"))
            .stderr(log);
        self.sandbox.apply(&mut cmd);
        Supervised::spawn(name, &mut cmd).expect("spawn")
    }

    fn logs(&self) -> String {
        let mut out = String::new();
        for entry in std::fs::read_dir(&self.dir).into_iter().flatten().flatten() {
            if entry.path().extension().is_some_and(|e| e == "log") {
                let text = std::fs::read_to_string(entry.path()).unwrap_or_default();
                let tail: Vec<&str> = text.lines().rev().take(30).collect();
                out += &format!("--- {} ---\n", entry.path().display());
                for line in tail.iter().rev() {
                    out += line;
                    out.push('\n');
                }
            }
        }
        out
    }

    /// SIGINT, and the child must exit with 0 within 5 s.
    fn stop_ok(&self, child: &mut Supervised) {
        match child.stop(Duration::from_secs(5)) {
            Some(s) if s.success() => {}
            other => panic!(
                "{} did not stop cleanly: {other:?}\n{}",
                child.name(),
                self.logs()
            ),
        }
    }
}

fn free_port() -> u16 {
    let listener = TcpListener::bind("127.0.0.1:0").expect("a free port");
    listener.local_addr().expect("its address").port()
}

fn bridge(rig: &Rig, side: &str, sandbox: &IpcSandbox, zenoh: [&str; 2]) -> Supervised {
    let log = std::fs::File::create(rig.path(&format!("bridge-{side}.log"))).expect("log");
    let mut cmd = Command::new(BRIDGE);
    cmd.args([
        "--side",
        side,
        "--instance",
        &rig.instance,
        "--log-every-s",
        "0",
    ])
    .args(["--iox2-root", &sandbox.root.display().to_string()])
    .args(["--iox2-prefix", &sandbox.prefix])
    .args(zenoh)
    .arg("--json-summary")
    .arg(rig.path(&format!("bridge-{side}.json")))
    .stdout(log.try_clone().expect("log"))
    .stderr(log);
    Supervised::spawn(&format!("bridge-{side}"), &mut cmd).expect("spawn tendon-bridge")
}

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

/// The names of every service on a root.
fn services_on(sandbox: &IpcSandbox) -> Vec<String> {
    let config = protocol::iceoryx2_config(&sandbox.options()).expect("config");
    let mut names = Vec::new();
    ipc::Service::list(&config, |details| {
        names.push(details.static_details.name().to_string());
        CallbackProgression::Continue
    })
    .expect("list services");
    names
}

fn summary(rig: &Rig, side: &str) -> serde_json::Value {
    let path = rig.path(&format!("bridge-{side}.json"));
    let text = std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("{}: {e}\n{}", path.display(), rig.logs()));
    serde_json::from_str(&text).expect("summary JSON")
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

    let inst = rig.instance.as_str();
    let tendond_bin = rig.bins.join("tendond");
    let mut tendond = rig.spawn(
        "tendond",
        &tendond_bin,
        &["--instance", inst, "--no-realtime", "--cpu", "-1"],
    );
    let plant_args = [
        "run",
        "--instance",
        inst,
        "--pacing",
        "realtime",
        "--duration-s",
        "16",
        "--wait-controller-s",
        "30",
    ];
    let mut plant = rig.spawn("plant", &rig.bins.join("plant-sim"), &plant_args);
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

    // Only the status (its data and its wake-up event) exists on root B,
    // though sensor and command are busy on A right now.
    let on_far = services_on(&far);
    let on_near = services_on(&rig.sandbox);
    for leaked in [&names.sensor, &names.command, &names.profile] {
        assert!(
            on_near.contains(leaked),
            "{leaked} should be busy on A: {on_near:?}"
        );
        assert!(!on_far.contains(leaked), "{leaked} reached B: {on_far:?}");
    }
    assert!(on_far.iter().all(|n| *n == names.status), "{on_far:?}");
    assert!(on_far.contains(&names.status), "{on_far:?}");

    let plant_exit = plant.wait_timeout(Duration::from_secs(60));
    assert!(
        plant_exit.is_some_and(|s| s.success()),
        "plant: {plant_exit:?}\n{}",
        rig.logs()
    );
    rig.stop_ok(&mut remote);
    rig.stop_ok(&mut device);
    rig.stop_ok(&mut tendond);

    // Of the statuses A saw after the first that reached B, which B saw too.
    let far_stamps: HashMap<u64, u64> = farther.iter().copied().collect();
    let first_far = farther.first().map(|f| f.0).expect("no status reached B");
    let sent: Vec<u64> = near
        .iter()
        .map(|n| n.0)
        .filter(|t| *t >= first_far)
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
    assert_eq!(rem["services"][0]["rejected"].as_u64(), Some(0), "{rem}");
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
