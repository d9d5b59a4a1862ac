//! The Zenoh session of either side: peer mode, only the endpoints given,
//! and no multicast scouting unless asked, so that a bridge reaches exactly
//! the hosts it is told to.

use zenoh::Wait;

/// Where the session listens and whom it connects to.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Endpoints {
    /// Zenoh locators to listen on, e.g. `tcp/0.0.0.0:7447`.
    pub listen: Vec<String>,
    /// Zenoh locators of the other side, e.g. `tcp/192.168.1.20:7447`.
    pub connect: Vec<String>,
    /// Find peers by UDP multicast on the local network as well.
    pub multicast_scouting: bool,
}

/// Why the Zenoh session could not be opened.
#[derive(Debug, thiserror::Error)]
pub enum SessionError {
    #[error("neither --listen nor --connect was given: the bridge would reach nobody")]
    NoEndpoint,
    #[error("bad Zenoh endpoint `{endpoint}`: {reason}")]
    Endpoint { endpoint: String, reason: String },
    #[error("cannot open the Zenoh session: {0}")]
    Open(String),
}

impl SessionError {
    /// Whether the user's input is at fault (exit code 2) rather than the system.
    pub fn is_bad_input(&self) -> bool {
        !matches!(self, SessionError::Open(_))
    }
}

/// The Zenoh configuration for `endpoints`.
pub fn config(endpoints: &Endpoints) -> Result<zenoh::Config, SessionError> {
    if endpoints.listen.is_empty() && endpoints.connect.is_empty() && !endpoints.multicast_scouting
    {
        return Err(SessionError::NoEndpoint);
    }
    let mut config = zenoh::Config::default();
    let set = |config: &mut zenoh::Config, key: &str, value: String| {
        config
            .insert_json5(key, &value)
            .map_err(|e| SessionError::Open(format!("{key}: {e}")))
    };
    set(&mut config, "mode", "\"peer\"".to_owned())?;
    let multicast = if endpoints.multicast_scouting {
        "true"
    } else {
        "false"
    };
    set(
        &mut config,
        "scouting/multicast/enabled",
        multicast.to_owned(),
    )?;
    for (key, list) in [
        ("listen/endpoints", &endpoints.listen),
        ("connect/endpoints", &endpoints.connect),
    ] {
        for endpoint in list {
            check_endpoint(endpoint)?;
        }
        let json = serde_json::to_string(list).map_err(|e| SessionError::Open(e.to_string()))?;
        config
            .insert_json5(key, &json)
            .map_err(|e| SessionError::Endpoint {
                endpoint: list.join(","),
                reason: e.to_string(),
            })?;
    }
    Ok(config)
}

/// Only TCP is built in; a typo should fail at start, not as silence later.
fn check_endpoint(endpoint: &str) -> Result<(), SessionError> {
    let bad = |reason: &str| SessionError::Endpoint {
        endpoint: endpoint.to_owned(),
        reason: reason.to_owned(),
    };
    let address = endpoint
        .strip_prefix("tcp/")
        .ok_or_else(|| bad("only tcp/HOST:PORT endpoints are built in"))?;
    let (host, port) = address
        .rsplit_once(':')
        .ok_or_else(|| bad("expected tcp/HOST:PORT"))?;
    if host.is_empty() || port.parse::<u16>().is_err() {
        return Err(bad("expected tcp/HOST:PORT with a port of 0-65535"));
    }
    Ok(())
}

/// Opens the session (returns once the listeners are bound; peers to
/// connect to may come later, and Zenoh keeps trying).
pub fn open(endpoints: &Endpoints) -> Result<zenoh::Session, SessionError> {
    let config = config(endpoints)?;
    zenoh::open(config)
        .wait()
        .map_err(|e| SessionError::Open(e.to_string()))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ends(listen: &[&str], connect: &[&str]) -> Endpoints {
        Endpoints {
            listen: listen.iter().map(|s| s.to_string()).collect(),
            connect: connect.iter().map(|s| s.to_string()).collect(),
            multicast_scouting: false,
        }
    }

    #[test]
    fn endpoints_are_checked() {
        assert!(config(&ends(&["tcp/127.0.0.1:7447"], &[])).is_ok());
        assert!(config(&ends(&[], &["tcp/[::1]:7447"])).is_ok());
        for bad in [
            "udp/1.2.3.4:5",
            "tcp/1.2.3.4",
            "tcp/:5",
            "tcp/h:99999",
            "127.0.0.1:7447",
        ] {
            let e = config(&ends(&[], &[bad])).unwrap_err();
            assert!(e.is_bad_input(), "{bad}: {e}");
        }
        assert!(matches!(
            config(&ends(&[], &[])),
            Err(SessionError::NoEndpoint)
        ));
    }
}
