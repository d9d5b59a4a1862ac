//! The live-parameter service as its clients see it: its name, how it is
//! opened, the request and response messages, the keys a change may name
//! and their checks, and the client of `tendond set`, `tendond get` and
//! the recorder. The daemon's side (the server and the hand-off to the
//! control thread) is tendond's own (`live_params`).
//!
//! A change is checked against a copy of the settings in force by the
//! configuration file's own rules ([`keys`]); see tendond's `live_params`
//! for how it then reaches the control thread.

pub mod client;
pub mod keys;
pub mod messages;

use iceoryx2::prelude::{Node, ipc};
use iceoryx2::service::port_factory::request_response::PortFactory;
use protocol::IpcOptions;

pub use keys::InForce;

use messages::{LiveRequest, LiveResponse};

/// Requests a client may have open at once, and clients at once.
const MAX_ACTIVE_REQUESTS: usize = 2;
const MAX_CLIENTS: usize = 8;

/// Why the live-parameter service or its ports cannot be had.
#[derive(Debug, thiserror::Error)]
pub enum LiveError {
    #[error("iceoryx2 node: {0}")]
    Node(#[from] protocol::OpenError),
    #[error("`{0}` is not a valid service name")]
    Name(String),
    #[error("no tendond is running with instance `{instance}` (no `{service}` service)")]
    NoDaemon { instance: String, service: String },
    #[error("service `{service}`: {message}")]
    Service { service: String, message: String },
    #[error("port: {0}")]
    Port(String),
}

/// `{instance}/tendon/params`.
pub fn service_name(instance: &str) -> String {
    format!("{instance}/tendon/params")
}

pub type Service = PortFactory<ipc::Service, LiveRequest, (), LiveResponse, ()>;

/// Opens the service with a node of its own: the daemon creates it if
/// need be, a client only opens it (none means no daemon).
pub fn open_service(
    instance: &str,
    ipc: &IpcOptions,
    daemon: bool,
) -> Result<(Service, Node<ipc::Service>), LiveError> {
    let node = protocol::create_node(
        if daemon {
            "tendond-params"
        } else {
            "tendond-set"
        },
        ipc,
    )?;
    let service = service_name(instance);
    let name =
        protocol::names::to_service_name(&service).map_err(|_| LiveError::Name(service.clone()))?;
    let builder = node
        .service_builder(&name)
        .request_response::<LiveRequest, LiveResponse>()
        .max_active_requests_per_client(MAX_ACTIVE_REQUESTS)
        .max_clients(MAX_CLIENTS)
        .max_servers(1);
    let failed = |message: String| LiveError::Service {
        service: service.clone(),
        message,
    };
    let opened = if daemon {
        builder
            .open_or_create()
            .map_err(|e| failed(format!("{e:?}")))
    } else {
        use iceoryx2::service::builder::request_response::RequestResponseOpenError as E;
        builder.open().map_err(|e| match e {
            E::DoesNotExist => LiveError::NoDaemon {
                instance: instance.to_owned(),
                service: service.clone(),
            },
            other => failed(format!("{other:?}")),
        })
    };
    Ok((opened?, node))
}
