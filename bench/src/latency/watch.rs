//! `tendon-latency --watch json|dashboard`: a `tendond watch` beside the
//! measured run, to show what a live view costs the control loop. The
//! dashboard needs a terminal; it gets one from a detached tmux session.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Duration;

use testkit::Supervised;

/// Which view runs beside the measured run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum WatchMode {
    /// `tendond watch --json`, its lines written to `watch.jsonl`.
    Json,
    /// The terminal dashboard, in a detached 130×40 tmux session.
    Dashboard,
}

/// A running view, stopped by [`RunningWatch::stop`].
pub enum RunningWatch {
    Json { child: Supervised, lines: PathBuf },
    Dashboard { session: String },
}

/// The view's command line: `tendond watch` on `cpu` at nice 10 when
/// `taskset` is there, as the device's units run the bridge (CPUAffinity=0,
/// Nice=10), so that what is measured is the view's cost to a loop whose
/// core is left to it.
fn watch_command(tendond: &Path, cpu: usize) -> Vec<String> {
    let mut argv = Vec::new();
    if Command::new("taskset")
        .arg("-V")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success())
    {
        argv.extend(["taskset", "-c", &cpu.to_string(), "nice", "-n", "10"].map(String::from));
    }
    argv.push(tendond.display().to_string());
    argv.push("watch".to_owned());
    argv
}

/// Starts the view on `instance`, on `cpu` (the plant's core, not
/// tendond's); the iceoryx2 root and prefix come from this process's
/// environment, which the children inherit.
pub fn start(
    mode: WatchMode,
    bin_dir: &Path,
    instance: &str,
    out: &Path,
    cpu: usize,
) -> Result<RunningWatch, String> {
    let argv = watch_command(&bin_dir.join("tendond"), cpu);
    match mode {
        WatchMode::Json => {
            let lines = out.join("watch.jsonl");
            let file =
                std::fs::File::create(&lines).map_err(|e| format!("{}: {e}", lines.display()))?;
            let mut cmd = Command::new(&argv[0]);
            cmd.args(&argv[1..])
                .args(["--json", "--instance", instance])
                .stdout(file)
                .stderr(Stdio::null());
            let child = Supervised::spawn("watch", &mut cmd).map_err(|e| format!("watch: {e}"))?;
            Ok(RunningWatch::Json { child, lines })
        }
        WatchMode::Dashboard => {
            let session = format!("tendon-latency-{}", std::process::id());
            let mut cmd = Command::new("tmux");
            cmd.args(["new-session", "-d", "-s", &session, "-x", "130", "-y", "40"]);
            for var in [protocol::ipc::ENV_ROOT_PATH, protocol::ipc::ENV_PREFIX] {
                if let Ok(v) = std::env::var(var) {
                    cmd.args(["-e", &format!("{var}={v}")]);
                }
            }
            cmd.args(&argv).args(["--instance", instance]);
            let status = cmd.status().map_err(|e| format!("tmux: {e}"))?;
            if !status.success() {
                return Err(format!("tmux new-session exited with {status}"));
            }
            Ok(RunningWatch::Dashboard { session })
        }
    }
}

impl RunningWatch {
    /// Stops the view; returns a line on what it saw, for the log.
    pub fn stop(self) -> String {
        match self {
            RunningWatch::Json { mut child, lines } => {
                let _ = child.stop(Duration::from_secs(5));
                let n = std::fs::read_to_string(&lines)
                    .map(|t| t.lines().count())
                    .unwrap_or(0);
                format!("watch --json: {n} lines in {}", lines.display())
            }
            RunningWatch::Dashboard { session } => {
                let screen = Command::new("tmux")
                    .args(["capture-pane", "-p", "-t", &session])
                    .output()
                    .map(|o| String::from_utf8_lossy(&o.stdout).into_owned())
                    .unwrap_or_default();
                let _ = Command::new("tmux")
                    .args(["kill-session", "-t", &session])
                    .status();
                let shown = screen
                    .lines()
                    .find(|l| l.contains("tendond watch"))
                    .unwrap_or("");
                format!("watch dashboard: {}", shown.trim())
            }
        }
    }
}
