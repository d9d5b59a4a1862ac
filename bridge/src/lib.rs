//! tendon-bridge: the device's status and telemetry to other hosts over
//! Zenoh, one direction only.
//!
//! On the device, `--side device` subscribes to the crossing services of one
//! instance on the device's iceoryx2 root and puts their messages to Zenoh
//! under `tendon/{instance}/{service}/{type name}`. On another host,
//! `--side remote` takes them from Zenoh and publishes them on the same
//! service names of that host's iceoryx2 root, so that `tendond status
//! --instance NAME` and `tendond watch --instance NAME` work there
//! unchanged. The status crosses as its newest value, the telemetry stream
//! record by record, in batches. Sensor samples, commands and
//! excitation profiles never cross: they are not in [`crossing::CROSSING`],
//! and the device side never publishes locally.
//!
//! Messages cross as the bytes they are in shared memory (the protocol's
//! `#[repr(C)]` types), so both hosts must share the byte order; the Zenoh
//! key carries the versioned type name, so mismatched protocol versions hear
//! nothing rather than garbage, and the remote side checks every message as
//! its local reader would before publishing it.

pub mod crossing;
pub mod device;
pub mod ends;
pub mod message;
pub mod remote;
pub mod session;
pub mod summary;

use std::time::Duration;

use iceoryx2::prelude::{Node, ipc};
use protocol::{IpcConfigError, OpenError};

pub use session::{Endpoints, SessionError};

/// What either side runs with.
pub struct Context<'a> {
    /// This host's iceoryx2 node (its ports stay on the calling thread).
    pub node: &'a Node<ipc::Service>,
    pub session: &'a zenoh::Session,
    /// The device's instance name.
    pub instance: &'a str,
    /// Print the counts this often (and at exit).
    pub log_every: Option<Duration>,
}

/// Why the bridge stopped with an error.
#[derive(Debug, thiserror::Error)]
pub enum BridgeError {
    #[error(transparent)]
    Session(#[from] SessionError),
    #[error(transparent)]
    Open(#[from] OpenError),
    #[error("iceoryx2: {0}")]
    Ipc(String),
    #[error("zenoh: {0}")]
    Zenoh(String),
}

impl BridgeError {
    /// Whether the user's input is at fault (exit code 2) rather than the system.
    pub fn is_bad_input(&self) -> bool {
        match self {
            BridgeError::Session(e) => e.is_bad_input(),
            BridgeError::Open(OpenError::Name(_) | OpenError::Config(_)) => true,
            BridgeError::Open(_) | BridgeError::Ipc(_) | BridgeError::Zenoh(_) => false,
        }
    }
}

impl From<IpcConfigError> for BridgeError {
    fn from(e: IpcConfigError) -> Self {
        BridgeError::Open(OpenError::Config(e))
    }
}

/// Whether SIGINT or SIGTERM arrived.
pub fn stop_requested() -> bool {
    rt::signals::stop_requested()
}
