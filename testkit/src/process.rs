//! Child processes that are always reaped: the demo, the latency benchmark
//! and the multi-process tests start `tendond` and `plant-sim run` through
//! [`Supervised`], whose drop kills and waits for a child that is still
//! running (an unreaped child keeps its iceoryx2 node from being seen as
//! dead). Also: where the sibling binaries are.

use std::path::PathBuf;
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

/// A running child, killed and reaped on drop.
#[derive(Debug)]
pub struct Supervised {
    name: String,
    child: Option<Child>,
    status: Option<ExitStatus>,
}

impl Supervised {
    /// Starts `command`; `name` is for messages.
    pub fn spawn(name: &str, command: &mut Command) -> std::io::Result<Self> {
        let child = command.stdin(Stdio::null()).spawn()?;
        Ok(Self {
            name: name.to_owned(),
            child: Some(child),
            status: None,
        })
    }

    pub fn name(&self) -> &str {
        &self.name
    }

    /// Process id, while it has not been reaped.
    pub fn pid(&self) -> Option<u32> {
        self.child.as_ref().map(Child::id)
    }

    /// Sends a signal (SIGINT, SIGTERM, SIGKILL, SIGSTOP, SIGCONT...).
    pub fn signal(&self, signal: i32) -> std::io::Result<()> {
        let pid = self
            .pid()
            .ok_or_else(|| std::io::Error::other(format!("{} was already reaped", self.name)))?;
        // SAFETY: kill(2) on our own child's pid; it cannot be reused before we reap it.
        if unsafe { libc::kill(pid as libc::pid_t, signal) } == 0 {
            Ok(())
        } else {
            Err(std::io::Error::last_os_error())
        }
    }

    /// Whether it has exited (reaping it if so).
    pub fn try_status(&mut self) -> Option<ExitStatus> {
        if self.status.is_none()
            && let Some(child) = self.child.as_mut()
            && let Ok(Some(status)) = child.try_wait()
        {
            self.status = Some(status);
            self.child = None;
        }
        self.status
    }

    /// Waits up to `timeout` for it to exit.
    pub fn wait_timeout(&mut self, timeout: Duration) -> Option<ExitStatus> {
        let give_up = Instant::now() + timeout;
        loop {
            if let Some(status) = self.try_status() {
                return Some(status);
            }
            if Instant::now() >= give_up {
                return None;
            }
            std::thread::sleep(Duration::from_millis(5));
        }
    }

    /// SIGKILL and reap.
    pub fn kill(&mut self) -> Option<ExitStatus> {
        if let Some(mut child) = self.child.take() {
            let _ = child.kill();
            self.status = child.wait().ok();
        }
        self.status
    }

    /// The clean way out: SIGINT, wait up to `grace`, then SIGKILL; always reaped.
    pub fn stop(&mut self, grace: Duration) -> Option<ExitStatus> {
        if self.try_status().is_some() {
            return self.status;
        }
        let _ = self.signal(libc::SIGINT);
        if let Some(status) = self.wait_timeout(grace) {
            return Some(status);
        }
        self.kill()
    }
    /// It must exit by itself with 0 within `timeout`; else it is killed
    /// and the test fails with `logs()`.
    #[track_caller]
    pub fn expect_success(&mut self, timeout: Duration, logs: impl FnOnce() -> String) {
        match self.wait_timeout(timeout) {
            Some(s) if s.success() => {}
            Some(s) => panic!("{} exited with {s}\n{}", self.name, logs()),
            None => {
                self.kill();
                panic!(
                    "{} did not finish within {timeout:?}\n{}",
                    self.name,
                    logs()
                )
            }
        }
    }

    /// SIGINT, and it must exit with 0 within 5 s; else the test fails with
    /// `logs()`.
    #[track_caller]
    pub fn stop_ok(&mut self, logs: impl FnOnce() -> String) {
        match self.stop(Duration::from_secs(5)) {
            Some(s) if s.success() => {}
            other => panic!("{} did not stop cleanly: {other:?}\n{}", self.name, logs()),
        }
    }
}

impl Drop for Supervised {
    fn drop(&mut self) {
        self.kill();
    }
}

/// A sibling binary of the running executable (`target/<profile>/NAME`),
/// found from a test executable in `target/<profile>/deps/` too.
pub fn sibling_binary(name: &str) -> Option<PathBuf> {
    let exe = std::env::current_exe().ok()?;
    let dir = exe.parent()?;
    [dir, dir.parent().unwrap_or(dir)]
        .iter()
        .map(|d| d.join(name))
        .find(|p| p.is_file())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_dropped_child_is_killed_and_reaped() {
        let child = Supervised::spawn("sleep", Command::new("sleep").arg("30")).unwrap();
        let pid = child.pid().unwrap();
        drop(child);
        // SAFETY: signal 0 only checks for existence.
        let alive = unsafe { libc::kill(pid as libc::pid_t, 0) } == 0;
        assert!(!alive, "child {pid} still exists");
    }

    #[test]
    fn stop_interrupts_then_reaps() {
        let mut child = Supervised::spawn("sleep", Command::new("sleep").arg("30")).unwrap();
        let status = child.stop(Duration::from_secs(2)).unwrap();
        assert!(!status.success());
        assert!(child.pid().is_none());
    }
}
