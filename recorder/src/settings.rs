//! tendond's configuration and its live changes, asked of its
//! live-parameter service by a thread of the recorder's own (its requests
//! block; the queues must not wait for them): the configuration once, then
//! the settings in force every [`POLL`], reported when the count of applied
//! changes moves.

use std::sync::mpsc::{Receiver, Sender, channel};
use std::thread::JoinHandle;
use std::time::Duration;

use protocol::IpcOptions;
use recording::session::SettingsChange;
use rt::clock::monotonic_ns;
use serde_json::Value;
use service::live::client::Client;
use service::live::messages::{Op, Outcome};

/// How often the settings in force are asked for.
const POLL: Duration = Duration::from_millis(250);
/// How long one answer may take.
const ANSWER: Duration = Duration::from_millis(500);

/// What the thread learnt.
pub enum Learnt {
    /// tendond's version, configuration and parameters (TOML texts).
    Configuration(Value),
    Change(SettingsChange),
}

/// The asking thread; it ends when the receiver is dropped.
pub struct Settings {
    pub learnt: Receiver<Learnt>,
    _thread: JoinHandle<()>,
}

impl Settings {
    pub fn spawn(instance: String, ipc: IpcOptions) -> std::io::Result<Self> {
        let (tx, learnt) = channel();
        let thread = std::thread::Builder::new()
            .name("record-settings".to_owned())
            .spawn(move || ask(&instance, &ipc, &tx))?;
        Ok(Self {
            learnt,
            _thread: thread,
        })
    }
}

fn ask(instance: &str, ipc: &IpcOptions, tx: &Sender<Learnt>) {
    let mut client = None;
    let mut described = false;
    let mut applied: Option<u64> = None;
    while !rt::signals::stop_requested() {
        std::thread::sleep(POLL);
        if client.is_none() {
            client = Client::open(instance, ipc).ok();
        }
        let Some(c) = &client else { continue };
        if !described {
            match c.request(Op::Describe, &[], ANSWER) {
                Ok((Outcome::Done, body)) => {
                    described = true;
                    if tx.send(Learnt::Configuration(body)).is_err() {
                        return;
                    }
                }
                // A daemon gone (or restarted): open anew next time.
                _ => client = None,
            }
            continue;
        }
        let body = match c.request(Op::Get, &[], ANSWER) {
            Ok((Outcome::Done, body)) => body,
            _ => {
                client = None;
                described = false;
                continue;
            }
        };
        let Some(n) = body["changes_applied"].as_u64() else {
            continue;
        };
        // The first answer is the state at the start, in the configuration.
        if applied.is_some_and(|a| n != a) {
            let change = SettingsChange {
                observed_mono_ns: monotonic_ns(),
                tick: body["last_change_tick"].as_u64(),
                changes_applied: n,
                settings: body["settings"].as_object().cloned().unwrap_or_default(),
            };
            if tx.send(Learnt::Change(change)).is_err() {
                return;
            }
        }
        applied = Some(n);
    }
}
