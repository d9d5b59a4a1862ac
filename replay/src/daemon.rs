//! The tendond a replay starts for itself when `--instance` names none,
//! found as the tests find it: `$TENDON_BIN_DIR`, then next to this
//! executable. It inherits the iceoryx2 root and prefix of the environment.

use std::path::PathBuf;
use std::process::{Child, Command, Stdio};

/// A tendond child, stopped with SIGTERM (its clean shutdown) and reaped on drop.
pub struct Daemon {
    child: Child,
}

/// Why no tendond could be started.
#[derive(Debug, thiserror::Error)]
pub enum DaemonError {
    #[error("tendond not found in {0:?} (set TENDON_BIN_DIR, or give --instance of a running one)")]
    NotFound(Vec<PathBuf>),
    #[error("cannot create {path}: {source}")]
    Log {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("cannot start {path}: {source}")]
    Start {
        path: PathBuf,
        source: std::io::Error,
    },
}

/// Where tendond is, or every place looked at.
pub fn find_tendond() -> Result<PathBuf, DaemonError> {
    let mut dirs = Vec::new();
    if let Some(d) = std::env::var_os("TENDON_BIN_DIR") {
        dirs.push(PathBuf::from(d));
    }
    if let Some(dir) = std::env::current_exe()
        .ok()
        .and_then(|e| e.parent().map(PathBuf::from))
    {
        dirs.push(dir);
    }
    dirs.iter()
        .map(|d| d.join("tendond"))
        .find(|p| p.is_file())
        .ok_or(DaemonError::NotFound(dirs))
}

impl Daemon {
    /// Starts tendond on `instance`, its output to `log` (or discarded).
    pub fn start(instance: &str, log: Option<&std::path::Path>) -> Result<Self, DaemonError> {
        let bin = find_tendond()?;
        let (out, err) = match log {
            Some(path) => {
                let log_error = |source| DaemonError::Log {
                    path: path.to_path_buf(),
                    source,
                };
                let f = std::fs::File::create(path).map_err(log_error)?;
                let g = f.try_clone().map_err(log_error)?;
                (Stdio::from(f), Stdio::from(g))
            }
            None => (Stdio::null(), Stdio::null()),
        };
        let child = Command::new(&bin)
            .args(["--instance", instance, "--no-realtime", "--cpu", "none"])
            .stdout(out)
            .stderr(err)
            .spawn()
            .map_err(|source| DaemonError::Start { path: bin, source })?;
        Ok(Self { child })
    }
}

impl Drop for Daemon {
    fn drop(&mut self) {
        if let Ok(pid) = i32::try_from(self.child.id()) {
            // SAFETY: signalling our own child, which we have not reaped yet.
            #[allow(unsafe_code)]
            unsafe {
                libc::kill(pid, libc::SIGTERM);
            }
        }
        let give_up = std::time::Instant::now() + std::time::Duration::from_secs(5);
        while std::time::Instant::now() < give_up {
            if let Ok(Some(_)) = self.child.try_wait() {
                return;
            }
            std::thread::sleep(std::time::Duration::from_millis(20));
        }
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}
