//! What the bridge's tests share: a folder, an instance and an iceoryx2
//! root per test, tendond and plant-sim from the main workspace's build, and
//! the two sides of the bridge.

#![allow(dead_code)]

use std::net::TcpListener;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

use iceoryx2::prelude::*;
use testkit::IpcSandbox;
use testkit::Supervised;

pub const BRIDGE: &str = env!("CARGO_BIN_EXE_tendon-bridge");

/// The folder holding tendond and plant-sim.
pub fn bin_dir() -> PathBuf {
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
pub struct Rig {
    pub dir: PathBuf,
    pub bins: PathBuf,
    pub instance: String,
    pub sandbox: IpcSandbox,
}

impl Rig {
    pub fn new(tag: &str) -> Self {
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

    pub fn path(&self, name: &str) -> PathBuf {
        self.dir.join(name)
    }

    pub fn spawn(&self, name: &str, bin: &Path, args: &[&str]) -> Supervised {
        let (out, err) = testkit::logs::log_file(&self.path(&format!("{name}.log")));
        let mut cmd = Command::new(bin);
        cmd.args(args).stdout(out).stderr(err);
        self.sandbox.apply(&mut cmd);
        Supervised::spawn(name, &mut cmd).expect("spawn")
    }

    pub fn logs(&self) -> String {
        testkit::log_tails(&self.dir, 30)
    }

    /// tendond on this rig's instance, without real-time settings (tests
    /// share the host's cores).
    pub fn tendond(&self) -> Supervised {
        let args = ["--instance", &self.instance, "--no-realtime", "--cpu", "-1"];
        self.spawn("tendond", &self.bins.join("tendond"), &args)
    }

    /// `plant-sim run` in real time for `duration_s` on this rig's
    /// instance, its summary in `plant.json`, with `extra` flags.
    pub fn plant(&self, duration_s: &str, extra: &[&str]) -> Supervised {
        let summary = self.path("plant.json").display().to_string();
        let mut args = vec!["run", "--instance", &self.instance, "--pacing", "realtime"];
        args.extend(["--duration-s", duration_s, "--wait-controller-s", "30"]);
        args.extend(["--summary", &summary]);
        args.extend_from_slice(extra);
        self.spawn("plant", &self.bins.join("plant-sim"), &args)
    }

    /// The plant must end by itself with 0, then each of `others` stops
    /// cleanly, in order.
    pub fn plant_ends_then_stop(&self, plant: &mut Supervised, others: &mut [&mut Supervised]) {
        let plant_exit = plant.wait_timeout(Duration::from_secs(60));
        assert!(
            plant_exit.is_some_and(|s| s.success()),
            "plant: {plant_exit:?}\n{}",
            self.logs()
        );
        for child in others {
            self.stop_ok(child);
        }
    }

    /// SIGINT, and the child must exit with 0 within 5 s.
    pub fn stop_ok(&self, child: &mut Supervised) {
        child.stop_ok(|| self.logs());
    }
}

pub fn free_port() -> u16 {
    let listener = TcpListener::bind("127.0.0.1:0").expect("a free port");
    listener.local_addr().expect("its address").port()
}

pub fn bridge(rig: &Rig, side: &str, sandbox: &IpcSandbox, zenoh: [&str; 2]) -> Supervised {
    let (out, err) = testkit::logs::log_file(&rig.path(&format!("bridge-{side}.log")));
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
    .stdout(out)
    .stderr(err);
    Supervised::spawn(&format!("bridge-{side}"), &mut cmd).expect("spawn tendon-bridge")
}

/// The names of every service on a root.
pub fn services_on(sandbox: &IpcSandbox) -> Vec<String> {
    let config = protocol::iceoryx2_config(&sandbox.options()).expect("config");
    let mut names = Vec::new();
    ipc::Service::list(&config, |details| {
        names.push(details.static_details.name().to_string());
        CallbackProgression::Continue
    })
    .expect("list services");
    names
}

pub fn summary(rig: &Rig, side: &str) -> serde_json::Value {
    testkit::json::read_json(&rig.path(&format!("bridge-{side}.json")), || rig.logs())
}
