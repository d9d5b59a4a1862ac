//! Who publishes on a service, and whether that publisher is allowed to.
//!
//! iceoryx2 0.10 has no access control beyond file permissions: its files
//! are owner-only, so only the owner's uid and root can open a service, and
//! `max_publishers(1)` keeps a second publisher out only while the first
//! lives. A receiver can still ask who its publisher is: every sample names
//! its publisher's port, the service's dynamic configuration names that
//! port's node, the node id carries the creating process's pid, and the
//! node's details carry its name. The uid and the executable are read from
//! `/proc/<pid>`, which the kernel keeps. This module turns that into a
//! [`PeerIdentity`] and checks it against a [`PublisherPolicy`].
//!
//! The lookup reads files and allocates: call it once when a new publisher
//! appears, never per sample.

use core::fmt::Debug;

use iceoryx2::config::Config;
use iceoryx2::identifiers::UniquePublisherId;
use iceoryx2::node::NodeView;
use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::publish_subscribe;

/// The node name tendond opens its command port under.
pub const CONTROLLER_NODE_NAME: &str = "tendond";
/// The executable file name of the controller.
pub const CONTROLLER_EXECUTABLE: &str = "tendond";

/// What is known about the process behind one publisher.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PeerIdentity {
    /// The node name it declared (self-chosen: any process may pick any name).
    pub node_name: String,
    pub pid: i32,
    /// Effective uid from `/proc/<pid>/status`.
    pub uid: u32,
    /// File name of `/proc/<pid>/exe`; `None` when the kernel refuses to
    /// show it (a process of another uid, seen by a non-root reader).
    pub executable: Option<String>,
}

impl core::fmt::Display for PeerIdentity {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(
            f,
            "node `{}`, pid {}, uid {}, executable {}",
            self.node_name,
            self.pid,
            self.uid,
            self.executable.as_deref().unwrap_or("(hidden)")
        )
    }
}

/// Why the process behind a publisher could not be identified.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum IdentifyError {
    #[error("the publisher is not registered in the service (gone already?)")]
    NotRegistered,
    #[error("the publisher's node id carries no process id")]
    NoPid,
    #[error("the publisher's node is not alive or its details cannot be read")]
    NodeUnreadable,
    #[error("process {pid} cannot be read in /proc (gone?)")]
    ProcessUnreadable { pid: i32 },
}

/// Why an identified publisher is not allowed.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum PolicyViolation {
    #[error("uid {uid} is not among the allowed uids {allowed:?}")]
    Uid { uid: u32, allowed: Vec<u32> },
    #[error("node name `{found}` is not `{expected}`")]
    NodeName { found: String, expected: String },
    #[error("executable {found:?} is not `{expected}`")]
    Executable {
        found: Option<String>,
        expected: String,
    },
}

/// Who may publish on one service. Checked in the order uid (kernel-kept),
/// executable (kernel-kept, but any file can be named so), node name
/// (self-declared).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PublisherPolicy {
    /// Effective uids allowed to publish.
    pub uids: Vec<u32>,
    /// The node name the publisher must declare.
    pub node_name: String,
    /// The file name its executable must have, if checked.
    pub executable: Option<String>,
}

impl PublisherPolicy {
    /// The controller: node `tendond`, executable `tendond`, running under
    /// this process's own effective uid (deployments run both as one user).
    pub fn controller() -> std::io::Result<Self> {
        Ok(Self {
            uids: vec![own_uid()?],
            node_name: CONTROLLER_NODE_NAME.to_owned(),
            executable: Some(CONTROLLER_EXECUTABLE.to_owned()),
        })
    }

    /// Whether `peer` may publish.
    pub fn check(&self, peer: &PeerIdentity) -> Result<(), PolicyViolation> {
        if !self.uids.contains(&peer.uid) {
            return Err(PolicyViolation::Uid {
                uid: peer.uid,
                allowed: self.uids.clone(),
            });
        }
        if let Some(expected) = &self.executable
            && peer.executable.as_deref() != Some(expected.as_str())
        {
            return Err(PolicyViolation::Executable {
                found: peer.executable.clone(),
                expected: expected.clone(),
            });
        }
        if peer.node_name != self.node_name {
            return Err(PolicyViolation::NodeName {
                found: peer.node_name.clone(),
                expected: self.node_name.clone(),
            });
        }
        Ok(())
    }
}

/// The process behind `publisher` of `service`, whose nodes live under `config`.
pub fn identify_publisher<T: Debug + ZeroCopySend + 'static>(
    service: &publish_subscribe::PortFactory<ipc::Service, T, ()>,
    config: &Config,
    publisher: UniquePublisherId,
) -> Result<PeerIdentity, IdentifyError> {
    let mut node_id = None;
    service.dynamic_config().list_publishers(|p| {
        if p.publisher_id == publisher {
            node_id = Some(p.node_id);
            CallbackProgression::Stop
        } else {
            CallbackProgression::Continue
        }
    });
    let node_id = node_id.ok_or(IdentifyError::NotRegistered)?;
    let pid = node_id
        .pid::<ipc::Service>()
        .map_err(|_| IdentifyError::NoPid)?
        .value();
    let node_name = match Node::<ipc::Service>::state_of(config, node_id) {
        Ok(Some(NodeState::Alive(view))) => view
            .details()
            .as_ref()
            .map(|d| d.name().as_str().to_owned())
            .ok_or(IdentifyError::NodeUnreadable)?,
        _ => return Err(IdentifyError::NodeUnreadable),
    };
    let uid = process_uid(pid).ok_or(IdentifyError::ProcessUnreadable { pid })?;
    Ok(PeerIdentity {
        node_name,
        pid,
        uid,
        executable: process_executable(pid),
    })
}

/// This process's effective uid.
pub fn own_uid() -> std::io::Result<u32> {
    let status = std::fs::read_to_string("/proc/self/status")?;
    effective_uid(&status).ok_or_else(|| std::io::Error::other("no Uid line in /proc/self/status"))
}

/// The effective uid of `pid`.
pub fn process_uid(pid: i32) -> Option<u32> {
    if pid <= 0 {
        return None;
    }
    effective_uid(&std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?)
}

/// The second field of the `Uid:` line (real, effective, saved, fs).
fn effective_uid(status: &str) -> Option<u32> {
    let line = status.lines().find(|l| l.starts_with("Uid:"))?;
    line.split_whitespace().nth(2)?.parse().ok()
}

/// The file name of `pid`'s executable; a binary replaced since it started
/// still counts under its name.
fn process_executable(pid: i32) -> Option<String> {
    let target = std::fs::read_link(format!("/proc/{pid}/exe")).ok()?;
    let name = target.file_name()?.to_string_lossy().into_owned();
    Some(name.trim_end_matches(" (deleted)").to_owned())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn peer(uid: u32, exe: Option<&str>, name: &str) -> PeerIdentity {
        PeerIdentity {
            node_name: name.to_owned(),
            pid: 1,
            uid,
            executable: exe.map(str::to_owned),
        }
    }

    fn policy() -> PublisherPolicy {
        PublisherPolicy {
            uids: vec![1000],
            node_name: "tendond".to_owned(),
            executable: Some("tendond".to_owned()),
        }
    }

    #[test]
    fn the_controller_is_allowed() {
        assert_eq!(
            policy().check(&peer(1000, Some("tendond"), "tendond")),
            Ok(())
        );
    }

    #[test]
    fn each_mismatch_is_named() {
        let p = policy();
        assert!(matches!(
            p.check(&peer(0, Some("tendond"), "tendond")),
            Err(PolicyViolation::Uid { uid: 0, .. })
        ));
        assert!(matches!(
            p.check(&peer(1000, Some("tendon-probe"), "tendond")),
            Err(PolicyViolation::Executable { .. })
        ));
        assert!(matches!(
            p.check(&peer(1000, None, "tendond")),
            Err(PolicyViolation::Executable { found: None, .. })
        ));
        assert!(matches!(
            p.check(&peer(1000, Some("tendond"), "stranger")),
            Err(PolicyViolation::NodeName { .. })
        ));
    }

    #[test]
    fn uid_lines_are_parsed() {
        let status = "Name:\tx\nUid:\t1000\t1001\t1001\t1001\nGid:\t5\t5\t5\t5\n";
        assert_eq!(effective_uid(status), Some(1001));
        assert_eq!(effective_uid("Name: x\n"), None);
        assert_eq!(effective_uid("Uid:\tnot-a-number\n"), None);
        assert_eq!(process_uid(-3), None);
        assert!(own_uid().is_ok());
        assert_eq!(process_uid(std::process::id() as i32), own_uid().ok());
    }
}
