//! A private iceoryx2 root folder and file prefix per run, so that parallel
//! runs (tests, the demo, benchmarks) never meet, and a check that nothing
//! of a run is left behind.

use std::path::{Path, PathBuf};
use std::process::Command;

use protocol::IpcOptions;
use protocol::ipc::{ENV_PREFIX, ENV_ROOT_PATH};

/// A private iceoryx2 root folder and file prefix, removed again by
/// [`IpcSandbox::clean`] (and on drop).
#[derive(Debug)]
pub struct IpcSandbox {
    pub root: PathBuf,
    pub prefix: String,
}

impl IpcSandbox {
    /// Unique for this process and call; `tag` (its first 8 characters)
    /// names it. Kept short: iceoryx2 puts unix sockets in the root folder,
    /// and a socket path has at most 107 bytes.
    pub fn new(tag: &str) -> Self {
        static COUNT: std::sync::atomic::AtomicU32 = std::sync::atomic::AtomicU32::new(0);
        let n = COUNT.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let id = format!("{:x}x{n:x}", std::process::id());
        let tag: String = tag
            .chars()
            .filter(char::is_ascii_alphanumeric)
            .take(8)
            .collect();
        Self {
            root: PathBuf::from(format!("/tmp/tiox-{tag}-{id}")),
            prefix: format!("iox2_{id}_"),
        }
    }

    /// Puts the children of `command` into the sandbox.
    pub fn apply<'c>(&self, command: &'c mut Command) -> &'c mut Command {
        command
            .env(ENV_ROOT_PATH, &self.root)
            .env(ENV_PREFIX, &self.prefix)
    }

    /// The sandbox as the programs' flags, `--iox2-root R --iox2-prefix P`,
    /// for a command line that says where it runs as a user would.
    pub fn flags(&self) -> [String; 4] {
        [
            "--iox2-root".to_owned(),
            self.root.display().to_string(),
            "--iox2-prefix".to_owned(),
            self.prefix.clone(),
        ]
    }

    /// The sandbox's options for a node of this process.
    pub fn options(&self) -> IpcOptions {
        IpcOptions {
            root_path: Some(self.root.display().to_string()),
            prefix: Some(self.prefix.clone()),
            ..IpcOptions::default()
        }
    }

    /// Files of the sandbox's prefix in /dev/shm.
    pub fn shm_files(&self) -> Vec<String> {
        shm_files_with_prefix(&self.prefix)
    }

    /// Files left in the root folder (services, nodes), recursively.
    pub fn root_files(&self) -> Vec<PathBuf> {
        let mut out = Vec::new();
        collect_files(&self.root, &mut out);
        out
    }

    /// Removes what dead nodes left behind (via a fresh node, as iceoryx2
    /// does on creation), then the prefix's files and the root folder.
    /// Call it once every child has been reaped: then every empty segment
    /// is abandoned, and goes first without a grace ([`protocol::orphans`]).
    pub fn clean(&self) {
        protocol::orphans::remove_empty_segments(&self.prefix, std::time::Duration::ZERO);
        if self.root.exists()
            && let Ok(node) = protocol::create_node("sandbox-cleaner", &self.options())
        {
            protocol::cleanup_dead_nodes(&node);
        }
        let _ = remove_prefix_leftovers(&self.prefix);
        let _ = std::fs::remove_dir_all(&self.root);
    }
}

impl Drop for IpcSandbox {
    fn drop(&mut self) {
        let _ = remove_prefix_leftovers(&self.prefix);
        let _ = std::fs::remove_dir_all(&self.root);
    }
}

/// Removes the files iceoryx2 leaves in `/dev/shm` by design for a prefix (one
/// management segment per prefix), once no process uses that prefix any more.
/// Refuses the shared default prefix `iox2_`, which other programs may use.
/// Returns how many files were removed.
pub fn remove_prefix_leftovers(prefix: &str) -> std::io::Result<usize> {
    if prefix.len() <= "iox2_".len() || prefix.contains('/') {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            "refusing to remove the files of the default or an invalid prefix",
        ));
    }
    let mut removed = 0;
    for entry in std::fs::read_dir("/dev/shm")? {
        let entry = entry?;
        if entry.file_name().to_string_lossy().starts_with(prefix)
            && std::fs::remove_file(entry.path()).is_ok()
        {
            removed += 1;
        }
    }
    Ok(removed)
}

/// Names of the files in /dev/shm that start with `prefix`.
pub fn shm_files_with_prefix(prefix: &str) -> Vec<String> {
    std::fs::read_dir("/dev/shm")
        .map(|entries| {
            entries
                .filter_map(Result::ok)
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .filter(|n| n.starts_with(prefix))
                .collect()
        })
        .unwrap_or_default()
}

fn collect_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for entry in entries.filter_map(Result::ok) {
        let path = entry.path();
        if path.is_dir() {
            collect_files(&path, out);
        } else {
            out.push(path);
        }
    }
}
