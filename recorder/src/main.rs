//! `tendon-record --instance NAME --out FILE.mcap`: records every sample,
//! command, status, telemetry record and profile of a running instance into
//! an MCAP file (docs/recordings.md), until `--duration-s`, SIGINT or
//! SIGTERM.
//!
//! It only subscribes: nothing it does reaches tendond's control thread,
//! whose publishers never wait for a subscriber (safe overflow). It runs at
//! a lower priority than the daemon (`nice` 10), and it drains each queue
//! every [`POLL`], far inside the queues' depth (512 samples, 64 commands).
//!
//! Exit codes: 0 the recording ended as asked (duration or signal), 1 the
//! services could not be opened, 2 a bad command line, 3 the disk is full
//! or a write failed, 4 the size limit (`--max-size-mb`) was reached. Every
//! end but a write failure leaves a finished file; after a write failure,
//! or a kill, the file reads up to its last complete record.

mod parts;
mod settings;
mod sink;
mod subscribe;
mod tally;

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

use clap::Parser;
use iceoryx2::prelude::SignalHandlingMode;
use protocol::{IpcOptions, PROTOCOL_VERSION, ServiceNames, create_node};
use recording::session::{CONFIGURATION_METADATA, Channel, WriteOptions};
use rt::clock::monotonic_ns;

use crate::parts::Part;
use crate::subscribe::{Subscriptions, TakeError, take_each};
use crate::tally::Tally;

/// How often the queues are drained.
const POLL: Duration = Duration::from_millis(2);
/// How often the free space and the telemetry stream are looked at.
const HOUSEKEEPING_NS: u64 = 250_000_000;
/// Room kept free on the disk: two chunks and the summary. Below it the
/// recording ends, while its file can still be finished.
const DISK_RESERVE_BYTES: u64 = 2 * WRITE_CHUNK_BYTES + 1024 * 1024;
const WRITE_CHUNK_BYTES: u64 = 256 * 1024;
/// The summary section, the footer and the closing metadata, at most.
const SUMMARY_BYTES: u64 = 256 * 1024;

const EXIT_OPEN: u8 = 1;
const EXIT_DISK: u8 = 3;
const EXIT_SIZE_LIMIT: u8 = 4;

#[derive(Debug, Parser)]
#[command(
    name = "tendon-record",
    version,
    about = "Record a running tendond instance into MCAP"
)]
struct Cli {
    /// The instance to record (tendond's `--instance`).
    #[arg(long, default_value = protocol::DEFAULT_INSTANCE)]
    instance: String,
    /// The file to write (with --split-s: FILE-0001.mcap, FILE-0002.mcap, … beside it).
    #[arg(long, value_name = "FILE.mcap")]
    out: PathBuf,
    /// Stop after this many seconds (else at SIGINT or SIGTERM).
    #[arg(long, value_name = "S", value_parser = positive_seconds, allow_negative_numbers = true)]
    duration_s: Option<f64>,
    /// End the recording (exit 4) before its files together exceed N MB (10^6 bytes).
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u64).range(1..))]
    max_size_mb: Option<u64>,
    /// Start a new file every S seconds (rolling files).
    #[arg(long, value_name = "S", value_parser = positive_seconds, allow_negative_numbers = true)]
    split_s: Option<f64>,
    /// Write the closing counts as JSON here.
    #[arg(long, value_name = "FILE")]
    json_summary: Option<PathBuf>,
    /// Replace FILE.mcap if it exists (else the recorder refuses, exit 2).
    /// With --split-s, the numbering goes on after the files already there.
    #[arg(long)]
    overwrite: bool,
}

fn positive_seconds(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(v) if v.is_finite() && v > 0.0 && v <= 1e7 => Ok(v),
        _ => Err(format!("`{s}` is not a number of seconds in (0, 1e7]")),
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match record(&cli) {
        Ok(end) => {
            eprintln!("tendon-record: {}", end.message);
            ExitCode::from(end.code)
        }
        Err((code, message)) => {
            eprintln!("tendon-record: {message}");
            ExitCode::from(code)
        }
    }
}

/// How a recording ended.
struct End {
    code: u8,
    message: String,
}

fn record(cli: &Cli) -> Result<End, (u8, String)> {
    let names = ServiceNames::new(&cli.instance).map_err(|e| (2, format!("--instance: {e}")))?;
    let index = first_index(cli)?;
    rt::signals::install(rt::signals::Handlers {
        export_on_sigusr1: false,
        restart_interrupted_calls: true,
    })
    .map_err(|e| {
        (
            EXIT_OPEN,
            format!("cannot install the signal handlers: {e}"),
        )
    })?;
    lower_priority();
    let mut ipc = IpcOptions::from_env();
    ipc.signal_handling = SignalHandlingMode::Disabled;
    let node = create_node("tendon-record", &ipc).map_err(|e| (EXIT_OPEN, e.to_string()))?;
    let mut subs = Subscriptions::open(&node, names)
        .map_err(|e| (EXIT_OPEN, format!("instance `{}`: {e}", cli.instance)))?;
    let settings = settings::Settings::spawn(cli.instance.clone(), ipc.clone())
        .map_err(|e| (EXIT_OPEN, format!("cannot start the settings thread: {e}")))?;
    eprintln!(
        "tendon-record: recording instance `{}` into {}",
        cli.instance,
        cli.out.display()
    );
    let started_ns = monotonic_ns();
    let mut files = Files::start(cli, index, started_ns)?;
    let mut tally = Tally::default();
    let mut next_housekeeping_ns = 0;
    let duration_ns = cli.duration_s.map(|s| (s * 1e9) as u64);
    let limit_bytes = cli.max_size_mb.map(|mb| mb.saturating_mul(1_000_000));

    let end = loop {
        let now = monotonic_ns();
        if let Some(name) = rt::signals::stop_signal_name() {
            break Ending::Asked(name.to_owned());
        }
        if duration_ns.is_some_and(|d| now.saturating_sub(started_ns) >= d) {
            break Ending::Asked("--duration-s".to_owned());
        }
        let written = drain(&mut subs, &mut files.part, &mut tally).and_then(|()| {
            take_settings(
                &settings,
                &mut files.configuration,
                &mut files.part,
                &mut tally,
            )
        });
        if let Err(e) = written {
            break Ending::WriteFailed(e);
        }
        if now >= next_housekeeping_ns {
            next_housekeeping_ns = now + HOUSEKEEPING_NS;
            subs.attach_telemetry(&node);
            subs.drain_wakeups();
            if let Ok(free) = sink::free_bytes(&files.part.path)
                && free < DISK_RESERVE_BYTES
            {
                break Ending::DiskFull(free);
            }
        }
        if let Some(limit) = limit_bytes
            && files.bytes() + WRITE_CHUNK_BYTES + SUMMARY_BYTES > limit
        {
            break Ending::SizeLimit(limit);
        }
        if let Some(split_s) = cli.split_s
            && now.saturating_sub(files.part.started_ns) as f64 >= split_s * 1e9
        {
            files.roll(cli, now, &tally)?;
        }
        std::thread::sleep(POLL);
    };
    conclude(cli, started_ns, end, files, &tally)
}

/// The first file's index: `None` for one file (which must not exist
/// unless `--overwrite`), else the one after the files already there.
fn first_index(cli: &Cli) -> Result<Option<u32>, (u8, String)> {
    match cli.split_s {
        Some(_) => Ok(Some(sink::next_part_index(&cli.out))),
        None if cli.out.exists() && !cli.overwrite => Err((
            2,
            format!(
                "{} exists: pass --overwrite to replace it, or another --out",
                cli.out.display()
            ),
        )),
        None => Ok(None),
    }
}

/// The files of the recording: the one being written and those finished.
struct Files {
    part: Part,
    index: Option<u32>,
    session: BTreeMap<String, String>,
    configuration: Option<BTreeMap<String, String>>,
    finished: Vec<PathBuf>,
    finished_bytes: u64,
}

impl Files {
    fn start(cli: &Cli, index: Option<u32>, now: u64) -> Result<Self, (u8, String)> {
        let session = session_metadata(cli, now);
        let part = Part::create(&cli.out, index, &session, now).map_err(|e| (EXIT_DISK, e))?;
        Ok(Self {
            part,
            index,
            session,
            configuration: None,
            finished: Vec::new(),
            finished_bytes: 0,
        })
    }

    /// Bytes of every file so far.
    fn bytes(&self) -> u64 {
        self.finished_bytes + self.part.size()
    }

    /// Finishes the file being written and starts the next, with the
    /// session's metadata and tendond's configuration again.
    fn roll(&mut self, cli: &Cli, now: u64, tally: &Tally) -> Result<(), (u8, String)> {
        self.index = self.index.map(|i| i + 1);
        let mut next =
            Part::create(&cli.out, self.index, &self.session, now).map_err(|e| (EXIT_DISK, e))?;
        if let Some(c) = &self.configuration {
            next.writer
                .metadata(CONFIGURATION_METADATA, c.clone())
                .map_err(|e| (EXIT_DISK, e.to_string()))?;
        }
        let done = std::mem::replace(&mut self.part, next);
        self.finished.push(done.path.clone());
        self.finished_bytes += done.finish(tally.entries()).map_err(|e| (EXIT_DISK, e))?;
        Ok(())
    }
}

/// Why the loop ended.
enum Ending {
    Asked(String),
    DiskFull(u64),
    SizeLimit(u64),
    WriteFailed(String),
}

fn conclude(
    cli: &Cli,
    started_ns: u64,
    end: Ending,
    files: Files,
    tally: &Tally,
) -> Result<End, (u8, String)> {
    let Files {
        part,
        finished: mut files,
        finished_bytes,
        ..
    } = files;
    let (code, reason) = match &end {
        Ending::Asked(what) => (0, format!("ended by {what}")),
        Ending::DiskFull(free) => (
            EXIT_DISK,
            format!("the disk is almost full ({free} bytes free): the recording ends here"),
        ),
        Ending::SizeLimit(limit) => (
            EXIT_SIZE_LIMIT,
            format!("the size limit ({limit} bytes) is reached: the recording ends here"),
        ),
        Ending::WriteFailed(e) => (
            EXIT_DISK,
            format!("a write failed ({e}): the file reads up to its last complete record"),
        ),
    };
    let mut summary = tally.entries();
    summary.insert("ended".into(), reason.clone());
    let elapsed_s = monotonic_ns().saturating_sub(started_ns) as f64 * 1e-9;
    let cpu_s = own_cpu_s();
    summary.insert("elapsed_s".into(), format!("{elapsed_s:.3}"));
    summary.insert("cpu_s".into(), format!("{cpu_s:.3}"));
    let path = part.path.clone();
    let bytes = match end {
        // The writer is broken: what is on disk stays as it is.
        Ending::WriteFailed(_) => finished_bytes + part.size(),
        _ => finished_bytes + part.finish(summary.clone()).map_err(|e| (EXIT_DISK, e))?,
    };
    files.push(path);
    let counts = describe(tally);
    if let Some(out) = &cli.json_summary {
        let json = serde_json::json!({
            "files": files.iter().map(|f| f.display().to_string()).collect::<Vec<_>>(),
            "bytes": bytes,
            "exit_code": code,
            "summary": summary,
        });
        std::fs::write(out, format!("{json:#}\n"))
            .map_err(|e| (EXIT_DISK, format!("{}: {e}", out.display())))?;
    }
    Ok(End {
        code,
        message: format!(
            "{reason}; {counts}; {bytes} bytes in {} file(s); {cpu_s:.2} s of CPU in {elapsed_s:.1} s",
            files.len()
        ),
    })
}

fn describe(t: &Tally) -> String {
    let mut s = format!(
        "{} samples ({} missing, {} before the recording began), {} commands, {} status, {} telemetry ({} missing), {} profiles, {} live changes",
        t.messages[0],
        t.sensor_gaps,
        t.sensor_before_start,
        t.messages[1],
        t.messages[2],
        t.messages[3],
        t.telemetry_gaps,
        t.messages[4],
        t.messages[5]
    );
    if let Some((published, recorded)) = t.command_check() {
        s.push_str(&format!(
            "; between its first and last status tendond published {published} commands, {recorded} recorded"
        ));
    }
    s
}

/// Writes what the settings thread learnt: the configuration once (and
/// kept for the files that follow), every live change on its channel.
fn take_settings(
    settings: &settings::Settings,
    configuration: &mut Option<BTreeMap<String, String>>,
    part: &mut Part,
    tally: &mut Tally,
) -> Result<(), String> {
    while let Ok(learnt) = settings.learnt.try_recv() {
        match learnt {
            settings::Learnt::Configuration(body) => {
                let text = |k: &str| body[k].as_str().unwrap_or_default().to_owned();
                let mut c = BTreeMap::new();
                c.insert("tendond".to_owned(), text("tendond"));
                c.insert("configuration".to_owned(), text("configuration"));
                c.insert("params".to_owned(), text("params"));
                c.insert(
                    "changes_applied".to_owned(),
                    body["changes_applied"].to_string(),
                );
                part.writer
                    .metadata(CONFIGURATION_METADATA, c.clone())
                    .map_err(|e| e.to_string())?;
                *configuration = Some(c);
            }
            settings::Learnt::Change(change) => {
                tally.count(Channel::Settings);
                part.writer.settings(&change).map_err(|e| e.to_string())?;
            }
        }
    }
    Ok(())
}

/// Takes every pending message of every service into the file.
fn drain(subs: &mut Subscriptions, part: &mut Part, tally: &mut Tally) -> Result<(), String> {
    let w = &mut part.writer;
    let err = |e: TakeError<recording::session::WriteError>| match e {
        TakeError::Receive(m) => m,
        TakeError::Sink(e) => e.to_string(),
    };
    take_each(&subs.sensor, |s| {
        tally.sensor(s);
        w.sensor(s)
    })
    .map_err(err)?;
    take_each(&subs.command, |c| {
        tally.command(c);
        w.command(c)
    })
    .map_err(err)?;
    take_each(&subs.status, |s| {
        tally.status(s);
        w.status(s)
    })
    .map_err(err)?;
    take_each(&subs.profile, |p| {
        tally.count(Channel::Profile);
        w.profile(p)
    })
    .map_err(err)?;
    if let Some(t) = &subs.telemetry {
        let mut failed = None;
        t.drain_at_most(subscribe::MAX_PER_PASS, |r| {
            if failed.is_none() {
                tally.telemetry(r);
                failed = w.telemetry(r).err();
            }
        })
        .map_err(|e| format!("telemetry: {e:?}"))?;
        if let Some(e) = failed {
            return Err(e.to_string());
        }
    }
    Ok(())
}

/// What every file of the recording says about its session.
fn session_metadata(cli: &Cli, started_mono_ns: u64) -> BTreeMap<String, String> {
    let mut m = BTreeMap::new();
    m.insert("instance".into(), cli.instance.clone());
    m.insert("host".into(), hostname());
    m.insert(
        "recorder".into(),
        format!("tendon-record {}", env!("CARGO_PKG_VERSION")),
    );
    m.insert("protocol_version".into(), PROTOCOL_VERSION.to_string());
    m.insert("iceoryx2".into(), "0.10.0".into());
    m.insert("started_mono_ns".into(), started_mono_ns.to_string());
    let unix_ns = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos());
    m.insert("started_unix_ns".into(), unix_ns.to_string());
    m.insert(
        "chunk_bytes".into(),
        WriteOptions::default().chunk_bytes.to_string(),
    );
    m
}

fn hostname() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .map(|s| s.trim().to_owned())
        .unwrap_or_else(|_| "unknown".to_owned())
}

/// The CPU time this process has used, user and system [s].
fn own_cpu_s() -> f64 {
    // SAFETY: getrusage fills the zeroed struct for this process.
    let usage = unsafe {
        let mut u: libc::rusage = std::mem::zeroed();
        libc::getrusage(libc::RUSAGE_SELF, &mut u);
        u
    };
    let s = |t: libc::timeval| t.tv_sec as f64 + t.tv_usec as f64 * 1e-6;
    s(usage.ru_utime) + s(usage.ru_stime)
}

/// nice 10: the recorder yields the CPU to tendond and the device.
fn lower_priority() {
    // SAFETY: setpriority on this process with a constant; a failure
    // (no permission) leaves the priority as it was.
    let _ = unsafe { libc::setpriority(libc::PRIO_PROCESS, 0, 10) };
}
