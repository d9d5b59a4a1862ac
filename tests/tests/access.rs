//! Access to the services: one publisher per service while it lives,
//! owner-only files, no access from another uid, and a stranger holding
//! the command service while tendond is down (the plant refuses its
//! commands unless it runs as `tendond` under the plant's uid).
//!
//! The probe (`tendon-probe`) is the stranger. The tests that switch uid
//! need root and `setpriv` (util-linux); without them they say so and
//! return.

use iceoryx2::prelude::*;
use integration_tests::{Rig, RunSummary, Supervised, eventually};
use protocol::ServiceNames;
use std::os::unix::fs::{MetadataExt, PermissionsExt};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;
use testkit::{IpcSandbox, words};

const PROBE: &str = env!("CARGO_BIN_EXE_tendon-probe");
/// `setpriv` arguments that run a command as nobody (uid and gid 65534).
const AS_NOBODY: [&str; 3] = ["--reuid=65534", "--regid=65534", "--clear-groups"];

/// A short realtime plant run of this rig.
fn plant_args(duration_s: &str) -> Vec<&str> {
    vec!["--pacing", "realtime", "--duration-s", duration_s]
}

/// tendond "c" and a 20 s plant "p", once tendond answers.
fn serving(rig: &Rig) -> (Supervised, Supervised) {
    let tendond = rig.tendond("c", &[]);
    let plant = rig.plant("p", &plant_args("20"));
    rig.assert_served();
    (tendond, plant)
}

/// The probe's command line in `rig`'s sandbox and instance.
fn probe_cmd(bin: &Path, rig: &Rig, sandbox: &IpcSandbox, args: &[&str], nobody: bool) -> Command {
    let mut cmd = if nobody {
        let mut c = Command::new("setpriv");
        c.args(AS_NOBODY).arg(bin);
        c
    } else {
        Command::new(bin)
    };
    cmd.args(args).args(["--instance", &rig.instance]);
    sandbox.apply(&mut cmd);
    cmd
}

/// Runs a probe that does not hold its port; its exit code and JSON lines.
fn probe_once(
    rig: &Rig,
    sandbox: &IpcSandbox,
    args: &[&str],
    nobody: bool,
) -> (i32, Vec<serde_json::Value>) {
    let out = probe_cmd(Path::new(PROBE), rig, sandbox, args, nobody)
        .output()
        .expect("run tendon-probe");
    let lines = String::from_utf8_lossy(&out.stdout)
        .lines()
        .filter_map(|l| serde_json::from_str(l).ok())
        .collect();
    eprintln!(
        "probe {args:?} (nobody: {nobody}) -> {:?} {lines:?} {}",
        out.status.code(),
        String::from_utf8_lossy(&out.stderr)
    );
    (out.status.code().unwrap_or(-1), lines)
}

/// Starts a probe that holds its port, logging to `<name>.log` in the rig.
fn probe_held(rig: &Rig, bin: &Path, name: &str, args: &[&str], nobody: bool) -> Supervised {
    let (out, err) = testkit::logs::log_file(&rig.path(&format!("{name}.log")));
    let mut cmd = probe_cmd(bin, rig, &rig.sandbox, args, nobody);
    cmd.stdout(out).stderr(err);
    Supervised::spawn(name, &mut cmd).expect("spawn tendon-probe")
}

/// The stranger `bin` (the probe, maybe renamed) declaring itself
/// `tendond` and answering every tick validly for 30 s, with `more` flags;
/// returns once it holds the command service.
fn start_stranger(rig: &Rig, bin: &Path, more: &[&str]) -> Supervised {
    let args = words("publish-command --answer --node-name tendond --hold-s 30");
    let stranger = probe_held(rig, bin, "stranger", &[&args[..], more].concat(), false);
    wait_opened(rig, "stranger");
    stranger
}

/// Waits until the held probe `name` printed that its port is open.
fn wait_opened(rig: &Rig, name: &str) {
    let path = rig.path(&format!("{name}.log"));
    let ok = eventually(Duration::from_secs(10), || {
        std::fs::read_to_string(&path)
            .ok()
            .filter(|t| t.contains("\"ok\":true"))
    });
    assert!(ok.is_some(), "{name} did not open its port\n{}", rig.logs());
}

/// Waits until the plant has created the sensor and command services (both
/// patterns), looking without opening anything: whoever opens a missing
/// service creates it, owned by its own uid.
fn wait_for_plant_services(rig: &Rig) {
    let names = ServiceNames::new(&rig.instance).unwrap();
    let config = protocol::iceoryx2_config(&rig.sandbox.options()).unwrap();
    let exists = |name: &str, pattern| {
        let name = protocol::names::to_service_name(name).unwrap();
        ipc::Service::does_exist(&name, &config, pattern).unwrap_or(false)
    };
    let all = eventually(Duration::from_secs(20), || {
        [&names.sensor, &names.command]
            .iter()
            .all(|n| {
                exists(n.as_str(), MessagingPattern::PublishSubscribe)
                    && exists(n.as_str(), MessagingPattern::Event)
            })
            .then_some(())
    });
    assert!(
        all.is_some(),
        "the plant never opened its services\n{}",
        rig.logs()
    );
}

fn error_of(lines: &[serde_json::Value]) -> String {
    lines
        .iter()
        .find_map(|l| l["error"].as_str().map(str::to_owned))
        .unwrap_or_default()
}

/// Why the uid tests cannot run here, if they cannot.
fn cannot_switch_uid() -> Option<&'static str> {
    if protocol::peer::own_uid().ok() != Some(0) {
        return Some("not root: cannot start a process of another uid");
    }
    let found = Command::new("setpriv").arg("--version").output();
    if !found.is_ok_and(|o| o.status.success()) {
        return Some("setpriv (util-linux) not found");
    }
    None
}

#[test]
fn a_second_publisher_is_refused_on_either_service_while_the_first_lives() {
    let rig = Rig::new("second");
    let (mut tendond, mut plant) = serving(&rig);
    for action in ["publish-sensor", "publish-command"] {
        let (code, lines) = probe_once(&rig, &rig.sandbox, &[action], false);
        assert_eq!(code, 1, "{action} was not refused: {lines:?}");
        assert!(
            error_of(&lines).contains("cannot create a publisher"),
            "{action}: {lines:?}"
        );
    }
    // Subscribing stays open to every process of the uid (status, monitors).
    let (code, _) = probe_once(&rig, &rig.sandbox, &["open-command"], false);
    assert_eq!(code, 0);
    // Once the first publisher is gone, the slot is free again.
    rig.stop_ok(&mut tendond);
    let (code, lines) = probe_once(&rig, &rig.sandbox, &["publish-command"], false);
    assert_eq!(code, 0, "the freed command slot stayed taken: {lines:?}");
    rig.stop_ok(&mut plant);
    let (code, lines) = probe_once(&rig, &rig.sandbox, &["publish-sensor"], false);
    assert_eq!(code, 0, "the freed sensor slot stayed taken: {lines:?}");
    rig.finish();
}

/// Every file of the sandbox's root and prefix, with its mode.
fn modes(sandbox: &IpcSandbox) -> Vec<(PathBuf, u32)> {
    let mut files = sandbox.root_files();
    files.extend(
        sandbox
            .shm_files()
            .into_iter()
            .map(|n| Path::new("/dev/shm").join(n)),
    );
    files
        .into_iter()
        .filter_map(|p| {
            let m = std::fs::symlink_metadata(&p).ok()?;
            Some((p, m.mode() & 0o7777))
        })
        .collect()
}

#[test]
fn the_iceoryx2_files_are_owner_only() {
    let rig = Rig::new("modes");
    let (mut tendond, mut plant) = serving(&rig);
    let files = modes(&rig.sandbox);
    for (p, m) in &files {
        eprintln!("{m:04o} {}", p.display());
    }
    assert!(
        files.len() >= 8,
        "too few files to judge: {files:?}\n{}",
        rig.logs()
    );
    // iceoryx2 0.10 makes one file per prefix world-writable by design: the
    // global management segment (a node counter); every other is owner-only.
    let (global, rest): (Vec<_>, Vec<_>) = files
        .iter()
        .partition(|(p, _)| p.to_string_lossy().ends_with(".global_mgmt"));
    let open: Vec<_> = rest.iter().filter(|(_, m)| m & 0o077 != 0).collect();
    assert!(open.is_empty(), "group or others may access: {open:?}");
    assert_eq!(global.len(), 1, "{global:?}");
    eprintln!(
        "the one exception: {:o} {}",
        global[0].1,
        global[0].0.display()
    );
    rig.stop_ok(&mut tendond);
    rig.stop_ok(&mut plant);
    rig.finish();
}

#[test]
fn a_process_of_another_uid_cannot_open_the_services() {
    if let Some(why) = cannot_switch_uid() {
        eprintln!("SKIPPED a_process_of_another_uid_cannot_open_the_services: {why}");
        return;
    }
    let rig = Rig::new("otheruid");
    // Control: as nobody, the probe opens services in a root of its own, so
    // a refusal below is about access, not about the probe.
    let own = IpcSandbox::new("nobody");
    let (code, lines) = probe_once(&rig, &own, &["open-sensor"], true);
    assert_eq!(code, 0, "the probe cannot run as nobody at all: {lines:?}");
    assert_eq!(lines[0]["uid"], 65534);
    drop(own);

    let (mut tendond, mut plant) = serving(&rig);
    for action in ["open-sensor", "open-command", "publish-command"] {
        let (code, lines) = probe_once(&rig, &rig.sandbox, &[action], true);
        assert_eq!(code, 1, "nobody could {action}: {lines:?}");
        assert_eq!(lines[0]["ok"], false);
    }
    // The service went on undisturbed.
    assert!(
        rig.wait_until_served(Duration::from_secs(5)),
        "{}",
        rig.logs()
    );
    rig.stop_ok(&mut tendond);
    rig.stop_ok(&mut plant);
    rig.finish();
}

fn plant_summary_at(path: &Path) -> RunSummary {
    serde_json::from_value(testkit::json::read_json(path, String::new))
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// What a plant run shows of the stranger's commands.
fn describe_commands(s: &RunSummary) -> String {
    format!(
        "received {}, unauthorized {}, refused publishers {:?} ({:?}), force max {:?}, controller seen {}",
        s.commands_received,
        s.commands_unauthorized,
        s.command_publishers_refused_by_reason,
        s.command_publisher_refused,
        s.command_force_max_n,
        s.controller_seen
    )
}

#[test]
fn a_stranger_holding_the_command_service_while_tendond_is_down_is_refused() {
    let rig = Rig::new("stranger");
    let mut plant = rig.plant("p", &plant_args("3"));
    wait_for_plant_services(&rig);
    let mut stranger = start_stranger(&rig, Path::new(PROBE), &["--force-n", "150"]);
    // tendond cannot take its own service while the stranger holds it.
    let mut tendond = rig.tendond("c", &[]);
    let status = tendond.wait_timeout(Duration::from_secs(20));
    assert_eq!(
        status.and_then(|s| s.code()),
        Some(1),
        "tendond started beside the stranger\n{}",
        rig.logs()
    );
    assert!(rig.logs().contains("another publisher already running"));
    rig.expect_success(&mut plant, Duration::from_secs(30));
    rig.stop_ok(&mut stranger);
    let s = rig.plant_summary("p");
    eprintln!("{}", describe_commands(&s));
    assert!(s.commands_unauthorized > 10, "{}", describe_commands(&s));
    assert_eq!(s.commands_received, 0, "{}", describe_commands(&s));
    assert_eq!(s.command_force_max_n, None);
    assert!(!s.controller_seen);
    assert_eq!(
        s.command_publishers_refused_by_reason.get("executable"),
        Some(&1)
    );
    let who = s.command_publisher_refused.unwrap_or_default();
    assert!(who.contains("tendon-probe"), "{who}");
    assert_eq!(s.max_actuator_force_n, 0.0, "the actuator moved");
    rig.finish();
}

/// The probe copied as an executable named `tendond`, readable by all.
fn renamed_probe(rig: &Rig) -> PathBuf {
    let dir = rig.path("renamed");
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::set_permissions(&dir, std::fs::Permissions::from_mode(0o755)).unwrap();
    let bin = dir.join("tendond");
    std::fs::copy(PROBE, &bin).unwrap();
    std::fs::set_permissions(&bin, std::fs::Permissions::from_mode(0o755)).unwrap();
    bin
}

/// What is not closed: a process of the plant's own uid that runs any
/// binary named `tendond` under node name `tendond` drives the actuator.
#[test]
fn a_renamed_stranger_of_the_plants_own_uid_is_taken_for_tendond() {
    let rig = Rig::new("renamed");
    let bin = renamed_probe(&rig);
    let mut plant = rig.plant("p", &plant_args("3"));
    wait_for_plant_services(&rig);
    let mut stranger = start_stranger(&rig, &bin, &["--force-n", "150"]);
    rig.expect_success(&mut plant, Duration::from_secs(30));
    rig.stop_ok(&mut stranger);
    let s = rig.plant_summary("p");
    eprintln!("{}", describe_commands(&s));
    assert_eq!(s.commands_unauthorized, 0, "{}", describe_commands(&s));
    assert!(s.commands_received > 10, "{}", describe_commands(&s));
    assert_eq!(s.command_force_max_n, Some(150.0));
    rig.finish();
}

/// A plant running as nobody and a root stranger running a binary named
/// `tendond` under node `tendond`: root opens the plant's files, but the
/// plant cannot open the stranger's own (root's, owner-only) data segment,
/// so not one command reaches it and the uid rule is never needed.
#[test]
fn a_root_stranger_named_tendond_never_reaches_a_plant_of_another_uid() {
    if let Some(why) = cannot_switch_uid() {
        eprintln!(
            "SKIPPED a_root_stranger_named_tendond_never_reaches_a_plant_of_another_uid: {why}"
        );
        return;
    }
    let rig = Rig::new("rootstr");
    let out = rig.path("nobody-out");
    std::fs::create_dir_all(&out).unwrap();
    std::fs::set_permissions(&out, std::fs::Permissions::from_mode(0o777)).unwrap();
    let summary = out.join("plant.json");
    let (log, err) = testkit::logs::log_file(&rig.path("plant-nobody.log"));
    let mut cmd = Command::new("setpriv");
    cmd.args(AS_NOBODY)
        .arg(&rig.bins.plant)
        .arg("run")
        .args(plant_args("3"))
        .args(["--instance", &rig.instance, "--wait-controller-s", "30"])
        .arg("--summary")
        .arg(&summary)
        .stdout(log)
        .stderr(err);
    rig.sandbox.apply(&mut cmd);
    let mut plant = Supervised::spawn("plant-nobody", &mut cmd).expect("spawn plant-sim");
    wait_for_plant_services(&rig);
    let bin = renamed_probe(&rig);
    let mut stranger = start_stranger(&rig, &bin, &[]);
    rig.expect_success(&mut plant, Duration::from_secs(30));
    rig.stop_ok(&mut stranger);
    let s = plant_summary_at(&summary);
    eprintln!("{}", describe_commands(&s));
    let published = std::fs::read_to_string(rig.path("stranger.log")).unwrap_or_default();
    assert!(published.contains("commands_published"), "{published}");
    assert_eq!(s.commands_received, 0, "{}", describe_commands(&s));
    assert_eq!(s.commands_unauthorized, 0, "{}", describe_commands(&s));
    assert_eq!(s.max_actuator_force_n, 0.0, "the actuator moved");
    assert!(!s.controller_seen);
    rig.finish();
}
