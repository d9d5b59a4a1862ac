//! Multi-process integration tests: the real `tendond` and `plant-sim run`
//! talking over iceoryx2, one test per behaviour of the system (tests/*.rs).
//!
//! Every test gets a [`Rig`]: its own instance name, its own iceoryx2 root
//! folder and prefix (so tests never meet, in parallel or not), a folder for
//! the children's logs and summaries, and children that are killed and
//! reaped whatever happens ([`Supervised`]). [`Rig::finish`] checks that
//! nothing of the test is left in /dev/shm or the iceoryx2 root folder.
//! A rig has a deadline (10 min, `TENDON_IT_DEADLINE_S`): a test that hangs
//! fails with its stacks and logs instead of holding the CI run.
//!
//! `cargo test --workspace` builds both binaries (for the plant-sim and
//! service packages' own tests) into the test's profile folder before any
//! test runs, optimised (the dev and test profiles build at opt-level 2), and
//! that is where they are looked up, after `$TENDON_BIN_DIR` (CI points it at
//! a release build). `cargo test -p integration-tests` alone does not build
//! them: then build them first, e.g. `cargo build -p plant-sim -p service`.

pub use plant_sim::run::RunSummary;
pub use testkit::IpcSandbox;
pub use testkit::Supervised;
pub use testkit::eventually;

/// `plant-sim run` paced in real time on core 0 at real-time priority: the
/// plant of the timing tests (tendond takes core 1).
pub const PLANT_RT: [&str; 6] = ["--pacing", "realtime", "--cpu", "0", "--rt-priority", "70"];

#[path = "src/watchdog.rs"]
mod watchdog;

/// safety/hazards.toml: parsed, checked against the workspace, rendered.
#[path = "src/safety/mod.rs"]
pub mod safety;

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::Duration;

/// The two binaries under test, and the recorder beside them.
#[derive(Debug, Clone)]
pub struct Bins {
    pub plant: PathBuf,
    pub tendond: PathBuf,
    /// `tendon-record`, from the same folder (built by `cargo test
    /// --workspace` too; checked where a test uses it).
    pub recorder: PathBuf,
}

fn target_dirs() -> Vec<PathBuf> {
    let mut dirs = Vec::new();
    if let Some(d) = std::env::var_os("TENDON_BIN_DIR") {
        dirs.push(PathBuf::from(d));
    }
    // Tests run from target/<profile>/deps/<test>-<hash>. The own profile
    // first: a release build left from earlier may be stale.
    if let Ok(exe) = std::env::current_exe()
        && let Some(profile_dir) = exe.parent().and_then(Path::parent)
    {
        dirs.push(profile_dir.to_path_buf());
        if let Some(target) = profile_dir.parent() {
            dirs.push(target.join("release"));
        }
    }
    dirs
}

/// Where `plant-sim` and `tendond` are; panics with how to build them.
pub fn bins() -> Bins {
    for dir in target_dirs() {
        let (plant, tendond) = (dir.join("plant-sim"), dir.join("tendond"));
        if plant.is_file() && tendond.is_file() {
            let recorder = dir.join("tendon-record");
            return Bins {
                plant,
                tendond,
                recorder,
            };
        }
    }
    panic!(
        "plant-sim and tendond not found in {:?}: run `cargo build -p plant-sim -p service` first",
        target_dirs()
    );
}

static EXCLUSIVE: Mutex<()> = Mutex::new(());

/// Timing tests of one test binary take turns (they pin to the same cores).
pub fn exclusive() -> MutexGuard<'static, ()> {
    EXCLUSIVE.lock().unwrap_or_else(|e| e.into_inner())
}

static SERIAL: AtomicUsize = AtomicUsize::new(0);

/// One test's world.
pub struct Rig {
    pub bins: Bins,
    pub sandbox: IpcSandbox,
    pub instance: String,
    pub dir: PathBuf,
    children: AtomicUsize,
    child_pids: Arc<Mutex<Vec<u32>>>,
    _watchdog: watchdog::Watchdog,
    /// The turn of a timing test ([`Rig::exclusive`]), held to the end.
    _turn: Option<MutexGuard<'static, ()>>,
}

impl Rig {
    /// `tag`: letters and digits, names the test in folders and prefixes.
    pub fn new(tag: &str) -> Self {
        let n = SERIAL.fetch_add(1, Ordering::Relaxed);
        let pid = std::process::id();
        let dir = std::env::temp_dir().join(format!("tendon-it-{tag}-{pid}-{n}"));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).expect("temp folder");
        let instance = format!("it-{tag}-{pid}-{n}");
        let child_pids = Arc::new(Mutex::new(Vec::new()));
        let sandbox = IpcSandbox::new(&format!("it{tag}{n}"));
        let subject = watchdog::Subject {
            instance: instance.clone(),
            dir: dir.clone(),
            child_pids: Arc::clone(&child_pids),
            sandbox_root: sandbox.root.clone(),
            sandbox_prefix: sandbox.prefix.clone(),
        };
        Self {
            bins: bins(),
            sandbox,
            instance,
            dir,
            children: AtomicUsize::new(0),
            child_pids,
            _watchdog: watchdog::Watchdog::arm(subject, watchdog::deadline_from_env()),
            _turn: None,
        }
    }

    /// A rig of a timing test: it waits for its turn first ([`exclusive`]).
    pub fn exclusive(tag: &str) -> Self {
        let turn = exclusive();
        Self {
            _turn: Some(turn),
            ..Self::new(tag)
        }
    }

    pub fn path(&self, name: &str) -> PathBuf {
        self.dir.join(name)
    }

    fn spawn(&self, name: &str, bin: &Path, args: &[&str], extra: &[String]) -> Supervised {
        let n = self.children.fetch_add(1, Ordering::Relaxed);
        let log = self.path(&format!("{name}-{n}.log"));
        let (out, err) = testkit::logs::log_file(&log);
        let mut cmd = Command::new(bin);
        cmd.args(args).args(extra).stdout(out).stderr(err);
        self.sandbox.apply(&mut cmd);
        eprintln!(
            "[{}] {} {} > {}",
            self.instance,
            bin.display(),
            args.join(" "),
            log.display()
        );
        let child = Supervised::spawn(name, &mut cmd).expect("spawn");
        if let (Some(pid), Ok(mut pids)) = (child.pid(), self.child_pids.lock()) {
            pids.push(pid);
        }
        child
    }

    /// `tendond` on this rig's instance; its JSON summary goes to `tendond-<tag>.json`.
    pub fn tendond(&self, tag: &str, args: &[&str]) -> Supervised {
        let summary = self.path(&format!("tendond-{tag}.json"));
        let extra = self.own_flags(["--json-summary", &summary.display().to_string()]);
        self.spawn(&format!("tendond-{tag}"), &self.bins.tendond, args, &extra)
    }

    /// `plant-sim run` on this rig's instance; its summary goes to `plant-<tag>.json`.
    pub fn plant(&self, tag: &str, args: &[&str]) -> Supervised {
        let summary = self.path(&format!("plant-{tag}.json"));
        let mut extra = self.own_flags(["--summary", &summary.display().to_string()]);
        extra.extend(["--wait-controller-s".to_owned(), "30".to_owned()]);
        let mut all = vec!["run"];
        all.extend_from_slice(args);
        self.spawn(&format!("plant-{tag}"), &self.bins.plant, &all, &extra)
    }

    /// `tendon-record` "tag" on this rig's instance, writing `out`; its JSON
    /// summary goes to `record-<tag>.json`.
    pub fn recorder(&self, tag: &str, out: &Path, args: &[&str]) -> Supervised {
        assert!(
            self.bins.recorder.is_file(),
            "{} not found: cargo build -p recorder",
            self.bins.recorder.display()
        );
        let summary = self.path(&format!("record-{tag}.json"));
        let mut extra = self.own_flags(["--json-summary", &summary.display().to_string()]);
        extra.extend(["--out".to_owned(), out.display().to_string()]);
        let n = self.children.load(Ordering::Relaxed);
        let child = self.spawn(&format!("record-{tag}"), &self.bins.recorder, args, &extra);
        // Subscribed once it says so: a plant started later is recorded
        // from its first sample.
        let log = self.path(&format!("record-{tag}-{n}.log"));
        let ready = testkit::wait::until(Duration::from_secs(30), || {
            std::fs::read_to_string(&log).is_ok_and(|t| t.contains("recording instance"))
        });
        assert!(ready, "tendon-record did not start:\n{}", self.logs());
        child
    }

    /// A recorder's JSON summary.
    pub fn recorder_summary(&self, tag: &str) -> serde_json::Value {
        testkit::json::read_json(&self.path(&format!("record-{tag}.json")), || self.logs())
    }

    /// `--instance <this rig's>` and a summary flag.
    fn own_flags(&self, summary: [&str; 2]) -> Vec<String> {
        let mut flags = vec!["--instance".to_owned(), self.instance.clone()];
        flags.extend(summary.map(str::to_owned));
        flags
    }

    /// `tendond` "c" without real-time settings (`--no-realtime --cpu -1`:
    /// the lockstep tests share the host's cores), with `more` flags.
    pub fn tendond_shared(&self, more: &[&str]) -> Supervised {
        self.tendond("c", &[&["--no-realtime", "--cpu", "-1"][..], more].concat())
    }

    /// The timing tests' pair: `tendond` "c" on core 1 and the real-time
    /// plant "p" ([`PLANT_RT`]) with `plant_args` (one string, split at
    /// white space).
    pub fn start_realtime(&self, plant_args: &str) -> (Supervised, Supervised) {
        let tendond = self.tendond("c", &["--cpu", "1"]);
        let mut args = PLANT_RT.to_vec();
        args.extend(testkit::words(plant_args));
        (tendond, self.plant("p", &args))
    }

    /// [`Rig::start_realtime`], returning once tendond answers.
    pub fn serving_realtime(&self, plant_args: &str) -> (Supervised, Supervised) {
        let pair = self.start_realtime(plant_args);
        self.assert_served();
        pair
    }

    /// The plant's summary.
    pub fn plant_summary(&self, tag: &str) -> RunSummary {
        let path = self.path(&format!("plant-{tag}.json"));
        let text = std::fs::read_to_string(&path)
            .unwrap_or_else(|e| panic!("{}: {e}\n{}", path.display(), self.logs()));
        serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
    }

    /// tendond's JSON summary.
    pub fn tendond_summary(&self, tag: &str) -> serde_json::Value {
        testkit::json::read_json(&self.path(&format!("tendond-{tag}.json")), || self.logs())
    }

    /// Every child's log, for failure messages.
    pub fn logs(&self) -> String {
        testkit::log_tails(&self.dir, 40)
    }

    /// Waits for a child to exit and checks it succeeded.
    #[track_caller]
    pub fn expect_success(&self, child: &mut Supervised, timeout: Duration) {
        child.expect_success(timeout, || self.logs());
    }

    /// The plant "p" must end by itself within 60 s, then tendond stops
    /// cleanly; returns the plant's summary.
    #[track_caller]
    pub fn plant_ends_then_stop(
        &self,
        plant: &mut Supervised,
        tendond: &mut Supervised,
    ) -> RunSummary {
        self.expect_success(plant, Duration::from_secs(60));
        self.stop_ok(tendond);
        self.plant_summary("p")
    }

    /// SIGINT, and the child must exit cleanly within 5 s.
    #[track_caller]
    pub fn stop_ok(&self, child: &mut Supervised) {
        child.stop_ok(|| self.logs());
    }

    /// Once every child is reaped: cleans the sandbox and checks that
    /// nothing of this test is left in /dev/shm or the iceoryx2 root folder.
    pub fn finish(self) {
        let before_clean = self.sandbox.shm_files();
        self.sandbox.clean();
        let shm = self.sandbox.shm_files();
        assert!(
            shm.is_empty(),
            "left in /dev/shm: {shm:?} (before cleaning: {before_clean:?})"
        );
        assert!(
            !self.sandbox.root.exists(),
            "iceoryx2 root folder {} still exists: {:?}",
            self.sandbox.root.display(),
            self.sandbox.root_files()
        );
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

impl Rig {
    /// Waits until a message on `service` of this rig's instance meets `pred`
    /// (the newest one, polled every 10 ms), or `timeout` passes.
    pub fn wait_for<T>(
        &self,
        service: &str,
        timeout: Duration,
        pred: impl Fn(&T) -> bool,
    ) -> Option<T>
    where
        T: std::fmt::Debug + Copy + iceoryx2::prelude::ZeroCopySend + 'static,
    {
        let node = protocol::create_node("test-watcher", &self.sandbox.options()).ok()?;
        let sub = protocol::open_latest_subscriber::<T>(&node, service).ok()?;
        eventually(timeout, || {
            sub.take_newest().ok().flatten().filter(|m| pred(m))
        })
    }

    /// Waits until tendond answers a decision tick: its loop runs.
    pub fn wait_until_served(&self, timeout: Duration) -> bool {
        let names = protocol::ServiceNames::new(&self.instance).expect("the rig's instance");
        self.wait_for::<protocol::ActuatorCommand>(&names.command, timeout, |_| true)
            .is_some()
    }

    /// tendond must answer a decision tick within 30 s.
    #[track_caller]
    pub fn assert_served(&self) {
        assert!(
            self.wait_until_served(Duration::from_secs(30)),
            "tendond never answered\n{}",
            self.logs()
        );
    }
}

/// Host stalls may excuse some cases of a test, never most of
/// them: a test whose cases are mostly excused has judged nothing, and fails.
/// `excused` of `total` cases may be at most `max_share` of them.
pub fn assert_excused_share(excused: usize, total: usize, max_share: f64, what: &str) {
    eprintln!("{what}: {excused} of {total} cases excused by host stalls");
    assert!(
        total > 0 && excused as f64 <= max_share * total as f64,
        "{what}: {excused} of {total} cases excused by host stalls, more than {:.0} %: nothing judged",
        max_share * 100.0
    );
}

/// The hops (after the first, which starts from rest) whose peak is above
/// `bound_n` and that no host stall explains.
pub fn hops_over(s: &RunSummary, bound_n: f64) -> Vec<(usize, f64)> {
    s.hop_peaks_n
        .iter()
        .copied()
        .enumerate()
        .skip(1)
        .filter(|(h, p)| *p > bound_n && !s.hops_with_host_stall_misses.contains(h))
        .collect()
}

/// One line of what a run measured, for the test log.
pub fn describe(s: &RunSummary) -> String {
    let ticks = format!("ticks {} (on time {})", s.decision_ticks, s.ticks_on_time);
    let misses = format!(
        "misses {} (service {}, host stall {}, plant {})",
        s.deadline_misses,
        s.deadline_misses_service,
        s.deadline_misses_host_stall,
        s.deadline_misses_plant
    );
    let stalls = format!(
        "host stalls {} (longest {:.1} ms)",
        s.host_stalls, s.longest_host_stall_ms
    );
    let peaks: Vec<f64> = s.hop_peaks_n.iter().map(|p| p.round()).collect();
    let lost = s.controller_lost_events;
    format!("{ticks}, {misses}, {stalls}, lost {lost}, peaks {peaks:?}")
}
