//! The request and the response of the live-parameter service
//! `{instance}/tendon/params`: fixed-size `#[repr(C)]` payloads carrying
//! text, since both ends are tendond (the daemon and its `set`/`get`).

use iceoryx2::prelude::*;

/// Bumped on every layout or meaning change.
pub const LIVE_VERSION: u32 = 1;
/// Room for the text of a request or a response.
pub const TEXT_BYTES: usize = 8192;

/// What a request asks.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum Op {
    /// The values in force of the keys, one per line (none: every settable key).
    Get = 1,
    /// One atomic change: `KEY=VALUE`, one per line.
    Set = 2,
    /// The configuration and the parameters in force, as TOML, with the
    /// daemon's version (no lines): what a recorder keeps of a session.
    Describe = 3,
}

/// How a request ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum Outcome {
    /// Answered (a change: applied at the response's tick).
    Done = 0,
    /// Refused: the text says why; nothing changed.
    Refused = 1,
}

#[repr(C)]
#[derive(Debug, Clone, Copy, ZeroCopySend)]
#[type_name("tendon.LiveRequest.v1")]
pub struct LiveRequest {
    pub version: u32,
    /// [`Op`] as u8.
    pub op: u8,
    pub _reserved: [u8; 3],
    /// Bytes of `text` in use.
    pub len: u32,
    pub _reserved2: u32,
    pub text: [u8; TEXT_BYTES],
}

#[repr(C)]
#[derive(Debug, Clone, Copy, ZeroCopySend)]
#[type_name("tendon.LiveResponse.v1")]
pub struct LiveResponse {
    pub version: u32,
    /// [`Outcome`] as u8.
    pub outcome: u8,
    pub _reserved: [u8; 3],
    pub len: u32,
    pub _reserved2: u32,
    /// A JSON object: the values, or `{"error": ...}`.
    pub text: [u8; TEXT_BYTES],
}

/// Copies `s` into a text field; None when it does not fit.
fn fill(text: &mut [u8; TEXT_BYTES], s: &str) -> Option<u32> {
    let b = s.as_bytes();
    text.get_mut(..b.len())?.copy_from_slice(b);
    u32::try_from(b.len()).ok()
}

/// The text of a field, if `len` is within it and the bytes are UTF-8.
fn read(text: &[u8; TEXT_BYTES], len: u32) -> Option<&str> {
    std::str::from_utf8(text.get(..len as usize)?).ok()
}

impl LiveRequest {
    /// None when `lines` do not fit in one request.
    pub fn new(op: Op, lines: &[String]) -> Option<Self> {
        let mut r = Self {
            version: LIVE_VERSION,
            op: op as u8,
            _reserved: [0; 3],
            len: 0,
            _reserved2: 0,
            text: [0; TEXT_BYTES],
        };
        r.len = fill(&mut r.text, &lines.join("\n"))?;
        Some(r)
    }

    pub fn op(&self) -> Option<Op> {
        match self.op {
            1 => Some(Op::Get),
            2 => Some(Op::Set),
            3 => Some(Op::Describe),
            _ => None,
        }
    }

    /// The request's lines; None for a malformed request.
    pub fn lines(&self) -> Option<impl Iterator<Item = &str>> {
        if self.version != LIVE_VERSION {
            return None;
        }
        Some(
            read(&self.text, self.len)?
                .lines()
                .filter(|l| !l.trim().is_empty()),
        )
    }
}

impl LiveResponse {
    /// A response carrying `json`; one that does not fit says so instead.
    pub fn new(outcome: Outcome, json: &serde_json::Value) -> Self {
        let mut r = Self {
            version: LIVE_VERSION,
            outcome: outcome as u8,
            _reserved: [0; 3],
            len: 0,
            _reserved2: 0,
            text: [0; TEXT_BYTES],
        };
        match fill(&mut r.text, &json.to_string()) {
            Some(len) => r.len = len,
            None => {
                let too_long = serde_json::json!({"error": "the answer does not fit in one response: ask for fewer keys"});
                r.outcome = Outcome::Refused as u8;
                r.len = fill(&mut r.text, &too_long.to_string()).unwrap_or(0);
            }
        }
        r
    }

    pub fn outcome(&self) -> Option<Outcome> {
        match self.outcome {
            0 => Some(Outcome::Done),
            1 => Some(Outcome::Refused),
            _ => None,
        }
    }

    /// The response's JSON; None for a malformed response.
    pub fn json(&self) -> Option<serde_json::Value> {
        if self.version != LIVE_VERSION {
            return None;
        }
        serde_json::from_str(read(&self.text, self.len)?).ok()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn requests_and_responses_carry_their_text() {
        let r = LiveRequest::new(Op::Set, &["a.b=1".to_owned(), "c=d".to_owned()]).unwrap();
        assert_eq!(r.op(), Some(Op::Set));
        assert_eq!(r.lines().unwrap().collect::<Vec<_>>(), ["a.b=1", "c=d"]);
        assert!(LiveRequest::new(Op::Get, &["x".repeat(TEXT_BYTES + 1)]).is_none());
        let bad = LiveRequest { len: u32::MAX, ..r };
        assert!(bad.lines().is_none());

        let v = serde_json::json!({"tick": 12});
        let a = LiveResponse::new(Outcome::Done, &v);
        assert_eq!(a.outcome(), Some(Outcome::Done));
        assert_eq!(a.json(), Some(v));
        let huge = serde_json::json!({"x": "y".repeat(TEXT_BYTES)});
        let a = LiveResponse::new(Outcome::Done, &huge);
        assert_eq!(a.outcome(), Some(Outcome::Refused));
        assert!(a.json().unwrap()["error"].is_string());
    }
}
