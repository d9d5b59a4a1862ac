//! Which command publisher the device listens to. The command service takes
//! one publisher at a time, and whoever opens it first holds it: a process
//! of the device's own uid (or root) that opens it while the controller is
//! down would otherwise drive the actuator. Each new publisher is
//! identified once, when its first command arrives, against a
//! [`PublisherPolicy`]; after that a command costs one id comparison.

use core::fmt::Debug;

use iceoryx2::config::Config;
use iceoryx2::identifiers::UniquePublisherId;
use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::publish_subscribe;
use protocol::{IdentifyError, PeerIdentity, PolicyViolation, PublisherPolicy, identify_publisher};

/// Labels of the reasons a publisher was refused, in the order of
/// [`crate::LinkCounters::publishers_refused_by_reason`].
pub const PUBLISHER_REFUSAL_REASONS: [&str; 4] = ["unidentified", "uid", "executable", "node-name"];

/// Why one publisher was refused.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum Refusal {
    #[error("cannot identify the publisher: {0}")]
    Unidentified(IdentifyError),
    #[error("{peer}: {violation}")]
    Policy {
        peer: PeerIdentity,
        violation: PolicyViolation,
    },
}

impl Refusal {
    /// Index into [`PUBLISHER_REFUSAL_REASONS`].
    pub fn reason_index(&self) -> usize {
        match self {
            Refusal::Unidentified(_) => 0,
            Refusal::Policy { violation, .. } => match violation {
                PolicyViolation::Uid { .. } => 1,
                PolicyViolation::Executable { .. } => 2,
                PolicyViolation::NodeName { .. } => 3,
            },
        }
    }
}

/// What the gate decided about one publisher.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Verdict {
    /// Known: admitted or refused before.
    Known { admitted: bool },
    /// Seen for the first time and admitted.
    Admitted(PeerIdentity),
    /// Seen for the first time and refused.
    Refused(Refusal),
}

impl Verdict {
    pub fn admitted(&self) -> bool {
        matches!(
            self,
            Verdict::Known { admitted: true } | Verdict::Admitted(_)
        )
    }
}

/// Publishers remembered as refused; older ones are forgotten (and
/// identified again if they publish again).
const REFUSED_SLOTS: usize = 4;

/// The admitted publisher and the last refused ones.
#[derive(Debug, Clone)]
pub struct PublisherGate {
    policy: Option<PublisherPolicy>,
    admitted: Option<UniquePublisherId>,
    refused: [Option<UniquePublisherId>; REFUSED_SLOTS],
    next_slot: usize,
}

impl PublisherGate {
    /// A gate enforcing `policy`; `None` admits every publisher.
    pub fn new(policy: Option<PublisherPolicy>) -> Self {
        Self {
            policy,
            admitted: None,
            refused: [None; REFUSED_SLOTS],
            next_slot: 0,
        }
    }

    pub fn policy(&self) -> Option<&PublisherPolicy> {
        self.policy.as_ref()
    }

    /// Decides about `origin`, a publisher of `service`; identifies it only
    /// the first time it is seen.
    pub fn admit<T: Debug + ZeroCopySend + 'static>(
        &mut self,
        origin: UniquePublisherId,
        service: &publish_subscribe::PortFactory<ipc::Service, T, ()>,
        config: &Config,
    ) -> Verdict {
        if self.admitted == Some(origin) {
            return Verdict::Known { admitted: true };
        }
        if self.refused.contains(&Some(origin)) {
            return Verdict::Known { admitted: false };
        }
        let Some(policy) = &self.policy else {
            self.admitted = Some(origin);
            return Verdict::Known { admitted: true };
        };
        let verdict = match identify_publisher(service, config, origin) {
            Err(e) => Verdict::Refused(Refusal::Unidentified(e)),
            Ok(peer) => match policy.check(&peer) {
                Ok(()) => Verdict::Admitted(peer),
                Err(violation) => Verdict::Refused(Refusal::Policy { peer, violation }),
            },
        };
        if verdict.admitted() {
            self.admitted = Some(origin);
        } else {
            self.refused[self.next_slot] = Some(origin);
            self.next_slot = (self.next_slot + 1) % REFUSED_SLOTS;
        }
        verdict
    }
}
