//! `tendond watch`: reads the telemetry stream of a running tendond and
//! shows it as a terminal dashboard, or as one JSON line per cycle with
//! `--json`. A client like `tendond status`: never on the control path.

mod dashboard;
mod json;
mod view;

use std::io::{IsTerminal, Write};
use std::process::ExitCode;
use std::time::{Duration, Instant};

use iceoryx2::prelude::{Node, ipc};
use protocol::{
    IpcOptions, ServiceNames, StreamSubscriber, SubscribeError, TelemetryRecord, create_node,
    open_stream_subscriber, validate_telemetry,
};
use ratatui::crossterm::event::{self, Event, KeyCode, KeyEventKind, KeyModifiers};
use rt::signals;

pub use dashboard::draw;
pub use view::ViewState;

/// Exit code of a bad command line.
const EXIT_USAGE: u8 = 2;
/// How often the stream is read (the dashboard redraws as often).
const READ_PERIOD: Duration = Duration::from_millis(40);
/// How often a missing tendond is looked for again.
const RETRY_PERIOD: Duration = Duration::from_millis(500);

type Stream = StreamSubscriber<TelemetryRecord>;

/// Subscribes to the instance's telemetry; `Ok(None)` when no tendond publishes it.
fn subscribe(node: &Node<ipc::Service>, names: &ServiceNames) -> Result<Option<Stream>, String> {
    match open_stream_subscriber::<TelemetryRecord>(node, &names.telemetry) {
        Ok(sub) => Ok(Some(sub)),
        Err(SubscribeError::NoPublisher(_)) => Ok(None),
        Err(e) => Err(e.to_string()),
    }
}

/// Runs `tendond watch` to its end.
pub fn run(
    names: &ServiceNames,
    ipc: &IpcOptions,
    json: bool,
    duration_s: Option<f64>,
) -> ExitCode {
    let duration = match duration_s {
        None => None,
        Some(d) if d.is_finite() && d > 0.0 && d < 1e9 => Some(Duration::from_secs_f64(d)),
        Some(d) => {
            eprintln!("tendond watch: --duration-s {d}: must be a positive number of seconds");
            return ExitCode::from(EXIT_USAGE);
        }
    };
    let deadline = duration.map(|d| Instant::now() + d);
    let node = match create_node("tendond-watch", ipc) {
        Ok(n) => n,
        Err(e) => {
            eprintln!("tendond watch: {e}");
            return ExitCode::from(EXIT_USAGE);
        }
    };
    if json {
        // SIGINT/SIGTERM end the stream cleanly (the last lines flushed).
        let _ = signals::install(signals::Handlers {
            export_on_sigusr1: false,
            restart_interrupted_calls: true,
        });
        return run_json(&node, names, deadline);
    }
    if !std::io::stdout().is_terminal() {
        eprintln!("tendond watch: the dashboard needs a terminal; use --json for scripts");
        return ExitCode::from(EXIT_USAGE);
    }
    run_dashboard(&node, names, deadline)
}

fn run_json(
    node: &Node<ipc::Service>,
    names: &ServiceNames,
    deadline: Option<Instant>,
) -> ExitCode {
    let stream = match subscribe(node, names) {
        Ok(Some(s)) => s,
        Ok(None) => {
            eprintln!("tendond watch: no tendond on instance {}", names.instance);
            return ExitCode::FAILURE;
        }
        Err(e) => {
            eprintln!("tendond watch: {e}");
            return ExitCode::FAILURE;
        }
    };
    let mut out = std::io::BufWriter::new(std::io::stdout().lock());
    let mut gone_since: Option<Instant> = None;
    let mut invalid = InvalidRecords::default();
    loop {
        let mut write_error = None;
        let drained = stream.drain(|r| {
            if invalid.skips(r) {
                return;
            }
            if write_error.is_none()
                && let Err(e) = writeln!(out, "{}", json::record_line(r))
            {
                write_error = Some(e);
            }
        });
        // A closed pipe (`| head`) is the reader's way to stop us.
        if write_error.is_some() || out.flush().is_err() {
            return ExitCode::SUCCESS;
        }
        if let Err(e) = drained {
            eprintln!("tendond watch: receiving failed: {e:?}");
            return ExitCode::FAILURE;
        }
        // tendond gone: stop once its last records are read.
        if stream.has_publisher() {
            gone_since = None;
        } else if gone_since.get_or_insert_with(Instant::now).elapsed() > RETRY_PERIOD {
            eprintln!(
                "tendond watch: tendond on instance {} stopped",
                names.instance
            );
            return ExitCode::SUCCESS;
        }
        if signals::stop_requested() || deadline.is_some_and(|d| Instant::now() >= d) {
            return ExitCode::SUCCESS;
        }
        std::thread::sleep(READ_PERIOD);
    }
}

/// Records that fail [`validate_telemetry`] (the stream may be a bridge's
/// copy from another host): skipped, the first reason and the count told.
#[derive(Default)]
struct InvalidRecords {
    count: u64,
}

impl InvalidRecords {
    fn skips(&mut self, r: &TelemetryRecord) -> bool {
        let Err(e) = validate_telemetry(r) else {
            return false;
        };
        self.count += 1;
        if self.count == 1 {
            eprintln!("tendond watch: skipping invalid records: {e}");
        }
        true
    }
}

impl Drop for InvalidRecords {
    fn drop(&mut self) {
        if self.count > 0 {
            eprintln!("tendond watch: {} invalid records skipped", self.count);
        }
    }
}

/// Restores the terminal when dropped: on return, on error, and (through
/// ratatui's panic hook, which runs before an abort) on a panic.
struct TerminalGuard;

impl Drop for TerminalGuard {
    fn drop(&mut self) {
        ratatui::restore();
    }
}

fn run_dashboard(
    node: &Node<ipc::Service>,
    names: &ServiceNames,
    deadline: Option<Instant>,
) -> ExitCode {
    let mut terminal = match ratatui::try_init() {
        Ok(t) => t,
        Err(e) => {
            ratatui::restore();
            eprintln!("tendond watch: cannot set up the terminal: {e}");
            return ExitCode::FAILURE;
        }
    };
    let _guard = TerminalGuard;
    let mut view = ViewState::new(&names.instance);
    let mut stream: Option<Stream> = None;
    let mut next_try = Instant::now();
    loop {
        if stream.is_none() && Instant::now() >= next_try {
            next_try = Instant::now() + RETRY_PERIOD;
            // A service half created or half removed is tried again like a missing one.
            stream = subscribe(node, names).ok().flatten();
        }
        if let Some(s) = &stream {
            let _ = s.drain(|r| {
                if validate_telemetry(r).is_ok() {
                    view.push(r);
                }
            });
            view.connected = s.has_publisher();
            if !view.connected {
                // Look for the next tendond on a fresh subscription.
                stream = None;
            }
        } else {
            view.connected = false;
        }
        if let Err(e) = terminal.draw(|f| draw(f, &view)) {
            drop(_guard);
            eprintln!("tendond watch: cannot draw: {e}");
            return ExitCode::FAILURE;
        }
        if quit_requested(READ_PERIOD) || deadline.is_some_and(|d| Instant::now() >= d) {
            return ExitCode::SUCCESS;
        }
    }
}

/// Waits up to `timeout` for a key; true on q, Esc or Ctrl-C.
fn quit_requested(timeout: Duration) -> bool {
    let start = Instant::now();
    while let Some(left) = timeout.checked_sub(start.elapsed()) {
        match event::poll(left) {
            Ok(true) => {}
            Ok(false) => return false,
            // No terminal events to read any more: nothing can ask us to stay.
            Err(_) => return true,
        }
        if let Ok(Event::Key(k)) = event::read()
            && k.kind == KeyEventKind::Press
        {
            let ctrl_c =
                k.code == KeyCode::Char('c') && k.modifiers.contains(KeyModifiers::CONTROL);
            if ctrl_c || matches!(k.code, KeyCode::Char('q') | KeyCode::Esc) {
                return true;
            }
        }
    }
    false
}
