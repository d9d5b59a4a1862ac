//! The tendond a replay starts for itself when `--instance` names none,
//! found as the tests find it: `$TENDON_BIN_DIR`, then next to this
//! executable. It inherits the iceoryx2 root and prefix of the environment.

use std::path::PathBuf;
use std::process::{Child, Command, Stdio};

/// A tendond child, stopped with SIGTERM (its clean shutdown) and reaped on drop.
pub struct Daemon {
    child: Child,
}

/// Where tendond is, or every place looked at.
pub fn find_tendond() -> Result<PathBuf, String> {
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
        .ok_or_else(|| format!("tendond not found in {dirs:?} (set TENDON_BIN_DIR, or give --instance of a running one)"))
}

impl Daemon {
    /// Starts tendond on `instance`, its output to `log` (or discarded).
    pub fn start(instance: &str, log: Option<&std::path::Path>) -> Result<Self, String> {
        let bin = find_tendond()?;
        let (out, err) = match log {
            Some(path) => {
                let f = std::fs::File::create(path)
                    .map_err(|e| format!("cannot create {}: {e}", path.display()))?;
                let g = f.try_clone().map_err(|e| e.to_string())?;
                (Stdio::from(f), Stdio::from(g))
            }
            None => (Stdio::null(), Stdio::null()),
        };
        let child = Command::new(&bin)
            .args(["--instance", instance, "--no-realtime", "--cpu", "-1"])
            .stdout(out)
            .stderr(err)
            .spawn()
            .map_err(|e| format!("cannot start {}: {e}", bin.display()))?;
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
