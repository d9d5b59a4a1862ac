//! `tendon-replay` as a lab uses it: a recorded unassisted session (made by
//! `plant-sim simulate --controller none --trace`) replayed through a real
//! tendond, and malformed recordings refused. Needs `tendond` and
//! `plant-sim` built (`cargo build -p plant-sim -p service`), found in
//! `$TENDON_BIN_DIR` or next to `tendon-replay`.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use testkit::{IpcSandbox, assert_refused, assert_success, words};

const REPLAY: &str = env!("CARGO_BIN_EXE_tendon-replay");
const THRESHOLD_N: f64 = 3000.0;
/// The deployed actuator limits (the reference parameter set).
const ACTUATOR_MAX_N: f64 = 1500.0;

fn bin_dirs() -> Vec<PathBuf> {
    let mut dirs: Vec<PathBuf> = std::env::var_os("TENDON_BIN_DIR")
        .map(PathBuf::from)
        .into_iter()
        .collect();
    dirs.extend(Path::new(REPLAY).parent().map(Path::to_path_buf));
    dirs
}

fn plant_sim() -> PathBuf {
    bin_dirs()
        .into_iter()
        .map(|d| d.join("plant-sim"))
        .find(|p| p.is_file())
        .unwrap_or_else(|| {
            panic!(
                "plant-sim not found in {:?}: cargo build -p plant-sim -p service",
                bin_dirs()
            )
        })
}

/// A folder and an iceoryx2 sandbox of this test's own.
struct Scratch {
    folder: testkit::Scratch,
    sandbox: IpcSandbox,
}

impl Scratch {
    fn new(tag: &str) -> Self {
        Self {
            folder: testkit::Scratch::new("tendon-replay", tag),
            sandbox: IpcSandbox::new(&format!("rp{tag}")),
        }
    }

    fn dir(&self) -> &Path {
        self.folder.dir()
    }

    /// `bin` with `args`, in the sandbox.
    fn command(&self, bin: impl AsRef<std::ffi::OsStr>, args: &[&str]) -> Command {
        let mut cmd = Command::new(bin);
        cmd.args(args);
        self.sandbox.apply(&mut cmd);
        cmd
    }

    fn replay(&self, args: &[&str]) -> Output {
        self.command(REPLAY, args)
            .output()
            .expect("run tendon-replay")
    }
}

/// A CSV file as one map of column to value per line.
fn read_csv(path: &Path) -> Vec<HashMap<String, String>> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header: Vec<String> = lines
        .next()
        .unwrap()
        .split(',')
        .map(str::to_owned)
        .collect();
    lines
        .map(|l| {
            let fields: Vec<&str> = l.split(',').collect();
            assert_eq!(fields.len(), header.len(), "{l}");
            header
                .iter()
                .cloned()
                .zip(fields.into_iter().map(str::to_owned))
                .collect()
        })
        .collect()
}

fn num(row: &HashMap<String, String>, key: &str) -> f64 {
    row[key]
        .parse()
        .unwrap_or_else(|_| panic!("{key}: {:?}", row[key]))
}

/// Times of the recorded peaks above the threshold (maxima within ±0.1 s).
fn peaks_above_threshold(trace: &[HashMap<String, String>]) -> Vec<f64> {
    let t: Vec<f64> = trace.iter().map(|r| num(r, "t_s")).collect();
    let f: Vec<f64> = trace.iter().map(|r| num(r, "tendon_force_n")).collect();
    (0..t.len())
        .filter(|&i| f[i] > THRESHOLD_N)
        .filter(|&i| {
            (0..t.len())
                .all(|j| (t[j] - t[i]).abs() > 0.1 || f[j] < f[i] || (f[j] == f[i] && j >= i))
        })
        .map(|i| t[i])
        .collect()
}

#[test]
fn a_recorded_unassisted_session_is_answered_with_assistance_before_each_peak() {
    let s = Scratch::new("session");
    let trace = s.dir().join("unassisted.csv");
    let simulate = words("simulate --amplitude 1 --period 0.4 --controller none --hops 10 --trace");
    let trace_arg = trace.to_str().unwrap();
    assert_success(&testkit::run(
        plant_sim(),
        &[&simulate[..], &[trace_arg]].concat(),
    ));
    let out = s.dir().join("commands.csv");
    assert_success(&s.replay(&["--trace", trace_arg, "--out", out.to_str().unwrap()]));

    let recorded = read_csv(&trace);
    let end_s = num(recorded.last().unwrap(), "t_s");
    let peaks = peaks_above_threshold(&recorded);
    assert!(
        peaks.len() >= 8,
        "the session must have peaks above 3000 N: {peaks:?}"
    );
    let ticks = read_csv(&out);
    assert_eq!(ticks.len(), 400, "one line per decision tick of 4 s");
    let answered: Vec<_> = ticks.iter().filter(|r| r["answered"] == "1").collect();
    assert!(
        answered.len() * 100 >= ticks.len() * 99,
        "{} of {} ticks answered",
        answered.len(),
        ticks.len()
    );
    for r in &answered {
        let f = num(r, "actuator_force_n");
        assert!(
            f.is_finite() && (0.0..=ACTUATOR_MAX_N).contains(&f),
            "{r:?}"
        );
        assert!(num(r, "predicted_peak_n").is_finite());
    }
    let assisting: Vec<f64> = answered
        .iter()
        .filter(|r| num(r, "actuator_force_n") > 0.0)
        .map(|r| num(r, "t_s"))
        .collect();
    for p in &peaks {
        assert!(
            assisting.iter().any(|t| (p - 0.150..=*p).contains(t)),
            "no assistance in the 150 ms before the peak at {p} s: {assisting:?}"
        );
    }
    // Far from every peak (more than 200 ms before or 50 ms after it, and
    // not in the rise to a peak past the end of the recording): no assistance.
    for t in &assisting {
        let near = peaks.iter().any(|p| (p - 0.2..=p + 0.05).contains(t)) || *t > end_s - 0.2;
        assert!(near, "assistance at {t} s, far from the peaks {peaks:?}");
    }
}

#[test]
fn malformed_recordings_are_refused_with_exit_2_and_their_line() {
    let s = Scratch::new("bad");
    let header =
        "t_s,excitation,activation,tendon_force_n,mtu_length_m,mtu_velocity_mps,actuator_force_n";
    let good = "0.001,0.1,0.1,1500,0.36,0.0,0";
    let cases = [
        ("empty", String::new(), "line 1"),
        (
            "columns",
            "t_s,emg,force\n0,0.1,1500\n".to_owned(),
            "line 1: no column",
        ),
        (
            "number",
            format!("{header}\n{good}\n0.002,0.1,0.1,lots,0.36,0.0,0\n"),
            "line 3: column `tendon_force_n`",
        ),
        (
            "back",
            format!("{header}\n{good}\n0.0005,0.1,0.1,1500,0.36,0.0,0\n"),
            "line 3: time",
        ),
        (
            "span",
            format!("{header}\n{good}\n1e300,0.1,0.1,1500,0.36,0.0,0\n"),
            "line 3: column `t_s`: time 1e300 s is 1e300 s after the first row's 0.001 s; \
             a recording spans at most 14400 s (4 h)",
        ),
        (
            "fields",
            format!("{header}\n{good}\n0.002,0.1\n"),
            "line 3: 2 fields",
        ),
        (
            "mcap",
            "not an MCAP file".to_owned(),
            "not a readable MCAP file",
        ),
        (
            "sto",
            "version=1\nendheader\ntime\tF\n0\t1500\n0.001\tz\n".to_owned(),
            "sto.sto: line 5: column `F`: `z` is not a finite number",
        ),
        (
            "mot",
            "version=1\nendheader\ntime\tF\n0\t1500\n".to_owned(),
            "no column `measured_excitation` or `excitation` in",
        ),
        (
            "c3d",
            "not a C3D file, far too short to be one".to_owned(),
            "c3d.c3d: not a readable C3D file: no header and parameter block",
        ),
    ];
    for (name, text, want) in cases {
        let extension = match name {
            "mcap" | "sto" | "mot" | "c3d" => name,
            _ => "csv",
        };
        let path = s.dir().join(format!("{name}.{extension}"));
        std::fs::write(&path, text).unwrap();
        let out = s.dir().join(format!("{name}-out.csv"));
        let run = s.replay(&[
            "--trace",
            path.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]);
        assert_refused(&run, name, want);
        assert!(
            !out.exists(),
            "{name}: nothing is written for a bad recording"
        );
    }
    let path = s.dir().join("columns.csv");
    let out = s.dir().join("columns-out.csv");
    std::fs::write(&path, format!("{header}\n{good}\n")).unwrap();
    for (column, want) in [
        ("force", "expected FIELD=NAME"),
        (
            "tendon_force=F",
            "`tendon_force` is not a field; the fields are t_s,",
        ),
    ] {
        let run = s.replay(&[
            "--trace",
            path.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--column",
            column,
        ]);
        assert_refused(&run, column, want);
    }
    for (options, want) in [
        (
            &["--emg-column", "EMG"][..],
            "--emg-column needs --mvc-mv V",
        ),
        (&["--mvc-mv", "0.5"][..], "--mvc-mv needs --emg-column NAME"),
        (
            &["--emg-column", "EMG", "--mvc-mv", "-1"][..],
            "--mvc-mv -1: must be finite and > 0",
        ),
        (
            &["--emg-column", "emg", "--mvc-mv", "0.5"][..],
            "--emg-column: no EMG channel `emg`",
        ),
    ] {
        let run = s.replay(
            &[
                &[
                    "--trace",
                    path.to_str().unwrap(),
                    "--out",
                    out.to_str().unwrap(),
                ][..],
                options,
            ]
            .concat(),
        );
        assert_refused(&run, want, want);
    }
}

fn tendond() -> PathBuf {
    bin_dirs()
        .into_iter()
        .map(|d| d.join("tendond"))
        .find(|p| p.is_file())
        .unwrap_or_else(|| panic!("tendond not found in {:?}", bin_dirs()))
}

/// An unassisted recording of `hops` hops (the 4 kHz trace of `simulate`).
fn record_unassisted(s: &Scratch, hops: &str) -> PathBuf {
    let trace = s.dir().join("unassisted.csv");
    let person = words(
        "simulate --amplitude 0.95 --period 0.45 --controller none --seed 3 \
         --amplitude-cv 0.1 --period-cv 0.05 --emg-noise 0.05",
    );
    let trace_arg = trace.to_str().unwrap();
    let args = [&person[..], &["--hops", hops, "--trace", trace_arg]].concat();
    assert_success(&testkit::run(plant_sim(), &args));
    trace
}

/// SIGSTOP then SIGCONT, `times` times, `stopped_ms` each, every 400 ms.
fn stall_repeatedly(pid: u32, times: u32, stopped_ms: u64) -> std::thread::JoinHandle<()> {
    let pid = i32::try_from(pid).unwrap();
    std::thread::spawn(move || {
        for _ in 0..times {
            std::thread::sleep(std::time::Duration::from_millis(400));
            // SAFETY: signalling a child of this test that has not been reaped.
            #[allow(unsafe_code)]
            unsafe {
                libc::kill(pid, libc::SIGSTOP);
            }
            std::thread::sleep(std::time::Duration::from_millis(stopped_ms));
            #[allow(unsafe_code)]
            unsafe {
                libc::kill(pid, libc::SIGCONT);
            }
        }
    })
}

/// One lockstep replay of `trace` against a tendond of its own on
/// `instance` (predicted excitation, estimated mass: the defaults), with
/// host-stall-like pauses of the replay (`stall_replay`) or of tendond
/// (`stall_tendond`); returns the commands file's text.
fn replay_predicted(
    s: &Scratch,
    trace: &Path,
    instance: &str,
    stall_replay: bool,
    stall_tendond: bool,
) -> String {
    let out = s.dir().join(format!("{instance}.csv"));
    let mut daemon = s
        .command(
            tendond(),
            &["--instance", instance, "--no-realtime", "--cpu", "-1"],
        )
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .expect("start tendond");
    let replay = s
        .command(REPLAY, &["--trace", trace.to_str().unwrap()])
        .args(["--out", out.to_str().unwrap(), "--instance", instance])
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("start tendon-replay");
    // Pauses past tendond's 100 ms sensor deadline and a sample's 5 ms age.
    let stalls = [
        stall_replay.then(|| stall_repeatedly(replay.id(), 4, 250)),
        stall_tendond.then(|| stall_repeatedly(daemon.id(), 4, 250)),
    ];
    let done = replay.wait_with_output().expect("tendon-replay ends");
    for s in stalls.into_iter().flatten() {
        s.join().unwrap();
    }
    // SAFETY: our own, unreaped child.
    #[allow(unsafe_code)]
    unsafe {
        libc::kill(i32::try_from(daemon.id()).unwrap(), libc::SIGCONT);
        libc::kill(i32::try_from(daemon.id()).unwrap(), libc::SIGTERM);
    }
    let _ = daemon.wait();
    assert_success(&done);
    std::fs::read_to_string(&out).unwrap()
}

#[test]
fn a_lockstep_replay_in_predicted_mode_gives_the_same_commands_every_time() {
    let s = Scratch::new("determinism");
    let trace = record_unassisted(&s, "6");
    let first = replay_predicted(&s, &trace, "det1", false, false);
    let lines = first.lines().count();
    assert!(lines > 200, "{lines} lines");
    let assisted = first
        .lines()
        .skip(1)
        .filter(|l| {
            l.split(',')
                .nth(5)
                .is_some_and(|f| f.parse::<f64>().is_ok_and(|f| f > 0.0))
        })
        .count();
    assert!(assisted > 10, "predicted mode assisted at {assisted} ticks");
    let again = replay_predicted(&s, &trace, "det2", false, false);
    assert_eq!(first, again, "two replays of one recording differ");
    // Host stalls of either process change nothing a lockstep replay decides.
    let replay_stalled = replay_predicted(&s, &trace, "det3", true, false);
    assert_eq!(
        first, replay_stalled,
        "a stalled replay changed the commands"
    );
    let tendond_stalled = replay_predicted(&s, &trace, "det4", false, true);
    assert_eq!(
        first, tendond_stalled,
        "a stalled tendond changed the commands"
    );
}

/// The commands of an MCAP session's command channel, in order.
fn recorded_commands(session: &Path) -> Vec<f64> {
    let bytes = std::fs::read(session).unwrap();
    recording::session::read_channel(&bytes, recording::session::Channel::Command, 1 << 20)
        .unwrap()
        .iter()
        .map(|(_, c)| c["actuator_force_n"].as_f64().unwrap())
        .collect()
}

#[test]
fn an_offline_run_written_as_mcap_replays_to_the_commands_it_recorded() {
    let s = Scratch::new("mcap");
    let session = s.dir().join("assisted.mcap");
    // A 1 and T 0.4 s are what tendond expects of a person before it has
    // seen one (its configured half sine), as the simulation's controller
    // is told of its condition: from then on both learn from the same
    // measurements.
    let person = words(
        "simulate --amplitude 1 --period 0.4 --controller nmpc --seed 3 \
         --amplitude-cv 0.1 --period-cv 0.05 --emg-noise 0.05 --hops 6",
    );
    let args = [&person[..], &["--trace", session.to_str().unwrap()]].concat();
    assert_success(&testkit::run(plant_sim(), &args));
    let recorded = recorded_commands(&session);
    assert!(recorded.iter().any(|&f| f > 10.0), "an assisted run");

    let replayed = replay_predicted(&s, &session, "mcap1", false, false);
    let forces: Vec<f64> = replayed
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(5).unwrap().parse().unwrap())
        .collect();
    // tendond in a replay is the simulation's controller: the same
    // measurements give the same commands, bit for bit.
    assert_eq!(forces.len(), recorded.len());
    for (tick, (r, f)) in recorded.iter().zip(&forces).enumerate() {
        assert_eq!(
            r.to_bits(),
            f.to_bits(),
            "tick {tick}: recorded {r}, replayed {f}"
        );
    }
}
