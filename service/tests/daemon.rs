//! tendond as a process against a plant played by the test: it answers
//! decision ticks, rejects bad samples without ever publishing a bad force,
//! notices a lost plant and takes a new one, and stops cleanly on SIGTERM.
//! Every test has its own iceoryx2 root and prefix.

mod common;

use std::path::PathBuf;
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

use protocol::{
    ActuatorCommand, IpcOptions, LatestPublisher, LatestSubscriber, PROTOCOL_VERSION, SensorSample,
    ServiceNames, ServiceStatus, command_flags, create_node, open_latest_publisher,
    open_latest_subscriber,
};
use rt::clock::monotonic_ns;
use testkit::{IpcSandbox, assert_success, words};

const TENDOND: &str = env!("CARGO_BIN_EXE_tendond");

/// Generous limits: the machine is shared and the build may be unoptimised.
const CONFIG: &str =
    "[service]\nmax_sample_age_ms = 2000.0\nstatus_period_ms = 100.0\nsensor_deadline_ms = 150.0\n";

struct Daemon {
    child: Option<Child>,
    dir: PathBuf,
    sandbox: IpcSandbox,
    opts: IpcOptions,
}

impl Daemon {
    fn start(tag: &str, controller: &str, config: &str) -> Self {
        Self::start_on(tag, controller, config, -1)
    }

    /// `cpu`: the control thread's core, −1 for none.
    fn start_on(tag: &str, controller: &str, config: &str, cpu: i32) -> Self {
        let sandbox = IpcSandbox::new(&format!("td{tag}"));
        let opts = sandbox.options();
        let dir =
            std::env::temp_dir().join(format!("tendond-test-files-{tag}-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join("tendond.toml"), config).unwrap();
        let child = Command::new(TENDOND)
            .args(["--config", dir.join("tendond.toml").to_str().unwrap()])
            .args([
                "--instance",
                tag,
                "--controller",
                controller,
                "--cpu",
                &cpu.to_string(),
                "--no-realtime",
            ])
            .args(sandbox.flags())
            .args(["--json-summary", dir.join("summary.json").to_str().unwrap()])
            .args(["--hgrm-dir", dir.join("hgrm").to_str().unwrap()])
            .args(["--record", dir.join("record.csv").to_str().unwrap()])
            .env("RUST_LOG", "warn")
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .expect("tendond starts");
        Self {
            child: Some(child),
            dir,
            sandbox,
            opts,
        }
    }

    fn terminate(&mut self) -> ExitStatus {
        let mut child = self.child.take().unwrap();
        unsafe { libc::kill(child.id() as i32, libc::SIGTERM) };
        let deadline = Instant::now() + Duration::from_secs(20);
        loop {
            if let Some(status) = child.try_wait().unwrap() {
                return status;
            }
            if Instant::now() > deadline {
                let _ = child.kill();
                let _ = child.wait();
                panic!("tendond did not stop on SIGTERM");
            }
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    fn summary(&self) -> serde_json::Value {
        let text = std::fs::read_to_string(self.dir.join("summary.json")).unwrap();
        serde_json::from_str(&text).unwrap()
    }
}

impl Drop for Daemon {
    fn drop(&mut self) {
        if let Some(mut c) = self.child.take() {
            let _ = c.kill();
            let _ = c.wait();
        }
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

/// The plant side, played by the test.
struct Plant {
    sensor: LatestPublisher<SensorSample>,
    command: LatestSubscriber<ActuatorCommand>,
    session: u64,
    sequence: u64,
    tick: u64,
    _node: iceoryx2::prelude::Node<iceoryx2::prelude::ipc::Service>,
}

impl Plant {
    fn new(opts: &IpcOptions, instance: &str) -> Self {
        let names = ServiceNames::new(instance).unwrap();
        let node = create_node("test-plant", opts).unwrap();
        Self {
            sensor: open_latest_publisher(&node, &names.sensor).unwrap(),
            command: open_latest_subscriber(&node, &names.command).unwrap(),
            session: monotonic_ns(),
            sequence: 0,
            tick: 0,
            _node: node,
        }
    }

    /// The next sample; a decision sample starts the next tick.
    fn sample(&mut self, decision: bool) -> SensorSample {
        self.sequence += 1;
        if decision {
            self.tick += 1;
        }
        let now = monotonic_ns();
        SensorSample {
            version: PROTOCOL_VERSION,
            is_decision_tick: decision as u8,
            sequence: self.sequence,
            plant_session: self.session,
            tick: self.tick,
            tick_mono_ns: now,
            publish_mono_ns: now,
            plant_time_s: self.sequence as f64 * 1e-3,
            tendon_force_n: 1100.0,
            mtu_length_m: 0.366,
            mtu_velocity_mps: 0.0,
            activation: 0.05,
            excitation: 0.0,
            applied_actuator_force_n: 0.0,
            ..SensorSample::default()
        }
    }

    /// Publishes `s` and waits for the command that answers it.
    fn ask(&self, s: SensorSample, timeout: Duration) -> Option<ActuatorCommand> {
        self.sensor.publish(s).unwrap();
        let end = Instant::now() + timeout;
        while Instant::now() < end {
            let left = end.saturating_duration_since(Instant::now());
            match self.command.wait_newest(left).unwrap() {
                Some(c)
                    if c.answers_sequence == s.sequence && c.plant_session == s.plant_session =>
                {
                    return Some(c);
                }
                _ => {}
            }
        }
        None
    }

    /// Keeps asking until the daemon answers (it may still be starting).
    fn until_connected(&mut self) -> ActuatorCommand {
        let end = Instant::now() + Duration::from_secs(60);
        while Instant::now() < end {
            let s = self.sample(true);
            if let Some(c) = self.ask(s, Duration::from_millis(200)) {
                return c;
            }
        }
        panic!("tendond never answered");
    }
}

/// The first status of tendond that satisfies `ok`, waiting at most 10 s.
fn wait_status(
    sub: &LatestSubscriber<ServiceStatus>,
    ok: impl Fn(&ServiceStatus) -> bool,
) -> ServiceStatus {
    let end = Instant::now() + Duration::from_secs(10);
    let mut last = None;
    while Instant::now() < end {
        let left = end.saturating_duration_since(Instant::now());
        if let Some(s) = sub.wait_newest(left).unwrap() {
            if ok(&s) {
                return s;
            }
            last = Some(s);
        }
    }
    panic!("no status of tendond met the condition in 10 s; the last: {last:?}");
}

fn assert_safe(c: &ActuatorCommand) {
    assert!(c.actuator_force_n.is_finite(), "{c:?}");
    assert!((0.0..=1500.0).contains(&c.actuator_force_n), "{c:?}");
    assert_eq!(c.version, PROTOCOL_VERSION);
}

#[test]
fn answers_ticks_rejects_bad_samples_and_stops_on_sigterm() {
    let mut d = Daemon::start("main", "pd", CONFIG);
    let mut plant = Plant::new(&d.opts, "main");
    assert_safe(&plant.until_connected());

    // Ordinary ticks, with non-decision samples between them.
    for _ in 0..20 {
        for _ in 0..3 {
            let s = plant.sample(false);
            plant.sensor.publish(s).unwrap();
        }
        let s = plant.sample(true);
        let c = plant.ask(s, Duration::from_secs(5)).expect("an answer");
        assert_safe(&c);
        assert!(!c.has_flag(command_flags::SAMPLE_REJECTED));
    }

    // NaN, infinity, out of range: rejected, answered with a safe force.
    let mut bad = Vec::new();
    let mut s = plant.sample(true);
    s.tendon_force_n = f64::NAN;
    bad.push(s);
    let mut s = plant.sample(true);
    s.mtu_velocity_mps = f64::INFINITY;
    bad.push(s);
    let mut s = plant.sample(true);
    s.activation = 7.0;
    bad.push(s);
    for s in bad {
        let c = plant
            .ask(s, Duration::from_secs(5))
            .expect("an answer to a bad sample");
        assert_safe(&c);
        assert!(c.has_flag(command_flags::SAMPLE_REJECTED), "{c:?}");
    }
    // A tick whose decision sample was overwritten unseen is answered from
    // a later sample of that tick.
    plant.tick += 1;
    let s = plant.sample(false);
    let c = plant
        .ask(s, Duration::from_secs(5))
        .expect("a catch-up answer");
    assert!(c.has_flag(command_flags::CATCH_UP), "{c:?}");
    assert_eq!(c.tick, plant.tick);
    // Sequence going back.
    let mut s = plant.sample(true);
    s.sequence -= 10;
    let c = plant.ask(s, Duration::from_secs(5)).expect("an answer");
    assert!(c.has_flag(command_flags::SAMPLE_REJECTED), "{c:?}");
    // And it recovers.
    let s = plant.sample(true);
    let c = plant.ask(s, Duration::from_secs(5)).expect("an answer");
    assert!(!c.has_flag(command_flags::SAMPLE_REJECTED), "{c:?}");

    // Samples between ticks; the final command must answer the newest, since
    // the plant takes only commands newer than the last one it took. They get
    // no command, so the status's sample count says when tendond has taken
    // each; the first status published after the last answer is the baseline.
    let names = ServiceNames::new("main").unwrap();
    let node = create_node("test-status", &d.opts).unwrap();
    let status = open_latest_subscriber::<ServiceStatus>(&node, &names.status).unwrap();
    let answered_ns = monotonic_ns();
    let baseline = wait_status(&status, |s| s.publish_mono_ns > answered_ns).samples_received;
    for k in 1..=2 {
        let s = plant.sample(false);
        plant.sensor.publish(s).unwrap();
        wait_status(&status, |s| s.samples_received >= baseline + k);
    }
    let status = d.terminate();
    assert!(status.success(), "{status:?}");
    // The last word is zero assistance.
    let last = plant
        .command
        .take_newest()
        .unwrap()
        .expect("a final command");
    assert!(last.has_flag(command_flags::SHUTDOWN));
    assert_eq!(last.answers_sequence, plant.sequence, "{last:?}");
    assert_eq!(last.actuator_force_n, 0.0);

    let summary = d.summary();
    assert!(
        summary["counters"]["rejected_samples"].as_u64().unwrap() >= 4,
        "{summary}"
    );
    assert!(
        summary["counters"]["cycles"].as_u64().unwrap() >= 26,
        "{summary}"
    );
    assert!(
        summary["stages"]["wakeup"]["count"].as_u64().unwrap() >= 26,
        "{summary}"
    );
    let hgrm = std::fs::read_to_string(d.dir.join("hgrm/tendond-update.hgrm")).unwrap();
    assert!(hgrm.contains("Percentile"));
    let record = std::fs::read_to_string(d.dir.join("record.csv")).unwrap();
    assert!(record.lines().count() >= 27);
    assert!(record.contains(",not-finite,"));
}

#[test]
fn a_lost_plant_is_reported_and_a_new_one_taken_over() {
    let mut d = Daemon::start("lost", "nmpc", CONFIG);
    let names = ServiceNames::new("lost").unwrap();
    {
        let mut plant = Plant::new(&d.opts, "lost");
        plant.until_connected();
        for _ in 0..5 {
            let s = plant.sample(true);
            plant.ask(s, Duration::from_secs(5)).expect("an answer");
        }
    } // the plant goes away

    let node = create_node("test-status", &d.opts).unwrap();
    let status = open_latest_subscriber::<ServiceStatus>(&node, &names.status).unwrap();
    let end = Instant::now() + Duration::from_secs(20);
    let mut lost = false;
    while !lost && Instant::now() < end {
        if let Some(s) = status.wait_newest(Duration::from_millis(500)).unwrap() {
            lost = s.plant_state == protocol::PlantLink::Lost as u8 && s.plant_lost_events >= 1;
        }
    }
    assert!(lost, "the status never said plant lost");

    // A new plant starts again at sequence 1 and plant time 0.
    let mut plant = Plant::new(&d.opts, "lost");
    let c = plant.until_connected();
    assert_safe(&c);
    assert!(!c.has_flag(command_flags::SAMPLE_REJECTED), "{c:?}");
    drop(plant);
    drop((status, node));
    assert!(d.terminate().success());
    let summary = d.summary();
    assert!(
        summary["counters"]["plant_sessions"].as_u64().unwrap() >= 2,
        "{summary}"
    );
}

#[test]
fn the_status_subcommand_reads_a_running_daemon() {
    let mut d = Daemon::start("stat", "none", CONFIG);
    let mut plant = Plant::new(&d.opts, "stat");
    plant.until_connected();
    let status = |more: &str| {
        let args = [
            &words("status --instance stat --timeout-s 5")[..],
            &words(more),
        ]
        .concat();
        let mut cmd = Command::new(TENDOND);
        cmd.args(args).args(d.sandbox.flags()).output().unwrap()
    };
    let text = assert_success(&status(""));
    assert!(text.contains("controller none"), "{text}");
    assert!(text.contains("plant connected"), "{text}");
    assert!(text.contains("telemetry dropped  0\n"), "{text}");
    let out = status("--json");
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["telemetry_dropped"].as_u64(), Some(0), "{v}");
    drop(plant);
    assert!(d.terminate().success());
}

/// The CPUs of a `Cpus_allowed_list` line ("0", "0-1", "0,2-3").
fn cpu_list(text: &str) -> Vec<usize> {
    let mut cpus = Vec::new();
    for part in text.trim().split(',').filter(|p| !p.is_empty()) {
        let (from, to) = part.split_once('-').unwrap_or((part, part));
        cpus.extend(from.parse::<usize>().unwrap()..=to.parse::<usize>().unwrap());
    }
    cpus
}

/// Each thread of `pid`: its name and the CPUs it may run on.
fn thread_cpus(pid: u32) -> Vec<(String, Vec<usize>)> {
    let mut threads = Vec::new();
    for task in std::fs::read_dir(format!("/proc/{pid}/task")).unwrap() {
        let dir = task.unwrap().path();
        let name = std::fs::read_to_string(dir.join("comm")).unwrap_or_default();
        let status = std::fs::read_to_string(dir.join("status")).unwrap_or_default();
        if let Some(line) = status
            .lines()
            .find_map(|l| l.strip_prefix("Cpus_allowed_list:"))
        {
            threads.push((name.trim().to_owned(), cpu_list(line)));
        }
    }
    threads
}

#[test]
fn only_the_control_thread_runs_on_the_control_core() {
    let cpus = rt::os::allowed_cpus();
    let Some(&core) = cpus.last().filter(|_| cpus.len() >= 2) else {
        eprintln!("SKIPPED: needs two CPUs, this process has {cpus:?}");
        return;
    };
    let mut d = Daemon::start_on("core", "pd", CONFIG, core as i32);
    let mut plant = Plant::new(&d.opts, "core");
    plant.until_connected();
    let pid = d.child.as_ref().unwrap().id();
    // A Rust thread names itself once it runs: until then /proc shows it
    // under the process's name, so wait for the telemetry thread's own.
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(10);
    let mut threads = thread_cpus(pid);
    while !threads.iter().any(|(n, _)| n == "tendond-telemet")
        && std::time::Instant::now() < deadline
    {
        std::thread::sleep(std::time::Duration::from_millis(20));
        threads = thread_cpus(pid);
    }
    let control: Vec<_> = threads.iter().filter(|(n, _)| n == "tendond-rt").collect();
    assert_eq!(control.len(), 1, "{threads:?}");
    assert_eq!(control[0].1, vec![core], "{threads:?}");
    assert!(
        threads.iter().any(|(n, _)| n == "tendond-telemet"),
        "the telemetry thread runs: {threads:?}"
    );
    for (name, allowed) in threads.iter().filter(|(n, _)| n != "tendond-rt") {
        assert!(
            !allowed.contains(&core) && !allowed.is_empty(),
            "thread {name} may run on the control core {core}: {threads:?}"
        );
    }
    drop(plant);
    assert!(d.terminate().success());
}

#[test]
fn status_without_a_daemon_fails_within_the_timeout() {
    let sandbox = IpcSandbox::new("tdnone");
    let start = Instant::now();
    let out = Command::new(TENDOND)
        .args(["status", "--instance", "nobody", "--timeout-s", "0.5"])
        .args(sandbox.flags())
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(start.elapsed() < Duration::from_secs(10));
    assert!(String::from_utf8_lossy(&out.stderr).contains("is tendond running?"));
}

#[test]
fn a_bad_configuration_exits_2_naming_file_key_and_line_and_starts_nothing() {
    let sandbox = IpcSandbox::new("tdbadcfg");
    let dir =
        std::env::temp_dir().join(format!("tendond-test-files-badcfg-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("bad.toml");
    std::fs::write(
        &file,
        "[service]\ninstance = \"x\"\n\n[controller.limits]\nactuator_maxx = 3.0\n",
    )
    .unwrap();
    let out = Command::new(TENDOND)
        .args(["--config", file.to_str().unwrap()])
        .args(sandbox.flags())
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains(&format!("{}:5:", file.display())), "{err}");
    assert!(err.contains("controller.limits.actuator_maxx"), "{err}");
    assert!(!sandbox.root.exists());
    let _ = std::fs::remove_dir_all(&dir);
}

/// Reads the recorded cycles as (header index, rows).
fn read_record(
    path: &std::path::Path,
) -> (std::collections::HashMap<String, usize>, Vec<Vec<String>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header = lines
        .next()
        .unwrap()
        .split(',')
        .enumerate()
        .map(|(i, h)| (h.to_owned(), i))
        .collect();
    let rows = lines
        .map(|l| l.split(',').map(str::to_owned).collect())
        .collect();
    (header, rows)
}

#[test]
fn a_recorded_run_replays_bit_for_bit_through_control() {
    use control::{ControllerKind, Measurement};
    use model::{HalfSine, Model, Params};

    let mut d = Daemon::start("replay", "nmpc", CONFIG);
    let mut plant = Plant::new(&d.opts, "replay");
    plant.until_connected();

    // A closed loop, one tick at a time: hopping at A = 1, T = 0.4 s triggers the NMPC.
    let model = Model::new(&Params::default());
    let u = HalfSine::new(1.0, 0.4);
    let mut state = model.static_equilibrium();
    let mut force_n = 0.0;
    let session = plant.session + 1;
    plant.session = session;
    plant.sequence = 0;
    plant.tick = 0;
    let mut t_s = 0.0;
    let mut triggered = 0;
    for k in 0..120 {
        let mut s = plant.sample(true);
        let out = model.outputs(&state);
        s.plant_time_s = t_s;
        s.tendon_force_n = out.tendon_force_n;
        s.mtu_length_m = state.mtu_length_m;
        s.mtu_velocity_mps = state.mtu_velocity_mps;
        s.activation = state.activation;
        s.excitation = u.at(t_s);
        s.applied_actuator_force_n = force_n;
        if k == 60 {
            s.activation = f64::NAN; // one rejected cycle in the record
        }
        let c = plant.ask(s, Duration::from_secs(10)).expect("an answer");
        assert_safe(&c);
        triggered += c.has_flag(command_flags::TRIGGERED) as u32;
        force_n = c.actuator_force_n;
        for _ in 0..40 {
            state = model.rk4_step(&state, u.at(t_s), force_n, 0.25e-3);
            t_s += 0.25e-3;
        }
    }
    drop(plant);
    assert!(d.terminate().success());
    assert!(triggered > 0, "the run never triggered the NMPC");

    let (h, rows) = read_record(&d.dir.join("record.csv"));
    let col = |r: &Vec<String>, name: &str| r[h[name]].clone();
    let f = |r: &Vec<String>, name: &str| col(r, name).parse::<f64>().unwrap();
    let mut ctrl = common::default_controller(ControllerKind::Nmpc);
    let mut replayed = 0;
    for r in &rows {
        if col(r, "reset_before") == "1" {
            ctrl.reset();
        }
        ctrl.set_expected_excitation(HalfSine::new(
            f(r, "expected_amplitude"),
            f(r, "expected_period_s"),
        ));
        let observation = if col(r, "rejected").is_empty() {
            Measurement {
                time_s: f(r, "plant_time_s") - f(r, "expected_start_s"),
                tendon_force_n: f(r, "tendon_force_n"),
                mtu_length_m: f(r, "mtu_length_m"),
                mtu_velocity_mps: f(r, "mtu_velocity_mps"),
                activation: f(r, "activation"),
                excitation: f(r, "excitation"),
                applied_actuator_force_n: f(r, "applied_actuator_force_n"),
            }
        } else {
            Measurement::REJECTED
        };
        let cmd = ctrl.update(&observation);
        assert_eq!(
            cmd.actuator_force_n.to_bits(),
            f(r, "controller_force_n").to_bits(),
            "cycle {} (sequence {})",
            replayed,
            col(r, "sequence")
        );
        assert_eq!(
            service::wire_mode::status_byte(cmd.mode),
            col(r, "mode").parse::<u8>().unwrap()
        );
        replayed += 1;
    }
    assert!(replayed >= 120, "{replayed}");
    assert!(rows.iter().any(|r| col(r, "rejected") == "not-finite"));
}
