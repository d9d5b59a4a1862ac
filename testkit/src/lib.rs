//! The harnesses that tests, the demo and the benchmarks share, written
//! once: a fresh folder per test that is removed at the end, a binary run to
//! its end with its output as text ([`Scratch`], [`run`]) and judged
//! ([`cli`], [`json`]), the fuzz corpora checked ([`corpus`]), child
//! processes that are always reaped ([`process`]) and whose logs explain a
//! failure ([`logs`]), waiting with a deadline ([`wait`]), traces read back
//! ([`trace`]), the watch stream judged ([`watch`]), a sample every check
//! accepts ([`samples`]), a private iceoryx2 sandbox per run ([`sandbox`])
//! and the machine a report ran on ([`machine`]). It depends on `protocol`
//! (for the sandbox and the samples) and `serde_json` (for the programs'
//! JSON output) and nothing above them, so that `model`, `control` and
//! `protocol`'s own integration tests can take it as a dev-dependency.

pub mod cli;
pub mod corpus;
pub mod json;
pub mod logs;
pub mod machine;
pub mod process;
pub mod samples;
pub mod sandbox;
pub mod trace;
pub mod wait;
pub mod watch;

pub use cli::{assert_refused, assert_success, words};
pub use logs::log_tails;
pub use machine::Machine;
pub use process::{Supervised, sibling_binary};
pub use sandbox::{IpcSandbox, remove_prefix_leftovers, shm_files_with_prefix};
pub use wait::eventually;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// A fresh folder per test, removed when dropped.
#[derive(Debug)]
pub struct Scratch(PathBuf);

impl Scratch {
    /// `<temp>/<suite>-<name>-<pid>`, emptied first; distinct names keep the
    /// tests of one suite apart when they run in parallel.
    pub fn new(suite: &str, name: &str) -> Self {
        let dir = std::env::temp_dir().join(format!("{suite}-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir)
            .unwrap_or_else(|e| panic!("scratch folder {}: {e}", dir.display()));
        Scratch(dir)
    }

    /// The folder itself.
    pub fn dir(&self) -> &Path {
        &self.0
    }

    /// A file in the folder, as a command-line argument.
    pub fn path(&self, name: &str) -> String {
        self.0.join(name).display().to_string()
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// Runs `bin` with `args` to its end.
pub fn run(bin: impl AsRef<Path>, args: &[&str]) -> Output {
    let bin = bin.as_ref();
    Command::new(bin)
        .args(args)
        .output()
        .unwrap_or_else(|e| panic!("{} does not start: {e}", bin.display()))
}

/// The run's stdout as text.
pub fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// The run's stderr as text.
pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}
