//! A deadline for one test's rig. A test that hangs (in a child, in an
//! iceoryx2 call of the test itself) would otherwise hold the whole CI run
//! until its time limit and say nothing; this one fails the test binary
//! after the deadline, with the children's logs and, where gdb can attach,
//! every thread's stack of the test process.

use std::fs::File;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::{Arc, Condvar, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// The deadline when `TENDON_IT_DEADLINE_S` does not set one: above the
/// longest test's own timeouts (a 180 s wait), far below the CI's limit.
pub const DEFAULT_DEADLINE: Duration = Duration::from_secs(600);

/// What the watchdog needs to report and to clean up after a hang.
pub struct Subject {
    pub instance: String,
    pub dir: PathBuf,
    pub child_pids: Arc<Mutex<Vec<u32>>>,
    /// The rig's iceoryx2 root folder and file prefix, removed (by plain
    /// file removal: an iceoryx2 call may be what hangs) once the children
    /// are dead.
    pub sandbox_root: PathBuf,
    pub sandbox_prefix: String,
}

/// Disarmed on drop.
pub struct Watchdog {
    finished: Arc<(Mutex<bool>, Condvar)>,
    thread: Option<JoinHandle<()>>,
}

/// `TENDON_IT_DEADLINE_S` (seconds, > 0), else [`DEFAULT_DEADLINE`].
pub fn deadline_from_env() -> Duration {
    std::env::var("TENDON_IT_DEADLINE_S")
        .ok()
        .and_then(|s| s.trim().parse::<f64>().ok())
        .filter(|s| s.is_finite() && *s > 0.0 && *s < 1e6)
        .map_or(DEFAULT_DEADLINE, Duration::from_secs_f64)
}

impl Watchdog {
    pub fn arm(subject: Subject, deadline: Duration) -> Self {
        let finished = Arc::new((Mutex::new(false), Condvar::new()));
        let seen = Arc::clone(&finished);
        let thread = std::thread::Builder::new()
            .name(format!("watchdog-{}", subject.instance))
            .spawn(move || {
                let give_up = Instant::now() + deadline;
                let (lock, changed) = &*seen;
                let mut done = lock.lock().unwrap_or_else(|e| e.into_inner());
                while !*done {
                    let left = give_up.saturating_duration_since(Instant::now());
                    if left.is_zero() {
                        give_up_on(&subject, deadline);
                    }
                    done = changed
                        .wait_timeout(done, left)
                        .unwrap_or_else(|e| e.into_inner())
                        .0;
                }
            })
            .ok();
        Self { finished, thread }
    }
}

impl Drop for Watchdog {
    fn drop(&mut self) {
        let (lock, changed) = &*self.finished;
        *lock.lock().unwrap_or_else(|e| e.into_inner()) = true;
        changed.notify_all();
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

fn give_up_on(subject: &Subject, deadline: Duration) -> ! {
    report(&format!(
        "\n[{}] the test is still running after {deadline:?}: it hangs. Its stacks and its children's logs follow; the test binary exits.",
        subject.instance
    ));
    report(&own_stacks(&subject.dir));
    let pids = subject
        .child_pids
        .lock()
        .map(|p| p.clone())
        .unwrap_or_default();
    let children: Vec<u32> = pids.into_iter().filter(|p| is_own_child(*p)).collect();
    for &pid in &children {
        // SAFETY: kill(2) on a process whose parent is this process: an
        // unreaped child of ours, so the pid cannot have been reused.
        unsafe { libc::kill(pid as libc::pid_t, libc::SIGKILL) };
    }
    reap(&children, Duration::from_secs(10));
    report(&testkit::log_tails(&subject.dir, 40));
    let _ = testkit::remove_prefix_leftovers(&subject.sandbox_prefix);
    let _ = std::fs::remove_dir_all(&subject.sandbox_root);
    let _ = std::fs::remove_dir_all(&subject.dir);
    std::process::exit(101);
}

/// Straight to file descriptor 2. The test harness captures `eprintln!` of
/// a test's threads, this one included, and prints it only when the test
/// ends; the process exits first, so a report by `eprintln!` is lost.
fn report(text: &str) {
    use std::io::Write;
    let mut err = std::io::stderr().lock();
    let _ = writeln!(err, "{text}");
    let _ = err.flush();
}

/// Reaps `children` (killed), giving up after `patience`: a process stuck in
/// the kernel must not hang the watchdog too.
fn reap(children: &[u32], patience: Duration) {
    let give_up = Instant::now() + patience;
    let mut left: Vec<u32> = children.to_vec();
    while !left.is_empty() && Instant::now() < give_up {
        // SAFETY: waitpid(2) with WNOHANG on our own children; it never blocks.
        left.retain(|&pid| unsafe {
            libc::waitpid(pid as libc::pid_t, std::ptr::null_mut(), libc::WNOHANG) == 0
        });
        std::thread::sleep(Duration::from_millis(20));
    }
    if !left.is_empty() {
        report(&format!(
            "children {left:?} did not die within {patience:?} of SIGKILL"
        ));
    }
}

/// Whether `pid` is a (living or unreaped) child of this process.
fn is_own_child(pid: u32) -> bool {
    let Ok(stat) = std::fs::read_to_string(format!("/proc/{pid}/stat")) else {
        return false;
    };
    // The fields after the command name, which is in parentheses and may
    // hold spaces: state, then the parent's pid.
    let after_name = stat.rsplit_once(')').map_or("", |(_, rest)| rest);
    after_name.split_whitespace().nth(1) == Some(&std::process::id().to_string())
}

/// Every thread's stack of this process, by gdb, if it is installed and may
/// attach (Yama's ptrace scope is opened to it for the purpose); gdb gets a
/// minute.
fn own_stacks(dir: &Path) -> String {
    // SAFETY: prctl(PR_SET_PTRACER) only changes who may trace this process.
    unsafe { libc::prctl(libc::PR_SET_PTRACER, libc::PR_SET_PTRACER_ANY, 0, 0, 0) };
    let path = dir.join("stacks.txt");
    let (Ok(out), Ok(err)) = (File::create(&path), File::create(dir.join("stacks.err"))) else {
        return "(no file for the stacks)".to_owned();
    };
    let gdb = Command::new("gdb")
        .args(["-p", &std::process::id().to_string(), "-batch"])
        .args(["-ex", "thread apply all bt"])
        .stdin(Stdio::null())
        .stdout(out)
        .stderr(err)
        .spawn();
    let Ok(mut gdb) = gdb else {
        return "(no gdb here: no stacks)".to_owned();
    };
    let give_up = Instant::now() + Duration::from_secs(60);
    while matches!(gdb.try_wait(), Ok(None)) && Instant::now() < give_up {
        std::thread::sleep(Duration::from_millis(50));
    }
    let _ = gdb.kill();
    let _ = gdb.wait();
    std::fs::read_to_string(&path).unwrap_or_default()
}
