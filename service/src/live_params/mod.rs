//! Live parameters: `tendond set KEY=VALUE…` and `tendond get [KEY…]` change
//! and read the settings of a running daemon over the iceoryx2
//! request-response service `{instance}/tendon/params`.
//!
//! A change is checked against a copy of the settings in force by the
//! configuration file's own rules ([`keys`]), its controller is built on the
//! housekeeping thread ([`server`]) and handed to the control thread, which
//! swaps it in before the update of the next decision tick ([`handoff`]);
//! the old controller comes back to be dropped off the control thread, and
//! that return is the acknowledgement, with the tick.

pub mod client;
pub mod handoff;
pub mod keys;
pub mod messages;
pub mod server;

use iceoryx2::prelude::{Node, ipc};
use iceoryx2::service::port_factory::request_response::PortFactory;
use protocol::IpcOptions;

pub use handoff::LoopEnd;
pub use keys::InForce;
pub use server::{Server, ServerSetup};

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

type Service = PortFactory<ipc::Service, LiveRequest, (), LiveResponse, ()>;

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
