//! The daemon's side of `tendond set`/`get`, on the housekeeping thread:
//! answers requests on `{instance}/tendon/params`, checks a change against a
//! copy of the settings in force, builds its controller, hands it to the
//! control thread and acknowledges it with the tick at which it took effect.
//! One change is in flight at a time; requests wait in the service's queue
//! meanwhile (a change takes effect at the next decision tick).

use control::ControllerKind;
use iceoryx2::active_request::ActiveRequest;
use iceoryx2::port::server::Server as ServerPort;
use iceoryx2::prelude::{Node, ipc};
use protocol::IpcOptions;
use serde_json::{Map, Value, json};
use tracing::{info, warn};

use super::handoff::{Change, ServerEnd};
use super::keys::{Assignment, InForce, Refusal, SETTABLE, parse_change};
use super::messages::{LiveRequest, LiveResponse, Op, Outcome};

type Request = ActiveRequest<ipc::Service, LiveRequest, (), LiveResponse, ()>;
type Port = ServerPort<ipc::Service, LiveRequest, (), LiveResponse, ()>;

/// What the housekeeper is given at start: the settings in force and its ends of the hand-off.
pub struct ServerSetup {
    pub in_force: InForce,
    pub ends: ServerEnd,
}

/// A change handed to the control thread, not yet acknowledged.
struct InFlight {
    id: u64,
    next: InForce,
    keys: Vec<String>,
    request: Request,
}

pub struct Server {
    in_force: InForce,
    ends: ServerEnd,
    port: Option<(Port, Node<ipc::Service>)>,
    in_flight: Option<InFlight>,
    next_id: u64,
    last_change_tick: Option<u64>,
    changes_applied: u64,
}

impl Server {
    /// Opens the service; without it (logged) tendond runs on with its settings fixed.
    pub fn start(setup: ServerSetup, instance: &str, ipc: &IpcOptions) -> Self {
        let port = super::open_service(instance, ipc, true).and_then(|(service, node)| {
            let port = service
                .server_builder()
                .create()
                .map_err(|e| super::LiveError::Port(format!("{e:?}")))?;
            Ok((port, node))
        });
        let port = port
            .inspect_err(|e| warn!("no live-parameter service, settings fixed until restart: {e}"))
            .ok();
        Self {
            in_force: setup.in_force,
            ends: setup.ends,
            port,
            in_flight: None,
            next_id: 1,
            last_change_tick: None,
            changes_applied: 0,
        }
    }

    /// The controller kind in force.
    pub fn kind(&self) -> ControllerKind {
        self.in_force.cfg.service.controller
    }

    /// Collects acknowledgements, then answers what waits (call every housekeeping turn).
    pub fn poll(&mut self) {
        self.collect_retired();
        while self.in_flight.is_none() {
            let request = match self.port.as_ref().map(|(p, _)| p.receive()) {
                Some(Ok(Some(r))) => r,
                Some(Err(e)) => {
                    warn!("live-parameter request not received: {e:?}");
                    return;
                }
                _ => return,
            };
            self.answer(request);
        }
    }

    /// The old controllers coming back: each is the acknowledgement of its change.
    fn collect_retired(&mut self) {
        while let Ok(retired) = self.ends.retired.pop() {
            // Dropped here, off the control thread.
            drop(retired.controller);
            let Some(flight) = self.in_flight.take_if(|f| f.id == retired.id) else {
                continue;
            };
            self.in_force = flight.next;
            self.last_change_tick = retired.tick;
            self.changes_applied += 1;
            let settings = self.values(&flight.keys).unwrap_or_default();
            let shown = Value::Object(settings.clone()).to_string();
            match retired.tick {
                Some(tick) => info!(tick, change = %shown, "live change applied"),
                None => info!(
                    change = %shown,
                    "live change applied (no plant connected: from its first tick)"
                ),
            }
            let body = json!({
                "tick": retired.tick,
                "change": retired.id,
                "settings": settings,
            });
            let _ = flight
                .request
                .send_copy(LiveResponse::new(Outcome::Done, &body));
        }
    }

    fn answer(&mut self, request: Request) {
        let lines: Option<Vec<String>> = request
            .payload()
            .lines()
            .map(|l| l.map(str::to_owned).collect());
        let result = match (request.payload().op(), lines) {
            (Some(Op::Get), Some(keys)) => self.get(&keys),
            (Some(Op::Describe), Some(_)) => self.describe(),
            (Some(Op::Set), Some(items)) => match self.set(&items) {
                Ok((id, next, keys)) => {
                    self.in_flight = Some(InFlight {
                        id,
                        next,
                        keys,
                        request,
                    });
                    return;
                }
                Err(e) => Err(e),
            },
            _ => Err(Refusal::Invalid("a malformed request".to_owned())),
        };
        let response = match result {
            Ok(body) => LiveResponse::new(Outcome::Done, &body),
            Err(e) => {
                warn!(reason = %e, "live change or query refused");
                LiveResponse::new(Outcome::Refused, &json!({"error": e.to_string()}))
            }
        };
        let _ = request.send_copy(response);
    }

    /// The values in force of `keys` (all settable ones when empty).
    fn values(&self, keys: &[String]) -> Result<Map<String, Value>, Refusal> {
        let all: Vec<String>;
        let keys = if keys.is_empty() {
            all = SETTABLE.iter().map(|k| (*k).to_owned()).collect();
            &all
        } else {
            keys
        };
        keys.iter()
            .map(|k| {
                let v = self
                    .in_force
                    .value(k.trim())
                    .ok_or_else(|| Refusal::UnknownKey(k.trim().to_owned()))?;
                Ok((
                    k.trim().to_owned(),
                    serde_json::to_value(v).unwrap_or(Value::Null),
                ))
            })
            .collect()
    }

    /// The configuration and parameters in force (the file's, with every
    /// live change since), as TOML texts.
    fn describe(&self) -> Result<Value, Refusal> {
        let (configuration, params) = self.in_force.as_toml()?;
        Ok(json!({
            "tendond": env!("CARGO_PKG_VERSION"),
            "configuration": configuration,
            "params": params,
            "last_change_tick": self.last_change_tick,
            "changes_applied": self.changes_applied,
        }))
    }

    fn get(&self, keys: &[String]) -> Result<Value, Refusal> {
        Ok(json!({
            "settings": self.values(keys)?,
            "last_change_tick": self.last_change_tick,
            "changes_applied": self.changes_applied,
        }))
    }

    /// Checks the change and hands its controller over; returns its id, the
    /// settings after it and its keys.
    fn set(&mut self, items: &[String]) -> Result<(u64, InForce, Vec<String>), Refusal> {
        let change: Vec<Assignment> = parse_change(items.iter().map(String::as_str))?;
        let prepared = self.in_force.prepare(&change)?;
        let id = self.next_id;
        self.next_id += 1;
        let handed = Change {
            id,
            controller: prepared.controller,
            keeps_mass: prepared.keeps_mass,
        };
        if self.ends.changes.push(handed).is_err() {
            return Err(Refusal::Invalid(
                "the control thread has not taken the previous change yet".to_owned(),
            ));
        }
        info!(change = ?items, id, "live change handed to the control thread");
        Ok((
            id,
            prepared.next,
            change.into_iter().map(|a| a.key).collect(),
        ))
    }
}
