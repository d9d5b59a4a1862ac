//! tendon-record beside a live session: every sample and command kept, the
//! file read back and replayed, and every way a recording ends (signal,
//! kill, size limit, full disk) leaving a file the readers open.

use std::path::Path;
use std::time::Duration;

use integration_tests::{PLANT_RT, Rig};
use recording::session::Channel;
use recording::{Mapping, Trace, read_trace};

/// Seconds of the realtime session of the first test.
const SESSION_S: u64 = 20;

fn read(path: &Path) -> Trace {
    read_trace(path, &Mapping::device()).unwrap_or_else(|e| panic!("{e}"))
}

fn count(v: &serde_json::Value, key: &str) -> u64 {
    v["summary"][key]
        .as_str()
        .and_then(|s| s.parse().ok())
        .unwrap_or_else(|| panic!("{key} in {v}"))
}

#[test]
fn a_realtime_session_is_recorded_whole_and_replays() {
    let rig = Rig::exclusive("rec");
    let out = rig.path("session.mcap");
    let mut tendond = rig.tendond("c", &["--cpu", "1"]);
    let mut recorder = rig.recorder("r", &out, &[]);
    let mut args = PLANT_RT.to_vec();
    let duration = SESSION_S.to_string();
    args.extend(["--duration-s", &duration]);
    let mut plant = rig.plant("p", &args);
    // A live change halfway, recorded with the tick it applied from.
    std::thread::sleep(Duration::from_secs(SESSION_S / 2));
    let mut set = std::process::Command::new(&rig.bins.tendond);
    set.args([
        "set",
        "--instance",
        &rig.instance,
        "controller.limits.threshold=2990",
    ]);
    let set = rig.sandbox.apply(&mut set).output().expect("tendond set");
    assert!(
        set.status.success(),
        "{}",
        String::from_utf8_lossy(&set.stderr)
    );
    rig.expect_success(&mut plant, Duration::from_secs(SESSION_S + 60));
    // A status after the last command, then tendond's final command.
    std::thread::sleep(Duration::from_millis(1500));
    rig.stop_ok(&mut tendond);
    std::thread::sleep(Duration::from_millis(300));
    rig.stop_ok(&mut recorder);

    let plant = rig.plant_summary("p");
    let tendond = rig.tendond_summary("c");
    let record = rig.recorder_summary("r");
    assert_eq!(record["exit_code"], 0, "{record}");
    assert_eq!(
        count(&record, "messages /tendon/sensor"),
        plant.samples_published
    );
    assert_eq!(count(&record, "sensor_gaps"), 0);
    assert_eq!(count(&record, "sensor_before_start"), 0);
    assert_eq!(
        count(&record, "messages /tendon/command"),
        tendond["counters"]["commands_published"].as_u64().unwrap(),
        "every command tendond published: {record}"
    );
    assert_eq!(count(&record, "telemetry_gaps"), 0, "{record}");

    let trace = read(&out);
    let session = trace.session.expect("an MCAP session");
    assert!(session.truncated.is_none() && session.summary.is_some());
    let configuration = session.configuration.expect("tendond's configuration");
    assert!(
        configuration["configuration"].contains("[controller"),
        "{configuration:?}"
    );
    let bytes = std::fs::read(&out).unwrap();
    let changes = recording::session::read_channel(&bytes, Channel::Settings, 10).unwrap();
    assert_eq!(changes.len(), 1, "{changes:?}");
    let change = &changes[0].1;
    assert_eq!(change["settings"]["controller.limits.threshold"], 2990.0);
    assert!(change["tick"].as_u64().is_some_and(|t| t > 0), "{change:?}");
    assert_eq!(trace.rows.len() as u64, plant.samples_published);

    let replay_bin = rig.bins.tendond.with_file_name("tendon-replay");
    let commands = rig.path("commands.csv");
    let mut replay = std::process::Command::new(&replay_bin);
    replay.arg("--trace").arg(&out).arg("--out").arg(&commands);
    rig.sandbox.apply(&mut replay);
    let o = replay.output().expect("tendon-replay");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    let ticks = std::fs::read_to_string(&commands).unwrap().lines().count() - 1;
    assert_eq!(ticks as u64, plant.decision_ticks, "{err}");
    rig.finish();
}

#[test]
fn every_end_of_a_recording_leaves_a_file_the_readers_open() {
    let rig = Rig::exclusive("recend");
    let mut tendond = rig.tendond("c", &["--cpu", "1"]);
    let tmpfs = SmallDisk::mount(&rig.path("disk"), 2);
    let files = [
        rig.path("term.mcap"),
        rig.path("kill.mcap"),
        rig.path("limit.mcap"),
        tmpfs.dir.join("full.mcap"),
    ];
    let mut term = rig.recorder("term", &files[0], &[]);
    let mut kill = rig.recorder("kill", &files[1], &[]);
    let mut limit = rig.recorder("limit", &files[2], &["--max-size-mb", "1"]);
    let mut full = rig.recorder("full", &files[3], &[]);
    let rolling = rig.path("rolling.mcap");
    let mut split = rig.recorder("split", &rolling, &["--split-s", "1.5"]);
    let mut args = PLANT_RT.to_vec();
    args.extend(["--duration-s", "12"]);
    let mut plant = rig.plant("p", &args);

    std::thread::sleep(Duration::from_secs(4));
    split.signal(libc::SIGTERM).unwrap();
    term.signal(libc::SIGTERM).unwrap();
    kill.signal(libc::SIGKILL).unwrap();
    let limit_end = limit.wait_timeout(Duration::from_secs(30));
    let full_end = full.wait_timeout(Duration::from_secs(30));
    rig.expect_success(&mut term, Duration::from_secs(5));
    rig.expect_success(&mut split, Duration::from_secs(5));
    rig.expect_success(&mut plant, Duration::from_secs(60));
    rig.stop_ok(&mut tendond);
    let _ = kill.wait_timeout(Duration::from_secs(5));

    let term_file = read(&files[0]).session.unwrap();
    assert!(term_file.truncated.is_none(), "SIGTERM: {term_file:?}");
    let killed = read(&files[1]);
    let killed_session = killed.session.unwrap();
    assert!(killed_session.summary.is_none());
    assert!(
        !killed.rows.is_empty(),
        "kill -9: {}",
        killed_session.describe()
    );

    assert_eq!(limit_end.and_then(|s| s.code()), Some(4), "{}", rig.logs());
    let size = std::fs::metadata(&files[2]).unwrap().len();
    assert!(size <= 1_000_000, "{size} bytes over a 1 MB limit");
    assert!(read(&files[2]).session.unwrap().truncated.is_none());

    // Rolling files: each finished, each with tendond's configuration, and
    // together every sample the recorder counted.
    let parts: Vec<std::path::PathBuf> = (1..=9)
        .map(|i| rig.path(&format!("rolling-{i:04}.mcap")))
        .filter(|p| p.exists())
        .collect();
    assert!(parts.len() >= 3, "{parts:?}");
    let mut samples = 0;
    for part in &parts {
        let session = read(part).session.unwrap();
        assert!(
            session.truncated.is_none() && session.summary.is_some(),
            "{part:?}"
        );
        assert!(session.configuration.is_some(), "{part:?}");
        samples += session.messages[0];
    }
    let split_summary = rig.recorder_summary("split");
    assert_eq!(samples, count(&split_summary, "messages /tendon/sensor"));
    assert_eq!(
        split_summary["files"].as_array().map(Vec::len),
        Some(parts.len())
    );

    assert_eq!(full_end.and_then(|s| s.code()), Some(3), "{}", rig.logs());
    let full_file = read(&files[3]).session.unwrap();
    assert!(full_file.truncated.is_none(), "full disk: {full_file:?}");
    assert!(full_file.summary.unwrap()["ended"].contains("full"));
    drop(tmpfs);
    rig.finish();
}

/// A tmpfs of `mb` MiB at `dir`, unmounted when dropped: a disk that fills.
struct SmallDisk {
    dir: std::path::PathBuf,
}

impl SmallDisk {
    fn mount(dir: &Path, mb: u32) -> Self {
        std::fs::create_dir_all(dir).unwrap();
        let o = std::process::Command::new("mount")
            .args(["-t", "tmpfs", "-o", &format!("size={mb}m"), "tmpfs"])
            .arg(dir)
            .output()
            .expect("mount");
        assert!(
            o.status.success(),
            "this test mounts a small tmpfs (root or CAP_SYS_ADMIN): {}",
            String::from_utf8_lossy(&o.stderr)
        );
        Self {
            dir: dir.to_path_buf(),
        }
    }
}

impl Drop for SmallDisk {
    fn drop(&mut self) {
        let _ = std::process::Command::new("umount").arg(&self.dir).status();
    }
}
