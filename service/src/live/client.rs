//! `tendond set` and `tendond get`: one request to the running daemon and
//! its answer. Exit codes: 0 done, 2 refused or bad usage (nothing
//! changed), 1 no daemon or no answer.

use std::process::ExitCode;
use std::time::{Duration, Instant};

use iceoryx2::prelude::ipc;
use protocol::IpcOptions;
use serde_json::Value;

use super::keys::parse_change;
use super::messages::{LiveRequest, LiveResponse, Op, Outcome};
use super::{LiveError, open_service};

/// Exit code of a refused change or a bad command line.
const EXIT_REFUSED: u8 = 2;

/// Why a request got no answer.
#[derive(Debug, thiserror::Error)]
pub enum RequestError {
    #[error(transparent)]
    Open(#[from] LiveError),
    #[error("the request does not fit in one message")]
    TooLong,
    #[error("cannot send the request: {0}")]
    Send(String),
    #[error("no tendond serves instance `{instance}`: is it running?")]
    NoServer { instance: String },
    #[error("no answer from tendond (instance `{instance}`) within {timeout:?}")]
    NoAnswer { instance: String, timeout: Duration },
    #[error("the answer is malformed")]
    Malformed,
}

/// A client of one daemon's live-parameter service, held open for many
/// requests (a monitor's polling); [`request`] opens one for a single ask.
pub struct Client {
    instance: String,
    port: iceoryx2::port::client::Client<ipc::Service, LiveRequest, (), LiveResponse, ()>,
    _service: super::Service,
    _node: iceoryx2::prelude::Node<ipc::Service>,
}

impl Client {
    /// Opens the service of `instance`: an error when no daemon runs it.
    pub fn open(instance: &str, ipc: &IpcOptions) -> Result<Self, RequestError> {
        let (service, node) = open_service(instance, ipc, false)?;
        let port = service
            .client_builder()
            .create()
            .map_err(|e| RequestError::Send(format!("{e:?}")))?;
        Ok(Self {
            instance: instance.to_owned(),
            port,
            _service: service,
            _node: node,
        })
    }

    /// Sends one request and waits up to `timeout` for its answer.
    pub fn request(
        &self,
        op: Op,
        lines: &[String],
        timeout: Duration,
    ) -> Result<(Outcome, Value), RequestError> {
        let payload = LiveRequest::new(op, lines).ok_or(RequestError::TooLong)?;
        let pending = self
            .port
            .send_copy(payload)
            .map_err(|e| RequestError::Send(format!("{e:?}")))?;
        let give_up = Instant::now() + timeout;
        loop {
            if let Some(response) = pending
                .receive()
                .map_err(|e| RequestError::Send(format!("{e:?}")))?
            {
                let outcome = response
                    .payload()
                    .outcome()
                    .ok_or(RequestError::Malformed)?;
                let json = response.payload().json().ok_or(RequestError::Malformed)?;
                return Ok((outcome, json));
            }
            if pending.number_of_server_connections() == 0 {
                return Err(RequestError::NoServer {
                    instance: self.instance.clone(),
                });
            }
            if Instant::now() >= give_up {
                return Err(RequestError::NoAnswer {
                    instance: self.instance.clone(),
                    timeout,
                });
            }
            std::thread::sleep(Duration::from_millis(2));
        }
    }
}

/// Sends one request and waits up to `timeout` for its answer.
pub fn request(
    instance: &str,
    ipc: &IpcOptions,
    op: Op,
    lines: &[String],
    timeout: Duration,
) -> Result<(Outcome, Value), RequestError> {
    Client::open(instance, ipc)?.request(op, lines, timeout)
}

/// `tendond set KEY=VALUE…`: one atomic change, acknowledged with its tick.
pub fn set_command(
    instance: &str,
    ipc: &IpcOptions,
    items: &[String],
    timeout: Duration,
    json: bool,
) -> ExitCode {
    if let Err(e) = parse_change(items.iter().map(String::as_str)) {
        eprintln!("tendond set: {e}\nusage: tendond set --instance NAME KEY=VALUE...");
        return ExitCode::from(EXIT_REFUSED);
    }
    match request(instance, ipc, Op::Set, items, timeout) {
        Ok((Outcome::Done, body)) => {
            if json {
                println!("{body}");
            } else {
                let at = match body["tick"].as_u64() {
                    Some(t) => format!("at tick {t}"),
                    None => "before any decision tick (no plant connected)".to_owned(),
                };
                println!("tendond: applied {at}");
                print_settings(&body["settings"]);
            }
            ExitCode::SUCCESS
        }
        Ok((Outcome::Refused, body)) => refused("set", &body, json),
        Err(e) => no_answer("set", &e),
    }
}

/// `tendond get [KEY…]`: the values in force (every settable key by default).
pub fn get_command(
    instance: &str,
    ipc: &IpcOptions,
    keys: &[String],
    timeout: Duration,
    json: bool,
) -> ExitCode {
    match request(instance, ipc, Op::Get, keys, timeout) {
        Ok((Outcome::Done, body)) => {
            if json {
                println!("{body}");
            } else {
                print_settings(&body["settings"]);
            }
            ExitCode::SUCCESS
        }
        Ok((Outcome::Refused, body)) => refused("get", &body, json),
        Err(e) => no_answer("get", &e),
    }
}

fn refused(what: &str, body: &Value, json: bool) -> ExitCode {
    if json {
        println!("{body}");
    }
    let reason = body["error"].as_str().unwrap_or("refused");
    eprintln!("tendond {what}: refused, nothing changed: {reason}");
    ExitCode::from(EXIT_REFUSED)
}

fn no_answer(what: &str, e: &RequestError) -> ExitCode {
    eprintln!("tendond {what}: {e}");
    ExitCode::FAILURE
}

/// `key = value` lines, as a configuration file would have them.
pub fn settings_lines(settings: &Value) -> String {
    let Some(map) = settings.as_object() else {
        return String::new();
    };
    map.iter().map(|(k, v)| format!("{k} = {v}\n")).collect()
}

fn print_settings(settings: &Value) {
    print!("{}", settings_lines(settings));
}

/// The settings in force and the last change's tick, for `tendond status`:
/// None (and the status stands alone) when the daemon does not answer.
pub fn settings_for_status(instance: &str, ipc: &IpcOptions, timeout: Duration) -> Option<Value> {
    match request(instance, ipc, Op::Get, &[], timeout) {
        Ok((Outcome::Done, body)) => Some(body),
        _ => None,
    }
}

/// Adds the settings in force (`settings`, `last_change_tick`,
/// `changes_applied`) to the status JSON; null when the daemon did not say.
pub fn add_to_status_json(status: &mut Value, live: Option<&Value>) {
    if let Some(map) = status.as_object_mut() {
        for key in ["settings", "last_change_tick", "changes_applied"] {
            let v = live.map_or(Value::Null, |l| l[key].clone());
            map.insert(key.to_owned(), v);
        }
    }
}

/// The settings section of `tendond status`.
pub fn format_for_status(live: Option<&Value>) -> String {
    let Some(live) = live else {
        return "settings in force  (no answer from the live-parameter service)\n".to_owned();
    };
    let last = match (
        live["changes_applied"].as_u64(),
        live["last_change_tick"].as_u64(),
    ) {
        (Some(0) | None, _) => "none since start".to_owned(),
        (Some(n), Some(t)) => format!("{n} applied, the last at tick {t}"),
        (Some(n), None) => format!("{n} applied, the last before any decision tick"),
    };
    let lines: String = settings_lines(&live["settings"])
        .lines()
        .map(|l| format!("  {l}\n"))
        .collect();
    format!("live changes       {last}\nsettings in force\n{lines}")
}
