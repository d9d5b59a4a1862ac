//! tendond under systemd's notification protocol, with the test as the
//! service manager (a Unix datagram socket it binds as `$NOTIFY_SOCKET`):
//! READY=1 once the control thread runs, WATCHDOG=1 while the control loop
//! turns, none once the loop hangs (a test hook freezes it while the rest
//! of the daemon lives on), STOPPING=1 on SIGTERM.

use std::os::unix::net::UnixDatagram;
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

const TENDOND: &str = env!("CARGO_BIN_EXE_tendond");
/// The loop turns at least every status period (100 ms) without a plant.
const CONFIG: &str = "[service]\nstatus_period_ms = 100.0\nsensor_deadline_ms = 150.0\n";
/// systemd's WatchdogSec; tendond pings twice per period.
const WATCHDOG: Duration = Duration::from_millis(400);

struct Manager {
    socket: UnixDatagram,
    dir: PathBuf,
    child: Child,
    started: Instant,
}

impl Manager {
    fn start(tag: &str, freeze_after_s: Option<f64>) -> Self {
        let pid = std::process::id();
        let dir = std::env::temp_dir().join(format!("tendond-watchdog-{tag}-{pid}"));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join("tendond.toml"), CONFIG).unwrap();
        let socket_path = dir.join("notify.sock");
        let socket = UnixDatagram::bind(&socket_path).unwrap();
        socket
            .set_read_timeout(Some(Duration::from_millis(50)))
            .unwrap();
        let mut cmd = Command::new(TENDOND);
        cmd.args(["--config", dir.join("tendond.toml").to_str().unwrap()])
            .args(["--instance", &format!("wd{tag}")])
            .args(["--controller", "pd", "--cpu", "-1", "--no-realtime"])
            .args(["--iox2-root", dir.join("iox2").to_str().unwrap()])
            .args(["--iox2-prefix", &format!("iox2_wd{tag}{pid}_")])
            .env("NOTIFY_SOCKET", &socket_path)
            .env("WATCHDOG_USEC", WATCHDOG.as_micros().to_string())
            .env_remove("WATCHDOG_PID")
            .env("RUST_LOG", "warn")
            .stdout(Stdio::null())
            .stderr(Stdio::null());
        if let Some(s) = freeze_after_s {
            cmd.env("TENDOND_TEST_FREEZE_LOOP_AFTER_S", s.to_string());
        }
        let child = cmd.spawn().expect("tendond starts");
        Self {
            socket,
            dir,
            child,
            started: Instant::now(),
        }
    }

    /// Every notification until `until` after start, with its arrival time.
    fn collect(&self, until: Duration) -> Vec<(Duration, String)> {
        let mut got = Vec::new();
        let mut buf = [0u8; 512];
        while self.started.elapsed() < until {
            if let Ok(n) = self.socket.recv(&mut buf) {
                let text = String::from_utf8_lossy(&buf[..n]).into_owned();
                got.push((self.started.elapsed(), text));
            }
        }
        got
    }

    fn stop(&mut self) -> (i32, Vec<String>) {
        unsafe { libc::kill(self.child.id() as i32, libc::SIGTERM) };
        let deadline = Instant::now() + Duration::from_secs(20);
        let mut after = Vec::new();
        let mut buf = [0u8; 512];
        let code = loop {
            if let Ok(n) = self.socket.recv(&mut buf) {
                after.push(String::from_utf8_lossy(&buf[..n]).into_owned());
            }
            if let Some(status) = self.child.try_wait().unwrap() {
                break status.code().unwrap_or(-1);
            }
            assert!(Instant::now() < deadline, "tendond did not stop on SIGTERM");
        };
        while let Ok(n) = self.socket.recv(&mut buf) {
            after.push(String::from_utf8_lossy(&buf[..n]).into_owned());
        }
        (code, after)
    }
}

impl Drop for Manager {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
        let _ = std::fs::remove_dir_all(&self.dir);
        let prefix = "iox2_wd";
        if let Ok(entries) = std::fs::read_dir("/dev/shm") {
            let pid = std::process::id().to_string();
            for e in entries.flatten() {
                let name = e.file_name().to_string_lossy().into_owned();
                if name.starts_with(prefix) && name.contains(&pid) {
                    let _ = std::fs::remove_file(e.path());
                }
            }
        }
    }
}

fn ready_at(got: &[(Duration, String)]) -> Duration {
    let first = got
        .first()
        .expect("a notification within the start-up time");
    assert!(
        first.1.lines().any(|l| l == "READY=1"),
        "the first notification is READY=1, got {got:?}"
    );
    first.0
}

fn pings_between(got: &[(Duration, String)], from: Duration, to: Duration) -> usize {
    got.iter()
        .filter(|(t, m)| *t >= from && *t < to && m == "WATCHDOG=1")
        .count()
}

#[test]
fn ready_then_watchdog_pings_while_the_loop_turns() {
    let mut m = Manager::start("live", None);
    let got = m.collect(Duration::from_secs(12));
    let ready = ready_at(&got);
    // 200 ms between pings: 3 s after ready holds 15; a loaded machine may
    // lose a few to its pauses, never most.
    let pings = pings_between(&got, ready, ready + Duration::from_secs(3));
    assert!(pings >= 8, "{pings} pings in 3 s: {got:?}");
    let (code, after) = m.stop();
    assert_eq!(code, 0);
    assert!(after.iter().any(|m| m == "STOPPING=1"), "{after:?}");
}

#[test]
fn a_hung_control_loop_stops_the_watchdog_pings() {
    let freeze_after = Duration::from_millis(1500);
    let mut m = Manager::start("hung", Some(freeze_after.as_secs_f64()));
    let got = m.collect(Duration::from_secs(8));
    let ready = ready_at(&got);
    // The loop starts just before READY=1, so it freezes about 1.5 s later.
    let before = pings_between(&got, ready, ready + Duration::from_millis(1300));
    assert!(before >= 3, "{before} pings before the freeze: {got:?}");
    // One more ping may be under way at the freeze (half a period), then none.
    let quiet_from = ready + freeze_after + WATCHDOG;
    assert!(
        quiet_from + Duration::from_secs(2) < Duration::from_secs(8),
        "a long enough look"
    );
    let after = pings_between(&got, quiet_from, Duration::from_secs(8));
    assert_eq!(after, 0, "pings after the loop hung: {got:?}");
    // The housekeeping thread still lives: the daemon still stops cleanly.
    let (code, _) = m.stop();
    assert_eq!(code, 0);
}
