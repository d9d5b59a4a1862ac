//! `tendon-latency --record`: `tendon-record` beside the measured run (not
//! the warm-up), to show what keeping a session costs the control loop. It
//! runs where its systemd unit puts it: on the plant's core, at nice 10.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Duration;

use testkit::Supervised;

/// A running recorder, stopped by [`RunningRecorder::stop`].
pub struct RunningRecorder {
    child: Supervised,
    log: PathBuf,
}

/// Starts `tendon-record` from `bin_dir` on `instance`, writing
/// `out/session.mcap`, on `cpu`; the iceoryx2 root and prefix come from
/// this process's environment.
pub fn start(
    bin_dir: &Path,
    instance: &str,
    out: &Path,
    cpu: usize,
) -> Result<RunningRecorder, String> {
    let recorder = bin_dir.join("tendon-record");
    if !recorder.is_file() {
        return Err(format!(
            "{} not found: cargo build --release -p recorder",
            recorder.display()
        ));
    }
    let log = out.join("tendon-record.log");
    let file = std::fs::File::create(&log).map_err(|e| format!("{}: {e}", log.display()))?;
    let mut cmd = Command::new("taskset");
    cmd.args(["-c", &cpu.to_string()])
        .arg(&recorder)
        .args(["--instance", instance, "--overwrite", "--out"])
        .arg(out.join("session.mcap"))
        .arg("--json-summary")
        .arg(out.join("tendon-record.json"))
        .stdout(Stdio::null())
        .stderr(file);
    let child = Supervised::spawn("tendon-record", &mut cmd)
        .map_err(|e| format!("tendon-record (through taskset): {e}"))?;
    // Subscribed before the plant starts: every sample is kept.
    let ready = testkit::wait::until(Duration::from_secs(10), || {
        std::fs::read_to_string(&log).is_ok_and(|t| t.contains("recording instance"))
    });
    if !ready {
        return Err(format!(
            "tendon-record did not start (see {})",
            log.display()
        ));
    }
    Ok(RunningRecorder { child, log })
}

impl RunningRecorder {
    /// Stops the recorder (SIGTERM finishes its file); returns its closing
    /// line, for the log.
    pub fn stop(mut self) -> String {
        let _ = self.child.signal(libc::SIGTERM);
        let _ = self.child.wait_timeout(Duration::from_secs(10));
        let text = std::fs::read_to_string(&self.log).unwrap_or_default();
        text.lines()
            .last()
            .unwrap_or("tendon-record: no output")
            .to_owned()
    }
}
