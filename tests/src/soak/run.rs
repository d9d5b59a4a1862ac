//! The soak itself: the two processes, the faults at their seeded times,
//! the plant runs judged as they end, the report.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use plant_sim::run::RunSummary;
use testkit::IpcSandbox;
use testkit::{Supervised, sibling_binary};

use crate::judge::{self, ACTUATOR_MAX_N, ACTUATOR_MIN_N, Verdict};
use crate::plan::{ProcessFault, Rng, sample_faults};
use crate::rss::RssTracker;

pub struct Settings {
    pub duration_s: f64,
    pub seed: u64,
    pub out: Option<PathBuf>,
    pub realtime: bool,
}

/// The soak's JSON report.
#[derive(Debug, Default, serde::Serialize)]
pub struct Report {
    pub duration_s: f64,
    pub seed: u64,
    pub faults_injected: BTreeMap<String, u64>,
    pub invariant_violations: Vec<String>,
    pub max_controller_loss_to_zero_ms: f64,
    pub median_controller_loss_to_zero_ms: f64,
    pub controller_loss_episodes: u64,
    /// Episodes over the limit that the plant's stall monitor put on a pause of the machine.
    pub loss_to_zero_excused_host_stall: u64,
    pub restarts: BTreeMap<String, u64>,
    pub rss_growth_kb: BTreeMap<String, u64>,
    pub leftover_files: Vec<String>,
    /// Plant runs that ended by themselves and were judged from their summary.
    pub plant_runs_judged: u64,
}

impl Report {
    pub fn text(&self) -> String {
        let faults: u64 = self.faults_injected.values().sum();
        let run = format!(
            "{} s, seed {}: {faults} faults {:?}, restarts {:?}, {} plant runs judged",
            self.duration_s, self.seed, self.faults_injected, self.restarts, self.plant_runs_judged
        );
        let loss = format!(
            "loss-to-zero max {:.1} ms (median {:.1}, {} episodes)",
            self.max_controller_loss_to_zero_ms,
            self.median_controller_loss_to_zero_ms,
            self.controller_loss_episodes
        );
        let violations: String = self
            .invariant_violations
            .iter()
            .map(|v| format!("\n  {v}"))
            .collect();
        format!(
            "{run}, {loss}, RSS growth {:?} kB, {} leftover files, {} invariant violations{violations}",
            self.rss_growth_kb,
            self.leftover_files.len(),
            self.invariant_violations.len()
        )
    }
}

const INSTANCE: &str = "soak";
const SAMPLE_HZ: f64 = 1000.0;
/// Resident memory is judged from this age of a process on.
const RSS_WARM_UP: Duration = Duration::from_secs(4);
/// Growth after warm-up beyond this is a violation (allocator and page noise stay below).
const RSS_GROWTH_LIMIT_KB: u64 = 1024;
/// A controller must be up this long before a plant's end to be owed an answer.
const SERVE_AGAIN_WITHIN: Duration = Duration::from_secs(3);
/// A bad configuration must be refused within this.
const CONFIG_REFUSAL: Duration = Duration::from_secs(2);

struct PlantRun {
    child: Supervised,
    name: String,
    summary: PathBuf,
    started: Instant,
    bad_samples: Vec<(String, u64)>,
}

struct Soak<'a> {
    settings: &'a Settings,
    dir: PathBuf,
    sandbox: IpcSandbox,
    plant_bin: PathBuf,
    tendond_bin: PathBuf,
    rng: Rng,
    tendond: Option<Supervised>,
    tendond_up_since: Instant,
    plant: Option<PlantRun>,
    tendond_restart_at: Option<Instant>,
    plant_restart_at: Option<Instant>,
    stopped: Vec<(Instant, &'static str)>,
    runs: u32,
    rss: RssTracker,
    loss_ms: Vec<f64>,
    report: Report,
}

/// Runs the soak; an error is a soak that could not start.
pub fn soak(s: &Settings) -> Result<Report, String> {
    // $TENDON_BIN_DIR first, as the integration tests look them up.
    let find = |name: &str| {
        std::env::var_os("TENDON_BIN_DIR")
            .map(|d| PathBuf::from(d).join(name))
            .filter(|p| p.is_file())
            .or_else(|| sibling_binary(name))
            .ok_or(format!(
                "no `{name}` in $TENDON_BIN_DIR or beside this binary: build it (cargo build -p plant-sim -p service)"
            ))
    };
    let (plant_bin, tendond_bin) = (find("plant-sim")?, find("tendond")?);
    let temporary = s.out.is_none();
    let dir = s.out.clone().unwrap_or_else(|| {
        std::env::temp_dir().join(format!("tendon-soak-{}", std::process::id()))
    });
    std::fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let mut soak = Soak {
        settings: s,
        dir: dir.clone(),
        sandbox: IpcSandbox::new("soak"),
        plant_bin,
        tendond_bin,
        rng: Rng::new(s.seed),
        tendond: None,
        tendond_up_since: Instant::now(),
        plant: None,
        tendond_restart_at: None,
        plant_restart_at: None,
        stopped: Vec::new(),
        runs: 0,
        rss: RssTracker::default(),
        loss_ms: Vec::new(),
        report: Report {
            duration_s: s.duration_s,
            seed: s.seed,
            ..Report::default()
        },
    };
    soak.write_configs()?;
    soak.run();
    soak.finish();
    if temporary {
        let _ = std::fs::remove_dir_all(&dir);
    }
    Ok(soak.report)
}

impl Soak<'_> {
    fn good_config(&self) -> PathBuf {
        self.dir.join("tendond.toml")
    }

    fn bad_config(&self) -> PathBuf {
        self.dir.join("tendond-bad.toml")
    }

    fn write_configs(&self) -> Result<(), String> {
        let good = format!(
            "[controller.limits]\nactuator_min = {ACTUATOR_MIN_N:?}\nactuator_max = {ACTUATOR_MAX_N:?}\n"
        );
        // A value of the wrong type: refused at load, exit 2.
        let bad = "[controller.limits]\nactuator_max = \"lots\"\n";
        std::fs::write(self.good_config(), good)
            .and_then(|_| std::fs::write(self.bad_config(), bad))
            .map_err(|e| format!("{}: {e}", self.dir.display()))
    }

    fn count(&mut self, fault: &str) {
        *self
            .report
            .faults_injected
            .entry(fault.to_owned())
            .or_default() += 1;
    }

    fn violation(&mut self, v: String) {
        self.report.invariant_violations.push(v);
    }

    fn log(&self, name: &str) -> Stdio {
        std::fs::File::create(self.dir.join(format!("{name}.log")))
            .map(Stdio::from)
            .unwrap_or_else(|_| Stdio::null())
    }

    fn tendond_command(&self, config: &PathBuf, name: &str) -> Command {
        let mut cmd = Command::new(&self.tendond_bin);
        cmd.arg("--config")
            .arg(config)
            .args(["--instance", INSTANCE, "--controller", "nmpc"])
            .arg("--json-summary")
            .arg(self.dir.join(format!("{name}.json")))
            .env("RUST_LOG", "info")
            .stdout(self.log(name))
            .stderr(Stdio::null());
        if !self.settings.realtime {
            cmd.args(["--no-realtime", "--cpu", "none"]);
        }
        self.sandbox.apply(&mut cmd);
        cmd
    }

    /// Starts tendond; on a restart, half the time first with a bad
    /// configuration that must be refused with exit 2.
    fn start_tendond(&mut self, restart: bool) {
        self.runs += 1;
        if restart && self.rng.below(2) == 0 {
            self.count("bad_config");
            let name = format!("tendond-{}-bad", self.runs);
            let mut cmd = self.tendond_command(&self.bad_config(), &name);
            match Supervised::spawn(&name, &mut cmd) {
                Ok(mut child) => match child.wait_timeout(CONFIG_REFUSAL) {
                    Some(st) if st.code() == Some(2) => {}
                    other => self.violation(format!(
                        "a bad configuration was not refused with exit 2 within {CONFIG_REFUSAL:?}: {other:?}"
                    )),
                },
                Err(e) => self.violation(format!("tendond did not start: {e}")),
            }
        }
        let name = format!("tendond-{}", self.runs);
        let mut cmd = self.tendond_command(&self.good_config(), &name);
        match Supervised::spawn(&name, &mut cmd) {
            Ok(child) => self.tendond = Some(child),
            Err(e) => self.violation(format!("tendond did not start: {e}")),
        }
        self.tendond_up_since = Instant::now();
        if restart {
            *self.report.restarts.entry("tendond".into()).or_default() += 1;
        }
    }

    fn start_plant(&mut self, remaining_s: f64) {
        self.runs += 1;
        let duration_s = self.rng.uniform(8.0, 16.0).min(remaining_s).max(2.0);
        let bad_samples = sample_faults(&mut self.rng, duration_s, SAMPLE_HZ, 2);
        let list: Vec<String> = bad_samples
            .iter()
            .map(|(k, q)| format!("{k}@{q}"))
            .collect();
        let name = format!("plant-{}", self.runs);
        let summary = self.dir.join(format!("{name}.json"));
        let mut cmd = Command::new(&self.plant_bin);
        cmd.args(["run", "--pacing", "realtime", "--instance", INSTANCE])
            .args(["--duration-s", &format!("{duration_s:.3}")])
            .args(["--sample-hz", &format!("{SAMPLE_HZ}")])
            .args(["--wait-controller-s", "5", "--inject", &list.join(",")])
            .arg("--summary")
            .arg(&summary)
            .stdout(Stdio::null())
            .stderr(self.log(&name));
        self.sandbox.apply(&mut cmd);
        match Supervised::spawn(&name, &mut cmd) {
            Ok(child) => {
                self.plant = Some(PlantRun {
                    child,
                    name,
                    summary,
                    started: Instant::now(),
                    bad_samples,
                })
            }
            Err(e) => self.violation(format!("plant-sim did not start: {e}")),
        }
    }
}

mod steps;
