//! Every file of the committed `protocol_messages` fuzz corpus through the
//! fuzz target's checks, and hand-made streams that reach each acceptance:
//! the stable, deterministic part of the fuzzing.

#[test]
fn every_file_of_the_protocol_messages_corpus_keeps_the_invariants() {
    for bytes in testkit::corpus::corpus_files("protocol_messages") {
        protocol::fuzzing::check_messages(&bytes);
    }
}

/// Bytes in the order the fuzz reader takes them.
#[derive(Default)]
struct Stream(Vec<u8>);

impl Stream {
    fn u8(&mut self, v: u8) -> &mut Self {
        self.0.push(v);
        self
    }
    fn u64(&mut self, v: u64) -> &mut Self {
        self.0.extend_from_slice(&v.to_le_bytes());
        self
    }
    fn u32(&mut self, v: u32) -> &mut Self {
        self.0.extend_from_slice(&v.to_le_bytes());
        self
    }
    /// A float at fraction `x / 65535` of its field's widened range.
    fn near(&mut self, x: u16) -> &mut Self {
        self.u8(4);
        self.0.extend_from_slice(&x.to_le_bytes());
        self
    }
    /// A float at the low edge of its field's range.
    fn low(&mut self) -> &mut Self {
        self.u8(1)
    }
    /// A sample of session 1, stamped "now", every physical field mid-range.
    fn sample(&mut self, version_byte: u8, sequence: u8) -> &mut Self {
        self.u8(0).u8(version_byte);
        if version_byte >= 250 {
            self.u32(99);
        }
        self.u8(1).u8(sequence).u8(255).u8(1).u64(0).u64(0);
        self.u64(10_000_000);
        for _ in 0..7 {
            self.near(32768);
        }
        self
    }
}

#[test]
fn hand_made_streams_reach_every_acceptance_and_refusal() {
    let mut s = Stream::default();
    s.sample(0, 1).sample(0, 2).sample(0, 2).sample(255, 3);
    // A command of session 1 answering sequence 3 of 5 sent, stamped now.
    s.u8(1).u8(0).u8(0).u8(0).u8(3).u8(1).u64(0).u64(0).u64(0);
    s.u64(40_000_000)
        .near(32768)
        .low()
        .low()
        .u64(0)
        .u32(0)
        .u32(0);
    s.u8(1).u8(5);
    // A profile of two hops in order, generation 1; then the same again.
    for _ in 0..2 {
        s.u8(2);
        for start in [30_000, 40_000, 0, 0] {
            s.near(start).near(32768).near(32768);
        }
        s.u8(0).u8(2).u8(1).u64(0);
        s.near(32768).near(32768).near(32768).near(32768);
    }
    let accepted = protocol::fuzzing::check_messages(&s.0);
    assert_eq!(
        accepted,
        protocol::fuzzing::Accepted {
            samples: 2,
            commands: 1,
            profiles: 1,
        }
    );
}
