//! Service names: `{instance}/tendon/{sensor,command,profile,status}`. Each
//! name is used twice, once for the publish-subscribe service that carries
//! the data and once for the event service that wakes the receiver (iceoryx2
//! keeps the two apart by messaging pattern). `{instance}/tendon/telemetry`
//! is a stream (no event service): one record per cycle, read by polling.

use iceoryx2::prelude::ServiceName;

/// The instance used when none is given.
pub const DEFAULT_INSTANCE: &str = "default";

/// Longest instance prefix accepted.
pub const MAX_INSTANCE_LEN: usize = 64;

/// Why an instance prefix cannot be used.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum InstanceNameError {
    #[error("the instance name is empty")]
    Empty,
    #[error("the instance name is {len} characters long; at most {MAX_INSTANCE_LEN} are allowed")]
    TooLong { len: usize },
    #[error("the instance name contains `{ch}`; use letters, digits, `_`, `-` or `.`")]
    InvalidCharacter { ch: char },
    #[error("`{name}` is not a valid iceoryx2 service name")]
    NotAServiceName { name: String },
}

/// Checks an instance prefix: 1–64 characters of `[A-Za-z0-9_.-]`.
pub fn validate_instance(instance: &str) -> Result<(), InstanceNameError> {
    if instance.is_empty() {
        return Err(InstanceNameError::Empty);
    }
    if instance.len() > MAX_INSTANCE_LEN {
        return Err(InstanceNameError::TooLong {
            len: instance.len(),
        });
    }
    if let Some(ch) = instance
        .chars()
        .find(|c| !(c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.')))
    {
        return Err(InstanceNameError::InvalidCharacter { ch });
    }
    Ok(())
}

/// The four service names of one instance.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ServiceNames {
    pub instance: String,
    /// [`SensorSample`](crate::SensorSample), plant → controller.
    pub sensor: String,
    /// [`ActuatorCommand`](crate::ActuatorCommand), controller → plant.
    pub command: String,
    /// [`ExcitationProfile`](crate::ExcitationProfile), plant → controller.
    pub profile: String,
    /// [`ServiceStatus`](crate::ServiceStatus), controller → anyone.
    pub status: String,
    /// [`TelemetryRecord`](crate::TelemetryRecord), controller → monitors.
    pub telemetry: String,
}

impl ServiceNames {
    pub fn new(instance: &str) -> Result<Self, InstanceNameError> {
        validate_instance(instance)?;
        let names = Self {
            instance: instance.to_owned(),
            sensor: format!("{instance}/tendon/sensor"),
            command: format!("{instance}/tendon/command"),
            profile: format!("{instance}/tendon/profile"),
            status: format!("{instance}/tendon/status"),
            telemetry: format!("{instance}/tendon/telemetry"),
        };
        for n in [
            &names.sensor,
            &names.command,
            &names.profile,
            &names.status,
            &names.telemetry,
        ] {
            to_service_name(n)?;
        }
        Ok(names)
    }
}

/// An iceoryx2 service name from a string built by [`ServiceNames`].
pub fn to_service_name(name: &str) -> Result<ServiceName, InstanceNameError> {
    ServiceName::new(name).map_err(|_| InstanceNameError::NotAServiceName {
        name: name.to_owned(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_carry_the_instance() {
        let n = ServiceNames::new("bench-7").unwrap();
        assert_eq!(n.sensor, "bench-7/tendon/sensor");
        assert_eq!(n.command, "bench-7/tendon/command");
        assert_eq!(n.profile, "bench-7/tendon/profile");
        assert_eq!(n.status, "bench-7/tendon/status");
        assert_eq!(n.telemetry, "bench-7/tendon/telemetry");
    }

    #[test]
    fn bad_instances_are_refused() {
        assert_eq!(validate_instance(""), Err(InstanceNameError::Empty));
        assert_eq!(
            validate_instance("a/b"),
            Err(InstanceNameError::InvalidCharacter { ch: '/' })
        );
        assert!(matches!(
            validate_instance(&"x".repeat(65)),
            Err(InstanceNameError::TooLong { len: 65 })
        ));
        assert!(validate_instance(DEFAULT_INSTANCE).is_ok());
    }
}
